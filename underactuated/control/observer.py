"""A state estimate in front of a plan controller: an α-β observer on the measured state.

A robot measures joint angles well (encoders) and velocities badly (noisy differences or
tachometers). ``Observed(controller, Observer(dt))`` gives the controller an estimate x̂ instead
of the measurement y = [y_q; y_v], updated once per control step of ``dt``:

    predict  q⁻ = q̂ + dt v̂,   v⁻ = v̂
    correct  r = y_q − q⁻,   q̂ = q⁻ + α r,   v̂ = v⁻ + (β / dt) r + γ (y_v − v⁻)

The first call takes x̂ = y. With the defaults α = β = 1, γ = 0 the estimate is the measured
angles and their backward difference (q_k − q_{k−1}) / dt, which ignores the velocity reading
altogether (its error is the angle's second difference, a·dt/2); γ > 0 mixes the reading back
in. The observer is stateful: ``reset()`` forgets it (and resets the controller), and it must be
called once per step, in order (as ``robustness`` and a robot's control loop do).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import record_repr
from ..exceptions import SimulationError
from .plan import PlanController

__all__ = ["Observed", "Observer"]


@dataclass(frozen=True)
class Observer:
    """The observer's settings (module doc).

    Attributes:
        dt: the control step it is called at, s.
        alpha: position correction gain, in (0, 1].
        beta: velocity correction from the angle residual, in [0, 2].
        gamma: velocity correction from the measured velocity, in [0, 1].
    """

    dt: float
    alpha: float = 1.0
    beta: float = 1.0
    gamma: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise SimulationError(f"dt = {self.dt!r}: the observer's step must be a finite number of seconds > 0")
        for name, low, high, open_low in (
            ("alpha", 0.0, 1.0, True),
            ("beta", 0.0, 2.0, False),
            ("gamma", 0.0, 1.0, False),
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and (v > low if open_low else v >= low) and v <= high):
                side = "(" if open_low else "["
                raise SimulationError(f"{name} = {v!r}: must be in {side}{low:g}, {high:g}]")

    def update(self, x_hat: np.ndarray | None, y: np.ndarray) -> np.ndarray:
        """The new estimate ``(B, 2n)`` from the last one (None: the first step) and the
        measurements ``y (B, 2n)``."""
        if x_hat is None:
            return np.array(y, dtype=float)
        n = y.shape[1] // 2
        q_pred = x_hat[:, :n] + self.dt * x_hat[:, n:]
        v_pred = x_hat[:, n:]
        r = y[:, :n] - q_pred
        out = np.empty_like(y, dtype=float)
        out[:, :n] = q_pred + self.alpha * r
        out[:, n:] = v_pred + (self.beta / self.dt) * r + self.gamma * (y[:, n:] - v_pred)
        return out


class Observed(PlanController):
    """A plan controller fed by an ``Observer``'s estimate (module doc); ``ctrl(t, x)`` and
    ``get_control_output`` come from ``PlanController``, ``batch`` and ``reset`` are its own."""

    def __init__(self, controller: Any, observer: Observer):
        if not isinstance(observer, Observer):
            raise SimulationError(f"observer must be a control.Observer, got {type(observer).__name__}")
        self.controller, self.observer = controller, observer
        self.n, self.T, self.dt, self.N = controller.n, controller.T, controller.dt, controller.N
        self.hold, self.convention, self.sampled = controller.hold, controller.convention, True
        self._x: np.ndarray | None = None

    def __repr__(self) -> str:
        o = self.observer
        return record_repr(
            "Observed", controller=type(self.controller).__name__, alpha=o.alpha, beta=o.beta, gamma=o.gamma
        )

    def reset(self) -> None:
        """Forget the estimate and reset the controller."""
        self._x = None
        self.controller.reset()

    def batch(self, t: Any, X: Any) -> np.ndarray:
        """τ ``(B, n)`` for measurements ``(B, 2n)`` at time t s (one call per step)."""
        Y = np.atleast_2d(np.asarray(X, dtype=float))
        if Y.ndim != 2 or Y.shape[1] != 2 * self.n:
            raise SimulationError(f"X must be states (B, 2n) = (B, {2 * self.n}), got shape {Y.shape}")
        if self._x is not None and self._x.shape != Y.shape:
            self._x = None  # another batch: start again
        self._x = self.observer.update(self._x, Y)
        return self.controller.batch(t, self._x)
