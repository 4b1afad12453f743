"""The reference closed loop of one robustness run: a controller on a ``Plant`` through a
measurement and an actuator that differ from the ideal, stepped by RK4 on Pinocchio.

Each step k of dt (the order of double_pendulum's simulator, ``Simulator.controller_step``):

1. measure: y = x_{max(k − d, 0)} (the state d steps ago: ``delay``), plus ``velocity_noise[k]``
   on the velocities;
2. command: u = controller(k dt, y) (its estimator, if it has one, is part of it), held over the
   step (zero-order hold);
3. actuate: a = a_prev + response (u − a_prev) (a_prev: the torque applied over the previous
   step, pulses included, zero at k = 0), plus ``torque_noise[k]``, clipped to ±``limit``
   (0 on passive joints), plus ``pulses[k]`` (pushes may exceed the limit);
4. integrate: one RK4 step of the plant with a held.

The run stops early only if the state leaves the finite range (``sim.simulate.DIVERGENCE_BOUND``);
its later samples repeat the last state. ``kernel.perturbed`` computes the same runs compiled.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import batch_repr, record_repr
from ..exceptions import SimulationError
from ..sim.simulate import DIVERGENCE_BOUND
from .plants import Plant

__all__ = ["Disturbance", "Run", "run_reference"]


@dataclass(frozen=True, eq=False)
class Disturbance:
    """What happens between controller and plant in one run (module doc); defaults: nothing.

    Attributes:
        delay: steps by which the measured state is old (the benchmark's int(delay / dt)).
        velocity_noise: added to the measured velocities ``(N, n)``, rad/s, or None.
        torque_noise: added to the torque before the clip ``(N, n)``, N m, or None.
        response: the actuator's k in a ← a + k (u − a) (1: the command is applied).
        pulses: added to the applied torque after the clip ``(N, n)``, N m, or None.
    """

    delay: int = 0
    velocity_noise: np.ndarray | None = None
    torque_noise: np.ndarray | None = None
    response: float = 1.0
    pulses: np.ndarray | None = None

    def __repr__(self) -> str:
        return record_repr(
            "Disturbance",
            delay=self.delay,
            velocity_noise=self.velocity_noise is not None,
            torque_noise=self.torque_noise is not None,
            response=self.response,
            pulses=self.pulses is not None,
        )

    def check(self, N: int, n: int) -> None:
        """Raise ``SimulationError`` unless the streams are ``(N, n)`` finite numbers."""
        if int(self.delay) != self.delay or self.delay < 0:
            raise SimulationError(f"delay = {self.delay!r}: must be a whole number of steps >= 0")
        if not np.isfinite(self.response):
            raise SimulationError(f"response = {self.response!r}: must be a finite number")
        for name in ("velocity_noise", "torque_noise", "pulses"):
            a = getattr(self, name)
            if a is not None and (np.shape(a) != (N, n) or not np.all(np.isfinite(a))):
                raise SimulationError(f"{name} must be (N, n) = ({N}, {n}) finite numbers, got shape {np.shape(a)}")


@dataclass(frozen=True, eq=False)
class Run:
    """One closed-loop run: ``q, v`` ``(N+1, n)`` rad and rad/s, ``tau`` the applied torques
    ``(N, n)`` N m, ``diverged`` and ``stop`` (the last step integrated)."""

    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    diverged: bool
    stop: int

    def __repr__(self) -> str:
        return batch_repr(self)


def _rk4(plant: Plant, q: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    f = plant.forward
    a1 = f(q, v, a)
    q2, v2 = q + 0.5 * dt * v, v + 0.5 * dt * a1
    a2 = f(q2, v2, a)
    q3, v3 = q + 0.5 * dt * v2, v + 0.5 * dt * a2
    a3 = f(q3, v3, a)
    q4, v4 = q + dt * v3, v + dt * a3
    a4 = f(q4, v4, a)
    return q + dt / 6.0 * (v + 2 * v2 + 2 * v3 + v4), v + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)


def run_reference(
    controller: Any,
    plant: Plant,
    x0: np.ndarray,
    N: int,
    dt: float,
    limit: np.ndarray,
    disturbance: Disturbance | None = None,
) -> Run:
    """Run ``controller`` (``ctrl.batch(t, X)``, ``reset()``) on ``plant`` for N steps of dt s
    from ``x0 (2n,)`` under ``disturbance``, clipping to ``limit (n,)`` N m (module doc)."""
    n = plant.arm.n
    dist = Disturbance() if disturbance is None else disturbance
    dist.check(N, n)
    lim = np.asarray(limit, dtype=float)
    if lim.shape != (n,) or np.any(np.isnan(lim)) or np.any(lim < 0):
        raise SimulationError(f"limit must be (n,) = ({n},) bounds >= 0 N m, got {np.shape(limit)}")
    x0 = np.asarray(x0, dtype=float)
    q = np.empty((N + 1, n))
    v = np.empty((N + 1, n))
    tau = np.zeros((N, n))
    q[0], v[0] = x0[:n], x0[n:]
    controller.reset()
    last = np.zeros(n)
    stop, diverged = N, False
    for k in range(N):
        j = max(k - int(dist.delay), 0)
        y = np.concatenate([q[j], v[j]])
        if dist.velocity_noise is not None:
            y[n:] += dist.velocity_noise[k]
        u = np.asarray(controller.batch(k * dt, y[None]), dtype=float)[0]
        a = last + dist.response * (u - last)
        if dist.torque_noise is not None:
            a = a + dist.torque_noise[k]
        a = np.clip(a, -lim, lim)
        if dist.pulses is not None:
            a = a + dist.pulses[k]
        last = a
        tau[k] = a
        qn, vn = _rk4(plant, q[k], v[k], a, dt)
        if not (np.all(np.abs(qn) < DIVERGENCE_BOUND) and np.all(np.abs(vn) < DIVERGENCE_BOUND)):
            q[k + 1 :], v[k + 1 :] = q[k], v[k]
            stop, diverged = k, True
            break
        q[k + 1], v[k + 1] = qn, vn
    return Run(q, v, tau, diverged, stop)
