"""The optimal-control polish (crocoddyl) against independent facts.

- the actuation model: τ = S u − D v, its derivatives against crocoddyl's finite differences
  (``DifferentialActionModelNumDiff``), and crocoddyl's ABA with it equals the toolkit's forward
  dynamics (damping included) — on an arm with damping;
- the path and box/capsule distance residuals against finite differences;
- a short problem (paper-4.1-free at T = 1 s, N = 100) solves; its replay in the toolkit's own
  simulator matches the solver's states, ends at the goal, and the passive torque of the motion
  is zero by Pinocchio's inverse dynamics (RNEA plus the toolkit's friction), both on the replay
  and inside crocoddyl's model;
- a spatial arm (spatial-4r) whose warm start collides with a sphere polishes to the goal, clear
  of the sphere, with zero passive torque;
- bad settings and inputs raise before the solver starts; a missing or mismatched crocoddyl
  raises ``PolishUnavailable`` with the install command; ``import underactuated`` leaves
  crocoddyl alone.

The module is skipped, with the install command as the reason, when crocoddyl is missing or does
not run with the installed Pinocchio.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import underactuated
from underactuated import Arm, ArmSpec, Obstacle, Scenario, load_scenario, optimize, robots
from underactuated import oc as P
from underactuated.oc import problem as oc_problem
from underactuated.oc import settings as oc_settings
from underactuated.oc import solve as oc_solve
from underactuated.robot.collision import path_deviation

try:
    crocoddyl = P.require_crocoddyl()
except P.PolishUnavailable as exc:
    if os.environ.get("UNDERACTUATED_REQUIRE_OC"):  # CI's venv with the extra: a skip would hide a broken install
        raise
    pytest.skip(str(exc), allow_module_level=True)


@pytest.fixture(scope="module")
def result():
    """A cheap switching result of the paper's free task at T = 1 s (N = 100 steps)."""
    sc = load_scenario("paper-4.1-free", T=1.0, segments=5, population=8, generations=2, backend="pinocchio")
    return optimize(sc, seed=0, progress=False)


@pytest.fixture(scope="module")
def polished(result):
    return P.polish(result)


@pytest.fixture(scope="module")
def damped_arm():
    return Arm.from_spec(ArmSpec.uniform(3, passive=[1], damping=[0.05, 0.02, 0.03]))


def _dam(arm, costs=None):
    state = crocoddyl.StateMultibody(pin.Model(arm.model))
    actuation = P.actuation_model(state, arm)
    if costs is None:
        costs = crocoddyl.CostModelSum(state, actuation.nu)
        costs.addCost("u", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, actuation.nu)), 1.0)
    return state, actuation, crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, costs)


# ------------------------------------------------------------------------------ actuation
def test_actuation_torque_and_derivatives(damped_arm):
    arm = damped_arm
    state, actuation, dam = _dam(arm)
    rng = np.random.default_rng(0)
    x, u = rng.normal(size=2 * arm.n), rng.normal(size=len(arm.active))
    data = actuation.createData()
    actuation.calc(data, x, u)
    S = np.zeros((arm.n, len(arm.active)))
    S[list(arm.active), range(len(arm.active))] = 1.0
    np.testing.assert_allclose(data.tau, S @ u - arm.damping * x[arm.n :], rtol=0, atol=1e-15)
    actuation.calcDiff(data, x, u)
    eps = 1e-7  # τ is linear in (x, u): forward differences are exact up to rounding
    for i in range(2 * arm.n):
        d2 = actuation.createData()
        actuation.calc(d2, x + eps * np.eye(2 * arm.n)[i], u)
        np.testing.assert_allclose((d2.tau - data.tau) / eps, data.dtau_dx[:, i], atol=1e-7)
    actuation.commands(data, x, data.tau)
    np.testing.assert_allclose(data.u, u, atol=1e-14)

    ddata = dam.createData()
    num = crocoddyl.DifferentialActionModelNumDiff(dam, False)
    ndata = num.createData()
    dam.calc(ddata, x, u)
    dam.calcDiff(ddata, x, u)
    num.calc(ndata, x, u)
    num.calcDiff(ndata, x, u)
    np.testing.assert_allclose(ddata.Fx, ndata.Fx, atol=1e-5 * max(1.0, np.abs(ddata.Fx).max()))
    np.testing.assert_allclose(ddata.Fu, ndata.Fu, atol=1e-5 * max(1.0, np.abs(ddata.Fu).max()))
    # crocoddyl's ABA with S u − D v is the toolkit's forward dynamics with τ = S u (damping added there)
    np.testing.assert_allclose(ddata.xout, arm.forward_dynamics(x[: arm.n], x[arm.n :], S @ u), atol=1e-10)


def test_integrated_model_matches_numdiff(damped_arm):
    _, _, dam = _dam(damped_arm)
    model = crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, 0.01)
    num = crocoddyl.ActionModelNumDiff(model, False)
    d, nd = model.createData(), num.createData()
    rng = np.random.default_rng(1)
    x, u = rng.normal(size=6), rng.normal(size=2)
    model.calc(d, x, u)
    model.calcDiff(d, x, u)
    num.calc(nd, x, u)
    num.calcDiff(nd, x, u)
    np.testing.assert_allclose(d.Fx, nd.Fx, atol=1e-6)
    np.testing.assert_allclose(d.Fu, nd.Fu, atol=1e-6)


# ------------------------------------------------------------------------------ residuals
def _residual_fd(dam, name, x, u, eps=1e-7):
    data = dam.createData()
    dam.calc(data, x, u)
    dam.calcDiff(data, x, u)
    Rx = np.array(data.costs.costs[name].residual.Rx)
    r0 = np.array(data.costs.costs[name].residual.r)
    fd = np.empty_like(Rx)
    for i in range(x.size):
        dam.calc(data, x + eps * np.eye(x.size)[i], u)
        fd[:, i] = (np.array(data.costs.costs[name].residual.r) - r0) / eps
    return Rx, fd, r0


@pytest.mark.parametrize(
    "obstacle",
    [
        Obstacle("box", (0.45, 0.3), size=(0.08, 0.05), angle=0.3),
        Obstacle("capsule", (0.3, 0.35), radius=0.03, length=0.2, angle=-0.4),
    ],
)
def test_distance_residual_derivatives(obstacle):
    arm = robots.load("paper-3r")
    sc = Scenario(robot=arm, x0=[0] * 6, goal=[1, 1, 1, 0, 0, 0], weights=[1] * 6, obstacles=[obstacle])
    state = crocoddyl.StateMultibody(pin.Model(arm.model))
    links = oc_problem._link_points(arm, sc.scene, 0.05)
    _, Distance = oc_problem._residual_classes(crocoddyl)
    res = Distance(state, 2, [(j, pts) for j, pts, _, _ in links], obstacle, obstacle.placement(arm))
    costs = crocoddyl.CostModelSum(state, 2)
    costs.addCost("d", crocoddyl.CostModelResidual(state, res), 1.0)
    _, _, dam = _dam(arm, costs)
    q = np.array([0.6, 0.4, -0.5])
    Rx, fd, r = _residual_fd(dam, "d", np.r_[q, 0.1, -0.2, 0.3], np.zeros(2))
    np.testing.assert_allclose(Rx, fd, atol=1e-6)
    # the point distances bound coal's capsule distance from above by the link radius
    radius = sc.scene.capsules[0][0]
    assert r.min() - radius == pytest.approx(sc.scene.clearance(q[None])[0], abs=0.03)
    assert r.min() - radius >= sc.scene.clearance(q[None])[0] - 1e-6


def test_path_residual_derivatives():
    sc = load_scenario("paper-4.2-tracking")
    arm = sc.arm
    state = crocoddyl.StateMultibody(pin.Model(arm.model))
    Path, _ = oc_problem._residual_classes(crocoddyl)
    for points in (sc.path_points, np.array([[0.3, 0.1], [0.5, 0.4], [0.2, 0.6]])):
        res = Path(state, 2, state.pinocchio.getFrameId(arm.tip_frame), arm.from_plane(points))
        costs = crocoddyl.CostModelSum(state, 2)
        costs.addCost("p", crocoddyl.CostModelResidual(state, res), 1.0)
        _, _, dam = _dam(arm, costs)
        x = np.r_[np.asarray(sc.x0[:3]) + np.array([0.1, -0.05, 0.2]), 0.0, 0.0, 0.0]
        Rx, fd, r = _residual_fd(dam, "p", x, np.zeros(2))
        np.testing.assert_allclose(Rx, fd, atol=1e-6)
        tip = arm.tip_position(x[:3])
        assert np.linalg.norm(r) == pytest.approx(float(path_deviation(tip, points)), abs=1e-12)


# ------------------------------------------------------------------------------ a short problem
def test_short_problem_solves_and_replays(result, polished):
    p, n, N = polished, 3, result.scenario.task.N
    assert p.converged and all(s.gap == 0.0 for s in p.stages)
    assert p.q.shape == (N + 1, n) and p.u.shape == (N, 2) and p.K.shape == (N, 2, 2 * n)
    assert p.xs.shape == (N + 1, 2 * n)
    # The replay at dt integrates the same RK4 map with the same held torques as crocoddyl (the
    # feedback term is K (xs − x) ≈ 0): only rounding differs. 1e-9 leaves 1000× over the 1e-12
    # measured on 100 steps.
    assert p.metrics["replay_gap"] <= 1e-9
    np.testing.assert_allclose(np.c_[p.q, p.v], p.xs, atol=1e-9)
    # the obstacle target of the polish (1e-5 rad, 1e-5 rad/s), on a 1-s move of 1 rad per joint
    assert p.metrics["final_error"] <= 1e-5 and p.metrics["final_velocity_max"] <= 1e-5
    assert result.metrics["final_error"] > 0.1  # the warm start was far from the goal
    # dt/10: RK4's error of this 1-s motion (peak |τ| ≈ 3 N m) is ~1e-3 rad mid-way; the
    # feedback gains bring the end back to the goal
    assert p.metrics["integration_gap"] < 1e-2
    assert p.metrics["fine"]["final_error"] < 1e-4
    assert np.all(p.tau[:, 2] == 0.0)
    assert p.metrics["peak_torque"][2] == 0.0


def test_passive_torque_zero_by_inverse_dynamics(result, polished):
    arm = result.scenario.arm
    p, P_ = polished, list(arm.passive)
    peak = np.abs(p.tau).max()
    data = arm.model.createData()
    worst = 0.0
    for i in range(len(p.t)):  # the replay: q̈ from the applied τ, then RNEA + friction gives τ back
        a = arm.forward_dynamics(p.q[i], p.v[i], p.tau[i])
        tau = pin.rnea(arm.model, data, p.q[i], p.v[i], a) + arm.joint_friction(p.v[i])
        worst = max(worst, np.abs(tau[P_]).max())
        np.testing.assert_allclose(tau[list(arm.active)], p.tau[i, list(arm.active)], atol=1e-9 * peak)
    assert worst <= 1e-9 * peak
    # inside crocoddyl's model: the accelerations it integrates need zero passive torque
    problem, _, _ = P.build_problem(result)
    problem.calc(list(p.xs), list(p.u))
    worst = 0.0
    for k in range(0, len(p.u), 7):
        d = problem.runningDatas[k].differential[0]
        q, v = p.xs[k, :3], p.xs[k, 3:]
        tau = pin.rnea(arm.model, data, q, v, np.array(d.xout)) + arm.joint_friction(v)
        worst = max(worst, np.abs(tau[P_]).max())
        np.testing.assert_allclose(tau[list(arm.active)], p.u[k], atol=1e-9 * peak)
        np.testing.assert_allclose(problem.runningDatas[k].xnext, p.xs[k + 1], atol=1e-12)  # no gaps
    assert worst <= 1e-9 * peak


def test_spatial_arm_with_a_sphere_polishes():
    """A spatial arm (spatial-4r, a passive roll) whose warm start goes through the sphere: the
    polish ends at the goal, at rest, clear of the sphere by the margin (coal's distances in the
    toolkit's metrics), with zero passive torque by Pinocchio's inverse dynamics."""
    # the sphere where this short search's arm passes in its first second, and the penalty off: the
    # GA's answer goes through it (under the arm's declared zero gravity the built-in's own sphere
    # is not in the way within 1 s)
    sc = load_scenario(
        "spatial-4r-obstacle",
        T=1.0,
        segments=5,
        population=8,
        generations=2,
        backend="pinocchio",
        obstacles=[{"shape": "sphere", "center": [0.618, 0.217, -0.103], "radius": 0.06}],
        constraint="penalty",
        penalty=0.0,
    )
    res = optimize(sc, seed=0, progress=False)
    assert res.metrics["min_clearance"] < 0.0 and res.metrics["final_error"] > 0.1  # colliding, far from the goal
    p = P.polish(res)
    arm, N = sc.arm, sc.task.N
    assert p.converged and p.q.shape == (N + 1, arm.n) and p.u.shape == (N, len(arm.active))
    assert p.metrics["replay_gap"] <= 1e-9
    assert p.metrics["final_error"] <= 1e-6 and p.metrics["final_velocity_max"] <= 1e-6
    assert p.metrics["min_clearance"] >= sc.config.clearance_margin
    data = arm.model.createData()
    peak = np.abs(p.tau).max()
    for i in range(0, N + 1, 5):
        a = arm.forward_dynamics(p.q[i], p.v[i], p.tau[i])
        tau = pin.rnea(arm.model, data, p.q[i], p.v[i], a) + arm.joint_friction(p.v[i])
        assert np.abs(tau[list(arm.passive)]).max() <= 1e-9 * peak


def test_state_weight_depends_on_the_task_unless_set(polished):
    assert P.PolishSettings().state_weight_for(False) == 1e-2  # rest to rest
    assert P.PolishSettings().state_weight_for(True) == 1e-3  # a tip path: a weaker pull toward the goal
    assert P.PolishSettings(state_weight=0.5).state_weight_for(True) == 0.5
    assert polished.metrics["state_weight"] == 1e-2  # paper-4.1-free has no path


def test_unconverged_is_flagged(result):
    p = P.polish(result, P.PolishSettings(terminal_weights=(1e2,), max_iterations=3, cost_tolerance=0.0))
    assert not p.converged and p.stages[-1].reason == "iterations" and p.stages[-1].iterations == 3
    assert p.metrics["converged"] is False


def test_crocoddyl_callbacks_see_every_iteration(result):
    """``polish(..., callbacks=[...])`` hands crocoddyl callbacks to FDDP: a callback of the
    user's counts the same iterations as the stages record, and one that is not a callback is
    refused before the solver starts."""

    class Seen(crocoddyl.CallbackAbstract):
        def __init__(self):
            crocoddyl.CallbackAbstract.__init__(self)
            self.costs = []

        def __call__(self, solver):
            self.costs.append(float(solver.cost))

    seen = Seen()
    settings = P.PolishSettings(terminal_weights=(1e2, 1e4), max_iterations=4, cost_tolerance=0.0)
    p = P.polish(result, settings, callbacks=[seen])
    assert len(seen.costs) == sum(s.iterations for s in p.stages) > 0
    assert seen.costs[-1] == pytest.approx(p.stages[-1].cost)
    with pytest.raises(P.PolishError, match=r"callbacks: .* is not a crocoddyl.CallbackAbstract"):
        P.polish(result, settings, callbacks=[print])


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "key, value",
    [
        ("control_weight", 0.0),
        ("state_weight", -1.0),
        ("clearance_weight", np.nan),
        ("terminal_weights", (1e2, 0.0)),
        ("terminal_weights", ()),
        ("path_ramp", 2.0),
        ("path_weight", 0),
        ("point_spacing", np.inf),
        ("clearance_margin", -0.01),
        ("max_iterations", 0),
        ("substeps", 1),
        ("stop_tolerance", 0.0),
        ("line_search", (0.5, 0.25)),
        ("line_search", (1.0, 1.0)),
        ("line_search", ()),
        ("reg_raise_below", 0.5),
        ("reg_raise_below", 0.0),
    ],
)
def test_bad_settings(key, value):
    with pytest.raises(P.PolishError, match=key):
        P.PolishSettings(**{key: value})


@pytest.fixture
def no_solver(monkeypatch):
    """Any attempt to build or solve the problem fails the test."""

    def refuse(*args, **kwargs):
        raise AssertionError("the problem was built: the input error was not raised first")

    monkeypatch.setattr(oc_solve, "build_problem", refuse)
    monkeypatch.setattr(oc_solve, "_solve_stage", refuse)


def test_bad_inputs_raise_before_solving(result, no_solver):
    with pytest.raises(P.PolishError, match="Result"):
        P.polish(result.trajectory)
    with pytest.raises(P.PolishError, match="no trajectory"):
        P.polish(dataclasses.replace(result, trajectory=None))
    q = result.trajectory.q.copy()
    q[40, 1] = np.nan
    with pytest.raises(P.PolishError, match="NaN"):
        P.polish(dataclasses.replace(result, trajectory=dataclasses.replace(result.trajectory, q=q)))
    with pytest.raises(P.PolishError, match="shape"):
        short = dataclasses.replace(result.trajectory, tau=result.trajectory.tau[:-1])
        P.polish(dataclasses.replace(result, trajectory=short))
    with pytest.raises(P.PolishError, match="settings"):
        P.polish(result, {"control_weight": 1.0})


def test_arm_without_passive_joint(result, no_solver):
    sc = result.scenario
    arm = dataclasses.replace(sc.arm, passive=())
    runtime = dataclasses.replace(sc.runtime, arm=arm)
    with pytest.raises(P.PolishError, match="no passive joint"):
        P.polish(dataclasses.replace(result, scenario=Scenario(sc.config, runtime)))


def test_settings_it_cannot_express(result, no_solver):
    arm = Arm.from_spec(ArmSpec.uniform(3, passive=[2], friction=[0.01, 0.0, 0.0]))
    sc = Scenario(robot=arm, x0=[0] * 6, goal=[1, 1, 1, 0, 0, 0], weights=[1] * 6, T=1.0)
    with pytest.raises(P.PolishError, match="Coulomb friction"):
        P.polish(dataclasses.replace(result, scenario=sc))


# ------------------------------------------------------------------------------ the dependency
def test_mismatched_pinocchio_is_refused(monkeypatch):
    monkeypatch.setattr(oc_settings, "_checked", None)
    monkeypatch.setattr(oc_settings, "dist_version", lambda dist: "3.2.1")
    monkeypatch.setattr(oc_settings.pin, "__version__", "4.1.0")
    with pytest.raises(P.PolishUnavailable, match=r'Pinocchio 4\.1\.0.*pip install "\.\[oc\]" in a source checkout'):
        P.require_crocoddyl()
    with pytest.raises(P.PolishUnavailable):  # cached: no second import attempt
        P.polish(None)


def test_missing_crocoddyl_is_refused(monkeypatch):
    monkeypatch.setattr(oc_settings, "_checked", None)
    monkeypatch.setattr(oc_settings.util, "find_spec", lambda name: None)
    with pytest.raises(P.PolishUnavailable, match=r'not installed.*pip install "\.\[oc\]" in a source checkout'):
        P.require_crocoddyl()
    assert isinstance(P.PolishUnavailable("x"), underactuated.UnderactuatedError)


def test_unknown_versions_are_probed_in_a_child_process(monkeypatch):
    monkeypatch.setattr(oc_settings, "KNOWN_GOOD", {})
    monkeypatch.setattr(oc_settings, "_checked", None)
    assert P.require_crocoddyl() is crocoddyl  # this environment's pair passes the probe
    monkeypatch.setattr(oc_settings, "_checked", None)
    monkeypatch.setattr(oc_settings, "_PROBE", "import os; os.abort()")  # what a segfault looks like from outside
    with pytest.raises(P.PolishUnavailable, match=r'killed by signal 6.*pip install "\.\[oc\]" in a source checkout'):
        P.require_crocoddyl()


def test_import_leaves_crocoddyl_alone():
    code = "import sys, underactuated, underactuated.polish; assert 'crocoddyl' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# ------------------------------------------------------------------------------ files and the CLI
def test_saved_polish_holds_the_controller_and_its_replay(result, polished, tmp_path):
    import json

    out = P.save_polished(polished, result, tmp_path / "polished", source="somewhere")
    doc = json.loads((out / "polish.json").read_text())
    assert doc["kind"] == "polish" and doc["converged"] == polished.converged
    assert [s["iterations"] for s in doc["stages"]] == [s.iterations for s in polished.stages]
    assert doc["metrics"]["final_error"] == polished.metrics["final_error"]
    assert doc["switching_metrics"]["final_error"] == result.metrics["final_error"]
    with np.load(out / "trajectory.npz") as z:
        for key in ("t", "q", "v", "tau", "u", "K", "xs"):
            np.testing.assert_array_equal(z[key], getattr(polished, key))
        # the saved controller alone reproduces the saved motion in the toolkit's simulator
        q, v, _ = P.replay(
            result.scenario.arm, result.scenario.task.x0, z["u"], z["K"], z["xs"], result.scenario.task.dt
        )
        np.testing.assert_array_equal(q, z["q"])
    assert {"polish_joints.png", "polish_motion.png", "trajectory.csv", "robot.urdf"} <= {p.name for p in out.iterdir()}
    with pytest.raises(underactuated.UnderactuatedError, match="exists; pass force=True"):
        P.save_polished(polished, result, out)
    P.save_polished(polished, result, out, force=True, figures=False, html=True)
    page = (out / "animation.html").read_text()
    assert "no PSC: optimal-control feedback" in page and "then its optimal-control polish" in page
    assert not (out / "polish_joints.png").exists()  # figures=False: the earlier figures are gone
    both = P.both_motions(result, polished)
    N = len(result.trajectory.t)
    np.testing.assert_array_equal(both.q[N:], polished.q)
    assert (both.active[N:] == -1).all() and np.all(np.diff(both.t) > 0)


def test_cli_polish_writes_beside_the_run_and_refuses_bad_settings(result, tmp_path, capsys):
    from underactuated.cli import main

    run = tmp_path / "run"
    result.save(run, figures=False)
    assert main(["polish", str(run), "--set", "max_iterations=0"]) == 2
    assert "max_iterations = 0: must be an integer >= 1" in capsys.readouterr().err
    assert main(["polish", str(run), "--set", "iterations=5"]) == 2
    assert "unknown polish setting(s) iterations" in capsys.readouterr().err
    assert not (run / "polished").exists()  # refused before anything was written
    code = main(["polish", str(run), "--no-figures", "--quiet"])
    said = capsys.readouterr()
    assert code == (0 if "did not converge" not in said.err else 1)
    assert (run / "polished" / "polish.json").exists() and "polished:  final error" in said.out
    # the viewer's page of a polished directory plays both motions, from the saved files alone
    loaded, both = P.load_both(run / "polished")
    with np.load(run / "polished" / "trajectory.npz") as z:
        np.testing.assert_array_equal(both.q, np.concatenate([loaded.trajectory.q, z["q"]]))
    page = tmp_path / "both.html"
    assert main(["show", str(run / "polished"), "--html", str(page)]) == 0
    assert "no PSC: optimal-control feedback" in page.read_text()


def test_a_colliding_controller_is_named_with_its_link_obstacle_and_clearance(polished, tmp_path, capsys):
    """issue 30: the CLI said only "did not converge" of a polish whose controller goes into an
    obstacle. A circle where the goal pose puts the tip: any controller reaching the goal is inside."""
    import json

    from underactuated.cli import main

    arm = load_scenario("paper-4.1-free").arm
    tip = arm.tip_position(np.array([[1.0, 1.0, 1.0]]))[0]  # the goal q = (1, 1, 1)
    circle = {"shape": "circle", "center": [float(tip[0]), float(tip[1])], "radius": 0.05}
    sc = load_scenario(
        "paper-4.1-free",
        T=1.0,
        segments=5,
        population=8,
        generations=2,
        backend="pinocchio",
        obstacles=[circle],
        constraint="penalty",
        penalty=0.0,
    )
    res = optimize(sc, seed=0, progress=False)
    run = tmp_path / "run"
    res.save(run, figures=False)
    code = main(["polish", str(run), "--set", "max_iterations=20", "--no-figures", "--quiet"])
    err = capsys.readouterr().err
    doc = json.loads((run / "polished" / "polish.json").read_text())
    contact = doc["metrics"]["contact"]
    assert doc["metrics"]["min_clearance"] < 0 and contact["clearance"] == doc["metrics"]["min_clearance"]
    assert contact["link"] in arm.joint_names and contact["obstacle"] == 0 and 0 <= contact["t"] <= 1.0
    assert code == 1
    assert (
        f"the polished controller collides: the link of joint {contact['link']!r} is "
        f"{-contact['clearance']:.3g} m inside obstacle 0 (circle at (" in err
    )
    assert polished.metrics["contact"] is None  # no obstacle: nothing to name


# ------------------------------------------------------------------------------ the torque box
def test_the_box_constrained_polish_never_exceeds_the_limit(result, polished):
    """A torque limit of 70 % of the unconstrained polish's peak: SolverBoxFDDP keeps every u in the
    box (crocoddyl issue #1512 once skipped the box QP silently, so the solver's own u is checked),
    the replay's torque is within the limit at every step, and the controller replays it."""
    from underactuated.control import closed_loop

    peak = np.asarray(polished.metrics["peak_torque"], dtype=float)
    limit = np.where(peak > 0, 0.7 * peak, 1.0)
    limit[2] = 0.0
    limited = dataclasses.replace(result, scenario=result.scenario.replace(torque_limit=limit.tolist()))
    p = P.polish(limited)
    act = list(limited.scenario.arm.active)
    assert p.metrics["torque_box"] == pytest.approx(limit[act].tolist())
    assert p.metrics["box_violation"] <= 1e-9
    assert np.all(np.abs(p.u) <= limit[act] + 1e-9)
    assert np.all(np.abs(p.tau) <= limit + 1e-9)  # every step of the replay, the passive joint at 0
    assert np.abs(p.tau[:, act]).max() >= 0.99 * limit[act].min()  # the box is active somewhere
    ctrl = p.controller(limited, hold=False)
    cl = closed_loop(limited.scenario.arm, ctrl, limited.scenario.task.x0, limited.scenario.T)
    assert np.abs(cl.q - p.q).max() <= 1e-12 and np.abs(cl.tau[:-1] - p.tau[:-1]).max() <= 1e-12
    assert np.all(np.abs(cl.tau) <= limit + 1e-9)


def test_an_arm_with_one_active_joint_polishes():
    """The acrobot (one active joint): crocoddyl's bindings give its (n, 1) actuation matrices and
    (1, 2n) gains as 1-D arrays; the polish writes and returns them in their matrix shapes."""
    sc = load_scenario("acrobot-swingup", T=0.5, segments=5, population=8, generations=2, backend="pinocchio")
    r = optimize(sc.replace(goal=[-1.2707963267948966, 0.0, 0.0, 0.0]), seed=0, progress=False)
    p = P.polish(r, P.PolishSettings(max_iterations=30, terminal_weights=(1e2, 1e4)))
    N = r.scenario.task.N
    assert p.u.shape == (N, 1) and p.K.shape == (N, 1, 4)
    assert np.all(np.abs(p.tau[:, 1]) <= 6.0 + 1e-9) and np.all(p.tau[:, 0] == 0.0)
    assert p.metrics["final_error"] < r.metrics["final_error"]
