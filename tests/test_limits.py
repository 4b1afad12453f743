"""Size and scale limits: arms, URDFs, PSC families, obstacles and animations beyond them are
refused with an error naming the bound, in bounded memory, before any long work."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap

import numpy as np
import pinocchio as pin
import pytest

from underactuated import robots
from underactuated.cli import main
from underactuated.exceptions import ScenarioError, SimulationError, SpecError, URDFError
from underactuated.robot.collision import OBSTACLE_MAX, Obstacle
from underactuated.robot.model import Arm, joint_axis
from underactuated.robot.spec import INERTIA_MAX, MAX_LINKS, ArmSpec
from underactuated.robot.urdf import MAX_URDF_BYTES, MAX_URDF_ELEMENTS, MAX_URDF_JOINTS
from underactuated.sim.controllers import MAX_PSCS, partly_stable_controllers

#: Peak resident memory a Python process with the toolkit imported may reach while loading
#: (or refusing) an arm, bytes: imports take about 250 MB; one Pinocchio data of 100 joints ~70 MB.
BOUNDED = 800 * 2**20


def _chain_xml(n: int) -> str:
    """A serial chain of ``n`` revolute z joints (joint 2 passive), written by hand (not by the
    generator, which refuses more than MAX_LINKS links)."""
    parts = ['<robot name="chain"><link name="l0"/>']
    inertia = '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>'
    for i in range(1, n + 1):
        parts.append(f'<link name="l{i}"><inertial><mass value="0.1"/>{inertia}</inertial></link>')
        parts.append(
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>'
            f'<limit effort="{0 if i == 2 else 1}" velocity="1" lower="-3" upper="3"/></joint>'
        )
    return "".join(parts) + "</robot>"


def _peak_rss(code: str) -> tuple[int, str]:
    """Run ``code`` in a fresh interpreter; return its peak resident memory (bytes) and stdout."""
    # VmHWM, the peak of this process's own memory: ru_maxrss survives exec, so on Linux it would
    # report the pytest parent's size when the child was forked from it (seen: 828 MB)
    script = textwrap.dedent(code) + textwrap.dedent("""
        import pathlib, resource
        status = pathlib.Path("/proc/self/status")
        hwm = [l for l in status.read_text().splitlines() if l.startswith("VmHWM:")] if status.exists() else []
        print("RSS", hwm[0].split()[1] if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rss = int(done.stdout.rsplit("RSS", 1)[1])
    return rss * 1024, done.stdout  # kB -> bytes


# ------------------------------------------------------------------------------ link count
def test_an_arm_of_max_links_loads_in_bounded_memory():
    rss, out = _peak_rss(f"""
        from underactuated.robot.model import Arm
        from underactuated.robot.spec import ArmSpec
        arm = Arm.from_spec(ArmSpec(lengths=[0.05] * {MAX_LINKS}, masses=0.1, coms=0.025, passive=[1]))
        print("n", arm.n, arm.planar)
    """)
    assert f"n {MAX_LINKS} True" in out
    assert rss < BOUNDED, f"{rss / 2**20:.0f} MB"


@pytest.mark.parametrize("n", [1000, 5000])
def test_an_arm_beyond_max_links_is_refused_in_bounded_memory(n, tmp_path):
    path = tmp_path / "chain.urdf"
    path.write_text(_chain_xml(n))
    rss, out = _peak_rss(f"""
        from underactuated.exceptions import URDFError
        from underactuated.robot.model import Arm
        try:
            Arm.from_urdf({str(path)!r})
        except URDFError as exc:
            print("refused:", exc)
    """)
    bound = f"at most {MAX_LINKS}" if n <= MAX_URDF_JOINTS else f"at most {MAX_URDF_JOINTS}"
    assert f"refused: URDF has {n}" in out and bound in out, out
    assert rss < BOUNDED, f"{rss / 2**20:.0f} MB"


def test_the_spec_refuses_more_than_max_links():
    with pytest.raises(SpecError, match=rf"n = {MAX_LINKS + 1} links: at most {MAX_LINKS}"):
        ArmSpec(lengths=[0.1] * (MAX_LINKS + 1), masses=1.0, coms=0.05, passive=[0])


def test_a_model_beyond_max_links_is_refused_before_its_data_is_made():
    model = pin.Model()
    parent = 0
    for i in range(MAX_LINKS + 1):
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3.Identity(), f"j{i}")
    with pytest.raises(URDFError, match=rf"{MAX_LINKS + 1} joints; at most {MAX_LINKS}"):
        Arm(
            name="big",
            model=model,
            collision_model=pin.GeometryModel(),
            visual_model=pin.GeometryModel(),
            passive=(0,),
            joint_names=tuple(model.names[1:]),
            damping=np.zeros(model.nv),
            friction=np.zeros(model.nv),
            tip_frame="universe",
            urdf="",
        )


@pytest.mark.parametrize("name", ["paper-3r", "acrobot", "double_pendulum"])
def test_the_plane_frame_agrees_with_pinocchio_kinematics(name):
    """The plane frame, composed from joint placements without a pin.Data, is the frame that
    Pinocchio's own forward kinematics at q = 0 gives: z along every joint axis, origin at joint 1."""
    arm = robots.load(name) if name in robots.names() else Arm.from_example_robot_data("double_pendulum", passive=[1])
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, pin.neutral(arm.model))
    R = arm.plane_frame.rotation
    for j in range(1, arm.model.njoints):
        axis = data.oMi[j].rotation @ joint_axis(arm.model, j)
        assert abs(abs(axis @ R[:, 2]) - 1.0) < 1e-12
    np.testing.assert_allclose(arm.plane_frame.translation, data.oMi[1].translation, atol=1e-15)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)


def test_the_plane_frame_of_a_tilted_chain_with_axial_offsets():
    """A chain whose base is rotated about x and whose joints sit at offsets along their axes:
    every joint's origin projects into the plane at the distance Pinocchio's kinematics gives."""
    xml = _chain_xml(4).replace('<origin xyz="0.1 0 0"/>', '<origin xyz="0.1 0 0.02"/>', 2)
    head = '<joint name="j1" type="revolute"><parent link="l0"/><child link="l1"/>'
    xml = xml.replace(head + '<origin xyz="0.1 0 0.02"/>', head + '<origin xyz="0.3 -0.2 0.5" rpy="0.7 0 0.4"/>')
    arm = Arm.from_urdf(xml)
    data = arm.model.createData()
    q = np.array([0.3, -0.4, 0.5, 0.2])
    pin.forwardKinematics(arm.model, data, q)
    origins = np.array([data.oMi[j].translation for j in range(1, 5)])
    plane = arm.plane_coordinates(origins)
    np.testing.assert_allclose(np.linalg.norm(plane[1:, :2] - plane[:-1, :2], axis=1), 0.1, atol=1e-12)
    np.testing.assert_allclose(plane[0, :2], 0.0, atol=1e-12)


# ------------------------------------------------------------------------------ URDF size
def test_a_urdf_with_too_many_elements_is_refused_before_the_parsers():
    xml = '<robot name="r">' + "<link name='l0'/>" + "<x/>" * MAX_URDF_ELEMENTS + "</robot>"
    with pytest.raises(URDFError, match=rf"XML elements; at most {MAX_URDF_ELEMENTS}"):
        Arm.from_urdf(xml)


def test_a_urdf_file_too_large_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "huge.urdf"
    with open(path, "wb") as f:
        f.write(b'<robot name="r">')
        f.truncate(MAX_URDF_BYTES + 1)
    with pytest.raises(URDFError, match=rf"{MAX_URDF_BYTES + 1} bytes; at most {MAX_URDF_BYTES}"):
        Arm.from_urdf(path)


@pytest.mark.parametrize(
    "old, new, what",
    [
        ('<origin xyz="0.1 0 0"/>', '<origin xyz="1e16 0 0"/>', "xyz"),
        ('izz="1e-4"', 'izz="1e15"', "izz"),
    ],
)
def test_urdf_numbers_beyond_meaningful_scales_are_refused(old, new, what):
    xml = _chain_xml(3).replace(old, new, 1)
    assert xml != _chain_xml(3)
    with pytest.raises(URDFError, match=rf"{what}=.* must be within"):
        Arm.from_urdf(xml)


# ------------------------------------------------------------------------------ inertias
def test_an_inertia_that_breaks_the_triangle_inequality_is_refused():
    with pytest.raises(SpecError, match="triangle inequality"):
        ArmSpec(lengths=[1, 1], masses=1.0, coms=0.5, passive=[1], inertias=[(1, 0, 0, 1, 0, 3)] * 2)


def test_an_inertia_beyond_the_largest_link_is_refused():
    with pytest.raises(SpecError, match=re.escape(f"exceeds {INERTIA_MAX:g} kg m²")):
        ArmSpec(lengths=[1, 1], masses=1.0, coms=0.5, passive=[1], inertias=INERTIA_MAX * 10)


def test_a_squat_links_default_inertia_is_a_real_rigid_body():
    """Thick short links: the axial moment m r²/2 is capped so the tensor stays physical
    (each principal moment at most the sum of the others), and the rod moments are kept."""
    spec = ArmSpec(lengths=[0.01, 1.0], masses=2.0, coms=[0.005, 0.5], passive=[1], radius=0.5)
    ixx, _, _, iyy, _, izz = spec.inertias[0]
    assert izz == iyy == pytest.approx(2.0 * 0.01**2 / 12)
    assert ixx <= iyy + izz * (1 + 1e-12)
    assert spec.inertias[1][0] == pytest.approx(2.0 * 0.5**2 / 2)  # a long link keeps m r²/2


# ------------------------------------------------------------------------------ PSCs, obstacles
def test_a_psc_family_beyond_max_pscs_is_refused_before_it_is_enumerated():
    arm = Arm.from_spec(ArmSpec(lengths=[0.1] * 16, masses=0.1, coms=0.05, passive=list(range(8))))
    with pytest.raises(SimulationError, match=rf"C\(16, 8\) = 12870 .* at most {MAX_PSCS}"):
        partly_stable_controllers(arm)


@pytest.mark.parametrize(
    "kw",
    [
        dict(shape="circle", center=(1e16, 0.0), radius=0.1),
        dict(shape="circle", center=(1.0, 0.0), radius=1e300),
        dict(shape="box", center=(1.0, 0.0), size=(1e5, 1.0)),
        dict(shape="capsule", center=(1.0, 0.0), radius=0.1, length=1e4),
    ],
)
def test_obstacles_beyond_meaningful_scales_are_refused(kw):
    with pytest.raises(ScenarioError, match=rf"within ±{OBSTACLE_MAX:g} m"):
        Obstacle(**kw)


# ------------------------------------------------------------------------------ animations
def test_show_refuses_a_playback_too_slow_to_fit_in_memory(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(
        [
            "run",
            "paper-4.1-obstacle",
            "--set",
            "population=4",
            "--set",
            "generations=1",
            "--no-figures",
            "--quiet",
            "--out",
            str(out),
        ]
    ) in (0, 1)
    capsys.readouterr()
    assert main(["show", str(out), "--speed", "1e-4", "--html", str(tmp_path / "a.html")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("underactuated show: error: ") and err.count("\n") == 1
    assert "speed = 0.0001" in err and "use speed >=" in err
    assert not (tmp_path / "a.html").exists()


def test_run_html_refuses_a_motion_too_long_to_animate_before_the_search(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(["run", "paper-4.1-obstacle", "--set", "T=1000", "--set", "population=4", "--html", "--out", str(out)])
        == 2
    )
    assert "at most 20000 are made" in capsys.readouterr().err
    assert not out.exists()


# ------------------------------------------------------------------------------ CLI fuzz
def _one_error_line(err: str, command: str) -> bool:
    """The CLI's failure contract: one line ``underactuated CMD: error: ...``, no traceback."""
    lines = err.strip().splitlines()
    return len(lines) == 1 and lines[0].startswith(f"underactuated {command}: error: ")


GENERATE_VALUES = {
    "--links": ["2", "3", "7", str(MAX_LINKS + 1), "1000000", "1", "0", "-3", "x", "2.5"],
    "--passive": ["0", "1", "joint2", "0,1", "5", "-1", "", "x", "joint99"],
    "--length": ["0.3", "1e-300", "1e300", "0", "-1", "nan", "inf", "0.1,0.2", "a", "1e16"],
    "--mass": ["0.3", "1e-300", "1e9", "0", "nan", "0.1,0.2,0.3"],
    "--com": ["0.1", "-0.1", "1e3", "nan", "0.05,0.05"],
    "--inertia": ["0.01", "0", "-1", "1e20", "nan", "0.01,0.02"],
    "--damping": ["0", "0.1", "-1", "inf"],
    "--radius": ["0.01", "0", "10", "nan"],
    "--gravity": ["9.81", "0", "-9.81", "nan", "1e400"],
    "--name": ["arm", "../x", "a b", "", "x" * 300],
}


def test_generate_fuzz_clear_error_or_a_loadable_urdf(tmp_path, capsys):
    rng = np.random.default_rng(0)
    loaded = refused = 0
    for case in range(120):
        tame = case % 2 == 0  # half the cases draw from the first, sensible values only
        pick = lambda values, tame=tame: str(rng.choice(values[:2] if tame else values))  # noqa: E731
        args = [
            "generate",
            "--links",
            pick(GENERATE_VALUES["--links"]),
            "--passive",
            pick(GENERATE_VALUES["--passive"]),
        ]
        for flag, values in GENERATE_VALUES.items():
            if flag not in ("--links", "--passive") and rng.random() < 0.3:
                args += [flag, pick(values)]
        out = tmp_path / f"arm{case}.urdf"
        try:
            code = main([*args, "-o", str(out)])
        except SystemExit as exc:  # argparse: a value of the wrong type
            code = exc.code
        err = capsys.readouterr().err
        if code == 0:
            arm = Arm.from_urdf(out)  # what was written is a URDF the toolkit loads
            assert arm.n == int(args[2]) and arm.planar, args
            loaded += 1
        else:
            assert code == 2 and _one_error_line(err, "generate"), (args, err)
            assert not out.exists(), args
            refused += 1
    assert loaded >= 10 and refused >= 10  # the fuzz reaches both outcomes


def test_show_fuzz_clear_error_or_a_page(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(
        [
            "run",
            "paper-4.1-free",
            "--set",
            "population=4",
            "--set",
            "generations=1",
            "--set",
            "T=1.0",
            "--set",
            "segments=5",
            "--no-figures",
            "--quiet",
            "--out",
            str(run),
        ]
    ) in (0, 1)
    capsys.readouterr()
    speeds = ["1", "0.5", "0", "-1", "nan", "inf", "1e-300", "1e300", "abc"]
    targets = [
        tmp_path / "page.html",
        run / "result.json",
        run / "trajectory.npz",
        run,
        tmp_path / "no" / "dir" / "x.html",
    ]
    pages = 0
    for speed in speeds:
        for target in targets:
            try:
                code = main(["show", str(run), "--speed", speed, "--html", str(target)])
            except SystemExit as exc:
                code = exc.code
            err = capsys.readouterr().err
            if code == 0:
                assert target.is_file() and "meshcat" in target.read_text()[:200_000].lower(), (speed, target)
                pages += 1
            else:
                assert code == 2 and _one_error_line(err, "show"), (speed, target, err)
    assert pages >= 2
    assert load_result_ok(run)


def load_result_ok(run) -> bool:
    """The run directory survived every attempt: it still loads, with its own files."""
    from underactuated.results import load_result

    return load_result(run).genes.size > 0
