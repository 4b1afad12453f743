"""The time-varying feedback controller of a polished motion: τ_A = u_k + K_k (x*_k − x).

On the sample period [k dt, (k+1) dt) the active torques are u_k + K_k (x*_k − x) with the state
x measured at the period's start and held over it (``sampled = True``), as ``oc.replay``
integrates them; τ_P = 0; then the torque limit, if one is given. After T it ends in its ``hold``
if it has one, else it keeps the last sample's law.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._repr import record_repr
from ..exceptions import SimulationError
from .convention import Convention
from .hold import Hold
from .plan import PlanController


class FeedbackController(PlanController):
    """Sampled feedback along a polished motion (module doc; calls in ``control.plan``).

    Args:
        u: feedforward torques of the active joints ``(N, m)``, N m.
        K: gains ``(N, m, 2n)``.
        xs: the solver's states ``(N+1, 2n)``.
        active: the active joints (0-based, m of them).
        dt: sample period, s.
        limit: per-joint |τ| bound ``(n,)``, N m, or None (no clipping).
        hold, convention: as ``SwitchingController``.
    """

    sampled = True

    def __init__(
        self,
        u: Any,
        K: Any,
        xs: Any,
        active: tuple[int, ...],
        dt: float,
        *,
        limit: Any = None,
        hold: Hold | None = None,
        convention: Convention | None = None,
    ):
        self.u = np.asarray(u, dtype=float)
        self.K = np.asarray(K, dtype=float)
        self.xs = np.asarray(xs, dtype=float)
        N, m = self.u.shape if self.u.ndim == 2 else (0, 0)
        n2 = self.xs.shape[-1] if self.xs.ndim == 2 else 0
        if m == 1 and self.K.shape == (N, n2):  # one active joint: K rows as crocoddyl gives them
            self.K = self.K[:, None, :]
        if N < 1 or len(active) != m or self.K.shape != (N, m, n2) or self.xs.shape != (N + 1, n2) or n2 % 2:
            raise SimulationError(
                f"u (N, m), K (N, m, 2n) and xs (N+1, 2n) do not fit: got {self.u.shape}, {self.K.shape}, "
                f"{self.xs.shape} for {len(active)} active joints"
            )
        self.n, self.N, self.active = n2 // 2, N, tuple(int(a) for a in active)
        self.dt = float(dt)
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise SimulationError(f"dt = {dt}: must be a finite number of seconds > 0")
        self.T = self.N * self.dt
        self.limit = None if limit is None else np.asarray(limit, dtype=float)
        if self.limit is not None and self.limit.shape != (self.n,):
            raise SimulationError(f"limit must be (n,) = ({self.n},) bounds in N m, got shape {self.limit.shape}")
        self.hold, self.convention = hold, convention
        self._init_state()

    def __repr__(self) -> str:
        return record_repr(
            "FeedbackController",
            N=self.N,
            dt=self.dt,
            active=self.active,
            limited=self.limit is not None,
            hold=self.hold is not None,
            convention=None if self.convention is None else self.convention.name,
        )

    def _plan(self, k: int, X: np.ndarray) -> np.ndarray:
        k = min(k, self.N - 1)
        tau = np.zeros((X.shape[0], self.n))
        tau[:, list(self.active)] = self.u[k] + (self.xs[k] - X) @ self.K[k].T
        if self.limit is not None:
            tau = np.clip(tau, -self.limit, self.limit)
        return tau
