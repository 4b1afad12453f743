"""The toolkit's own plant closing the loop with a plan controller: RK4 on Pinocchio.

The plant may be another ``Arm`` than the controller's model (a changed mass, friction: the
controller keeps its own). Each step of ``dt`` is ``substeps`` RK4 steps; a controller with
``sampled = False`` is evaluated at every RK4 stage with the substep's start time (the
simulator's law: its mode is fixed over a step), one with ``sampled = True`` once per step of dt,
its torque held. The plant's accelerations come from Pinocchio's ABA through ``ModelPool``, the
reference engine's own calls, so a run's switching controller on its own arm reproduces the
saved trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._repr import batch_repr
from ..exceptions import SimulationError
from ..robot.model import Arm
from ..sim.simulate import DIVERGENCE_BOUND, PooledDynamics, time_grid
from .plan import PlanController


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """A closed-loop run.

    Attributes:
        t: sample times ``(N+1,)``, s.
        q, v: joint positions and velocities ``(N+1, n)``, rad and rad/s.
        tau: the torque applied from each sample ``(N+1, n)``, N m (for a sampled controller row N
            repeats row N−1; else it is the law at the last state).
        diverged: the state left the finite range (``simulate.DIVERGENCE_BOUND``); it is frozen there.
        stop: the last step integrated (N if it did not diverge).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    diverged: bool
    stop: int

    def __repr__(self) -> str:
        return batch_repr(self)

    @property
    def x(self) -> np.ndarray:
        """States ``(N+1, 2n)``."""
        return np.concatenate([self.q, self.v], axis=1)


def closed_loop(
    plant: Arm,
    controller: PlanController,
    x0: np.ndarray,
    T: float,
    dt: float | None = None,
    *,
    substeps: int = 1,
) -> ClosedLoop:
    """Run ``controller`` on ``plant`` from ``x0 (2n,)`` for ``T`` s at steps of ``dt`` (default the
    controller's) with ``substeps`` RK4 steps each (module doc). States given to the controller
    are in the toolkit's angles converted to its ``convention``."""
    n = plant.n
    if controller.n != n:
        raise SimulationError(f"the controller is for {controller.n} joints, the plant {plant.name} has {n}")
    dt = controller.dt if dt is None else float(dt)
    N = time_grid(float(T), dt)
    if int(substeps) != substeps or substeps < 1:
        raise SimulationError(f"substeps = {substeps!r}: must be a whole number >= 1")
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (2 * n,) or not np.all(np.isfinite(x0)):
        raise SimulationError(f"x0 must be (2n,) = ({2 * n},) finite numbers, got shape {x0.shape}")
    conv = controller.convention
    dyn = PooledDynamics(plant)
    controller.reset()

    def law(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        X = np.concatenate([q, v])[None]
        if conv is not None:
            X = conv.from_toolkit(X)
        return controller.batch(t, X)

    def accel(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return dyn.forward(q[None], v[None], tau)[0]

    q = np.empty((N + 1, n))
    v = np.empty((N + 1, n))
    tau = np.zeros((N + 1, n))
    q[0], v[0] = x0[:n], x0[n:]
    h = dt / substeps
    stop, diverged = N, False
    for k in range(N):
        qk, vk = q[k], v[k]
        for j in range(substeps):
            ts = k * dt + j * h
            if controller.sampled:
                if j == 0:
                    t1 = law(k * dt, qk, vk)
                t2 = t3 = t4 = t1
            else:
                t1 = law(ts, qk, vk)
            if j == 0:
                tau[k] = t1[0]
            a1 = accel(qk, vk, t1)
            v2 = vk + 0.5 * h * a1
            q2 = qk + 0.5 * h * vk
            if not controller.sampled:
                t2 = law(ts, q2, v2)
            a2 = accel(q2, v2, t2)
            v3 = vk + 0.5 * h * a2
            q3 = qk + 0.5 * h * v2
            if not controller.sampled:
                t3 = law(ts, q3, v3)
            a3 = accel(q3, v3, t3)
            v4 = vk + h * a3
            q4 = qk + h * v3
            if not controller.sampled:
                t4 = law(ts, q4, v4)
            a4 = accel(q4, v4, t4)
            qk = qk + h / 6.0 * (vk + 2 * v2 + 2 * v3 + v4)
            vk = vk + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        if not (
            np.all(np.isfinite(qk) & (np.abs(qk) < DIVERGENCE_BOUND))
            and np.all(np.isfinite(vk) & (np.abs(vk) < DIVERGENCE_BOUND))
        ):
            q[k + 1 :], v[k + 1 :], tau[k + 1 :] = q[k], v[k], tau[k]
            stop, diverged = k, True
            break
        q[k + 1], v[k + 1] = qk, vk
    if not diverged:
        tau[N] = tau[N - 1] if controller.sampled else law(N * dt, q[N], v[N])[0]
    return ClosedLoop(np.arange(N + 1) * dt, q, v, tau, diverged, stop)
