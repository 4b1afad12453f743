"""The figures show what a user checks first: torques of the active joints (with limits), PSCs
numbered as the genes with the joints they regulate, whole generations."""

from __future__ import annotations

import numpy as np
import pytest

from underactuated import load_scenario
from underactuated.results import Generation, Result
from underactuated.search import result_metrics
from underactuated.viz.plots import plot_history, plot_joints, plot_timeline, psc_labels, render_figures


@pytest.fixture(scope="module")
def result():
    sc = load_scenario("paper-4.1-obstacle", T=1.0, segments=4, torque_limit=[2.0, 1.5, 1.0])
    genes = np.array([0, 1, 2, 0])
    tr, ev = sc.trajectory(genes), sc.score(genes[None, :])
    history = tuple(Generation(g, 10 * g, 1.0 / g, 1.0 / g, 0.0, 0.5, None) for g in range(1, 4))
    return Result(sc, 0, genes, float(ev.fitness[0]), result_metrics(sc, genes, ev, tr, 0.0, 1, 0), tr, history)


def test_the_joint_figure_has_a_torque_panel_of_the_active_joints_with_limits(result):
    sc = result.scenario
    fig = plot_joints(
        result.trajectory,
        np.asarray(sc.goal),
        sc.arm.passive,
        sc.arm.joint_names,
        np.asarray(sc.controllers.torque_limit),
    )
    torque = fig.axes[2]
    assert torque.get_ylabel() == "torque [N m]"
    assert [line.get_label() for line in torque.get_lines() if not line.get_label().startswith("_")] == [
        "joint1",
        "joint2",
    ]  # joint3 is passive: no torque
    np.testing.assert_array_equal(torque.get_lines()[0].get_ydata(), result.trajectory.tau[:, 0])
    dashed = sorted(line.get_ydata()[0] for line in torque.get_lines() if line.get_linestyle() == "--")
    assert dashed == [-2.0, -1.5, 1.5, 2.0]  # the limits of the active joints
    assert [line.get_label() for line in fig.axes[0].get_lines() if not line.get_label().startswith("_")] == [
        "joint1",
        "joint2",
        "joint3 (passive)",
    ]


def test_the_timeline_numbers_pscs_as_the_genes_with_their_joints(result):
    sc = result.scenario
    labels = psc_labels(sc.controllers)
    assert labels == ["0: joint1, joint2 (coll.)", "1: joint1, joint3", "2: joint2, joint3"]
    fig = plot_timeline(result.trajectory, sc.n_psc, None, labels)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_yticklabels()] == labels
    assert list(ax.get_yticks()) == [0, 1, 2]
    assert set(np.unique(ax.get_lines()[0].get_ydata())) == set(result.trajectory.active.tolist())


def test_generation_ticks_are_whole_numbers(result):
    fig = plot_history(result.history)
    ticks = [t for t in fig.axes[0].get_xticks() if 1 <= t <= 3]
    assert ticks and all(float(t).is_integer() for t in ticks)


@pytest.mark.parametrize(("fmt", "magic"), [("png", b"\x89PNG"), ("pdf", b"%PDF"), ("svg", b"<?xml")])
def test_figures_render_in_each_format(result, fmt, magic):
    out = render_figures(result, fmt)
    assert sorted(out) == sorted(f"{n}.{fmt}" for n in ("ga_history", "joints", "motion", "psc_timeline"))
    assert all(data.startswith(magic) for data in out.values())
    with pytest.raises(ValueError, match="allowed: png, pdf, svg"):
        render_figures(result, "gif")


def test_a_gif_of_the_motion_without_a_browser(result, tmp_path):
    from PIL import Image

    from underactuated.viz.plots import animate_motion

    out = animate_motion(result, tmp_path / "m.gif", fps=10, speed=1.0)
    with Image.open(out) as im:
        assert im.n_frames == len(np.arange(0.0, 1.0 + 1e-12, 0.1))  # 1 s of motion at 10 frames/s
    from underactuated import UnderactuatedError

    with pytest.raises(UnderactuatedError, match="must end in .gif or .mp4"):
        animate_motion(result, tmp_path / "m.avi")


def test_show_movie_writes_a_gif_beside_the_run_but_never_over_its_files(result, tmp_path, capsys):
    from underactuated.cli import main

    result.save(tmp_path / "run", figures=False)
    assert main(["show", str(tmp_path / "run"), "--movie", str(tmp_path / "m.gif"), "--fps", "5"]) == 0
    assert (tmp_path / "m.gif").read_bytes()[:6] == b"GIF89a"
    assert main(["show", str(tmp_path / "run"), "--movie", str(tmp_path / "run" / "result.json")]) == 2


def test_a_spatial_arm_is_drawn_in_3d_with_labelled_axes():
    from underactuated import Scenario
    from underactuated.viz.plots import plot_motion

    sc = Scenario(
        robot="example-robot-data:ur5",
        passive=["elbow_joint"],
        x0=[0] * 12,
        goal=[0.5] * 6 + [0] * 6,
        weights=[1] * 12,
        T=0.2,
        segments=2,
        backend="pinocchio",
    )
    tr = sc.trajectory(np.array([0, 1]))
    ax = plot_motion(sc.arm, tr).axes[0]
    assert ax.name == "3d" and (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x [m]", "y [m]", "z [m]")


def test_the_old_import_path_is_the_same_module():
    import underactuated.plots
    import underactuated.viz.plots
    from underactuated.plots import render_figures as old

    assert underactuated.plots is underactuated.viz.plots and old is render_figures


def test_save_figures_makes_the_folder_it_is_given(result, tmp_path):
    from underactuated import UnderactuatedError
    from underactuated.viz.plots import save_figures

    out = tmp_path / "missing" / "dir"  # issue 30: a FileNotFoundError on a temporary name
    names = save_figures(result, out, fmt="pdf")
    assert sorted(names) == ["ga_history.pdf", "joints.pdf", "motion.pdf", "psc_timeline.pdf"]
    assert all((out / n).read_bytes().startswith(b"%PDF") for n in names)
    (tmp_path / "a-file").write_text("x")
    with pytest.raises(UnderactuatedError, match="a-file' exists and is not a directory"):
        save_figures(result, tmp_path / "a-file")
    with pytest.raises(UnderactuatedError, match="figure format 'jpg'; allowed: png, pdf, svg"):
        save_figures(result, tmp_path / "never", fmt="jpg")
    assert not (tmp_path / "never").exists()


@pytest.mark.slow  # ffmpeg encoding (~8 s)
def test_an_mp4_of_the_motion_with_the_ffmpeg_of_a_wheel(result, tmp_path, capsys):
    """issue 30: ``show --movie x.mp4`` needed a system ffmpeg where the imageio-ffmpeg wheel does."""
    import os
    import subprocess
    import sys

    from underactuated.cli import main
    from underactuated.viz.plots import animate_motion, ffmpeg_path

    if os.environ.get("CI"):  # the test extra installs it: a missing one fails there instead of skipping
        import imageio_ffmpeg
    else:
        imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason='pip install ".[movie]" (imageio-ffmpeg)')
    assert ffmpeg_path() == imageio_ffmpeg.get_ffmpeg_exe()
    out = animate_motion(result, tmp_path / "m.mp4", fps=10, speed=1.0)
    head = out.read_bytes()[:12]
    assert head[4:8] == b"ftyp"  # an ISO media file (MP4)
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(out))  # decoded back by ffmpeg
    assert frames == len(np.arange(0.0, 1.0 + 1e-12, 0.1)) and seconds == pytest.approx(1.1, abs=0.05)
    result.save(tmp_path / "run", figures=False)
    assert main(["show", str(tmp_path / "run"), "--movie", str(tmp_path / "c.mp4"), "--fps", "5"]) == 0
    assert (tmp_path / "c.mp4").read_bytes()[4:8] == b"ftyp" and "wrote" in capsys.readouterr().out
    # without the wheel and without ffmpeg on the PATH: what to install, before any frame is drawn
    code = (
        "import sys; sys.modules['imageio_ffmpeg'] = None\n"
        "from underactuated.cli import main\n"
        f"sys.exit(main(['show', {str(tmp_path / 'run')!r}, '--movie', {str(tmp_path / 'n.mp4')!r}]))\n"
    )
    p = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=os.environ | {"PATH": ""}
    )
    assert p.returncode == 2, p.stderr
    assert "an MP4 needs ffmpeg: pip install imageio-ffmpeg" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "n.mp4").exists()
