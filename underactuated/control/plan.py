"""What every plan controller offers: the calls, the hold at the end, the angle convention.

A plan controller maps a time and a state to joint torques: ``ctrl(t, x) -> tau (n,)`` for one
state x = [q; v] ``(2n,)`` (rad, rad/s; N m out), ``ctrl.batch(t, X) -> (B, n)`` for ``(B, 2n)``
states (t a number or ``(B,)``), and ``ctrl.get_control_output(x, t)``, the same call in the
argument order of double_pendulum's controllers. ``reset()`` clears the stateful part (the latch
of a hold that engaged early). Torques on the passive joints are always 0.

Time is sampled: the plan's mode at t (its segment, its sample k, or the hold) is the one of the
step that starts at ⌊t / dt⌋ dt, so a simulator stepping at the plan's dt sees exactly the plan's
modes. ``sampled`` says how the toolkit's integrator (``control.closed_loop``) applies it: False
(switching PSCs, as the simulator does) evaluates the law at every RK4 stage with the step's
start time; True (the polished controller) computes the torque at the step's start and holds it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import SimulationError
from .convention import Convention
from .hold import Hold


class PlanController:
    """The shared calls of ``SwitchingController`` and ``FeedbackController`` (module doc).

    Subclasses set ``n``, ``T``, ``dt``, ``N`` (steps of the plan), ``hold``, ``convention`` and
    ``sampled``, and implement ``_plan(k, X)``: the torques ``(B, n)`` of states ``(B, 2n)`` at
    step k < N in the toolkit's angles.
    """

    n: int
    T: float
    dt: float
    N: int
    hold: Hold | None
    convention: Convention | None
    sampled: bool

    def _init_state(self) -> None:
        self._latched: np.ndarray | None = None

    def reset(self) -> None:
        """Forget that a hold engaged early (its latch)."""
        self._latched = None

    def step_of(self, t: Any) -> np.ndarray:
        """The plan step k = ⌊t / dt⌋ of times ``(B,)`` (or a number), int; ≥ N means after T."""
        ts = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(ts)) or np.any(ts < 0):
            raise SimulationError(f"t = {ts.tolist()!r:.80}: times must be finite and >= 0 s")
        return np.floor(ts / self.dt + 1e-9).astype(np.int64)

    def __call__(self, t: float, x: Any) -> np.ndarray:
        """τ ``(n,)`` in N m for one state x ``(2n,)`` at time t s."""
        xs = np.asarray(x, dtype=float)
        if xs.shape != (2 * self.n,):
            raise SimulationError(
                f"x must be one state (2n,) = ({2 * self.n},) [q; v], got shape {xs.shape}; use batch"
            )
        return self.batch(float(t), xs[None])[0]

    def get_control_output(self, x: Any, t: float) -> np.ndarray:
        """``self(t, x)``: double_pendulum's argument order."""
        return self(t, x)

    def batch(self, t: Any, X: Any) -> np.ndarray:
        """τ ``(B, n)`` in N m for states ``(B, 2n)`` at a time t s (a number, or one per state)."""
        Xs = np.asarray(X, dtype=float)
        if Xs.ndim != 2 or Xs.shape[1] != 2 * self.n:
            raise SimulationError(f"X must be states (B, 2n) = (B, {2 * self.n}), got shape {Xs.shape}")
        if not np.all(np.isfinite(Xs)):
            raise SimulationError("X contains NaN or inf")
        if self.convention is not None:
            Xs = self.convention.to_toolkit(Xs)
        B = Xs.shape[0]
        k = np.broadcast_to(self.step_of(t), (B,))
        hold = k >= self.N
        if self.hold is not None:
            if self._latched is None or self._latched.shape != (B,):
                self._latched = np.zeros(B, dtype=bool)
            self._latched |= self.hold.inside(Xs)
            hold = hold | self._latched
        elif np.any(hold):
            k = np.minimum(k, self.N - 1)  # no hold: the last segment's law goes on
            hold = np.zeros(B, dtype=bool)
        tau = np.zeros((B, self.n))
        if np.any(hold):
            assert self.hold is not None
            tau[hold] = self.hold.torque(Xs[hold])
        for step in np.unique(k[~hold]):
            rows = np.flatnonzero((k == step) & ~hold)
            tau[rows] = self._plan(int(step), Xs[rows])
        return tau

    def _plan(self, k: int, X: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError
