"""underactuated: plan and track motions of serial arms with passive joints by switching
partly stable controllers chosen by a genetic algorithm."""

from typing import Any

from .exceptions import (
    EngineMismatch,
    FastPathUnavailable,
    PassiveJointError,
    PolishError,
    PolishUnavailable,
    ResourceNotFound,
    RunInterrupted,
    ScenarioError,
    SimulationError,
    SpecError,
    UnderactuatedError,
    UnknownName,
    URDFError,
    ViewerError,
)
from .results import Generation, Result
from .robot.collision import Obstacle
from .robot.model import Arm
from .robot.spec import ArmSpec
from .robot.urdf import generate_urdf
from .scenario import GASettings, Scenario, ScenarioConfig, load_scenario
from .scenario.runtime import make_engine
from .search import StopSearch, optimize
from .sim.controllers import PSC, PSCFamily, partly_stable_controllers
from .sim.engines import PinocchioEngine
from .sim.objectives import Evaluation, ObjectiveSettings, RawScores, evaluate
from .sim.simulate import BatchTrajectory, Trajectory, simulate, simulate_batch
from .sim.task import Task

__version__ = "0.1.0"

#: Subpackages and modules reachable as attributes (``ua.robots``, ``ua.viz``, ``ua.plots``...)
#: without an import of their own: imported on first use (PEP 562), so that the optional
#: extras they need (matplotlib, meshcat, crocoddyl, Dask) stay out of ``import underactuated``.
SUBMODULES = {
    "bench": "underactuated.bench",
    "cli": "underactuated.cli",
    "kernel": "underactuated.kernel",
    "measure": "underactuated.measure",
    "oc": "underactuated.oc",
    "plots": "underactuated.viz.plots",
    "polish": "underactuated.polish",
    "results": "underactuated.results",
    "robot": "underactuated.robot",
    "robots": "underactuated.robots",
    "runner": "underactuated.runner",
    "scenario": "underactuated.scenario",
    "search": "underactuated.search",
    "sim": "underactuated.sim",
    "sweep": "underactuated.sweep",
    "viz": "underactuated.viz",
}


def __getattr__(name: str) -> Any:
    if name in SUBMODULES:
        import importlib

        module = importlib.import_module(SUBMODULES[name])
        globals()[name] = module
        return module
    raise AttributeError(f"module 'underactuated' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(SUBMODULES))


__all__ = [
    "Arm",
    "ArmSpec",
    "BatchTrajectory",
    "EngineMismatch",
    "Evaluation",
    "FastPathUnavailable",
    "GASettings",
    "Generation",
    "ObjectiveSettings",
    "Obstacle",
    "PSC",
    "PSCFamily",
    "PassiveJointError",
    "PinocchioEngine",
    "PolishError",
    "PolishUnavailable",
    "RawScores",
    "ResourceNotFound",
    "Result",
    "RunInterrupted",
    "Scenario",
    "ScenarioConfig",
    "ScenarioError",
    "SimulationError",
    "SpecError",
    "StopSearch",
    "Task",
    "Trajectory",
    "URDFError",
    "UnderactuatedError",
    "UnknownName",
    "ViewerError",
    "evaluate",
    "generate_urdf",
    "load_scenario",
    "make_engine",
    "optimize",
    "partly_stable_controllers",
    "simulate",
    "simulate_batch",
]
