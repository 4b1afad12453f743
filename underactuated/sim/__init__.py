"""Simulation: the partly stable controllers, the switched RK4 rollout, and scoring a population.

``controllers`` (``PSC``, ``PSCFamily``: the C(n, m) PSCs of an arm) -> ``simulate`` (switched RK4
rollouts with serial or pooled Pinocchio dynamics) -> ``task`` (``Task``, ``Schedule``: what an
engine simulates and measures) -> ``objectives`` (``RawScores``, ``evaluate``: the one scoring
contract) and ``engines`` (the Pinocchio reference engines; the compiled one is ``underactuated.kernel``,
and ``scenario.make_engine`` chooses between them).
"""

from __future__ import annotations

from .controllers import PSC, PSCFamily, default_gains, partly_stable_controllers
from .engines import Engine, PinocchioEngine
from .objectives import Evaluation, ObjectiveSettings, RawScores, evaluate
from .simulate import BatchTrajectory, Trajectory, simulate, simulate_batch
from .task import Schedule, Task

__all__ = [
    "PSC",
    "BatchTrajectory",
    "Engine",
    "Evaluation",
    "ObjectiveSettings",
    "PSCFamily",
    "PinocchioEngine",
    "RawScores",
    "Schedule",
    "Task",
    "Trajectory",
    "default_gains",
    "evaluate",
    "partly_stable_controllers",
    "simulate",
    "simulate_batch",
]
