"""underactuated: plan and track motions of serial arms with passive joints by switching
partly stable controllers chosen by a genetic algorithm."""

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
