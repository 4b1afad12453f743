"""Arm.from_urdf / from_spec / from_example_robot_data: sources, the active/passive split and where
it came from, example-robot-data's double pendulum (acrobot, pendubot) and UR5."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from underactuated import Arm, ArmSpec, PassiveJointError, UnknownName, URDFError, generate_urdf

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO / "robots" / "paper-3r.urdf"


def erd_urdf(name: str) -> Path:
    """The URDF file example-robot-data ships for ``name`` (found with its own loader)."""
    from example_robot_data.robots_loader import ROBOTS

    loader = ROBOTS[name]()
    return Path(loader.model_path) / loader.path / loader.urdf_subpath / loader.urdf_filename


def revolute_joints(path: Path) -> list[ET.Element]:
    return [j for j in ET.parse(path).getroot().findall("joint") if j.get("type") == "revolute"]


def split(arm: Arm) -> tuple[list[str], list[str]]:
    return [arm.joint_names[i] for i in arm.active], [arm.joint_names[i] for i in arm.passive]


# ---------------------------------------------------------------- sources
@pytest.mark.parametrize("kind", ["path", "str-path", "registry", "xml"])
def test_sources_give_the_same_arm(kind):
    source = {"path": PAPER, "str-path": str(PAPER), "registry": "paper-3r", "xml": PAPER.read_text()}[kind]
    arm = Arm.from_urdf(source)
    assert arm.n == 3
    assert arm.joint_names == ("joint1", "joint2", "joint3")
    assert arm.passive == (2,) and arm.active == (0, 1)
    assert arm.passive_source == "urdf"
    assert arm.tip_frame == "tip"
    assert [arm.model.inertias[i].mass for i in (1, 2, 3)] == pytest.approx([0.3, 0.3, 0.3], rel=1e-15)
    assert arm.n_psc == 3  # C(3, 2)
    assert arm.urdf == PAPER.read_text()


def test_xml_string_with_leading_whitespace_and_bom():
    arm = Arm.from_urdf("\n   " + PAPER.read_text())
    assert arm.passive == (2,)
    assert Arm.from_urdf("\ufeff" + PAPER.read_text()).passive == (2,)


def test_unknown_source_lists_shipped_names():
    with pytest.raises(URDFError, match="neither a file.*paper-3r"):
        Arm.from_urdf("paper-9r")


# ---------------------------------------------------------------- passive joints
@pytest.mark.parametrize(
    "passive, expected",
    [
        (["joint1"], (0,)),
        ("joint2", (1,)),
        ([0, 2], (0, 2)),
        ((2, "joint1"), (0, 2)),
        (np.array([1]), (1,)),
        (1, (1,)),
    ],
)
def test_explicit_passive_wins_over_urdf(passive, expected):
    arm = Arm.from_urdf(PAPER, passive=passive)
    assert arm.passive == expected
    assert arm.passive_source == "argument"
    assert set(arm.active) == {0, 1, 2} - set(expected)
    assert arm.n_psc == {1: 3, 2: 3}[len(expected)]


def test_split_is_reported():
    arm = Arm.from_urdf(PAPER, passive=[0])
    text = arm.describe()
    assert "active:  ['joint2', 'joint3']" in text
    assert "passive: ['joint1']  (from argument)" in text
    assert "C(3, 2) = 3" in text
    assert "(from urdf)" in Arm.from_urdf(PAPER).describe()


def generated_tree(spec: ArmSpec) -> ET.Element:
    return ET.fromstring(generate_urdf(spec))


def test_detected_from_missing_transmission_alone():
    root = generated_tree(ArmSpec.uniform(4, passive=[1, 3]))
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if limit is not None:
            limit.set("effort", "5")  # effort no longer says passive; only <transmission> does
    arm = Arm.from_urdf(ET.tostring(root, encoding="unicode"))
    assert arm.passive == (1, 3) and arm.passive_source == "urdf"


def test_detected_from_zero_effort_alone():
    root = generated_tree(ArmSpec.uniform(4, passive=[0, 2]))
    for t in root.findall("transmission"):
        root.remove(t)
    arm = Arm.from_urdf(ET.tostring(root, encoding="unicode"))
    assert arm.passive == (0, 2) and arm.passive_source == "urdf"


def fully_actuated_xml() -> str:
    root = generated_tree(ArmSpec.uniform(3, passive=[2]))
    for t in root.findall("transmission"):
        root.remove(t)
    for joint in root.findall("joint"):
        if joint.find("limit") is not None:
            joint.find("limit").set("effort", "5")
    return ET.tostring(root, encoding="unicode")


def test_no_passive_joint_detected_needs_argument():
    xml = fully_actuated_xml()
    with pytest.raises(PassiveJointError, match=r"marks no joint as passive.*\['joint1', 'joint2', 'joint3'\]"):
        Arm.from_urdf(xml)
    assert Arm.from_urdf(xml, passive=["joint2"]).passive == (1,)


@pytest.mark.parametrize(
    "passive, match",
    [
        (["elbow"], "unknown passive joint 'elbow'; valid names: joint1, joint2, joint3"),
        ([3], r"index 3 out of range; allowed 0\.\.2"),
        ([-1], r"index -1 out of range"),
        ([1, 1], "passive joint 1 is listed twice"),
        ([1, "joint2"], "'joint2' is listed twice"),
        ([0, 1, 2], "all joints .* would be passive"),
        ([], "names no joint"),
        ([True], "True must be a joint name or a 0-based index"),
        ([1.5], "1.5 must be a joint name"),
    ],
)
def test_bad_passive_argument(passive, match):
    with pytest.raises(PassiveJointError, match=match):
        Arm.from_urdf(PAPER, passive=passive)


def test_passive_error_is_value_error():
    assert issubclass(PassiveJointError, ValueError)


def test_tip_frame_default_and_unknown():
    assert Arm.from_urdf(PAPER, tip="link2").tip_frame == "link2"
    with pytest.raises(UnknownName, match="unknown tip frame 'hand'; valid: .*tip"):
        Arm.from_urdf(PAPER, tip="hand")


def test_gravity_override():
    arm = Arm.from_urdf("acrobot", gravity=1.62)
    np.testing.assert_array_equal(arm.model.gravity.linear, [0.0, 0.0, -1.62])
    with pytest.raises(URDFError, match="gravity = nan"):
        Arm.from_urdf("acrobot", gravity=float("nan"))


def test_from_spec_matches_spec():
    spec = ArmSpec(
        lengths=(0.4, 0.3, 0.2),
        masses=(1.0, 0.7, 0.4),
        coms=(0.2, 0.1, 0.05),
        passive=["joint2"],
        damping=(0.1, 0.2, 0.3),
        friction=(0.0, 0.05, 0.0),
    )
    arm = Arm.from_spec(spec)
    assert arm.spec is spec
    assert arm.passive == (1,) and arm.passive_source == "urdf"
    np.testing.assert_array_equal(arm.damping, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(arm.friction, [0.0, 0.05, 0.0])
    assert arm.planar
    np.testing.assert_allclose(arm.tip_position(np.zeros(3)), [0.9, 0.0], atol=1e-15)


# ---------------------------------------------------------------- example-robot-data
def test_double_pendulum_urdf_is_fully_passive_as_shipped():
    # independent fact, read with a second parser: both joints have effort="0"
    joints = revolute_joints(erd_urdf("double_pendulum"))
    assert [j.get("name") for j in joints] == ["joint1", "joint2"]
    assert [float(j.find("limit").get("effort")) for j in joints] == [0.0, 0.0]
    with pytest.raises(PassiveJointError, match='effort="0"'):
        Arm.from_example_robot_data("double_pendulum")


@pytest.mark.parametrize("passive, active", [("joint1", "joint2"), ("joint2", "joint1")])
def test_double_pendulum_as_acrobot_and_pendubot(passive, active):
    arm = Arm.from_example_robot_data("double_pendulum", passive=[passive])
    assert split(arm) == ([active], [passive])
    assert arm.passive_source == "argument"
    assert arm.n == 2 and arm.n_psc == 2
    assert arm.planar and arm.gravity_in_plane  # a pendulum swings in a vertical plane
    path = erd_urdf("double_pendulum")
    damping = [float(j.find("dynamics").get("damping")) for j in revolute_joints(path)]
    np.testing.assert_array_equal(arm.damping, damping)
    masses = {
        link.get("name"): float(link.find("inertial/mass").get("value"))
        for link in ET.parse(path).getroot().findall("link")
    }
    body1 = arm.model.inertias[1].mass
    assert body1 == pytest.approx(masses["link1"], rel=1e-12)
    assert arm.collision_model.ngeoms > 0  # the meshes were found through package://


def test_ur5_with_one_passive_joint():
    path = erd_urdf("ur5")
    names = [j.get("name") for j in revolute_joints(path)]
    assert len(names) == 6
    arm = Arm.from_example_robot_data("ur5", passive=["elbow_joint"])
    assert arm.joint_names == tuple(names)
    assert arm.passive == (names.index("elbow_joint"),)
    assert len(arm.active) == 5 and arm.n_psc == 6
    assert not arm.planar
    # (indices: chain order, 0-based; checked cheaply against the parsed chain, no second mesh load)
    from underactuated.robot.spec import resolve_joints

    assert resolve_joints([2], arm.joint_names) == arm.passive
    # UR5 has a <transmission> for every joint and effort > 0: nothing is passive by itself
    with pytest.raises(PassiveJointError, match="marks no joint as passive"):
        Arm.from_example_robot_data("ur5")
    model = pin.buildModelFromUrdf(str(path))
    q = pin.randomConfiguration(model)
    np.testing.assert_allclose(pin.crba(arm.model, arm.data, q), pin.crba(model, model.createData(), q))


def test_unknown_example_robot():
    with pytest.raises(UnknownName, match="unknown example-robot-data robot 'ur55'; valid: .*ur5"):
        Arm.from_example_robot_data("ur55")


def test_an_unfound_package_mesh_says_how_to_find_it(tmp_path):
    urdf = tmp_path / "meshed.urdf"
    text = generate_urdf(ArmSpec.uniform(2, passive=[1]))
    urdf.write_text(text.replace('<sphere radius="0.01"/>', '<mesh filename="package://nowhere/mesh.stl"/>', 1))
    with pytest.raises(URDFError, match="package://nowhere/mesh.stl") as info:
        Arm.from_urdf(urdf)
    message = str(info.value)
    assert "package_dirs=[...]" in message and "Arm.from_example_robot_data" in message
    assert '"example-robot-data:NAME"' in message
    with pytest.raises(URDFError, match="looked in package_dirs"):  # given folders: it says where it looked
        Arm.from_urdf(urdf, package_dirs=[tmp_path])


def test_robot_objects_have_a_one_line_repr():
    from underactuated import Obstacle, robots

    arms = [robots.load(name) for name in robots.names()]
    try:
        arms.append(Arm.from_example_robot_data("ur5", passive=["elbow_joint"]))
    except ImportError:  # example-robot-data is optional
        pass
    many = ArmSpec.uniform(40, passive=list(range(1, 40, 2)), length=0.1, name="a_long_arm_" + "x" * 60)
    arms.append(Arm.from_spec(many))
    objects = [
        *arms,
        *(robots.spec(name) for name in robots.names()),
        many,
        Obstacle("circle", (0.5, 0.5), radius=0.06),
        Obstacle("box", (0.1, 0.2, 0.3), size=(0.1, 0.2, 0.3), angle=0.5),
        Obstacle("capsule", (0.1, 0.2), radius=0.05, length=0.2, angle=1.0),
    ]
    for obj in objects:
        text = repr(obj)
        assert "\n" not in text and len(text) < 200, text
    assert (
        repr(robots.load("paper-3r")) == "Arm('paper_3r', n=3, passive=('joint3',), planar, gravity=9.81 m/s² along -z)"
    )
    assert repr(Obstacle("circle", (0.5, 0.5), radius=0.06)) == "Obstacle('circle', center=(0.5, 0.5), radius=0.06)"
    assert robots.spec("acrobot") == robots.spec("acrobot") and robots.spec("acrobot") != robots.spec("pendubot")
    page = robots.load("acrobot")._repr_html_()
    assert page.count("<tr>") == 3 and "passive" in page and "joint1" in page
