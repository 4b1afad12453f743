"""Meshcat views: a live viewer of arms and trajectories, and a self-contained HTML animation.

Two ways to look at a motion:

- ``Viewer``: starts a meshcat server as a child process bound to 127.0.0.1 only (web page and
  ZeroMQ socket), loads an arm through Pinocchio's ``MeshcatVisualizer``, and shows a
  configuration (``show``) or plays a ``Trajectory`` / ``Result`` (``animate``). Playback is a
  meshcat ``Animation`` run by the browser, at real time or scaled by ``speed``, so ``animate``
  returns at once; ``stream=True`` instead sends the poses from Python in a background thread.
  ``viewer.jupyter_cell()`` embeds the page in a notebook. ``close()`` (or ``with Viewer() as
  v:``) stops the server; so do garbage collection and interpreter exit, and the server also
  exits by itself when the process that started it dies.
- ``export_html`` / ``static_html``: the same scene and animation as one HTML file that opens in
  any browser with no server (meshcat's ``static_html()`` of a ``Visualizer`` whose commands are
  recorded in-process, the meshcat JavaScript inlined). ``html_cell`` shows it in a notebook.

What is drawn: the arm's URDF visuals (generated arms colour their joints: passive
``urdf.PASSIVE_RGBA`` red, active ``urdf.ACTIVE_RGBA`` blue; arms whose URDF does not are given
joint discs in those colours, and a URDF colour that contradicts the resolved split is
corrected); a green ring behind each joint that the active partly stable controller regulates,
and a text label naming that PSC, both switching with the trajectory's ``active`` indices; the
obstacles (dark grey; a 2-D box is drawn as a thin slab, while distances use the
``collision.PRISM_DEPTH`` prism); the desired tip path (black rods); the tip's trace (orange
line) and the tip (orange ball). The scene is centred on the motion and viewed along the plane
normal (planar arms) or from an oblique corner (spatial arms).

Nothing in this module blocks except ``show_command`` without ``hold``, which is the body of
``underactuated show`` and keeps its server alive until Ctrl-C.
"""

from __future__ import annotations

import base64
import contextlib
import html as _html
import json
import math
import os
import selectors
import subprocess
import sys
import tempfile
import threading
import time
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from .exceptions import UnderactuatedError
from .urdf import ACTIVE_RGBA, LINK_RGBA, PASSIVE_RGBA

if TYPE_CHECKING:
    from .collision import Obstacle
    from .controllers import PSCFamily
    from .model import Arm
    from .scenario import Scenario
    from .search import Result
    from .simulate import Trajectory

__all__ = [
    "ACTIVE_RGBA",
    "LINK_RGBA",
    "PASSIVE_RGBA",
    "REGULATED_RGBA",
    "Playback",
    "Viewer",
    "ViewerError",
    "animate",
    "export_html",
    "html_cell",
    "show",
    "show_command",
    "static_html",
]

#: Ring behind each joint regulated by the active PSC.
REGULATED_RGBA = (0.10, 0.65, 0.25, 1.0)
OBSTACLE_RGBA = (0.30, 0.30, 0.33, 1.0)
PATH_RGBA = (0.0, 0.0, 0.0, 1.0)
TRACE_RGBA = (1.0, 0.50, 0.05, 1.0)
BACKGROUND_RGB = ((0.98, 0.98, 0.98), (0.86, 0.87, 0.89))  # top, bottom of the gradient

ROOT = "underactuated"
_ROBOT = f"{ROOT}/robot"
_INSTALL_HINT = 'the viewer needs meshcat (a dependency of underactuated): pip install "meshcat>=0.3.2"'


class ViewerError(UnderactuatedError):
    """The viewer cannot start, lost its server, or was given something it cannot draw."""


def _meshcat():
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    except ImportError as exc:  # pragma: no cover - meshcat is a hard dependency
        raise ViewerError(f"{_INSTALL_HINT} ({exc})") from exc
    return meshcat


def _hex(rgba: Sequence[float]) -> int:
    r, g, b = (int(255 * float(c)) for c in rgba[:3])  # truncated, as Pinocchio's loader does
    return (r << 16) | (g << 8) | b


def _material(rgba: Sequence[float]):
    opacity = float(rgba[3]) if len(rgba) > 3 else 1.0
    return _meshcat().geometry.MeshPhongMaterial(color=_hex(rgba), opacity=opacity, transparent=opacity < 1.0)


# ------------------------------------------------------------------------------ meshcat windows
_SERVER_SCRIPT = r"""
import os, sys
import tornado.ioloop
from meshcat.servers import zmqserver as z

class LoopbackBridge(z.ZMQWebSocketBridge):
    # meshcat 0.3.2 binds its ZeroMQ socket to the host given here but calls app.listen(port)
    # for the web server, which listens on every interface: pin that to the loopback too.
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **kw: listen(port, address="127.0.0.1", **kw)
        return app

parent = int(sys.argv[1])
bridge = LoopbackBridge(host="127.0.0.1")
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)

def watch_parent():
    if os.getppid() != parent:  # the process that started us is gone: leave no orphan server
        bridge.ioloop.stop()

tornado.ioloop.PeriodicCallback(watch_parent, 1000).start()
bridge.run()
"""


class _ServerWindow:
    """A meshcat window speaking to our server over ZeroMQ, with timeouts and a lock.

    (meshcat's own ``ViewerWindow`` waits forever for a dead server, leaks its first socket and
    has no ``close``.)
    """

    def __init__(self, zmq_url: str, web_url: str, timeout: float):
        import zmq

        self._zmq = zmq
        self.zmq_url, self.web_url = zmq_url, web_url
        self.timeout = timeout
        self.context = zmq.Context()
        self.lock = threading.Lock()
        self.socket = self._connect()

    def _connect(self):
        zmq = self._zmq
        sock = self.context.socket(zmq.REQ)
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.RCVTIMEO, int(self.timeout * 1000))
        sock.setsockopt(zmq.SNDTIMEO, int(self.timeout * 1000))
        sock.connect(self.zmq_url)
        return sock

    def _request(self, frames: list[bytes]) -> bytes:
        with self.lock:
            if self.socket is None:
                raise ViewerError("the viewer is closed")
            try:
                self.socket.send_multipart(frames)
                return self.socket.recv()
            except self._zmq.Again:
                self.socket.close(0)  # a REQ socket that missed its reply cannot be reused
                self.socket = self._connect()
                raise ViewerError(
                    f"the meshcat server at {self.zmq_url} did not answer within {self.timeout:g} s"
                ) from None

    def send(self, command) -> None:
        import umsgpack

        data = command.lower()
        self._request([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])

    def get_scene(self) -> str:
        return self._request([b"get_scene"]).decode("utf-8")

    def get_image(self):
        raise ViewerError("capturing an image needs a browser connected to the viewer; use export_html")

    def close(self) -> None:
        with self.lock:
            if self.socket is not None:
                self.socket.close(0)
                self.socket = None
        self.context.term()


class _RecordingWindow:
    """An in-process meshcat window: keeps the scene tree as the server does, writes static HTML.

    The animation is emitted after every object (meshcat's server emits it first, before the
    objects it targets exist), and commands run synchronously in order rather than through
    ``fetch`` promises.
    """

    web_url = "(static HTML: no server)"

    def __init__(self, title: str = "underactuated", caption: dict[str, Any] | None = None):
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.title, self.caption = title, caption

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "set_animation":
            self.animation = packed
            return
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        else:  # pragma: no cover - meshcat has no other scene commands
            raise ViewerError(f"unsupported meshcat command {kind!r}")

    def commands(self) -> list[bytes]:
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self) -> str:
        from meshcat.servers.zmqserver import VIEWER_ROOT

        js = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
        if "</script" in js.lower():  # pragma: no cover - would end the inline script early
            raise ViewerError("meshcat's main.min.js contains '</script' and cannot be inlined")
        cmds = json.dumps([base64.b64encode(c).decode("ascii") for c in self.commands()])
        caption = json.dumps(self.caption or {})
        return _HTML_TEMPLATE.format(title=_html.escape(self.title), js=js, commands=cmds, caption=caption)

    def get_image(self):
        raise ViewerError("a static HTML scene has no browser to capture from")

    def close(self) -> None:
        """Nothing to close: a recording holds no server or socket."""


_HTML_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#ua-caption {{ position: absolute; left: 8px; bottom: 8px; font: 14px/1.35 sans-serif; color: #111;
  background: rgba(255, 255, 255, 0.75); padding: 4px 8px; border-radius: 4px; pointer-events: none;
  white-space: pre; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="ua-caption"></div>
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = {commands};
  for (var k = 0; k < commands.length; k++) {{
    var bin = atob(commands[k]);
    var bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
(function () {{
  var caption = {caption};
  var box = document.getElementById("ua-caption");
  var head = caption.title || "";
  var labels = caption.labels || [];   // [[play time s, text], ...] sorted by time
  var speed = caption.speed || 1.0;
  function tick() {{
    var t = (viewer.animator && viewer.animator.time) || 0.0;
    var text = "";
    for (var i = 0; i < labels.length; i++) {{ if (labels[i][0] <= t + 1e-9) text = labels[i][1]; }}
    var line = labels.length ? "t = " + (t * speed).toFixed(2) + " s   " + text : "";
    box.textContent = head + (head && line ? "\\n" : "") + line;
    box.style.display = box.textContent ? "block" : "none";
    requestAnimationFrame(tick);
  }}
  tick();
}})();
</script>
</body>
</html>
"""


def _start_server(timeout: float) -> tuple[subprocess.Popen, str, str, Path]:
    """Start the loopback-only meshcat server; return (process, zmq_url, web_url, log path)."""
    log = Path(tempfile.mkstemp(prefix="underactuated-meshcat-", suffix=".log")[1])
    with open(log, "wb") as err:
        proc = subprocess.Popen(
            [sys.executable, "-u", "-c", _SERVER_SCRIPT, str(os.getpid())],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=err,
            start_new_session=True,  # a notebook's cell interrupt must not kill it
        )
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    assert proc.stdout is not None
    fd, buf = proc.stdout.fileno(), b""
    try:
        with selectors.DefaultSelector() as sel:
            sel.register(fd, selectors.EVENT_READ)
            while len(urls) < 2:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                if not sel.select(min(left, 0.2)):
                    if proc.poll() is not None:
                        break
                    continue
                chunk = os.read(fd, 4096)  # raw reads: a buffered readline could hold the 2nd line
                if not chunk:
                    break
                buf += chunk
                *lines, buf = buf.split(b"\n")
                for line in lines:
                    key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                    if key in ("zmq_url", "web_url"):
                        urls[key] = value
    except BaseException:
        _stop_server(proc, log)
        raise
    if len(urls) < 2:
        detail = log.read_text(errors="replace")[-2000:] if log.exists() else ""
        code = proc.poll()
        _stop_server(proc, log)
        why = f"exited with code {code}" if code is not None else f"did not start within {timeout:g} s"
        raise ViewerError(f"the meshcat server {why}; {_INSTALL_HINT}\n{detail}".rstrip())
    for key in ("zmq_url", "web_url"):
        if "127.0.0.1" not in urls.get(key, ""):  # pragma: no cover - guarded by the script
            _stop_server(proc, log)
            raise ViewerError(f"the meshcat server is not on the loopback interface: {urls}")
    return proc, urls["zmq_url"], urls["web_url"], log


def _stop_server(proc: subprocess.Popen, log: Path | None = None, window: _ServerWindow | None = None) -> None:
    if window is not None:
        with contextlib.suppress(Exception):  # closing must not fail at exit
            window.close()
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:  # pragma: no cover
            proc.kill()
            proc.wait(timeout=5)
    if proc.stdout is not None:
        proc.stdout.close()
    if log is not None:
        with contextlib.suppress(OSError):
            log.unlink()


# ------------------------------------------------------------------------------ scene content
@dataclass(frozen=True)
class _Task:
    """What is drawn with the arm."""

    arm: Arm
    obstacles: tuple[Obstacle, ...] = ()
    path: np.ndarray | None = None  # (P, 2) plane or (P, 3) world points, m
    controllers: PSCFamily | None = None
    title: str = ""
    scenario: Scenario | None = None


def _task(
    source: Any, arm: Arm | None, scenario: Scenario | None, controllers: PSCFamily | None = None
) -> tuple[_Task, Trajectory | None]:
    """Resolve ``(Result | Trajectory | None, arm, scenario, controllers)`` into a task and a
    trajectory."""
    from .search import Result
    from .simulate import BatchTrajectory, Trajectory

    title = ""
    trajectory = None
    if isinstance(source, Result):
        scenario = scenario or source.scenario
        trajectory = source.trajectory
        m = source.metrics
        bits = [f"{source.scenario.name} (seed {source.seed})"]
        if m.get("final_error") is not None:
            bits.append(f"final error {m['final_error']:.3g} rad")
        if m.get("min_clearance") is not None:
            bits.append(f"min clearance {m['min_clearance']:.3g} m")
        if m.get("max_path_deviation") is not None:
            bits.append(f"max path deviation {m['max_path_deviation']:.3g} m")
        title = ", ".join(bits)
    elif isinstance(source, BatchTrajectory):
        raise ViewerError("a BatchTrajectory holds a population: pick one rollout, e.g. batch[0]")
    elif isinstance(source, Trajectory):
        trajectory = source
    elif source is not None:
        raise ViewerError(f"cannot draw a {type(source).__name__}: give a Result or a Trajectory")
    if scenario is not None:
        if arm is not None and arm is not scenario.arm and arm.n != scenario.arm.n:
            raise ViewerError(f"arm has {arm.n} joints but the scenario's arm has {scenario.arm.n}")
        arm = arm or scenario.arm
        title = title or scenario.name
        task = _Task(arm, tuple(scenario.obstacles), scenario.path_points, scenario.controllers, title, scenario)
    elif arm is not None:
        task = _Task(arm, title=title or arm.name)
    else:
        raise ViewerError("a Trajectory does not know its arm: pass arm=... or scenario=...")
    if controllers is not None:
        if controllers.arm.n != task.arm.n:
            raise ViewerError(f"the controllers are for {controllers.arm.n} joints, the arm has {task.arm.n}")
        task = _Task(task.arm, task.obstacles, task.path, controllers, task.title, task.scenario)
    if trajectory is not None and trajectory.q.shape[1] != task.arm.n:
        raise ViewerError(f"the trajectory has {trajectory.q.shape[1]} joints but the arm has {task.arm.n}")
    if trajectory is not None:
        n_psc = len(_family(task))
        if trajectory.active.size and (trajectory.active.min() < 0 or trajectory.active.max() >= n_psc):
            raise ViewerError(f"the trajectory's active PSC indices exceed the {n_psc} PSCs of the arm")
    return task, trajectory


def _family(task: _Task) -> PSCFamily:
    if task.controllers is not None:
        return task.controllers
    from .controllers import partly_stable_controllers

    return partly_stable_controllers(task.arm)  # labels only: the regulated sets ignore gains


def _joint_axis(model: pin.Model, j: int) -> np.ndarray:
    kind = model.joints[j].shortname()
    local = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
    if kind in local:
        return np.array(local[kind])
    axis = np.asarray(model.joints[j].extract().axis, dtype=float)
    return axis / np.linalg.norm(axis)


def _y_to(axis: np.ndarray) -> np.ndarray:
    """Rotation turning +y (three.js cylinders) onto ``axis``."""
    return pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), axis).toRotationMatrix()


def _se3(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _reach(arm: Arm) -> float:
    """Sum of joint-to-joint and last-joint-to-tip distances at q = neutral (≥ 0.05 m)."""
    pts = arm.frame_positions(pin.neutral(arm.model))
    return max(float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()), 0.05)


def _local_corners(obj: pin.GeometryObject) -> np.ndarray:
    """The 8 corners ``(8, 3)`` of a visual's local bounding box (scaled), m; zeros if unknown."""
    try:
        obj.geometry.computeLocalAABB()
        lo, hi = np.asarray(obj.geometry.aabb_local.min_), np.asarray(obj.geometry.aabb_local.max_)
    except Exception:  # a geometry coal cannot bound: use its origin
        return np.zeros((8, 3))
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return np.zeros((8, 3))
    box = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    return box * np.asarray(obj.meshScale)


def _text_object(text: str, size: float, font_px: int = 40):
    mg = _meshcat().geometry

    class _TextTexture(mg.Texture):  # meshcat's viewer draws "_text" textures on a canvas
        def lower(self, object_data):
            return {"uuid": self.uuid, "type": "_text", "text": text, "font_size": font_px,
                    "font_face": "sans-serif"}

    class _Plane(mg.Geometry):
        def lower(self, object_data):
            return {"uuid": self.uuid, "type": "PlaneGeometry", "width": size, "height": size,
                    "widthSegments": 1, "heightSegments": 1}

    material = mg.MeshBasicMaterial(map=_TextTexture(), transparent=True, color=0xFFFFFF)
    return mg.Mesh(_Plane(), material)


class _Scene:
    """The meshcat nodes of one arm and its task under ``ROOT``, and their poses."""

    def __init__(self, vis, task: _Task, trajectory: Trajectory | None):
        from pinocchio.visualize import MeshcatVisualizer

        mc = _meshcat()
        mg = mc.geometry
        self.vis, self.task = vis, task
        arm = task.arm
        self.arm = arm
        self.family = _family(task)
        self.model = arm.model
        self.data = arm.model.createData()
        vis[ROOT].delete()

        # the arm, through Pinocchio's loader (primitives, STL/OBJ/DAE meshes, URDF colours)
        self.pviz = MeshcatVisualizer(arm.model, None, arm.visual_model)
        self.pviz.initViewer(viewer=vis)
        self.pviz.loadViewerModel(rootNodeName=_ROBOT)
        self.visual_data = self.pviz.visual_data
        self.visual_nodes = [
            (k, self.pviz.getViewerNodeName(obj, pin.GeometryType.VISUAL), np.asarray(obj.meshScale))
            for k, obj in enumerate(arm.visual_model.geometryObjects)
        ]

        # joints: a group per joint (posed with oMi), a disc where the URDF lacks the split's
        # colour (tall enough to stand out of the link meshes), and a ring on the far side from
        # the camera, shown while the active PSC regulates the joint
        self.corners = [_local_corners(o) for o in arm.visual_model.geometryObjects]
        q0 = pin.neutral(arm.model)
        base = arm.frame_positions(q0)[0]
        self.size = max(_reach(arm), float(np.linalg.norm(self._points(q0[None, :]) - base, axis=1).max()))
        spec_radius = None if arm.spec is None else float(max(arm.spec.radius))  # type: ignore[arg-type]
        r_disc = 2.0 * spec_radius if spec_radius else 0.035 * self.size
        view = self._view_dir()
        pin.forwardKinematics(self.model, self.data, q0)
        pin.updateGeometryPlacements(self.model, self.data, arm.visual_model, self.visual_data)
        self.joint_nodes = []
        self.ring_nodes = []
        for i in range(arm.n):
            j = i + 1
            want, other = (PASSIVE_RGBA, ACTIVE_RGBA) if i in arm.passive else (ACTIVE_RGBA, PASSIVE_RGBA)
            objs = [o for o in arm.visual_model.geometryObjects if o.parentJoint == j]
            coloured = any(np.allclose(o.meshColor, want, atol=5e-3) for o in objs)
            for o in objs:  # e.g. a generated URDF loaded with another passive=[...] split
                if np.allclose(o.meshColor, other, atol=5e-3):
                    self.pviz.loadViewerGeometryObject(o, pin.GeometryType.VISUAL, color=np.array(want))
                    coloured = True
            node = f"{ROOT}/joints/{arm.joint_names[i]}"
            axis = _joint_axis(arm.model, j)
            oMi = self.data.oMi[j]
            axial = [0.0]
            for k, o in enumerate(arm.visual_model.geometryObjects):
                if o.parentJoint in (j - 1, j):
                    pts = self.corners[k] @ self.visual_data.oMg[k].rotation.T + self.visual_data.oMg[k].translation
                    axial.extend(np.abs((pts - oMi.translation) @ oMi.rotation @ axis))
            height = max(1.5 * r_disc, 2.0 * max(axial) + 0.3 * r_disc)
            R = _y_to(axis)
            if not coloured:
                vis[f"{node}/disc"].set_object(mg.Cylinder(height, r_disc), _material(want))
                vis[f"{node}/disc"].set_transform(_se3(R, np.zeros(3)))
            side = 1.0 if view is None or float(oMi.rotation @ axis @ view) >= 0 else -1.0
            ring = f"{node}/regulated"
            vis[ring].set_object(mg.Cylinder(0.25 * r_disc, 1.7 * r_disc), _material(REGULATED_RGBA))
            vis[ring].set_transform(_se3(R, -side * (0.5 * height + 0.15 * r_disc) * axis))
            vis[ring].set_property("visible", False)
            self.joint_nodes.append(node)
            self.ring_nodes.append(ring)
        self.tip_id = arm.model.getFrameId(arm.tip_frame)
        self.tip_node = f"{ROOT}/tip"
        vis[self.tip_node].set_object(mg.Sphere(0.6 * r_disc), _material(TRACE_RGBA))

        # obstacles, desired path, trace
        self._draw_obstacles(r_disc)
        self._draw_path(r_disc)
        if trajectory is not None:
            trace = self._tip_points(trajectory.q)
            vis[f"{ROOT}/trace"].set_object(
                mg.Line(mg.PointsGeometry(trace.T.astype(np.float32)),
                        mg.LineBasicMaterial(color=_hex(TRACE_RGBA), linewidth=2))
            )

        # framing: centre the motion at the origin, camera along the plane normal
        lo, hi = self._bounds(trajectory)
        centre = 0.5 * (lo + hi)
        half = 0.5 * float(np.max(hi - lo)) + 0.08 * self.size
        self.label_nodes = []
        size = max(half, 0.1)
        for psc in self.family:
            label = f"{ROOT}/psc/{psc.index}"
            vis[label].set_object(_text_object(f"active: {psc}", 0.9 * size))
            vis[label].set_transform(self._label_pose(centre, half, 0.9 * size))
            vis[label].set_property("visible", False)
            self.label_nodes.append(label)
        vis[ROOT].set_transform(_se3(np.eye(3), -centre))
        self._camera(1.7 * half + 0.05)
        vis["/Background"].set_property("top_color", list(BACKGROUND_RGB[0]))
        vis["/Background"].set_property("bottom_color", list(BACKGROUND_RGB[1]))
        vis["/Axes"].set_property("visible", False)

    # -------------------------------------------------------------------------- geometry
    def _world(self, pts: np.ndarray) -> np.ndarray:
        pts = np.asarray(pts, dtype=float)
        return self.arm.from_plane(pts) if pts.shape[-1] == 2 else pts

    def _tip_points(self, q: np.ndarray) -> np.ndarray:
        return self.arm.frame_positions(np.atleast_2d(q), [self.arm.tip_frame])[:, 0, :]

    def _draw_obstacles(self, r_disc: float) -> None:
        import coal
        from pinocchio.visualize.meshcat_visualizer import loadPrimitive

        for k, ob in enumerate(self.task.obstacles):
            geom = ob.geometry()
            if ob.shape == "box" and len(ob.size) == 2:
                geom = coal.Box(ob.size[0], ob.size[1], 2.0 * r_disc)  # a slab, not the 1 m prism
            placement = ob.placement(self.arm)
            obj = loadPrimitive(pin.GeometryObject(f"obstacle{k}", 0, 0, placement, geom))
            node = self.vis[f"{ROOT}/obstacles/{k}"]
            node.set_object(obj, _material(OBSTACLE_RGBA))
            node.set_transform(placement.homogeneous)

    def _draw_path(self, r_disc: float) -> None:
        mg = _meshcat().geometry
        if self.task.path is None:
            return
        pts = self._world(self.task.path)
        for k, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
            length = float(np.linalg.norm(b - a))
            if length < 1e-12:
                continue
            node = self.vis[f"{ROOT}/path/{k}"]
            node.set_object(mg.Cylinder(length, 0.15 * r_disc), _material(PATH_RGBA))
            node.set_transform(_se3(_y_to((b - a) / length), 0.5 * (a + b)))

    def _points(self, qs: np.ndarray) -> np.ndarray:
        """World points ``(M, 3)`` bounding the arm at each ``qs (S, n)``: frames and visual boxes."""
        out = [self.arm.frame_positions(qs).reshape(-1, 3)]
        vd = self.visual_data
        for q in qs:
            pin.forwardKinematics(self.model, self.data, q)
            pin.updateGeometryPlacements(self.model, self.data, self.arm.visual_model, vd)
            out.extend(c @ vd.oMg[k].rotation.T + vd.oMg[k].translation for k, c in enumerate(self.corners))
        return np.vstack(out)

    def _bounds(self, trajectory: Trajectory | None) -> tuple[np.ndarray, np.ndarray]:
        arm = self.arm
        if trajectory is not None:
            idx = np.unique(np.linspace(0, len(trajectory.t) - 1, 60).round().astype(int))
            pts = self._points(trajectory.q[idx])
        else:  # a still view: the disc (ball) the arm can sweep around its first joint
            base = arm.frame_positions(pin.neutral(arm.model))[0]
            if arm.plane_frame is not None:
                circle = np.array([[math.cos(a), math.sin(a), 0.0] for a in np.linspace(0, 2 * math.pi, 16)])
                pts = base + self.size * circle @ arm.plane_frame.rotation.T
            else:
                pts = base + self.size * np.vstack([np.eye(3), -np.eye(3)])
        extra = [pts]
        for ob in self.task.obstacles:
            c = ob.placement(arm).translation
            r = max(ob.radius, 0.5 * max(ob.size, default=0.0), 0.5 * ob.length + ob.radius)
            extra.append(c + r * np.vstack([np.eye(3), -np.eye(3)]))
        if self.task.path is not None:
            extra.append(self._world(self.task.path))
        allpts = np.vstack(extra)
        if arm.plane_frame is not None:  # square the box in the plane so labels fit
            R, p = arm.plane_frame.rotation, arm.plane_frame.translation
            local = (allpts - p) @ R
            lo, hi = local.min(axis=0), local.max(axis=0)
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            allpts = corners @ R.T + p
        return allpts.min(axis=0), allpts.max(axis=0)

    def _normal(self) -> np.ndarray | None:
        return None if self.arm.plane_frame is None else self.arm.plane_frame.rotation[:, 2]

    def _label_pose(self, centre: np.ndarray, half: float, size: float) -> np.ndarray:
        if self.arm.plane_frame is not None:
            R = self.arm.plane_frame.rotation
            if R[2, 2] < -0.5:  # plane normal pointing down: turn the label to face the camera
                R = R @ np.diag([1.0, -1.0, -1.0])
            up = R[:, 1]
        else:
            R, up = np.eye(3), np.array([0.0, 0.0, 1.0])
        return _se3(R, centre + (half - 0.02 * size) * up)

    def _view_dir(self) -> np.ndarray:
        """Unit vector from the scene centre to the camera."""
        n = self._normal()
        if n is None:
            offset = np.array([1.0, -1.0, 0.8])
        else:
            if n[2] < -0.5:
                n = -n
            if abs(n[2]) > 0.5:  # horizontal plane: look down, slightly from the plane's -y side
                tilt = -self.arm.plane_frame.rotation[:, 1]  # type: ignore[union-attr]
            else:  # vertical plane: look from the side, slightly from above
                tilt = np.array([0.0, 0.0, 1.0])
            offset = 0.95 * n + 0.3 * tilt
        return offset / np.linalg.norm(offset)

    def _camera(self, distance: float) -> None:
        offset = distance * self._view_dir()
        # meshcat's camera lives in a y-up frame: world (x, y, z) is (x, z, -y) there
        cam = self.vis["/Cameras/default/rotated/<object>"]
        cam.set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])

    # -------------------------------------------------------------------------- poses
    def poses(self, q: np.ndarray) -> list[tuple[str, pin.SE3, np.ndarray | None]]:
        """(node, world placement, mesh scale or None) of every moving node at ``q``."""
        model, data = self.model, self.data
        q = np.asarray(q, dtype=float)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, self.arm.visual_model, self.visual_data)
        out: list[tuple[str, pin.SE3, np.ndarray | None]] = []
        for k, node, scale in self.visual_nodes:
            out.append((node, self.visual_data.oMg[k], scale))
        for i, node in enumerate(self.joint_nodes):
            out.append((node, data.oMi[i + 1], None))
        out.append((self.tip_node, data.oMf[self.tip_id], None))
        return out

    def place(self, q: np.ndarray) -> None:
        for node, M, scale in self.poses(q):
            T = M.homogeneous
            if scale is not None:
                T = T @ np.diag([*scale, 1.0])
            self.vis[node].set_transform(T)

    def show_psc(self, index: int | None) -> None:
        """Show the label and rings of PSC ``index`` (None: hide them all)."""
        regulated = set() if index is None else set(self.family[int(index)].regulated)
        for k, node in enumerate(self.label_nodes):
            self.vis[node].set_property("visible", k == index)
        for i, node in enumerate(self.ring_nodes):
            self.vis[node].set_property("visible", i in regulated)

    def frames(self, tr: Trajectory, speed: float, fps: float) -> tuple[np.ndarray, np.ndarray]:
        """Playback times (s) and the trajectory sample shown at each."""
        if not (math.isfinite(speed) and speed > 0):
            raise ViewerError(f"speed = {speed}: must be a finite number > 0 (1 = real time)")
        if not (math.isfinite(fps) and fps > 0):
            raise ViewerError(f"fps = {fps}: must be a finite number > 0")
        t = np.asarray(tr.t, dtype=float)
        duration = (t[-1] - t[0]) / speed
        play = np.arange(0.0, duration + 1e-9, 1.0 / fps)
        if duration - play[-1] > 1e-9:
            play = np.append(play, duration)
        idx = np.clip(np.searchsorted(t, t[0] + play * speed - 1e-9), 0, len(t) - 1)
        return play, idx

    def switches(self, tr: Trajectory, speed: float) -> list[tuple[float, int]]:
        """(playback time, PSC index) at the start and at every change of the active PSC."""
        active = np.asarray(tr.active, dtype=int)
        change = np.flatnonzero(np.diff(active)) + 1
        starts = np.concatenate([[0], change])
        t = np.asarray(tr.t, dtype=float)
        return [(float((t[i] - t[0]) / speed), int(active[i])) for i in starts]

    def animation(self, tr: Trajectory, speed: float, fps: float):
        """A meshcat ``Animation`` of the trajectory (poses, PSC labels and rings)."""
        anim_mod = _meshcat().animation
        play, idx = self.frames(tr, speed, fps)
        tracks: dict[str, tuple[list, list, list]] = {}
        for f, i in enumerate(idx):
            for node, M, _ in self.poses(tr.q[i]):
                x, y, z, w = pin.Quaternion(M.rotation).coeffs()
                entry = tracks.setdefault(node, ([], [], []))
                entry[0].append(float(play[f] * fps))
                entry[1].append([float(v) for v in M.translation])
                entry[2].append([float(x), float(y), float(z), float(w)])
        anim = anim_mod.Animation(default_framerate=fps)
        for node, (frames, pos, quat) in tracks.items():
            clip = anim_mod.AnimationClip(fps=fps)
            clip.tracks["position"] = anim_mod.AnimationTrack("position", "vector3", list(frames), pos)
            clip.tracks["quaternion"] = anim_mod.AnimationTrack("quaternion", "quaternion", list(frames), quat)
            anim.clips[self.vis[node].path] = clip
        sw = self.switches(tr, speed)
        end = float(play[-1] * fps)

        def visibility(node: str, shown: Callable[[int], bool]) -> None:
            frames, values = [], []
            for tp, k in sw:
                v = bool(shown(k))
                if not values or values[-1] != v:
                    frames.append(tp * fps)
                    values.append(v)
            frames.append(end)  # hold the last value to the end of the clip
            values.append(values[-1])
            clip = anim_mod.AnimationClip(fps=fps)
            clip.tracks["visible"] = anim_mod.AnimationTrack("visible", "boolean", frames, values)
            anim.clips[self.vis[node].path] = clip

        for k, node in enumerate(self.label_nodes):
            visibility(node, lambda a, k=k: a == k)
        for i, node in enumerate(self.ring_nodes):
            visibility(node, lambda a, i=i: i in self.family[a].regulated)
        return anim

    def caption(self, tr: Trajectory | None, speed: float) -> dict[str, Any]:
        labels = [] if tr is None else [[tp, f"active: {self.family[k]}"] for tp, k in self.switches(tr, speed)]
        legend = "red joint: passive, blue: active, green ring: regulated by the active PSC"
        head = "\n".join(x for x in (self.task.title, legend) if x)
        return {"title": head, "labels": labels, "speed": speed}


# ------------------------------------------------------------------------------ live viewer
class Playback:
    """A streamed animation running in a background thread (``Viewer.animate(stream=True)``)."""

    def __init__(self, target: Callable[[threading.Event], None]):
        self._stop = threading.Event()
        self.error: BaseException | None = None

        def run() -> None:
            try:
                target(self._stop)
            except BaseException as exc:  # reported by wait()
                self.error = exc

        self._thread = threading.Thread(target=run, name="underactuated-playback", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def stop(self) -> None:
        """Stop streaming (returns when the thread has ended)."""
        self._stop.set()
        self._thread.join()

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the end of the playback; True if it ended. Re-raises a streaming error."""
        self._thread.join(timeout)
        if self.error is not None:
            raise self.error
        return not self._thread.is_alive()


class Viewer:
    """A meshcat viewer on 127.0.0.1: ``show`` a configuration, ``animate`` a motion.

    Starting one launches a meshcat server process (web page and ZeroMQ socket on the loopback
    interface only, first free ports from 7000 and 6000). Open ``viewer.url`` in a browser, or
    call ``viewer.jupyter_cell()`` as the last line of a notebook cell. Nothing blocks; a
    server that stops answering raises ``ViewerError`` after ``timeout`` seconds.

    >>> with Viewer() as viewer:               # doctest: +SKIP
    ...     viewer.show(arm, q)
    ...     viewer.animate(result, speed=0.5)  # the browser plays it at half speed

    Args:
        timeout: seconds to wait for the server to start and for each reply.
        open: also open the page in the system's web browser.
    """

    def __init__(self, *, timeout: float = 30.0, open: bool = False):
        mc = _meshcat()
        if not (math.isfinite(timeout) and timeout > 0):
            raise ViewerError(f"timeout = {timeout}: must be a finite number of seconds > 0")
        self._proc, zmq_url, web_url, self._log = _start_server(timeout)
        try:
            self._window = _ServerWindow(zmq_url, web_url, timeout)
        except BaseException:
            _stop_server(self._proc, self._log)
            raise
        # runs on close(), on garbage collection and at interpreter exit
        self._finalizer = weakref.finalize(self, _stop_server, self._proc, self._log, self._window)
        self.vis = mc.Visualizer(window=self._window)
        self._scene: _Scene | None = None
        self._playback: Playback | None = None
        if open:
            import webbrowser

            webbrowser.open(self.url, new=2)

    # -------------------------------------------------------------------------- info
    @property
    def url(self) -> str:
        """The viewer's web page, ``http://127.0.0.1:PORT/static/``."""
        return self._window.web_url

    @property
    def zmq_url(self) -> str:
        """The server's ZeroMQ address, ``tcp://127.0.0.1:PORT``."""
        return self._window.zmq_url

    @property
    def pid(self) -> int:
        """Process id of the meshcat server."""
        return self._proc.pid

    @property
    def closed(self) -> bool:
        return not self._finalizer.alive

    def __repr__(self) -> str:
        return f"<Viewer {'closed' if self.closed else self.url}>"

    def _check(self) -> None:
        if self.closed:
            raise ViewerError("the viewer is closed")
        if self._proc.poll() is not None:
            raise ViewerError(f"the meshcat server exited (code {self._proc.returncode})")

    # -------------------------------------------------------------------------- drawing
    def _stop_playback(self) -> None:
        if self._playback is not None:
            self._playback.stop()
            self._playback = None

    def load(self, arm: Arm | None = None, *, scenario: Scenario | None = None,
             trajectory: Trajectory | None = None) -> Viewer:
        """Draw ``arm`` (or the scenario's arm, obstacles and path) afresh; return self."""
        self._check()
        self._stop_playback()
        task, _ = _task(None, arm, scenario)
        self.vis.set_animation(_meshcat().animation.Animation(), play=False)  # drop any old clip
        self._scene = _Scene(self.vis, task, trajectory)
        return self

    def show(self, arm_or_q: Arm | Sequence[float] | np.ndarray, q: Sequence[float] | np.ndarray | None = None,
             *, scenario: Scenario | None = None) -> Viewer:
        """Show a configuration: ``show(arm, q)``, or ``show(q)`` for the arm loaded last.

        Args:
            arm_or_q: an ``Arm`` (then ``q`` is required), or q itself.
            q: joint positions ``(n,)``, rad.
            scenario: also draw its obstacles and path (its arm is used when none is given).
        """
        from .model import Arm

        self._check()
        self._stop_playback()
        arm = arm_or_q if isinstance(arm_or_q, Arm) else None
        if arm is None:
            q = arm_or_q  # type: ignore[assignment]
        if q is None:
            raise ViewerError("show(arm, q): the configuration q is missing")
        if arm is None and scenario is None and self._scene is None:
            raise ViewerError("no arm loaded yet: call show(arm, q)")
        if (self._scene is None or (arm is not None and self._scene.arm is not arm)
                or (scenario is not None and self._scene.task.scenario is not scenario)):
            self.load(arm, scenario=scenario)
        scene = self._scene
        assert scene is not None
        qa = np.asarray(q, dtype=float)
        if qa.shape != (scene.arm.n,) or not np.all(np.isfinite(qa)):
            raise ViewerError(f"q must be {scene.arm.n} finite joint positions (rad), got {np.asarray(q).tolist()}")
        self.vis.set_animation(_meshcat().animation.Animation(), play=False)
        scene.place(qa)
        scene.show_psc(None)
        return self

    def animate(
        self,
        source: Result | Trajectory,
        speed: float = 1.0,
        *,
        arm: Arm | None = None,
        scenario: Scenario | None = None,
        controllers: PSCFamily | None = None,
        fps: float = 30.0,
        loop: bool = False,
        stream: bool = False,
    ) -> Playback | None:
        """Play a ``Result`` or a ``Trajectory`` (with ``arm=`` or ``scenario=``).

        By default the motion is sent once as a meshcat animation that the browser plays at
        ``speed`` times real time (with play/pause and a time slider under "Animations"); the
        call returns at once and gives None. ``stream=True`` sends each frame's poses from
        Python at ``fps`` in a background thread instead and returns its ``Playback``
        (``wait()``, ``stop()``); a page opened later then shows only the current pose.

        Args:
            source: the result or trajectory.
            speed: playback speed, 1 = real time, 0.5 = half speed.
            arm, scenario: what the trajectory belongs to (a ``Result`` knows its scenario).
            controllers: the PSC family the labels name (default: the scenario's, or the arm's
                default family: the regulated sets do not depend on the gains).
            fps: frames per second of playback.
            loop: repeat the animation (browser playback) until another one is sent.
            stream: stream from Python instead of browser playback.
        """
        self._check()
        self._stop_playback()
        task, tr = _task(source, arm, scenario, controllers)
        if tr is None:
            raise ViewerError("animate needs a Result or a Trajectory; use show(arm, q) for a still pose")
        scene = _Scene(self.vis, task, tr)
        self._scene = scene
        play, idx = scene.frames(tr, speed, fps)
        scene.place(tr.q[idx[0]])
        if not stream:
            scene.show_psc(None)
            anim = scene.animation(tr, speed, fps)
            self.vis.set_animation(anim, play=True, repetitions=10**9 if loop else 1)
            return None
        self.vis.set_animation(_meshcat().animation.Animation(), play=False)
        switches = scene.switches(tr, speed)

        def run(stop: threading.Event) -> None:
            start = time.monotonic()
            current = None
            for f, i in enumerate(idx):
                delay = start + play[f] - time.monotonic()
                if delay > 0 and stop.wait(delay):
                    return
                if stop.is_set() or self.closed:
                    return
                psc = [k for tp, k in switches if tp <= play[f] + 1e-9][-1]
                if psc != current:
                    scene.show_psc(psc)
                    current = psc
                scene.place(tr.q[i])

        self._playback = Playback(run)
        return self._playback

    # -------------------------------------------------------------------------- output
    def jupyter_cell(self, height: int = 400):
        """An IPython ``HTML`` iframe of the live viewer (the last expression of a cell)."""
        self._check()
        return self.vis.jupyter_cell(height=height)

    def static_html(self) -> str:
        """The server's current scene as meshcat's static HTML (no animation ordering fix;
        prefer the module's ``export_html`` for a motion)."""
        self._check()
        return self.vis.static_html()

    def close(self) -> None:
        """Stop any streaming, disconnect and stop the server (idempotent)."""
        if self._playback is not None:
            self._playback._stop.set()
            self._playback._thread.join(timeout=5)
            self._playback = None
        self._finalizer()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ------------------------------------------------------------------------------ functions
def show(arm: Arm, q: Sequence[float] | np.ndarray, *, viewer: Viewer | None = None,
         scenario: Scenario | None = None) -> Viewer:
    """Show ``arm`` at ``q`` in ``viewer`` (a new ``Viewer`` if None; close it when done)."""
    viewer = viewer or Viewer()
    return viewer.show(arm, q, scenario=scenario)


def animate(source: Result | Trajectory, speed: float = 1.0, *, viewer: Viewer | None = None,
            **kwargs: Any) -> Viewer:
    """Play ``source`` in ``viewer`` (a new ``Viewer`` if None); see ``Viewer.animate``."""
    viewer = viewer or Viewer()
    viewer.animate(source, speed, **kwargs)
    return viewer


def static_html(
    source: Result | Trajectory | None = None,
    scenario: Scenario | None = None,
    *,
    arm: Arm | None = None,
    controllers: PSCFamily | None = None,
    q: Sequence[float] | np.ndarray | None = None,
    speed: float = 1.0,
    fps: float = 30.0,
    loop: bool = False,
    title: str | None = None,
) -> str:
    """The text of a self-contained HTML page that plays ``source`` (or shows ``arm`` at ``q``).

    Args:
        source: a ``Result`` or a ``Trajectory`` (then ``scenario=`` or ``arm=``); None to show
            a still configuration ``q``.
        scenario: obstacles, path and PSCs to draw (a ``Result`` brings its own).
        arm: the arm, when there is no scenario.
        controllers: the PSC family the labels name (as in ``Viewer.animate``).
        q: configuration for a still page (default: the trajectory's first sample, or zeros).
        speed, fps, loop: playback as in ``Viewer.animate``.
        title: page title and caption (default: the scenario's name and the result's metrics).
    """
    mc = _meshcat()
    task, tr = _task(source, arm, scenario, controllers)
    if title is not None:
        task = _Task(task.arm, task.obstacles, task.path, task.controllers, title, task.scenario)
    window = _RecordingWindow(title=task.title or "underactuated")
    vis = mc.Visualizer(window=window)
    scene = _Scene(vis, task, tr)
    if tr is not None:
        _, idx = scene.frames(tr, speed, fps)
        scene.place(tr.q[idx[0]] if q is None else np.asarray(q, dtype=float))
        vis.set_animation(scene.animation(tr, speed, fps), play=True, repetitions=10**9 if loop else 1)
    else:
        qa = np.zeros(task.arm.n) if q is None else np.asarray(q, dtype=float)
        if qa.shape != (task.arm.n,):
            raise ViewerError(f"q must have {task.arm.n} entries, got {qa.shape}")
        scene.place(qa)
    window.caption = scene.caption(tr, speed)
    return vis.static_html()


def export_html(
    source: Result | Trajectory | None,
    path: str | Path,
    scenario: Scenario | None = None,
    **kwargs: Any,
) -> Path:
    """Write ``static_html(source, scenario, **kwargs)`` to ``path`` (folders are created).

    The file inlines meshcat's JavaScript (about 1 MB) and the animation; it needs no server
    and no network. Returns the path.
    """
    out = Path(path)
    text = static_html(source, scenario, **kwargs)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    return out


def html_cell(source: Result | Trajectory | None, scenario: Scenario | None = None, *, height: int = 400,
              **kwargs: Any):
    """An IPython ``HTML`` iframe holding ``static_html(...)``: works with no server, e.g.
    with a remote kernel or in a notebook saved with its outputs."""
    from IPython.display import HTML

    doc = static_html(source, scenario, **kwargs).replace("&", "&amp;").replace('"', "&quot;")
    return HTML(
        f'<div style="height: {int(height)}px; width: 100%; resize: both; overflow: hidden">'
        f'<iframe srcdoc="{doc}" style="width: 100%; height: 100%; border: none"></iframe></div>'
    )


def show_command(
    result_dir: str | Path,
    html: str | Path | None = None,
    *,
    speed: float = 1.0,
    hold: float | None = None,
    echo: Callable[[str], Any] = print,
) -> str:
    """The body of ``underactuated show RESULT_DIR [--html FILE]``; returns the line it echoed.

    With ``html``: writes the static animation of the saved result there (no server) and
    echoes ``wrote FILE``. Without: starts a viewer on 127.0.0.1, plays the result in a loop,
    echoes its URL at once, keeps the server for ``hold`` seconds (None: until Ctrl-C), then
    closes it.
    """
    from .results import load_result

    result = load_result(result_dir)
    if html is not None:
        out = export_html(result, html, speed=speed, loop=False)
        line = f"wrote {out}"
        echo(line)
        return line
    with Viewer() as viewer:
        viewer.animate(result, speed, loop=True)
        line = f"viewer: {viewer.url}  (Ctrl-C to stop)"
        echo(line)
        with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C ends the show, then the viewer closes
            if hold is None:
                while viewer._proc.poll() is None:
                    time.sleep(0.5)
            else:
                time.sleep(max(0.0, float(hold)))
    return line
