"""The meshcat views: a real server on 127.0.0.1 that starts, draws, animates and goes away, and
the static HTML export checked in headless Chromium."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from underactuated import Arm, load_scenario, partly_stable_controllers, robots, simulate, viz
from underactuated.results import Result
from underactuated.robot.urdf import ACTIVE_RGBA, LINK_RGBA, PASSIVE_RGBA
from underactuated.search import result_metrics

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=800,600",
]
GENES = [0] * 5 + [2] * 5 + [1] * 5  # K = 15 segments


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper-4.1-obstacle", T=3.0, segments=15)


@pytest.fixture(scope="module")
def trajectory(scenario):
    return scenario.trajectory(np.array(GENES))


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as in /proc/net/tcp*) listening on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            with open(table) as fh:
                rows = fh.read().splitlines()[1:]
        except OSError:  # pragma: no cover - no IPv6
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            addr, p = local.rsplit(":", 1)
            if state == "0A" and int(p, 16) == port:
                found.append(addr)
    return found


def _refused(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(2)
        try:
            s.connect(("127.0.0.1", port))
        except OSError:
            return True
    return False


def _commands(html: str) -> list[dict]:
    """The meshcat commands embedded in an exported page, decoded."""
    import umsgpack

    blob = re.search(r"var commands = (\[.*?\]);", html, re.S)
    assert blob, "no embedded commands"
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(blob.group(1))]


# ------------------------------------------------------------------------------ live server
def test_viewer_starts_on_loopback_draws_animates_and_closes(scenario, trajectory):
    with viz.Viewer() as viewer:
        assert viewer.url.startswith("http://127.0.0.1:") and viewer.zmq_url.startswith("tcp://127.0.0.1:")
        web_port = int(re.search(r":(\d+)/", viewer.url).group(1))
        zmq_port = int(viewer.zmq_url.rsplit(":", 1)[1])
        for port in (web_port, zmq_port):  # bound to 127.0.0.1 only, never 0.0.0.0 / ::
            assert _listening(port) == ["0100007F"], (port, _listening(port))
        pid = viewer.pid
        viewer.show(scenario.arm, [0.2, 0.4, -0.3], scenario=scenario)
        viewer.show([0.0, 0.1, 0.2])  # the arm loaded last
        assert viewer.animate(trajectory, scenario=scenario, speed=2.0) is None  # browser playback
        start = time.perf_counter()
        playback = viewer.animate(trajectory, scenario=scenario, speed=6.0, fps=20, stream=True)
        assert time.perf_counter() - start < 2.0  # streaming runs in the background
        assert playback.wait(timeout=30)
        scene = viewer.static_html()
        assert "meshcat" in scene.lower() and len(scene) > 100_000
        cell = viewer.jupyter_cell()
        assert viewer.url in cell.data
    assert viewer.closed
    assert viewer._proc.poll() is not None  # the server process is gone...
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    assert _refused(web_port) and _refused(zmq_port)  # ...and so are its ports
    viewer.close()  # idempotent
    with pytest.raises(viz.ViewerError, match="closed"):
        viewer.show([0.0, 0.0, 0.0])


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as fh:
            return "\nState:\tZ" not in fh.read()  # a zombie has exited
    except FileNotFoundError:
        return False


def test_server_exits_when_the_process_that_started_it_dies():
    import sys

    code = "import time; from underactuated import viz; v = viz.Viewer(); print(v.pid, flush=True); time.sleep(120)"
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        server = int(parent.stdout.readline())
        assert _alive(server)
        parent.kill()  # no close(), no atexit: the server must notice on its own
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while _alive(server) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(server), "orphaned meshcat server"
    finally:
        parent.kill()
        parent.wait(timeout=10)
        parent.stdout.close()


def test_viewer_error_messages(scenario, trajectory):
    with pytest.raises(viz.ViewerError, match="arm="):
        viz.static_html(trajectory)  # a bare Trajectory does not know its arm
    with pytest.raises(viz.ViewerError, match="speed"):
        viz.static_html(trajectory, scenario, speed=0.0)
    with pytest.raises(viz.ViewerError, match="joints"):
        viz.static_html(trajectory, arm=robots.load("4r-2passive"))
    with pytest.raises(viz.ViewerError, match="Result or a Trajectory"):
        viz.static_html("not a trajectory", scenario)
    with viz.Viewer() as viewer:
        with pytest.raises(viz.ViewerError, match="show\\(arm, q\\)"):
            viewer.show([0.0, 0.0, 0.0])  # nothing loaded yet
        with pytest.raises(viz.ViewerError, match="3 finite"):
            viewer.show(scenario.arm, [0.0, 0.0])


def test_show_command_writes_html_and_serves(scenario, trajectory, tmp_path, capsys):
    from underactuated import cli

    genes = np.array(GENES)
    ev = scenario.score(genes[None, :])
    metrics = result_metrics(scenario, genes, ev, trajectory, 0.0, 1, 0)
    result = Result(scenario, 0, genes, float(ev.fitness[0]), metrics, trajectory, ())
    run = result.save(tmp_path / "run", figures=False)
    out = tmp_path / "out" / "show.html"
    assert cli.main(["show", str(run), "--html", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out}\n" and out.stat().st_size > 100_000
    assert cli.main(["show", str(run), "--hold", "0"]) == 0
    assert capsys.readouterr().out.startswith("viewer: http://127.0.0.1:")
    assert cli.main(["show", str(tmp_path / "nothing")]) == 2
    assert "not a run directory" in capsys.readouterr().err


# ------------------------------------------------------------------------------ static HTML
def test_html_export_is_self_contained_and_holds_the_scene(scenario, trajectory, tmp_path):
    path = viz.export_html(trajectory, tmp_path / "a" / "motion.html", scenario=scenario, title="test <run>")
    text = path.read_text(encoding="utf-8")
    assert "<title>test &lt;run&gt;</title>" in text
    assert not re.search(r"<script[^>]+src=", text)  # the JavaScript is inline
    assert not re.search(r"https?://(?!www\.w3\.org/)", text), "the page must not reach the network"
    cmds = _commands(text)
    paths = {c.get("path", "") for c in cmds}
    assert any("/underactuated/robot/visuals/" in p for p in paths)
    assert "/meshcat/underactuated/obstacles/0" in paths
    assert "/meshcat/underactuated/trace" in paths
    assert cmds[-1]["type"] == "set_animation"  # after the objects it moves
    clips = {a["path"]: a["clip"] for a in cmds[-1]["animations"]}
    n_frames = len(clips["/meshcat/underactuated/tip"]["tracks"][0]["keys"])
    assert n_frames == 3 * 30 + 1  # T = 3 s at 30 fps, real time
    labels = [p for p in clips if "/psc/" in p]
    assert len(labels) == 3  # one label per PSC, switched on and off by the active index
    # the labels follow trajectory.active: PSC 0, then 2, then 1
    on = {p: [k["time"] for k in clip["tracks"][0]["keys"] if k["value"]] for p, clip in clips.items() if p in labels}
    first_on = sorted((times[0], p[-1]) for p, times in on.items())
    assert [k for _, k in first_on] == ["0", "2", "1"]
    half = _commands(viz.static_html(trajectory, scenario, speed=0.5))[-1]
    tip = next(a for a in half["animations"] if a["path"] == "/meshcat/underactuated/tip")
    assert len(tip["clip"]["tracks"][0]["keys"]) == 6 * 30 + 1  # half speed: twice as long


def test_samples_without_a_psc_show_no_label_and_no_ring(scenario, trajectory):
    """active = -1 (an optimal-control motion) turns every PSC label and ring off; below -1 is refused."""
    import dataclasses

    off = np.where(trajectory.t >= 1.5, -1, trajectory.active)
    tr = dataclasses.replace(trajectory, active=off)
    cmds = _commands(viz.static_html(tr, scenario))
    clips = {a["path"]: a["clip"] for a in cmds[-1]["animations"]}
    late = 1.6 * 30  # a frame after t = 1.5 s (30 fps, real time)
    switched = [p for p in clips if "/psc/" in p or p.endswith("/regulated")]
    assert len(switched) == 3 + 3  # a label per PSC, a ring per joint
    for path in switched:
        keys = clips[path]["tracks"][0]["keys"]
        assert [k["value"] for k in keys if k["time"] <= late][-1] is False, path
    page = viz.static_html(tr, scenario)
    assert "no PSC: optimal-control feedback" in page
    with pytest.raises(viz.ViewerError, match=r"must be in -1\.\.2"):
        viz.static_html(dataclasses.replace(trajectory, active=trajectory.active - 2), scenario)


def test_any_urdf_gets_joint_markers_and_a_still_page(tmp_path):
    arm = Arm.from_example_robot_data("double_pendulum", passive=["joint1"])
    family = partly_stable_controllers(arm)
    tr = simulate(arm, family, [1, 0], [0.3, 0.0, 0.0, 0.0], [np.pi, 0.0, 0.0, 0.0], T=1.0)
    cmds = _commands(viz.static_html(tr, arm=arm, controllers=family))
    objects = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    # meshes from the URDF, and discs in the split's colours (this URDF colours no joint)
    assert sum("visuals" in p for p in objects) == len(arm.visual_model.geometryObjects)
    discs = {p.split("/")[-2]: objects[p]["object"]["materials"][0]["color"] for p in objects if p.endswith("/disc")}
    assert discs == {"joint1": viz.hex_color(PASSIVE_RGBA), "joint2": viz.hex_color(ACTIVE_RGBA)}
    # a generated arm loaded with another split: the URDF's joint colours are corrected
    arm2 = robots.load("paper-3r", passive=["joint2"])
    still = _commands(viz.static_html(None, arm=arm2, q=[0.1, 0.2, 0.3]))
    recoloured = {c["path"]: c["object"]["materials"][0]["color"] for c in still if c["type"] == "set_object"}
    assert recoloured["/meshcat/underactuated/robot/visuals/link2_1"] == viz.hex_color(PASSIVE_RGBA)
    assert recoloured["/meshcat/underactuated/robot/visuals/link3_1"] == viz.hex_color(ACTIVE_RGBA)
    assert not any(c["type"] == "set_animation" for c in still)
    cell = viz.html_cell(None, arm=arm2, q=[0.1, 0.2, 0.3], height=300)
    assert "srcdoc=" in cell.data and "300px" in cell.data


def _chromium_screenshot(url: str, png: Path, budget_ms: int) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        return subprocess.run(
            [
                str(CHROMIUM),
                *CHROMIUM_FLAGS,
                f"--user-data-dir={profile}",
                f"--screenshot={png}",
                f"--virtual-time-budget={budget_ms}",
                url,
            ],
            capture_output=True,
            timeout=120,
            stdin=subprocess.DEVNULL,
        )


def _near(img: np.ndarray, rgba, tol: float = 0.12, shade: tuple[float, float] = (0.55, 1.25)) -> int:
    """Pixels of a lit or shaded version of ``rgba`` (hue kept, brightness varies) inside a
    3x3 patch of such pixels: solid surfaces count, 1-px lines (the grid) and edges do not."""
    ref = np.asarray(rgba[:3])
    px = img[..., :3].astype(float) / 255.0
    scale = (px @ ref) / (ref @ ref)
    ok = (scale > shade[0]) & (scale < shade[1]) & (np.linalg.norm(px - scale[..., None] * ref, axis=-1) < tol)
    core = ok[1:-1, 1:-1].copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            core &= ok[1 + dy : ok.shape[0] - 1 + dy, 1 + dx : ok.shape[1] - 1 + dx]
    return int(core.sum())


def _need_chromium() -> None:
    if not CHROMIUM.exists():
        if os.environ.get("CI"):
            pytest.fail("CI must install Debian's chromium (apt-get install -y chromium) for the browser tests")
        pytest.skip("headless browser test needs /usr/bin/chromium (Debian: apt-get install -y chromium)")


def _check_arm_drawn(png: Path) -> None:
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB"))
    assert img.shape == (600, 800, 3)
    assert img.reshape(-1, 3).std(axis=0).max() > 10, "blank page"
    corner = img[20:60, 20:60].reshape(-1, 3).mean(axis=0)  # our near-white background, not meshcat's blue
    assert np.all(corner > 225), f"the page's scene commands did not run (background {corner})"
    passive, active, link = _near(img, PASSIVE_RGBA), _near(img, ACTIVE_RGBA), _near(img, LINK_RGBA, tol=0.06)
    # solid patches of each colour (an empty meshcat page scores 0 red; grid lines count nothing)
    assert passive >= 10, f"no passive-joint red: {passive} px"
    assert active >= 20, f"no active-joint blue: {active} px"
    assert link >= 150, f"no link grey: {link} px"


def test_html_export_draws_the_arm_in_headless_chromium(scenario, trajectory, tmp_path):
    _need_chromium()
    page = viz.export_html(trajectory, tmp_path / "motion.html", scenario=scenario)
    png = tmp_path / "motion.png"
    done = _chromium_screenshot(page.resolve().as_uri(), png, budget_ms=4000)
    assert done.returncode == 0 and png.exists(), done.stderr.decode(errors="replace")[-2000:]
    _check_arm_drawn(png)
    keep = os.environ.get("UNDERACTUATED_SCREENSHOT")
    if keep:  # e.g. to refresh docs/screenshot_html_export.png
        shutil.copy(png, keep)


def test_live_viewer_page_draws_the_arm_in_headless_chromium(scenario, trajectory, tmp_path):
    _need_chromium()
    png = tmp_path / "live.png"
    with viz.Viewer() as viewer:
        viewer.animate(trajectory, scenario=scenario)  # the page gets the scene over its websocket
        done = _chromium_screenshot(viewer.url, png, budget_ms=4000)
    assert done.returncode == 0 and png.exists(), done.stderr.decode(errors="replace")[-2000:]
    _check_arm_drawn(png)


def test_the_meshcat_drawing_is_not_called_scene_any_more():
    from underactuated.robot.collision import Scene as CollisionScene
    from underactuated.viz import scene

    assert scene.Scene is scene.Drawing and scene.SceneContent is scene.DrawingContent  # old names, one release
    assert scene.Drawing is not CollisionScene
