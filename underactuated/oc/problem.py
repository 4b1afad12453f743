"""The crocoddyl problem of the optimal-control polish, built from a run: the checks of the run
and the scenario (``check_inputs``, before crocoddyl is touched), the actuation of the active
joints (S u − D v), the tip-path and convex-obstacle residuals, the clearance points along the
links and ``build_problem`` (the ``ShootingProblem`` and its cost sums).

crocoddyl is optional, so its subclasses cannot be defined at import time: each is made by a
small factory of its own (``_actuation_class``, ``_residual_data_class``, ``_path_residual_class``,
``_distance_residual_class``), called with the module ``require_crocoddyl`` returned. A scenario's
joint limits (``limits``) are crocoddyl's own quadratic barrier on the state (``_limit_bounds``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import PolishError
from ..robot.collision import Obstacle
from ..robot.model import Arm
from .settings import PolishSettings, require_crocoddyl

#: Most clearance points over all links (each is a residual at every RK4 stage of every node).
MAX_CLEARANCE_POINTS = 1000


def _points_on(length: float, spacing: float) -> int:
    """The clearance points on a capsule segment of ``length`` with spacing at most ``spacing``."""
    return max(2, math.ceil(length / spacing) + 1)


# ---------------------------------------------------------------------------------- checks
def check_inputs(result: Any, settings: PolishSettings) -> dict[str, Any]:
    """Everything ``polish`` needs, validated before crocoddyl is touched (``PolishError``)."""
    from ..results import Result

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
            raise PolishError(
                f"result.trajectory.{key} has shape {a.shape}; the scenario's time grid needs "
                f"(N + 1, n) = ({N + 1}, {n})"
            )
        if not np.all(np.isfinite(a)):
            raise PolishError(f"result.trajectory.{key} contains NaN or inf: no warm start")
    cannot = []
    if np.any(arm.friction != 0):
        cannot.append(f"Coulomb friction {arm.friction.tolist()} N m of the URDF (F sign(v) is not smooth)")
    margin = sc.config.clearance_margin if settings.clearance_margin is None else settings.clearance_margin
    if task.has_obstacles:
        bad = [arm.joint_names[j] for j, cap in enumerate(sc.scene.capsules) if cap is None]
        if bad:
            cannot.append(f"obstacles with links {bad} that are not one capsule each (cylinder + two spheres)")
    if cannot:
        raise PolishError("the polish cannot express these scenario settings: " + "; ".join(cannot))
    if task.has_obstacles:
        points = sum(_points_on(float(np.linalg.norm(b - a)), settings.point_spacing) for _, a, b in sc.scene.capsules)
        if points > MAX_CLEARANCE_POINTS:
            raise PolishError(
                f"PolishSettings.point_spacing = {settings.point_spacing!r} puts {points} clearance points on "
                f"the links of {arm.name}: at most {MAX_CLEARANCE_POINTS} (MAX_CLEARANCE_POINTS); raise the spacing"
            )
    return {
        "scenario": sc,
        "arm": arm,
        "task": task,
        "margin": float(margin) + settings.clearance_buffer,
        "x_warm": np.concatenate([tr.q, tr.v], axis=1),
        "u_warm": np.asarray(tr.tau)[:N, list(arm.active)],
        "box": _box(sc.controllers.torque_limit, arm),
    }


def _box(limit: Any, arm: Arm) -> np.ndarray | None:
    """The active joints' torque bounds ``(m,)`` (N m) of a scenario's ``torque_limit``, or None."""
    if limit is None:
        return None
    return np.asarray(limit, dtype=float)[list(arm.active)].copy()


# ---------------------------------------------------------------------------------- the problem
def _put(target: np.ndarray, value: np.ndarray) -> None:
    """Write a matrix into crocoddyl's array, which the bindings give as 1-D when a side is 1 (an
    arm with one active joint: ``dtau_du`` (n, 1) comes as (n,))."""
    target[...] = value.reshape(target.shape)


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
                tau[:] = -self.D * x[self.state.nq :]
                tau[self.active] += u
            else:  # the passive entries stay 0 from createData
                tau[self.active] = u

        def calcDiff(self, data: Any, x: np.ndarray, u: np.ndarray) -> None:  # noqa: N802 - crocoddyl's name
            _put(data.dtau_du, self.S)
            _put(data.dtau_dx, self.dtau_dx)

        def commands(self, data: Any, x: np.ndarray, tau: np.ndarray) -> None:
            data.u[:] = (tau + self.D * x[self.state.nq :])[self.active]

        def torqueTransform(self, data: Any, x: np.ndarray, u: np.ndarray) -> None:  # noqa: N802
            _put(data.Mtau, self.S.T)

        def createData(self) -> Any:  # noqa: N802
            data = crocoddyl.ActuationDataAbstract(self)
            data.tau[:] = 0.0
            _put(data.dtau_du, self.S)
            _put(data.dtau_dx, self.dtau_dx)
            _put(data.Mtau, self.S.T)
            return data

    return PassiveJointActuation


def actuation_model(state: Any, arm: Arm) -> Any:
    """The crocoddyl actuation of ``arm`` on ``state`` (a ``StateMultibody`` of its model): controls
    on ``arm.active``, generalised force S u − D v (D = ``arm.damping``)."""
    crocoddyl = require_crocoddyl()
    return _actuation_class(crocoddyl)(state, arm.active, arm.damping)


def _residual_data_class(crocoddyl: Any) -> type:
    """The data of the residuals below: crocoddyl's, with the collector's Pinocchio data."""

    class _Data(crocoddyl.ResidualDataAbstract):
        def __init__(self, model: Any, collector: Any):
            crocoddyl.ResidualDataAbstract.__init__(self, model, collector)
            self.pinocchio = collector.pinocchio

    return _Data


def _path_residual_class(crocoddyl: Any, _Data: type) -> type:
    """``PathResidual`` (tip to the closest point of the path), with ``_Data`` of ``_residual_data_class``."""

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

    return PathResidual


def _distance_residual_class(crocoddyl: Any, _Data: type) -> type:
    """``ConvexDistanceResidual`` (link points to a box or capsule), with ``_Data`` of ``_residual_data_class``."""

    class ConvexDistanceResidual(crocoddyl.ResidualModelAbstract):
        """Distances of link points to one box or capsule obstacle ``(P,)``, m (negative inside a
        box: its penetration depth)."""

        def __init__(
            self, state: Any, nu: int, points: list[tuple[int, np.ndarray]], obstacle: Obstacle, placement: pin.SE3
        ):
            crocoddyl.ResidualModelAbstract.__init__(
                self, state, sum(len(p) for _, p in points), nu, True, False, False
            )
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
                data.Rx[row : row + len(pts), : model.nv] = grad @ J[:3] - np.cross(grad, arm) @ J[3:]
                row += len(pts)

        def createData(self, collector: Any) -> Any:  # noqa: N802
            return _Data(self, collector)

    return ConvexDistanceResidual


def _residual_classes(crocoddyl: Any) -> tuple[type, type]:
    """The tip-path and convex-distance residual classes, sharing one data class."""
    _Data = _residual_data_class(crocoddyl)
    return _path_residual_class(crocoddyl, _Data), _distance_residual_class(crocoddyl, _Data)


def _link_points(arm: Arm, scene: Any, spacing: float) -> list[tuple[int, np.ndarray, float, float]]:
    """Per link: (Pinocchio joint id, points ``(k, 3)`` along its capsule segment in the joint frame,
    capsule radius r, actual spacing s ≤ ``spacing``), m."""
    out = []
    for j, (radius, a, b) in enumerate(scene.capsules):
        length = float(np.linalg.norm(b - a))
        k = _points_on(length, spacing)
        t = np.linspace(0.0, 1.0, k)[:, None]
        out.append((j + 1, a + t * (b - a), float(radius), length / (k - 1)))
    return out


def _limit_bounds(crocoddyl: Any, limits: Any, buffer: float) -> Any:
    """The ``ActivationBounds`` of the state x = [q; v] ``(2n,)`` for ``task.JointLimits``: [lower,
    upper] and [−velocity, velocity], each side moved ``buffer`` inside (to the middle at most);
    ±inf where a joint has no limit."""
    lb = np.concatenate([limits.lower, -limits.velocity])
    ub = np.concatenate([limits.upper, limits.velocity])
    with np.errstate(invalid="ignore"):
        mid = np.where(np.isfinite(lb) & np.isfinite(ub), (lb + ub) / 2, np.where(np.isfinite(lb), np.inf, -np.inf))
    lb = np.minimum(lb + buffer, np.where(np.isfinite(ub), mid, np.inf))
    ub = np.maximum(ub - buffer, np.where(np.isfinite(lb), mid, -np.inf))
    return crocoddyl.ActivationBounds(lb, ub)


def build_problem(result: Any, settings: PolishSettings | None = None) -> tuple[Any, dict[str, Any], dict[str, Any]]:
    """The crocoddyl ``ShootingProblem`` of ``result``'s arm and task (the ``oc`` package doc) with the
    weights of the first continuation stage, its cost sums ``{"running": ..., "terminal": ...}``
    (shared by every node; the continuation changes their ``"goal"`` and ``"path"`` weights) and
    the checked inputs."""
    settings = PolishSettings() if settings is None else settings
    crocoddyl = require_crocoddyl()
    inputs = check_inputs(result, settings)
    arm, task, sc = inputs["arm"], inputs["task"], inputs["scenario"]
    N, dt = task.N, task.dt
    model = pin.Model(arm.model)
    links = _link_points(arm, sc.scene, settings.point_spacing) if task.has_obstacles else []
    frames: list[list[int]] = []
    for j, pts, _, _ in links:
        frames.append(
            [
                model.addFrame(pin.Frame(f"polish_point_{j}_{i}", j, pin.SE3(np.eye(3), p), pin.OP_FRAME))
                for i, p in enumerate(pts)
            ]
        )
    state = crocoddyl.StateMultibody(model)
    actuation = _actuation_class(crocoddyl)(state, arm.active, arm.damping)
    nu = actuation.nu
    PathResidual, ConvexDistanceResidual = _residual_classes(crocoddyl)
    goal = np.asarray(task.goal, dtype=float)
    margin = inputs["margin"]
    limit_bounds = None if task.limits is None else _limit_bounds(crocoddyl, task.limits, settings.limit_buffer)

    def geometric(costs: Any, scale: float) -> None:
        for k, ob in enumerate(sc.scene.obstacles):
            placement = ob.placement(arm)
            if ob.shape in ("circle", "sphere"):
                for (_, _, r, s), ids in zip(links, frames):
                    alpha = math.sqrt((ob.radius + r + margin) ** 2 + s * s / 4)
                    for fid in ids:
                        res = crocoddyl.ResidualModelFrameTranslation(state, fid, placement.translation, nu)
                        costs.addCost(
                            f"clear_{k}_{fid}",
                            crocoddyl.CostModelResidual(state, crocoddyl.ActivationModel2NormBarrier(3, alpha), res),
                            settings.clearance_weight * scale,
                        )
            else:
                res = ConvexDistanceResidual(state, nu, [(j, pts) for j, pts, _, _ in links], ob, placement)
                lower = np.concatenate([np.full(len(pts), r + margin + s / 2) for _, pts, r, s in links])
                bounds = crocoddyl.ActivationBounds(lower, np.full(lower.size, np.inf))
                costs.addCost(
                    f"clear_{k}",
                    crocoddyl.CostModelResidual(state, crocoddyl.ActivationModelQuadraticBarrier(bounds), res),
                    settings.clearance_weight * scale,
                )
        if task.limits is not None:  # the joint limits as a barrier on the state (zero inside the bounds)
            costs.addCost(
                "limits",
                crocoddyl.CostModelResidual(
                    state,
                    crocoddyl.ActivationModelQuadraticBarrier(limit_bounds),
                    crocoddyl.ResidualModelState(state, np.zeros(state.nx), nu),
                ),
                settings.limit_weight * scale,
            )
        if task.path_points is not None:
            path = arm.from_plane(task.path_points) if arm.planar else np.asarray(task.path_points)
            res = PathResidual(state, nu, model.getFrameId(arm.tip_frame), np.asarray(path, dtype=float))
            costs.addCost("path", crocoddyl.CostModelResidual(state, res), settings.path_weights[0] * scale)

    running = crocoddyl.CostModelSum(state, nu)
    running.addCost(
        "control",
        crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)),
        settings.control_weight,
    )
    state_weight = settings.state_weight_for(task.path_points is not None)
    running.addCost(
        "state", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelState(state, goal, nu)), state_weight
    )
    geometric(running, 1.0)
    terminal = crocoddyl.CostModelSum(state, nu)
    terminal.addCost(
        "goal",
        crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelState(state, goal, nu)),
        settings.terminal_weights[0],
    )
    geometric(terminal, dt)  # a node of the running cost's rate, so that x_N counts like the others
    dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, running)
    dam_T = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, terminal)
    box = inputs["box"]
    if box is not None:  # the torque box of SolverBoxFDDP (solve): |u| <= torque_limit on the active joints
        dam.u_lb, dam.u_ub = -box, box
    step = crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, dt)
    if box is not None:
        step.u_lb, step.u_ub = -box, box
    last = crocoddyl.IntegratedActionModelRK(dam_T, crocoddyl.RKType.four, 0.0)
    problem = crocoddyl.ShootingProblem(np.asarray(task.x0, dtype=float), [step] * N, last)
    inputs["points"] = sum(len(ids) for ids in frames)
    inputs["state_weight"] = state_weight
    return problem, {"running": running, "terminal": terminal}, inputs
