"""Switched closed-loop simulation: genes pick a PSC per time segment, RK4 integrates the arm.

Time grid: N = T/dt steps, samples t_i = i dt (i = 0..N). The K genes split T into equal
segments; step i (on [t_i, t_i+1)) uses gene ⌊i K / N⌋. Each RK4 stage evaluates the gene's
PSC at the stage state (feedback at every stage); the PSC's τ is then applied to the physics
through Pinocchio's forward dynamics (ABA), with τ = 0 on the passive joints. The reference is a
set-point: the PD laws pull toward q_goal with zero desired velocity and acceleration.

A rollout stops early when its state becomes non-finite or exceeds ``DIVERGENCE_BOUND`` (rad,
rad/s) — flagged ``diverged`` — or, under the ``"infeasible"`` singular policy, at the first
singular step — flagged ``singular``. Samples after the stop repeat the last valid one, so no
NaN ever leaves this module. Position limits are not enforced: an unregulated passive joint may
wind through several turns, which is physics, not divergence.

Two engines compute the same physics: ``simulate`` evaluates one rollout with per-state
Pinocchio calls (CRBA for M, RNEA for h, ABA); ``simulate_batch`` evaluates a population at
once through ``pinocchio.ModelPool`` with ``rneaInParallel``/``abaInParallel`` (the passive rows
of M from RNEA with unit accelerations, τ from RNEA with the PSC's q̈).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._repr import batch_repr, record_repr
from ..exceptions import SimulationError
from ..robot.model import Arm
from .controllers import PSCFamily

#: A state entry beyond this magnitude (rad or rad/s) counts as divergence.
DIVERGENCE_BOUND = 1e6


@dataclass(frozen=True)
class Trajectory:
    """One rollout. Arrays are sampled at t_i = i dt, i = 0..N.

    Attributes:
        t: sample times ``(N+1,)``, s.
        q, v: joint positions and velocities ``(N+1, n)``, rad and rad/s.
        tau: PSC torque at each sample with the gene of [t_i, t_i+1) ``(N+1, n)``, N m (the last
            row uses the last gene); zero on passive joints.
        active: index of the PSC in force at each sample ``(N+1,)`` (after any singular fallback).
        tip: tip position ``(N+1, 2)`` in plane coordinates (planar arms) or ``(N+1, 3)``, m.
        genes: the switching sequence ``(K,)``.
        diverged: the state blew up and the rollout was stopped.
        singular: a singular step occurred under the ``"infeasible"`` policy (rollout stopped).
        singular_events: number of RK4 stages where M[P,U] was ill-conditioned.
        saturated_events: number of RK4 stages where a torque limit clipped τ.
        stop: index of the last valid sample (N if the rollout ran to the end).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    active: np.ndarray
    tip: np.ndarray | None
    genes: np.ndarray
    diverged: bool
    singular: bool
    singular_events: int
    saturated_events: int
    stop: int

    def __repr__(self) -> str:
        n = self.q.shape[1]
        return record_repr(
            "Trajectory",
            samples=len(self.t),
            T=float(self.t[-1]),
            n=n,
            K=len(self.genes),
            stop=self.stop,
            diverged=self.diverged,
            singular=self.singular,
        )

    @property
    def x(self) -> np.ndarray:
        """States ``[q, v]`` ``(N+1, 2n)``."""
        return np.concatenate([self.q, self.v], axis=1)

    @property
    def feasible(self) -> bool:
        return not (self.diverged or self.singular)


@dataclass(frozen=True)
class BatchTrajectory:
    """A population of rollouts: the fields of ``Trajectory`` with a leading batch axis B."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    active: np.ndarray
    tip: np.ndarray | None
    genes: np.ndarray
    diverged: np.ndarray
    singular: np.ndarray
    singular_events: np.ndarray
    saturated_events: np.ndarray
    stop: np.ndarray

    def __repr__(self) -> str:
        return batch_repr(self)

    def __len__(self) -> int:
        return self.q.shape[0]

    def __getitem__(self, b: int) -> Trajectory:
        return Trajectory(
            t=self.t,
            q=self.q[b],
            v=self.v[b],
            tau=self.tau[b],
            active=self.active[b],
            tip=None if self.tip is None else self.tip[b],
            genes=self.genes[b],
            diverged=bool(self.diverged[b]),
            singular=bool(self.singular[b]),
            singular_events=int(self.singular_events[b]),
            saturated_events=int(self.saturated_events[b]),
            stop=int(self.stop[b]),
        )


# ---------------------------------------------------------------------------------- dynamics providers
class SerialDynamics:
    """Per-state Pinocchio: M by CRBA, h by RNEA, τ = M q̈ + h, q̈ by ABA."""

    def __init__(self, arm: Arm):
        self.arm, self.P = arm, list(arm.passive)

    def dynamics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        M = self.arm.mass_matrix(q)
        return M[:, self.P, :], self.arm.bias(q, v), M

    def torque(self, q, v, qdd, h, M) -> np.ndarray:
        return np.einsum("bij,bj->bi", M, qdd) + h

    def forward(self, q, v, tau) -> np.ndarray:
        return self.arm.forward_dynamics(q, v, tau)


class PooledDynamics:
    """Population-batched Pinocchio through ``ModelPool`` (arrays are (n, B) inside)."""

    def __init__(self, arm: Arm, threads: int | None = None):
        self.arm, self.P = arm, list(arm.passive)
        self.threads = int(threads or 1)
        self.pool = pin.ModelPool(arm.model, self.threads)
        flat = arm.model.copy()
        flat.gravity.linear = np.zeros(3)
        self.pool0 = pin.ModelPool(flat, self.threads)  # gravity-free: RNEA(q, 0, e_j) = M e_j
        self.gravity = bool(np.any(np.asarray(arm.model.gravity.linear) != 0))

    def _rnea(self, pool, q, v, a) -> np.ndarray:
        out = np.empty((q.shape[1], q.shape[0])).T
        pin.rneaInParallel(self.threads, pool, q.T, v.T, a.T, out.T)
        return out

    def dynamics(self, q, v):
        B, n = q.shape
        zero = np.zeros_like(q)
        h = self._rnea(self.pool, q, v, zero) + self.arm.joint_friction(v)
        M_P = np.empty((B, len(self.P), n))
        for k, p in enumerate(self.P):
            e = np.zeros_like(q)
            e[:, p] = 1.0
            M_P[:, k, :] = self._rnea(self.pool0, q, zero, e)  # column p of M = row p (symmetry)
        return M_P, h, None

    def torque(self, q, v, qdd, h, M) -> np.ndarray:
        return self._rnea(self.pool, q, v, qdd) + self.arm.joint_friction(v)

    def forward(self, q, v, tau) -> np.ndarray:
        out = np.empty((q.shape[1], q.shape[0])).T
        pin.abaInParallel(self.threads, self.pool, q.T, v.T, (tau - self.arm.joint_friction(v)).T, out.T)
        return out


# ---------------------------------------------------------------------------------- checks
def time_grid(T: float, dt: float) -> int:
    """Number of steps N = T/dt; error unless T, dt > 0 and T is a multiple of dt."""
    if not (np.isfinite(T) and T > 0):
        raise SimulationError(f"T = {T}: the horizon must be a finite number of seconds > 0")
    if not (np.isfinite(dt) and dt > 0):
        raise SimulationError(f"dt = {dt}: the time step must be a finite number of seconds > 0")
    N = int(round(T / dt))
    if N < 1 or abs(N * dt - T) > 1e-9 * max(T, 1.0):
        raise SimulationError(f"T = {T} s is not a multiple of dt = {dt} s")
    return N


def check_inputs(
    arm: Arm, family: PSCFamily, genes: np.ndarray, x0: Any, x_goal: Any, N: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate and normalise (genes (B, K) int, x0 (B, 2n), x_goal (2n,))."""
    if family.arm is not arm:
        raise SimulationError("the controllers were built for another Arm object")
    n = arm.n
    g = np.asarray(genes)
    if g.ndim != 2 or g.shape[1] < 1:
        raise SimulationError(f"genes must be (B, K) with K >= 1 (simulate takes (K,)), got shape {g.shape}")
    if g.dtype.kind not in "iuf":
        raise SimulationError(f"genes must be integer PSC indices, got dtype {g.dtype}")
    if not np.issubdtype(g.dtype, np.integer):
        if not (np.all(np.isfinite(g)) and np.all(g == np.round(g))):
            raise SimulationError("genes must be integer PSC indices")
        g = g.astype(np.int64)
    if g.size and (g.min() < 0 or g.max() >= len(family)):
        bad = g[(g < 0) | (g >= len(family))][0]
        raise SimulationError(f"gene {bad} is not a PSC index; allowed 0..{len(family) - 1}")
    if g.shape[1] > N:
        raise SimulationError(f"K = {g.shape[1]} segments exceed the N = {N} time steps")
    try:
        x0 = np.asarray(x0, dtype=float)
        x_goal = np.asarray(x_goal, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SimulationError(
            f"x0 and x_goal must be arrays of numbers (2n,) = [q; v], got {x0!r}, {x_goal!r}"
        ) from exc
    if x0.ndim not in (1, 2) or x0.shape[-1] != 2 * n:
        raise SimulationError(f"x0 must be (2n,) = ({2 * n},) [q; v] or (B, {2 * n}), got shape {x0.shape}")
    if x0.ndim == 2 and x0.shape[0] != g.shape[0]:
        raise SimulationError(
            f"x0 has {x0.shape[0]} states but genes have {g.shape[0]} rows: give one x0 (2n,) or (B, 2n)"
        )
    x0 = np.broadcast_to(x0, (g.shape[0], 2 * n))
    x_goal = np.asarray(x_goal, dtype=float)
    if x_goal.shape != (2 * n,):
        raise SimulationError(f"x_goal must be (2n,) = ({2 * n},) [q; v], got shape {x_goal.shape}")
    for name, x in (("x0", x0), ("x_goal", x_goal)):
        if not np.all(np.isfinite(x)):
            raise SimulationError(f"{name} contains NaN or inf: {np.asarray(x).tolist()}")
    return g.astype(np.intp), x0, x_goal


# ---------------------------------------------------------------------------------- rollout
def rollout(
    dynamics: SerialDynamics | PooledDynamics,
    family: PSCFamily,
    genes: np.ndarray,
    x0: np.ndarray,
    x_goal: np.ndarray,
    N: int,
    dt: float,
    kinematics: bool,
    schedule: Any = None,
) -> BatchTrajectory:
    """Integrate validated inputs (``check_inputs``): genes ``(B, K)``, x0 ``(B, 2n)``, x_goal
    ``(2n,)``, N steps of ``dt`` s, with M, h, τ and q̈ from ``dynamics``; tip positions too if
    ``kinematics``. A ``task.Schedule`` (validated by ``Task.check_schedule``) gives each
    rollout its own gains and segment starts; None: the family's gains, K equal segments."""
    arm = family.arm
    n, P = arm.n, list(arm.passive)
    B, K = genes.shape
    q_goal = x_goal[:n]
    seg = (np.arange(N + 1) * K) // N
    seg[-1] = K - 1
    gains = None
    if schedule is not None:  # per rollout: segment of each sample (B, N + 1) and gains (B, C, n)
        steps = np.arange(N + 1)
        seg_rows = np.zeros((B, N + 1), dtype=np.intp)
        for b, row in enumerate(np.broadcast_to(schedule.starts, (B, K))):
            seg_rows[b] = np.searchsorted(row, steps, side="right") - 1
        seg_rows[:, -1] = K - 1
        C = len(family)
        gains = (np.broadcast_to(schedule.kp, (B, C, n)), np.broadcast_to(schedule.kv, (B, C, n)))
    q = np.empty((B, N + 1, n))
    v = np.empty((B, N + 1, n))
    tau = np.zeros((B, N + 1, n))
    active = np.zeros((B, N + 1), dtype=np.intp)
    q[:, 0], v[:, 0] = x0[:, :n], x0[:, n:]
    alive = np.ones(B, dtype=bool)
    diverged = np.zeros(B, dtype=bool)
    singular = np.zeros(B, dtype=bool)
    n_sing = np.zeros(B, dtype=np.int64)
    n_sat = np.zeros(B, dtype=np.int64)
    stop = np.full(B, N, dtype=np.int64)
    stop_on_singular = family.singular_policy == "infeasible"

    def stage(rows, qs, vs, gene):
        M_P, h, M = dynamics.dynamics(qs, vs)
        g = None if gains is None else (gains[0][rows], gains[1][rows])
        qdd, sing = family.accelerations(gene, qs, vs, M_P, h[:, P], q_goal, gains=g)
        t = dynamics.torque(qs, vs, qdd, h, None if M is None else M)
        t[:, P] = 0.0
        t, sat = family.saturate(t)
        n_sing[rows] += sing
        n_sat[rows] += sat
        return dynamics.forward(qs, vs, t), t, sing

    for i in range(N + 1):
        rows = np.flatnonzero(alive)
        if rows.size == 0:
            break
        gene = genes[rows, seg[i]] if gains is None else genes[rows, seg_rows[rows, i]]
        qi, vi = q[rows, i], v[rows, i]
        a1, t1, s1 = stage(rows, qi, vi, gene)
        tau[rows, i] = t1
        active[rows, i] = np.where(s1, 0, gene)
        if i == N:
            break
        h2 = 0.5 * dt
        a2, _, s2 = stage(rows, qi + h2 * vi, vi + h2 * a1, gene)
        v2 = vi + h2 * a1
        v3 = vi + h2 * a2
        a3, _, s3 = stage(rows, qi + h2 * v2, v3, gene)
        v4 = vi + dt * a3
        a4, _, s4 = stage(rows, qi + dt * v3, v4, gene)
        q_next = qi + dt / 6.0 * (vi + 2 * v2 + 2 * v3 + v4)
        v_next = vi + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        bad = ~(
            np.all(np.isfinite(q_next) & (np.abs(q_next) < DIVERGENCE_BOUND), axis=1)
            & np.all(np.isfinite(v_next) & (np.abs(v_next) < DIVERGENCE_BOUND), axis=1)
        )
        sing = (s1 | s2 | s3 | s4) if stop_on_singular else np.zeros(rows.size, dtype=bool)
        halt = bad | sing
        q[rows, i + 1] = np.where(halt[:, None], qi, q_next)
        v[rows, i + 1] = np.where(halt[:, None], vi, v_next)
        if halt.any():
            dead = rows[halt]
            diverged[rows[bad]] = True
            singular[rows[sing & ~bad]] = True
            stop[dead] = i
            alive[dead] = False
    for row in np.flatnonzero(stop < N):
        s = stop[row]
        q[row, s + 1 :] = q[row, s]
        v[row, s + 1 :] = v[row, s]
        tau[row, s + 1 :] = tau[row, s]
        active[row, s + 1 :] = active[row, s]
    tip = arm.tip_position(q.reshape(-1, n)).reshape(B, N + 1, -1) if kinematics else None
    return BatchTrajectory(
        t=np.arange(N + 1) * dt,
        q=q,
        v=v,
        tau=tau,
        active=active,
        tip=tip,
        genes=genes,
        diverged=diverged,
        singular=singular,
        singular_events=n_sing,
        saturated_events=n_sat,
        stop=stop,
    )


def simulate(
    arm: Arm,
    controllers: PSCFamily,
    genes: Sequence[int] | np.ndarray,
    x0: Sequence[float] | np.ndarray,
    x_goal: Sequence[float] | np.ndarray,
    T: float = 10.0,
    dt: float = 0.01,
) -> Trajectory:
    """Simulate one switching sequence with per-state Pinocchio calls (CRBA, RNEA, ABA).

    Args:
        arm: the arm.
        controllers: its PSC family (``partly_stable_controllers(arm, ...)``).
        genes: PSC index per segment ``(K,)``, 0..C(n, m) − 1.
        x0, x_goal: initial and goal states ``(2n,)`` = [q; v], rad and rad/s.
        T, dt: horizon and RK4 step, s (T a multiple of dt).
    """
    N = time_grid(T, dt)
    g = np.asarray(genes)
    if g.ndim != 1:
        raise SimulationError(f"genes must be a 1-D sequence (K,), got shape {g.shape}; use simulate_batch")
    g2, x0b, xg = check_inputs(arm, controllers, g[None, :], np.asarray(x0, dtype=float), x_goal, N)
    if x0b.shape[0] != 1:
        raise SimulationError("x0 must be one state (2n,) for simulate")
    return rollout(SerialDynamics(arm), controllers, g2, x0b, xg, N, float(dt), True)[0]


def simulate_batch(
    arm: Arm,
    controllers: PSCFamily,
    genes: ArrayLike,
    x0: Sequence[float] | np.ndarray,
    x_goal: Sequence[float] | np.ndarray,
    T: float = 10.0,
    dt: float = 0.01,
    *,
    kinematics: bool = True,
    threads: int | None = None,
) -> BatchTrajectory:
    """Simulate a population of switching sequences at once (Pinocchio ``ModelPool``).

    Args:
        genes: ``(B, K)`` PSC indices; x0 ``(2n,)`` or ``(B, 2n)``; x_goal ``(2n,)``.
        kinematics: also compute the tip positions (skipped by the optimiser, which needs its
            own kinematics).
        threads: Pinocchio OpenMP threads (default 1: on a shared machine OpenMP's busy waiting
            makes more threads much slower; set ``OMP_WAIT_POLICY=passive`` before starting
            Python if you raise it).

    Returns:
        A ``BatchTrajectory``; ``result[b]`` is the ``Trajectory`` of individual b, equal to
        ``simulate`` of ``genes[b]`` up to rounding.
    """
    N = time_grid(T, dt)
    g, x0b, xg = check_inputs(arm, controllers, np.asarray(genes), x0, x_goal, N)
    return rollout(PooledDynamics(arm, threads), controllers, g, x0b, xg, N, float(dt), kinematics)
