"""Compiled rollouts for planar revolute chains: a numba kernel proven equal to Pinocchio and coal.

This is a fast path, not a second truth. ``planar_chain(arm)`` reads the chain's parameters from
the ``Arm``'s Pinocchio model (joint placements, link inertias, gravity, joint friction) and
``CompiledBackend`` checks, when it is built, that the kernel's M(q), h(q, v) and tip position
equal Pinocchio's at random states (and the link–obstacle distances equal coal's); it refuses
with ``FastPathUnavailable(reason)`` otherwise, and for anything it does not model (a spatial
arm, non-capsule links near obstacles, unknown obstacle shapes).

The model (all in the plane frame ``arm.plane_frame``, z along the joint axes). With s_i = ±1 the
orientation of joint i's axis along z, body i turns by θ_i = Σ_{k≤i} s_k q_k. At q = 0, d_i is
the in-plane offset of joint i's origin from joint i−1's (d_1 from the plane origin), c_i the
in-plane COM offset of link i from its joint, m_i its mass and I_i its inertia about the axis
through the COM. Axial offsets, products of inertia and the out-of-plane part of gravity do not
enter the joint-space dynamics of a planar chain (they only load the bearings), so any arm whose
axes are parallel is a planar chain.

- M(q): planar composite-rigid-body algorithm, M_ij = s_i s_j [J_j + (P_j − P_i)·H_j] (i ≤ j),
  with J_j, H_j the second and first mass moments of links j..n about joint j (O(n²) entries,
  O(n) recursion).
- h(q, v): planar recursive Newton–Euler with zero acceleration (gravity as a base acceleration),
  plus joint friction D v + F sign(v) as in ``Arm.bias``.
- The PSC law and its singular test are ``PSCFamily.accelerations``'s (σ_min(M[P,U]) <
  singular_tol · σ_min(M[P,P]); |M[p,u]| < singular_tol · M[p,p] for one passive joint,
  symmetric Jacobi eigenvalues of p×p matrices otherwise), with the collocated fallback; the
  constructor checks the kernel's q̈ and singular flags against ``PSCFamily.accelerations``.
- τ = M q̈ + h, τ_P = 0, optional saturation; the physics q̈ = M⁻¹(τ − h) by LDLᵀ (equal to
  the PSC's q̈ up to rounding when nothing saturates, as ABA's is in the Pinocchio path).
- RK4, gene of step i = genes[(i K) // N], divergence bound and stop rules: ``simulate._rollout``.
- Objective sums in the same loop: E over samples 1..N, the terminal term, the minimum signed
  link–obstacle distance and the maximum tip–path distance over samples 0..N (frozen samples
  after a stop repeat the last state, as in the Pinocchio path).

Distances (links are the capsules of ``Scene.capsules``; obstacles as in ``collision.Obstacle``):
circles/spheres and capsules are exact closed forms (equal to coal to ~1e-15 m); boxes use an
exact segment–box distance when apart and the exact separating-axis penetration depth when
overlapping (coal answers boxes with GJK/EPA; they agree to ``BOX_TOLERANCE``).

``CompiledBackend`` also saves work across calls (``reuse=True``): duplicate rows are scored once,
sequences already scored come from a cache, and a new sequence resumes from the cached
segment-boundary state of its longest already simulated prefix. Results are bit-identical with
``reuse=False`` (each rollout is independent; a resumed rollout continues the exact partial sums).

Measured agreement (tests/test_fast.py): M and h within ~1e-16 relative of Pinocchio for random
planar arms n = 2..10; distances within ~5e-16 m of coal for circles, spheres and capsules
(inside and outside), boxes within 4e-7 m (coal's GJK) apart and ~1e-16 m overlapping; whole
rollouts (q, v, τ) within ~1e-14 of ``simulate`` for non-diverging sequences. Speed (paper arm,
2 cores): about 1,800 rollouts/s, ~1,000× the per-individual Pinocchio loop; a 100 × 300 GA run
in about 8 s with ``reuse``; see ``underactuated.bench``. The first call compiles for ~30 s;
``cache=True`` keeps the machine code (``__pycache__`` or ``NUMBA_CACHE_DIR``) for later runs.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .collision import PRISM_DEPTH, Scene
from .controllers import PSCFamily
from .exceptions import UnderactuatedError
from .model import Arm
from .simulate import DIVERGENCE_BOUND, Trajectory, check_inputs, time_grid

try:  # numba is an optional accelerator: without it the compiled path reports itself unavailable
    from numba import get_num_threads, njit, prange

    _NUMBA_MISSING: str | None = None
except ImportError as _exc:  # pragma: no cover - exercised only without numba
    _NUMBA_MISSING = f"numba is not installed ({_exc}); install it with `pip install numba`"

    def njit(*args: Any, **kwargs: Any) -> Any:
        if args and callable(args[0]):
            return args[0]
        return lambda f: f

    prange = range

    def get_num_threads() -> int:
        return 1

__all__ = [
    "BOX_TOLERANCE",
    "DISTANCE_TOLERANCE",
    "DYNAMICS_TOLERANCE",
    "ChainParams",
    "CompiledBackend",
    "FastPathUnavailable",
    "GeometryParams",
    "chain_dynamics",
    "chain_geometry",
    "compiled_available",
    "geometry_params",
    "planar_chain",
    "warmup",
]

#: Agreement required between the kernel's M, h, tip and Pinocchio's (relative to max(1, |·|)).
DYNAMICS_TOLERANCE = 1e-10
#: Agreement of circle/sphere/capsule distances with coal checked at construction, m.
DISTANCE_TOLERANCE = 1e-9
#: Agreement of box distances with coal, m: coal answers boxes by GJK/EPA with its default
#: tolerances (measured: ≤ 4e-7 m apart, ~1e-16 m overlapping); the kernel is exact.
BOX_TOLERANCE = 1e-6
#: Obstacle kind codes of the kernel.
_SPHERE, _CAPSULE, _BOX = 0, 1, 2
#: Per-row result layout of the kernel (then final q (n) and final v (n)).
_E, _TERM, _CLR, _DEV, _FERR, _DIV, _SING, _NSING, _NSAT, _STOP, _NRES = range(11)
#: Segment-boundary record layout after q (n) and v (n).
_R_E, _R_CLR, _R_DEV, _R_NSING, _R_NSAT, _R_ALIVE, _R_STOP, _R_DIV, _R_SING, _NREC = range(10)


class FastPathUnavailable(UnderactuatedError):
    """The compiled kernel cannot model this arm or scene; ``reason`` says why."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(f"compiled fast path unavailable: {reason}")


# ---------------------------------------------------------------------------------- parameters
@dataclass(frozen=True, eq=False)
class ChainParams:
    """A planar revolute chain in the plane frame (module doc); SI units, shapes in brackets.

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
    """Link capsules and obstacles in the plane frame, packed for the kernel.

    Attributes:
        links: per link (n, 7): capsule radius (< 0 for a link without collision geometry),
            segment ends a and b as (x, y) in-plane offsets from the joint at q = 0 and the
            absolute plane-normal coordinate z, m.
        obstacles: per obstacle (O, 10): kind (0 circle/sphere, 1 capsule, 2 box), centre in
            plane coordinates (3), radius, half extents (capsule: half-length first) (3), and
            cos, sin of the angle about the plane normal; m, rad.
    """

    links: np.ndarray
    obstacles: np.ndarray

    @property
    def kinds(self) -> np.ndarray:
        return self.obstacles[:, 0].astype(np.int64)


def _axis_local(joint: Any) -> np.ndarray | None:
    kind = joint.shortname()
    local = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
             "JointModelRZ": (0.0, 0.0, 1.0)}.get(kind)
    if local is not None:
        return np.array(local)
    inner = joint.extract()
    if hasattr(inner, "axis"):
        a = np.asarray(inner.axis, dtype=float)
        return a / np.linalg.norm(a)
    return None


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
    if model.nq != n or model.nv != n or model.njoints != n + 1:
        raise FastPathUnavailable(f"{arm.name}: not a chain of n 1-DoF joints (nq {model.nq}, nv {model.nv})")
    for j in range(1, n + 1):
        if model.parents[j] != j - 1:
            raise FastPathUnavailable(f"{arm.name}: joint {model.names[j]} is not the child of the previous one")
        if model.nqs[j] != 1 or model.nvs[j] != 1:
            raise FastPathUnavailable(f"{arm.name}: joint {model.names[j]} is not a 1-DoF revolute joint")
    R_F = np.asarray(arm.plane_frame.rotation)
    p_F = np.asarray(arm.plane_frame.translation)
    z = R_F[:, 2]
    oMi = _neutral_placements(model)

    def to_plane(p: np.ndarray) -> np.ndarray:
        return R_F.T @ (np.asarray(p, dtype=float) - p_F)

    sign = np.empty(n)
    origin = np.empty((n, 3))
    mass = np.empty(n)
    com = np.empty((n, 2))
    izz = np.empty(n)
    for i in range(n):
        j = i + 1
        local = _axis_local(model.joints[j])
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
    fid = model.getFrameId(arm.tip_frame)
    frame = model.frames[fid]
    parent = int(getattr(frame, "parentJoint", getattr(frame, "parent", 0)))
    if parent < 1:
        raise FastPathUnavailable(f"{arm.name}: the tip frame {arm.tip_frame!r} is not on a moving link")
    tip = to_plane(oMi[parent].act(np.asarray(frame.placement.translation)))[:2] - origin[parent - 1, :2]
    return ChainParams(
        sign=sign, offset=offset, mass=mass, com=com, izz=izz, gravity=gravity,
        damping=np.array(arm.damping, dtype=float), friction=np.array(arm.friction, dtype=float),
        tip_link=parent - 1, tip=tip, axial=origin[:, 2].copy(),
    )


def geometry_params(arm: Arm, scene: Scene | None) -> GeometryParams:
    """Link capsules and obstacles of ``scene`` in the plane frame.

    Raises:
        FastPathUnavailable: the arm is not planar, a link with collision geometry is not one
            capsule, or an obstacle shape is not a circle, sphere, capsule or box.
    """
    n = arm.n
    obstacles = () if scene is None else tuple(scene.obstacles)
    links = np.zeros((n, _NL))
    links[:, 0] = -1.0
    obs = np.zeros((len(obstacles), _NO))
    if not obstacles:
        return GeometryParams(links, obs)
    if arm.plane_frame is None:
        raise FastPathUnavailable(f"{arm.name}: the joint axes are not parallel (a spatial arm)")
    if scene.arm is not arm:
        raise FastPathUnavailable("the scene was built for another Arm object")
    R_F = np.asarray(arm.plane_frame.rotation)
    p_F = np.asarray(arm.plane_frame.translation)
    oMi = _neutral_placements(arm.model)
    for i in range(n):
        cap = scene.capsules[i]
        if cap is None:
            if any(o.parentJoint == i + 1 for o in arm.collision_model.geometryObjects):
                raise FastPathUnavailable(
                    f"{arm.name}: link {i + 1}'s collision geometry is not one capsule (a cylinder with "
                    "two end spheres of its radius); the kernel models capsule links only")
            continue  # no geometry: the link has no collision pair in the Scene either
        r, a, b = cap
        origin = R_F.T @ (np.asarray(oMi[i + 1].translation) - p_F)
        links[i, 0] = float(r)
        for col, end in ((1, a), (4, b)):
            pt = R_F.T @ (oMi[i + 1].act(np.asarray(end, dtype=float)) - p_F)
            links[i, col:col + 2] = pt[:2] - origin[:2]
            links[i, col + 2] = pt[2]
    for k, ob in enumerate(obstacles):
        place = ob.placement(arm)
        obs[k, 1:4] = R_F.T @ (np.asarray(place.translation) - p_F)
        obs[k, 8:10] = (math.cos(ob.angle), math.sin(ob.angle))
        if ob.shape in ("circle", "sphere"):
            obs[k, 0], obs[k, 4] = _SPHERE, ob.radius
        elif ob.shape == "capsule":
            obs[k, 0], obs[k, 4], obs[k, 5] = _CAPSULE, ob.radius, 0.5 * ob.length
        elif ob.shape == "box":
            sx, sy, *rest = ob.size
            obs[k, 0] = _BOX
            obs[k, 5:8] = (0.5 * sx, 0.5 * sy, 0.5 * (rest[0] if rest else PRISM_DEPTH))
        else:
            raise FastPathUnavailable(f"obstacle shape {ob.shape!r} is not modelled by the kernel")
    return GeometryParams(links, obs)


def _joint_table(chain: ChainParams, family: PSCFamily | None = None, goal: np.ndarray | None = None,
                 weights: np.ndarray | None = None) -> np.ndarray:
    """The kernel's joint table J (n, _NJ)."""
    n = chain.n
    J = np.zeros((n, _NJ))
    J[:, _J_SIGN] = chain.sign
    J[:, _J_OX:_J_OY + 1] = chain.offset
    J[:, _J_MASS] = chain.mass
    J[:, _J_CX:_J_CY + 1] = chain.com
    J[:, _J_IZZ] = chain.izz
    J[:, _J_DAMP] = chain.damping
    J[:, _J_FRIC] = chain.friction
    if family is not None:
        J[:, _J_KP] = family.kp
        J[:, _J_KV] = family.kv
        if family.torque_limit is not None:
            J[:, _J_LIM] = family.torque_limit
    if goal is not None:
        J[:, _J_GQ] = goal[:n]
        J[:, _J_GV] = goal[n:]
    if weights is not None:
        J[:, _J_WQ] = weights[:n]
        J[:, _J_WV] = weights[n:]
    return J


def _probe_chain(chain: ChainParams, geometry: GeometryParams | None, q: np.ndarray,
                 v: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """``_probe`` with a dummy collocated controller (last joint passive, zero gains)."""
    q = np.ascontiguousarray(np.atleast_2d(q), dtype=float)
    v = np.zeros_like(q) if v is None else np.ascontiguousarray(np.atleast_2d(v), dtype=float)
    n = chain.n
    ctrl = np.array([[1, *range(n)]], dtype=np.int64)
    links = np.zeros((n, _NL)) if geometry is None else geometry.links
    obs = np.zeros((0, _NO)) if geometry is None else geometry.obstacles
    return _probe(q, v, np.zeros(q.shape[0], dtype=np.int64), _joint_table(chain), float(chain.gravity[0]),
                  float(chain.gravity[1]), ctrl, np.array([n - 1], dtype=np.int64), 1e-2, False, links, obs,
                  int(chain.tip_link), float(chain.tip[0]), float(chain.tip[1]))


def chain_dynamics(chain: ChainParams, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's M (B, n, n) and h (B, n) at states q, v (B, n) (kg m², N m)."""
    M, h, *_ = _probe_chain(chain, None, q, v)
    return M, h


def chain_geometry(chain: ChainParams, geometry: GeometryParams, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's min signed link–obstacle distance (B,) (inf without obstacles) and tip
    position (B, 2) in plane coordinates at states q (B, n), m."""
    out = _probe_chain(chain, geometry, q)
    return out[6], out[7]


# ---------------------------------------------------------------------------------- kernel: layout
# Speed notes. A stage of a 3-link arm is a few hundred floating-point operations, so call
# overhead matters: the pieces of a stage are inlined into the rollout loop (numba
# ``inline="always"``: several times faster than calls that pass arrays, at the price of a longer
# first compilation, which ``cache=True`` pays once), and parameters travel as a few packed arrays.
#: Columns of the joint table J (n, _NJ).
(_J_SIGN, _J_OX, _J_OY, _J_MASS, _J_CX, _J_CY, _J_IZZ, _J_DAMP, _J_FRIC, _J_KP, _J_KV, _J_LIM,
 _J_GQ, _J_GV, _J_WQ, _J_WV, _NJ) = range(17)
#: Rows of the per-rollout scratch S (_NS, n).
(_S_CS, _S_SN, _S_PX, _S_PY, _S_WX, _S_WY, _S_H, _S_PD, _S_QDD, _S_TAU, _S_B, _S_JC, _S_HX, _S_HY,
 _S_AX, _S_AY, _S_RHS, _S_X, _S_D, _S_ID, _S_W, _NS) = range(22)
#: Rows of the per-rollout state array X (_NX, n).
(_X_Q, _X_V, _X_QS, _X_VS, _X_V2, _X_V3, _X_V4, _X_QN, _X_VN, _X_A1, _X_A2, _X_A3, _X_A4, _X_T1,
 _NX) = range(15)
#: Columns of the link table (n, 7): radius (< 0: no geometry), segment ends a, b (x, y, z).
_NL = 7
#: Columns of the obstacle table (O, 10): kind, centre (3), radius, half extents (3), cos, sin.
_NO = 10


# ---------------------------------------------------------------------------------- kernel: dynamics
@njit(cache=True, inline="always")
def _kinematics(q, J, S):
    """Absolute link angles (cos, sin), joint positions P and world COM offsets into S."""
    n = q.shape[0]
    th = 0.0
    px = J[0, _J_OX]
    py = J[0, _J_OY]
    for i in range(n):
        if i > 0:
            c0 = S[_S_CS, i - 1]
            s0 = S[_S_SN, i - 1]
            px = px + (c0 * J[i, _J_OX] - s0 * J[i, _J_OY])
            py = py + (s0 * J[i, _J_OX] + c0 * J[i, _J_OY])
        th = th + J[i, _J_SIGN] * q[i]
        c = math.cos(th)
        s = math.sin(th)
        S[_S_CS, i] = c
        S[_S_SN, i] = s
        S[_S_PX, i] = px
        S[_S_PY, i] = py
        S[_S_WX, i] = c * J[i, _J_CX] - s * J[i, _J_CY]
        S[_S_WY, i] = s * J[i, _J_CX] + c * J[i, _J_CY]


@njit(cache=True, inline="always")
def _mass_matrix(J, S, M):
    """Planar CRBA: M (n, n) from the kinematics in S."""
    n = J.shape[0]
    mc = 0.0
    hx = 0.0
    hy = 0.0
    jc = 0.0
    for j in range(n - 1, -1, -1):
        if j < n - 1:
            rx = S[_S_PX, j + 1] - S[_S_PX, j]
            ry = S[_S_PY, j + 1] - S[_S_PY, j]
            jc = jc + 2.0 * (rx * hx + ry * hy) + mc * (rx * rx + ry * ry)
            hx = hx + mc * rx
            hy = hy + mc * ry
        m = J[j, _J_MASS]
        wx = S[_S_WX, j]
        wy = S[_S_WY, j]
        jc = jc + (J[j, _J_IZZ] + m * (wx * wx + wy * wy))
        hx = hx + m * wx
        hy = hy + m * wy
        mc = mc + m
        S[_S_JC, j] = jc
        S[_S_HX, j] = hx
        S[_S_HY, j] = hy
    for j in range(n):
        sj = J[j, _J_SIGN]
        pjx = S[_S_PX, j]
        pjy = S[_S_PY, j]
        jc = S[_S_JC, j]
        hx = S[_S_HX, j]
        hy = S[_S_HY, j]
        for i in range(j + 1):
            val = J[i, _J_SIGN] * sj * (jc + (pjx - S[_S_PX, i]) * hx + (pjy - S[_S_PY, i]) * hy)
            M[i, j] = val
            M[j, i] = val


@njit(cache=True, inline="always")
def _bias(J, gx, gy, v, S):
    """Planar RNEA with zero acceleration plus joint friction: h into S[_S_H]."""
    n = J.shape[0]
    w = 0.0
    ax = -gx
    ay = -gy
    for i in range(n):
        w = w + J[i, _J_SIGN] * v[i]
        w2 = w * w
        S[_S_AX, i] = ax - w2 * S[_S_WX, i]
        S[_S_AY, i] = ay - w2 * S[_S_WY, i]
        if i < n - 1:
            ax = ax - w2 * (S[_S_PX, i + 1] - S[_S_PX, i])
            ay = ay - w2 * (S[_S_PY, i + 1] - S[_S_PY, i])
    fx = 0.0
    fy = 0.0
    nz = 0.0
    for i in range(n - 1, -1, -1):
        m = J[i, _J_MASS]
        gxi = m * S[_S_AX, i]
        gyi = m * S[_S_AY, i]
        if i < n - 1:
            nz = nz + ((S[_S_PX, i + 1] - S[_S_PX, i]) * fy - (S[_S_PY, i + 1] - S[_S_PY, i]) * fx)
        nz = nz + (S[_S_WX, i] * gyi - S[_S_WY, i] * gxi)
        fx = fx + gxi
        fy = fy + gyi
        vi = v[i]
        sg = 1.0 if vi > 0.0 else (-1.0 if vi < 0.0 else (0.0 if vi == 0.0 else vi))
        S[_S_H, i] = J[i, _J_SIGN] * nz + (J[i, _J_DAMP] * vi + J[i, _J_FRIC] * sg)


@njit(cache=True, inline="always")
def _ldl_solve(M, L, S):
    """x = M⁻¹ b for symmetric positive definite M by LDLᵀ: b from S[_S_B] into S[_S_QDD]
    (L: scratch; a non-positive pivot gives NaN, which the divergence test catches)."""
    n = M.shape[0]
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d = d - L[j, k] * S[_S_W, k]
        S[_S_D, j] = d
        inv = 1.0 / d if d > 0.0 else math.nan
        S[_S_ID, j] = inv
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s = s - L[i, k] * (L[j, k] * S[_S_D, k])
            L[i, j] = s * inv
        if j + 1 < n:  # W[k] = L[j+1, k] D[k] for the next pivot
            for k in range(j + 1):
                S[_S_W, k] = L[j + 1, k] * S[_S_D, k]
    for i in range(n):
        s = S[_S_B, i]
        for k in range(i):
            s = s - L[i, k] * S[_S_QDD, k]
        S[_S_QDD, i] = s
    for i in range(n - 1, -1, -1):
        s = S[_S_QDD, i] * S[_S_ID, i]
        for k in range(i + 1, n):
            s = s - L[k, i] * S[_S_QDD, k]
        S[_S_QDD, i] = s


@njit(cache=True, inline="always")
def _gauss_solve(A, S):
    """x = A⁻¹ b (p×p, partial pivoting): b from S[_S_RHS] into S[_S_X] (A, b are overwritten)."""
    p = A.shape[0]
    if p == 1:
        S[_S_X, 0] = S[_S_RHS, 0] / A[0, 0]
        return
    for k in range(p):
        piv = k
        big = abs(A[k, k])
        for i in range(k + 1, p):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                piv = i
        if piv != k:
            for j in range(p):
                tmp = A[k, j]
                A[k, j] = A[piv, j]
                A[piv, j] = tmp
            tmp = S[_S_RHS, k]
            S[_S_RHS, k] = S[_S_RHS, piv]
            S[_S_RHS, piv] = tmp
        for i in range(k + 1, p):
            f = A[i, k] / A[k, k]
            for j in range(k, p):
                A[i, j] = A[i, j] - f * A[k, j]
            S[_S_RHS, i] = S[_S_RHS, i] - f * S[_S_RHS, k]
    for i in range(p - 1, -1, -1):
        s = S[_S_RHS, i]
        for j in range(i + 1, p):
            s = s - A[i, j] * S[_S_X, j]
        S[_S_X, i] = s / A[i, i]


@njit(cache=True, inline="always")
def _sym_eig_extremes(G):
    """(λ_min, λ_max) of a symmetric matrix by cyclic Jacobi rotations (G is overwritten)."""
    p = G.shape[0]
    for _sweep in range(100):
        off = 0.0
        scale = 0.0
        for i in range(p):
            scale = scale + G[i, i] * G[i, i]
            for j in range(i + 1, p):
                off = off + G[i, j] * G[i, j]
        if not (off > 1e-32 * scale):
            break
        for i in range(p - 1):
            for j in range(i + 1, p):
                if G[i, j] == 0.0:
                    continue
                theta = (G[j, j] - G[i, i]) / (2.0 * G[i, j])
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(p):
                    a = G[k, i]
                    b = G[k, j]
                    G[k, i] = c * a - s * b
                    G[k, j] = s * a + c * b
                for k in range(p):
                    a = G[i, k]
                    b = G[j, k]
                    G[i, k] = c * a - s * b
                    G[j, k] = s * a + c * b
    lo = G[0, 0]
    hi = G[0, 0]
    for i in range(1, p):
        lo = min(lo, G[i, i])
        hi = max(hi, G[i, i])
    return lo, hi


@njit(cache=True, inline="always")
def _singular(c, M, passive, ctrl, tol, A, G):
    """The singular test of ``PSCFamily.accelerations`` for PSC c at M:
    σ_min(M[P,U]) < tol · σ_min(M[P,P]) (|M[p,u]| < tol · M[p,p] for one passive joint).
    A, G: p×p scratch."""
    n = M.shape[0]
    p = passive.shape[0]
    m = n - p
    if p == 1:
        r = passive[0]
        return abs(M[r, ctrl[c, 1 + m]]) < tol * M[r, r]
    for a in range(p):
        for b in range(p):
            A[a, b] = M[passive[a], ctrl[c, 1 + m + b]]
    smin = 0.0
    ref = 0.0
    for which in range(2):  # one Jacobi call site (inlined once)
        for a in range(p):
            for b in range(p):
                if which == 0:  # AᵀA: σ_min(A)² = λ_min(AᵀA)
                    s2 = 0.0
                    for k in range(p):
                        s2 = s2 + A[k, a] * A[k, b]
                    G[a, b] = s2
                else:  # M[P,P] is positive definite: σ_min = λ_min
                    G[a, b] = M[passive[a], passive[b]]
        lo, _hi = _sym_eig_extremes(G)
        if which == 0:
            smin = math.sqrt(lo) if lo > 0.0 else 0.0
        else:
            ref = lo
    return smin < tol * ref


@njit(cache=True, inline="always")
def _psc(c, q, v, J, M, passive, ctrl, A, S):
    """The PSC c's q̈ into S[_S_QDD] (S[_S_H] holds h): the regulated joints' PD law, the free
    joints from the passive rows M[P,U] q̈_U = −h_P − M[P,S] q̈_S."""
    n = q.shape[0]
    p = passive.shape[0]
    m = n - p
    for j in range(n):
        S[_S_PD, j] = J[j, _J_KP] * (J[j, _J_GQ] - q[j]) + J[j, _J_KV] * (0.0 - v[j])
    for a in range(p):
        for b in range(p):
            A[a, b] = M[passive[a], ctrl[c, 1 + m + b]]
    for k in range(m):
        r = ctrl[c, 1 + k]
        S[_S_QDD, r] = S[_S_PD, r]
    for a in range(p):
        s2 = 0.0
        for k in range(m):
            r = ctrl[c, 1 + k]
            s2 = s2 + M[passive[a], r] * S[_S_PD, r]
        S[_S_RHS, a] = -S[_S_H, passive[a]] - s2
    _gauss_solve(A, S)
    for b in range(p):
        S[_S_QDD, ctrl[c, 1 + m + b]] = S[_S_X, b]


@njit(cache=True, inline="always")
def _torque_and_forward(J, M, L, passive, has_limit, S):
    """τ = M q̈ + h, τ_P = 0, saturation; the physics' q̈ = M⁻¹(τ − h) into S[_S_QDD].
    Returns whether a limit clipped τ (τ is left in S[_S_TAU])."""
    n = M.shape[0]
    for i in range(n):
        s2 = 0.0
        for j in range(n):
            s2 = s2 + M[i, j] * S[_S_QDD, j]
        S[_S_TAU, i] = s2 + S[_S_H, i]
    for a in range(passive.shape[0]):
        S[_S_TAU, passive[a]] = 0.0
    saturated = False
    if has_limit:
        for i in range(n):
            t = S[_S_TAU, i]
            lim = J[i, _J_LIM]
            t2 = min(max(t, -lim), lim)
            if t2 != t:
                saturated = True
            S[_S_TAU, i] = t2
    for i in range(n):
        S[_S_B, i] = S[_S_TAU, i] - S[_S_H, i]
    _ldl_solve(M, L, S)
    return saturated


# ---------------------------------------------------------------------------------- kernel: geometry
@njit(cache=True, inline="always")
def _seg_seg_dist(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
    """Distance between segments [p1, q1] and [p2, q2] in 3-D (Ericson, closest points)."""
    d1x = q1x - p1x
    d1y = q1y - p1y
    d1z = q1z - p1z
    d2x = q2x - p2x
    d2y = q2y - p2y
    d2z = q2z - p2z
    rx = p1x - p2x
    ry = p1y - p2y
    rz = p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-300
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            if denom > 1e-14 * a * e:
                s = min(max((b * f - c * e) / denom, 0.0), 1.0)
            else:
                s = 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    dx = (p1x + d1x * s) - (p2x + d2x * t)
    dy = (p1y + d1y * s) - (p2y + d2y * t)
    dz = (p1z + d1z * s) - (p2z + d2z * t)
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always")
def _point_seg_dist(px, py, pz, ax, ay, az, bx, by, bz):
    dx = bx - ax
    dy = by - ay
    dz = bz - az
    dd = dx * dx + dy * dy + dz * dz
    t = 0.0
    if dd > 0.0:
        t = min(max(((px - ax) * dx + (py - ay) * dy + (pz - az) * dz) / dd, 0.0), 1.0)
    ex = px - (ax + t * dx)
    ey = py - (ay + t * dy)
    ez = pz - (az + t * dz)
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True)
def _seg_seg_dist_call(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
    return _seg_seg_dist(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z)


@njit(cache=True)
def _point_box_dist(px, py, pz, hx, hy, hz):
    dx = max(abs(px) - hx, 0.0)
    dy = max(abs(py) - hy, 0.0)
    dz = max(abs(pz) - hz, 0.0)
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def _slab(a, d, h, t0, t1):
    """Clip the parameter interval [t0, t1] of a + t d to the slab |x| <= h (Liang–Barsky)."""
    if d == 0.0:
        if abs(a) > h:
            return 1.0, 0.0
        return t0, t1
    u = (-h - a) / d
    w = (h - a) / d
    if u > w:
        u, w = w, u
    return max(t0, u), min(t1, w)


@njit(cache=True)
def _sat_overlap(L0, L1, L2, ax, ay, az, bx, by, bz, hx, hy, hz):
    """Overlap of the segment's and the box's projections on the unit axis L."""
    rb = hx * abs(L0) + hy * abs(L1) + hz * abs(L2)
    pa = ax * L0 + ay * L1 + az * L2
    pb = bx * L0 + by * L1 + bz * L2
    return min(max(pa, pb) + rb, rb - min(pa, pb))


@njit(cache=True)
def _seg_box_signed(ax, ay, az, bx, by, bz, hx, hy, hz):
    """Signed distance between the segment [a, b] (box coordinates) and the box
    [−hx, hx] × [−hy, hy] × [−hz, hz]: distance when apart, −(penetration depth) when not."""
    dx = bx - ax
    dy = by - ay
    dz = bz - az
    t0, t1 = _slab(ax, dx, hx, 0.0, 1.0)
    t0, t1 = _slab(ay, dy, hy, t0, t1)
    t0, t1 = _slab(az, dz, hz, t0, t1)
    if t0 > t1:  # apart: the closest points involve an end of the segment or an edge of the box
        best = min(_point_box_dist(ax, ay, az, hx, hy, hz), _point_box_dist(bx, by, bz, hx, hy, hz))
        for i1 in range(2):
            s1 = 2.0 * i1 - 1.0
            for i2 in range(2):
                s2 = 2.0 * i2 - 1.0
                best = min(best, _seg_seg_dist_call(ax, ay, az, bx, by, bz,
                                               -hx, s1 * hy, s2 * hz, hx, s1 * hy, s2 * hz))
                best = min(best, _seg_seg_dist_call(ax, ay, az, bx, by, bz,
                                               s1 * hx, -hy, s2 * hz, s1 * hx, hy, s2 * hz))
                best = min(best, _seg_seg_dist_call(ax, ay, az, bx, by, bz,
                                               s1 * hx, s2 * hy, -hz, s1 * hx, s2 * hy, hz))
        return best
    # overlapping: penetration depth = least overlap over the separating axes (the box's face
    # normals and the cross products of the segment with the box's edges)
    depth = _sat_overlap(1.0, 0.0, 0.0, ax, ay, az, bx, by, bz, hx, hy, hz)
    depth = min(depth, _sat_overlap(0.0, 1.0, 0.0, ax, ay, az, bx, by, bz, hx, hy, hz))
    depth = min(depth, _sat_overlap(0.0, 0.0, 1.0, ax, ay, az, bx, by, bz, hx, hy, hz))
    length = abs(dx) + abs(dy) + abs(dz)
    for k in range(3):  # d × e_k
        if k == 0:
            L0, L1, L2 = 0.0, dz, -dy
        elif k == 1:
            L0, L1, L2 = -dz, 0.0, dx
        else:
            L0, L1, L2 = dy, -dx, 0.0
        norm = math.sqrt(L0 * L0 + L1 * L1 + L2 * L2)
        if norm <= 1e-12 * length:
            continue
        depth = min(depth, _sat_overlap(L0 / norm, L1 / norm, L2 / norm, ax, ay, az, bx, by, bz, hx, hy, hz))
    return -depth


@njit(cache=True, inline="always")
def _clearance(S, links, obs):
    """Minimum signed link–obstacle distance at the configuration whose kinematics are in S."""
    n = links.shape[0]
    best = math.inf
    for i in range(n):
        r = links[i, 0]
        if r < 0.0:
            continue
        c = S[_S_CS, i]
        s = S[_S_SN, i]
        px = S[_S_PX, i]
        py = S[_S_PY, i]
        ax = px + (c * links[i, 1] - s * links[i, 2])
        ay = py + (s * links[i, 1] + c * links[i, 2])
        az = links[i, 3]
        bx = px + (c * links[i, 4] - s * links[i, 5])
        by = py + (s * links[i, 4] + c * links[i, 5])
        bz = links[i, 6]
        for k in range(obs.shape[0]):
            kind = int(obs[k, 0])
            ox = obs[k, 1]
            oy = obs[k, 2]
            oz = obs[k, 3]
            if kind == _SPHERE:
                dist = _point_seg_dist(ox, oy, oz, ax, ay, az, bx, by, bz) - r - obs[k, 4]
            elif kind == _CAPSULE:
                hl = obs[k, 5]
                ca = obs[k, 8]
                sa = obs[k, 9]
                dist = _seg_seg_dist(ax, ay, az, bx, by, bz, ox - hl * ca, oy - hl * sa, oz,
                                     ox + hl * ca, oy + hl * sa, oz) - r - obs[k, 4]
            else:  # box: the segment in box coordinates (a rotation about the plane normal)
                ca = obs[k, 8]
                sa = obs[k, 9]
                ux = ax - ox
                uy = ay - oy
                wx = bx - ox
                wy = by - oy
                dist = _seg_box_signed(ca * ux + sa * uy, -sa * ux + ca * uy, az - oz,
                                       ca * wx + sa * wy, -sa * wx + ca * wy, bz - oz,
                                       obs[k, 5], obs[k, 6], obs[k, 7]) - r
            if dist < best:
                best = dist
    return best


@njit(cache=True, inline="always")
def _tip(S, tip_link, tipx, tipy):
    c = S[_S_CS, tip_link]
    s = S[_S_SN, tip_link]
    return S[_S_PX, tip_link] + (c * tipx - s * tipy), S[_S_PY, tip_link] + (s * tipx + c * tipy)


@njit(cache=True, inline="always")
def _path_distance(px, py, path):
    """Distance of a point to a polyline (P, 2), as ``collision.path_deviation``."""
    best = math.inf
    for k in range(path.shape[0] - 1):
        ax = path[k, 0]
        ay = path[k, 1]
        abx = path[k + 1, 0] - ax
        aby = path[k + 1, 1] - ay
        denom = max(abx * abx + aby * aby, 1e-300)
        t = min(max(((px - ax) * abx + (py - ay) * aby) / denom, 0.0), 1.0)
        dx = px - (ax + t * abx)
        dy = py - (ay + t * aby)
        d = math.sqrt(dx * dx + dy * dy)
        if d < best:
            best = d
    return best


@njit(cache=True)
def _probe(q, v, index, J, gx, gy, ctrl, passive, tol, has_limit, links, obs, tip_link, tipx, tipy):
    """Every piece of a stage at states q, v (B, n) with PSC ``index[b]``, for the checks and
    tests: M (B, n, n), h (B, n), the PSC's q̈ (B, n), singular flags (B,), τ (B, n), the
    physics' q̈ (B, n), the minimum signed distance (B,) (inf without obstacles), tip (B, 2)."""
    B, n = q.shape
    p = passive.shape[0]
    S = np.empty((_NS, n))
    L = np.empty((n, n))
    A = np.empty((p, p))
    G = np.empty((p, p))
    M = np.empty((B, n, n))
    h = np.empty((B, n))
    qdd = np.empty((B, n))
    singular = np.zeros(B, dtype=np.bool_)
    tau = np.empty((B, n))
    acc = np.empty((B, n))
    clr = np.full(B, math.inf)
    tip = np.empty((B, 2))
    for b in range(B):
        Mb = M[b]
        _kinematics(q[b], J, S)
        _mass_matrix(J, S, Mb)
        _bias(J, gx, gy, v[b], S)
        h[b] = S[_S_H]
        if obs.shape[0] > 0:
            clr[b] = _clearance(S, links, obs)
        tip[b, 0], tip[b, 1] = _tip(S, tip_link, tipx, tipy)
        c = index[b]
        if ctrl[c, 0] == 0 and _singular(c, Mb, passive, ctrl, tol, A, G):
            c = 0
            singular[b] = True
        _psc(c, q[b], v[b], J, Mb, passive, ctrl, A, S)
        qdd[b] = S[_S_QDD]
        _torque_and_forward(J, Mb, L, passive, has_limit, S)
        acc[b] = S[_S_QDD]
        tau[b] = S[_S_TAU]
    return M, h, qdd, singular, tau, acc, clr, tip


# ---------------------------------------------------------------------------------- kernel: rollout
@njit(cache=True, inline="always")
def _sample_cost(q, v, J):
    """e_iᵀ W e_i of one sample, in the order of ``objectives.state_cost``."""
    n = q.shape[0]
    s1 = 0.0
    s2 = 0.0
    for j in range(n):
        e = q[j] - J[j, _J_GQ]
        s1 = s1 + e * e * J[j, _J_WQ]
    for j in range(n):
        e = v[j] - J[j, _J_GV]
        s2 = s2 + e * e * J[j, _J_WV]
    return s1 + s2


@njit(cache=True)
def _rollout_row(genes, N, dt, start, i0, J, gx, gy, ctrl, passive, tol, stop_on_singular, has_limit,
                 tip_link, tipx, tipy, links, obs, path, boundaries,
                 res, rec, store, record, rq, rv, rtau, ract, rtip):
    """One rollout of ``genes (K,)`` from the state record ``start`` at sample ``i0`` (0, or
    the first step of a segment, with the record left there by an identical prefix).

    Writes the result row ``res`` and, if ``store``, the record of every later segment boundary
    into ``rec (K, R)`` (row k: the state at the first step of segment k and the partial sums
    including that sample); if ``record``, the trajectory into rq, rv, rtau (N+1, n),
    ract (N+1,), rtip (N+1, 2). Each piece is inlined once (compile time).
    """
    n = J.shape[0]
    p = passive.shape[0]
    K = genes.shape[0]
    has_obstacles = obs.shape[0] > 0
    has_path = path.shape[0] >= 2
    o = 2 * n
    S = np.empty((_NS, n))
    X = np.empty((_NX, n))
    M = np.empty((n, n))
    L = np.empty((n, n))
    A = np.empty((p, p))
    G = np.empty((p, p))
    q = X[_X_Q]
    v = X[_X_V]
    qs = X[_X_QS]
    vs = X[_X_VS]
    for j in range(n):
        q[j] = start[j]
        v[j] = start[n + j]
    E = start[o + _R_E]
    clr = start[o + _R_CLR]
    dev = start[o + _R_DEV]
    nsing = start[o + _R_NSING]
    nsat = start[o + _R_NSAT]
    alive = start[o + _R_ALIVE] > 0.5
    stop = start[o + _R_STOP]
    diverged = start[o + _R_DIV] > 0.5
    singular = start[o + _R_SING] > 0.5
    term = 0.0
    cost = 0.0
    h2 = 0.5 * dt
    sixth = dt / 6.0
    nb = 1  # next segment boundary to record
    while nb < K and boundaries[nb] <= i0:
        nb += 1
    new_sample = i0 == 0  # sample i's clearance and deviation are still to be counted
    need_cost = True  # the frozen state's cost is still to be computed
    for i in range(i0, N + 1):
        # ---- sample i: the kinematics for stage 1, clearance, tip, deviation
        if alive:
            _kinematics(q, J, S)
            if new_sample:
                if has_obstacles:
                    d = _clearance(S, links, obs)
                    if d < clr:
                        clr = d
                if has_path or record:
                    tx, ty = _tip(S, tip_link, tipx, tipy)
                    if has_path:
                        d = _path_distance(tx, ty, path)
                        if d > dev:
                            dev = d
                    if record:
                        rtip[i, 0] = tx
                        rtip[i, 1] = ty
        if record:
            rq[i, :] = q
            rv[i, :] = v
            if not alive:
                st = int(stop)
                rtip[i, :] = rtip[st, :]
                rtau[i, :] = rtau[st, :]
                ract[i] = ract[st]
        if store and nb < K and i == boundaries[nb]:  # the record at the start of segment nb
            rec[nb, :n] = q
            rec[nb, n:o] = v
            rec[nb, o + _R_E] = E
            rec[nb, o + _R_CLR] = clr
            rec[nb, o + _R_DEV] = dev
            rec[nb, o + _R_NSING] = nsing
            rec[nb, o + _R_NSAT] = nsat
            rec[nb, o + _R_ALIVE] = 1.0 if alive else 0.0
            rec[nb, o + _R_STOP] = stop
            rec[nb, o + _R_DIV] = 1.0 if diverged else 0.0
            rec[nb, o + _R_SING] = 1.0 if singular else 0.0
            nb += 1
        # ---- step i (only stage 1 at i = N: the torque of the last sample)
        if alive:
            gene = genes[K - 1] if i == N else genes[(i * K) // N]
            any_singular = False
            for st in range(1 if i == N else 4):  # the RK4 stages of simulate._rollout
                if st == 1:
                    for j in range(n):
                        qs[j] = q[j] + h2 * v[j]
                        vs[j] = v[j] + h2 * X[_X_A1, j]
                elif st == 2:
                    for j in range(n):
                        X[_X_V2, j] = v[j] + h2 * X[_X_A1, j]
                        X[_X_V3, j] = v[j] + h2 * X[_X_A2, j]
                        qs[j] = q[j] + h2 * X[_X_V2, j]
                        vs[j] = X[_X_V3, j]
                elif st == 3:
                    for j in range(n):
                        X[_X_V4, j] = v[j] + dt * X[_X_A3, j]
                        qs[j] = q[j] + dt * X[_X_V3, j]
                        vs[j] = X[_X_V4, j]
                else:
                    for j in range(n):
                        qs[j] = q[j]
                        vs[j] = v[j]
                if st > 0:  # stage 1 uses the kinematics of sample i
                    _kinematics(qs, J, S)
                _mass_matrix(J, S, M)
                _bias(J, gx, gy, vs, S)
                c = gene
                if ctrl[c, 0] == 0 and _singular(c, M, passive, ctrl, tol, A, G):
                    c = 0  # fall back to the collocated PSC for this stage
                    nsing += 1.0
                    any_singular = True
                _psc(c, qs, vs, J, M, passive, ctrl, A, S)
                if _torque_and_forward(J, M, L, passive, has_limit, S):
                    nsat += 1.0
                for j in range(n):
                    X[_X_A1 + st, j] = S[_S_QDD, j]
                if st == 0 and record:
                    ract[i] = c
                    for j in range(n):
                        rtau[i, j] = S[_S_TAU, j]
            if i == N:
                break
            bad = False
            for j in range(n):
                qn = q[j] + sixth * (v[j] + 2 * X[_X_V2, j] + 2 * X[_X_V3, j] + X[_X_V4, j])
                vn = v[j] + sixth * (X[_X_A1, j] + 2 * X[_X_A2, j] + 2 * X[_X_A3, j] + X[_X_A4, j])
                X[_X_QN, j] = qn
                X[_X_VN, j] = vn
                if not (abs(qn) < DIVERGENCE_BOUND and abs(vn) < DIVERGENCE_BOUND):
                    bad = True  # also NaN and inf
            if bad or (stop_on_singular and any_singular):
                alive = False  # stop: this and every later sample repeat the state of sample i
                stop = float(i)
                if bad:
                    diverged = True
                else:
                    singular = True
                new_sample = False
            else:
                for j in range(n):
                    q[j] = X[_X_QN, j]
                    v[j] = X[_X_VN, j]
                new_sample = True
                need_cost = True
        elif i == N:
            break
        # ---- sample i + 1: E (a frozen state's cost is computed once and repeated)
        if need_cost:
            cost = _sample_cost(q, v, J)
            need_cost = alive
        E = E + cost
        if i + 1 == N:
            term = cost
    ferr = 0.0
    for j in range(n):
        ferr = max(ferr, abs(q[j] - J[j, _J_GQ]))
    res[_E] = E
    res[_TERM] = term
    res[_CLR] = clr
    res[_DEV] = dev
    res[_FERR] = ferr
    res[_DIV] = 1.0 if diverged else 0.0
    res[_SING] = 1.0 if singular else 0.0
    res[_NSING] = nsing
    res[_NSAT] = nsat
    res[_STOP] = stop
    res[_NRES:_NRES + n] = q
    res[_NRES + n:_NRES + 2 * n] = v


@njit(cache=True, parallel=True)
def _score_batch(genes, N, dt, starts, i0s, J, gx, gy, ctrl, passive, tol, stop_on_singular, has_limit,
                 tip_link, tipx, tipy, links, obs, path, boundaries, res, recs, store, threads):
    """Score the rows of ``genes (B, K)`` from their start records, in parallel: worker t takes
    rows t, t + threads, ... (rows come sorted by decreasing work, so the workers finish together
    whatever numba's own chunking)."""
    B = genes.shape[0]
    n = J.shape[0]
    record = N < 0  # False, typed as a run-time bool: one compiled _rollout_row serves both callers
    for t in prange(threads):
        # private arrays only: reference counts of arrays shared by the threads (or of views
        # into them) would bounce between the cores at every step
        J_t, ctrl_t, passive_t = J.copy(), ctrl.copy(), passive.copy()
        links_t, obs_t, path_t, boundaries_t = links.copy(), obs.copy(), path.copy(), boundaries.copy()
        res_b = np.empty(res.shape[1])
        recs_b = np.empty((recs.shape[1], recs.shape[2]))
        dummy = np.empty((1, n))
        dummy_act = np.empty(1, dtype=np.int64)
        dummy_tip = np.empty((1, 2))
        for b in range(t, B, threads):
            _rollout_row(genes[b].copy(), N, dt, starts[b].copy(), i0s[b], J_t, gx, gy, ctrl_t, passive_t, tol,
                         stop_on_singular, has_limit, tip_link, tipx, tipy, links_t, obs_t, path_t,
                         boundaries_t, res_b, recs_b, store, record, dummy, dummy, dummy, dummy_act, dummy_tip)
            res[b] = res_b
            if store:
                recs[b] = recs_b


@njit(cache=True)
def _trajectory(genes, N, dt, start, J, gx, gy, ctrl, passive, tol, stop_on_singular, has_limit,
                tip_link, tipx, tipy, links, obs, path, boundaries):
    """One recorded rollout: (result row, q, v, tau, active, tip)."""
    n = J.shape[0]
    res = np.empty(_NRES + 2 * n)
    rec = np.empty((1, 1))
    rq = np.empty((N + 1, n))
    rv = np.empty((N + 1, n))
    rtau = np.zeros((N + 1, n))
    ract = np.zeros(N + 1, dtype=np.int64)
    rtip = np.empty((N + 1, 2))
    record = N >= 0  # True and store False, as run-time bools (see _score_batch)
    _rollout_row(genes, N, dt, start, N - N, J, gx, gy, ctrl, passive, tol, stop_on_singular, has_limit,
                 tip_link, tipx, tipy, links, obs, path, boundaries,
                 res, rec, not record, record, rq, rv, rtau, ract, rtip)
    return res, rq, rv, rtau, ract, rtip


# ---------------------------------------------------------------------------------- Python API
def _check_dynamics(arm: Arm, chain: ChainParams, rng: np.random.Generator, states: int = 8) -> None:
    n = arm.n
    q = rng.uniform(-math.pi, math.pi, (states, n))
    v = rng.normal(0.0, 2.0, (states, n))
    M, h = chain_dynamics(chain, q, v)
    _, tip = chain_geometry(chain, geometry_params(arm, None), q)
    for name, ours, ref in (("M(q)", M, arm.mass_matrix(q)), ("h(q, v)", h, arm.bias(q, v)),
                            ("tip position", tip, arm.tip_position(q))):
        err = float(np.max(np.abs(ours - ref)))
        scale = max(1.0, float(np.max(np.abs(ref))))
        if not err <= DYNAMICS_TOLERANCE * scale:
            raise FastPathUnavailable(
                f"{arm.name}: the planar kernel's {name} differs from Pinocchio's by {err:.3g} "
                f"(allowed {DYNAMICS_TOLERANCE:g} x {scale:.3g})")


def _check_psc(arm: Arm, family: PSCFamily, J: np.ndarray, chain: ChainParams, ctrl: np.ndarray,
               rng: np.random.Generator, states: int = 24) -> None:
    """The kernel's PSC law and singular test against ``PSCFamily.accelerations``."""
    import dataclasses

    n, P = arm.n, list(arm.passive)
    q = rng.uniform(-math.pi, math.pi, (states, n))
    v = rng.normal(0.0, 2.0, (states, n))
    index = rng.integers(0, len(family), states)
    M, h = arm.mass_matrix(q), arm.bias(q, v)
    passive = np.array(P, dtype=np.int64)
    goal = J[:, _J_GQ].copy()
    for tol in sorted({family.singular_tol, 1e-3, 1e-2, 0.1, 0.3, 1.0, 3.0}):
        fam = dataclasses.replace(family, singular_tol=tol)
        ref_qdd, ref_sing = fam.accelerations(index, q, v, M[:, P, :], h[:, P], goal)
        _, _, qdd, sing, *_ = _probe(q, v, index, J, float(chain.gravity[0]), float(chain.gravity[1]), ctrl,
                                     passive, tol, False, np.zeros((n, _NL)), np.zeros((0, _NO)),
                                     int(chain.tip_link), float(chain.tip[0]), float(chain.tip[1]))
        if not np.array_equal(sing, ref_sing):
            raise FastPathUnavailable(
                f"the kernel's singular test differs from PSCFamily.accelerations at singular_tol = {tol:g} "
                f"({int(np.count_nonzero(sing != ref_sing))} of {states} random states)")
        err = float(np.max(np.abs(qdd - ref_qdd) / np.maximum(1.0, np.abs(ref_qdd))))
        if not err <= 1e-9:
            raise FastPathUnavailable(f"the kernel's PSC accelerations differ from PSCFamily.accelerations "
                                      f"by {err:.3g} (relative)")


def _check_distances(arm: Arm, chain: ChainParams, geo: GeometryParams, scene: Scene,
                     rng: np.random.Generator, states: int = 8) -> None:
    if geo.obstacles.shape[0] == 0:
        return
    q = rng.uniform(-math.pi, math.pi, (states, arm.n))
    dist = scene.distances(q)  # (S, links, obstacles)
    for k in range(geo.obstacles.shape[0]):
        ours, _ = chain_geometry(chain, GeometryParams(geo.links, geo.obstacles[k:k + 1]), q)
        ref = dist[:, :, k].min(axis=1)
        tol = BOX_TOLERANCE if geo.kinds[k] == _BOX else DISTANCE_TOLERANCE
        err = float(np.max(np.abs(ours - ref)))
        if not err <= tol:
            raise FastPathUnavailable(
                f"the kernel's distance to obstacle {k} ({scene.obstacles[k].shape}) differs from coal's "
                f"by {err:.3g} m (allowed {tol:g} m)")


def compiled_available(arm: Arm, scene: Scene | None = None) -> tuple[bool, str]:
    """Whether the compiled kernel models ``arm`` (and the obstacles of ``scene``).

    Structural checks only (planar revolute chain, capsule links, primitive obstacles, numba
    importable); ``CompiledBackend`` also checks the numbers against Pinocchio and coal.

    Returns:
        ``(True, "")`` or ``(False, reason)``.
    """
    if _NUMBA_MISSING is not None:
        return False, _NUMBA_MISSING
    try:
        planar_chain(arm)
        geometry_params(arm, scene)
    except FastPathUnavailable as exc:
        return False, exc.reason
    return True, ""


class CompiledBackend:
    """Scores populations of switching sequences with the compiled planar-chain kernel.

    Checks itself against Pinocchio (M, h, tip), ``PSCFamily.accelerations`` (q̈ and the singular
    test) and coal (distances) at construction. Not thread-safe (it keeps caches): one instance
    per scenario and thread. Rollouts run in parallel on numba's threads
    (``numba.set_num_threads``).

    Args:
        arm: the arm; family: its PSCs (``partly_stable_controllers(arm, ...)``).
        scene: link–obstacle scene (``Scene.build``) or None for no obstacles.
        path_points: desired tip path ``(P, 2)`` in plane coordinates, or None.
        x0, goal: initial and goal states ``(2n,)`` = [q; v], rad, rad/s.
        weights: W ``(2n,)``.
        T, dt: horizon and RK4 step, s.
        reuse: skip duplicate rows, cache scored sequences and resume new ones from the
            segment-boundary state of their longest cached prefix (bit-identical to
            ``reuse=False``).
        cache_records: segment-boundary records kept for resumption (a ring buffer of
            (2n + 9) floats each plus a dict key: ~40 MB for n = 3 at the default; 200,000 keep
            about 40 generations of a K = 50 GA, which saves ~70 % of a paper run's RK4 steps).
        cache_results: scored sequences kept (least recently used dropped first).
        check: compare with Pinocchio and coal at construction (leave True outside tests).
        seed: seed of the random states of that check.

    Raises:
        FastPathUnavailable: the arm or scene is not modelled, or the check failed (the reason
            says which and by how much).
    """

    def __init__(
        self,
        arm: Arm,
        family: PSCFamily,
        scene: Scene | None,
        path_points: np.ndarray | None,
        x0: Sequence[float] | np.ndarray,
        goal: Sequence[float] | np.ndarray,
        weights: Sequence[float] | np.ndarray,
        T: float = 10.0,
        dt: float = 0.01,
        *,
        reuse: bool = True,
        cache_records: int = 200_000,
        cache_results: int = 200_000,
        check: bool = True,
        seed: int = 20240605,
    ):
        if _NUMBA_MISSING is not None:
            raise FastPathUnavailable(_NUMBA_MISSING)
        if family.arm is not arm:
            raise FastPathUnavailable("the controllers were built for another Arm object")
        n = arm.n
        self.arm, self.family, self.scene, self.n = arm, family, scene, n
        self.N = time_grid(T, dt)
        self.T, self.dt = float(T), float(dt)
        self.x0 = np.asarray(x0, dtype=float).reshape(-1).copy()
        self.goal = np.asarray(goal, dtype=float).reshape(-1).copy()
        self.weights = np.asarray(weights, dtype=float).reshape(-1).copy()
        for name, arr in (("x0", self.x0), ("goal", self.goal), ("weights", self.weights)):
            if arr.shape != (2 * n,) or not np.all(np.isfinite(arr)):
                raise FastPathUnavailable(f"{name} must be 2n = {2 * n} finite numbers, got {arr.tolist()}")
        self.chain = planar_chain(arm)
        self.geometry = geometry_params(arm, scene)
        if path_points is None:
            self.path = np.zeros((0, 2))
        else:
            path = np.asarray(path_points, dtype=float)
            if path.ndim != 2 or path.shape[1] != 2 or path.shape[0] < 2 or not np.all(np.isfinite(path)):
                raise FastPathUnavailable(f"the path must be (P >= 2, 2) plane points, got shape {path.shape}")
            self.path = np.ascontiguousarray(path)
        self.has_obstacles = self.geometry.obstacles.shape[0] > 0
        self.has_path = path_points is not None
        passive = np.array(arm.passive, dtype=np.int64)
        self._ctrl = np.array([[int(c.collocated), *c.regulated, *c.free] for c in family], dtype=np.int64)
        if not family[0].collocated:
            raise FastPathUnavailable("PSC 0 is not the collocated controller")
        self._passive = passive
        self._J = _joint_table(self.chain, family, self.goal, self.weights)
        if check:
            rng = np.random.default_rng(seed)
            _check_dynamics(arm, self.chain, rng)
            _check_psc(arm, family, self._J, self.chain, self._ctrl, rng)
            if scene is not None:
                _check_distances(arm, self.chain, self.geometry, scene, rng)
        self.reuse = bool(reuse)
        self._K: int | None = None
        self._boundaries = np.zeros(1, dtype=np.int64)
        self._cap_records = max(1, int(cache_records))
        self._cap_results = max(1, int(cache_results))
        self.clear_cache()
        #: Work counters: rows asked for, distinct rows, rows served from the cache, rows
        #: simulated (of which resumed from a prefix), RK4 steps simulated and skipped.
        self.stats = {"rows": 0, "unique": 0, "cached": 0, "simulated": 0, "resumed": 0,
                      "steps_simulated": 0, "steps_saved": 0}

    @classmethod
    def from_scenario(cls, scenario: Any, **kwargs: Any) -> CompiledBackend:
        """The backend of a ``Scenario`` (its arm, controllers, scene, path, x0, goal, W, T, dt)."""
        return cls(scenario.arm, scenario.controllers, scenario.scene if scenario.obstacles else None,
                   scenario.path_points, scenario.x0, scenario.goal, scenario.weights, scenario.T,
                   scenario.dt, **kwargs)

    # ------------------------------------------------------------------ caches
    def clear_cache(self) -> None:
        """Forget every cached result and segment-boundary record."""
        self._results: OrderedDict[bytes, np.ndarray] = OrderedDict()
        self._prefix: dict[bytes, int] = {}
        self._slot_key: list[bytes | None] = []
        self._records: np.ndarray | None = None
        self._next_slot = 0

    def _setup_segments(self, K: int) -> None:
        if self._K == K:
            return
        self._K = K
        seg = (np.arange(self.N + 1) * K) // self.N
        # boundaries[k] = first step of segment k (k = 1..K-1); boundaries[0] = 0
        self._boundaries = np.searchsorted(seg, np.arange(K), side="left").astype(np.int64)
        self.clear_cache()

    def _keys(self, genes: np.ndarray) -> list[bytes]:
        small = genes.astype(np.uint8 if len(self.family) <= 256 else np.int64)
        return [row.tobytes() for row in small]

    def _fresh_start(self) -> np.ndarray:
        o = 2 * self.n
        start = np.zeros(o + _NREC)
        start[:o] = self.x0
        start[o + _R_CLR] = math.inf
        start[o + _R_ALIVE] = 1.0
        start[o + _R_STOP] = self.N
        return start

    def _store_records(self, keys: list[bytes], records: np.ndarray) -> None:
        """Keep ``records[i]`` under the prefix key ``keys[i]`` (ring buffer, oldest overwritten)."""
        if self._records is None:
            self._records = np.empty((self._cap_records, records.shape[1]))
            self._slot_key = [None] * self._cap_records
        cap = self._cap_records
        if len(keys) > cap:
            keys, records = keys[-cap:], records[-cap:]
        slots = (self._next_slot + np.arange(len(keys))) % cap
        self._records[slots] = records
        prefix, slot_key = self._prefix, self._slot_key
        for key, slot in zip(keys, slots.tolist()):
            old = slot_key[slot]
            if old is not None and prefix.get(old) == slot:
                del prefix[old]
            slot_key[slot] = key
            prefix[key] = slot
        self._next_slot = int((self._next_slot + len(keys)) % cap)

    # ------------------------------------------------------------------ scoring
    def _args(self) -> tuple[Any, ...]:
        c = self.chain
        return (self._J, float(c.gravity[0]), float(c.gravity[1]), self._ctrl, self._passive,
                float(self.family.singular_tol), self.family.singular_policy == "infeasible",
                self.family.torque_limit is not None, int(c.tip_link), float(c.tip[0]), float(c.tip[1]),
                self.geometry.links, self.geometry.obstacles, self.path, self._boundaries)

    def _run(self, genes: np.ndarray, starts: np.ndarray, i0s: np.ndarray,
             store: bool) -> tuple[np.ndarray, np.ndarray]:
        B, K = genes.shape
        res = np.empty((B, _NRES + 2 * self.n))
        recs = np.empty((B, K if store else 1, 2 * self.n + _NREC))
        # longest rollouts first, dealt round-robin to the threads: they finish together
        order = np.argsort(i0s, kind="stable")
        inverse = np.empty_like(order)
        inverse[order] = np.arange(B)
        g, st, i0 = (np.ascontiguousarray(a[order]) for a in (genes, starts, i0s))
        threads = max(1, min(get_num_threads(), B))
        _score_batch(g, self.N, self.dt, st, i0, *self._args(), res, recs, store, threads)
        return res[inverse], recs[inverse]

    def check_genes(self, genes: Any) -> np.ndarray:
        """Validate ``genes (B, K)`` (as ``simulate.check_inputs``); return them as int64."""
        g = np.asarray(genes)
        if g.ndim == 1:
            g = g[None, :]
        g, _, _ = check_inputs(self.arm, self.family, g, self.x0, self.goal, self.N)
        return np.ascontiguousarray(g, dtype=np.int64)

    def score_raw(self, genes: Any) -> dict[str, np.ndarray]:
        """Raw scores of a population ``genes (B, K)``.

        Returns:
            A dict of arrays: ``E``, ``terminal`` (e_Nᵀ W e_N), ``clearance`` (m; inf without
            obstacles), ``deviation`` (m; 0 without a path), ``final_error`` (rad),
            ``diverged``, ``singular``, ``failed`` (either), ``singular_events``,
            ``saturated_events``, ``stop`` (index of the last valid sample) — each ``(B,)`` —
            and ``final_q``, ``final_v`` ``(B, n)``. ``objectives.combine(E, terminal,
            clearance, deviation, final_error, failed, diverged, ...)`` makes the Evaluation.
        """
        g = self.check_genes(genes)
        B, K = g.shape
        self._setup_segments(K)
        self.stats["rows"] += B
        if B == 0:
            return self._unpack(np.empty((0, _NRES + 2 * self.n)))
        if not self.reuse:
            starts = np.broadcast_to(self._fresh_start(), (B, 2 * self.n + _NREC)).copy()
            res, _ = self._run(g, starts, np.zeros(B, dtype=np.int64), False)
            self.stats["unique"] += B
            self.stats["simulated"] += B
            self.stats["steps_simulated"] += int(np.minimum(res[:, _STOP] + 1, self.N).sum())
            return self._unpack(res)
        keys = self._keys(g)
        step = len(keys[0]) // K
        first: dict[bytes, int] = {}
        for b, key in enumerate(keys):
            first.setdefault(key, b)
        self.stats["unique"] += len(first)
        out = np.empty((B, _NRES + 2 * self.n))
        todo = []
        for key, b in first.items():
            hit = self._results.get(key)
            if hit is not None:
                self._results.move_to_end(key)
                out[b] = hit
                self.stats["cached"] += 1
            else:
                todo.append(b)
        if todo:
            rows = np.array(todo, dtype=np.int64)
            starts = np.empty((rows.size, 2 * self.n + _NREC))
            i0s = np.zeros(rows.size, dtype=np.int64)
            fresh = self._fresh_start()
            for r, b in enumerate(rows):
                key = keys[b]
                starts[r] = fresh
                for k in range(K - 1, 0, -1):  # the longest cached prefix (k genes)
                    slot = self._prefix.get(key[: k * step])
                    if slot is not None:
                        starts[r] = self._records[slot]
                        i0s[r] = self._boundaries[k]
                        break
            res, recs = self._run(g[rows], starts, i0s, True)
            ends = np.minimum(res[:, _STOP] + 1, self.N)
            self.stats["simulated"] += rows.size
            self.stats["resumed"] += int(np.count_nonzero(i0s))
            self.stats["steps_simulated"] += int(np.maximum(ends - i0s, 0).sum())
            self.stats["steps_saved"] += int(np.minimum(i0s, ends).sum())
            new_keys: list[bytes] = []
            new_rows: list[int] = []
            new_ks: list[int] = []
            for r, b in enumerate(rows):
                key = keys[b]
                out[b] = res[r]
                self._results[key] = res[r].copy()
                k0 = int(np.searchsorted(self._boundaries, i0s[r], side="right"))
                new_keys.extend(key[: k * step] for k in range(max(k0, 1), K))
                new_rows.extend([r] * (K - max(k0, 1)))
                new_ks.extend(range(max(k0, 1), K))
            if new_keys:
                self._store_records(new_keys, recs[np.array(new_rows), np.array(new_ks)])
            while len(self._results) > self._cap_results:
                self._results.popitem(last=False)
        for b, key in enumerate(keys):
            out[b] = out[first[key]]
        return self._unpack(out)

    def _unpack(self, res: np.ndarray) -> dict[str, np.ndarray]:
        n, B = self.n, res.shape[0]
        diverged = res[:, _DIV] > 0.5
        singular = res[:, _SING] > 0.5
        return {
            "E": res[:, _E].copy(),
            "terminal": res[:, _TERM].copy(),
            "clearance": res[:, _CLR].copy() if self.has_obstacles else np.full(B, np.inf),
            "deviation": res[:, _DEV].copy() if self.has_path else np.zeros(B),
            "final_error": res[:, _FERR].copy(),
            "final_q": res[:, _NRES:_NRES + n].copy(),
            "final_v": res[:, _NRES + n:_NRES + 2 * n].copy(),
            "diverged": diverged,
            "singular": singular,
            "failed": diverged | singular,
            "singular_events": res[:, _NSING].astype(np.int64),
            "saturated_events": res[:, _NSAT].astype(np.int64),
            "stop": res[:, _STOP].astype(np.int64),
        }

    def trajectory(self, genes: Any) -> Trajectory:
        """The full rollout of one sequence ``genes (K,)``, computed by the kernel, as a
        ``simulate.Trajectory`` (t, q, v, tau, active, tip in plane coordinates, flags)."""
        g = np.asarray(genes)
        if g.ndim != 1:
            raise FastPathUnavailable(f"trajectory takes one sequence (K,), got shape {g.shape}")
        g = self.check_genes(g)[0]
        self._setup_segments(g.size)
        res, q, v, tau, active, tip = _trajectory(g, self.N, self.dt, self._fresh_start(), *self._args())
        return Trajectory(
            t=np.arange(self.N + 1) * self.dt, q=q, v=v, tau=tau, active=active.astype(np.intp), tip=tip,
            genes=g.astype(np.intp), diverged=bool(res[_DIV] > 0.5), singular=bool(res[_SING] > 0.5),
            singular_events=int(res[_NSING]), saturated_events=int(res[_NSAT]), stop=int(res[_STOP]),
        )

    # ------------------------------------------------------------------ the kernel's pieces
    def dynamics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The kernel's M (B, n, n) and h (B, n) at states q, v (B, n)."""
        return chain_dynamics(self.chain, q, v)

    def clearance(self, q: np.ndarray) -> np.ndarray:
        """The kernel's minimum signed link–obstacle distance per state q (B, n), m."""
        return chain_geometry(self.chain, self.geometry, q)[0]

    def tip_position(self, q: np.ndarray) -> np.ndarray:
        """The kernel's tip position per state q (B, n), plane coordinates (B, 2), m."""
        return chain_geometry(self.chain, self.geometry, q)[1]


def warmup() -> float:
    """Compile (or load from numba's cache) every kernel on a tiny arm; return the seconds taken."""
    from .controllers import partly_stable_controllers
    from .spec import ArmSpec

    start = time.perf_counter()
    arm = Arm.from_spec(ArmSpec.uniform(2, passive=[1]))
    backend = CompiledBackend(arm, partly_stable_controllers(arm), None, None, np.zeros(4),
                              np.array([1.0, 1.0, 0.0, 0.0]), np.ones(4), T=0.1, dt=0.01, check=True)
    backend.score_raw(np.zeros((2, 2), dtype=np.int64))
    backend.trajectory(np.zeros(2, dtype=np.int64))
    return time.perf_counter() - start
