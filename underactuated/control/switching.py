"""The switching controller: a run's PSC sequence as a controller any simulator can call.

It applies exactly the simulator's law (``sim.simulate.rollout``): at plan step k the segment is
the one the run's schedule gives (K equal segments, or the searched segment starts), its PSC's
PD law toward the goal with the family's or the searched gains, τ = M q̈ + h by the same
Pinocchio calls as the reference engine, τ_P = 0, then the torque limits. A state where the PSC is
singular gets the collocated PSC's torque (the step law of both singular policies; a rollout under
``"infeasible"`` stops there, a controller cannot). After T it ends in its ``hold`` if it has
one, else the last segment's law goes on.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._repr import record_repr
from ..exceptions import SimulationError
from ..sim.controllers import PSCFamily
from ..sim.simulate import PooledDynamics, time_grid
from ..sim.task import Schedule
from .convention import Convention
from .hold import Hold
from .plan import PlanController


class SwitchingController(PlanController):
    """A PSC sequence as a controller (module doc; calls in ``control.plan``).

    Args:
        family: the PSC family (its arm, gains, singular test and torque limits).
        genes: the PSC of each segment ``(K,)``.
        goal: the goal state ``(2n,)`` = [q*; v*], rad and rad/s.
        T, dt: the plan's horizon and step, s (T a multiple of dt).
        schedule: a ``task.Schedule`` of one row (the searched gains and segment starts), or None
            for the family's gains and K equal segments.
        hold: the ``Hold`` it ends in, or None.
        convention: the angle convention of the states it is given (``Convention``), or None
            for the toolkit's.
    """

    sampled = False

    def __init__(
        self,
        family: PSCFamily,
        genes: Any,
        goal: Any,
        T: float,
        dt: float,
        schedule: Schedule | None = None,
        hold: Hold | None = None,
        convention: Convention | None = None,
    ):
        arm = family.arm
        self.family, self.arm, self.n = family, arm, arm.n
        self.T, self.dt = float(T), float(dt)
        self.N = time_grid(self.T, self.dt)
        g = np.asarray(genes)
        if g.ndim != 1 or g.size < 1 or not np.issubdtype(g.dtype, np.integer) or g.min() < 0 or g.max() >= len(family):
            raise SimulationError(f"genes must be (K,) PSC indices in 0..{len(family) - 1}, got {g.tolist()!r:.80}")
        if g.size > self.N:
            raise SimulationError(f"K = {g.size} segments exceed the N = {self.N} time steps")
        self.genes = g.astype(np.intp)
        x_goal = np.asarray(goal, dtype=float)
        if x_goal.shape != (2 * self.n,) or not np.all(np.isfinite(x_goal)):
            raise SimulationError(f"goal must be (2n,) = ({2 * self.n},) finite numbers, got shape {x_goal.shape}")
        self.goal = x_goal
        K, N = self.genes.size, self.N
        if schedule is None:
            seg = (np.arange(N + 1) * K) // N
            self._gains = None
        else:
            starts = np.asarray(schedule.starts)[0]
            if starts.shape != (K,):
                raise SimulationError(f"the schedule has {starts.shape} segment starts for K = {K} genes")
            seg = np.searchsorted(starts, np.arange(N + 1), side="right") - 1
            C = len(family)
            self._gains = (
                np.asarray(schedule.kp)[:1].reshape(1, C, self.n),
                np.asarray(schedule.kv)[:1].reshape(1, C, self.n),
            )
        seg[-1] = K - 1
        self.segments = seg  # (N + 1,): the segment of each plan step
        self.schedule = schedule
        self.hold, self.convention = hold, convention
        self._dynamics = PooledDynamics(arm)
        self._P = list(arm.passive)
        self._init_state()

    def __repr__(self) -> str:
        return record_repr(
            "SwitchingController",
            arm=self.arm.name,
            genes=" ".join(str(int(g)) for g in self.genes),
            T=self.T,
            dt=self.dt,
            searched_gains=self._gains is not None,
            hold=self.hold is not None,
            convention=None if self.convention is None else self.convention.name,
        )

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """The PD gains (KP, KV), each ``(C, n)`` per PSC: the searched ones, else the family's."""
        C, n = len(self.family), self.n
        if self._gains is None:
            kp = np.broadcast_to(np.asarray(self.family.kp, dtype=float), (C, n))
            kv = np.broadcast_to(np.asarray(self.family.kv, dtype=float), (C, n))
            return kp.copy(), kv.copy()
        return self._gains[0][0].copy(), self._gains[1][0].copy()

    def segment(self, t: float) -> int:
        """The segment index at time t s (the last one after T)."""
        return int(self.segments[min(int(self.step_of(t)), self.N)])

    def _plan(self, k: int, X: np.ndarray) -> np.ndarray:
        n, P = self.n, self._P
        q, v = np.ascontiguousarray(X[:, :n]), np.ascontiguousarray(X[:, n:])
        B = q.shape[0]
        gene = np.full(B, self.genes[self.segments[k]], dtype=np.intp)
        M_P, h, M = self._dynamics.dynamics(q, v)
        gains = None
        if self._gains is not None:
            C = len(self.family)
            gains = (np.broadcast_to(self._gains[0], (B, C, n)), np.broadcast_to(self._gains[1], (B, C, n)))
        qdd, _ = self.family.accelerations(gene, q, v, M_P, h[:, P], self.goal[:n], gains=gains)
        tau = self._dynamics.torque(q, v, qdd, h, M)
        tau[:, P] = 0.0
        tau, _ = self.family.saturate(tau)
        return tau
