"""``Arm``: a Pinocchio model of a serial revolute arm with its active/passive split.

Pinocchio is the source of truth for the dynamics: M(q) from CRBA, h(q, v) from RNEA with zero
acceleration (Coriolis, centrifugal and gravity), forward dynamics from ABA. Joint viscous
damping and Coulomb friction, which Pinocchio parses from the URDF but does not apply, are added
here: h(q, v) = RNEA(q, v, 0) + D v + F sign(v).

Batched arguments carry the batch on the leading axis: ``q`` is ``(n,)`` or ``(B, n)``.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import PassiveJointError, ResourceNotFound, SimulationError, URDFError
from .export import default_tip, model_urdf
from .meshes import geometry_error
from .spec import MAX_LINKS, ArmSpec, resolve_joints
from .urdf import ParsedURDF, generate_urdf, is_file, parse_urdf, short_repr, spec_beside

_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")


@dataclass(frozen=True, eq=False)
class Arm:
    """A serial chain of n revolute joints, m of them actuated.

    Build one with ``Arm.from_urdf`` or ``Arm.from_spec``; ``underactuated.robots.load`` gives
    the shipped arms. The Pinocchio ``model`` is constant; ``data`` is scratch space, so one
    ``Arm`` must not be used from several threads at once.

    Attributes:
        name: robot name.
        model: Pinocchio model (nq = nv = n).
        collision_model: Pinocchio/coal collision geometry.
        visual_model: Pinocchio visual geometry.
        passive: 0-based indices of the passive joints (τ = 0 there).
        joint_names: joint names in chain order.
        damping: viscous damping per joint (n,), N m s/rad.
        friction: Coulomb friction per joint (n,), N m.
        tip_frame: name of the end-effector frame.
        urdf: the URDF text the model was built from (``from_pinocchio``: written from the model).
        spec: the generating spec, for generated arms; None otherwise.
        passive_source: how the split was found (``"argument"`` or ``"urdf"``).
        gravity_source: where the gravity of ``model`` came from: ``"argument"`` (given to the
            loader or by a scenario), ``"spec"`` (the generating spec, or ``NAME.json`` beside
            ``NAME.urdf``), ``"pinocchio model"`` (``from_pinocchio``) or ``"default"`` (the
            URDF holds none: Pinocchio's 9.81 m/s² along −z).
        urdf_error: for an arm without a URDF (``urdf == ""``), why none could be written.
    """

    name: str
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel
    passive: tuple[int, ...]
    joint_names: tuple[str, ...]
    damping: np.ndarray
    friction: np.ndarray
    tip_frame: str
    urdf: str
    spec: ArmSpec | None = None
    passive_source: str = "urdf"
    gravity_source: str = "default"
    package_dirs: tuple[str, ...] = ()  # where its package:// meshes were found (absolute)
    urdf_error: str = ""
    data: pin.Data = field(init=False, repr=False)
    plane_frame: pin.SE3 | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.model.nv > MAX_LINKS:  # before Pinocchio's data, which grows as nv³
            raise URDFError(f"the model has {self.model.nv} joints; at most {MAX_LINKS} are allowed (spec.MAX_LINKS)")
        object.__setattr__(self, "data", self.model.createData())
        object.__setattr__(self, "plane_frame", _plane_frame(self.model))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        source: str | Path,
        passive: Sequence[str | int] | None = None,
        tip: str | None = None,
        package_dirs: Sequence[str | Path] | None = None,
        gravity: float | Sequence[float] | None = None,
    ) -> Arm:
        """Load an arm from a URDF path, a ``robots/`` registry name, or URDF XML text.

        Args:
            source: a file path, a registry name (see ``underactuated.robots.names()``) or XML.
            passive: passive joints as names or 0-based chain indices; wins over the URDF.
                Without it, joints with ``effort="0"`` (or with no ``<transmission>`` where
                other joints have one) are passive.
            tip: end-effector frame; default ``tip`` if present, else the last frame.
            package_dirs: folders for ``package://`` mesh paths (default: the URDF's folder
                and its parents).
            gravity: the world gravity vector (3,) in m/s², or its magnitude along −z. Default:
                what the arm was declared with, which a URDF cannot hold: the spec beside a
                generated file (``NAME.json`` next to ``NAME.urdf`` that regenerates it, as for
                every shipped robot), else Pinocchio's 9.81 m/s² along −z (``gravity_source``
                says which).

        Raises:
            URDFError: missing file, malformed URDF, or not a serial revolute chain.
            PassiveJointError: bad or missing passive joints.
        """
        if not isinstance(source, (str, Path)):
            raise URDFError(f"source = {source!r}: give a URDF file path, URDF XML text or a shipped robot name")
        text = str(source).lstrip("\ufeff")
        if isinstance(source, str) and not text.lstrip().startswith("<") and not is_file(Path(text)):
            from .._resources import robot_names, robot_urdf_path

            try:
                shipped = robot_names()
            except ResourceNotFound:  # no robots folder: the source can only be a path
                shipped = []
            if text in shipped:
                source = robot_urdf_path(text)
            else:
                raise URDFError(
                    f"URDF {short_repr(text)} is neither a file, nor URDF XML text, nor a shipped robot name "
                    f"(shipped: {', '.join(shipped) or 'none found'})"
                )
        parsed = parse_urdf(source)
        if gravity is not None:
            return cls._from_parsed(parsed, passive, tip, package_dirs, gravity, spec=None, gravity_source="argument")
        declared = spec_beside(parsed)
        if declared is not None:
            return cls._from_parsed(
                parsed, passive, tip, package_dirs, declared.gravity, spec=declared, gravity_source="spec"
            )
        return cls._from_parsed(parsed, passive, tip, package_dirs, None, spec=None)

    @classmethod
    def from_spec(cls, spec: ArmSpec) -> Arm:
        """Generate the URDF of ``spec`` and load it."""
        parsed = parse_urdf(generate_urdf(spec))
        return cls._from_parsed(parsed, None, "tip", None, spec.gravity, spec=spec, gravity_source="spec")

    @classmethod
    def from_example_robot_data(cls, name: str, passive: Sequence[str | int] | None = None, **kw: Any) -> Arm:
        """Load a robot shipped by ``example-robot-data`` (e.g. ``double_pendulum``, ``ur5``)."""
        from example_robot_data.robots_loader import ROBOTS

        from ..exceptions import UnknownName

        if name not in ROBOTS:
            raise UnknownName("example-robot-data robot", name, ROBOTS)
        loader = ROBOTS[name]()
        root = Path(loader.model_path)
        urdf = root / loader.path / loader.urdf_subpath / loader.urdf_filename
        dirs = [str(root.resolve()), *(str(p) for p in list(root.resolve().parents)[:2])]
        return cls.from_urdf(urdf, passive=passive, package_dirs=dirs, **kw)

    @classmethod
    def from_pinocchio(
        cls,
        model: Any,
        collision_model: Any = None,
        visual_model: Any = None,
        *,
        passive: Sequence[str | int],
        tip: str | None = None,
        name: str | None = None,
    ) -> Arm:
        """An arm from an existing Pinocchio model (or a ``pinocchio.RobotWrapper``, whose models
        are used), with its passive joints given by name or index. The models are copied; joints
        without a frame get one (``frame_positions`` measures joint frames).

        Its URDF is written from the models (``robot.export.model_urdf``: tree, inertias, limits,
        damping, friction, passive split, frames, geometry) and checked by building it back, so
        its runs save, load and polish like any other; its gravity, which no URDF holds, stays
        with the arm and is recorded with its runs. A model no URDF can hold (e.g. a cone, or a
        mesh without a file, in its geometry; armature) still simulates and draws, but its
        ``urdf`` is empty, ``urdf_error`` says why, and ``Scenario(robot=arm)`` refuses it.
        """
        if hasattr(model, "model") and hasattr(model, "collision_model"):  # a RobotWrapper
            collision_model = model.collision_model if collision_model is None else collision_model
            visual_model = model.visual_model if visual_model is None else visual_model
            model = model.model
        if not isinstance(model, pin.Model):
            raise URDFError(f"model = {short_repr(repr(model))}: a pinocchio.Model or a RobotWrapper")
        names = tuple(model.names[1:])
        kinds = [j.shortname() for j in model.joints[1:]]
        if model.nq != model.nv or any(k not in _REVOLUTE for k in kinds):
            raise URDFError(f"not a chain of 1-DoF revolute joints: Pinocchio joint types {kinds}")
        if list(model.parents[1:]) != list(range(model.njoints - 1)):
            raise URDFError(
                f"not a serial chain: joint parents {list(model.parents[1:])} (each joint's parent must "
                "be the one before it)"
            )
        split = resolve_joints(passive, names)
        if not split:
            raise PassiveJointError(f"passive={passive!r} names no joint of {list(names)}")
        if len(split) >= len(names):
            raise PassiveJointError(f"all joints {list(names)} would be passive; at least one must be active")
        model = pin.Model(model)
        geoms = [pin.GeometryModel() if g is None else g.copy() for g in (collision_model, visual_model)]
        frames = [f.name for f in model.frames]
        if tip is None:
            tip = default_tip(frames)
        elif tip not in frames:
            from ..exceptions import UnknownName

            raise UnknownName("tip frame", tip, frames)
        for j in (j for j, joint in enumerate(names, 1) if not model.existFrame(joint, pin.FrameType.JOINT)):
            model.addJointFrame(j)
        robot, passive_names = name or model.name or "arm", [names[i] for i in split]
        try:
            urdf, why = model_urdf(model, geoms[0], geoms[1], name=robot, passive=passive_names, tip=tip), ""
        except URDFError as exc:
            urdf, why = "", str(exc)
        return cls(
            name=robot,
            model=model,
            collision_model=geoms[0],
            visual_model=geoms[1],
            passive=split,
            joint_names=names,
            damping=np.array(model.damping, dtype=float).copy(),
            friction=np.array(model.friction, dtype=float).copy(),
            tip_frame=tip,
            urdf=urdf,
            passive_source="argument",
            gravity_source="pinocchio model",
            urdf_error=why,
        )

    @classmethod
    def _from_parsed(
        cls,
        parsed: ParsedURDF,
        passive: Sequence[str | int] | None,
        tip: str | None,
        package_dirs: Sequence[str | Path] | None,
        gravity: float | Sequence[float] | None,
        spec: ArmSpec | None,
        gravity_source: str = "default",
    ) -> Arm:
        names = tuple(j.name for j in parsed.joints)
        if passive is None:
            split, source = resolve_joints(parsed.detected_passive, names), "urdf"
            if not split:
                raise PassiveJointError(
                    'the URDF marks no joint as passive (effort="0" or no <transmission>); '
                    f"declare them with passive=[...] from {list(names)} or indices 0..{len(names) - 1}"
                )
        else:
            split, source = resolve_joints(passive, names), "argument"
            if not split:
                raise PassiveJointError(
                    f"passive={passive!r} names no joint; an underactuated arm needs at least one "
                    f"passive joint from {list(names)} or indices 0..{len(names) - 1}"
                )
        if len(split) >= len(names):
            raise PassiveJointError(
                f"all joints {list(names)} would be passive; at least one must be active "
                + ('(the URDF gives every joint effort="0": pass passive=[...])' if source == "urdf" else "")
            )
        try:
            model = pin.buildModelFromXML(parsed.xml)
        except Exception as exc:
            raise URDFError(f"Pinocchio cannot build a model from this URDF: {exc}") from exc
        kinds = [j.shortname() for j in model.joints[1:]]
        if model.nq != model.nv or any(k not in _REVOLUTE for k in kinds):
            raise URDFError(f"not a chain of 1-DoF revolute joints: Pinocchio joint types {kinds}")
        if tuple(model.names[1:]) != names:
            raise URDFError(f"joint order differs between parsers: {list(model.names[1:])} vs {list(names)}")
        dirs = [str(p) for p in (package_dirs or [])]
        if parsed.base_dir is not None and not dirs:
            dirs = [str(parsed.base_dir), *(str(p) for p in list(parsed.base_dir.parents)[:3])]
        try:
            collision, visual = (
                pin.buildGeomFromUrdfString(model, parsed.xml, kind, package_dirs=dirs)
                for kind in (pin.GeometryType.COLLISION, pin.GeometryType.VISUAL)
            )
        except Exception as exc:  # a mesh missing or unreadable: one line, its path and what to do
            raise geometry_error(exc, dirs, bool(package_dirs)) from exc
        if gravity is not None:
            model.gravity.linear = gravity_vector(gravity)
        frames = [f.name for f in model.frames]
        if tip is None:
            tip = default_tip(frames)
        elif tip not in frames:
            from ..exceptions import UnknownName

            raise UnknownName("tip frame", tip, frames)
        return cls(
            name=parsed.robot.name,
            model=model,
            collision_model=collision,
            visual_model=visual,
            passive=split,
            joint_names=names,
            damping=np.array(model.damping, dtype=float).copy(),
            friction=np.array(model.friction, dtype=float).copy(),
            tip_frame=tip,
            urdf=parsed.xml,
            spec=spec,
            passive_source=source,
            gravity_source=gravity_source,
            package_dirs=tuple(str(Path(d).resolve()) for d in dirs),
        )

    def __repr__(self) -> str:
        passive = repr(tuple(self.joint_names[i] for i in self.passive))
        shown = passive if len(passive) <= 50 else f"{len(self.passive)} of {self.n}"
        name = self.name if len(self.name) <= 40 else self.name[:37] + "..."
        kind = "planar" if self.planar else "spatial"
        return f"Arm({name!r}, n={self.n}, passive={shown}, {kind}, gravity={_gravity_text(self.gravity)})"

    def _repr_html_(self) -> str:
        """The joints as a table (notebooks): name, active or passive, limits."""
        m, cells = self.model, "".join
        head = ("", "joint", "", "lower (rad)", "upper (rad)", "velocity (rad/s)", "effort (N m)")
        rows = [
            (str(i), html.escape(joint), "passive" if i in self.passive else "active")
            + tuple(f"{x[i]:.4g}" for x in (m.lowerPositionLimit, m.upperPositionLimit, m.velocityLimit, m.effortLimit))
            for i, joint in enumerate(self.joint_names)
        ]
        body = cells(f"<tr>{cells(f'<td>{c}</td>' for c in row)}</tr>" for row in rows)
        top = cells(f"<th>{h}</th>" for h in head)
        return f"<table><caption>{html.escape(repr(self))}</caption><tr>{top}</tr>{body}</table>"

    # ------------------------------------------------------------------ properties
    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.model.nv)

    @property
    def active(self) -> tuple[int, ...]:
        """0-based indices of the actuated joints."""
        return tuple(i for i in range(self.n) if i not in self.passive)

    @property
    def n_psc(self) -> int:
        """Number of partly stable controllers, C(n, m)."""
        return math.comb(self.n, len(self.active))

    @property
    def planar(self) -> bool:
        """True if every joint axis is normal to one plane (the arm moves in it)."""
        return self.plane_frame is not None

    @property
    def gravity(self) -> np.ndarray:
        """The gravity vector of the model in the world frame (3,), m/s² (a copy)."""
        return np.array(self.model.gravity.linear, dtype=float)

    @property
    def gravity_in_plane(self) -> bool:
        """True if gravity has a component in the plane of motion (or the arm is not planar)."""
        g = np.asarray(self.model.gravity.linear)
        if self.plane_frame is None:
            return bool(np.linalg.norm(g) > 0)
        normal = self.plane_frame.rotation[:, 2]
        return bool(np.linalg.norm(g - normal * (normal @ g)) > 1e-12)

    def facts(self) -> dict[str, Any]:
        """What a run's arm must be when it is built again (``result.json["robot"]["model"]``):
        gravity (3,) m/s², passive joint names, position (rad), velocity (rad/s) and effort
        (N m) limits, damping (N m s/rad) and Coulomb friction (N m) per joint, as plain lists
        (an unbounded limit as None)."""
        m = self.model

        def plain(values: Any) -> list[float | None]:  # JSON has no inf: an unbounded limit is null
            return [float(x) if math.isfinite(x) else None for x in np.asarray(values, dtype=float)]

        return {
            "gravity": plain(self.gravity),
            "passive": [self.joint_names[i] for i in self.passive],
            "lower": plain(m.lowerPositionLimit),
            "upper": plain(m.upperPositionLimit),
            "velocity": plain(m.velocityLimit),
            "effort": plain(m.effortLimit),
            "damping": plain(self.damping),
            "friction": plain(self.friction),
        }

    # ------------------------------------------------------------------ dynamics
    def _states(self, *arrays: np.ndarray) -> tuple[tuple[np.ndarray, ...], bool]:
        out, batched = [], None
        for a in arrays:
            a = np.asarray(a, dtype=float)
            if a.shape[-1:] != (self.n,) or a.ndim not in (1, 2):
                raise SimulationError(f"expected shape ({self.n},) or (B, {self.n}), got {a.shape}")
            if batched is None:
                batched = a.ndim == 2
            elif batched != (a.ndim == 2):
                raise SimulationError("mix of single and batched arguments")
            out.append(np.atleast_2d(a))
        if len({a.shape[0] for a in out}) > 1:
            raise SimulationError(f"batch sizes differ: {[a.shape for a in out]}")
        return tuple(out), bool(batched)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) by CRBA: ``(n,)``→``(n, n)``, ``(B, n)``→``(B, n, n)``, kg m²."""
        (qs,), batched = self._states(q)
        out = np.empty((qs.shape[0], self.n, self.n))
        for b, qb in enumerate(qs):
            M = pin.crba(self.model, self.data, qb)
            out[b] = np.triu(M) + np.triu(M, 1).T
        return out if batched else out[0]

    def joint_friction(self, v: np.ndarray) -> np.ndarray:
        """Joint friction torque D v + F sign(v), same shape as v, N m."""
        v = np.asarray(v, dtype=float)
        return self.damping * v + self.friction * np.sign(v)

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """h(q, v) = RNEA(q, v, 0) + joint friction: ``(n,)`` or ``(B, n)``, N m."""
        (qs, vs), batched = self._states(q, v)
        zero = np.zeros(self.n)
        out = np.empty_like(qs)
        for b in range(qs.shape[0]):
            out[b] = pin.rnea(self.model, self.data, qs[b], vs[b], zero)
        out += self.joint_friction(vs)
        return out if batched else out[0]

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ from M q̈ + h = τ by ABA (friction included): ``(n,)`` or ``(B, n)``, rad/s²."""
        (qs, vs, ts), batched = self._states(q, v, tau)
        out = np.empty_like(qs)
        eff = ts - self.joint_friction(vs)
        for b in range(qs.shape[0]):
            out[b] = pin.aba(self.model, self.data, qs[b], vs[b], eff[b])
        return out if batched else out[0]

    # ------------------------------------------------------------------ kinematics
    def frame_positions(self, q: np.ndarray, frames: Sequence[str] | None = None) -> np.ndarray:
        """World positions of frames ``(…, F, 3)`` (default: each joint, then the tip), m."""
        (qs,), batched = self._states(q)
        ids = [self.model.getFrameId(f) for f in (frames or [*self.joint_names, self.tip_frame])]
        out = np.empty((qs.shape[0], len(ids), 3))
        for b, qb in enumerate(qs):
            pin.framesForwardKinematics(self.model, self.data, qb)
            for k, fid in enumerate(ids):
                out[b, k] = self.data.oMf[fid].translation
        return out if batched else out[0]

    def plane_coordinates(self, points: np.ndarray) -> np.ndarray:
        """World points ``(…, 3)`` in the plane frame ``(…, 3)``: the in-plane x, y and the
        coordinate along the joint axes, m (planar arms; the one plane projection)."""
        if self.plane_frame is None:
            raise SimulationError(f"{self.name}: the joint axes are not parallel, there is no plane of motion")
        R, p = self.plane_frame.rotation, self.plane_frame.translation
        return (np.asarray(points) - p) @ R

    def to_plane(self, points: np.ndarray) -> np.ndarray:
        """World points ``(…, 3)`` in plane coordinates ``(…, 2)`` (planar arms), or unchanged."""
        if self.plane_frame is None:
            return np.asarray(points)
        return self.plane_coordinates(points)[..., :2]

    def from_plane_coordinates(self, points: np.ndarray) -> np.ndarray:
        """The inverse of ``plane_coordinates``: plane-frame points ``(…, 3)`` in the world, m."""
        if self.plane_frame is None:
            raise SimulationError(f"{self.name}: the joint axes are not parallel, there is no plane of motion")
        return np.asarray(points, dtype=float) @ self.plane_frame.rotation.T + self.plane_frame.translation

    def from_plane(self, points: np.ndarray) -> np.ndarray:
        """Plane coordinates ``(…, 2)`` to world points ``(…, 3)`` (planar arms; world points
        ``(…, 3)`` and spatial arms' points pass unchanged)."""
        pts = np.asarray(points, dtype=float)
        if self.plane_frame is None or pts.shape[-1] == 3:
            return pts
        return self.from_plane_coordinates(np.concatenate([pts, np.zeros(pts.shape[:-1] + (1,))], axis=-1))

    def tip_position(self, q: np.ndarray) -> np.ndarray:
        """Tip position: ``(…, 2)`` in plane coordinates for planar arms, else ``(…, 3)``, m."""
        return self.to_plane(self.frame_positions(q, [self.tip_frame])[..., 0, :])

    def describe(self) -> str:
        """A human-readable summary: joints, split, masses, number of PSCs."""
        masses = [self.model.inertias[i + 1].mass for i in range(self.n)]
        lines = [f"robot: {self.name}  (n = {self.n} joints, m = {len(self.active)} active)"]
        for i, name in enumerate(self.joint_names):
            kind = "passive" if i in self.passive else "active"
            lines.append(
                f"  [{i}] {name:<24} {kind:<8} link mass {masses[i]:.4g} kg  "
                f"damping {self.damping[i]:.3g}  friction {self.friction[i]:.3g}"
            )
        lines.append(f"active:  {[self.joint_names[i] for i in self.active]}")
        lines.append(f"passive: {[self.joint_names[i] for i in self.passive]}  (from {self.passive_source})")
        lines.append(f"total mass: {sum(masses):.4g} kg")
        g = self.gravity
        lines.append(
            f"gravity: [{', '.join(f'{x:.6g}' for x in g)}] m/s² (|g| = {np.linalg.norm(g):.6g}; "
            f"from {GRAVITY_SOURCES.get(self.gravity_source, self.gravity_source)})"
        )
        where = "in" if self.gravity_in_plane else "normal to"
        lines.append(f"plane: planar, gravity {where} the plane" if self.planar else "plane: spatial")
        lines.append(f"partly stable controllers: C({self.n}, {len(self.active)}) = {self.n_psc}")
        return "\n".join(lines)


#: Largest gravity magnitude an arm may be given, m/s² (about 100 g).
GRAVITY_MAX = 1000.0
#: What ``Arm.gravity_source`` values mean (``describe``, ``underactuated info``).
GRAVITY_SOURCES = {
    "argument": "the loader's gravity argument or the scenario's gravity key",
    "spec": "the arm's spec (for a URDF file: the NAME.json beside it)",
    "pinocchio model": "the Pinocchio model it was made from",
    "default": "Pinocchio's default: the URDF holds no gravity",
}


def _gravity_text(g: np.ndarray) -> str:
    """``9.81 m/s² along -z`` (one axis), ``0`` or the vector, for ``Arm.__repr__``."""
    axes = np.flatnonzero(g)
    if axes.size != 1:
        return "0" if axes.size == 0 else f"[{', '.join(f'{x:.4g}' for x in g)}] m/s²"
    return f"{abs(g[axes[0]]):g} m/s² along {'-' if g[axes[0]] < 0 else '+'}{'xyz'[axes[0]]}"


def gravity_vector(gravity: Any) -> np.ndarray:
    """Gravity as a world vector (3,), m/s²: a magnitude g >= 0 means (0, 0, −g); a 3-vector is
    taken as is. Each entry finite, the magnitude at most ``GRAVITY_MAX``."""
    try:
        g = np.asarray(gravity, dtype=float)
    except (TypeError, ValueError):
        g = np.array([np.nan])
    if g.shape == ():
        if not (math.isfinite(float(g)) and g >= 0):
            raise URDFError(f"gravity = {gravity!r}: a magnitude must be finite and >= 0 (m/s², along −z)")
        g = np.array([0.0, 0.0, -float(g)])
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise URDFError(
            f"gravity = {gravity!r}: give a magnitude (m/s², along −z) or a world vector of 3 finite numbers (m/s²)"
        )
    if np.linalg.norm(g) > GRAVITY_MAX:
        raise URDFError(
            f"gravity = {gravity!r}: |g| = {np.linalg.norm(g):.4g} m/s² exceeds {GRAVITY_MAX:g} (model.GRAVITY_MAX)"
        )
    return g + 0.0  # no negative zeros


def joint_axis(model: pin.Model, j: int) -> np.ndarray | None:
    """Unit axis of joint ``j`` (1-based Pinocchio index) in its own frame, or None if the joint
    has no fixed axis (a free-flyer, spherical or planar joint)."""
    local = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}.get(
        model.joints[j].shortname()
    )
    if local is not None:
        return np.array(local)
    inner = model.joints[j].extract()
    if not hasattr(inner, "axis"):
        return None
    axis = np.asarray(inner.axis, dtype=float)
    return axis / np.linalg.norm(axis)


def _plane_frame(model: pin.Model) -> pin.SE3 | None:
    """Frame of the plane of motion at q = neutral, or None if the axes are not parallel.

    Points are projected along the axes onto it (links may sit at axial offsets). Origin at
    joint 1, z along the joint axes; x along joint 1's own x axis projected into the plane
    (for generated arms: the frame of joint 1, links along x).
    """
    # joint placements at q = 0 (revolute joints are the identity there), composed root to tip:
    # O(n), without a pin.Data (whose size grows as n³)
    placements: list[pin.SE3] = [pin.SE3.Identity()]
    axes, origins = [], []
    for j in range(1, model.njoints):
        local = joint_axis(model, j)
        if local is None:
            return None
        oMi = placements[model.parents[j]] * model.jointPlacements[j]
        placements.append(oMi)
        axes.append(oMi.rotation @ local)
        origins.append(oMi.translation.copy())
    z = axes[0] / np.linalg.norm(axes[0])
    if any(np.linalg.norm(np.cross(z, a)) > 1e-9 for a in axes):
        return None
    x = placements[1].rotation[:, 0]
    x = x - z * (z @ x)
    if np.linalg.norm(x) < 1e-9:
        x = placements[1].rotation[:, 1] - z * (z @ placements[1].rotation[:, 1])
    x /= np.linalg.norm(x)
    return pin.SE3(np.column_stack([x, np.cross(z, x), z]), origins[0])
