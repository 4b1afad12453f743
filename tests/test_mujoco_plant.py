"""MuJoCo as the plant (``underactuated.plant``): it compiles the shipped URDFs to the same
M(q) and h(q, v) as Pinocchio (an independent engine), and a plan controller closed in MuJoCo
gives the toolkit's own closed loop."""

from __future__ import annotations

import dataclasses
import math
import os
import sys

import numpy as np
import pytest

from underactuated import Arm, generate_urdf, load_scenario, robots
from underactuated.control import FeedbackController, SwitchingController, closed_loop, lqr_hold
from underactuated.exceptions import MissingDependency
from underactuated.plant import mujoco_plant, require_mujoco, run_mujoco
from underactuated.results import Result

if os.environ.get("UNDERACTUATED_REQUIRE_MUJOCO"):  # CI's step with the extra: a skip would hide a broken install
    import mujoco
else:
    mujoco = pytest.importorskip("mujoco", reason='the [mujoco] extra: python3 -m pip install ".[mujoco]"')


@pytest.mark.parametrize("name", robots.names())
def test_mujoco_compiles_the_shipped_arms_to_pinocchios_dynamics(name, tmp_path):
    arm = robots.load(name)
    from underactuated._resources import robot_urdf_path

    plant = mujoco_plant(robot_urdf_path(name).read_text(), arm, 0.01)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, v = rng.normal(size=arm.n), rng.normal(size=arm.n)
        M = arm.mass_matrix(q)
        assert np.abs(plant.mass_matrix(q) - M).max() <= 1e-12 * max(1.0, np.abs(M).max())
        h = arm.bias(q, v) - arm.joint_friction(v)
        assert np.abs(plant.bias(q, v) - h).max() <= 1e-11 * max(1.0, np.abs(h).max())


def test_the_urdfs_damping_reaches_mujoco(tmp_path):
    spec = dataclasses.replace(robots.SPECS["acrobot"], damping=(0.2, 0.3))
    text = generate_urdf(spec, tmp_path / "damped.urdf")
    arm = Arm.from_urdf(tmp_path / "damped.urdf", passive=["joint1"], gravity=robots.load("acrobot").gravity)
    plant = mujoco_plant(text, arm, 0.01)
    assert np.allclose(plant.model.dof_damping[plant.dof], [0.2, 0.3])
    assert np.allclose(arm.damping, [0.2, 0.3])


def test_the_switching_controller_in_mujoco_is_the_toolkits_closed_loop():
    sc = load_scenario("paper-4.1-obstacle", T=2.0, segments=10)
    rng = np.random.default_rng(4)
    r = Result.from_genes(sc, rng.integers(0, sc.n_psc, sc.segments))
    task = sc.runtime.task
    ctrl = SwitchingController(task.controllers, r.genes, task.goal, sc.T, sc.dt)
    ours = closed_loop(task.arm, ctrl, task.x0, sc.T)
    from underactuated._resources import robot_urdf_path

    plant = mujoco_plant(robot_urdf_path("paper-3r").read_text(), task.arm, sc.dt)
    theirs = run_mujoco(plant, ctrl, task.x0, sc.T)
    assert not theirs.diverged
    assert np.abs(theirs.q - ours.q).max() <= 1e-9
    assert np.abs(theirs.v - ours.v).max() <= 1e-8
    assert mujoco.get_mjcb_passive() is None  # the callback is restored


def test_the_acrobot_hold_rejects_a_push_in_mujoco():
    arm = robots.load("acrobot")
    goal = np.array([math.pi / 2, 0.0, 0.0, 0.0])
    hold = lqr_hold(arm, goal, 0.01)
    ctrl = FeedbackController(np.zeros((1, 1)), np.zeros((1, 1, 4)), np.tile(goal, (2, 1)), arm.active, 0.01, hold=hold)
    from underactuated._resources import robot_urdf_path

    plant = mujoco_plant(robot_urdf_path("acrobot").read_text(), arm, 0.01, integrator="implicitfast")
    out = run_mujoco(plant, ctrl, goal + np.array([0.02, -0.02, 0.05, 0.0]), 8.0)
    assert np.abs(np.r_[out.q[-1], out.v[-1]] - goal).max() <= 1e-4
    assert np.abs(out.tau[:, 1]).max() <= 10.0


def test_without_mujoco_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(MissingDependency, match=r"\[mujoco\]"):
        require_mujoco()


def test_cli_replay_in_mujoco_reports_the_difference(tmp_path, capsys):
    from underactuated.cli import main

    sc = load_scenario("paper-4.1-obstacle", T=2.0, segments=10)
    r = Result.from_genes(sc, np.random.default_rng(4).integers(0, sc.n_psc, sc.segments))
    run = r.save(tmp_path / "run", figures=False)
    assert main(["replay", str(run), "--engine", "mujoco", "--json", str(tmp_path / "r.json")]) == 0
    import json

    doc = json.loads((tmp_path / "r.json").read_text())
    assert abs(doc["difference"]["final_error"]) <= 1e-9
    assert doc["mujoco"]["final_error"] == pytest.approx(r.metrics["final_error"], abs=1e-9)
    assert "difference" in capsys.readouterr().out
