"""Robustness: plans run on plants that differ from their model, scored as double_pendulum's
robustness benchmark scores controllers, for any number of links.

``plants`` (the changed plant: inertial parameters, damping, friction, motor inertia),
``reference`` (one closed-loop run through a disturbed measurement and actuator, on Pinocchio),
``engine`` (many runs: the reference, or the compiled kernel ``kernel.perturbed``),
``categories`` (the six categories and their levels, generalised to n links), ``score`` (the
success test and the scores as the benchmark computes them), ``suite`` (``robustness``: all of
it for one controller) and ``files`` (``robustness.json``, ``.csv`` and the figure).
"""

from .categories import CATEGORIES, Protocol, RunSpec, runs
from .engine import ENGINES, Outcomes, simulate
from .files import write_report
from .plants import ATAN_SLOPE, GEAR_RATIO, Plant, PlantChange, plant
from .reference import Disturbance, Run, run_reference
from .score import scores, success
from .suite import Report, robustness

__all__ = [
    "ATAN_SLOPE",
    "CATEGORIES",
    "ENGINES",
    "GEAR_RATIO",
    "Disturbance",
    "Outcomes",
    "Plant",
    "PlantChange",
    "Protocol",
    "Report",
    "Run",
    "RunSpec",
    "plant",
    "robustness",
    "run_reference",
    "runs",
    "scores",
    "simulate",
    "success",
    "write_report",
]
