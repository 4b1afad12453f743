"""The Python side of the compiled closed-loop runs (``kernel.perturbed``): a plan controller as
``Law`` tables, the plants and disturbances as ``Streams``, and the two calls
``perturbed_outcomes`` (R runs in parallel) and ``perturbed_trajectory`` (one run, recorded).
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

from ..exceptions import FastPathUnavailable, SimulationError
from .params import (
    NT,
    SpatialParams,
    chain_params,
    controller_table,
    geometry_params,
    joint_table,
    kernel_chain,
    kernel_scene,
    spatial_table,
)
from .perturbed import LAW_FEEDBACK, LAW_SWITCHING, Law, Streams, perturbed_batch, perturbed_row

__all__ = ["law_tables", "perturbed_outcomes", "perturbed_trajectory"]


def _f(a: Any) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


def law_tables(controller: Any, continuous: bool = False) -> tuple[Law, Any]:
    """(``Law``, the plan controller) of a ``SwitchingController`` or ``FeedbackController``, or
    of one behind a ``control.Observed`` (its observer goes into the law); ``continuous``: a
    switching controller's law at every RK4 stage (``kernel.perturbed``).

    Raises:
        FastPathUnavailable: another kind of controller, or one that takes another angle convention.
    """
    from ..control.feedback import FeedbackController
    from ..control.observer import Observed
    from ..control.switching import SwitchingController

    est: tuple[bool, float, float, float, float] = (False, 1.0, 1.0, 1.0, 0.0)
    if isinstance(controller, Observed):
        o = controller.observer
        est = (True, float(o.dt), float(o.alpha), float(o.beta), float(o.gamma))
        controller = controller.controller
    if getattr(controller, "convention", None) is not None:
        raise FastPathUnavailable("the kernel runs controllers in the toolkit's angles (convention=None)")
    n = int(controller.n)
    hold = controller.hold
    if hold is not None:
        hK = np.zeros((n, 2 * n))
        hK[list(hold.active)] = hold.K
        hparts = (
            True,
            _f(hold.u),
            hK,
            _f(hold.goal),
            _f(hold.limit),
            _f(hold.P),
            -1.0 if hold.region is None else float(hold.region),
        )
    else:
        hparts = (
            False,
            np.zeros(n),
            np.zeros((n, 2 * n)),
            np.zeros(2 * n),
            np.zeros(n),
            np.zeros((2 * n, 2 * n)),
            -1.0,
        )
    Nc = int(controller.N)
    if continuous and (est[0] or not isinstance(controller, SwitchingController)):
        raise SimulationError("continuous=True is the switching controller's own law: no observer, no feedback plan")
    if isinstance(controller, SwitchingController):
        family = controller.family
        C = len(family)
        KP, KV = controller.gains
        genes = np.ascontiguousarray(controller.genes[controller.segments[:Nc]], dtype=np.int64)
        empty = (np.zeros((1, n)), np.zeros((1, n, 2 * n)), np.zeros((1, 2 * n)), np.zeros(n))
        law = Law(
            LAW_SWITCHING,
            Nc,
            genes,
            _f(KP).reshape(C, n),
            _f(KV).reshape(C, n),
            *empty,
            *hparts,
            *est,
            bool(continuous),
        )
        return law, controller
    if isinstance(controller, FeedbackController):
        act = list(controller.active)
        U = np.zeros((Nc, n))
        U[:, act] = controller.u
        KF = np.zeros((Nc, n, 2 * n))
        KF[:, act, :] = controller.K
        flim = np.full(n, np.inf) if controller.limit is None else _f(controller.limit)
        law = Law(
            LAW_FEEDBACK,
            Nc,
            np.zeros(1, dtype=np.int64),
            np.zeros((1, n)),
            np.zeros((1, n)),
            U,
            KF,
            _f(controller.xs),
            flim,
            *hparts,
            *est,
            False,
        )
        return law, controller
    raise FastPathUnavailable(
        f"the kernel runs switching and feedback plan controllers, not {type(controller).__name__}"
    )


#: A disturbance of nothing (the fields of ``robustness.reference.Disturbance``).
_NOTHING = SimpleNamespace(delay=0, response=1.0, velocity_noise=None, torque_noise=None, pulses=None)


def _streams(plants: Any, disturbances: Any, N: int, n: int, spatial: bool) -> Streams:
    R = len(plants)
    disturbances = [_NOTHING if d is None else d for d in disturbances]
    tables: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    JP = np.empty((R, n, joint_table(chain_params(plants[0].arm)).shape[1]))
    T3P = np.zeros((R, n, NT))
    for r, p in enumerate(plants):
        if id(p) not in tables:
            ch = chain_params(p.arm)
            if isinstance(ch, SpatialParams) != spatial:
                raise FastPathUnavailable("a plant is of another kind of chain than the controller's model")
            tables[id(p)] = (joint_table(ch), spatial_table(ch) if isinstance(ch, SpatialParams) else np.zeros((n, NT)))
        JP[r], T3P[r] = tables[id(p)]
    rotor = np.stack([_f(p.rotor) for p in plants])
    coulomb = np.stack([_f(p.coulomb) for p in plants])
    delay = np.array([int(d.delay) for d in disturbances], dtype=np.int64)
    response = np.array([float(d.response) for d in disturbances])

    def stream(name: str) -> np.ndarray:
        got = [getattr(d, name) for d in disturbances]
        if all(g is None for g in got):
            return np.zeros((R, 0, n))
        out = np.zeros((R, N, n))
        for r, g in enumerate(got):
            if g is not None:
                out[r] = g
        return out

    return Streams(
        JP, T3P, rotor, coulomb, delay, response, stream("velocity_noise"), stream("torque_noise"), stream("pulses")
    )


def _setup(
    controller: Any,
    plants: Any,
    x0: Any,
    N: int,
    limit: Any,
    scene: Any,
    task: Any,
    weights: Any = None,
    continuous: bool = False,
) -> tuple:
    from ..control.switching import SwitchingController

    law, controller = law_tables(controller, continuous)
    model_arm = controller.arm if isinstance(controller, SwitchingController) else None
    arm = plants[0].arm if model_arm is None else model_arm
    n = arm.n
    chain = chain_params(arm)
    spatial = isinstance(chain, SpatialParams)
    if model_arm is not None:
        family = controller.family
        w = None if weights is None else _f(weights)
        J = joint_table(chain, family, controller.goal, w)
        kchain = kernel_chain(
            chain,
            J,
            controller_table(family),
            np.array(arm.passive, dtype=np.int64),
            family.singular_tol,
            False,
            family.torque_limit is not None,
        )
    else:
        kchain = kernel_chain(
            chain,
            joint_table(chain),
            np.array([[1, *range(n)]], dtype=np.int64),
            np.array(arm.passive, dtype=np.int64),
            1e-2,
        )
    geometry = geometry_params(scene.arm, scene) if scene is not None and scene.obstacles else None
    path = None if task is None else task.path_points
    kscene = kernel_scene(geometry, n, path, spatial)
    x0 = _f(np.asarray(x0).reshape(-1))
    lim = _f(limit)
    if x0.shape != (2 * n,) or lim.shape != (n,):
        raise SimulationError(f"x0 must be (2n,) = ({2 * n},) and limit (n,) = ({n},); got {x0.shape}, {lim.shape}")
    return law, kchain, kscene, x0, lim, spatial, n


def perturbed_outcomes(
    controller: Any,
    plants: Any,
    disturbances: Any,
    x0: Any,
    N: int,
    dt: float,
    limit: Any,
    *,
    scene: Any = None,
    task: Any = None,
    threads: int | None = None,
    weights: Any = None,
    continuous: bool = False,
) -> tuple[np.ndarray, ...]:
    """(final (R, 2n), clearance (R,), deviation (R,), diverged (R,), E (R,), terminal (R,)) of
    the runs (``robustness.engine.simulate``'s arguments); E and the terminal cost with the
    state weights ``weights (2n,)`` toward a switching controller's goal (0 without them);
    ``continuous``: its law at every RK4 stage on the plant's state (then no disturbance)."""
    import numba

    R = len(plants)
    if R == 0:
        raise SimulationError("no runs: give at least one plant and disturbance")
    law, kchain, kscene, x0, lim, spatial, n = _setup(
        controller, plants, x0, N, limit, scene, task, weights, continuous
    )
    st = _streams(plants, disturbances, int(N), n, spatial)
    if continuous and (
        st.vnoise.size or st.tnoise.size or st.pulses.size or st.delay.any() or (st.response != 1).any()
    ):
        raise SimulationError("continuous=True runs the plan's own law: give no disturbance")
    res = np.empty((R, 2 * n + 5))
    th = max(1, min(int(threads or numba.get_num_threads()), R))
    perturbed_batch(x0, int(N), float(dt), lim, kchain, law, kscene, st, res, th)
    return (
        res[:, : 2 * n],
        res[:, 2 * n],
        res[:, 2 * n + 1],
        res[:, 2 * n + 2] > 0.5,
        res[:, 2 * n + 3],
        res[:, 2 * n + 4],
    )


def perturbed_trajectory(
    controller: Any, plant: Any, disturbance: Any, x0: Any, N: int, dt: float, limit: Any, continuous: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, v (N+1, n), applied τ (N, n)) of one run, for comparison with the reference."""
    law, kchain, kscene, x0, lim, spatial, n = _setup(
        controller, [plant], x0, N, limit, None, None, continuous=continuous
    )
    st = _streams([plant], [disturbance], int(N), n, spatial)
    rq, rv, rtau = np.empty((N + 1, n)), np.empty((N + 1, n)), np.zeros((N, n))
    res = np.empty(2 * n + 5)
    perturbed_row(0, x0, int(N), float(dt), lim, kchain, law, kscene, st, res, True, rq, rv, rtau)
    return rq, rv, rtau
