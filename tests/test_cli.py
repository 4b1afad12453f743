"""Command line: ``underactuated generate`` and ``info``, ``python -m underactuated``, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from underactuated import ArmSpec
from underactuated.cli import main

REPO = Path(__file__).resolve().parents[1]


def joints(path: Path) -> dict[str, ET.Element]:
    return {j.get("name"): j for j in ET.parse(path).getroot().findall("joint") if j.get("type") == "revolute"}


def links(path: Path) -> dict[str, ET.Element]:
    return {link.get("name"): link for link in ET.parse(path).getroot().findall("link")}


def generate(tmp_path: Path, capsys, *args: str) -> Path:
    out = tmp_path / "arm.urdf"
    assert main(["generate", *args, "-o", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    assert f"wrote {out}" in captured.out
    return out


# ---------------------------------------------------------------- generate
def test_generate_the_issue_example(tmp_path, capsys):
    out = generate(
        tmp_path,
        capsys,
        "--links",
        "3",
        "--passive",
        "joint3",
        "--length",
        "0.3",
        "--mass",
        "0.3",
        "--com",
        "0.15",
    )
    j = joints(out)
    assert list(j) == ["joint1", "joint2", "joint3"]
    assert [float(x.find("limit").get("effort")) for x in j.values()] == [10.0, 10.0, 0.0]
    transmitted = {t.find("joint").get("name") for t in ET.parse(out).getroot().findall("transmission")}
    assert transmitted == {"joint1", "joint2"}
    for name, link in links(out).items():
        if name.startswith("link"):
            assert float(link.find("inertial/mass").get("value")) == 0.3
            assert link.find("inertial/origin").get("xyz").split()[0] == "0.15"
            assert float(link.find("inertial/inertia").get("izz")) == pytest.approx(0.00225, rel=1e-15)
    # the same file as the shipped paper arm, except the robot name
    shipped = (REPO / "robots" / "paper-3r.urdf").read_text()
    assert out.read_text() == shipped.replace('<robot name="paper_3r">', '<robot name="arm">')


def test_generate_comma_lists(tmp_path, capsys):
    out = generate(
        tmp_path,
        capsys,
        "--links",
        "4",
        "--passive",
        "1,joint4",
        "--length",
        "0.4,0.3,0.2,0.1",
        "--mass",
        "1,2,3,4",
        "--com",
        "0.1,0.1,0.05,0.05",
        "--damping",
        "0.1,0,0.2,0",
        "--friction",
        "0,0.3,0,0.4",
        "--radius",
        "0.02,0.02,0.01,0.01",
        "--inertia",
        "0.01",
    )
    j = joints(out)
    assert [float(x.find("limit").get("effort")) == 0 for x in j.values()] == [False, True, False, True]
    assert [float(x.find("dynamics").get("damping")) for x in j.values()] == [0.1, 0.0, 0.2, 0.0]
    assert [float(x.find("dynamics").get("friction")) for x in j.values()] == [0.0, 0.3, 0.0, 0.4]
    lk = links(out)
    assert [float(lk[f"link{i}"].find("inertial/mass").get("value")) for i in range(1, 5)] == [1, 2, 3, 4]
    assert [float(lk[f"link{i}"].find("inertial/inertia").get("izz")) for i in range(1, 5)] == [0.01] * 4
    radii = [float(lk[f"link{i}"].find("collision/geometry/cylinder").get("radius")) for i in range(1, 5)]
    assert radii == [0.02, 0.02, 0.01, 0.01]
    lengths = [float(lk[f"link{i}"].find("collision/geometry/cylinder").get("length")) for i in range(1, 5)]
    assert lengths == [0.4, 0.3, 0.2, 0.1]


def test_generate_default_com_is_mid_link(tmp_path, capsys):
    out = generate(tmp_path, capsys, "--links", "2", "--passive", "0", "--length", "0.5,0.2")
    lk = links(out)
    assert [lk[f"link{i}"].find("inertial/origin").get("xyz").split()[0] for i in (1, 2)] == ["0.25", "0.1"]


@pytest.mark.parametrize("plane, rpy", [("horizontal", "0.0 0.0 0.0"), ("vertical", "1.5707963267948966 0.0 0.0")])
def test_generate_plane(tmp_path, capsys, plane, rpy):
    out = generate(tmp_path, capsys, "--links", "2", "--passive", "joint1", "--plane", plane)
    assert joints(out)["joint1"].find("origin").get("rpy") == rpy
    main(["info", str(out)])
    text = capsys.readouterr().out
    assert ("gravity in the plane" in text) == (plane == "vertical")


def test_generate_to_stdout_and_spec_out(tmp_path, capsys):
    spec_file = tmp_path / "arm.json"
    assert main(["generate", "--links", "3", "--passive", "joint2", "--spec-out", str(spec_file)]) == 0
    xml = capsys.readouterr().out
    assert xml.startswith("<?xml") and "</robot>" in xml
    spec = ArmSpec.load(spec_file)
    assert spec.passive == (1,) and spec.lengths == (0.3, 0.3, 0.3)
    assert json.loads(spec_file.read_text())["passive"] == [1]


@pytest.mark.parametrize(
    "axes, directions",
    [("z,y,y,x", "x,z,-y,x"), ("0,0,1;0,1,0;0,1,0;1,0,0", "1,0,0;0,0,1;0,-1,0;x"), ("z;y;y;x", "x,z,-y,x")],
)
def test_generate_a_spatial_arm_round_trip(tmp_path, capsys, axes, directions):
    spec_file = tmp_path / "arm.json"
    out = generate(
        tmp_path,
        capsys,
        "--links",
        "4",
        "--passive",
        "joint3",
        f"--axes={axes}",
        f"--directions={directions}",
        "--spec-out",
        str(spec_file),
    )
    j = joints(out)
    assert [[float(x) for x in j[f"joint{i}"].find("axis").get("xyz").split()] for i in range(1, 5)] == [
        [0, 0, 1],
        [0, 1, 0],
        [0, 1, 0],
        [1, 0, 0],
    ]
    assert j["joint4"].find("origin").get("xyz") == "0.0 -0.3 0.0"  # link 3 along -y
    spec = ArmSpec.load(spec_file)
    assert spec.axes == ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0))
    assert spec.directions[2] == (0.0, -1.0, 0.0)
    from underactuated import generate_urdf

    assert generate_urdf(spec) == out.read_text()  # the spec file regenerates the URDF
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "n = 4 joints, m = 3 active" in text and "plane: spatial" in text
    assert "passive: ['joint3']  (from urdf)" in text


def test_generate_all_axes_y_is_planar(tmp_path, capsys):
    out = generate(tmp_path, capsys, "--links", "3", "--passive", "2", "--axes", "y")
    assert main(["info", str(out)]) == 0
    assert "plane: planar, gravity in the plane" in capsys.readouterr().out  # the arm swings in world xz


@pytest.mark.parametrize(
    "argv, shown",
    [
        (["--axes", "z,w,y"], "axes[1] = 'w': a joint axis must be one of x, y, z, -x, -y, -z or a non-zero"),
        (["--axes", "0,0,0"], "axes = [0.0, 0.0, 0.0] is the zero vector"),
        (["--axes", "z,y"], "axes must be one value or 3 values (one per joint), got 2"),
        (["--directions", "nan,0,1"], "directions = [nan, 0.0, 1.0]: a link direction must be"),
        (["--directions", "1,0;x;x"], "directions[0] = [1.0, 0.0]"),
        (["--directions", "x,up,x"], "directions[1] = 'up'"),
    ],
)
def test_bad_axes_and_directions_exit_2_with_one_line(argv, shown, capsys):
    assert main(["generate", "--links", "3", "--passive", "2", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("underactuated generate: error: ") and shown in captured.err
    assert captured.err.count("\n") == 1


@pytest.mark.parametrize("value", ["0,0,a;z;z", "z,0,1"])
def test_unparsable_axes_exit_2_with_one_line(value, capsys):
    with pytest.raises(SystemExit) as info:
        main(["generate", "--links", "3", "--passive", "2", f"--axes={value}"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "argument --axes:" in err and "is not a comma list of numbers" in err and err.count("\n") == 1


# ---------------------------------------------------------------- info
def test_info_of_a_file(tmp_path, capsys):
    out = generate(tmp_path, capsys, "--links", "4", "--passive", "joint2,joint4", "--mass", "0.5,0.4,0.3,0.2")
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    for i, (mass, kind) in enumerate(zip([0.5, 0.4, 0.3, 0.2], ["active", "passive"] * 2, strict=True)):
        line = next(x for x in text.splitlines() if x.strip().startswith(f"[{i}] joint{i + 1} "))
        assert kind in line and f"link mass {mass:g} kg" in line
    assert "active:  ['joint1', 'joint3']" in text
    assert "passive: ['joint2', 'joint4']  (from urdf)" in text
    assert "C(4, 2) = 6" in text
    assert "total mass: 1.4 kg" in text


@pytest.mark.parametrize("name, n, m, count", [("paper-3r", 3, 2, 3), ("5r", 5, 4, 5), ("acrobot", 2, 1, 2)])
def test_info_of_a_shipped_name(capsys, name, n, m, count):
    assert main(["info", name]) == 0
    text = capsys.readouterr().out
    assert f"n = {n} joints, m = {m} active" in text
    assert f"C({n}, {m}) = {count}" in text


def test_info_with_passive_override(capsys):
    assert main(["info", "paper-3r", "--passive", "0,1"]) == 0
    text = capsys.readouterr().out
    assert "passive: ['joint1', 'joint2']  (from argument)" in text
    assert "C(3, 1) = 3" in text


# ---------------------------------------------------------------- bad input: exit 2, message on stderr
@pytest.mark.parametrize(
    "argv, shown",
    [
        (["generate", "--links", "1", "--passive", "0"], "--links 1"),
        (["generate", "--links", "3", "--passive", "joint9"], "'joint9'"),
        (["generate", "--links", "3", "--passive", "3"], "index 3"),
        (["generate", "--links", "3", "--passive", "0,1,2"], "all 3 joints are passive"),
        (["generate", "--links", "3", "--passive", "joint1,joint1"], "'joint1' is listed twice"),
        (
            ["generate", "--links", "3", "--passive", "2", "--length", "0.3,0.2"],
            "--length takes one value or 3",
        ),
        (["generate", "--links", "3", "--passive", "2", "--mass", "0.3,-1,0.3"], "masses[1] = -1.0"),
        (["generate", "--links", "3", "--passive", "2", "--length", "0"], "lengths[0] = 0.0"),
        (["generate", "--links", "3", "--passive", "2", "--com", "0.5"], "coms[0] = 0.5"),
        (["generate", "--links", "3", "--passive", "2", "--inertia", "-0.1"], "not positive definite"),
        (["generate", "--links", "3", "--passive", "2", "--length", "nan"], "nan"),
        (["generate", "--links", "3", "--passive", "2", "--gravity", "inf"], "gravity = inf"),
        (["generate", "--links", "3", "--passive", "2", "--damping", "-1"], "damping[0] = -1.0"),
        (["info", "no-such-robot"], "'no-such-robot'"),
        (["info", "paper-3r", "--passive", "joint7"], "'joint7'"),
        (["info", "paper-3r", "--passive", "0,1,2"], "would be passive"),
    ],
)
def test_bad_input_exits_2_naming_the_value(argv, shown, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert f"underactuated {argv[0]}: error:" in captured.err
    assert shown in captured.err


@pytest.mark.parametrize(
    "argv, shown",
    [
        (["generate", "--links", "3", "--passive", "2", "--length", "abc"], "'abc'"),
        (["generate", "--links", "three", "--passive", "2"], "'three'"),
        (["generate", "--links", "3", "--passive", "2", "--plane", "sideways"], "'sideways'"),
        (["generate", "--links", "3"], "--passive"),
        (["frobnicate"], "'frobnicate'"),
        ([], "COMMAND"),
    ],
)
def test_unparsable_arguments_exit_2(argv, shown, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert shown in capsys.readouterr().err


def test_malformed_urdf_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "not well-formed XML" in err and "Traceback" not in err


def test_unwritable_output_exits_2(tmp_path, capsys):
    target = tmp_path / "missing-folder" / "arm.urdf"
    assert main(["generate", "--links", "2", "--passive", "0", "-o", str(target)]) == 2
    assert "missing-folder" in capsys.readouterr().err


# ---------------------------------------------------------------- python -m underactuated
def test_python_dash_m_info_paper_arm(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "underactuated", "info", "paper-3r"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "passive: ['joint3']" in proc.stdout
    assert "C(3, 2) = 3" in proc.stdout
    assert "link mass 0.3 kg" in proc.stdout


def test_python_dash_m_bad_input_exit_code(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "underactuated", "info", "nope-robot"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "'nope-robot'" in proc.stderr and proc.stdout == ""


def test_version_and_defaults_in_help(capsys):
    import underactuated

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"underactuated {underactuated.__version__}"
    with pytest.raises(SystemExit):
        main(["generate", "-h"])
    out = capsys.readouterr().out
    assert "(default: 0.3)" in out and "(default: horizontal)" in out and "(default: 9.81)" in out


def test_scenarios_show_prints_a_template_that_loads_as_the_builtin(tmp_path, capsys):
    from underactuated import load_scenario

    assert main(["scenarios", "--show", "paper-4.1-obstacle"]) == 0
    f = tmp_path / "paper-4.1-obstacle.toml"
    f.write_text(capsys.readouterr().out)
    assert load_scenario(f).config == load_scenario("paper-4.1-obstacle").config
    assert main(["scenarios", "--show", "nope"]) == 2
    assert "unknown scenario 'nope'; valid: acrobot-swingup, paper-4.1-free" in capsys.readouterr().err
