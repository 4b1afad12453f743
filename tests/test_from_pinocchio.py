"""Arms made from Pinocchio models (``Arm.from_pinocchio``) carry a URDF written from the model
(``robot.export``), so their runs save, load, show and polish like any other.

Each fact is checked against an independent source: the written URDF built again by Pinocchio
itself (``buildModelFromXML``: M by CRBA, h by ``nonLinearEffects``), the arm loaded from it by
the toolkit's own reader (tip, limits, coal distances), and a run directory read back. What a
URDF cannot hold is refused when the ``Scenario`` is built, naming it.
"""

from __future__ import annotations

import json
import os

import coal
import numpy as np
import pinocchio as pin
import pytest

from underactuated import Arm, ArmSpec, Obstacle, Result, Scenario, ScenarioError, generate_urdf, optimize, robots
from underactuated.robot.collision import Scene
from underactuated.viz import static_html

RUN = dict(T=1.0, segments=4, population=6, generations=2, backend="pinocchio")


def _states(n: int, count: int = 6, seed: int = 1) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-3, 3, n), rng.normal(scale=2.0, size=n)) for _ in range(count)]


def _same_dynamics(model: pin.Model, urdf: str) -> None:
    """M(q) (CRBA) and h(q, v) (nonLinearEffects) of ``model`` and of Pinocchio's build of ``urdf``."""
    rebuilt = pin.buildModelFromXML(urdf)
    rebuilt.gravity = pin.Motion(model.gravity)  # a URDF holds no gravity
    assert list(rebuilt.names) == list(model.names)
    for key in ("damping", "friction", "lowerPositionLimit", "upperPositionLimit", "effortLimit", "velocityLimit"):
        np.testing.assert_array_equal(getattr(rebuilt, key), getattr(model, key), err_msg=key)
    a, b = model.createData(), rebuilt.createData()
    for q, v in _states(model.nv):
        Ma, Mb = pin.crba(model, a, q), pin.crba(rebuilt, b, q)
        np.testing.assert_allclose(np.triu(Mb), np.triu(Ma), rtol=0, atol=1e-13 * np.abs(Ma).max())
        ha, hb = pin.nonLinearEffects(model, a, q, v), pin.nonLinearEffects(rebuilt, b, q, v)
        np.testing.assert_allclose(hb, ha, rtol=0, atol=1e-13 * max(1.0, np.abs(ha).max()))


def _coded_model() -> tuple[pin.Model, pin.GeometryModel]:
    """A spatial 3-joint chain built in code: an unaligned axis, turned placements, off-axis inertias,
    damping, friction, limits, gravity along −y, an operational tip frame, and one coal capsule, box
    and sphere (each alone on its link)."""
    model = pin.Model()
    model.name = "coded"
    rng = np.random.default_rng(7)
    joints = [
        pin.JointModelRZ(),
        pin.JointModelRevoluteUnaligned(np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)),
        pin.JointModelRY(),
    ]
    parent, ids = 0, []
    for k, joint in enumerate(joints):
        place = pin.SE3(pin.rpy.rpyToMatrix(*rng.uniform(-1, 1, 3)), np.array([0.25, 0.05 * k, -0.02]))
        parent = model.addJoint(parent, joint, place if k else pin.SE3.Identity(), f"j{k + 1}")
        ids.append(parent)
        model.appendBodyToJoint(
            parent, pin.Inertia(0.4 + 0.1 * k, np.array([0.12, 0.01, -0.02]), _tensor(rng)), pin.SE3.Identity()
        )
    model.lowerPositionLimit[:] = [-2.0, -1.5, -2.5]
    model.upperPositionLimit[:] = [2.0, 1.5, 2.5]
    model.effortLimit[:] = [5.0, 0.0, 3.0]
    model.velocityLimit[:] = [4.0, 5.0, 6.0]
    model.damping[:] = [0.02, 0.01, 0.03]
    model.friction[:] = [0.0, 0.0, 0.0]
    model.gravity.linear = np.array([0.0, -9.81, 0.0])
    tip = pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.25, 0.0, 0.0]))
    model.addFrame(pin.Frame("ee", ids[-1], 0, tip, pin.FrameType.OP_FRAME))
    geometry = pin.GeometryModel()
    along_x = pin.SE3(pin.rpy.rpyToMatrix(0.0, np.pi / 2, 0.0), np.array([0.125, 0.0, 0.0]))
    for k, shape in enumerate([coal.Capsule(0.02, 0.25), coal.Box(0.25, 0.04, 0.03), coal.Sphere(0.05)]):
        geometry.addGeometryObject(pin.GeometryObject(f"shape{k + 1}", ids[k], along_x, shape))
    return model, geometry


def _tensor(rng: np.random.Generator) -> np.ndarray:
    R = pin.rpy.rpyToMatrix(*rng.uniform(-1, 1, 3))
    return R @ np.diag([0.004, 0.003, 0.002]) @ R.T


# ------------------------------------------------------------------------------ the written URDF
def test_the_urdf_of_a_model_from_a_generated_urdf_builds_it_back():
    spec = ArmSpec.uniform(3, passive=[2], damping=[0.05, 0.02, 0.03], friction=[0.0, 0.1, 0.0], plane="vertical")
    model = pin.buildModelFromXML(generate_urdf(spec))
    model.gravity.linear = np.array([0.0, 0.0, -3.7])  # not Pinocchio's default: the arm keeps it
    geometry = pin.buildGeomFromUrdfString(model, generate_urdf(spec), pin.GeometryType.COLLISION)
    arm = Arm.from_pinocchio(model, geometry, passive=[2])
    assert arm.urdf and arm.urdf_error == "" and arm.tip_frame == "tip"
    _same_dynamics(model, arm.urdf)
    again = Arm.from_urdf(arm.urdf, gravity=arm.gravity)  # the passive joint read from the URDF itself
    assert again.passive == (2,) and again.tip_frame == "tip" and again.facts() == arm.facts()
    assert again.planar and arm.planar
    ob = [Obstacle("circle", (0.4, 0.3), radius=0.05), Obstacle("box", (0.2, -0.3), size=(0.1, 0.2), angle=0.4)]
    q = np.array([q for q, _ in _states(3)])
    np.testing.assert_allclose(Scene.build(again, ob).distances(q), Scene.build(arm, ob).distances(q), atol=1e-9)


def test_the_urdf_of_a_model_built_in_code_builds_it_back():
    model, geometry = _coded_model()
    arm = Arm.from_pinocchio(model, geometry, passive=["j2"], tip="ee")
    assert arm.urdf, arm.urdf_error
    _same_dynamics(model, arm.urdf)
    again = Arm.from_urdf(arm.urdf, passive=["j2"], gravity=arm.gravity)
    assert again.facts() == arm.facts() and again.joint_names == ("j1", "j2", "j3")
    qs = np.array([q for q, _ in _states(3)])
    np.testing.assert_allclose(again.tip_position(qs), arm.tip_position(qs), atol=1e-13)
    np.testing.assert_allclose(again.frame_positions(qs), arm.frame_positions(qs), atol=1e-13)
    # the capsule comes back as the toolkit's cylinder and two end spheres, measured as one capsule
    scene = Scene.build(again, [])
    assert scene.capsules[0] is not None and scene.capsules[1] is None
    obstacles = [Obstacle("sphere", (0.3, 0.1, 0.05), radius=0.04), Obstacle("sphere", (0.1, -0.2, 0.3), radius=0.1)]
    np.testing.assert_allclose(
        Scene.build(again, obstacles).distances(qs), Scene.build(arm, obstacles).distances(qs), atol=1e-6
    )  # coal's box distances are GJK's (COAL_BOX_TOLERANCE)


def test_a_model_without_frames_gets_its_joint_frames_and_keeps_its_tip():
    model = pin.Model()  # addJoint alone: no frame but the universe, which is then the tip
    parent = 0
    for k in range(3):
        place = pin.SE3(np.eye(3), np.array([0.2 if k else 0.0, 0.0, 0.0]))
        parent = model.addJoint(parent, pin.JointModelRZ(), place, f"q{k}")
        model.appendBodyToJoint(parent, pin.Inertia.FromCylinder(0.3, 0.01, 0.2), pin.SE3.Identity())
    arm = Arm.from_pinocchio(model, passive=["q1"])
    assert arm.tip_frame == "universe" and arm.urdf, arm.urdf_error
    _same_dynamics(model, arm.urdf)
    again = Arm.from_urdf(arm.urdf, passive=["q1"])  # a URDF reader takes 'tip': written where the tip is
    assert again.tip_frame == "tip"
    qs = np.array([q for q, _ in _states(3)])
    np.testing.assert_allclose(again.tip_position(qs), arm.tip_position(qs), atol=1e-15)
    joints = ["q0", "q1", "q2"]
    np.testing.assert_allclose(again.frame_positions(qs, joints), arm.frame_positions(qs, joints), atol=1e-15)


# ------------------------------------------------------------------------------ runs
def test_a_run_of_a_from_pinocchio_arm_saves_loads_and_shows(tmp_path):
    base = robots.load("paper-3r")
    model = pin.Model(base.model)
    model.gravity.linear = np.array([0.0, -9.81, 0.0])  # in the plane: the run must keep it
    arm = Arm.from_pinocchio(model, base.collision_model, base.visual_model, passive=["joint3"], name="pin3r")
    sc = Scenario(robot=arm, x0=[0] * 6, goal=[1, 1, 1, 0, 0, 0], weights=[1e3] * 3 + [10] * 3, **RUN)
    res = optimize(sc, seed=0, checkpoint_dir=tmp_path / "run", progress=False)  # checkpoints too
    res.save(tmp_path / "run", figures=False, html=True)
    run = tmp_path / "run"
    assert (run / "robot.urdf").read_text() == arm.urdf
    doc = json.loads((run / "result.json").read_text())
    assert doc["robot"]["model"]["gravity"] == [0.0, -9.81, 0.0]
    loaded = Result.load(run)
    assert loaded.genes.tolist() == res.genes.tolist() and loaded.fitness == res.fitness
    assert loaded.scenario.arm.facts() == arm.facts() and loaded.scenario.arm.name == "pin3r"
    np.testing.assert_array_equal(loaded.trajectory.q, res.trajectory.q)
    shown = loaded.scenario.arm.visual_model.geometryObjects
    assert len(shown) == len(arm.visual_model.geometryObjects) == 6  # it shows as it did
    assert static_html(loaded).startswith("<!DOCTYPE html>") and (run / "animation.html").is_file()
    # a scenario of the arm rebuilds from its URDF when a setting of the arm changes
    other = sc.replace(passive=["joint2"])
    assert other.arm.passive == (1,) and other.arm.urdf == arm.urdf and np.array_equal(other.arm.gravity, arm.gravity)


@pytest.mark.parametrize(
    ("what", "shape", "match"),
    [
        ("cone", coal.Cone(0.02, 0.1), "collision geometry 'odd' \\(on joint 'joint2'\\) is a coal Cone"),
        ("mesh", None, "is a coal BVHModelOBBRSS mesh without a file"),
        ("armature", None, "armature"),
    ],
)
def test_what_no_urdf_holds_is_refused_when_the_scenario_is_built(what, shape, match):
    base = robots.load("paper-3r")
    model, geometry = pin.Model(base.model), base.collision_model.copy()
    if what == "mesh":
        shape = coal.BVHModelOBBRSS()
        shape.beginModel(1, 3)
        shape.addTriangle(np.zeros(3), np.array([0.1, 0, 0]), np.array([0, 0.1, 0]))
        shape.endModel()
    if what == "armature":
        model.armature[:] = [0.0, 0.01, 0.0]
    else:
        geometry.addGeometryObject(pin.GeometryObject("odd", 2, pin.SE3.Identity(), shape))
    arm = Arm.from_pinocchio(model, geometry, passive=["joint3"])  # it still simulates
    assert arm.urdf == "" and arm.mass_matrix(np.zeros(3)).shape == (3, 3)
    with pytest.raises(ScenarioError, match="has no URDF, so its runs could not be saved") as info:
        Scenario(robot=arm, x0=[0] * 6, goal=[1, 1, 1, 0, 0, 0], weights=[1] * 6, **RUN)
    assert info.match(match)


# ------------------------------------------------------------------------------ the polish
def _crocoddyl():
    from underactuated import oc

    try:
        return oc.require_crocoddyl()
    except oc.PolishUnavailable as exc:
        if os.environ.get("UNDERACTUATED_REQUIRE_OC"):  # CI's venv with the extra: a skip would hide a broken install
            raise
        pytest.skip(str(exc))


def test_polish_of_a_from_pinocchio_run_works_like_any_other(tmp_path):
    _crocoddyl()
    from underactuated import oc

    base = robots.load("paper-3r")
    arm = Arm.from_pinocchio(base.model, base.collision_model, base.visual_model, passive=["joint3"])
    sc = Scenario(
        robot=arm,
        kp=[4.0, 8.0, 14.0],
        kv=[2.0, 4.0, 2.0],
        x0=[0] * 6,
        goal=[1, 1, 1, 0, 0, 0],
        weights=[1e4] * 3 + [100] * 3,
        T=1.0,
        segments=5,
        population=8,
        generations=2,
        backend="pinocchio",
    )
    res = optimize(sc, seed=0, progress=False)
    res.save(tmp_path / "run", figures=False)
    loaded = Result.load(tmp_path / "run")
    polished, again = oc.polish(res), oc.polish(loaded)
    assert polished.converged and again.converged and polished.metrics["final_error"] <= 1e-5
    np.testing.assert_allclose(again.q, polished.q, atol=1e-9)  # the arm built from its URDF: the same motion
    out = oc.save_polished(again, loaded, tmp_path / "polished", figures=False)
    assert (out / "robot.urdf").read_text() == arm.urdf
