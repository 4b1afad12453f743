"""The kernel's parameters: the chain (planar or spatial) and the geometry read from an ``Arm`` and a
``Scene``, their packed tables and the named tuples the compiled functions take.

Every table layout below is a compile-time constant of the kernel (numba freezes module globals
into the machine code): the columns of the joint table, the rows of the scratch arrays, the
result row and the segment-boundary record.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import FastPathUnavailable
from ..robot.collision import PRISM_DEPTH, Scene
from ..robot.model import Arm, joint_axis
from ..sim.controllers import PSCFamily

__all__ = [
    "ChainParams",
    "GeometryParams",
    "SpatialParams",
    "KernelChain",
    "KernelGrid",
    "KernelScene",
    "Recording",
    "chain_params",
    "geometry_params",
    "planar_chain",
    "spatial_chain",
]

# ---------------------------------------------------------------------------------- layouts
#: Obstacle kind codes (column 0 of the obstacle table).
KIND_SPHERE, KIND_CAPSULE, KIND_BOX = 0, 1, 2
#: Per-row result layout of the kernel (then final q (n) and final v (n)).
(RES_E, RES_TERM, RES_CLR, RES_DEV, RES_FERR, RES_DIV, RES_SING, RES_NSING, RES_NSAT, RES_STOP, NRES) = range(11)
#: Segment-boundary record layout after q (n) and v (n).
(REC_E, REC_CLR, REC_DEV, REC_NSING, REC_NSAT, REC_ALIVE, REC_STOP, REC_DIV, REC_SING, NREC) = range(10)
#: Columns of the joint table J (n, NJ).
(J_SIGN, J_OX, J_OY, J_MASS, J_CX, J_CY, J_IZZ, J_DAMP, J_FRIC, J_KP, J_KV, J_LIM, J_GQ, J_GV, J_WQ, J_WV, NJ) = range(
    17
)
#: Rows of the per-rollout scratch S (NS, n).
(
    S_CS,
    S_SN,
    S_PX,
    S_PY,
    S_WX,
    S_WY,
    S_H,
    S_PD,
    S_QDD,
    S_TAU,
    S_B,
    S_JC,
    S_HX,
    S_HY,
    S_AX,
    S_AY,
    S_RHS,
    S_X,
    S_D,
    S_ID,
    S_W,
    NS,
) = range(22)
#: Rows of the per-rollout state array X (NX, n).
(X_Q, X_V, X_QS, X_VS, X_V2, X_V3, X_V4, X_QN, X_VN, X_A1, X_A2, X_A3, X_A4, X_T1, NX) = range(15)
#: Columns of the spatial joint table T3 (n, NT): the joint frame's fixed rotation (9, row-major)
#: and translation (3) in its parent's frame, the unit axis in its own frame (3), the link's mass,
#: COM in the joint frame (3) and inertia about the COM in the joint frame (xx, xy, xz, yy, yz, zz).
T_R, T_P, T_A, T_M, T_C, T_I, NT = 0, 9, 12, 15, 16, 19, 25
#: Rows of the spatial scratch W (NW, n), world frame: each body's rotation (9, row-major), joint
#: origin P (3), joint axis Z (3), U = P × Z (3), first mass moment H = m c (3), rotational inertia
#: about the world origin (6: xx, xy, xz, yy, yz, zz) and its RNEA force (6: moment, force).
W_R, W_P, W_Z, W_U, W_H, W_IO, W_F, NW = 0, 9, 12, 15, 18, 21, 27, 33
#: Columns of the link table (n, NL): radius (< 0: no geometry), segment ends a, b (x, y, z):
#: planar chains: in-plane offsets from the joint and the absolute plane-normal coordinate;
#: spatial chains: in the joint frame.
NL = 7
#: Columns of the obstacle table (O, NO): kind, centre (3), radius, half extents (3), cos, sin.
NO = 10

# ---------------------------------------------------------------------------------- kernel inputs
#: The chain and its controllers as the compiled functions take them: the joint table ``J``
#: (n, NJ), in-plane gravity ``gx, gy`` (m/s²), the PSC table ``ctrl`` (C, 1 + n) int64 (per PSC:
#: collocated flag, regulated joints, free joints), the ``passive`` joints (p,) int64, the
#: singular test's ``tol``, ``stop_on_singular`` (policy "infeasible"), ``has_limit`` (torque
#: limits in J[:, J_LIM]) and the tip: ``tip_link`` (0-based joint) and its in-plane offset
#: ``tipx, tipy`` (m). A spatial chain (``spatial``) has its joint table ``T3`` (n, NT), gravity
#: ``gx, gy, gz`` and tip offset ``tipx, tipy, tipz`` in the world and joint frames; J then holds
#: only the joint-level columns (friction, gains, limits, goal, weights). Planar: ``T3`` (n, NT)
#: zeros, ``gz = tipz = 0``.
KernelChain = namedtuple(
    "KernelChain", "J gx gy ctrl passive tol stop_on_singular has_limit tip_link tipx tipy spatial T3 gz tipz"
)
#: What is measured besides E: the link table ``links`` (n, NL), the obstacle table ``obs``
#: (O, NO) and the desired tip path ``path`` (P, d) (P = 0: none), plane coordinates (d = 2) for
#: planar chains, world (d = 3) for spatial ones, m.
KernelScene = namedtuple("KernelScene", "links obs path")
#: The time grid: ``N`` RK4 steps of ``dt`` s; ``boundaries`` (K,) int64: the first step of each
#: gene's segment (boundaries[0] = 0).
KernelGrid = namedtuple("KernelGrid", "N dt boundaries")
#: A recorded rollout's buffers: ``q, v, tau`` (N+1, n), ``active`` (N+1,) int64, ``tip`` (N+1, d)
#: (d = 2 planar, 3 spatial).
Recording = namedtuple("Recording", "q v tau active tip")


# ---------------------------------------------------------------------------------- parameters
@dataclass(frozen=True, eq=False)
class ChainParams:
    """A planar revolute chain in the plane frame (package doc); SI units, shapes in brackets.

    Attributes:
        sign: orientation s_i of each joint axis along the plane normal (n,), ±1.
        offset: in-plane offset d_i of joint i from joint i−1 at q = 0 (n, 2), m (row 0 from
            the plane origin).
        mass: link masses (n,), kg.
        com: in-plane COM offset of each link from its joint at q = 0 (n, 2), m.
        izz: inertia about the axis through each COM (n,), kg m².
        gravity: in-plane gravity in the plane frame (2,), m/s².
        damping: viscous joint damping (n,), N m s/rad.
        friction: Coulomb joint friction (n,), N m.
        tip_link: 0-based joint index the tip frame is attached to.
        tip: in-plane tip offset from that joint at q = 0 (2,), m.
        axial: plane-normal coordinate of each joint origin (n,), m (for geometry only).
    """

    sign: np.ndarray
    offset: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    izz: np.ndarray
    gravity: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    tip_link: int
    tip: np.ndarray
    axial: np.ndarray

    @property
    def n(self) -> int:
        return int(self.mass.shape[0])


@dataclass(frozen=True, eq=False)
class GeometryParams:
    """Link capsules and obstacles packed for the kernel: in the plane frame for a planar chain,
    links in their joint frames and obstacles in the world for a spatial one (``spatial``).

    Attributes:
        links: per link (n, 7): capsule radius (< 0 for a link without collision geometry),
            segment ends a and b: planar, (x, y) in-plane offsets from the joint at q = 0 and the
            absolute plane-normal coordinate z; spatial, (x, y, z) in the joint frame; m.
        obstacles: per obstacle (O, 10): kind (0 circle/sphere, 1 capsule, 2 box), centre in
            plane (or world) coordinates (3), radius, half extents (capsule: half-length first)
            (3), and cos, sin of the angle about the plane normal (or the world z); m, rad.
        spatial: the frames of a spatial chain (``spatial_chain``), else of a planar one.
    """

    links: np.ndarray
    obstacles: np.ndarray
    spatial: bool = False

    @property
    def kinds(self) -> np.ndarray:
        return self.obstacles[:, 0].astype(np.int64)


@dataclass(frozen=True, eq=False)
class SpatialParams:
    """A serial chain of revolute joints with any placements and axes; SI units, world frame.

    Attributes:
        rotation: fixed rotation of joint i's frame in its parent's frame at q = 0 (n, 3, 3).
        offset: translation of joint i's frame in its parent's frame (n, 3), m (row 0: in the world).
        axis: unit joint axis in the joint's own frame (n, 3).
        mass: link masses (n,), kg.
        com: COM of each link in its joint frame (n, 3), m.
        inertia: inertia of each link about its COM in the joint frame (n, 3, 3), kg m².
        gravity: gravity in the world (3,), m/s².
        damping: viscous joint damping (n,), N m s/rad.
        friction: Coulomb joint friction (n,), N m.
        tip_link: 0-based joint index the tip frame is attached to.
        tip: tip offset in that joint's frame (3,), m.
    """

    rotation: np.ndarray
    offset: np.ndarray
    axis: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    tip_link: int
    tip: np.ndarray

    @property
    def n(self) -> int:
        return int(self.mass.shape[0])


def _neutral_placements(model: Any) -> list[Any]:
    """World placements of the joint frames at q = 0 from ``model.jointPlacements``."""
    import pinocchio as pin

    oMi = [pin.SE3.Identity()]
    for j in range(1, model.njoints):
        oMi.append(oMi[model.parents[j]] * model.jointPlacements[j])
    return oMi


def planar_chain(arm: Arm) -> ChainParams:
    """The planar-chain parameters of ``arm``, read from its Pinocchio model.

    Raises:
        FastPathUnavailable: the arm is not a serial chain of revolute joints with parallel axes.
    """
    model = arm.model
    n = arm.n
    if not arm.planar or arm.plane_frame is None:
        raise FastPathUnavailable(f"{arm.name}: the joint axes are not parallel (a spatial arm)")
    _check_serial(arm)
    R_F = np.asarray(arm.plane_frame.rotation)
    z = R_F[:, 2]
    oMi = _neutral_placements(model)
    to_plane = arm.plane_coordinates

    sign = np.empty(n)
    origin = np.empty((n, 3))
    mass = np.empty(n)
    com = np.empty((n, 2))
    izz = np.empty(n)
    for i in range(n):
        j = i + 1
        local = joint_axis(model, j)
        if local is None:
            raise FastPathUnavailable(f"{arm.name}: joint {model.names[j]} has no fixed revolute axis")
        axis = np.asarray(oMi[j].rotation) @ local
        c = float(z @ axis)
        if abs(abs(c) - 1.0) > 1e-9:
            raise FastPathUnavailable(f"{arm.name}: joint {model.names[j]}'s axis is not normal to the plane")
        sign[i] = 1.0 if c > 0 else -1.0
        origin[i] = to_plane(oMi[j].translation)
        inertia = model.inertias[j]
        mass[i] = float(inertia.mass)
        com[i] = to_plane(oMi[j].act(np.asarray(inertia.lever)))[:2] - origin[i, :2]
        n_local = np.asarray(oMi[j].rotation).T @ z
        izz[i] = float(n_local @ np.asarray(inertia.inertia) @ n_local)
    offset = np.empty((n, 2))
    offset[0] = origin[0, :2]
    offset[1:] = origin[1:, :2] - origin[:-1, :2]
    gravity = (R_F.T @ np.asarray(model.gravity.linear, dtype=float))[:2]
    parent, frame = _tip_frame(arm)
    tip = to_plane(oMi[parent].act(np.asarray(frame.placement.translation)))[:2] - origin[parent - 1, :2]
    return ChainParams(
        sign=sign,
        offset=offset,
        mass=mass,
        com=com,
        izz=izz,
        gravity=gravity,
        damping=np.array(arm.damping, dtype=float),
        friction=np.array(arm.friction, dtype=float),
        tip_link=parent - 1,
        tip=tip,
        axial=origin[:, 2].copy(),
    )


def _tip_frame(arm: Arm) -> tuple[int, Any]:
    """The tip frame's parent joint (1-based) and the frame.

    Raises:
        FastPathUnavailable: the tip is not on a moving link.
    """
    frame = arm.model.frames[arm.model.getFrameId(arm.tip_frame)]
    parent = int(getattr(frame, "parentJoint", getattr(frame, "parent", 0)))
    if parent < 1:
        raise FastPathUnavailable(f"{arm.name}: the tip frame {arm.tip_frame!r} is not on a moving link")
    return parent, frame


def _check_serial(arm: Arm) -> None:
    model, n = arm.model, arm.n
    if model.nq != n or model.nv != n or model.njoints != n + 1:
        raise FastPathUnavailable(f"{arm.name}: not a chain of n 1-DoF joints (nq {model.nq}, nv {model.nv})")
    for j in range(1, n + 1):
        if model.parents[j] != j - 1:
            raise FastPathUnavailable(f"{arm.name}: joint {model.names[j]} is not the child of the previous one")
        if model.nqs[j] != 1 or model.nvs[j] != 1:
            raise FastPathUnavailable(f"{arm.name}: joint {model.names[j]} is not a 1-DoF revolute joint")


def spatial_chain(arm: Arm) -> SpatialParams:
    """The spatial-chain parameters of ``arm`` (any revolute serial chain), read from its
    Pinocchio model.

    Raises:
        FastPathUnavailable: the arm is not a serial chain of revolute joints with fixed axes.
    """
    model, n = arm.model, arm.n
    _check_serial(arm)
    rotation = np.empty((n, 3, 3))
    offset = np.empty((n, 3))
    axis = np.empty((n, 3))
    mass = np.empty(n)
    com = np.empty((n, 3))
    inertia = np.empty((n, 3, 3))
    for i in range(n):
        j = i + 1
        local = joint_axis(model, j)
        if local is None:
            raise FastPathUnavailable(
                f"{arm.name}: joint {model.names[j]} ({model.joints[j].shortname()}) is not "
                "a revolute joint with a fixed axis"
            )
        place = model.jointPlacements[j]
        rotation[i] = np.asarray(place.rotation)
        offset[i] = np.asarray(place.translation)
        axis[i] = local
        inert = model.inertias[j]
        mass[i] = float(inert.mass)
        com[i] = np.asarray(inert.lever)
        inertia[i] = np.asarray(inert.inertia)
    parent, frame = _tip_frame(arm)
    return SpatialParams(
        rotation=rotation,
        offset=offset,
        axis=axis,
        mass=mass,
        com=com,
        inertia=inertia,
        gravity=np.asarray(model.gravity.linear, dtype=float).copy(),
        damping=np.array(arm.damping, dtype=float),
        friction=np.array(arm.friction, dtype=float),
        tip_link=parent - 1,
        tip=np.asarray(frame.placement.translation, dtype=float).copy(),
    )


def chain_params(arm: Arm) -> ChainParams | SpatialParams:
    """The kernel's chain of ``arm``: ``planar_chain`` for planar arms, else ``spatial_chain``."""
    return planar_chain(arm) if arm.planar and arm.plane_frame is not None else spatial_chain(arm)


def geometry_params(arm: Arm, scene: Scene | None) -> GeometryParams:
    """Link capsules and obstacles of ``scene``: in the plane frame for planar arms; for spatial
    arms the links in their joint frames and the obstacles in the world (their angle turns them
    about the world z axis, as ``Obstacle.placement`` does).

    Raises:
        FastPathUnavailable: a link with collision geometry is not one capsule, or an obstacle
            shape is not a circle, sphere, capsule or box.
    """
    n = arm.n
    obstacles = () if scene is None else tuple(scene.obstacles)
    links = np.zeros((n, NL))
    links[:, 0] = -1.0
    obs = np.zeros((len(obstacles), NO))
    spatial = arm.plane_frame is None
    if not obstacles:
        return GeometryParams(links, obs, spatial)
    assert scene is not None  # obstacles come with their scene
    if scene.arm is not arm:
        raise FastPathUnavailable("the scene was built for another Arm object")
    planar = not spatial
    to_plane = arm.plane_coordinates if planar else (lambda x: np.asarray(x, dtype=float))
    oMi = _neutral_placements(arm.model) if planar else []
    for i in range(n):
        cap = scene.capsules[i]
        if cap is None:
            if any(o.parentJoint == i + 1 for o in arm.collision_model.geometryObjects):
                raise FastPathUnavailable(
                    f"{arm.name}: link {i + 1}'s collision geometry is not one capsule (a cylinder with "
                    "two end spheres of its radius); the kernel models capsule links only"
                )
            continue  # no geometry: the link has no collision pair in the Scene either
        r, a, b = cap
        if not planar:
            links[i] = (float(r), *np.asarray(a, dtype=float), *np.asarray(b, dtype=float))
            continue
        origin = to_plane(np.asarray(oMi[i + 1].translation))
        links[i, 0] = float(r)
        for col, end in ((1, a), (4, b)):
            pt = to_plane(oMi[i + 1].act(np.asarray(end, dtype=float)))
            links[i, col : col + 2] = pt[:2] - origin[:2]
            links[i, col + 2] = pt[2]
    for k, ob in enumerate(obstacles):
        place = ob.placement(arm)
        obs[k, 1:4] = to_plane(np.asarray(place.translation))
        obs[k, 8:10] = (math.cos(ob.angle), math.sin(ob.angle))
        if ob.shape in ("circle", "sphere"):
            obs[k, 0], obs[k, 4] = KIND_SPHERE, ob.radius
        elif ob.shape == "capsule":
            obs[k, 0], obs[k, 4], obs[k, 5] = KIND_CAPSULE, ob.radius, 0.5 * ob.length
        elif ob.shape == "box":
            sx, sy, *rest = ob.size
            obs[k, 0] = KIND_BOX
            obs[k, 5:8] = (0.5 * sx, 0.5 * sy, 0.5 * (rest[0] if rest else PRISM_DEPTH))
        else:
            raise FastPathUnavailable(f"obstacle shape {ob.shape!r} is not modelled by the kernel")
    return GeometryParams(links, obs, spatial)


# ---------------------------------------------------------------------------------- packing
def joint_table(
    chain: ChainParams | SpatialParams,
    family: PSCFamily | None = None,
    goal: np.ndarray | None = None,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """The kernel's joint table J (n, NJ): the chain (planar columns zero for a spatial chain),
    the PSC gains and torque limits, the goal and the weights W (zero where not given)."""
    n = chain.n
    J = np.zeros((n, NJ))
    if isinstance(chain, ChainParams):
        J[:, J_SIGN] = chain.sign
        J[:, J_OX : J_OY + 1] = chain.offset
        J[:, J_MASS] = chain.mass
        J[:, J_CX : J_CY + 1] = chain.com
        J[:, J_IZZ] = chain.izz
    J[:, J_DAMP] = chain.damping
    J[:, J_FRIC] = chain.friction
    if family is not None:
        J[:, J_KP] = family.kp
        J[:, J_KV] = family.kv
        if family.torque_limit is not None:
            J[:, J_LIM] = family.torque_limit
    if goal is not None:
        J[:, J_GQ] = goal[:n]
        J[:, J_GV] = goal[n:]
    if weights is not None:
        J[:, J_WQ] = weights[:n]
        J[:, J_WV] = weights[n:]
    return J


def gain_tables(family: PSCFamily) -> tuple[np.ndarray, np.ndarray]:
    """The family's own PD gains as per-PSC tables ``(KP, KV)``, each (1, C, n): the same gains
    for every PSC, the layout of a ``task.Schedule`` of one row."""
    C, n = len(family), family.arm.n
    KP = np.ascontiguousarray(np.broadcast_to(np.asarray(family.kp, dtype=float), (1, C, n)))
    KV = np.ascontiguousarray(np.broadcast_to(np.asarray(family.kv, dtype=float), (1, C, n)))
    return KP, KV


def controller_table(family: PSCFamily) -> np.ndarray:
    """The PSC table (C, 1 + n) int64: per PSC its collocated flag, regulated and free joints."""
    return np.array([[int(c.collocated), *c.regulated, *c.free] for c in family], dtype=np.int64)


def spatial_table(chain: SpatialParams) -> np.ndarray:
    """The spatial joint table T3 (n, NT) of ``chain``."""
    T = np.zeros((chain.n, NT))
    T[:, T_R : T_R + 9] = chain.rotation.reshape(chain.n, 9)
    T[:, T_P : T_P + 3] = chain.offset
    T[:, T_A : T_A + 3] = chain.axis
    T[:, T_M] = chain.mass
    T[:, T_C : T_C + 3] = chain.com
    I3 = chain.inertia
    T[:, T_I : T_I + 6] = np.stack(
        [I3[:, 0, 0], I3[:, 0, 1], I3[:, 0, 2], I3[:, 1, 1], I3[:, 1, 2], I3[:, 2, 2]], axis=1
    )
    return T


def kernel_chain(
    chain: ChainParams | SpatialParams,
    J: np.ndarray,
    ctrl: np.ndarray,
    passive: np.ndarray,
    tol: float,
    stop_on_singular: bool = False,
    has_limit: bool = False,
) -> KernelChain:
    """The ``KernelChain`` of ``chain`` with the joint table ``J`` and the PSC table ``ctrl``."""
    if isinstance(chain, SpatialParams):
        spatial, T3 = True, spatial_table(chain)
    else:
        spatial, T3 = False, np.zeros((chain.n, NT))
    g = np.zeros(3)
    g[: chain.gravity.shape[0]] = chain.gravity
    tip = np.zeros(3)
    tip[: chain.tip.shape[0]] = chain.tip
    return KernelChain(
        np.ascontiguousarray(J, dtype=float),
        float(g[0]),
        float(g[1]),
        np.ascontiguousarray(ctrl, dtype=np.int64),
        np.ascontiguousarray(passive, dtype=np.int64),
        float(tol),
        bool(stop_on_singular),
        bool(has_limit),
        int(chain.tip_link),
        float(tip[0]),
        float(tip[1]),
        spatial,
        np.ascontiguousarray(T3),
        float(g[2]),
        float(tip[2]),
    )


def probe_chain(chain: ChainParams | SpatialParams) -> KernelChain:
    """A ``KernelChain`` of ``chain`` with a dummy collocated controller (last joint passive, zero
    gains): enough to evaluate M, h, distances and the tip."""
    n = chain.n
    ctrl = np.array([[1, *range(n)]], dtype=np.int64)
    return kernel_chain(chain, joint_table(chain), ctrl, np.array([n - 1], dtype=np.int64), 1e-2)


def kernel_scene(
    geometry: GeometryParams | None, n: int, path: np.ndarray | None = None, spatial: bool = False
) -> KernelScene:
    """The ``KernelScene`` of ``geometry`` (None: no obstacles) and the tip ``path`` (P, d) or None
    (d = 2 plane points for a planar chain, 3 world points for a spatial one: ``spatial``).

    Raises:
        ValueError: ``geometry`` or ``path`` is of the other kind of chain (the compiled code
            would read the wrong frames or past the path's columns).
    Arrays are private writable C-contiguous copies (one compiled signature for every caller)."""
    if geometry is not None and geometry.spatial != spatial:
        raise ValueError(
            f"the geometry is a {'spatial' if geometry.spatial else 'planar'} chain's; the chain is "
            f"{'spatial' if spatial else 'planar'}"
        )
    if path is not None and np.shape(path)[-1] != (3 if spatial else 2):
        raise ValueError(
            f"a {'spatial' if spatial else 'planar'} chain's path is (P, {3 if spatial else 2}), "
            f"got shape {np.shape(path)}"
        )
    links = np.zeros((n, NL)) if geometry is None else np.array(geometry.links, dtype=float, order="C")
    obs = np.zeros((0, NO)) if geometry is None else np.array(geometry.obstacles, dtype=float, order="C")
    pts = np.zeros((0, 3)) if path is None else np.array(path, dtype=float, order="C")
    return KernelScene(links, obs, pts)


def segment_boundaries(N: int, K: int) -> np.ndarray:
    """The first step of each of K segments of N steps (K,) int64 (step i has gene (i K) // N)."""
    seg = (np.arange(N + 1) * K) // N
    return np.searchsorted(seg, np.arange(K), side="left").astype(np.int64)
