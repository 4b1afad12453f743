"""Gravity is what the robot and the run declare: shipped robots, built-in scenarios, run folders.

The independent facts: gravity torques from the potential energy of the link COMs, placed by
yourdfpy's forward kinematics (not Pinocchio), and gravity fitted back from the inverse dynamics of
a planned run's own samples.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy as yd

from underactuated import Arm, ArmSpec, Result, Scenario, load_scenario, optimize, robots
from underactuated.exceptions import ScenarioError, UnderactuatedError, URDFError
from underactuated.scenario import builtin_names

SHIPPED = robots.names()
TINY = {"population": 8, "generations": 2, "segments": 10, "T": 2.0}


def declared(name: str) -> np.ndarray:
    """The gravity a shipped robot's spec declares: its magnitude along −z of the world (the
    vertical plane turns the base, not gravity)."""
    return np.array([0.0, 0.0, -robots.spec(name).gravity])


def potential_gravity_torques(urdf: str, gravity: np.ndarray, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """G(q) = ∂V/∂q with V = −Σ m_i g·c_i(q), the COMs c_i placed by yourdfpy (central differences)."""
    model = yd.URDF.load(__import__("io").BytesIO(urdf.encode()), build_scene_graph=True, load_meshes=False)
    names = [j.name for j in model.robot.joints if j.type != "fixed"]
    links = [link for link in model.robot.links if link.inertial is not None and link.inertial.mass > 0]

    def V(qq: np.ndarray) -> float:
        model.update_cfg(dict(zip(names, qq, strict=True)))
        total = 0.0
        for link in links:
            com = model.get_transform(link.name) @ link.inertial.origin
            total -= link.inertial.mass * float(gravity @ com[:3, 3])
        return total

    out = np.empty(len(q))
    for j in range(len(q)):
        e = np.zeros(len(q))
        e[j] = h
        out[j] = (V(q + e) - V(q - e)) / (2 * h)
    return out


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_robot_runs_the_declared_gravity(name):
    g = declared(name)
    rng = np.random.default_rng(7)
    for arm in (
        robots.load(name),
        Arm.from_urdf(name),
        Arm.from_urdf(robots.path(name)),
        Arm.from_spec(robots.spec(name)),
    ):
        np.testing.assert_array_equal(arm.gravity, g)
        assert arm.gravity_source == "spec"
        for q in rng.uniform(-np.pi, np.pi, (3, arm.n)):
            G = potential_gravity_torques(arm.urdf, g, q)
            np.testing.assert_allclose(arm.bias(q, np.zeros(arm.n)), G, atol=1e-7)


def test_a_planar_horizontal_arm_feels_no_gravity_but_a_turned_one_does():
    # the check above can fail: a potential computed with the wrong gravity differs
    arm = robots.load("spatial-4r")
    q = np.array([0.3, 0.7, -0.4, 0.2])
    G = potential_gravity_torques(arm.urdf, np.array([0.0, 0.0, -9.81]), q)
    assert np.abs(G).max() > 0.1
    assert np.abs(arm.bias(q, np.zeros(4))).max() == 0.0


def test_gravity_arguments_and_errors(tmp_path):
    path = robots.path("paper-3r")
    np.testing.assert_array_equal(Arm.from_urdf(path, gravity=0).gravity, [0, 0, 0])
    np.testing.assert_array_equal(Arm.from_urdf(path, gravity=[0, -3.7, 0]).gravity, [0, -3.7, 0])
    assert Arm.from_urdf(path, gravity=1.62).gravity_source == "argument"
    # a URDF without a spec beside it: Pinocchio's default, and said so
    copy = tmp_path / "arm.urdf"
    copy.write_text(path.read_text())
    arm = Arm.from_urdf(copy)
    assert arm.gravity_source == "default" and arm.gravity.tolist() == [0.0, 0.0, -9.81]
    assert "Pinocchio's default" in arm.describe()
    # a spec beside it that does not generate it is no declaration
    (tmp_path / "arm.json").write_text(json.dumps(robots.spec("5r").to_dict()))
    assert Arm.from_urdf(copy).gravity_source == "default"
    robots.spec("paper-3r").save(tmp_path / "arm.json")
    assert Arm.from_urdf(copy).gravity_source == "spec"
    for bad in (-1.0, float("nan"), [0, 0], [0, 0, float("inf")], "down", 1e4):
        with pytest.raises(URDFError, match="gravity"):
            Arm.from_urdf(path, gravity=bad)


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_scenario_runs_its_robots_gravity(name):
    sc = load_scenario(name)
    np.testing.assert_array_equal(sc.arm.gravity, declared(sc.config.robot))
    np.testing.assert_array_equal(sc.task.arm.model.gravity.linear, declared(sc.config.robot))


def test_scenario_gravity_key():
    sc = load_scenario("paper-4.1-free", gravity=[0.0, -9.81, 0.0])
    np.testing.assert_array_equal(sc.arm.gravity, [0.0, -9.81, 0.0])
    assert sc.to_dict()["gravity"] == [0.0, -9.81, 0.0]
    assert "gravity" not in load_scenario("paper-4.1-free").to_dict()
    np.testing.assert_array_equal(sc.replace(gravity=0).arm.gravity, [0, 0, 0])
    with pytest.raises(ScenarioError, match="gravity"):
        load_scenario("paper-4.1-free", gravity=[1, 2])
    arm = robots.load("paper-3r")
    with pytest.raises(ScenarioError, match="differs from the Arm's own"):
        Scenario(robot=arm, x0=[0] * 6, goal=[1] * 3 + [0] * 3, weights=[1] * 6, gravity=0)
    made = Scenario(
        robot=Arm.from_urdf(robots.path("paper-3r"), gravity=[0, -9.81, 0]),
        x0=[0] * 6,
        goal=[1] * 3 + [0] * 3,
        weights=[1] * 6,
    )
    # the Arm's gravity stays when the runtime is built again from its URDF text
    np.testing.assert_array_equal(made.replace(passive=["joint2"]).arm.gravity, [0, -9.81, 0])


def fitted_gravity(
    arm: Arm, t: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray, active: np.ndarray
) -> np.ndarray:
    """The gravity vector (3,) that explains the saved torques: least squares of
    τ_i = RNEA_{g=0}(q_i, v_i, a_i) + Σ_k g_k RNEA_{g=e_k}(q_i, 0, 0) over every joint, with a_i by
    central differences of v at samples away from a switch."""
    model = pin.Model(arm.model)
    data = model.createData()
    dt = t[1] - t[0]
    rows, rhs = [], []
    for i in range(1, len(t) - 1):
        if not active[i - 1] == active[i] == active[i + 1]:
            continue
        a = (v[i + 1] - v[i - 1]) / (2 * dt)
        model.gravity.linear = np.zeros(3)
        base = pin.rnea(model, data, q[i], v[i], a) + arm.joint_friction(v[i])
        cols = []
        for k in range(3):
            e = np.zeros(3)
            e[k] = 1.0
            model.gravity.linear = e
            cols.append(pin.rnea(model, data, q[i], np.zeros(arm.n), np.zeros(arm.n)).copy())
        rows.append(np.column_stack(cols))
        rhs.append(tau[i] - base)
    A, b = np.concatenate(rows), np.concatenate(rhs)
    return np.linalg.lstsq(A, b, rcond=None)[0]


@pytest.mark.parametrize(
    "scenario, robot, expected",
    [
        ("spatial-4r-obstacle", "spatial-4r", [0.0, 0.0, 0.0]),
        ("paper-4.1-free", "pendubot", [0.0, 0.0, -9.81]),
    ],
)
def test_gravity_fitted_from_a_runs_inverse_dynamics(scenario, robot, expected):
    sc = load_scenario(scenario, **TINY)
    if robot != sc.config.robot:
        sc = sc.replace(
            robot=robot, x0=[0.0] * 4, goal=[0.5, 0.5, 0, 0], weights=[1e4] * 2 + [100] * 2, kp=None, kv=None
        )
    res = optimize(sc, seed=1, progress=False)
    tr = res.trajectory
    g = fitted_gravity(sc.arm, tr.t, tr.q, tr.v, tr.tau, tr.active)
    np.testing.assert_allclose(g, expected, atol=0.05)


@pytest.mark.parametrize("robot", ["spatial-4r", "pendubot"])
def test_save_load_resimulate_equals_the_saved_run(tmp_path, robot):
    if robot == "spatial-4r":
        sc = load_scenario("spatial-4r-obstacle", **TINY)
    else:  # a vertical-plane arm
        sc = load_scenario("paper-4.1-free", **TINY).replace(
            robot=robot, x0=[0.0] * 4, goal=[0.5, 0.5, 0, 0], weights=[1e4] * 2 + [100] * 2, kp=None, kv=None
        )
    res = optimize(sc, seed=0, progress=False)
    res.save(tmp_path / "run", figures=False)
    doc = json.loads((tmp_path / "run" / "result.json").read_text())
    assert doc["robot"]["model"]["gravity"] == sc.arm.gravity.tolist()
    back = Result.load(tmp_path / "run")
    np.testing.assert_array_equal(back.scenario.arm.gravity, sc.arm.gravity)
    again = back.scenario.trajectory(back.genes, reals=back.reals)
    saved = back.trajectory
    np.testing.assert_allclose(again.q, saved.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(again.v, saved.v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(again.tau, saved.tau, rtol=0, atol=1e-12)
    tau, _ = back.scenario.controllers.torques(saved.active, saved.q, saved.v, back.scenario.goal)
    np.testing.assert_allclose(tau, saved.tau, rtol=0, atol=1e-9)


def test_a_run_folder_refuses_another_model(tmp_path):
    sc = load_scenario("spatial-4r-obstacle", **TINY)
    optimize(sc, seed=0, progress=False).save(tmp_path / "run", figures=False)
    path = tmp_path / "run" / "result.json"
    doc = json.loads(path.read_text())
    doc["robot"]["model"]["damping"] = [0.1] * 4
    path.write_text(json.dumps(doc))
    with pytest.raises(UnderactuatedError, match="not the one this run was planned on: damping"):
        Result.load(tmp_path / "run")
    doc["robot"]["model"] = {"gravity": "down"}
    path.write_text(json.dumps(doc))
    with pytest.raises(UnderactuatedError, match="robot.model"):
        Result.load(tmp_path / "run")


def test_info_shows_gravity(capsys):
    from underactuated.cli import main

    assert main(["info", "spatial-4r"]) == 0
    out = capsys.readouterr().out
    assert "gravity: [0, 0, 0] m/s²" in out and "spec" in out


def test_peak_torque_against_effort_limit():
    sc = load_scenario("paper-4.1-obstacle", **TINY)
    m = optimize(sc, seed=0, progress=False).metrics
    assert m["effort_limit"] == sc.arm.model.effortLimit.tolist() == [10.0, 10.0, 0.0]
    assert m["effort_exceeded"] == [
        sc.arm.joint_names[j] for j in sc.arm.active if m["peak_torque"][j] > m["effort_limit"][j]
    ]
    low = ArmSpec.uniform(3, passive=[2], length=0.3, mass=0.3, com=0.15, effort=0.05)
    weak = Scenario(robot=Arm.from_spec(low), x0=list(sc.x0), goal=list(sc.goal), weights=list(sc.weights), **TINY)
    m = optimize(weak, seed=0, progress=False).metrics
    assert m["effort_limit"] == [0.05, 0.05, 0.0]
    assert m["effort_exceeded"] and all(
        m["peak_torque"][weak.arm.joint_names.index(j)] > 0.05 for j in m["effort_exceeded"]
    )
