"""Arm specification: the parameters of a serial n-link revolute arm, validated.

All values are SI: lengths in m, masses in kg, inertias in kg m², damping in N m s/rad,
Coulomb friction and effort in N m, angles in rad. Per-link/per-joint tuples have length n.
By default the arm is planar (z joint axes, links along x); ``axes`` and ``directions`` make
any spatial chain.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import PassiveJointError, SpecError

PLANES = ("horizontal", "vertical")
#: Gravity magnitude of a spec that does not say (m/s²): Pinocchio's default, along −z.
DEFAULT_GRAVITY = 9.81
#: Link lengths and masses the toolkit accepts (m, kg): outside them floating point loses the
#: physics (Pinocchio drops the COM of near-massless links; coal's distances lose their digits).
LENGTH_BOUNDS = (1e-4, 1e3)
MASS_BOUNDS = (1e-6, 1e6)
#: Most joints an arm may have. Pinocchio's ``Data`` holds third-order derivative tensors of
#: n³ doubles each (about 70 MB at 100 joints, 4 GB at 400), and an arm needs a few of them.
MAX_LINKS = 100
#: Largest principal moment of inertia of a link, kg m²: the heaviest and longest link allowed.
INERTIA_MAX = MASS_BOUNDS[1] * LENGTH_BOUNDS[1] ** 2
#: The unit vectors a joint axis or a link direction may be named by.
UNIT_VECTORS: dict[str, tuple[float, float, float]] = {
    "x": (1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),
    "z": (0.0, 0.0, 1.0),
    "-x": (-1.0, 0.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "-z": (0.0, 0.0, -1.0),
}
#: Default joint axis and link direction (in the joint's / link's own frame): the planar arm.
DEFAULT_AXIS = UNIT_VECTORS["z"]
DEFAULT_DIRECTION = UNIT_VECTORS["x"]


def _array(name: str, value: Any) -> np.ndarray:
    """``value`` as a 1-d float array; a SpecError (not a bare numpy error) if it is not numeric."""
    try:
        return np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise SpecError(f"{name} must be a number or a list of numbers, got {value!r}") from None


def _floats(name: str, value: Any, n: int) -> tuple[float, ...]:
    """Broadcast a scalar or a length-n sequence to a tuple of n finite floats."""
    arr = _array(name, value)
    if arr.ndim != 1 or arr.size not in (1, n):
        raise SpecError(f"{name} must be one value or {n} values (one per link), got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise SpecError(f"{name} must be finite, got {value!r}")
    return tuple(float(x) for x in np.broadcast_to(arr, (n,)))


def _unit_vector(name: str, value: Any, what: str) -> tuple[float, float, float]:
    """One direction given as a letter of ``UNIT_VECTORS`` or a non-zero finite 3-sequence, normalised."""
    allowed = f"{what} must be one of {', '.join(UNIT_VECTORS)} or a non-zero finite 3-vector"
    if isinstance(value, str):
        if value.strip().lower() not in UNIT_VECTORS:
            raise SpecError(f"{name} = {value!r}: {allowed}")
        return UNIT_VECTORS[value.strip().lower()]
    if not isinstance(value, (Sequence, np.ndarray)) or any(isinstance(x, (bool, np.bool_)) for x in value):
        raise SpecError(f"{name} = {value!r}: {allowed}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SpecError(f"{name} = {value!r}: {allowed}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise SpecError(f"{name} = {value!r}: {allowed}")
    scale = float(np.abs(arr).max())
    if scale == 0.0:
        raise SpecError(f"{name} = {value!r} is the zero vector: {allowed}")
    if abs(float(np.linalg.norm(arr)) - 1.0) > 1e-15:  # a unit vector stays as given: exact round trips
        arr = arr / scale  # (first to max |x| = 1: no overflow in the norm)
        arr = arr / np.linalg.norm(arr)
    return (float(arr[0]) + 0.0, float(arr[1]) + 0.0, float(arr[2]) + 0.0)  # + 0.0: no -0.0 in files


def _unit_vectors(
    name: str, value: Any, n: int, default: tuple[float, float, float], what: str
) -> tuple[tuple[float, float, float], ...]:
    """Per-joint/per-link unit vectors: one value (a letter or a 3-sequence) for all, or n of them."""
    if value is None:
        return (default,) * n
    if isinstance(value, np.ndarray):
        value = value.tolist()
    per = "joint" if name == "axes" else "link"
    numeric = (
        isinstance(value, Sequence)
        and not isinstance(value, str)
        and len(value) > 0
        and all(isinstance(x, numbers.Real) and not isinstance(x, bool) for x in value)
    )
    if isinstance(value, str) or numeric:  # one value for all
        return (_unit_vector(name, value, what),) * n
    if not isinstance(value, Sequence):
        raise SpecError(
            f"{name} = {value!r}: {what} must be one of {', '.join(UNIT_VECTORS)} or a non-zero "
            f"finite 3-vector, or a list of {n} of them (one per {per})"
        )
    if len(value) not in (1, n):
        raise SpecError(f"{name} must be one value or {n} values (one per {per}), got {len(value)}: {value!r}")
    out = tuple(_unit_vector(f"{name}[{i}]", item, what) for i, item in enumerate(value))
    return out * n if len(out) == 1 else out


def _inertia_tensor(name: str, value: Any) -> tuple[float, ...]:
    """An inertia given as izz alone or as (ixx, ixy, ixz, iyy, iyz, izz)."""
    arr = _array(name, value)
    if arr.size not in (1, 6):
        raise SpecError(f"{name} must be izz or (ixx, ixy, ixz, iyy, iyz, izz), got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise SpecError(f"{name} must be finite, got {value!r}")
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class ArmSpec:
    """A serial arm of n ≥ 2 revolute joints; by default planar (z axes, links along x).

    Frames: joint 1's frame is the base (turned by ``plane``); link i's frame is joint i's frame
    turned by q_i about ``axes[i]``; joint i+1's frame is link i's frame moved to the end of
    link i, ``lengths[i] * directions[i]`` (no turn), where the tip sits after the last link.

    Attributes:
        lengths: link lengths (n,), m, > 0.
        masses: link masses (n,), kg, > 0.
        coms: distance of each link's centre of mass from its joint along the link (n,), m,
            within [0, length]: the COM lies at ``coms[i] * directions[i]`` in link i's frame.
        inertias: per link, izz (kg m²) or the full tensor (ixx, ixy, ixz, iyy, iyz, izz) about
            the COM in the link's frame; ``None`` means a uniform rod. izz alone (or the rod's
            m l²/12) is the moment about the two axes normal to the link, and the moment about
            the link is m r²/2 with r the link radius (at most 2 izz); for links along x that is
            ixx = m r²/2, iyy = izz; other ``directions`` turn the tensor with the link. After
            construction each entry is the full tensor in the link's frame. Principal moments
            must be > 0, at most ``INERTIA_MAX`` and meet the triangle inequality.
        passive: 0-based indices of the passive (unactuated) joints; at least one joint active.
        damping: viscous joint damping (n,), N m s/rad, ≥ 0.
        friction: Coulomb joint friction (n,), N m, ≥ 0.
        lower, upper: joint position limits (n,), rad (metadata: simulation does not enforce).
        effort: torque limit of each active joint (n,), N m, > 0 (passive joints get 0).
        velocity: joint velocity limit (n,), rad/s (metadata).
        plane: the base orientation. ``"horizontal"``: the base frame is the world frame,
            gravity along −z (for the default z axes normal to the plane of motion, no effect:
            the paper's case). ``"vertical"``: the base is turned +90° about x, so gravity is −g
            along the base's y axis (for the default arm: in the plane; q = 0 is horizontal).
        gravity: magnitude of gravity, m/s².
        radius: link radius for the capsule collision shape and the visuals (n,), m, > 0.
        name: robot name written into the URDF.
        axes: the axis of each joint in its own frame: per joint a 3-vector or one of
            ``"x", "y", "z", "-x", "-y", "-z"``; one value for all. Normalised to unit tuples
            (n, 3); ``None`` means all z (0, 0, 1), the planar arm.
        directions: the direction of each link in its own frame, given like ``axes``;
            ``None`` means all x (1, 0, 0). Unit tuples (n, 3) after construction.
    """

    # what the constructor takes (sequences or one value for all links); each is a tuple after it
    lengths: Sequence[float]
    masses: Sequence[float]
    coms: Sequence[float]
    passive: Sequence[Any]  # names or indices; 0-based indices (ints) after construction
    inertias: Any = None
    damping: Sequence[float] | float | None = None
    friction: Sequence[float] | float | None = None
    lower: Sequence[float] | float | None = None
    upper: Sequence[float] | float | None = None
    effort: Sequence[float] | float | None = None
    velocity: Sequence[float] | float | None = None
    plane: str = "horizontal"
    gravity: float = DEFAULT_GRAVITY
    radius: Sequence[float] | float | None = None
    name: str = "arm"
    axes: Any = None  # letters or 3-vectors; a tuple of n unit 3-tuples after construction
    directions: Any = None  # as axes

    def __post_init__(self) -> None:
        n = max(_array(key, getattr(self, key)).size for key in ("lengths", "masses", "coms"))
        if n < 2:
            raise SpecError(f"an arm needs n >= 2 links, got n = {n}")
        if n > MAX_LINKS:
            raise SpecError(
                f"n = {n} links: at most {MAX_LINKS} are allowed (spec.MAX_LINKS; Pinocchio's data "
                "grows as n³: about 70 MB at 100 joints, 4 GB at 400)"
            )
        s = object.__setattr__
        s(self, "lengths", _floats("lengths", self.lengths, n))
        s(self, "masses", _floats("masses", self.masses, n))
        s(self, "coms", _floats("coms", self.coms, n))
        for key, default in (
            ("damping", 0.0),
            ("friction", 0.0),
            ("lower", -math.pi),
            ("upper", math.pi),
            ("effort", 10.0),
            ("velocity", 10.0),
            ("radius", 0.01),
        ):
            value = getattr(self, key)
            s(self, key, _floats(key, default if value is None else value, n))
        for i, (length, mass, com) in enumerate(zip(self.lengths, self.masses, self.coms, strict=True)):
            if not LENGTH_BOUNDS[0] <= length <= LENGTH_BOUNDS[1]:
                raise SpecError(
                    f"lengths[{i}] = {length} m: link lengths must be in {LENGTH_BOUNDS[0]:g}"
                    f"..{LENGTH_BOUNDS[1]:g} m (where coal's distances and the dynamics stay meaningful)"
                )
            if not MASS_BOUNDS[0] <= mass <= MASS_BOUNDS[1]:
                raise SpecError(
                    f"masses[{i}] = {mass} kg: link masses must be in {MASS_BOUNDS[0]:g}"
                    f"..{MASS_BOUNDS[1]:g} kg (Pinocchio drops the COM of lighter links)"
                )
            if not 0.0 <= com <= length:
                raise SpecError(f"coms[{i}] = {com} m lies outside link {i + 1} (allowed: 0 to {length} m)")
        for key in ("damping", "friction"):
            bad = [i for i, x in enumerate(getattr(self, key)) if x < 0]
            if bad:
                raise SpecError(f"{key}[{bad[0]}] = {getattr(self, key)[bad[0]]}: must be >= 0")
        for i, (lo, hi) in enumerate(zip(self.per_link("lower"), self.per_link("upper"), strict=True)):
            if not lo < hi:
                raise SpecError(f"joint {i + 1}: lower limit {lo} must be < upper limit {hi}")
        for key in ("velocity", "radius"):
            bad = [i for i, x in enumerate(getattr(self, key)) if x <= 0]
            if bad:
                raise SpecError(f"{key}[{bad[0]}] = {getattr(self, key)[bad[0]]}: must be > 0")
        s(self, "passive", _passive_indices(self.passive, n))
        effort = self.per_link("effort")
        bad = [i for i in range(n) if i not in self.passive and effort[i] <= 0]
        if bad:
            raise SpecError(
                f"effort[{bad[0]}] = {effort[bad[0]]} N m for active joint{bad[0] + 1}: "
                "active joints need an effort limit > 0"
            )
        s(self, "axes", _unit_vectors("axes", self.axes, n, DEFAULT_AXIS, "a joint axis"))
        s(self, "directions", _unit_vectors("directions", self.directions, n, DEFAULT_DIRECTION, "a link direction"))
        s(self, "inertias", self._resolve_inertias(n))
        if self.plane not in PLANES:
            raise SpecError(f"plane = {self.plane!r}; allowed: {', '.join(PLANES)}")
        gravity = _array("gravity", self.gravity)
        if gravity.size != 1 or not (math.isfinite(gravity[0]) and gravity[0] >= 0):
            raise SpecError(f"gravity = {self.gravity!r}: must be one finite value >= 0 (m/s²)")
        s(self, "gravity", float(gravity[0]))
        if not self.name or not str(self.name).replace("_", "").replace("-", "").isalnum():
            raise SpecError(f"name = {self.name!r}: use letters, digits, '-' and '_'")

    def __repr__(self) -> str:
        def values(key: str, unit: str) -> str:
            xs = getattr(self, key)
            if len(set(xs)) == 1:
                return f"{xs[0]:g} {unit}"
            return f"({', '.join(f'{x:g}' for x in xs[:4])}{', ...' if len(xs) > 4 else ''}) {unit}"

        passive = repr(self.passive) if len(self.passive) <= 6 else f"{len(self.passive)} of {self.n}"
        default = all(a == DEFAULT_AXIS for a in self.axes) and all(d == DEFAULT_DIRECTION for d in self.directions)
        return (
            f"ArmSpec({self.name!r}, n={self.n}, passive={passive}, lengths={values('lengths', 'm')}, "
            f"masses={values('masses', 'kg')}, {self.plane if default else 'spatial'}, gravity={self.gravity:g} m/s²)"
        )

    def per_link(self, key: str) -> tuple[float, ...]:
        """A per-link field after ``__post_init__`` (a tuple of n floats)."""
        return tuple(getattr(self, key))

    def _resolve_inertias(self, n: int) -> tuple[tuple[float, ...], ...]:
        if self.inertias is None:
            raw: Sequence[Any] = [None] * n
        else:
            raw = list(self.inertias) if not np.isscalar(self.inertias) else [self.inertias] * n
            if len(raw) == 1:
                raw = raw * n
            if len(raw) != n:
                raise SpecError(f"inertias must have {n} entries (one per link), got {len(raw)}")
        out = []
        for i, value in enumerate(raw):
            m, length, r = self.masses[i], self.lengths[i], self.per_link("radius")[i]
            rod = m * length**2 / 12.0
            given = None if value is None else _inertia_tensor(f"inertias[{i}]", value)
            if given is None or len(given) == 1:
                izz = rod if given is None else given[0]
                # axial moment m r²/2, capped at 2 izz where a squat link would break the triangle inequality
                axial = min(m * r**2 / 2.0, 2.0 * izz)
                full: tuple[float, ...] = _rod_tensor(izz, axial, self.directions[i])
            else:
                full = given
            tensor = np.array([[full[0], full[1], full[2]], [full[1], full[3], full[4]], [full[2], full[4], full[5]]])
            eig = np.linalg.eigvalsh(tensor)
            if eig[0] <= 0:
                raise SpecError(
                    f"inertias[{i}] = {value!r} gives a tensor that is not positive definite "
                    f"(eigenvalues {eig.round(12).tolist()}); all eigenvalues must be > 0"
                )
            if eig[2] > INERTIA_MAX:
                raise SpecError(
                    f"inertias[{i}] = {value!r}: principal moment {eig[2]:g} kg m² exceeds "
                    f"{INERTIA_MAX:g} kg m² (the heaviest, longest link allowed)"
                )
            if eig[2] > (eig[0] + eig[1]) * (1 + 1e-9):
                raise SpecError(
                    f"inertias[{i}] = {value!r}: principal moments {eig.round(12).tolist()} kg m² break the "
                    "triangle inequality (each must be <= the sum of the other two for a real rigid body)"
                )
            out.append(tuple(float(x) for x in full))
        return tuple(out)

    @property
    def n(self) -> int:
        """Number of links (= joints)."""
        return len(self.lengths)

    @property
    def active(self) -> tuple[int, ...]:
        """0-based indices of the actuated joints."""
        return tuple(i for i in range(self.n) if i not in self.passive)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(f"joint{i + 1}" for i in range(self.n))

    @classmethod
    def uniform(
        cls,
        n: int,
        passive: Sequence[int | str],
        length: float = 0.3,
        mass: float = 0.3,
        com: float | None = None,
        **kwargs: Any,
    ) -> ArmSpec:
        """An arm of n identical links (COM at mid-link unless given)."""
        integral = isinstance(n, numbers.Real) and not isinstance(n, bool) and float(n).is_integer()
        if not integral or n < 2:
            raise SpecError(f"an arm needs an integer n >= 2 links, got n = {n!r}")
        n = int(n)
        return cls(
            lengths=(length,) * n,
            masses=(mass,) * n,
            coms=(length / 2.0 if com is None else com,) * n,
            passive=passive,  # type: ignore[arg-type]  # resolved to indices in __post_init__
            **kwargs,
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict that ``from_dict`` turns back into an equal spec (``axes`` and
        ``directions`` only when they differ from the defaults: old spec files stay as they were)."""
        d = dataclasses.asdict(self)
        d["inertias"] = [list(x) for x in self.inertias]  # type: ignore[union-attr]
        for key, default in (("axes", DEFAULT_AXIS), ("directions", DEFAULT_DIRECTION)):
            if all(v == default for v in getattr(self, key)):
                del d[key]
            else:
                d[key] = [list(v) for v in getattr(self, key)]
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ArmSpec:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise SpecError(f"unknown spec keys {unknown}; allowed: {sorted(known)}")
        missing = sorted({"lengths", "masses", "coms", "passive"} - set(data))
        if missing:
            raise SpecError(f"spec is missing required keys {missing}")
        return cls(**dict(data))

    def save(self, path: str | Path) -> None:
        body = ",\n".join(f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in self.to_dict().items())
        Path(path).write_text("{\n" + body + "\n}\n")

    @classmethod
    def load(cls, path: str | Path) -> ArmSpec:
        try:
            data = json.loads(Path(path).read_text())
        except json.JSONDecodeError as exc:
            raise SpecError(f"spec file {str(path)!r} is not valid JSON: {exc}") from None
        if not isinstance(data, Mapping):
            raise SpecError(f"spec file {str(path)!r} must hold a JSON object, got {type(data).__name__}")
        return cls.from_dict(data)


def _rod_tensor(transverse: float, axial: float, direction: Sequence[float]) -> tuple[float, ...]:
    """(ixx, ixy, ixz, iyy, iyz, izz) of a body with ``axial`` about the unit ``direction`` and
    ``transverse`` about every axis normal to it: transverse (1 − d dᵀ) + axial d dᵀ.
    (Written so that a direction along x gives exactly (axial, 0, 0, transverse, 0, transverse).)"""
    d = np.asarray(direction, dtype=float)
    dd = np.outer(d, d)
    t = transverse * (np.eye(3) - dd) + axial * dd
    return tuple(float(x) + 0.0 for x in (t[0, 0], t[0, 1], t[0, 2], t[1, 1], t[1, 2], t[2, 2]))


def resolve_joints(passive: Any, names: Sequence[str]) -> tuple[int, ...]:
    """Sorted 0-based indices of joints given as names or 0-based indices (a single one too).

    Raises:
        PassiveJointError: unknown name, index out of range, duplicate, or a non-joint value.
    """
    single = isinstance(passive, (str, int, np.integer)) or not isinstance(passive, Iterable)
    items = [passive] if single else list(passive)
    out: list[int] = []
    for item in items:
        if isinstance(item, str):
            if item not in names:
                raise PassiveJointError(f"unknown passive joint {item!r}; valid names: {', '.join(names)}")
            idx = list(names).index(item)
        elif isinstance(item, (int, np.integer)) and not isinstance(item, bool):
            idx = int(item)
            if not 0 <= idx < len(names):
                raise PassiveJointError(
                    f"passive joint index {idx} out of range; allowed 0..{len(names) - 1} ({', '.join(names)})"
                )
        else:
            raise PassiveJointError(f"passive joint {item!r} must be a joint name or a 0-based index")
        if idx in out:
            raise PassiveJointError(f"passive joint {item!r} is listed twice")
        out.append(idx)
    return tuple(sorted(out))


def _passive_indices(passive: Any, n: int) -> tuple[int, ...]:
    """Passive joints of an n-link spec: ``resolve_joints`` plus at least one passive and one active."""
    out = resolve_joints(passive, [f"joint{i + 1}" for i in range(n)])
    if not out:
        raise PassiveJointError("an underactuated arm needs at least one passive joint; got none")
    if len(out) >= n:
        raise PassiveJointError(f"all {n} joints are passive; at least one joint must be active")
    return out
