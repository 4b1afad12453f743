"""Robots: what an arm is, from its parameters to the Pinocchio model and its collision geometry.

``spec`` (``ArmSpec``: the validated parameters of a serial revolute arm) -> ``urdf`` (the URDF
generator and the reader of any URDF, through yourdfpy) -> ``model`` (``Arm``: the Pinocchio model,
its active/passive split and gravity, M, h, forward dynamics, kinematics) -> ``collision``
(``Obstacle``, ``Scene``: link-obstacle distances through coal); ``export`` writes the URDF of a
Pinocchio model (``Arm.from_pinocchio``); ``registry`` is the shipped arms (``underactuated.robots``:
``names``, ``load``, ``spec``, ``build``).
"""

from __future__ import annotations

from .collision import Obstacle, Scene, path_deviation
from .model import Arm
from .spec import ArmSpec
from .urdf import generate_urdf, parse_urdf

__all__ = ["Arm", "ArmSpec", "Obstacle", "Scene", "generate_urdf", "parse_urdf", "path_deviation"]
