"""Link–obstacle signed distances through coal (via Pinocchio's GeometryModel).

Obstacles are primitives given in plane coordinates for planar arms (x, y in the plane of
motion; see ``Arm.to_plane``) or world coordinates otherwise:

- ``circle`` / ``sphere``: centre and radius. A circle in the plane is a coal sphere centred in
  the plane, which gives the same distance to links whose shapes are centred in the plane.
- ``box``: centre, full extents ``size`` (2 values: a prism through the plane; or 3), ``angle``
  about the plane normal, rad.
- ``capsule``: centre, ``radius``, ``length`` of its axis, ``angle`` of the axis in the plane.

A link whose URDF collision elements are one cylinder and two end spheres of its radius (the
generator's convention) is measured as one exact coal capsule; other links use their
collision geometry as it is (the link's distance is the minimum over its elements).
Signed distance: negative inside (penetration depth), from coal's distance query.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..exceptions import ScenarioError
from .model import Arm
from .spec import LENGTH_BOUNDS

SHAPES = ("circle", "sphere", "box", "capsule")
#: Thickness (m) of the prism that a 2-D box becomes across the plane of motion.
PRISM_DEPTH = 1.0
#: Accuracy of coal's box distances, m: coal answers boxes by GJK/EPA with its default
#: tolerances (measured: within 4e-7 m of the exact distance apart, ~1e-16 m overlapping).
COAL_BOX_TOLERANCE = 1e-6
#: Largest obstacle coordinate and extent, m (``spec.LENGTH_BOUNDS``: the scale at which coal's
#: distances keep their sub-millimetre digits, as for the links).
OBSTACLE_MAX = LENGTH_BOUNDS[1]


@dataclass(frozen=True)
class Obstacle:
    """A primitive obstacle (see module doc); lengths in m, angle in rad."""

    shape: str
    center: tuple[float, ...]
    radius: float = 0.0
    size: tuple[float, ...] = ()
    length: float = 0.0
    angle: float = 0.0

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ScenarioError(f"obstacle shape {self.shape!r}; allowed: {', '.join(SHAPES)}")
        c = tuple(float(x) for x in np.atleast_1d(self.center))
        if len(c) not in (2, 3) or not all(math.isfinite(x) for x in c):
            raise ScenarioError(f"obstacle center {self.center!r} must be 2 or 3 finite numbers (m)")
        object.__setattr__(self, "center", c)
        object.__setattr__(
            self, "size", tuple(float(x) for x in np.atleast_1d(self.size)) if len(np.atleast_1d(self.size)) else ()
        )
        if self.shape in ("circle", "sphere", "capsule") and not (math.isfinite(self.radius) and self.radius > 0):
            raise ScenarioError(f"{self.shape} obstacle radius = {self.radius}: must be > 0 (m)")
        if self.shape == "capsule" and not (math.isfinite(self.length) and self.length > 0):
            raise ScenarioError(f"capsule obstacle length = {self.length}: must be > 0 (m)")
        if self.shape == "box" and (
            len(self.size) not in (2, 3) or not all(s > 0 and math.isfinite(s) for s in self.size)
        ):
            raise ScenarioError(f"box obstacle size = {self.size!r}: 2 or 3 extents, each > 0 (m)")
        if not math.isfinite(self.angle):
            raise ScenarioError(f"obstacle angle = {self.angle}: must be finite (rad)")
        for key, values in (("center", c), ("radius", (self.radius,)), ("length", (self.length,)), ("size", self.size)):
            if any(abs(x) > OBSTACLE_MAX for x in values):
                raise ScenarioError(
                    f"obstacle {key} = {getattr(self, key)!r}: each value must be within "
                    f"±{OBSTACLE_MAX:g} m (beyond it coal's distances lose their digits)"
                )

    def __repr__(self) -> str:
        d = self.to_dict()
        rest = ", ".join(f"{k}={tuple(v) if isinstance(v, list) else v!r}" for k, v in d.items() if k != "shape")
        return f"Obstacle({self.shape!r}, {rest})"

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Obstacle:
        known = {"shape", "center", "radius", "size", "length", "angle"}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ScenarioError(f"unknown obstacle keys {unknown}; allowed: {sorted(known)}")
        if "shape" not in d or "center" not in d:
            raise ScenarioError(f"an obstacle needs 'shape' and 'center', got {dict(d)}")
        return cls(**dict(d))

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"shape": self.shape, "center": list(self.center)}
        if self.shape in ("circle", "sphere", "capsule"):
            out["radius"] = self.radius
        if self.shape == "box":
            out["size"] = list(self.size)
        if self.shape == "capsule":
            out["length"] = self.length
        if self.shape in ("box", "capsule"):
            out["angle"] = self.angle
        return out

    def geometry(self) -> coal.CollisionGeometry:
        if self.shape in ("circle", "sphere"):
            return coal.Sphere(self.radius)
        if self.shape == "capsule":
            return coal.Capsule(self.radius, self.length)
        sx, sy, *rest = self.size
        return coal.Box(sx, sy, rest[0] if rest else PRISM_DEPTH)

    def placement(self, arm: Arm) -> pin.SE3:
        """World placement of the obstacle's shape."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        if self.shape == "capsule":  # coal capsules lie along z: turn z onto the in-plane axis
            Rz = Rz @ np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
        center = np.array(self.center)
        if len(center) == 2:
            if arm.plane_frame is None:
                raise ScenarioError(f"obstacle center {self.center} is 2-D but the arm is not planar: give x, y, z")
            center = arm.from_plane(center)
        R = Rz if arm.plane_frame is None else arm.plane_frame.rotation @ Rz
        return pin.SE3(R, center)


def _link_capsule(objs: list[pin.GeometryObject]) -> pin.GeometryObject | None:
    """One exact capsule for a link drawn as cylinder + two end spheres, else None."""
    cyl = [o for o in objs if isinstance(o.geometry, coal.Cylinder)]
    sph = [o for o in objs if isinstance(o.geometry, coal.Sphere)]
    if len(objs) != 3 or len(cyl) != 1 or len(sph) != 2:
        return None
    c = cyl[0]
    r, half = c.geometry.radius, c.geometry.halfLength
    axis = c.placement.rotation[:, 2]
    ends = [c.placement.translation + half * axis, c.placement.translation - half * axis]
    for s in sph:
        if abs(s.geometry.radius - r) > 1e-12 or min(np.linalg.norm(s.placement.translation - e) for e in ends) > 1e-9:
            return None
    return pin.GeometryObject(f"{c.name}_capsule", c.parentJoint, c.parentFrame, c.placement, coal.Capsule(r, 2 * half))


@dataclass(frozen=True, eq=False)
class Scene:
    """The arm's link shapes and the obstacles, with one collision pair per (link, obstacle).

    Attributes:
        arm: the arm.
        obstacles: the obstacles.
        model: Pinocchio GeometryModel holding links (on their joints) and obstacles (on the
            universe), with the link–obstacle pairs.
        pair_link: link index (0-based joint index) of each pair ``(n_pairs,)``.
        pair_obstacle: obstacle index of each pair ``(n_pairs,)``.
        capsules: per link, (radius, segment start, segment end in the joint frame) when the link
            is one capsule, else None; used by compiled fast paths.
    """

    arm: Arm
    obstacles: tuple[Obstacle, ...]
    model: pin.GeometryModel
    pair_link: np.ndarray
    pair_obstacle: np.ndarray
    capsules: tuple[tuple[float, np.ndarray, np.ndarray] | None, ...]

    @classmethod
    def build(cls, arm: Arm, obstacles: Sequence[Obstacle]) -> Scene:
        gm = pin.GeometryModel()
        links: list[list[int]] = [[] for _ in range(arm.n)]
        capsules: list[tuple[float, np.ndarray, np.ndarray] | None] = []
        for j in range(1, arm.n + 1):
            objs = [o for o in arm.collision_model.geometryObjects if o.parentJoint == j]
            cap = _link_capsule(objs)
            if cap is not None:
                objs = [cap]
                g = cap.geometry
                axis = cap.placement.rotation[:, 2] * g.halfLength
                capsules.append((g.radius, cap.placement.translation - axis, cap.placement.translation + axis))
            else:
                capsules.append(None)
            for o in objs:
                links[j - 1].append(gm.addGeometryObject(pin.GeometryObject(o)))
        obstacle_ids = []
        for k, ob in enumerate(obstacles):
            obj = pin.GeometryObject(f"obstacle{k}", 0, 0, ob.placement(arm), ob.geometry())
            obstacle_ids.append(gm.addGeometryObject(obj))
        pair_link, pair_obs = [], []
        for i, ids in enumerate(links):
            for gid in ids:
                for k, oid in enumerate(obstacle_ids):
                    gm.addCollisionPair(pin.CollisionPair(gid, oid))
                    pair_link.append(i)
                    pair_obs.append(k)
        return cls(
            arm,
            tuple(obstacles),
            gm,
            np.array(pair_link, dtype=np.intp),
            np.array(pair_obs, dtype=np.intp),
            tuple(capsules),
        )

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Signed link–obstacle distances ``(M, n_links, n_obstacles)`` for states ``q (M, n)``, m."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        n_links, n_obstacles = self.arm.n, len(self.obstacles)
        out = np.full((q.shape[0], n_links, n_obstacles), np.inf)
        if n_obstacles == 0:
            return out
        gdata = self.model.createData()
        for req in gdata.distanceRequests:
            req.enable_signed_distance = True
        model, data = self.arm.model, self.arm.model.createData()
        results = gdata.distanceResults
        flat = np.empty(len(self.pair_link))
        for m, qm in enumerate(q):
            pin.computeDistances(model, data, self.model, gdata, qm)
            for k in range(flat.size):
                flat[k] = results[k].min_distance
            np.minimum.at(out[m], (self.pair_link, self.pair_obstacle), flat)
        return out

    def clearance(self, q: np.ndarray) -> np.ndarray:
        """Minimum signed distance over links and obstacles per state ``(M,)``, m (inf if none)."""
        return self.distances(q).min(axis=(1, 2)) if self.obstacles else np.full(np.atleast_2d(q).shape[0], np.inf)


def path_deviation(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point to a polyline.

    Args:
        points: ``(..., d)`` positions, m.
        path: ``(P, d)`` polyline vertices (P ≥ 2), m.

    Returns:
        ``(...)`` distances, m.
    """
    pts = np.asarray(points, dtype=float)
    a, b = path[:-1], path[1:]
    ab = b - a
    denom = np.maximum(np.einsum("sd,sd->s", ab, ab), 1e-300)
    rel = pts[..., None, :] - a
    t = np.clip(np.einsum("...sd,sd->...s", rel, ab) / denom, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(pts[..., None, :] - closest, axis=-1).min(axis=-1)
