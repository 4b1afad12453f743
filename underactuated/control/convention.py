"""Angle conventions: the states another tool measures, turned into the toolkit's and back.

``"double_pendulum"`` (dfki's double_pendulum project, whose acrobot benchmark is the field's
standard): x = [q1, q2, q̇1, q̇2] with q1 the absolute angle of link 1 from hanging down (π is
upright) and q2 relative to link 1. The toolkit measures joint 1 from the base's x axis, along
which its links point at q = 0 (``ArmSpec``), and later joints relative to the link before, as they
do; so only joint 1 moves, by the angle of hanging down in the toolkit's terms:

    q1_toolkit = q1_dp + q_hang,   q_hang = the toolkit's q1 at which link 1 points along gravity

(−π/2 for a vertical-plane arm from ``ArmSpec``); the other angles, every velocity and every
torque are the same numbers. Both measure counter-clockwise about the joint axis; seen from the
other side of the plane the motion is the mirror image, and a planar pendulum's equations of
motion are the same for either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..exceptions import SimulationError
from ..robot.model import Arm

CONVENTIONS = ("toolkit", "double_pendulum")


@dataclass(frozen=True)
class Convention:
    """An affine map of joint angles: q_toolkit = q + ``offset``; velocities unchanged.

    Attributes:
        name: one of ``CONVENTIONS``.
        offset: ``(n,)`` rad.
    """

    name: str
    offset: tuple[float, ...]

    def to_toolkit(self, X: np.ndarray) -> np.ndarray:
        """States ``(B, 2n)`` in this convention → the toolkit's."""
        out = np.array(X, dtype=float)
        out[:, : len(self.offset)] += self.offset
        return out

    def from_toolkit(self, X: np.ndarray) -> np.ndarray:
        """States ``(B, 2n)`` (or ``(2n,)``) in the toolkit's angles → this convention."""
        out = np.array(X, dtype=float)
        out[..., : len(self.offset)] -= self.offset
        return out


def hanging_angle(arm: Arm) -> float:
    """The toolkit's q1 at which link 1 of a planar arm with gravity in its plane points along
    gravity (hangs down), rad, in [−π, π)."""
    if not arm.planar or not arm.gravity_in_plane or not np.any(arm.gravity != 0):
        raise SimulationError(
            f"{arm.name}: the double_pendulum convention needs a planar arm with gravity in its plane "
            "(q1 is measured from hanging down); this arm has no such direction"
        )
    g = arm.gravity / np.linalg.norm(arm.gravity)

    def along(q1: float) -> float:  # cosine between link 1 and gravity at q = (q1, 0, ...)
        q = np.zeros(arm.n)
        q[0] = q1
        pts = arm.frame_positions(q)
        d = pts[1] - pts[0]
        return float(d @ g / np.linalg.norm(d))

    d0 = arm.frame_positions(np.zeros(arm.n))
    d0 = (d0[1] - d0[0]) / np.linalg.norm(d0[1] - d0[0])
    angle = math.acos(max(-1.0, min(1.0, float(d0 @ g))))
    best = max((angle, -angle), key=along)  # the sense of rotation about the joint axis decides the sign
    return float((best + math.pi) % (2 * math.pi) - math.pi)


def convention(arm: Arm, name: str | None) -> Convention | None:
    """The ``Convention`` called ``name`` for ``arm``; None for the toolkit's own (or None)."""
    if name is None or name == "toolkit":
        return None
    if name != "double_pendulum":
        raise SimulationError(f"convention = {name!r}; allowed: {', '.join(CONVENTIONS)}")
    offset = [0.0] * arm.n
    offset[0] = hanging_angle(arm)
    return Convention(name, tuple(offset))
