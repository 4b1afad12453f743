"""URDF generator and reader: round trip through yourdfpy, the passive-joint convention seen by a
second parser (xml.etree), Pinocchio's view of the generated arm, and malformed URDFs."""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from underactuated import Arm, ArmSpec, URDFError, generate_urdf
from underactuated.robot.urdf import parse_urdf

SPEC_KWARGS = dict(
    lengths=(0.5, 0.4, 0.3, 0.25),
    masses=(2.0, 1.5, 1.0, 0.5),
    coms=(0.2, 0.25, 0.1, 0.125),
    passive=("joint2", "joint4"),
    inertias=[0.05, (0.01, 0.001, 0.0, 0.02, 0.0, 0.03), None, 0.002],
    damping=(0.1, 0.0, 0.05, 0.0),
    friction=(0.0, 0.2, 0.0, 0.01),
    lower=(-1.0, -2.0, -3.0, -1.5),
    upper=(1.0, 2.0, 3.0, 1.5),
    effort=(7.0, 9.0, 3.0, 9.0),
    velocity=(4.0, 5.0, 6.0, 7.0),
    radius=(0.03, 0.02, 0.02, 0.01),
    name="test_arm",
)
SPEC = ArmSpec(**SPEC_KWARGS)
#: SPEC as a spatial chain: every kind of axis and direction (letters, negative, oblique).
#: (from the keywords, not dataclasses.replace(SPEC, ...): SPEC's inertias are resolved tensors
#: of links along x, which a replaced spec would keep as given)
SPATIAL = ArmSpec(
    **{
        **SPEC_KWARGS,
        "axes": ["z", "-y", (1.0, 1.0, 0.0), "x"],
        "directions": ["x", "z", (0.0, -3.0, 4.0), "-y"],
        "name": "spatial_arm",
    }
)
ACTIVE_NAMES = {"joint1", "joint3"}
PASSIVE_NAMES = {"joint2", "joint4"}


def floats(text: str) -> list[float]:
    return [float(x) for x in text.split()]


# ---------------------------------------------------------------- round trip through yourdfpy
@pytest.fixture(scope="module")
def urdf_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "arm.urdf"
    xml = generate_urdf(SPEC, path)
    assert path.read_text() == xml
    return path


def test_yourdfpy_round_trip(urdf_file):
    robot = yourdfpy.URDF.load(str(urdf_file), load_meshes=False, build_scene_graph=False).robot
    assert robot.name == "test_arm"
    assert [link.name for link in robot.links] == ["base_link", "link1", "link2", "link3", "link4", "tip"]
    joints = {j.name: j for j in robot.joints}
    assert list(joints) == ["joint1", "joint2", "joint3", "joint4", "tip_joint"]
    links = {link.name: link for link in robot.links}
    # expected values written out by hand from SPEC (not read back from the spec object)
    masses = [2.0, 1.5, 1.0, 0.5]
    coms = [0.2, 0.25, 0.1, 0.125]
    izz = [0.05, 0.03, 1.0 * 0.3**2 / 12, 0.002]
    lengths = [0.5, 0.4, 0.3, 0.25]
    for i in range(4):
        link = links[f"link{i + 1}"]
        assert link.inertial.mass == masses[i]
        np.testing.assert_array_equal(link.inertial.origin[:3, 3], [coms[i], 0.0, 0.0])
        assert link.inertial.inertia[2, 2] == pytest.approx(izz[i], rel=1e-15)
        np.testing.assert_array_equal(link.inertial.inertia, link.inertial.inertia.T)
        joint = joints[f"joint{i + 1}"]
        assert joint.type == "revolute"
        np.testing.assert_array_equal(joint.axis, [0.0, 0.0, 1.0])
        assert joint.parent == ("base_link" if i == 0 else f"link{i}")
        assert joint.child == f"link{i + 1}"
        # link i's length is the offset of the next joint (or of the tip) along x
        nxt = joints[f"joint{i + 2}"] if i < 3 else joints["tip_joint"]
        np.testing.assert_allclose(nxt.origin[:3, 3], [lengths[i], 0.0, 0.0], rtol=0, atol=0)
        np.testing.assert_allclose(nxt.origin[:3, :3], np.eye(3), atol=1e-15)
        assert (joint.limit.lower, joint.limit.upper) == (
            [-1.0, -2.0, -3.0, -1.5][i],
            [1.0, 2.0, 3.0, 1.5][i],
        )
        assert joint.limit.velocity == [4.0, 5.0, 6.0, 7.0][i]
        # (yourdfpy keeps <dynamics> attributes as text)
        assert float(joint.dynamics.damping) == [0.1, 0.0, 0.05, 0.0][i]
        assert float(joint.dynamics.friction) == [0.0, 0.2, 0.0, 0.01][i]
    full = links["link2"].inertial.inertia
    np.testing.assert_array_equal(full, [[0.01, 0.001, 0.0], [0.001, 0.02, 0.0], [0.0, 0.0, 0.03]])
    assert joints["tip_joint"].type == "fixed" and joints["tip_joint"].child == "tip"


def test_capsule_collision_per_link(urdf_file):
    robot = yourdfpy.URDF.load(str(urdf_file), load_meshes=False, build_scene_graph=False).robot
    for link, length, radius in zip(robot.links[1:5], SPEC.lengths, SPEC.radius, strict=True):
        cylinders = [c for c in link.collisions if c.geometry.cylinder is not None]
        spheres = [c for c in link.collisions if c.geometry.sphere is not None]
        assert len(cylinders) == 1 and len(spheres) == 2
        assert cylinders[0].geometry.cylinder.radius == radius
        assert cylinders[0].geometry.cylinder.length == length
        # the cylinder lies along x, centred on the link; the caps sit at both joints
        np.testing.assert_allclose(cylinders[0].origin[:3, 3], [length / 2, 0, 0], atol=1e-15)
        np.testing.assert_allclose(cylinders[0].origin[:3, :3] @ [0, 0, 1], [1, 0, 0], atol=1e-15)
        caps = sorted(s.origin[0, 3] for s in spheres)
        assert caps == [0.0, length]
        assert all(s.geometry.sphere.radius == radius for s in spheres)


def test_visual_colours_tell_passive_joints_apart(urdf_file):
    root = ET.parse(urdf_file).getroot()
    colours = {m.get("name"): m.find("color").get("rgba") for m in root.findall("material")}
    for link in root.findall("link")[1:5]:
        i = int(link.get("name")[4:])
        kinds = {v.find("material").get("name") for v in link.findall("visual")}
        expected = "passive" if f"joint{i}" in PASSIVE_NAMES else "active"
        assert expected in kinds and ({"active", "passive"} - {expected}).isdisjoint(kinds)
    assert colours["passive"] != colours["active"]


# ---------------------------------------------------------------- passive-joint convention, second parser
def test_passive_convention_seen_by_elementtree(urdf_file):
    root = ET.parse(urdf_file).getroot()
    revolute = {j.get("name"): j for j in root.findall("joint") if j.get("type") == "revolute"}
    assert set(revolute) == ACTIVE_NAMES | PASSIVE_NAMES
    transmitted: dict[str, int] = {}
    for t in root.findall("transmission"):
        assert t.find("type").text == "transmission_interface/SimpleTransmission"
        assert t.find("actuator") is not None
        for j in t.findall("joint"):
            transmitted[j.get("name")] = transmitted.get(j.get("name"), 0) + 1
            assert j.find("hardwareInterface").text.endswith("EffortJointInterface")
    assert transmitted == {name: 1 for name in ACTIVE_NAMES}
    for name, joint in revolute.items():
        effort = float(joint.find("limit").get("effort"))
        if name in PASSIVE_NAMES:
            assert effort == 0.0
        else:
            assert effort == {"joint1": 7.0, "joint3": 3.0}[name]


def test_our_reader_detects_the_convention(urdf_file):
    parsed = parse_urdf(urdf_file)
    assert [j.name for j in parsed.joints] == ["joint1", "joint2", "joint3", "joint4"]
    assert set(parsed.detected_passive) == PASSIVE_NAMES
    assert parsed.base_dir == urdf_file.parent.resolve()


# ---------------------------------------------------------------- Pinocchio's view
def planar_tip(lengths, q):
    angles = np.cumsum(q)
    return np.array([np.sum(lengths * np.cos(angles)), np.sum(lengths * np.sin(angles))])


@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_pinocchio_loads_generated_arm(plane):
    spec = ArmSpec.uniform(5, passive=[1], length=0.2, mass=0.4, plane=plane)
    model = pin.buildModelFromXML(generate_urdf(spec))
    data = model.createData()
    assert model.nq == model.nv == 5
    assert list(model.names[1:]) == [f"joint{i}" for i in range(1, 6)]
    assert model.existFrame("tip")
    tip = model.getFrameId("tip")
    pin.framesForwardKinematics(model, data, np.zeros(5))
    np.testing.assert_allclose(data.oMf[tip].translation, [1.0, 0.0, 0.0], atol=1e-14)  # 5 x 0.2 m
    rng = np.random.default_rng(1)
    lengths = np.full(5, 0.2)
    for q in rng.uniform(-np.pi, np.pi, (5, 5)):
        pin.framesForwardKinematics(model, data, q)
        x, y = planar_tip(lengths, q)
        # horizontal: the arm's plane is world xy; vertical: the plane's y axis is world z (up)
        expected = [x, y, 0.0] if plane == "horizontal" else [x, 0.0, y]
        np.testing.assert_allclose(data.oMf[tip].translation, expected, atol=1e-14)
    np.testing.assert_array_equal(model.effortLimit, [10.0, 0.0, 10.0, 10.0, 10.0])


def test_pinocchio_inertias_match_spec(urdf_file):
    model = pin.buildModelFromXML(urdf_file.read_text())
    for i in range(4):
        inertia = model.inertias[i + 1]
        assert inertia.mass == pytest.approx(SPEC.masses[i], rel=1e-15)
        np.testing.assert_allclose(inertia.lever, [SPEC.coms[i], 0, 0], atol=1e-15)
        # inertia about the COM, back from the one Pinocchio stores about the joint
        about_com = inertia.inertia
        ixx, ixy, ixz, iyy, iyz, izz = SPEC.inertias[i]
        np.testing.assert_allclose(about_com, [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], atol=1e-15)
    np.testing.assert_allclose(model.damping, SPEC.damping, atol=0)
    np.testing.assert_allclose(model.friction, SPEC.friction, atol=0)


def gravity_closed_form(m, lk, r, q, g0):
    """docs/errata.md, vertical plane: G1, G2, G3 for a 3-link arm, q = 0 horizontal, gravity along -y."""
    c1, c12, c123 = np.cos(q[0]), np.cos(q[0] + q[1]), np.cos(q.sum())
    g3 = g0 * m[2] * r[2] * c123
    g2 = g0 * (m[1] * r[1] + m[2] * lk[1]) * c12 + g3
    g1 = g0 * (m[0] * r[0] + (m[1] + m[2]) * lk[0]) * c1 + g2
    return np.array([g1, g2, g3])


def test_vertical_plane_gravity_torque_matches_closed_form():
    m, lk, r = np.array([1.2, 0.8, 0.5]), np.array([0.4, 0.35, 0.3]), np.array([0.15, 0.2, 0.1])
    spec = ArmSpec(lengths=lk, masses=m, coms=r, passive=[2], plane="vertical", gravity=9.81)
    arm = Arm.from_spec(spec)
    rng = np.random.default_rng(7)
    for q in rng.uniform(-np.pi, np.pi, (20, 3)):
        g = pin.computeGeneralizedGravity(arm.model, arm.data, q)
        np.testing.assert_allclose(g, gravity_closed_form(m, lk, r, q, 9.81), rtol=0, atol=1e-12)
    # at q = 0 (arm horizontal) the torque at joint 1 is the full static moment, by hand:
    # 9.81 * (1.2*0.15 + 1.3*0.4 + 0.8*0.2 + 0.5*0.35 + 0.5*0.1)
    g0 = pin.computeGeneralizedGravity(arm.model, arm.data, np.zeros(3))
    assert g0[0] == pytest.approx(9.81 * (0.18 + 0.52 + 0.16 + 0.175 + 0.05), rel=1e-14)
    assert arm.gravity_in_plane


def test_horizontal_plane_has_no_gravity_torque():
    arm = Arm.from_spec(ArmSpec.uniform(3, passive=[2], plane="horizontal"))
    assert np.linalg.norm(arm.model.gravity.linear) == pytest.approx(9.81)  # gravity exists ...
    rng = np.random.default_rng(3)
    for q in rng.uniform(-np.pi, np.pi, (20, 3)):
        g = pin.computeGeneralizedGravity(arm.model, arm.data, q)
        assert np.abs(g).max() < 1e-12  # ... but is normal to the plane of motion
    assert not arm.gravity_in_plane


# ---------------------------------------------------------------- malformed URDFs
GOOD = generate_urdf(ArmSpec.uniform(3, passive=[2]))
LIMIT = '<limit effort="1" velocity="1" lower="-1" upper="1"/>'


def extra(xml: str) -> str:
    return GOOD.replace("</robot>", xml + "</robot>")


MALFORMED = {
    "not-xml": ("<robot name='x'><link name='a'></robot>", "not well-formed XML"),
    "garbage": ("<<<>>>", "not well-formed XML"),
    "truncated": (GOOD[: len(GOOD) // 2], "not well-formed XML"),
    "empty-document": ("<", "not well-formed XML"),
    "binary": ("<\x00\x01\x02\xff", "not well-formed XML"),
    "not-a-robot": ("<html><body/></html>", "root element is <html>"),
    "no-joints": ("<robot name='r'><link name='a'/></robot>", "no revolute joint"),
    "only-fixed-joints": (
        "<robot name='r'><link name='a'/><link name='b'/>"
        "<joint name='f' type='fixed'><parent link='a'/><child link='b'/></joint></robot>",
        "no revolute joint",
    ),
    "prismatic": (
        GOOD.replace('name="joint2" type="revolute"', 'name="joint2" type="prismatic"'),
        r"joint2 \(prismatic\)",
    ),
    "continuous": (
        GOOD.replace('name="joint3" type="revolute"', 'name="joint3" type="continuous"'),
        r"joint3 \(continuous\)",
    ),
    "unknown-type": (GOOD.replace('name="joint2" type="revolute"', 'name="joint2" type="hinge"'), "'hinge'"),
    "branching": (
        extra(
            f"<link name='b'/><joint name='jb' type='revolute'><parent link='link1'/><child link='b'/>"
            f"<axis xyz='0 0 1'/>{LIMIT}</joint>"
        ),
        "not a serial chain: link 'link1' has several moving branches",
    ),
    "two-parents": (
        extra(f"<joint name='jx' type='revolute'><parent link='base_link'/><child link='link3'/>{LIMIT}</joint>"),
        "link 'link3' is the child of both",
    ),
    "loop": (
        extra("<joint name='jc' type='fixed'><parent link='tip'/><child link='tip'/></joint>"),
        "not a tree",
    ),
    "two-roots": (extra("<link name='island'/>"), r"one root link, found \['base_link', 'island'\]"),
    "unknown-link": (GOOD.replace('<parent link="link1"/>', '<parent link="ghost"/>'), "'ghost'"),
    "duplicate-link": (GOOD.replace('<link name="tip"/>', '<link name="link1"/>'), "'link1' is used twice"),
    "nan-mass": (GOOD.replace('<mass value="0.3"/>', '<mass value="nan"/>', 1), "'nan'> must be finite"),
    "inf-inertia": (GOOD.replace('izz="0.00225"', 'izz="inf"', 1), "izz='inf'"),
    "negative-mass": (GOOD.replace('<mass value="0.3"/>', '<mass value="-1"/>', 1), "'-1'> must be >= 0"),
    "text-mass": (
        GOOD.replace('<mass value="0.3"/>', '<mass value="heavy"/>', 1),
        "'heavy'> is not a number",
    ),
    "zero-axis": (GOOD.replace('<axis xyz="0.0 0.0 1.0"/>', '<axis xyz="0 0 0"/>', 1), "zero vector"),
    "no-limit": (GOOD.replace('<limit effort="10.0"', '<nolimit effort="10.0"', 1), "needs a <limit"),
    "missing-inertia": (GOOD.replace('ixx="1.5e-05" ', "", 1), "needs a 'ixx' attribute"),
    "nan-damping": (GOOD.replace('damping="0.0"', 'damping="nan"', 1), "damping='nan'"),
    "mimic": (
        GOOD.replace(
            '<axis xyz="0.0 0.0 1.0"/>\n    <limit effort="0.0"',
            '<axis xyz="0.0 0.0 1.0"/>\n    <mimic joint="joint1"/>\n    <limit effort="0.0"',
        ),
        "mimic",
    ),
}


@pytest.mark.parametrize("name", list(MALFORMED))
def test_malformed_urdf_raises_urdf_error(name):
    xml, match = MALFORMED[name]
    assert xml != GOOD  # the edit applied
    with pytest.raises(URDFError, match=match):
        parse_urdf(xml)
    with pytest.raises(URDFError, match=match):
        Arm.from_urdf(xml, passive=[0])


def test_malformed_file_raises_urdf_error(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(MALFORMED["truncated"][0])
    with pytest.raises(URDFError, match="not well-formed"):
        Arm.from_urdf(path)
    with pytest.raises(URDFError, match="not well-formed"):
        Arm.from_urdf(str(path))
    path.write_bytes(b"<robot name='\xff\xfe'/>")
    with pytest.raises(URDFError, match="not UTF-8"):
        parse_urdf(path)


def test_missing_file_path(tmp_path):
    missing = tmp_path / "nope" / "arm.urdf"
    with pytest.raises(URDFError, match=r"nope/arm\.urdf.*does not exist"):
        parse_urdf(missing)
    with pytest.raises(URDFError, match=r"nope/arm\.urdf.*does not exist"):
        Arm.from_urdf(missing)
    with pytest.raises(URDFError, match=r"nope/arm\.urdf.*neither a file"):
        Arm.from_urdf(str(missing))
    with pytest.raises(URDFError, match="does not exist"):
        parse_urdf(tmp_path)  # a folder is not a URDF file


def test_errors_are_value_errors():
    assert issubclass(URDFError, ValueError)


NASTY = {
    "truncated": MALFORMED["truncated"][0],
    "binary": MALFORMED["binary"][0],
    "loop": MALFORMED["loop"][0],
    "two-parents": MALFORMED["two-parents"][0],
    "deep-nesting": "<robot name='r'>" + "<a>" * 100_000 + "</a>" * 100_000 + "</robot>",
    "billion-laughs": (
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
        + "".join(f'<!ENTITY {c} "{("&" + p + ";") * 10}">' for p, c in zip("abcdef", "bcdefg", strict=True))
        + ']><robot name="&g;"><link name="a"/></robot>'
    ),
    "external-entity": '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
    '<robot name="&x;"><link name="a"/></robot>',
    "nul-path": "abc\x00def",
    "long-path": "x" * 5000,
    "bom": "\ufeff<robot name='r'><link name='a'/></robot>",
    "nan-everywhere": GOOD.replace("0.3", "nan").replace("0.15", "inf"),
    "missing-geometry": GOOD.replace('<sphere radius="0.01"/>', "", 1),
    "bad-box": GOOD.replace('<sphere radius="0.01"/>', '<box size="1 2"/>', 1),
    "mesh-without-file": GOOD.replace('<sphere radius="0.01"/>', "<mesh/>", 1),
}


def test_missing_mesh_file_is_an_urdf_error():
    xml = GOOD.replace('<sphere radius="0.01"/>', '<mesh filename="package://none/x.stl"/>', 1)
    assert parse_urdf(xml).joints  # the XML itself is fine; the mesh is looked for by Pinocchio
    with pytest.raises(URDFError, match="none/x.stl"):
        Arm.from_urdf(xml)


def test_nasty_urdfs_never_crash_the_interpreter(tmp_path):
    assert GOOD not in NASTY.values()
    cases = tmp_path / "cases.json"
    cases.write_text(json.dumps(NASTY))
    script = textwrap.dedent(
        """
        import json, sys
        from underactuated import Arm, URDFError
        from underactuated.robot.urdf import parse_urdf
        for name, xml in json.load(open(sys.argv[1])).items():
            for load in (parse_urdf, lambda x: Arm.from_urdf(x, passive=[0])):
                try:
                    load(xml)
                except URDFError as exc:
                    print("ok", name, str(exc).splitlines()[0][:100])
                except BaseException as exc:
                    print("WRONG", name, type(exc).__name__, exc)
                else:
                    print("WRONG", name, "loaded")
        print("done")
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", script, str(cases)], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert proc.returncode == 0, (proc.returncode, proc.stdout, proc.stderr[-2000:])
    lines = proc.stdout.splitlines()
    assert lines[-1] == "done"
    assert [line for line in lines if not line.startswith("ok")] == ["done"]
    assert sorted({line.split()[1] for line in lines[:-1]}) == sorted(NASTY)
    assert len(lines) == 2 * len(NASTY) + 1
    assert "passwd" not in proc.stdout and "root:" not in proc.stdout


@pytest.mark.parametrize("spatial", [False, True])
def test_generated_urdf_loads_without_warnings_or_stderr(tmp_path, spatial):
    """A good URDF must not make Pinocchio's parser complain (it drops what it cannot read)."""
    path = tmp_path / "arm.urdf"
    generate_urdf(SPATIAL if spatial else SPEC, path)
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            f"from underactuated import Arm; a = Arm.from_urdf({str(path)!r}); "
            "print(a.collision_model.ngeoms, a.visual_model.ngeoms)",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    # 3 collision shapes (capsule = cylinder + 2 spheres) and 2 visuals per link, nothing dropped
    assert proc.stdout.split() == [str(3 * SPEC.n), str(2 * SPEC.n)]


def test_nan_value_in_generated_file_is_caught_on_load():
    xml = GOOD.replace('<origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>', '<origin xyz="nan 0 0"/>', 1)
    assert xml != GOOD
    with pytest.raises(URDFError, match="must be finite"):
        Arm.from_urdf(xml)


def test_rejects_non_positive_definite_via_spec_not_urdf():
    # the generator never writes a URDF from an invalid spec: errors come before any work
    with pytest.raises(ValueError, match="not positive definite"):
        generate_urdf(ArmSpec.uniform(3, passive=[2], inertias=[-1.0, None, None]))


def test_pi_values_survive_the_text_round_trip():
    xml = generate_urdf(ArmSpec.uniform(2, passive=[1], plane="vertical"))
    root = ET.fromstring(xml)
    joint = root.find("joint")
    assert floats(joint.find("origin").get("rpy")) == [math.pi / 2, 0.0, 0.0]
    assert float(joint.find("limit").get("lower")) == -math.pi


def test_zero_axis_on_a_fixed_joint_is_fine():
    xml = GOOD.replace(
        '<joint name="tip_joint" type="fixed">', '<joint name="tip_joint" type="fixed"><axis xyz="0 0 0"/>'
    )
    assert xml != GOOD
    assert Arm.from_urdf(xml).passive == (2,)


def test_xml_checks_agree_with_pinocchio_on_example_robot_data():
    """Real-world URDFs: our checks reject a file exactly when Pinocchio's own reader does."""
    from example_robot_data.robots_loader import ROBOTS
    from lxml import etree

    from underactuated.robot.urdf import _check_xml

    folder = Path(ROBOTS["ur5"]().model_path)
    files = sorted(folder.rglob("*.urdf"))
    assert len(files) > 20
    disagree = []
    for path in files:
        try:
            _check_xml(etree.fromstring(path.read_bytes()))
            ours = True
        except URDFError:
            ours = False
        try:
            pin.buildModelFromUrdf(str(path))
            theirs = True
        except Exception:  # Pinocchio raises a plain ValueError / RuntimeError
            theirs = False
        if ours != theirs:
            disagree.append((path.name, ours, theirs))
    assert disagree == []


@pytest.mark.parametrize("mass", ["1e-300", "1e9"])
def test_a_urdf_mass_outside_the_physical_bounds_is_refused(mass):
    from underactuated import robots

    xml = robots.path("paper-3r").read_text().replace('<mass value="0.3"/>', f'<mass value="{mass}"/>', 1)
    with pytest.raises(URDFError, match="kg is outside 1e-12..1e\\+06 kg"):
        Arm.from_urdf(xml)


# ---------------------------------------------------------------- spatial arms (axes, directions)
#: sha256 of GOOD's text, recorded by running the generator as it was before axes and directions
#: existed: with the defaults, the URDF must stay byte for byte what it was.
GOOD_SHA256 = "ed347ae3ff969df0a5a8afd9e2b205904f1ffc716f123a8ee6991f4b5727f619"


def test_default_axes_and_directions_leave_the_urdf_unchanged():
    assert hashlib.sha256(GOOD.encode()).hexdigest() == GOOD_SHA256
    explicit = ArmSpec.uniform(3, passive=[2], axes="z", directions=[(1, 0, 0)] * 3)
    assert generate_urdf(explicit) == GOOD
    for plane in ("horizontal", "vertical"):  # SPEC's values, both planes, explicit defaults
        plain = dataclasses.replace(SPEC, plane=plane)
        assert generate_urdf(dataclasses.replace(plain, axes=(0, 0, 1), directions="x")) == generate_urdf(plain)
    assert "axis" in GOOD and "-0.0 0.0 1.0" not in GOOD


def test_spatial_joints_links_and_inertias_follow_axes_and_directions():
    xml = io.BytesIO(generate_urdf(SPATIAL).encode())
    robot = yourdfpy.URDF.load(xml, load_meshes=False, build_scene_graph=False).robot
    joints = {j.name: j for j in robot.joints}
    links = {link.name: link for link in robot.links}
    # written out by hand from SPATIAL's axes and directions
    axes = [(0, 0, 1), (0, -1, 0), (0.5**0.5, 0.5**0.5, 0), (1, 0, 0)]
    directions = [(1, 0, 0), (0, 0, 1), (0, -0.6, 0.8), (0, -1, 0)]
    lengths, coms = [0.5, 0.4, 0.3, 0.25], [0.2, 0.25, 0.1, 0.125]
    for i in range(4):
        np.testing.assert_allclose(joints[f"joint{i + 1}"].axis, axes[i], rtol=0, atol=1e-15)
        nxt = joints[f"joint{i + 2}"] if i < 3 else joints["tip_joint"]
        np.testing.assert_allclose(nxt.origin[:3, 3], np.multiply(lengths[i], directions[i]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(nxt.origin[:3, :3], np.eye(3), atol=1e-15)
        link = links[f"link{i + 1}"]
        np.testing.assert_allclose(link.inertial.origin[:3, 3], np.multiply(coms[i], directions[i]), atol=1e-15)
        body, marker = link.visuals
        np.testing.assert_allclose(body.origin[:3, 2], directions[i], atol=1e-15)  # cylinder along the link
        np.testing.assert_allclose(body.origin[:3, 3], np.multiply(lengths[i] / 2, directions[i]), atol=1e-15)
        np.testing.assert_allclose(marker.origin[:3, 2], axes[i], atol=1e-15)  # joint marker along the axis
        cylinder, cap0, cap1 = link.collisions
        np.testing.assert_allclose(cylinder.origin[:3, 2], directions[i], atol=1e-15)
        np.testing.assert_allclose(cap0.origin[:3, 3], 0.0, atol=0)
        np.testing.assert_allclose(cap1.origin[:3, 3], np.multiply(lengths[i], directions[i]), atol=1e-15)
    # link 2 is a rod along z: m r²/2 about z, given izz (0.03 for the full tensor: unchanged) elsewhere
    np.testing.assert_array_equal(
        links["link2"].inertial.inertia, [[0.01, 0.001, 0.0], [0.001, 0.02, 0.0], [0.0, 0.0, 0.03]]
    )
    rod4 = links["link4"].inertial.inertia  # izz = 0.002 given, along -y: axial about y
    np.testing.assert_allclose(rod4, np.diag([0.002, 0.5 * 0.01**2 / 2, 0.002]), rtol=0, atol=1e-18)


def test_spatial_capsules_are_recognised_along_the_links():
    from underactuated.robot.collision import Scene

    arm = Arm.from_spec(SPATIAL)
    scene = Scene.build(arm, [])
    for i, capsule in enumerate(scene.capsules):
        assert capsule is not None, f"link {i + 1} is not one capsule"
        radius, start, end = capsule
        assert radius == SPATIAL.radius[i]
        ends = sorted([start, end], key=np.linalg.norm)
        np.testing.assert_allclose(ends[0], 0.0, atol=1e-15)
        np.testing.assert_allclose(ends[1], np.multiply(SPATIAL.lengths[i], SPATIAL.directions[i]), atol=1e-15)


def test_pinocchio_sees_the_spatial_inertias_and_axes():
    model = pin.buildModelFromXML(generate_urdf(SPATIAL))
    for i in range(4):
        inertia = model.inertias[i + 1]
        assert inertia.mass == pytest.approx(SPATIAL.masses[i], rel=1e-15)
        np.testing.assert_allclose(inertia.lever, np.multiply(SPATIAL.coms[i], SPATIAL.directions[i]), atol=1e-15)
        ixx, ixy, ixz, iyy, iyz, izz = SPATIAL.inertias[i]
        np.testing.assert_allclose(inertia.inertia, [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], atol=1e-15)
    from underactuated.robot.model import joint_axis

    for j, axis in enumerate(SPATIAL.axes, start=1):
        np.testing.assert_allclose(joint_axis(model, j), axis, atol=1e-15)


@pytest.mark.parametrize("plane, normal", [("horizontal", (0, 1, 0)), ("vertical", (0, 0, 1))])
def test_parallel_axes_not_along_z_are_detected_planar(plane, normal):
    """All axes y (some −y): a planar arm, its plane normal the base's y axis (world y, or z
    for the turned base); mixed axes: spatial."""
    planar = Arm.from_spec(ArmSpec.uniform(4, passive=[1], axes=["y", "-y", "y", "y"], plane=plane))
    assert planar.planar
    np.testing.assert_allclose(np.abs(planar.plane_frame.rotation[:, 2]), normal, atol=1e-15)
    assert planar.gravity_in_plane == (plane == "horizontal")  # the arm swings in the world xz plane
    assert planar.tip_position(np.zeros(4)).shape == (2,)
    for axes in (["z", "y", "y", "y"], ["y", "y", "y", (0.0, 1.0, 1e-6)]):
        spatial = Arm.from_spec(ArmSpec.uniform(4, passive=[1], axes=axes, plane=plane))
        assert not spatial.planar and spatial.tip_position(np.zeros(4)).shape == (3,)
    # links along the axes (axial offsets) keep it planar
    assert Arm.from_spec(ArmSpec.uniform(3, passive=[1], axes="x", directions=["y", "x", "y"])).planar
