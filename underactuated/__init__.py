"""underactuated: plan and track motions of serial arms with passive joints by switching
partly stable controllers chosen by a genetic algorithm."""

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
from .spec import ArmSpec
from .urdf import generate_urdf

__version__ = "0.1.0"

__all__ = [
    "Arm",
    "ArmSpec",
    "PassiveJointError",
    "ResourceNotFound",
    "ScenarioError",
    "SimulationError",
    "SpecError",
    "URDFError",
    "UnderactuatedError",
    "UnknownName",
    "generate_urdf",
]
