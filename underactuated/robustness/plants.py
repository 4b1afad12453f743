"""Plants that differ from the controller's model: changed inertial parameters, damping, Coulomb
friction and motor inertia, as double_pendulum's robustness benchmark changes them, for n links.

Each link's inertial parameters are its mass m_i, its first mass moment m_i c_i (the "m r" of the
benchmark) and its rotational inertia I_i about its joint's axis (the benchmark's I, which its
plant takes about the pivot), read from Pinocchio's ``Inertia.toDynamicParameters`` (the inertia
about the joint frame's origin). A change scales one of the three and holds the other two (so
m_i × s keeps m_i c_i and I_i, as the benchmark's m2 does); I_i × s changes the inertia about the
origin along the axis a only, I_O + (s − 1)(aᵀ I_O a) a aᵀ, which for a planar chain is the
benchmark's change exactly. As in the benchmark's plant, the changed link need not be a physical
body: its own acrobot at I2 × 0.75 has a negative inertia about the COM (−0.0027 kg m² for our
copy of it); only M(q) must stay positive definite, and a run where it does not diverges and
fails.

Beyond the arm's own friction (D v + F sign v, ``Arm.bias``), a plant may add viscous damping
Δb v and a smooth Coulomb term cf atan(100 v) (the benchmark's law) per joint. The motor inertia
Ir (gear ratio ``GEAR_RATIO``) puts a rotor on every joint, mounted on the link before it and
turning at −gear × the joint rate relative to it: for a planar chain its kinetic energy adds the
constant matrix Σ_i Ir a_i a_iᵀ to M, a_i = (s_1, …, s_{i−1}, −gear s_i, 0, …) (s: the axes'
orientations), which is exactly the benchmark's acrobot matrix [[Ir (1 + g²), −g Ir], [−g Ir,
g² Ir]]; for a spatial chain the reflected inertia diag(g² Ir) alone (the coupling to the
previous link's rotation then depends on q and is left out).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin

from .._repr import record_repr
from ..exceptions import SimulationError
from ..kernel.params import ChainParams, chain_params
from ..robot.model import Arm, joint_axis

__all__ = ["ATAN_SLOPE", "GEAR_RATIO", "Plant", "PlantChange", "plant"]

#: Gear ratio of every joint's motor in the motor-inertia change (the benchmark's 6).
GEAR_RATIO = 6.0
#: Slope of the smooth Coulomb friction cf atan(ATAN_SLOPE v) (the benchmark's 100 s/rad).
ATAN_SLOPE = 100.0


@dataclass(frozen=True, eq=False)
class PlantChange:
    """What differs in a plant; every default leaves the model as it is.

    Attributes:
        mass: factor on each link's mass ``(n,)`` (its m c and I about the joint held).
        lever: factor on each link's first mass moment m c ``(n,)`` (m and I held).
        inertia: factor on each link's rotational inertia about its joint's origin ``(n,)``.
        damping: viscous damping added per joint ``(n,)``, N m s/rad (may be negative).
        coulomb: smooth Coulomb friction cf per joint ``(n,)``, N m, applied as cf atan(100 v).
        rotor: motor inertia Ir of every joint's rotor, kg m² (gear ratio ``GEAR_RATIO``).
    """

    mass: np.ndarray | None = None
    lever: np.ndarray | None = None
    inertia: np.ndarray | None = None
    damping: np.ndarray | None = None
    coulomb: np.ndarray | None = None
    rotor: float = 0.0

    def __repr__(self) -> str:
        return record_repr("PlantChange", **self.facts())

    def facts(self) -> dict[str, Any]:
        """The changes as plain numbers (only those set)."""
        out: dict[str, Any] = {}
        for name in ("mass", "lever", "inertia", "damping", "coulomb"):
            value = getattr(self, name)
            if value is not None:
                out[name] = [float(x) for x in np.asarray(value).reshape(-1)]
        if self.rotor:
            out["rotor"] = float(self.rotor)
        return out


@dataclass(frozen=True, eq=False)
class Plant:
    """A plant: the changed ``arm`` (inertias, damping) with the terms no URDF holds.

    Attributes:
        arm: the arm with the changed inertias and damping (its own friction kept).
        coulomb: cf per joint ``(n,)``, N m (cf atan(100 v) joins h).
        rotor: the constant rotor matrix added to M(q) ``(n, n)``, kg m².
        change: the ``PlantChange`` it was made from.
    """

    arm: Arm
    coulomb: np.ndarray
    rotor: np.ndarray
    change: PlantChange = field(default_factory=PlantChange)

    def __repr__(self) -> str:
        return record_repr("Plant", arm=self.arm.name, **self.change.facts())

    def friction(self, v: np.ndarray) -> np.ndarray:
        """The plant's joint friction: the arm's D v + F sign v plus cf atan(100 v), as v, N m."""
        return self.arm.joint_friction(v) + self.coulomb * np.arctan(ATAN_SLOPE * v)

    def forward(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ ``(n,)`` from (M(q) + rotor) q̈ + RNEA(q, v, 0) + friction = τ for one state, rad/s²."""
        model, data = self.arm.model, self.arm.data
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T + self.rotor
        h = pin.rnea(model, data, q, v, np.zeros_like(q)) + self.friction(v)
        return np.linalg.solve(M, tau - h)


def _factors(name: str, value: Any, n: int) -> np.ndarray | None:
    if value is None:
        return None
    a = np.asarray(value, dtype=float).reshape(-1)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise SimulationError(f"{name} must be {n} finite numbers (one per joint), got {np.shape(value)}")
    return a


def rotor_matrix(arm: Arm, rotor: float, gear: float = GEAR_RATIO) -> np.ndarray:
    """The rotor matrix ``(n, n)`` of motor inertia ``rotor`` kg m² on every joint (module doc)."""
    n = arm.n
    if not rotor:
        return np.zeros((n, n))
    chain = chain_params(arm)
    if not isinstance(chain, ChainParams):
        return np.diag(np.full(n, gear * gear * rotor))
    R = np.zeros((n, n))
    for i in range(n):
        a = np.zeros(n)
        a[:i] = chain.sign[:i]
        a[i] = -gear * chain.sign[i]
        R += rotor * np.outer(a, a)
    return R


def plant(arm: Arm, change: PlantChange | None = None) -> Plant:
    """The plant of ``arm`` under ``change`` (module doc); None: the arm itself.

    Raises:
        SimulationError: a factor array of the wrong size, or a factor ≤ 0.
    """
    change = PlantChange() if change is None else change
    n = arm.n
    scales = {k: _factors(k, getattr(change, k), n) for k in ("mass", "lever", "inertia")}
    damping = _factors("damping", change.damping, n)
    coulomb = _factors("coulomb", change.coulomb, n)
    if not (np.isfinite(change.rotor) and change.rotor >= 0):
        raise SimulationError(f"rotor = {change.rotor}: the motor inertia must be a finite number >= 0 kg m²")
    for k, s in scales.items():
        if s is not None and np.any(s <= 0):
            raise SimulationError(f"{k} factors {s.tolist()}: every factor must be > 0")
    model = arm.model
    if any(s is not None for s in scales.values()):
        model = pin.Model(arm.model)
        for i in range(n):
            pi = np.array(model.inertias[i + 1].toDynamicParameters(), dtype=float)
            if scales["mass"] is not None:
                pi[0] *= scales["mass"][i]
            if scales["lever"] is not None:
                pi[1:4] *= scales["lever"][i]
            if scales["inertia"] is not None:  # about the joint axis only: I_O += (s − 1) (aᵀ I_O a) a aᵀ
                a = joint_axis(model, i + 1)
                if a is None:
                    raise SimulationError(f"joint {arm.joint_names[i]} has no fixed axis to scale the inertia about")
                xx, xy, yy, xz, yz, zz = pi[4:10]
                IO = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
                IO = IO + (scales["inertia"][i] - 1.0) * float(a @ IO @ a) * np.outer(a, a)
                pi[4:10] = IO[0, 0], IO[0, 1], IO[1, 1], IO[0, 2], IO[1, 2], IO[2, 2]
            inertia = pin.Inertia.FromDynamicParameters(pi)
            model.inertias[i + 1] = inertia
    D = np.array(arm.damping, dtype=float) + (0.0 if damping is None else damping)
    if model is not arm.model:
        model.damping[:] = D
        changed = replace(arm, model=model, damping=D)
    elif damping is not None:
        model = pin.Model(arm.model)
        model.damping[:] = D
        changed = replace(arm, model=model, damping=D)
    else:
        changed = arm
    cf = np.zeros(n) if coulomb is None else coulomb
    return Plant(changed, cf, rotor_matrix(arm, float(change.rotor)), change)
