"""Robots from the ecosystem: example-robot-data robots in scenarios and the CLI (their meshes
found by the loader, runs that load in a shell without ROS_PACKAGE_PATH), package_dirs, and arms
made from Pinocchio models."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from underactuated import Arm, Result, Scenario, UnderactuatedError, optimize, robots
from underactuated.cli import main


def test_an_example_robot_data_robot_plans_and_its_run_loads_in_a_bare_shell(tmp_path):
    sc = Scenario(
        robot="example-robot-data:double_pendulum",
        passive=["joint1"],
        x0=[0, 0, 0, 0],
        goal=[np.pi, 0, 0, 0],
        weights=[1e3, 1e3, 10, 10],
        T=1.0,
        segments=4,
        population=6,
        generations=2,
        backend="pinocchio",
    )
    res = optimize(sc, seed=0, progress=False)
    res.save(tmp_path / "run", figures=False)
    doc = json.loads((tmp_path / "run" / "result.json").read_text())
    assert (
        doc["robot"]["loader"]["name"] == "example-robot-data" and doc["robot"]["loader"]["robot"] == "double_pendulum"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH")}
    code = (
        "import sys; from underactuated import Result; r = Result.load(sys.argv[1]); "
        "print(r.genes.tolist(), r.scenario.arm.passive)"
    )
    p = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "run")],
        capture_output=True,
        text=True,
        env=env,
        cwd=str(tmp_path),
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == f"{res.genes.tolist()} (0,)"


def test_package_dirs_find_the_meshes_of_a_urdf(tmp_path):
    from example_robot_data.robots_loader import ROBOTS

    loader = ROBOTS["double_pendulum"]()
    root = Path(loader.model_path).resolve()
    urdf = root / loader.path / loader.urdf_subpath / loader.urdf_filename
    copy = tmp_path / "dp.urdf"  # away from its package: package:// cannot be found from its folder
    copy.write_text(urdf.read_text())
    settings = {"passive": ["joint1"], "x0": [0] * 4, "goal": [1, 0, 0, 0], "weights": [1] * 4}
    assert "package://" in copy.read_text()  # its meshes are package:// paths
    with pytest.raises(UnderactuatedError, match="mesh"):
        Scenario(robot=str(copy), **settings)
    sc = Scenario(robot=str(copy), package_dirs=[str(root), str(root.parent), str(root.parent.parent)], **settings)
    assert sc.arm.n == 2 and sc.config.package_dirs == (str(root), str(root.parent), str(root.parent.parent))
    assert "package_dirs" in sc.to_dict()


def test_info_takes_example_robot_data_names(capsys):
    assert main(["info", "ur5", "--passive", "elbow_joint"]) == 0
    out = capsys.readouterr().out
    assert "robot: ur5" in out and "elbow_joint              passive" in out
    assert main(["info", "example-robot-data:double_pendulum", "--passive", "joint1"]) == 0
    assert "n = 2 joints" in capsys.readouterr().out
    assert main(["info", "ur5"]) == 2  # its URDF marks no joint passive: say so
    assert "declare them with passive=" in capsys.readouterr().err


def test_an_arm_from_a_pinocchio_model_has_the_same_dynamics(tmp_path):
    from example_robot_data import load

    urdf_arm = robots.load("paper-3r")
    arm = Arm.from_pinocchio(urdf_arm.model, urdf_arm.collision_model, urdf_arm.visual_model, passive=["joint3"])
    q, v = np.array([0.3, -0.2, 0.5]), np.array([0.1, 0.4, -0.3])
    np.testing.assert_array_equal(arm.mass_matrix(q), urdf_arm.mass_matrix(q))
    np.testing.assert_array_equal(arm.bias(q, v), urdf_arm.bias(q, v))
    assert arm.passive == (2,) and arm.tip_frame == "tip" and arm.planar
    ur5 = Arm.from_pinocchio(load("ur5"), passive=["elbow_joint"])  # a RobotWrapper
    assert ur5.n == 6 and ur5.passive == (2,)
    sc = Scenario(
        robot=arm, x0=[0] * 6, goal=[1, 1, 1, 0, 0, 0], weights=[1] * 6, T=1.0, segments=4, population=4, generations=1
    )
    res = optimize(sc, seed=0, progress=False)
    res.save(tmp_path / "run", figures=False)  # its URDF is written from the model (tests/test_from_pinocchio.py)
    assert Result.load(tmp_path / "run").genes.tolist() == res.genes.tolist()
    with pytest.raises(UnderactuatedError, match="all joints"):
        Arm.from_pinocchio(urdf_arm.model, passive=[0, 1, 2])


def test_info_takes_package_dirs(tmp_path, capsys):
    from example_robot_data.robots_loader import ROBOTS

    loader = ROBOTS["double_pendulum"]()
    root = Path(loader.model_path).resolve()
    copy = tmp_path / "dp.urdf"
    copy.write_text((root / loader.path / loader.urdf_subpath / loader.urdf_filename).read_text())
    assert main(["info", str(copy), "--passive", "joint1"]) == 2
    assert "mesh" in capsys.readouterr().err
    dirs = [a for d in (root, root.parent, root.parent.parent) for a in ("--package-dir", str(d))]
    assert main(["info", str(copy), "--passive", "joint1", *dirs]) == 0
    assert "n = 2 joints" in capsys.readouterr().out


def test_an_example_robot_data_arm_object_saves_a_run_that_loads_in_a_bare_shell(tmp_path):
    arm = Arm.from_example_robot_data("double_pendulum", passive=["joint1"])  # meshes from package://
    sc = Scenario(
        robot=arm,
        x0=[0] * 4,
        goal=[np.pi, 0, 0, 0],
        weights=[1e3, 1e3, 10, 10],
        T=1.0,
        segments=4,
        population=4,
        generations=1,
        backend="pinocchio",
    )
    optimize(sc, seed=0, progress=False).save(tmp_path / "run", figures=False)
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH")}
    code = "import sys; from underactuated import Result; print(Result.load(sys.argv[1]).scenario.arm.n)"
    p = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "run")],
        capture_output=True,
        text=True,
        env=env,
        cwd=str(tmp_path),
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "2"


def test_scenarios_of_arm_objects_rebuild_from_the_arms_urdf(tmp_path):
    spec_arm = Arm.from_spec(robots.spec("paper-3r"))  # named like the shipped robot, but its own object
    sc = Scenario(robot=spec_arm, x0=[0] * 6, goal=[1, 1, 1, 0, 0, 0], weights=[1] * 6, T=1.0, segments=4)
    assert sc.config.robot.startswith("arm:")  # never the shipped name
    other = sc.replace(passive=["joint2"])  # a rebuild: from the Arm's URDF text, not a lookup by name
    assert other.arm.passive == (1,) and other.arm.urdf == spec_arm.urdf
    res = optimize(sc.replace(population=4, generations=1), seed=0, progress=False)
    res.save(tmp_path / "run", figures=False)
    loaded = Result.load(tmp_path / "run")
    moved = loaded.scenario.replace(robot="paper-3r", passive=None)  # another robot: not the run's copy
    assert moved.config.robot == "paper-3r" and moved.arm.urdf == robots.load("paper-3r").urdf


def test_arms_from_pinocchio_models_resume_and_branched_models_are_refused(tmp_path):
    import pinocchio as pin

    base = robots.load("paper-3r")
    settings = dict(x0=[0] * 6, goal=[1, 1, 1, 0, 0, 0], weights=[1] * 6, T=1.0, segments=4, population=4)
    sc = Scenario(robot=Arm.from_pinocchio(base.model, passive=["joint3"]), generations=1, **settings)
    first = optimize(sc, seed=0, checkpoint_dir=tmp_path, progress=False)
    again = Scenario(robot=Arm.from_pinocchio(base.model, passive=["joint3"]), generations=2, **settings)
    more = optimize(again, seed=0, checkpoint_dir=tmp_path, resume=True, progress=False)  # the same URDF written
    assert more.history[0] == first.history[0] and len(more.history) == 2
    tree = pin.Model()
    for k in range(2):  # two joints on the base: a tree, not a chain
        j = tree.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), f"j{k}")
        tree.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(UnderactuatedError, match="not a serial chain"):
        Arm.from_pinocchio(tree, passive=["j1"])
