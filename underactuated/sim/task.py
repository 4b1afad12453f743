"""``Task``: what every engine is asked to simulate and measure, in one frozen record.

A task is an arm with its PSC family, the start and goal states, the weights W of the state
cost, the time grid and what to measure besides E: the link–obstacle scene and the desired tip
path, and the joint limits a scenario enforces (``JointLimits``). Engines (``engines``,
``kernel``) take a ``Task`` and return ``objectives.RawScores``;
how the raw scores are combined is not part of the task (``objectives.ObjectiveSettings``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import batch_repr, record_repr
from ..exceptions import SimulationError
from ..robot.collision import Scene, path_deviation
from ..robot.model import Arm
from .controllers import PSCFamily
from .simulate import check_inputs, time_grid


@dataclass(frozen=True, eq=False)
class Schedule:
    """Per-rollout PD gains and switching instants beside the PSC sequence (what a search's
    real genes decode to; ``None`` in an engine call means the family's gains and K equal
    segments, the paper's).

    Attributes:
        kp, kv: gains ``(B, C, n)`` per rollout, PSC and joint (each PSC uses its regulated
            joints' entries), > 0; a leading axis of 1 applies to every rollout.
        starts: first RK4 step of each segment ``(B, K)`` int64: ``starts[:, 0] = 0``,
            strictly increasing, below N; a leading axis of 1 applies to every rollout.
    """

    kp: np.ndarray
    kv: np.ndarray
    starts: np.ndarray

    def __repr__(self) -> str:
        return batch_repr(self)

    def __post_init__(self) -> None:
        for name in ("kp", "kv"):
            value = np.ascontiguousarray(getattr(self, name), dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        starts = np.ascontiguousarray(self.starts, dtype=np.int64)
        starts.setflags(write=False)
        object.__setattr__(self, "starts", starts)

    def __len__(self) -> int:
        return max(self.kp.shape[0], self.starts.shape[0])


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Position and velocity limits a task enforces, per joint ``(n,)`` each: ``lower``, ``upper``
    (rad) and ``velocity`` (rad/s, on |q̇|); −inf, +inf and +inf where a joint has none.

    The violation of a sample is max(q − upper, lower − q, 0) for the positions and
    max(|q̇| − velocity, 0) for the velocities (``violation``).
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray

    def __repr__(self) -> str:
        return record_repr(
            "JointLimits",
            lower=self.lower.tolist(),
            upper=self.upper.tolist(),
            velocity=self.velocity.tolist(),
        )

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("lower", "upper", "velocity"):
            value = np.array(getattr(self, name), dtype=float).reshape(-1)
            if np.any(np.isnan(value)):
                raise SimulationError(f"JointLimits.{name} = {value.tolist()} contains NaN")
            value.setflags(write=False)
            arrays[name] = value
            object.__setattr__(self, name, value)
        if not arrays["lower"].shape == arrays["upper"].shape == arrays["velocity"].shape:
            raise SimulationError("JointLimits: lower, upper and velocity must have one entry per joint each")
        if np.any(arrays["lower"] > arrays["upper"]):
            raise SimulationError(f"JointLimits: lower {arrays['lower'].tolist()} > upper {arrays['upper'].tolist()}")
        if np.any(arrays["velocity"] < 0):
            raise SimulationError(f"JointLimits.velocity = {arrays['velocity'].tolist()}: must be >= 0 rad/s")

    @property
    def n(self) -> int:
        return int(self.lower.shape[0])

    def violation(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The largest position (rad) and velocity (rad/s) violations over the samples and joints
        of trajectories ``q, v (B, S, n)``: ``(B,)`` each, 0 where every sample is within."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        B = q.shape[0]
        with np.errstate(invalid="ignore", over="ignore"):  # inf − inf cannot occur: the state is finite
            pos = np.maximum(q - self.upper, self.lower - q).reshape(B, -1)
            vel = (np.abs(v) - self.velocity).reshape(B, -1)
        return np.maximum(pos.max(axis=1, initial=0.0), 0.0), np.maximum(vel.max(axis=1, initial=0.0), 0.0)

    def contains(self, q: np.ndarray, v: np.ndarray) -> bool:
        """Whether the state ``q, v (n,)`` is within the limits."""
        pos, vel = self.violation(np.asarray(q)[None, None], np.asarray(v)[None, None])
        return bool(pos[0] <= 0 and vel[0] <= 0)


@dataclass(frozen=True, eq=False)
class Task:
    """A rollout task.

    Attributes:
        arm: the arm; controllers: its PSC family (built for this ``arm`` object).
        x0, goal: initial and goal states ``(2n,)`` = [q; v], rad and rad/s.
        weights: W ``(2n,)`` of the state cost E.
        T, dt: horizon and RK4 step, s (T a multiple of dt).
        scene: link–obstacle scene, or None for no obstacles.
        path_points: desired tip path ``(P, d)`` (plane coordinates for planar arms), m, or None.
        limits: the joint position and velocity limits the task enforces, or None (none: the
            default; the compiled kernel does not model them).
    """

    arm: Arm
    controllers: PSCFamily
    x0: np.ndarray
    goal: np.ndarray
    weights: np.ndarray
    T: float = 10.0
    dt: float = 0.01
    scene: Scene | None = None
    path_points: np.ndarray | None = None
    limits: JointLimits | None = None

    def __repr__(self) -> str:
        return record_repr(
            "Task",
            arm=self.arm.name,
            psc=len(self.controllers),
            T=self.T,
            dt=self.dt,
            obstacles=0 if self.scene is None else len(self.scene.obstacles),
            path=self.path_points is not None,
            **({} if self.limits is None else {"limits": True}),
        )

    def __post_init__(self) -> None:
        if self.controllers.arm is not self.arm:
            raise SimulationError("the controllers were built for another Arm object")
        if self.scene is not None and self.scene.arm is not self.arm:
            raise SimulationError("the scene was built for another Arm object")
        n = self.arm.n
        for name in ("x0", "goal", "weights"):
            value = np.array(getattr(self, name), dtype=float).reshape(-1)
            if value.shape != (2 * n,) or not np.all(np.isfinite(value)):
                raise SimulationError(f"{name} must be 2n = {2 * n} finite numbers ([q; v]), got {value.tolist()}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "T", float(self.T))
        object.__setattr__(self, "dt", float(self.dt))
        time_grid(self.T, self.dt)
        if self.path_points is not None:
            pts = np.array(self.path_points, dtype=float)
            if pts.ndim != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
                raise SimulationError(f"path_points must be (P >= 2, d) finite points, got shape {pts.shape}")
            d = 2 if self.arm.planar else 3
            if pts.shape[1] != d:
                raise SimulationError(
                    f"path_points of shape {pts.shape}: the tip of {self.arm.name} is "
                    f"{'a plane point (x, y)' if d == 2 else 'a world point (x, y, z)'}, "
                    f"so the path must be (P >= 2, {d})"
                )
            pts.setflags(write=False)
            object.__setattr__(self, "path_points", pts)
        if self.limits is not None:
            if not isinstance(self.limits, JointLimits):
                raise SimulationError(f"limits must be a task.JointLimits or None, got {type(self.limits).__name__}")
            if self.limits.n != n:
                raise SimulationError(f"limits have {self.limits.n} entries per kind; the arm has n = {n} joints")

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.arm.n

    @property
    def N(self) -> int:
        """Number of RK4 steps T / dt."""
        return time_grid(self.T, self.dt)

    @property
    def has_obstacles(self) -> bool:
        return self.scene is not None and len(self.scene.obstacles) > 0

    def check_genes(self, genes: Any) -> np.ndarray:
        """Validate a population ``(B, K)`` (or one sequence ``(K,)``) of PSC indices; return it
        as a C-contiguous ``(B, K)`` int64 array. Raises ``SimulationError`` naming the bad value."""
        g = np.asarray(genes)
        if g.ndim == 1:
            g = g[None, :]
        g, _, _ = check_inputs(self.arm, self.controllers, g, self.x0, self.goal, self.N)
        return np.ascontiguousarray(g, dtype=np.int64)

    def check_schedule(self, schedule: Schedule | None, B: int, K: int) -> Schedule | None:
        """Validate a ``Schedule`` for ``B`` rollouts of ``K`` segments (None passes through).
        Raises ``SimulationError`` naming the bad value."""
        if schedule is None:
            return None
        if not isinstance(schedule, Schedule):
            raise SimulationError(f"schedule must be a task.Schedule or None, got {type(schedule).__name__}")
        C, n, N = len(self.controllers), self.n, self.N
        for name in ("kp", "kv"):
            g = getattr(schedule, name)
            if g.ndim != 3 or g.shape[0] not in (1, B) or g.shape[1:] != (C, n):
                raise SimulationError(f"schedule.{name} must be (B = {B} or 1, C = {C}, n = {n}), got {g.shape}")
            if not (np.all(np.isfinite(g)) and np.all(g > 0)):
                raise SimulationError(f"schedule.{name}: gains must be finite and > 0")
        st = schedule.starts
        if st.ndim != 2 or st.shape[0] not in (1, B) or st.shape[1] != K:
            raise SimulationError(f"schedule.starts must be (B = {B} or 1, K = {K}), got {st.shape}")
        if st.size and (np.any(st[:, 0] != 0) or np.any(np.diff(st, axis=1) <= 0) or np.any(st[:, -1] >= N)):
            raise SimulationError(f"schedule.starts: each row must start at 0 and increase strictly below N = {N}")
        return schedule

    def path_deviation(self, tip: np.ndarray) -> np.ndarray:
        """Max distance of tip positions ``(B, N+1, d)`` from the desired path ``(B,)``, m."""
        if self.path_points is None:
            return np.zeros(tip.shape[0])
        return path_deviation(tip, self.path_points).max(axis=1)
