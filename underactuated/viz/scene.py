"""The drawing in meshcat (``Drawing``, of ``DrawingContent``): an arm, its task and its motion
under the ``ROOT`` node. (Not ``robot.collision.Scene``, the link-obstacle distances; the old
names ``Scene`` and ``SceneContent`` here stay aliases of ``Drawing`` and ``DrawingContent`` for
one release.)

What is drawn: the arm's URDF visuals (generated arms colour their joints: passive
``urdf.PASSIVE_RGBA`` red, active ``urdf.ACTIVE_RGBA`` blue; arms whose URDF does not are given
joint discs in those colours, and a URDF colour that contradicts the resolved split is
corrected); a green ring behind each joint that the active partly stable controller regulates,
and a text label naming that PSC, both switching with the trajectory's ``active`` indices; the
obstacles (dark grey; a 2-D box is drawn as a thin slab, while distances use the
``collision.PRISM_DEPTH`` prism); the desired tip path (black rods); the tip's trace (orange
line) and the tip (orange ball). The scene is centred on the motion and viewed along the plane
normal (planar arms) or from an oblique corner (spatial arms).
"""

from __future__ import annotations

import functools
import math
import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..exceptions import ViewerError
from ..robot.model import joint_axis
from ..robot.urdf import ACTIVE_RGBA, PASSIVE_RGBA
from .server import require_meshcat

if TYPE_CHECKING:
    from ..robot.collision import Obstacle
    from ..robot.model import Arm
    from ..scenario import Scenario
    from ..sim.controllers import PSCFamily
    from ..sim.simulate import Trajectory

#: The ``active`` index of samples where no PSC is in force (an optimal-control motion).
NO_PSC = -1
NO_PSC_LABEL = "no PSC: optimal-control feedback"
#: Ring behind each joint regulated by the active PSC.
REGULATED_RGBA = (0.10, 0.65, 0.25, 1.0)
OBSTACLE_RGBA = (0.30, 0.30, 0.33, 1.0)
PATH_RGBA = (0.0, 0.0, 0.0, 1.0)
TRACE_RGBA = (1.0, 0.50, 0.05, 1.0)
BACKGROUND_RGB = ((0.98, 0.98, 0.98), (0.86, 0.87, 0.89))  # top, bottom of the gradient

#: meshcat node under which everything is drawn.
ROOT = "underactuated"
#: Most frames an animation may have (11 min at 30 fps): each is a pose of every node, kept in
#: memory and in the page.
MAX_FRAMES = 20_000
_ROBOT = f"{ROOT}/robot"


def hex_color(rgba: Sequence[float]) -> int:
    """``0xRRGGBB`` of an RGB(A) colour with components in [0, 1] (truncated, as Pinocchio's
    loader does)."""
    r, g, b = (int(255 * float(c)) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def _material(rgba: Sequence[float]):
    opacity = float(rgba[3]) if len(rgba) > 3 else 1.0
    return require_meshcat().geometry.MeshPhongMaterial(
        color=hex_color(rgba), opacity=opacity, transparent=opacity < 1.0
    )


# ------------------------------------------------------------------------------ what is drawn


def check_playback(motion: float, speed: float = 1.0, fps: float = 30.0) -> None:
    """Refuse a playback of ``motion`` seconds at ``speed`` and ``fps`` that is not a finite
    number of frames or more than ``MAX_FRAMES`` (``ViewerError`` naming the speed that works)."""
    if not (math.isfinite(speed) and speed > 0):
        raise ViewerError(f"speed = {speed}: must be a finite number > 0 (1 = real time)")
    if not (math.isfinite(fps) and fps > 0):
        raise ViewerError(f"fps = {fps}: must be a finite number > 0")
    if motion / speed * fps + 1 > MAX_FRAMES:
        raise ViewerError(
            f"speed = {speed:g} at fps = {fps:g} plays {motion:g} s of motion in {motion / speed:g} s, "
            f"{motion / speed * fps:.3g} frames; at most {MAX_FRAMES} are made (viz.scene.MAX_FRAMES): use speed >= "
            f"{motion * fps / (MAX_FRAMES - 1):.3g} or a lower fps"
        )


@dataclass(frozen=True)
class DrawingContent:
    """What is drawn with the arm.

    Attributes:
        arm: the arm.
        obstacles: obstacles to draw.
        path: desired tip path, ``(P, 2)`` plane or ``(P, 3)`` world points, m; None for none.
        controllers: the PSC family the labels name (None: the arm's default family).
        title: page title and caption head.
        scenario: the scenario it all comes from, if any.
    """

    arm: Arm
    obstacles: tuple[Obstacle, ...] = ()
    path: np.ndarray | None = None
    controllers: PSCFamily | None = None
    title: str = ""
    scenario: Scenario | None = None

    def family(self) -> PSCFamily:
        """The PSC family the labels name: ``controllers``, else the arm's default family (the
        regulated sets do not depend on the gains)."""
        if self.controllers is not None:
            return self.controllers
        from ..sim.controllers import partly_stable_controllers

        return partly_stable_controllers(self.arm)


# ------------------------------------------------------------------------------ geometry helpers
def _y_to(axis: np.ndarray) -> np.ndarray:
    """Rotation ``(3, 3)`` turning +y (three.js cylinders) onto ``axis``."""
    return pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), axis).toRotationMatrix()


def _se3(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Homogeneous transform ``(4, 4)`` of rotation ``R (3, 3)`` and translation ``p (3,)``, m."""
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


def _regulates(family: Any, joint: int, psc: int) -> bool:
    """Whether PSC ``psc`` of ``family`` regulates ``joint`` (the viewer's rings; ``NO_PSC``: none)."""
    return psc != NO_PSC and joint in family[psc].regulated


def _text_object(text: str, size: float, font_px: int = 40):
    """A square meshcat plane ``size`` m wide showing ``text``."""
    mg = require_meshcat().geometry

    # meshcat's viewer draws "_text" textures on a canvas
    class _TextTexture(mg.Texture):  # type: ignore[name-defined]
        def lower(self, object_data):
            return {"uuid": self.uuid, "type": "_text", "text": text, "font_size": font_px, "font_face": "sans-serif"}

    class _Plane(mg.Geometry):  # type: ignore[name-defined]
        def lower(self, object_data):
            return {
                "uuid": self.uuid,
                "type": "PlaneGeometry",
                "width": size,
                "height": size,
                "widthSegments": 1,
                "heightSegments": 1,
            }

    material = mg.MeshBasicMaterial(map=_TextTexture(), transparent=True, color=0xFFFFFF)
    return mg.Mesh(_Plane(), material)


# ------------------------------------------------------------------------------ the drawing
class Drawing:
    """The meshcat nodes of one arm and its task under ``ROOT``, and their poses.

    Building one deletes ``ROOT`` and draws everything afresh in ``vis``.

    Args:
        vis: a ``meshcat.Visualizer`` (on a server or a ``RecordingWindow``).
        content: what to draw.
        trajectory: the motion to frame and trace; None for a still view.
    """

    def __init__(self, vis, content: DrawingContent, trajectory: Trajectory | None):
        from pinocchio.visualize import MeshcatVisualizer

        mg = require_meshcat().geometry
        self.vis, self.content = vis, content
        arm = content.arm
        self.arm = arm
        self.family = content.family()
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
            axis = joint_axis(arm.model, j)
            if axis is None:  # pragma: no cover - an Arm's joints are revolute
                raise ViewerError(f"joint {arm.joint_names[i]} has no fixed axis to draw")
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
                mg.Line(
                    mg.PointsGeometry(trace.T.astype(np.float32)),
                    mg.LineBasicMaterial(color=hex_color(TRACE_RGBA), linewidth=2),
                )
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
    def _tip_points(self, q: np.ndarray) -> np.ndarray:
        """World tip positions ``(S, 3)`` at ``q (S, n)``, m."""
        return self.arm.frame_positions(np.atleast_2d(q), [self.arm.tip_frame])[:, 0, :]

    def _draw_obstacles(self, r_disc: float) -> None:
        import coal
        from pinocchio.visualize.meshcat_visualizer import loadPrimitive

        for k, ob in enumerate(self.content.obstacles):
            geom = ob.geometry()
            if ob.shape == "box" and len(ob.size) == 2:
                geom = coal.Box(ob.size[0], ob.size[1], 2.0 * r_disc)  # a slab, not the 1 m prism
            placement = ob.placement(self.arm)
            obj = loadPrimitive(pin.GeometryObject(f"obstacle{k}", 0, 0, placement, geom))
            node = self.vis[f"{ROOT}/obstacles/{k}"]
            node.set_object(obj, _material(OBSTACLE_RGBA))
            node.set_transform(placement.homogeneous)

    def _draw_path(self, r_disc: float) -> None:
        mg = require_meshcat().geometry
        if self.content.path is None:
            return
        pts = self.arm.from_plane(self.content.path)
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
        """World bounding box ``(lo (3,), hi (3,))`` of the motion, obstacles and path, m."""
        arm = self.arm
        if trajectory is not None:
            idx = np.unique(np.linspace(0, len(trajectory.t) - 1, 60).round().astype(int))
            pts = self._points(trajectory.q[idx])
        elif arm.plane_frame is not None:  # a still view: the disc the arm can sweep around joint 1
            circle = np.array([[math.cos(a), math.sin(a)] for a in np.linspace(0, 2 * math.pi, 16)])
            pts = arm.from_plane(self.size * circle)
        else:  # ... or the ball
            base = arm.frame_positions(pin.neutral(arm.model))[0]
            pts = base + self.size * np.vstack([np.eye(3), -np.eye(3)])
        extra = [pts]
        for ob in self.content.obstacles:
            c = ob.placement(arm).translation
            r = max(ob.radius, 0.5 * max(ob.size, default=0.0), 0.5 * ob.length + ob.radius)
            extra.append(c + r * np.vstack([np.eye(3), -np.eye(3)]))
        if self.content.path is not None:
            extra.append(arm.from_plane(self.content.path))
        allpts = np.vstack(extra)
        if arm.plane_frame is not None:  # square the box in the plane frame (x, y and z) so labels fit
            local = arm.plane_coordinates(allpts)
            lo, hi = local.min(axis=0), local.max(axis=0)
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            allpts = arm.from_plane_coordinates(corners)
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
        """Unit vector ``(3,)`` from the scene centre to the camera."""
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
        """(node, world placement, mesh scale ``(3,)`` or None) of every moving node at ``q (n,)``."""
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
        """Pose every moving node at ``q (n,)``, rad."""
        for node, M, scale in self.poses(q):
            T = M.homogeneous
            if scale is not None:
                T = T @ np.diag([*scale, 1.0])
            self.vis[node].set_transform(T)

    def show_psc(self, index: int | None) -> None:
        """Show the label and rings of PSC ``index`` (None: hide them all)."""
        regulated = set() if index is None or index == NO_PSC else set(self.family[int(index)].regulated)
        for k, node in enumerate(self.label_nodes):
            self.vis[node].set_property("visible", k == index)
        for i, node in enumerate(self.ring_nodes):
            self.vis[node].set_property("visible", i in regulated)

    # -------------------------------------------------------------------------- animation
    def frames(self, tr: Trajectory, speed: float, fps: float) -> tuple[np.ndarray, np.ndarray]:
        """Playback times ``(F,)``, s, and the trajectory sample ``(F,)`` shown at each."""
        t = np.asarray(tr.t, dtype=float)
        check_playback(t[-1] - t[0], speed, fps)
        duration = (t[-1] - t[0]) / speed
        play = np.arange(0.0, duration + 1e-9, 1.0 / fps)
        if duration - play[-1] > 1e-9:
            play = np.append(play, duration)
        idx = np.clip(np.searchsorted(t, t[0] + play * speed - 1e-9), 0, len(t) - 1)
        return play, idx

    def switches(self, tr: Trajectory, speed: float) -> list[tuple[float, int]]:
        """(playback time s, PSC index) at the start and at every change of the active PSC."""
        active = np.asarray(tr.active, dtype=int)
        change = np.flatnonzero(np.diff(active)) + 1
        starts = np.concatenate([[0], change])
        t = np.asarray(tr.t, dtype=float)
        return [(float((t[i] - t[0]) / speed), int(active[i])) for i in starts]

    def animation(self, tr: Trajectory, speed: float, fps: float):
        """A meshcat ``Animation`` of the trajectory (poses, PSC labels and rings)."""
        anim_mod = require_meshcat().animation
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
            frames: list[float] = []
            values: list[bool] = []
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

        family = self.family
        for k, node in enumerate(self.label_nodes):
            visibility(node, functools.partial(operator.eq, k))
        for i, node in enumerate(self.ring_nodes):
            visibility(node, functools.partial(_regulates, family, i))
        return anim

    def caption(self, tr: Trajectory | None, speed: float) -> dict[str, Any]:
        """The static page's overlay (see ``recording.page_html``): title, legend, PSC labels."""
        labels = (
            []
            if tr is None
            else [
                [tp, f"active: {self.family[k]}" if k != NO_PSC else NO_PSC_LABEL] for tp, k in self.switches(tr, speed)
            ]
        )
        legend = "red joint: passive, blue: active, green ring: regulated by the active PSC"
        head = "\n".join(x for x in (self.content.title, legend) if x)
        return {"title": head, "labels": labels, "speed": speed}


#: Old names, kept for one release: the meshcat drawing was ``Scene``, like ``robot.collision.Scene``.
Scene = Drawing
SceneContent = DrawingContent
