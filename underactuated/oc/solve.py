"""The solver of the optimal-control polish and its result: FDDP over the continuation stages
(``_solve_stage``), the replay of the controller in the toolkit's own simulator (``replay``), the
metrics of a motion as a run has them (``motion_metrics``), where a motion comes too close to an
obstacle (``closest_contact``, ``describe_contact``) and ``polish``, which returns a ``Polished``
(with one ``StageInfo`` per stage). SIGINT and SIGTERM stop a polish between two FDDP iterations
(``Interrupts``, ``PolishInterrupted``).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import PolishError
from ..robot.model import Arm
from ..sim.objectives import RawScores, evaluate, state_cost
from .interrupts import Interrupts, PolishInterrupted
from .problem import build_problem, check_inputs
from .settings import PolishSettings, require_crocoddyl

log = logging.getLogger("underactuated.polish")  # the name of its log lines before the re-cut

#: Largest difference (rad or rad/s) between the replays at dt and at dt/substeps that passes
#: without a warning.
INTEGRATION_WARNING = 1e-3


# ---------------------------------------------------------------------------------- output
@dataclass(frozen=True)
class StageInfo:
    """One continuation stage.

    Attributes:
        terminal_weight: its weight of the terminal goal cost.
        iterations: FDDP iterations.
        cost: final cost of the problem.
        gap: largest dynamics gap ‖f(x_k, u_k) − x_k+1‖∞ at the end (``solver.ffeas``).
        stop: FDDP's stopping criterion Σ_k ‖Q_u,k‖² at the end.
        wall_time_s: its wall time, s.
        reason: why it ended: ``"stop"`` (FDDP's criterion), ``"cost"`` (cost stationary within
            ``cost_tolerance``), ``"iterations"`` (``max_iterations`` reached), ``"failed"``
            (FDDP gave up: regularisation at its maximum) or ``"interrupted"`` (SIGINT or SIGTERM;
            only in ``PolishInterrupted.stages``).
    """

    terminal_weight: float
    iterations: int
    cost: float
    gap: float
    stop: float
    wall_time_s: float
    reason: str

    @property
    def converged(self) -> bool:
        return self.reason in ("stop", "cost")


@dataclass(frozen=True, eq=False)
class Polished:
    """A polished motion: the controller and its replay in the toolkit's simulator.

    Attributes:
        t: sample times ``(N+1,)``, s.
        q, v: replayed joint positions and velocities at dt ``(N+1, n)``, rad and rad/s.
        tau: applied joint torques ``(N+1, n)``, N m: row k is held on [t_k, t_k+1) (the last row
            repeats row N−1); zero on the passive joints.
        u: feedforward torques of the active joints ``(N, m)``, N m (``active`` gives the joints).
        K: feedback gains ``(N, m, 2n)``: τ_A = u_k + K_k (xs_k − x), x = [q; v].
        xs: the solver's states ``(N+1, 2n)``.
        active: the active joints (0-based).
        metrics: the replay's metrics at dt (``final_error``, ``final_velocity_max``,
            ``min_clearance``, ``max_path_deviation``, ``peak_torque``, ``E``, ``feasible``, ...),
            ``replay_gap`` (max |x − xs| of the replay at dt), ``torque_box`` (the active joints'
            bounds, N m, of the scenario's ``torque_limit``: the solve is SolverBoxFDDP and the
            replay clips to them; None without one), ``box_violation`` (how far the solver's own
            u left the box, 0 when it held), ``fine`` (the same metrics of the
            replay at dt / substeps), ``integration_gap`` (max |x_dt − x_fine| at the samples) and
            ``contact`` (``closest_contact`` of the replay at dt where it enters an obstacle or the
            scenario's ``clearance_margin``, else None; ``describe_contact`` words it) and
            ``cost_terms_skipped`` (the run's ``"module:function"`` cost terms left out of
            ``objective``: not imported, ``polish``'s ``trust_cost_terms``; empty when none were).
        stages: one ``StageInfo`` per continuation stage.
        converged: the last stage ended converged (``StageInfo.reason`` ``"stop"`` or ``"cost"``);
            else the controller is FDDP's last accepted iterate, the best it found.
        wall_time_s: the whole polish (problem, solves, replays), s.
        settings: the settings used.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    u: np.ndarray
    K: np.ndarray
    xs: np.ndarray
    active: tuple[int, ...]
    metrics: dict[str, Any]
    stages: tuple[StageInfo, ...]
    converged: bool
    wall_time_s: float
    settings: PolishSettings = field(repr=False)

    def controller(self, result: Any, hold: Any = True, convention: str | None = None, **lqr: Any) -> Any:
        """This motion as a controller (``control.FeedbackController``): τ_A = u_k + K_k (x*_k − x)
        with x sampled at t_k and held over the sample period, as ``replay`` integrates it, ending
        in the LQR hold at the goal after T (``hold`` and ``convention`` as ``Result.controller``).
        ``result``: the run it polishes (its scenario gives the goal, dt and torque limit)."""
        from ..control import feedback_controller

        return feedback_controller(self, result.scenario, hold=hold, convention=convention, **lqr)

    @property
    def iterations(self) -> int:
        """FDDP iterations over all stages."""
        return sum(s.iterations for s in self.stages)


# ---------------------------------------------------------------------------------- replay
def replay(
    arm: Arm,
    x0: np.ndarray,
    u: np.ndarray,
    K: np.ndarray,
    xs: np.ndarray,
    dt: float,
    substeps: int = 1,
    check: Callable[[], None] | None = None,
    limit: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate the arm under the sampled feedback controller (u_k, K_k, xs_k).

    On [t_k, t_k+1) the active torques τ_A = u_k + K_k (xs_k − x(t_k)) are computed at t_k and
    held; τ_P = 0. RK4 with step dt / substeps through ``Arm.forward_dynamics`` (Pinocchio ABA
    with the toolkit's joint friction).

    Args:
        arm: the arm (n joints, m active).
        x0: initial state ``(2n,)`` = [q; v], rad and rad/s.
        u: feedforward torques ``(N, m)``, N m; K: gains ``(N, m, 2n)``; xs: states ``(N+1, 2n)``.
        dt: sample period, s; substeps: RK4 steps per sample period.
        check: called before each sample period (``polish``: raises ``PolishInterrupted`` after
            a signal).
        limit: the active torques' bounds ``(m,)``, N m: τ_A is clipped to them (the torque
            box: the feedback may ask for more than the solver's u did); None: no clipping.

    Returns:
        q, v ``(N+1, n)`` at t_k = k dt, and the applied torques tau ``(N+1, n)`` (row N repeats
        row N−1).
    """
    n, act = arm.n, list(arm.active)
    N = u.shape[0]
    q = np.empty((N + 1, n))
    v = np.empty((N + 1, n))
    tau = np.zeros((N + 1, n))
    q[0], v[0] = x0[:n], x0[n:]
    h = dt / substeps
    fd = arm.forward_dynamics
    for k in range(N):
        if check is not None:
            check()
        qk, vk = q[k], v[k]
        tau[k, act] = u[k] + K[k] @ (xs[k] - np.concatenate([qk, vk]))
        if limit is not None:
            tau[k, act] = np.clip(tau[k, act], -limit, limit)
        t = tau[k]
        for _ in range(substeps):
            a1 = fd(qk, vk, t)
            v2 = vk + 0.5 * h * a1
            a2 = fd(qk + 0.5 * h * vk, v2, t)
            v3 = vk + 0.5 * h * a2
            a3 = fd(qk + 0.5 * h * v2, v3, t)
            v4 = vk + h * a3
            a4 = fd(qk + h * v3, v4, t)
            qk = qk + h / 6.0 * (vk + 2 * v2 + 2 * v3 + v4)
            vk = vk + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        q[k + 1], v[k + 1] = qk, vk
    tau[N] = tau[N - 1]
    return q, v, tau


def motion_metrics(scenario: Any, q: np.ndarray, v: np.ndarray, tau: np.ndarray, genes: np.ndarray) -> dict[str, Any]:
    """Metrics of a motion ``q, v, tau (N+1, n)`` of ``scenario``'s task, as a run's
    ``result.json`` has them (``search.result_metrics`` of the raw scores ``objectives.evaluate``
    makes under the scenario's objective, which imports its cost terms): ``final_error`` (rad),
    ``final_velocity_max`` (rad/s), ``min_clearance`` (coal, m; None without obstacles),
    ``max_path_deviation`` (m; None without a path), ``peak_torque`` per joint (N m), ``E``,
    ``terminal_cost``, ``objective``, ``limit_violation`` (``{"position": rad, "velocity": rad/s}``
    beyond the scenario's joint limits; None without ``limits``), ``feasible`` (collision-free, on
    the path, within the joint limits and the final and rest tolerances)."""
    from ..search import result_metrics
    from ..sim.simulate import Trajectory

    task, arm = scenario.task, scenario.arm
    n, N = arm.n, q.shape[0] - 1
    goal = task.goal
    E, terminal = state_cost(q[None], v[None], goal, task.weights)
    clearance = scenario.scene.clearance(q).min() if task.has_obstacles else np.inf
    tip = arm.tip_position(q)
    deviation = task.path_deviation(tip[None])[0] if task.path_points is not None else 0.0
    limit_position, limit_velocity = (
        task.limits.violation(q[None], v[None]) if task.limits is not None else (None, None)
    )
    raw = RawScores(
        E=E,
        terminal=terminal,
        clearance=np.array([clearance]),
        deviation=np.array([deviation]),
        final_error=np.array([np.abs(q[-1] - goal[:n]).max()]),
        final_q=q[-1:].copy(),
        final_v=v[-1:].copy(),
        diverged=np.array([not (np.all(np.isfinite(q)) and np.all(np.isfinite(v)))]),
        singular=np.array([False]),
        stop=np.array([N]),
        singular_events=np.array([0]),
        saturated_events=np.array([0]),
        limit_position=limit_position,
        limit_velocity=limit_velocity,
    )
    tr = Trajectory(
        t=np.arange(N + 1) * task.dt,
        q=q,
        v=v,
        tau=tau,
        active=np.zeros(N + 1, dtype=np.intp),
        tip=tip,
        genes=np.asarray(genes),
        diverged=bool(raw.diverged[0]),
        singular=False,
        singular_events=0,
        saturated_events=0,
        stop=N,
    )
    m = result_metrics(
        scenario,
        np.asarray(genes),
        evaluate(raw, scenario.objective),
        tr,
        0.0,
        0,
        0,
        backend=("polish", ""),
    )
    keep = (
        "final_q",
        "final_qd",
        "final_error",
        "final_velocity_max",
        "min_clearance",
        "max_path_deviation",
        "peak_torque",
        "effort_limit",
        "effort_exceeded",
        "limit_violation",
        "E",
        "terminal_cost",
        "objective",
        "feasible",
        "infeasible_reasons",
    )
    return {k: m[k] for k in keep}


def closest_contact(scenario: Any, q: np.ndarray, dt: float) -> dict[str, Any] | None:
    """Where a motion ``q (N+1, n)`` sampled every ``dt`` comes closest to the scenario's
    obstacles (coal's signed distances at the samples, as ``min_clearance``): ``link`` (the joint
    name of the link), ``obstacle`` (its index in ``scenario.obstacles``), ``shape``, ``center``,
    ``clearance`` (m; negative: inside) and ``t`` (s); None without obstacles."""
    scene = scenario.scene
    if not scene.obstacles:
        return None
    d = scene.distances(q)  # (N+1, links, obstacles)
    k, link, ob = (int(i) for i in np.unravel_index(int(np.argmin(d)), d.shape))
    return {
        "link": scenario.arm.joint_names[link],
        "obstacle": ob,
        "shape": scene.obstacles[ob].shape,
        "center": [float(c) for c in scene.obstacles[ob].center],
        "clearance": float(d[k, link, ob]),
        "t": k * float(dt),
    }


def describe_contact(contact: dict[str, Any], margin: float = 0.0) -> str:
    """``closest_contact`` in words: "collides: the link of joint 'joint2' is 0.031 m inside
    obstacle 0 (circle at (1.2, 0.4)) at t = 2.35 s" (or, clear of it but within ``margin``:
    "comes within the clearance margin ...")."""
    where = (
        f"obstacle {contact['obstacle']} ({contact['shape']} at ({', '.join(f'{c:.3g}' for c in contact['center'])}))"
    )
    c, link = contact["clearance"], f"the link of joint {contact['link']!r}"
    if c < 0:
        return f"collides: {link} is {-c:.3g} m inside {where} at t = {contact['t']:.4g} s"
    return (
        f"comes within the clearance margin ({margin:g} m): {link} is {c:.3g} m from {where} at "
        f"t = {contact['t']:.4g} s"
    )


# ---------------------------------------------------------------------------------- the solver
def _solve_stage(
    crocoddyl: Any,
    solver: Any,
    xs: list[np.ndarray],
    us: list[np.ndarray],
    weight: float,
    reg: float,
    settings: PolishSettings,
    feasible: bool,
    callbacks: Sequence[Any] = (),
    interrupts: Interrupts | None = None,
) -> tuple[StageInfo, float]:
    """Run FDDP from (xs, us) (a rollout if ``feasible``) in chunks of ``cost_window``
    iterations until a criterion of ``StageInfo.reason`` ends the stage; return its record and
    the regularisation reached. ``callbacks`` (crocoddyl callbacks) are called after each
    iteration, after the polish's own counter.

    A signal recorded by ``interrupts`` ends the stage (``"interrupted"``) after at most one more
    iteration: the counter, called from C++, cannot raise, so it makes FDDP give up instead (every
    step then raises the regularisation, whose maximum is set below it: FDDP returns after its
    next step); the settings it changed are restored when the solve returns."""
    keep = {"th_stepInc": solver.th_stepInc, "reg_max": solver.reg_max}

    class Count(crocoddyl.CallbackAbstract):
        def __init__(self) -> None:
            crocoddyl.CallbackAbstract.__init__(self)
            self.n = 0
            self.ending = False

        def __call__(self, _solver: Any) -> None:
            self.n += 1
            if interrupts is not None and interrupts.received is not None and not self.ending:
                self.ending = True
                _solver.th_stepInc = 1.0
                _solver.reg_max = 0.0

    count = Count()
    solver.setCallbacks([count, *callbacks])
    t0 = time.perf_counter()
    last = float(solver.problem.calc(xs, us)) if feasible else None
    reason = "iterations"
    while count.n < settings.max_iterations:
        if interrupts is not None and interrupts.received is not None:
            reason = "interrupted"
            break
        chunk = min(settings.cost_window, settings.max_iterations - count.n)
        before = count.n
        ok = bool(solver.solve(xs, us, chunk, False, reg))
        if count.ending:
            solver.th_stepInc, solver.reg_max = keep["th_stepInc"], keep["reg_max"]
        xs, us = list(solver.xs), list(solver.us)
        reg = max(float(solver.preg), settings.init_reg)
        cost, gap = float(solver.cost), float(solver.ffeas)
        if interrupts is not None and interrupts.received is not None:
            reason = "interrupted"
            break
        if ok:
            reason = "stop"
            break
        if count.n - before < chunk:  # FDDP returned early without converging: it gave up
            reason = "failed"
            break
        closed = gap <= 1e-12
        if closed and last is not None and last - cost <= settings.cost_tolerance * abs(cost):
            reason = "cost"
            break
        last = cost if closed else None
    solver.setCallbacks([])
    info = StageInfo(
        float(weight),
        count.n,
        float(solver.cost),
        float(solver.ffeas),
        float(solver.stop),
        time.perf_counter() - t0,
        reason,
    )
    return info, reg


# ---------------------------------------------------------------------------------- polish
def _scored_here(scenario: Any) -> bool:
    """Whether ``scenario`` has scored in this process: its objective, which imports its cost
    terms, is built (``Scenario.objective`` is cached): a result of ``optimize`` here, or a loaded
    one the caller scored; loading a run builds it not."""
    return "objective" in vars(scenario)


def _scoring(scenario: Any, trust_cost_terms: bool) -> tuple[Any, list[str]]:
    """The scenario the polished motion is scored under (``motion_metrics``), and the cost terms
    left out: ``scenario`` itself, or a copy (the same runtime) without its references.

    The run's ``"module:function"`` references are imported only if the caller trusts them
    (``trust_cost_terms``) or the scenario already imported them (``_scored_here``): a received
    run folder whose ``result.json`` names a module next to it would otherwise run that module.
    Terms given as callables are the caller's own objects (never in a loaded run): kept."""
    refs = [str(t) for t in scenario.config.cost_terms if not callable(t)]
    if trust_cost_terms or not refs or _scored_here(scenario):
        scenario.objective  # noqa: B018 - imports them now: an unimportable one fails before the solve
        return scenario, []
    kept = tuple(t for t in scenario.config.cost_terms if callable(t))
    log.warning(
        "polish: the run's cost terms %s are left out of the polished motion's objective (not imported: "
        "importing them runs the code they name; pass trust_cost_terms=True, or --trust-cost-terms, if you "
        "trust this run); metrics['cost_terms_skipped'] lists them",
        ", ".join(refs),
    )
    return type(scenario)(dataclasses.replace(scenario.config, cost_terms=kept), scenario.runtime), refs


def polish(
    result: Any,
    settings: PolishSettings | None = None,
    callbacks: Sequence[Any] = (),
    *,
    trust_cost_terms: bool = False,
) -> Polished:
    """Polish a switching motion by optimal control (the ``oc`` package doc) and replay the controller.

    Args:
        result: a ``Result`` of ``optimize`` (or ``Result.load``) with its trajectory.
        settings: weights, tolerances and budgets (default ``PolishSettings()``).
        callbacks: crocoddyl callbacks (``crocoddyl.CallbackVerbose()``, ``CallbackLogger()``,
            your own ``CallbackAbstract``), called by FDDP after every iteration of every stage.
        trust_cost_terms: import the run's ``"module:function"`` cost terms to score the polished
            motion (its ``objective``). Off by default: importing runs the code they name, and a
            run folder from elsewhere can name any module (one of its own, beside it). Without
            it, terms of a scenario that has not scored in this process (a loaded run) are left
            out of ``metrics["objective"]`` and listed in ``metrics["cost_terms_skipped"]`` (the
            solve never uses them); a result of ``optimize`` in this process has imported them
            already and keeps them.

    Returns:
        A ``Polished``: the controller (u, K, xs), its replay at dt (t, q, v, tau), the metrics
        of the replays at dt and dt / substeps, and the solver's stages. ``converged`` is False
        when the last stage ended by its iteration budget or a failure of FDDP (its last
        accepted iterate is returned, the best it found).

    Raises:
        PolishUnavailable: crocoddyl is missing or does not run with this Pinocchio.
        PolishError: a bad setting or result, or a scenario setting the polish cannot express;
            all raised before the solver starts.
        PolishInterrupted: SIGINT or SIGTERM (in the main thread; recorded while the polish runs,
            ``Interrupts``) stopped it after at most one more FDDP iteration, or in the replay;
            it holds the best iterate (a ``KeyboardInterrupt``: ``except Exception`` lets it by).
    """
    start = time.perf_counter()
    settings = PolishSettings() if settings is None else settings
    if not isinstance(settings, PolishSettings):
        raise PolishError(f"settings must be a PolishSettings, got {type(settings).__name__}")
    crocoddyl = require_crocoddyl()
    check_inputs(result, settings)  # before the problem is built
    callbacks = list(callbacks)
    bad = [c for c in callbacks if not isinstance(c, crocoddyl.CallbackAbstract)]
    if bad:
        raise PolishError(
            f"callbacks: {bad[0]!r} is not a crocoddyl.CallbackAbstract (e.g. crocoddyl.CallbackVerbose())"
        )
    scoring, skipped = _scoring(result.scenario, trust_cost_terms)
    with Interrupts() as interrupts:  # from here on C++ calls back into Python: signals only set a flag
        return _polish(crocoddyl, result, settings, callbacks, scoring, skipped, interrupts, start)


def _polish(
    crocoddyl: Any,
    result: Any,
    settings: PolishSettings,
    callbacks: list[Any],
    scoring: Any,
    skipped: list[str],
    interrupts: Interrupts,
    start: float,
) -> Polished:
    """``polish`` after its checks, under ``interrupts``; the motion scored as a task of ``scoring``."""
    stages: list[StageInfo] = []
    xs: list[np.ndarray] = []
    us: list[np.ndarray] = []

    def check(where: str) -> None:
        if interrupts.received is not None:
            raise PolishInterrupted(
                interrupts.received,
                where,
                sum(s.iterations for s in stages),
                stages,
                np.array(xs) if xs else None,
                np.array(us) if us else None,
            )

    problem, costs, inputs = build_problem(result, settings)
    check("while building the problem")
    arm, task, sc = inputs["arm"], inputs["task"], inputs["scenario"]
    N, dt = task.N, task.dt
    box = inputs["box"]
    # with a torque limit the box-constrained FDDP (its QP clamps u to the box at every node)
    solver = crocoddyl.SolverFDDP(problem) if box is None else crocoddyl.SolverBoxFDDP(problem)
    solver.th_stop = settings.stop_tolerance
    solver.alphas = list(settings.line_search)
    solver.th_stepInc = settings.reg_raise_below
    xs = [np.array(x) for x in inputs["x_warm"]]
    xs[0] = np.asarray(task.x0, dtype=float)
    us = [np.array(u) if box is None else np.clip(u, -box, box) for u in inputs["u_warm"]]
    reg = settings.init_reg
    path = task.path_points is not None
    total = len(settings.terminal_weights)
    for i, (w, wp) in enumerate(zip(settings.terminal_weights, settings.path_weights)):
        costs["terminal"].costs["goal"].weight = w
        if path:
            costs["running"].costs["path"].weight = wp
            costs["terminal"].costs["path"].weight = wp * dt
        log.info(
            "polish stage %d/%d w=%.3g: solving (at most %d FDDP iterations)", i + 1, total, w, settings.max_iterations
        )
        stage, reg = _solve_stage(
            crocoddyl,
            solver,
            xs,
            us,
            w,
            reg,
            settings,
            feasible=bool(stages) and stages[-1].gap <= 1e-12,
            callbacks=callbacks,
            interrupts=interrupts,
        )
        xs, us = [np.array(x) for x in solver.xs], [np.array(u) for u in solver.us]
        stages.append(stage)
        check(f"in stage {i + 1}/{total} (w={w:.3g})")
        log.info(
            "polish stage w=%.3g: %d iterations, cost %.6g, gap %.1e, %.1f s, ended by %s",
            w,
            stage.iterations,
            stage.cost,
            stage.gap,
            stage.wall_time_s,
            stage.reason,
        )
    try:  # the gains of the final iterate (those of the last iteration belong to the one before)
        solver.computeDirection(True)
    except Exception as exc:  # noqa: BLE001 - crocoddyl raises a plain RuntimeError
        log.warning("polish: the gains of the last iterate could not be recomputed (%s); using the last ones", exc)
    X = np.array(xs)
    U = np.array(us)
    K = np.array([np.array(k).reshape(U.shape[1], X.shape[1]) for k in solver.K])  # (N, m, 2n); 1-D rows when m = 1
    x0 = np.asarray(task.x0, dtype=float)
    in_replay = lambda: check("in the replay, the solve done")  # noqa: E731
    q, v, tau = replay(arm, x0, U, K, X, dt, check=in_replay, limit=box)
    qf, vf, tauf = replay(arm, x0, U, K, X, dt, settings.substeps, check=in_replay, limit=box)
    metrics = motion_metrics(scoring, q, v, tau, result.genes)
    metrics["replay_gap"] = float(np.abs(np.concatenate([q, v], axis=1) - X).max())
    metrics["torque_box"] = None if box is None else box.tolist()
    # how far the solver's own u left its box (0 when its QP held: crocoddyl issue #1512 skipped it)
    metrics["box_violation"] = None if box is None else float(np.maximum(np.abs(U) - box, 0.0).max())
    metrics["fine"] = motion_metrics(scoring, qf, vf, tauf, result.genes)
    metrics["integration_gap"] = float(max(np.abs(q - qf).max(), np.abs(v - vf).max()))
    if not metrics["integration_gap"] <= INTEGRATION_WARNING:
        log.warning(
            "polish: the replay at dt/%d differs from the one at dt by %.3g (rad or rad/s): the controller "
            "relies on the integration error of dt; check metrics['fine'] before using it",
            settings.substeps,
            metrics["integration_gap"],
        )
    contact = closest_contact(sc, q, dt)
    # where the replay enters an obstacle or its margin (None: clear of them all, or none)
    metrics["contact"] = contact if contact is not None and contact["clearance"] < sc.config.clearance_margin else None
    metrics["substeps"] = settings.substeps
    metrics["clearance_points"] = inputs["points"]
    metrics["state_weight"] = inputs["state_weight"]
    metrics["cost_terms_skipped"] = list(skipped)
    converged = stages[-1].converged
    wall_total = time.perf_counter() - start
    metrics["wall_time_s"] = wall_total
    metrics["iterations"] = [s.iterations for s in stages]
    metrics["converged"] = converged
    return Polished(
        t=np.arange(N + 1) * dt,
        q=q,
        v=v,
        tau=tau,
        u=U,
        K=K,
        xs=X,
        active=arm.active,
        metrics=metrics,
        stages=tuple(stages),
        converged=converged,
        wall_time_s=wall_total,
        settings=settings,
    )
