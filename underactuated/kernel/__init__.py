"""Compiled rollouts for serial revolute chains: a numba kernel proven equal to Pinocchio and coal.

This is a fast path, not a second truth. ``chain_params(arm)`` reads the chain's parameters from
the ``Arm``'s Pinocchio model: ``planar_chain`` for arms whose joint axes are parallel (joint
placements, link inertias, gravity, joint friction in the plane frame), ``spatial_chain`` for any
other revolute serial chain (joint placements and axes, link inertias, gravity in the world).
``CompiledEngine`` checks, when it is built, that the kernel's M(q), h(q, v) and tip position
equal Pinocchio's at random states (and the link–obstacle distances equal coal's); it refuses
with ``FastPathUnavailable(reason)`` otherwise, and for anything it does not model (joints that
are not revolute with a fixed axis, non-capsule links near obstacles, unknown obstacle shapes).
``compiled_available(arm, scene)`` answers the structural part of that question without building
an engine. One compiled rollout serves both kinds of chain (a run-time branch per stage).

Spatial chains (``spatial``): spatial algebra in the world frame; M(q) by the composite-rigid-
body algorithm, h(q, v) by recursive Newton–Euler (O(n²) and O(n)); link capsules in their joint
frames and obstacles in the world (spheres, capsules and boxes turned about z, as
``collision.Obstacle`` places them for spatial arms); the tip and a tip path in world
coordinates (P, 3). Everything below the dynamics (the PSC law, τ, RK4, objectives) is shared.

Planar chains: the model (all in the plane frame ``arm.plane_frame``, z along the joint axes). With s_i = ±1 the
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
- RK4, gene of step i = genes[(i K) // N], divergence bound and stop rules: ``simulate.rollout``.
- Objective sums in the same loop: E over samples 1..N, the terminal term, the minimum signed
  link–obstacle distance and the maximum tip–path distance over samples 0..N (frozen samples
  after a stop repeat the last state, as in the Pinocchio path).

Distances (links are the capsules of ``Scene.capsules``; obstacles as in ``collision.Obstacle``):
circles/spheres and capsules are exact closed forms (equal to coal to ~1e-15 m); boxes use an
exact segment–box distance when apart and the exact separating-axis penetration depth when
overlapping (coal answers boxes with GJK/EPA; they agree to ``BOX_TOLERANCE``).

``CompiledEngine`` also saves work across calls (``reuse=True``): duplicate rows are scored once,
sequences already scored come from a cache, and a new sequence resumes from the cached
segment-boundary state of its longest already simulated prefix. Results are bit-identical with
``reuse=False`` (each rollout is independent; a resumed rollout continues the exact partial sums).

Measured agreement (tests/test_kernel.py, tests/test_spatial_kernel.py): M and h within ~1e-16
relative of Pinocchio for random planar arms n = 2..10, within ~1e-15 for ur5 and random spatial
chains n = 2..8; distances within ~5e-16 m of coal for circles, spheres and capsules
(inside and outside), boxes within 4e-7 m (coal's GJK) apart and ~1e-16 m overlapping; whole
rollouts (q, v, τ) within ~1e-14 of ``simulate`` for non-diverging sequences.

The files, one job each: ``params`` (the chain and geometry read from the model, the packed
tables and the named tuples the compiled functions take), ``dynamics`` and ``geometry`` (the
compiled pieces of a planar stage, inlined into their callers), ``spatial`` (those of a spatial
stage), ``unrolled`` (the planar pieces and a whole planar stage with one passive joint unrolled
for n = 3, written by ``unroll``: the same operations, bit-identical, about 2.5 times the loops'
rollouts/s for the paper arm), ``rollout`` (the compiled rollout,
batch scorer, recorded trajectory and probe), ``checks`` (the comparisons with Pinocchio, the
PSC family and coal), ``cache`` (the reuse machinery) and ``engine`` (``CompiledEngine``).

The first call compiles; ``cache=True`` keeps the machine code (``__pycache__`` or
``NUMBA_CACHE_DIR``) for later runs (``CompiledEngine.warmup`` loads it). numba keys each cached
function on its own source file only: after editing ``params``, ``dynamics``, ``geometry``, ``spatial``
or ``unrolled``
(whose code and constants are compiled into ``rollout``'s functions), delete the kernel's
``__pycache__`` (or touch ``rollout.py``) so that stale machine code is not loaded.
"""

from ..exceptions import FastPathUnavailable
from .checks import (
    BOX_TOLERANCE,
    DISTANCE_TOLERANCE,
    DYNAMICS_TOLERANCE,
    chain_dynamics,
    chain_geometry,
    compiled_available,
)
from .engine import CompiledEngine
from .params import (
    ChainParams,
    GeometryParams,
    SpatialParams,
    chain_params,
    geometry_params,
    planar_chain,
    spatial_chain,
)

__all__ = [
    "BOX_TOLERANCE",
    "DISTANCE_TOLERANCE",
    "DYNAMICS_TOLERANCE",
    "ChainParams",
    "CompiledEngine",
    "FastPathUnavailable",
    "GeometryParams",
    "SpatialParams",
    "chain_dynamics",
    "chain_geometry",
    "chain_params",
    "compiled_available",
    "geometry_params",
    "planar_chain",
    "spatial_chain",
]
