"""underactuated: plan and track motions of serial arms with passive joints by switching
partly stable controllers chosen by a genetic algorithm."""

from .controllers import PSC, PSCFamily, partly_stable_controllers
from .exceptions import (
    PassiveJointError,
    ResourceNotFound,
    ScenarioError,
    SimulationError,
    SpecError,
    UnderactuatedError,
    UnknownName,
    URDFError,
)
from .model import Arm
from .scenario import Scenario, load_scenario
from .search import Result, optimize
from .simulate import BatchTrajectory, Trajectory, simulate, simulate_batch
from .spec import ArmSpec
from .urdf import generate_urdf

__version__ = "0.1.0"

__all__ = [
    "Arm",
    "ArmSpec",
    "BatchTrajectory",
    "PSC",
    "PSCFamily",
    "Trajectory",
    "PassiveJointError",
    "Result",
    "Scenario",
    "ResourceNotFound",
    "ScenarioError",
    "SimulationError",
    "SpecError",
    "URDFError",
    "UnderactuatedError",
    "UnknownName",
    "generate_urdf",
    "load_scenario",
    "optimize",
    "partly_stable_controllers",
    "simulate",
    "simulate_batch",
]
