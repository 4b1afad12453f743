"""Optimal-control polish of a switching motion with crocoddyl (the ``oc`` extra).

``polish(result)`` turns a ``Result`` of ``optimize`` into a time-varying feedback controller
(u_k, K_k) for the same arm and task, found by crocoddyl's FDDP warm-started from the switching
motion (its states ``result.trajectory.q``/``.v`` and torques ``.tau``). It is not the search's
single-gene polish stage (``stages``): that one changes a PSC sequence, this one leaves PSCs behind.

The optimal-control problem, over the scenario's N = T/dt steps:

- dynamics: Pinocchio's ABA of ``arm.model`` (``DifferentialActionModelFreeFwdDynamics``),
  integrated by RK4 at dt with the control held over each step (``IntegratedActionModelRK``);
- controls: u ``(m,)`` on the active joints only, through ``PassiveJointActuation``: the
  generalised force into ABA is S u − D v, with S ``(n, m)`` selecting the active joints and D
  the URDF viscous damping the toolkit applies itself (``Arm.joint_friction``; Pinocchio's ABA does
  not). The applied passive torque is zero by construction. Coulomb friction (F sign v, not
  smooth) is refused;
- running costs (integrated by RK4, so each is a rate times dt; crocoddyl's quadratic is ½‖r‖²):
  ``control_weight`` ½‖u‖², ``state_weight`` ½‖x − x_goal‖², obstacle clearance (below) and, for
  tracking tasks, ``path_weight`` ½‖tip − closest path point‖²;
- terminal cost: w ½‖x_N − x_goal‖², w raised by continuation over ``terminal_weights`` (each
  stage warm-started from the previous solution; the path weight rises with it), plus the
  clearance and path terms at x_N.

Clearance. Each link is a capsule of radius r around a segment (``Scene.capsules``); points are
placed along the segment, both ends included, with spacing s ≤ ``point_spacing``. Every point
of the segment lies within s/2 of a sample point, and the distance to any set is 1-Lipschitz, so
point distances ≥ r + margin + s/2 guarantee a capsule clearance ≥ margin (for a box or capsule
obstacle; a Python residual with crocoddyl's quadratic barrier). For a sphere (a circle in the
plane) of radius R the bound is tighter: if both ends of a chord of length s are at least ρ from
the centre, every point of it is at least sqrt(ρ² − s²/4) from it, so ρ = sqrt((R + r + margin)²
+ s²/4) suffices (C++ frame-translation residuals with ``ActivationModel2NormBarrier``). The
margin is the scenario's ``clearance_margin`` plus ``clearance_buffer`` (the barrier is a
penalty: its optimum may enter the band by a little). Clearance is enforced at the RK4 stages
and nodes, like the toolkit's own measure (coal, at the samples t_i).

Every metric comes from replaying the controller in the toolkit's own simulator (``replay``:
Pinocchio forward dynamics ``Arm.forward_dynamics``, RK4; τ_A = u_k + K_k (x*_k − x(t_k)) held
over [t_k, t_k+1), τ_P = 0), at dt and at dt/``substeps`` to bound the integration error.

crocoddyl is imported on first use (``require_crocoddyl``), never by ``import underactuated``;
a missing crocoddyl or a Pinocchio it was not built against (an ABI mismatch segfaults inside
crocoddyl's frame residuals) raises ``PolishUnavailable`` with the install command.
"""

from __future__ import annotations

import logging
import math
import subprocess
import sys
import time
from dataclasses import dataclass, field
from importlib import util
from typing import Any

import numpy as np
import pinocchio as pin

from .collision import Obstacle
from .exceptions import PolishError, PolishUnavailable
from .model import Arm
from .objectives import RawScores, evaluate, state_cost
from .results import dist_version

log = logging.getLogger(__name__)

#: The install command of the pins below.
INSTALL_HINT = 'pip install "underactuated-psc[oc]"  (crocoddyl==3.2.1 with pin==4.0.0 and libpinocchio==4.0.0)'
#: Largest difference (rad or rad/s) between the replays at dt and at dt/substeps that passes
#: without a warning.
INTEGRATION_WARNING = 1e-3
#: crocoddyl version -> the Pinocchio versions its wheel is known to run with (others crash).
KNOWN_GOOD = {"3.2.1": ("4.0.0",)}


# ---------------------------------------------------------------------------------- the dependency
_checked: Any = None


_PROBE = """
import numpy as np, pinocchio as pin, crocoddyl
m = pin.buildSampleModelManipulator()
s = crocoddyl.StateMultibody(m)
a = crocoddyl.ActuationModelFull(s)
c = crocoddyl.CostModelSum(s, a.nu)
c.addCost("p", crocoddyl.CostModelResidual(s, crocoddyl.ResidualModelFrameTranslation(s, m.nframes - 1,
          np.zeros(3), a.nu)), 1.0)
d = crocoddyl.DifferentialActionModelFreeFwdDynamics(s, a, c)
dd = d.createData()
x = np.concatenate([pin.neutral(m), np.zeros(m.nv)])
d.calc(dd, x, np.zeros(a.nu)); d.calcDiff(dd, x, np.zeros(a.nu))
"""


def require_crocoddyl() -> Any:
    """Import crocoddyl after checking it runs with this Pinocchio; return the module.

    A crocoddyl version of ``KNOWN_GOOD`` is checked against ``pinocchio.__version__`` without
    importing it; another version is imported only after a probe in a child process (frame
    residuals, dynamics and derivatives) finished cleanly. The answer is cached.

    Raises:
        PolishUnavailable: crocoddyl is missing, or does not run with this Pinocchio (the
            message gives the versions and ``INSTALL_HINT``).
    """
    global _checked
    if _checked is not None:
        if isinstance(_checked, PolishUnavailable):
            raise _checked
        return _checked
    pin_version = str(pin.__version__)
    croc_version = dist_version("crocoddyl") or dist_version("libcrocoddyl")
    problem = None
    if util.find_spec("crocoddyl") is None:
        problem = f"crocoddyl is not installed (the optimal-control polish needs it); install it with: {INSTALL_HINT}"
    elif croc_version in KNOWN_GOOD and pin_version not in KNOWN_GOOD[croc_version]:
        problem = (f"crocoddyl {croc_version} does not run with Pinocchio {pin_version} (its wheel is built for "
                   f"Pinocchio {', '.join(KNOWN_GOOD[croc_version])}; mixing them crashes); install the matching "
                   f"pair with: {INSTALL_HINT}")
    elif croc_version not in KNOWN_GOOD:
        probe = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=300)
        if probe.returncode != 0:
            lines = probe.stderr.strip().splitlines()
            why = lines[-1] if lines else (f"killed by signal {-probe.returncode}" if probe.returncode < 0
                                           else f"exit status {probe.returncode}")
            problem = (f"crocoddyl {croc_version or '(unknown version)'} fails a check with Pinocchio {pin_version} "
                       f"({why}); install the tested pair with: {INSTALL_HINT}")
    if problem is not None:
        _checked = PolishUnavailable(problem)
        raise _checked
    import crocoddyl

    _checked = crocoddyl
    return crocoddyl


# ---------------------------------------------------------------------------------- settings and output
@dataclass(frozen=True)
class PolishSettings:
    """Weights, tolerances and budgets of ``polish`` (SI units; costs as in the module doc).

    Attributes:
        terminal_weights: weights w of the terminal goal cost w ½‖x_N − x_goal‖², one solve
            per entry, in order (continuation), each > 0.
        control_weight: weight of ½‖u‖² per second, (N m)⁻².
        state_weight: weight of ½‖x − x_goal‖² per second; None: 1e-2 for rest-to-rest tasks,
            1e-3 for tasks with a tip path (there the pull toward the goal works against the
            path: at 1e-2 the paper's tracking task ended 1e-4 m off the line with 3.6 N m peak
            torque, at 1e-3 9e-6 m with 1.3 N m). At 1e-3 the obstacle task's cost fell by about
            0.25 % per 10 iterations for 600 iterations on some seeds (FDDP creeping along the
            trade between this term and the control cost while the clearance barrier is active);
            at 1e-2 those seeds converged in 120–220 iterations.
        clearance_weight: weight of the clearance barrier per second, m⁻².
        path_weight: weight of ½ (tip–path distance)² per second in the last stage (tracking
            tasks), m⁻².
        path_ramp: the first stage's path weight as a fraction of ``path_weight`` (geometric in
            between; in (0, 1], 1: constant). Starting lower lets FDDP close the warm start's
            gaps in far fewer iterations.
        point_spacing: largest spacing s of the clearance points along a link, m.
        clearance_margin: required link–obstacle clearance, m (None: the scenario's).
        clearance_buffer: added to the margin inside the problem, m (≥ 0).
        max_iterations: FDDP iterations per continuation stage.
        stop_tolerance: FDDP's own stopping threshold on Σ_k ‖Q_u,k‖² (``solver.th_stop``).
        cost_tolerance: a stage also ends, converged, when its cost fell by less than this
            fraction over the last ``cost_window`` iterations with the dynamics gaps closed
            (0: FDDP's criterion only). Past the first few iterations FDDP (Gauss–Newton, no
            second-order dynamics) creeps along the shallow valley of the small regularisation
            costs; the end state and clearance no longer change there.
        cost_window: iterations between two cost comparisons.
        init_reg: FDDP's initial regularisation (later chunks start from the last one).
        line_search: FDDP's trial step lengths, decreasing from 1 (``solver.alphas``).
        reg_raise_below: FDDP raises its regularisation after a step no longer than this
            (``solver.th_stepInc``; it lowers it after one longer than 0.5). With crocoddyl's
            own ten halvings (down to 2⁻⁹) and 0.01, the obstacle task alternated a full step with
            a rejected search of ten trial rollouts while the regularisation bounced between two
            values; four halvings and 0.2 keep it where steps of 1/4–1/2 are accepted.
        substeps: the second replay integrates with dt / substeps (≥ 2).
    """

    terminal_weights: tuple[float, ...] = (1e2, 1e4, 1e6)
    control_weight: float = 1e-2
    state_weight: float | None = None
    clearance_weight: float = 1e5
    path_weight: float = 1e6
    path_ramp: float = 1e-2
    point_spacing: float = 0.05
    clearance_margin: float | None = None
    clearance_buffer: float = 1e-3
    max_iterations: int = 200
    stop_tolerance: float = 1e-9
    cost_tolerance: float = 1e-3
    cost_window: int = 10
    init_reg: float = 1e-9
    line_search: tuple[float, ...] = (1.0, 0.5, 0.25, 0.125)
    reg_raise_below: float = 0.2
    substeps: int = 10

    def __post_init__(self) -> None:
        try:
            weights = tuple(float(w) for w in np.atleast_1d(np.asarray(self.terminal_weights, dtype=float)))
        except (TypeError, ValueError) as exc:
            raise PolishError(f"PolishSettings.terminal_weights = {self.terminal_weights!r}: numbers > 0") from exc
        object.__setattr__(self, "terminal_weights", weights)
        if not weights or not all(math.isfinite(w) and w > 0 for w in weights):
            raise PolishError(f"PolishSettings.terminal_weights = {list(weights)}: one or more finite weights > 0")
        for key in ("control_weight", "state_weight", "clearance_weight", "path_weight", "path_ramp", "point_spacing",
                    "stop_tolerance", "init_reg"):
            value = getattr(self, key)
            if value is None and key == "state_weight":  # None: the task's default (state_weight_for)
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value)
                                                                                      and value > 0):
                raise PolishError(f"PolishSettings.{key} = {value!r}: must be a finite number > 0")
        for key in ("clearance_margin", "clearance_buffer", "cost_tolerance"):
            value = getattr(self, key)
            if value is None and key == "clearance_margin":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value)
                                                                                      and value >= 0):
                raise PolishError(f"PolishSettings.{key} = {value!r}: must be a finite number >= 0")
        try:
            steps = tuple(float(a) for a in np.atleast_1d(np.asarray(self.line_search, dtype=float)))
        except (TypeError, ValueError) as exc:
            raise PolishError(f"PolishSettings.line_search = {self.line_search!r}: step lengths in (0, 1]") from exc
        object.__setattr__(self, "line_search", steps)
        if not steps or steps[0] != 1.0 or not all(0 < b < a for a, b in zip(steps, steps[1:])):
            raise PolishError(f"PolishSettings.line_search = {list(steps)}: decreasing step lengths in (0, 1], "
                              "the first 1")
        if not (isinstance(self.reg_raise_below, (int, float)) and 0 < self.reg_raise_below < 0.5):
            raise PolishError(f"PolishSettings.reg_raise_below = {self.reg_raise_below!r}: a step length in (0, 0.5) "
                              "(FDDP lowers the regularisation above 0.5)")
        if self.path_ramp > 1:
            raise PolishError(f"PolishSettings.path_ramp = {self.path_ramp!r}: a fraction in (0, 1]")
        for key, low in (("max_iterations", 1), ("cost_window", 1), ("substeps", 2)):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise PolishError(f"PolishSettings.{key} = {value!r}: must be an integer >= {low}")

    def state_weight_for(self, has_path: bool) -> float:
        """The state regularisation weight of a task with (or without) a tip path."""
        if self.state_weight is not None:
            return float(self.state_weight)
        return 1e-3 if has_path else 1e-2

    @property
    def path_weights(self) -> tuple[float, ...]:
        """The path weight of each continuation stage (``path_ramp`` up to ``path_weight``)."""
        k = len(self.terminal_weights)
        return tuple(self.path_weight * self.path_ramp ** (1 - i / (k - 1)) if k > 1 else self.path_weight
                     for i in range(k))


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
            ``cost_tolerance``), ``"iterations"`` (``max_iterations`` reached) or ``"failed"``
            (FDDP gave up: regularisation at its maximum).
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
            ``replay_gap`` (max |x − xs| of the replay at dt), ``fine`` (the same metrics of the
            replay at dt / substeps) and ``integration_gap`` (max |x_dt − x_fine| at the samples).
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

    @property
    def iterations(self) -> int:
        """FDDP iterations over all stages."""
        return sum(s.iterations for s in self.stages)


# ---------------------------------------------------------------------------------- replay
def replay(arm: Arm, x0: np.ndarray, u: np.ndarray, K: np.ndarray, xs: np.ndarray, dt: float,
           substeps: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate the arm under the sampled feedback controller (u_k, K_k, xs_k).

    On [t_k, t_k+1) the active torques τ_A = u_k + K_k (xs_k − x(t_k)) are computed at t_k and
    held; τ_P = 0. RK4 with step dt / substeps through ``Arm.forward_dynamics`` (Pinocchio ABA
    with the toolkit's joint friction).

    Args:
        arm: the arm (n joints, m active).
        x0: initial state ``(2n,)`` = [q; v], rad and rad/s.
        u: feedforward torques ``(N, m)``, N m; K: gains ``(N, m, 2n)``; xs: states ``(N+1, 2n)``.
        dt: sample period, s; substeps: RK4 steps per sample period.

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
        qk, vk = q[k], v[k]
        tau[k, act] = u[k] + K[k] @ (xs[k] - np.concatenate([qk, vk]))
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
    makes under the scenario's objective): ``final_error`` (rad), ``final_velocity_max`` (rad/s),
    ``min_clearance`` (coal, m; None without obstacles), ``max_path_deviation`` (m; None without a
    path), ``peak_torque`` per joint (N m), ``E``, ``terminal_cost``, ``objective``, ``feasible``
    (collision-free, on the path, within the final and rest tolerances)."""
    from .search import result_metrics
    from .simulate import Trajectory

    task, arm = scenario.task, scenario.arm
    n, N = arm.n, q.shape[0] - 1
    goal = task.goal
    E, terminal = state_cost(q[None], v[None], goal, task.weights)
    clearance = scenario.scene.clearance(q).min() if task.has_obstacles else np.inf
    tip = arm.tip_position(q)
    deviation = task.path_deviation(tip[None])[0] if task.path_points is not None else 0.0
    raw = RawScores(
        E=E, terminal=terminal, clearance=np.array([clearance]), deviation=np.array([deviation]),
        final_error=np.array([np.abs(q[-1] - goal[:n]).max()]), final_q=q[-1:].copy(), final_v=v[-1:].copy(),
        diverged=np.array([not (np.all(np.isfinite(q)) and np.all(np.isfinite(v)))]), singular=np.array([False]),
        stop=np.array([N]), singular_events=np.array([0]), saturated_events=np.array([0]))
    tr = Trajectory(t=np.arange(N + 1) * task.dt, q=q, v=v, tau=tau, active=np.zeros(N + 1, dtype=np.intp), tip=tip,
                    genes=np.asarray(genes), diverged=bool(raw.diverged[0]), singular=False, singular_events=0,
                    saturated_events=0, stop=N)
    m = result_metrics(scenario, np.asarray(genes), evaluate(raw, scenario.objective), tr, 0.0, 0, 0,
                       backend=("polish", ""))
    keep = ("final_q", "final_qd", "final_error", "final_velocity_max", "min_clearance", "max_path_deviation",
            "peak_torque", "effort_limit", "effort_exceeded", "E", "terminal_cost", "objective", "feasible",
            "infeasible_reasons")
    return {k: m[k] for k in keep}


# ---------------------------------------------------------------------------------- checks
def _check(result: Any, settings: PolishSettings) -> dict[str, Any]:
    """Everything ``polish`` needs, validated before crocoddyl is touched (``PolishError``)."""
    from .results import Result

    if not isinstance(result, Result):
        raise PolishError(f"polish needs a Result of optimize (or Result.load), got {type(result).__name__}")
    sc = result.scenario
    arm, task = sc.arm, sc.task
    tr = result.trajectory
    if tr is None:
        raise PolishError("the result has no trajectory to start from (result.trajectory is None)")
    if not arm.passive:
        raise PolishError(f"{arm.name} has no passive joint: the polish is for underactuated arms")
    n, N = arm.n, task.N
    for key in ("q", "v", "tau"):
        a = np.asarray(getattr(tr, key), dtype=float)
        if a.shape != (N + 1, n):
            raise PolishError(f"result.trajectory.{key} has shape {a.shape}; the scenario's time grid needs "
                              f"(N + 1, n) = ({N + 1}, {n})")
        if not np.all(np.isfinite(a)):
            raise PolishError(f"result.trajectory.{key} contains NaN or inf: no warm start")
    cannot = []
    if sc.controllers.torque_limit is not None:
        cannot.append("torque_limit (FDDP here has no torque bounds; unset it or check peak_torque)")
    if np.any(arm.friction != 0):
        cannot.append(f"Coulomb friction {arm.friction.tolist()} N m of the URDF (F sign(v) is not smooth)")
    margin = sc.config.clearance_margin if settings.clearance_margin is None else settings.clearance_margin
    if task.has_obstacles:
        bad = [arm.joint_names[j] for j, cap in enumerate(sc.scene.capsules) if cap is None]
        if bad:
            cannot.append(f"obstacles with links {bad} that are not one capsule each (cylinder + two spheres)")
    if cannot:
        raise PolishError("the polish cannot express these scenario settings: " + "; ".join(cannot))
    return {"scenario": sc, "arm": arm, "task": task, "margin": float(margin) + settings.clearance_buffer,
            "x_warm": np.concatenate([tr.q, tr.v], axis=1), "u_warm": np.asarray(tr.tau)[:N, list(arm.active)]}


# ---------------------------------------------------------------------------------- the problem
def _actuation_class(crocoddyl: Any) -> type:
    class PassiveJointActuation(crocoddyl.ActuationModelAbstract):
        """τ = S u − D v: S ``(n, m)`` selects the active joints, D the viscous damping ``(n,)``.

        The derivatives are constant (dτ/du = S, dτ/dx = [0, −D]): ``createData`` writes them once,
        ``calcDiff`` writes them again (cheap), so a caller's data stays right either way."""

        def __init__(self, state: Any, active: tuple[int, ...], damping: np.ndarray):
            crocoddyl.ActuationModelAbstract.__init__(self, state, len(active))
            n = state.nv
            self.active = list(active)
            self.S = np.zeros((n, len(active)))
            self.S[self.active, range(len(active))] = 1.0
            self.D = np.asarray(damping, dtype=float).copy()
            self.damped = bool(np.any(self.D != 0))
            self.dtau_dx = np.hstack([np.zeros((n, n)), -np.diag(self.D)])

        def calc(self, data: Any, x: np.ndarray, u: np.ndarray) -> None:
            tau = data.tau
            if self.damped:
                tau[:] = -self.D * x[self.state.nq:]
                tau[self.active] += u
            else:  # the passive entries stay 0 from createData
                tau[self.active] = u

        def calcDiff(self, data: Any, x: np.ndarray, u: np.ndarray) -> None:  # noqa: N802 - crocoddyl's name
            data.dtau_du[:, :] = self.S
            data.dtau_dx[:, :] = self.dtau_dx

        def commands(self, data: Any, x: np.ndarray, tau: np.ndarray) -> None:
            data.u[:] = (tau + self.D * x[self.state.nq:])[self.active]

        def torqueTransform(self, data: Any, x: np.ndarray, u: np.ndarray) -> None:  # noqa: N802
            data.Mtau[:, :] = self.S.T

        def createData(self) -> Any:  # noqa: N802
            data = crocoddyl.ActuationDataAbstract(self)
            data.tau[:] = 0.0
            data.dtau_du[:, :] = self.S
            data.dtau_dx[:, :] = self.dtau_dx
            data.Mtau[:, :] = self.S.T
            return data

    return PassiveJointActuation


def actuation_model(state: Any, arm: Arm) -> Any:
    """The crocoddyl actuation of ``arm`` on ``state`` (a ``StateMultibody`` of its model): controls
    on ``arm.active``, generalised force S u − D v (D = ``arm.damping``)."""
    crocoddyl = require_crocoddyl()
    return _actuation_class(crocoddyl)(state, arm.active, arm.damping)


def _residual_classes(crocoddyl: Any) -> tuple[type, type]:
    class _Data(crocoddyl.ResidualDataAbstract):
        def __init__(self, model: Any, collector: Any):
            crocoddyl.ResidualDataAbstract.__init__(self, model, collector)
            self.pinocchio = collector.pinocchio

    class PathResidual(crocoddyl.ResidualModelAbstract):
        """tip − (closest point of the polyline ``path (P, 3)``), world frame, m."""

        def __init__(self, state: Any, nu: int, frame: int, path: np.ndarray):
            crocoddyl.ResidualModelAbstract.__init__(self, state, 3, nu, True, False, False)
            self.frame, self.a = frame, path[:-1].copy()
            self.ab = path[1:] - path[:-1]
            self.len2 = np.maximum(np.einsum("sd,sd->s", self.ab, self.ab), 1e-300)
            self.scaled = self.ab / self.len2[:, None]  # ab / |ab|²: the projection's parameter
            self.unit = self.ab / np.sqrt(self.len2)[:, None]
            self.single = len(self.a) == 1

        def calc(self, data: Any, x: np.ndarray, u: np.ndarray | None = None) -> None:
            p = pin.updateFramePlacement(self.state.pinocchio, data.pinocchio, self.frame).translation
            if self.single:  # one segment (a tip line): scalar arithmetic, this runs 4 N times per pass
                d = p - self.a[0]
                s = float(d @ self.scaled[0])
                k = 0
                s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
                data.r[:] = d - s * self.ab[0]
            else:
                d = p - self.a
                t = np.clip(np.einsum("sd,sd->s", d, self.scaled), 0.0, 1.0)
                rel = d - t[:, None] * self.ab
                k = int(np.argmin(np.einsum("sd,sd->s", rel, rel)))
                s = float(t[k])
                data.r[:] = rel[k]
            data.segment, data.s = k, s

        def calcDiff(self, data: Any, x: np.ndarray, u: np.ndarray | None = None) -> None:  # noqa: N802
            model = self.state.pinocchio
            J = pin.getFrameJacobian(model, data.pinocchio, self.frame, pin.LOCAL_WORLD_ALIGNED)[:3]
            if 0.0 < data.s < 1.0:  # inside a segment the closest point slides along it: (I − t tᵀ) J
                t = self.unit[data.segment]
                J = J - np.outer(t, t @ J)
            data.Rx[:, : model.nv] = J

        def createData(self, collector: Any) -> Any:  # noqa: N802
            data = _Data(self, collector)
            data.segment, data.s = 0, 0.0
            return data

    class ConvexDistanceResidual(crocoddyl.ResidualModelAbstract):
        """Distances of link points to one box or capsule obstacle ``(P,)``, m (negative inside a
        box: its penetration depth)."""

        def __init__(self, state: Any, nu: int, points: list[tuple[int, np.ndarray]], obstacle: Obstacle,
                     placement: pin.SE3):
            crocoddyl.ResidualModelAbstract.__init__(self, state, sum(len(p) for _, p in points), nu,
                                                     True, False, False)
            self.points = points  # (Pinocchio joint id, points (k, 3) in its frame)
            self.R, self.c = placement.rotation.copy(), placement.translation.copy()
            self.shape = obstacle.shape
            g = obstacle.geometry()
            self.half = np.asarray(g.halfSide) if self.shape == "box" else None
            self.radius: float = float(g.radius) if self.shape == "capsule" else 0.0
            self.half_length: float = float(g.halfLength) if self.shape == "capsule" else 0.0
            self.world: list[np.ndarray] = []

        def _distance(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """Distances ``(k,)`` and their world gradients ``(k, 3)`` of world points ``(k, 3)``."""
            local = (p - self.c) @ self.R
            if self.shape == "capsule":
                d = local.copy()
                d[:, 2] -= np.clip(local[:, 2], -self.half_length, self.half_length)
                norm = np.maximum(np.linalg.norm(d, axis=1), 1e-12)
                return norm - self.radius, (d / norm[:, None]) @ self.R.T
            excess = np.abs(local) - self.half
            outside = np.maximum(excess, 0.0)
            norm = np.linalg.norm(outside, axis=1)
            grad = np.sign(local) * outside / np.maximum(norm, 1e-12)[:, None]
            inside = norm <= 0.0
            if np.any(inside):
                k = np.argmax(excess[inside], axis=1)
                g = np.zeros((int(inside.sum()), 3))
                g[np.arange(k.size), k] = np.sign(local[inside][np.arange(k.size), k])
                grad[inside] = g
                norm = np.where(inside, excess.max(axis=1), norm)
            return norm, grad @ self.R.T

        def calc(self, data: Any, x: np.ndarray, u: np.ndarray | None = None) -> None:
            out = []
            for j, pts in self.points:
                M = data.pinocchio.oMi[j]
                out.append(pts @ M.rotation.T + M.translation)
            world = np.concatenate(out)
            data.r[:] = self._distance(world)[0]

        def calcDiff(self, data: Any, x: np.ndarray, u: np.ndarray | None = None) -> None:  # noqa: N802
            model, pdata = self.state.pinocchio, data.pinocchio
            row = 0
            for j, pts in self.points:
                M = pdata.oMi[j]
                world = pts @ M.rotation.T + M.translation
                _, grad = self._distance(world)
                J = pin.getJointJacobian(model, pdata, j, pin.LOCAL_WORLD_ALIGNED)
                arm = world - M.translation  # point offsets from the joint origin
                # v_p = v_o + ω × arm: n·v_p = n·J_lin q̇ − (n × arm)·J_ang q̇
                data.Rx[row:row + len(pts), : model.nv] = grad @ J[:3] - np.cross(grad, arm) @ J[3:]
                row += len(pts)

        def createData(self, collector: Any) -> Any:  # noqa: N802
            return _Data(self, collector)

    return PathResidual, ConvexDistanceResidual


def _link_points(arm: Arm, scene: Any, spacing: float) -> list[tuple[int, np.ndarray, float, float]]:
    """Per link: (Pinocchio joint id, points ``(k, 3)`` along its capsule segment in the joint frame,
    capsule radius r, actual spacing s ≤ ``spacing``), m."""
    out = []
    for j, (radius, a, b) in enumerate(scene.capsules):
        length = float(np.linalg.norm(b - a))
        k = max(2, math.ceil(length / spacing) + 1)
        t = np.linspace(0.0, 1.0, k)[:, None]
        out.append((j + 1, a + t * (b - a), float(radius), length / (k - 1)))
    return out


def build_problem(result: Any, settings: PolishSettings | None = None) -> tuple[Any, dict[str, Any], dict[str, Any]]:
    """The crocoddyl ``ShootingProblem`` of ``result``'s arm and task (module doc) with the
    weights of the first continuation stage, its cost sums ``{"running": ..., "terminal": ...}``
    (shared by every node; the continuation changes their ``"goal"`` and ``"path"`` weights) and
    the checked inputs."""
    settings = PolishSettings() if settings is None else settings
    crocoddyl = require_crocoddyl()
    inputs = _check(result, settings)
    arm, task, sc = inputs["arm"], inputs["task"], inputs["scenario"]
    N, dt = task.N, task.dt
    model = pin.Model(arm.model)
    links = _link_points(arm, sc.scene, settings.point_spacing) if task.has_obstacles else []
    frames: list[list[int]] = []
    for j, pts, _, _ in links:
        frames.append([model.addFrame(pin.Frame(f"polish_point_{j}_{i}", j, pin.SE3(np.eye(3), p), pin.OP_FRAME))
                       for i, p in enumerate(pts)])
    state = crocoddyl.StateMultibody(model)
    actuation = _actuation_class(crocoddyl)(state, arm.active, arm.damping)
    nu = actuation.nu
    PathResidual, ConvexDistanceResidual = _residual_classes(crocoddyl)
    goal = np.asarray(task.goal, dtype=float)
    margin = inputs["margin"]

    def geometric(costs: Any, scale: float) -> None:
        for k, ob in enumerate(sc.scene.obstacles):
            placement = ob.placement(arm)
            if ob.shape in ("circle", "sphere"):
                for (_, _, r, s), ids in zip(links, frames):
                    alpha = math.sqrt((ob.radius + r + margin) ** 2 + s * s / 4)
                    for fid in ids:
                        res = crocoddyl.ResidualModelFrameTranslation(state, fid, placement.translation, nu)
                        costs.addCost(f"clear_{k}_{fid}", crocoddyl.CostModelResidual(
                            state, crocoddyl.ActivationModel2NormBarrier(3, alpha), res),
                            settings.clearance_weight * scale)
            else:
                res = ConvexDistanceResidual(state, nu, [(j, pts) for j, pts, _, _ in links], ob, placement)
                lower = np.concatenate([np.full(len(pts), r + margin + s / 2) for _, pts, r, s in links])
                bounds = crocoddyl.ActivationBounds(lower, np.full(lower.size, np.inf))
                costs.addCost(f"clear_{k}", crocoddyl.CostModelResidual(
                    state, crocoddyl.ActivationModelQuadraticBarrier(bounds), res), settings.clearance_weight * scale)
        if task.path_points is not None:
            path = arm.from_plane(task.path_points) if arm.planar else np.asarray(task.path_points)
            res = PathResidual(state, nu, model.getFrameId(arm.tip_frame), np.asarray(path, dtype=float))
            costs.addCost("path", crocoddyl.CostModelResidual(state, res), settings.path_weights[0] * scale)

    running = crocoddyl.CostModelSum(state, nu)
    running.addCost("control", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)),
                    settings.control_weight)
    state_weight = settings.state_weight_for(task.path_points is not None)
    running.addCost("state", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelState(state, goal, nu)),
                    state_weight)
    geometric(running, 1.0)
    terminal = crocoddyl.CostModelSum(state, nu)
    terminal.addCost("goal", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelState(state, goal, nu)),
                     settings.terminal_weights[0])
    geometric(terminal, dt)  # a node of the running cost's rate, so that x_N counts like the others
    dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, running)
    dam_T = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, terminal)
    step = crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, dt)
    last = crocoddyl.IntegratedActionModelRK(dam_T, crocoddyl.RKType.four, 0.0)
    problem = crocoddyl.ShootingProblem(np.asarray(task.x0, dtype=float), [step] * N, last)
    inputs["points"] = sum(len(ids) for ids in frames)
    inputs["state_weight"] = state_weight
    return problem, {"running": running, "terminal": terminal}, inputs


def _solve_stage(crocoddyl: Any, solver: Any, xs: list[np.ndarray], us: list[np.ndarray], weight: float, reg: float,
                 settings: PolishSettings, feasible: bool) -> tuple[StageInfo, float]:
    """Run FDDP from (xs, us) (a rollout if ``feasible``) in chunks of ``cost_window``
    iterations until a criterion of ``StageInfo.reason`` ends the stage; return its record and
    the regularisation reached."""

    class Count(crocoddyl.CallbackAbstract):
        def __init__(self) -> None:
            crocoddyl.CallbackAbstract.__init__(self)
            self.n = 0

        def __call__(self, _solver: Any) -> None:
            self.n += 1

    count = Count()
    solver.setCallbacks([count])
    t0 = time.perf_counter()
    last = float(solver.problem.calc(xs, us)) if feasible else None
    reason = "iterations"
    while count.n < settings.max_iterations:
        chunk = min(settings.cost_window, settings.max_iterations - count.n)
        before = count.n
        ok = bool(solver.solve(xs, us, chunk, False, reg))
        xs, us = list(solver.xs), list(solver.us)
        reg = max(float(solver.preg), settings.init_reg)
        cost, gap = float(solver.cost), float(solver.ffeas)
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
    info = StageInfo(float(weight), count.n, float(solver.cost), float(solver.ffeas), float(solver.stop),
                     time.perf_counter() - t0, reason)
    return info, reg


# ---------------------------------------------------------------------------------- polish
def polish(result: Any, settings: PolishSettings | None = None) -> Polished:
    """Polish a switching motion by optimal control (module doc) and replay the controller.

    Args:
        result: a ``Result`` of ``optimize`` (or ``Result.load``) with its trajectory.
        settings: weights, tolerances and budgets (default ``PolishSettings()``).

    Returns:
        A ``Polished``: the controller (u, K, xs), its replay at dt (t, q, v, tau), the metrics
        of the replays at dt and dt / substeps, and the solver's stages. ``converged`` is False
        when the last stage ended by its iteration budget or a failure of FDDP (its last
        accepted iterate is returned, the best it found).

    Raises:
        PolishUnavailable: crocoddyl is missing or does not run with this Pinocchio.
        PolishError: a bad setting or result, or a scenario setting the polish cannot express;
            all raised before the solver starts.
    """
    start = time.perf_counter()
    settings = PolishSettings() if settings is None else settings
    if not isinstance(settings, PolishSettings):
        raise PolishError(f"settings must be a PolishSettings, got {type(settings).__name__}")
    crocoddyl = require_crocoddyl()
    _check(result, settings)  # before the problem is built
    problem, costs, inputs = build_problem(result, settings)
    arm, task, sc = inputs["arm"], inputs["task"], inputs["scenario"]
    N, dt = task.N, task.dt
    solver = crocoddyl.SolverFDDP(problem)
    solver.th_stop = settings.stop_tolerance
    solver.alphas = list(settings.line_search)
    solver.th_stepInc = settings.reg_raise_below
    xs = [np.array(x) for x in inputs["x_warm"]]
    xs[0] = np.asarray(task.x0, dtype=float)
    us = [np.array(u) for u in inputs["u_warm"]]
    stages: list[StageInfo] = []
    reg = settings.init_reg
    path = task.path_points is not None
    for w, wp in zip(settings.terminal_weights, settings.path_weights):
        costs["terminal"].costs["goal"].weight = w
        if path:
            costs["running"].costs["path"].weight = wp
            costs["terminal"].costs["path"].weight = wp * dt
        stage, reg = _solve_stage(crocoddyl, solver, xs, us, w, reg, settings,
                                  feasible=bool(stages) and stages[-1].gap <= 1e-12)
        xs, us = [np.array(x) for x in solver.xs], [np.array(u) for u in solver.us]
        stages.append(stage)
        log.info("polish stage w=%.3g: %d iterations, cost %.6g, gap %.1e, %.1f s, ended by %s", w, stage.iterations,
                 stage.cost, stage.gap, stage.wall_time_s, stage.reason)
    try:  # the gains of the final iterate (those of the last iteration belong to the one before)
        solver.computeDirection(True)
    except Exception as exc:  # noqa: BLE001 - crocoddyl raises a plain RuntimeError
        log.warning("polish: the gains of the last iterate could not be recomputed (%s); using the last ones", exc)
    X = np.array(xs)
    U = np.array(us)
    K = np.array([np.array(k) for k in solver.K])
    x0 = np.asarray(task.x0, dtype=float)
    q, v, tau = replay(arm, x0, U, K, X, dt)
    qf, vf, tauf = replay(arm, x0, U, K, X, dt, settings.substeps)
    metrics = motion_metrics(sc, q, v, tau, result.genes)
    metrics["replay_gap"] = float(np.abs(np.concatenate([q, v], axis=1) - X).max())
    metrics["fine"] = motion_metrics(sc, qf, vf, tauf, result.genes)
    metrics["integration_gap"] = float(max(np.abs(q - qf).max(), np.abs(v - vf).max()))
    if not metrics["integration_gap"] <= INTEGRATION_WARNING:
        log.warning("polish: the replay at dt/%d differs from the one at dt by %.3g (rad or rad/s): the controller "
                    "relies on the integration error of dt; check metrics['fine'] before using it",
                    settings.substeps, metrics["integration_gap"])
    metrics["substeps"] = settings.substeps
    metrics["clearance_points"] = inputs["points"]
    metrics["state_weight"] = inputs["state_weight"]
    converged = stages[-1].converged
    wall_total = time.perf_counter() - start
    metrics["wall_time_s"] = wall_total
    metrics["iterations"] = [s.iterations for s in stages]
    metrics["converged"] = converged
    return Polished(t=np.arange(N + 1) * dt, q=q, v=v, tau=tau, u=U, K=K, xs=X, active=arm.active, metrics=metrics,
                    stages=tuple(stages), converged=converged, wall_time_s=wall_total, settings=settings)


# ---------------------------------------------------------------------------------- files
#: The files of a polished run directory (``save_polished``); ``polish.json`` is written last.
POLISH_FILES = ("polish.json", "trajectory.npz", "trajectory.csv", "robot.urdf", "polish_joints.png",
                "polish_motion.png", "animation.html")


def _feedback_trajectory(arm: Arm, t: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> Any:
    """A motion under the polish's feedback as a ``simulate.Trajectory``: no PSC is in force, so
    ``active`` is all −1 and ``genes`` empty."""
    from .simulate import Trajectory

    N = q.shape[0] - 1
    return Trajectory(t=t, q=q, v=v, tau=tau, active=np.full(N + 1, -1, dtype=np.intp), tip=arm.tip_position(q),
                      genes=np.zeros(0, dtype=np.intp), diverged=not bool(np.all(np.isfinite(q))),
                      singular=False, singular_events=0, saturated_events=0, stop=N)


def as_trajectory(polished: Polished, arm: Arm) -> Any:
    """The replayed motion as a ``simulate.Trajectory`` (for figures and metrics): no PSC is in
    force, so ``active`` is all −1 and ``genes`` empty."""
    return _feedback_trajectory(arm, polished.t, polished.q, polished.v, polished.tau)


def both_motions(result: Any, polished: Polished) -> Any:
    """The switching motion, then the polished one, as one ``simulate.Trajectory`` for the
    viewer: t runs on through both (the polished samples start one dt after T), ``active`` is the
    switching motion's PSCs, then −1 (no PSC: ``viz`` labels it as optimal-control feedback)."""
    return _one_after_the_other(result.trajectory, as_trajectory(polished, result.scenario.arm))


def _one_after_the_other(sw: Any, pol: Any) -> Any:
    from dataclasses import replace

    dt = float(sw.t[1] - sw.t[0]) if len(sw.t) > 1 else 0.0
    return replace(sw, t=np.concatenate([sw.t, sw.t[-1] + dt + pol.t]), q=np.concatenate([sw.q, pol.q]),
                   v=np.concatenate([sw.v, pol.v]), tau=np.concatenate([sw.tau, pol.tau]),
                   active=np.concatenate([sw.active, pol.active]),
                   tip=None if sw.tip is None or pol.tip is None else np.concatenate([sw.tip, pol.tip]),
                   stop=len(sw.t) + pol.stop)


def load_both(out: Any) -> tuple[Any, Any]:
    """The switching run and the combined motion (``both_motions``) of a polished directory
    written by ``save_polished``: (``Result`` of its ``source_run``, or of the parent folder when
    that is gone; ``simulate.Trajectory``). Needs no crocoddyl."""
    import json
    from pathlib import Path

    from .results import load_result

    out = Path(out)
    try:
        doc = json.loads((out / "polish.json").read_text())
        with np.load(out / "trajectory.npz") as z:
            arrays = {k: z[k] for k in ("t", "q", "v", "tau")}
    except (OSError, ValueError, KeyError) as exc:
        raise PolishError(f"{out} is not a polished directory (polish.json and trajectory.npz of "
                          f"'underactuated polish'): {exc}") from exc
    source = doc.get("source_run")
    run = Path(source) if source and (Path(source) / "result.json").exists() else out.parent
    result = load_result(run)
    pol = _feedback_trajectory(result.scenario.arm, arrays["t"], arrays["q"], arrays["v"], arrays["tau"])
    return result, _one_after_the_other(result.trajectory, pol)


def _polish_json(polished: Polished, result: Any, source: str | None) -> bytes:
    import dataclasses
    import json

    from .results import FORMAT_VERSION, UNITS, versions
    from .search import finite_or_null

    sc = result.scenario
    doc = {
        "format_version": FORMAT_VERSION,
        "kind": "polish",
        "scenario": sc.name,
        "config": sc.to_dict(),
        "seed": result.seed,
        "source_run": source,
        "genes": np.asarray(result.genes).tolist(),
        "real_genes": None if result.reals is None else np.asarray(result.reals, dtype=float).tolist(),
        "versions": versions("crocoddyl"),
        "joints": {"names": list(sc.arm.joint_names), "active": [sc.arm.joint_names[i] for i in polished.active],
                   "passive": [sc.arm.joint_names[i] for i in sc.arm.passive]},
        "units": {**UNITS, "u": "N m", "K": "N m per state unit (rad, rad/s)"},
        "converged": polished.converged,
        "iterations": polished.iterations,
        "wall_time_s": polished.wall_time_s,
        "stages": [{**dataclasses.asdict(s), "converged": s.converged} for s in polished.stages],
        "settings": dataclasses.asdict(polished.settings),
        "metrics": finite_or_null(polished.metrics),
        "switching_metrics": {k: result.metrics.get(k) for k in (
            "final_error", "final_velocity_max", "min_clearance", "max_path_deviation", "peak_torque", "objective")},
    }
    return (json.dumps(doc, indent=2, allow_nan=False, default=_plain) + "\n").encode()


def _plain(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, tuple):
        return list(x)
    raise TypeError(f"{type(x).__name__} is not JSON data")


def save_polished(polished: Polished, result: Any, out: Any, *, force: bool = False, figures: bool = True,
                  html: bool = False, source: str | None = None) -> Any:
    """Write a polished motion beside its switching run into the directory ``out``:
    ``polish.json`` (solver stages, iterations, wall time, settings, the replay's metrics and the
    switching run's for comparison), ``trajectory.npz`` (t, q, v, tau of the replay at dt, the
    controller u, K, xs, the active joints), ``trajectory.csv`` (t, q, v, tau), ``robot.urdf`` and,
    with ``figures``, ``polish_joints.png`` and ``polish_motion.png`` comparing both motions, with
    ``html``, ``animation.html`` (``viz.static_html``: the switching motion, then the polished one).
    Every file is rendered first and written through a temporary file; ``polish.json`` last.
    An existing ``polish.json`` is refused unless ``force``. Returns the directory."""
    import io
    from pathlib import Path

    from .rundir import check_marker, write_marked

    out = Path(out)
    check_marker(out, "polish.json", force)
    arm = result.scenario.arm
    doc = _polish_json(polished, result, source)
    buf = io.BytesIO()
    np.savez_compressed(buf, t=polished.t, q=polished.q, v=polished.v, tau=polished.tau, u=polished.u, K=polished.K,
                        xs=polished.xs, active=np.asarray(polished.active, dtype=np.int64))
    names = [f"{k}_{j}" for k in ("q", "v", "tau") for j in arm.joint_names]
    rows = np.column_stack([polished.t, polished.q, polished.v, polished.tau])
    csv = io.StringIO()
    np.savetxt(csv, rows, delimiter=",", header=",".join(["t", *names]), comments="", fmt="%.17g")
    files = {"trajectory.npz": buf.getvalue(), "trajectory.csv": csv.getvalue().encode(),
             "robot.urdf": (arm.urdf or "").encode()}
    if figures:
        from .plots import render_polish_figures

        files.update(render_polish_figures(result, as_trajectory(polished, arm)))
    if html:
        from .viz import static_html

        T = result.scenario.T
        title = (f"{result.scenario.name} (seed {result.seed}): the switching motion (0-{T:g} s), then its "
                 f"optimal-control polish (from {T + result.scenario.dt:g} s); polished final error "
                 f"{polished.metrics['final_error']:.2g} rad")
        files["animation.html"] = static_html(both_motions(result, polished), result.scenario, title=title).encode()
    return write_marked(out, "polish.json", doc, files, POLISH_FILES)
