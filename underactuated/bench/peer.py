"""A closed-form peer for the benchmark: the paper arm's scenario ``paper-4.1-obstacle`` written out
by hand, to put the compiled kernel's rate in perspective (a benchmark, not a second engine).

The kernel (``underactuated.kernel``) is generic: any revolute serial chain, CRBA and RNEA loops, LDLᵀ,
any number of passive joints, boxes and capsules, paths, limits, resumable prefixes. This peer
does only what ``paper-4.1-obstacle`` needs, with scalars instead of arrays:

- M(q) and h(q, v) of the planar 3R arm in closed form (the corrected formulas of docs/errata.md,
  the same as tests/errata.py), with a1..a3, b1..b4 computed from the arm's masses, link lengths,
  COM distances and inertias (read from the Pinocchio model by ``kernel.planar_chain``).
- The paper's three PSC laws for the passive joint 3 (PSC 0 = law 1 regulates q1, q2; PSC 1 =
  law 2 regulates q1, q3; PSC 2 = law 3 regulates q2, q3): PD on the regulated joints toward the
  goal, the free joint from the passive row m3· q̈ + h3 = 0. Laws 2 and 3 are singular when
  |m23| (resp. |m13|) < ``singular_tol`` · m33 (``PSCFamily.accelerations``' test for one passive
  joint); such a stage uses law 1 and, under the scenario's policy ``"infeasible"``, stops the
  rollout after the step.
- τ = M q̈ + h with τ3 = 0, then the physics q̈ = M⁻¹(τ − h) by a closed-form 3×3 LDLᵀ.
- RK4 with the stages, gene of step i = genes[(i K) // N], divergence bound
  (``simulate.DIVERGENCE_BOUND``) and stop rules of the kernel's ``rollout_row``: a stopped
  rollout's later samples repeat the last valid state (its cost is added for each of them).
- In the same loop: E = Σ_{i=1..N} e_iᵀ W e_i, the terminal term e_Nᵀ W e_N, and the minimum
  clearance over samples 0..N between the link capsules (segment and radius) and the circles
  (point–segment distance minus both radii).

Anything else (another arm or split, gravity, friction, torque limits, a path, other obstacle
shapes, another singular policy) raises ``ScenarioError``: use ``CompiledEngine``.

``peer_score(genes)`` scores a population ``(B, K)``; ``bench.rates`` times it beside the
kernel. Measured agreement with ``CompiledEngine(task, reuse=False).score``:
tests/test_bench_peer.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numba import get_num_threads, njit, prange

from ..exceptions import ScenarioError
from ..kernel import ChainParams, geometry_params, planar_chain
from ..kernel.params import KIND_SPHERE
from ..scenario import load_scenario
from ..sim.simulate import DIVERGENCE_BOUND
from ..sim.task import Task

__all__ = [
    "SCENARIO",
    "PeerModel",
    "coefficients",
    "peer_model",
    "peer_score",
]

#: The one scenario the peer is written for, and the benchmark's seed (as ``bench``).
SCENARIO = "paper-4.1-obstacle"
SEED = 0
#: The PSC family the closed-form laws are written for: (regulated, free) per index.
PAPER_LAWS = (((0, 1), (2,)), ((0, 2), (1,)), ((1, 2), (0,)))
#: Largest out-of-plane or off-axis offset (m) the peer ignores (rounding of the URDF placements).
GEOMETRY_SLACK = 1e-12

# Layout of the parameter vector P.
(P_A1, P_A2, P_A3, P_B1, P_B2, P_B3, P_B4, P_KP, P_KV, P_GQ, P_GV, P_WQ, P_WV, P_TOL, P_BASE, P_L1, P_L2, NP) = (
    0,
    1,
    2,
    3,
    4,
    5,
    6,
    7,
    10,
    13,
    16,
    19,
    22,
    25,
    26,
    28,
    29,
    30,
)
# Layout of a result row: then final q (3) and final v (3).
(R_E, R_TERM, R_CLR, R_FERR, R_DIV, R_SING, R_NSING, R_STOP, NR) = range(9)

KEYS = (
    "E",
    "terminal",
    "clearance",
    "final_error",
    "final_q",
    "final_v",
    "diverged",
    "singular",
    "stop",
    "singular_events",
)


def coefficients(
    mass: np.ndarray, lengths: np.ndarray, r: np.ndarray, izz: np.ndarray
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """a1..a3 and b1..b4 of docs/errata.md from the link masses (3,) kg, the lengths l1, l2 (2,) m
    (joint-to-joint), the COM distances r (3,) m and the inertias about the COMs (3,) kg m²."""
    m1, m2, m3 = (float(x) for x in mass)
    l1, l2 = (float(x) for x in lengths)
    r1, r2, r3 = (float(x) for x in r)
    a = (
        m1 * r1 * r1 + (m2 + m3) * l1 * l1 + float(izz[0]),
        m2 * r2 * r2 + m3 * l2 * l2 + float(izz[1]),
        m3 * r3 * r3 + float(izz[2]),
    )
    b = (m2 * l1 * r2, m3 * l1 * l2, m3 * l2 * r3, m3 * l1 * r3)
    return a, b


# ---------------------------------------------------------------------------------- compiled
@njit(cache=True, inline="always")
def _point_segment(px, py, ax, ay, bx, by):
    dx = bx - ax
    dy = by - ay
    dd = dx * dx + dy * dy
    t = 0.0
    if dd > 0.0:
        t = min(max(((px - ax) * dx + (py - ay) * dy) / dd, 0.0), 1.0)
    ex = px - (ax + t * dx)
    ey = py - (ay + t * dy)
    return math.sqrt(ex * ex + ey * ey)


@njit(cache=True, inline="always")
def _clearance(q1, q2, q3, P, links, circles):
    """Minimum over the three link capsules and the circles of (point–segment distance − radii)."""
    t1 = q1
    t2 = t1 + q2
    t3 = t2 + q3
    c1 = math.cos(t1)
    s1 = math.sin(t1)
    c2 = math.cos(t2)
    s2 = math.sin(t2)
    c3 = math.cos(t3)
    s3 = math.sin(t3)
    x1 = P[P_BASE]
    y1 = P[P_BASE + 1]
    x2 = x1 + c1 * P[P_L1]
    y2 = y1 + s1 * P[P_L1]
    x3 = x2 + c2 * P[P_L2]
    y3 = y2 + s2 * P[P_L2]
    best = math.inf
    for i in range(3):
        r = links[i, 0]
        if r < 0.0:
            continue
        if i == 0:
            px, py, c, s = x1, y1, c1, s1
        elif i == 1:
            px, py, c, s = x2, y2, c2, s2
        else:
            px, py, c, s = x3, y3, c3, s3
        ax = px + (c * links[i, 1] - s * links[i, 2])
        ay = py + (s * links[i, 1] + c * links[i, 2])
        bx = px + (c * links[i, 3] - s * links[i, 4])
        by = py + (s * links[i, 3] + c * links[i, 4])
        for k in range(circles.shape[0]):
            d = _point_segment(circles[k, 0], circles[k, 1], ax, ay, bx, by) - r - circles[k, 2]
            if d < best:
                best = d
    return best


@njit(cache=True, inline="always")
def _stage(q1, q2, q3, v1, v2, v3, gene, P):
    """The physics' q̈ (3) under PSC ``gene`` at (q, v) and whether its singular test fired."""
    a3 = P[P_A3]
    b12 = P[P_B1] + P[P_B2]
    b3 = P[P_B3]
    b4 = P[P_B4]
    s2 = math.sin(q2)
    c2 = math.cos(q2)
    s3 = math.sin(q3)
    c3 = math.cos(q3)
    c23 = c2 * c3 - s2 * s3
    s23 = s2 * c3 + c2 * s3
    # M(q) and h(q, v), docs/errata.md (corrected)
    m11 = P[P_A1] + P[P_A2] + a3 + 2.0 * b12 * c2 + 2.0 * b3 * c3 + 2.0 * b4 * c23
    m12 = P[P_A2] + a3 + b12 * c2 + 2.0 * b3 * c3 + b4 * c23
    m13 = a3 + b3 * c3 + b4 * c23
    m22 = P[P_A2] + a3 + 2.0 * b3 * c3
    m23 = a3 + b3 * c3
    m33 = a3
    w3 = b3 * (2.0 * v1 + 2.0 * v2 + v3) * v3 * s3
    h1 = -b4 * (v2 + v3) * (2.0 * v1 + v2 + v3) * s23 - b12 * (2.0 * v1 + v2) * v2 * s2 - w3
    h2 = v1 * v1 * (b12 * s2 + b4 * s23) - w3
    h3 = v1 * v1 * b4 * s23 + b3 * (v1 + v2) * (v1 + v2) * s3
    # the PSC: PD on the regulated pair, the free joint from the passive row
    pd1 = P[P_KP] * (P[P_GQ] - q1) + P[P_KV] * (0.0 - v1)
    pd2 = P[P_KP + 1] * (P[P_GQ + 1] - q2) + P[P_KV + 1] * (0.0 - v2)
    pd3 = P[P_KP + 2] * (P[P_GQ + 2] - q3) + P[P_KV + 2] * (0.0 - v3)
    tol = P[P_TOL]
    singular = False
    if (gene == 1 and abs(m23) < tol * m33) or (gene == 2 and abs(m13) < tol * m33):
        gene = 0
        singular = True
    if gene == 0:  # law 1: q1, q2 regulated (collocated)
        x1 = pd1
        x2 = pd2
        x3 = (-h3 - (m13 * pd1 + m23 * pd2)) / m33
    elif gene == 1:  # law 2: q1, q3 regulated
        x1 = pd1
        x3 = pd3
        x2 = (-h3 - (m13 * pd1 + m33 * pd3)) / m23
    else:  # law 3: q2, q3 regulated
        x2 = pd2
        x3 = pd3
        x1 = (-h3 - (m23 * pd2 + m33 * pd3)) / m13
    # τ = M q̈ + h, τ3 = 0; the physics' right-hand side τ − h
    r1 = (m11 * x1 + m12 * x2 + m13 * x3 + h1) - h1
    r2 = (m12 * x1 + m22 * x2 + m23 * x3 + h2) - h2
    r3 = 0.0 - h3
    # q̈ = M⁻¹ (τ − h): LDLᵀ of the 3×3 M in closed form
    d1 = m11
    i1 = 1.0 / d1 if d1 > 0.0 else math.nan
    l21 = m12 * i1
    l31 = m13 * i1
    d2 = m22 - l21 * (l21 * d1)
    i2 = 1.0 / d2 if d2 > 0.0 else math.nan
    l32 = (m23 - l31 * (l21 * d1)) * i2
    d3 = (m33 - l31 * (l31 * d1)) - l32 * (l32 * d2)
    i3 = 1.0 / d3 if d3 > 0.0 else math.nan
    y2 = r2 - l21 * r1
    y3 = (r3 - l31 * r1) - l32 * y2
    z3 = y3 * i3
    z2 = y2 * i2 - l32 * z3
    z1 = (r1 * i1 - l21 * z2) - l31 * z3
    return z1, z2, z3, singular


@njit(cache=True, inline="always")
def _cost(q1, q2, q3, v1, v2, v3, P):
    """e_iᵀ W e_i of one sample (positions, then velocities, as ``objectives.state_cost``)."""
    e1 = q1 - P[P_GQ]
    e2 = q2 - P[P_GQ + 1]
    e3 = q3 - P[P_GQ + 2]
    f1 = v1 - P[P_GV]
    f2 = v2 - P[P_GV + 1]
    f3 = v3 - P[P_GV + 2]
    s1 = e1 * e1 * P[P_WQ] + e2 * e2 * P[P_WQ + 1] + e3 * e3 * P[P_WQ + 2]
    s2 = f1 * f1 * P[P_WV] + f2 * f2 * P[P_WV + 1] + f3 * f3 * P[P_WV + 2]
    return s1 + s2


@njit(cache=True)
def _rollout(genes, N, dt, stop_on_singular, P, links, circles, x0, res):
    """One rollout of ``genes (K,)`` from ``x0 (6,)`` into the result row ``res (NR + 6,)``."""
    K = genes.shape[0]
    q1, q2, q3, v1, v2, v3 = x0[0], x0[1], x0[2], x0[3], x0[4], x0[5]
    bound = DIVERGENCE_BOUND
    h = 0.5 * dt
    sixth = dt / 6.0
    E = 0.0
    term = 0.0
    cost = 0.0
    clr = math.inf
    nsing = 0.0
    stop = float(N)
    alive = True
    diverged = False
    singular = False
    new_sample = True
    need_cost = True
    for i in range(N + 1):
        if alive:
            if new_sample:
                d = _clearance(q1, q2, q3, P, links, circles)
                if d < clr:
                    clr = d
            gene = genes[K - 1] if i == N else genes[(i * K) // N]
            a1, a2, a3, s = _stage(q1, q2, q3, v1, v2, v3, gene, P)
            any_singular = s
            if s:
                nsing += 1.0
            if i == N:  # only stage 1 at the last sample (the kernel's torque of sample N)
                break
            b1, b2, b3, s = _stage(
                q1 + h * v1, q2 + h * v2, q3 + h * v3, v1 + h * a1, v2 + h * a2, v3 + h * a3, gene, P
            )
            if s:
                nsing += 1.0
                any_singular = True
            u1 = v1 + h * a1
            u2 = v2 + h * a2
            u3 = v3 + h * a3
            w1 = v1 + h * b1
            w2 = v2 + h * b2
            w3 = v3 + h * b3
            c1, c2, c3, s = _stage(q1 + h * u1, q2 + h * u2, q3 + h * u3, w1, w2, w3, gene, P)
            if s:
                nsing += 1.0
                any_singular = True
            z1 = v1 + dt * c1
            z2 = v2 + dt * c2
            z3 = v3 + dt * c3
            d1, d2, d3, s = _stage(q1 + dt * w1, q2 + dt * w2, q3 + dt * w3, z1, z2, z3, gene, P)
            if s:
                nsing += 1.0
                any_singular = True
            n1 = q1 + sixth * (v1 + 2 * u1 + 2 * w1 + z1)
            n2 = q2 + sixth * (v2 + 2 * u2 + 2 * w2 + z2)
            n3 = q3 + sixth * (v3 + 2 * u3 + 2 * w3 + z3)
            o1 = v1 + sixth * (a1 + 2 * b1 + 2 * c1 + d1)
            o2 = v2 + sixth * (a2 + 2 * b2 + 2 * c2 + d2)
            o3 = v3 + sixth * (a3 + 2 * b3 + 2 * c3 + d3)
            bad = not (
                abs(n1) < bound
                and abs(o1) < bound
                and abs(n2) < bound
                and abs(o2) < bound
                and abs(n3) < bound
                and abs(o3) < bound
            )  # also NaN and inf
            if bad or (stop_on_singular and any_singular):
                alive = False  # this and every later sample repeat the state of sample i
                stop = float(i)
                if bad:
                    diverged = True
                else:
                    singular = True
                new_sample = False
            else:
                q1, q2, q3, v1, v2, v3 = n1, n2, n3, o1, o2, o3
                new_sample = True
                need_cost = True
        elif i == N:
            break
        if need_cost:  # sample i + 1
            cost = _cost(q1, q2, q3, v1, v2, v3, P)
            need_cost = alive
        E = E + cost
        if i + 1 == N:
            term = cost
    ferr = max(max(max(0.0, abs(q1 - P[P_GQ])), abs(q2 - P[P_GQ + 1])), abs(q3 - P[P_GQ + 2]))
    res[R_E] = E
    res[R_TERM] = term
    res[R_CLR] = clr
    res[R_FERR] = ferr
    res[R_DIV] = 1.0 if diverged else 0.0
    res[R_SING] = 1.0 if singular else 0.0
    res[R_NSING] = nsing
    res[R_STOP] = stop
    res[NR] = q1
    res[NR + 1] = q2
    res[NR + 2] = q3
    res[NR + 3] = v1
    res[NR + 4] = v2
    res[NR + 5] = v3


@njit(cache=True, parallel=True)
def _score_batch(genes, N, dt, stop_on_singular, P, links, circles, x0, res, threads):
    """Rows of ``genes (B, K)`` into ``res (B, NR + 6)``; worker t takes rows t, t + threads, ..."""
    B = genes.shape[0]
    for t in prange(threads):
        P_t = P.copy()  # private copies (no reference counts shared between the cores)
        links_t = links.copy()
        circles_t = circles.copy()
        x0_t = x0.copy()
        row = np.empty(res.shape[1])
        for b in range(t, B, threads):
            _rollout(genes[b].copy(), N, dt, stop_on_singular, P_t, links_t, circles_t, x0_t, row)
            res[b, :] = row


# ---------------------------------------------------------------------------------- the model
@dataclass(frozen=True, eq=False)
class PeerModel:
    """The scenario packed for the peer's compiled rollout.

    Attributes:
        params: a1..a3, b1..b4, kp (3), kv (3), goal q (3) and v (3), W (6), singular_tol, base
            (2), l1, l2 (``NP``,).
        links: per link capsule radius (< 0: none) and segment ends a, b in the link frame (3, 5), m.
        circles: per circle centre (x, y) and radius (O, 3), m.
        x0: start state [q; v] (6,).
        N, dt: RK4 steps and step, s.
        n_psc: number of PSCs (3).
        stop_on_singular: the family's policy is ``"infeasible"``.
    """

    params: np.ndarray
    links: np.ndarray
    circles: np.ndarray
    x0: np.ndarray
    N: int
    dt: float
    n_psc: int = 3
    stop_on_singular: bool = True

    def score(self, genes: Any, threads: int | None = None) -> dict[str, np.ndarray]:
        """Score a population ``genes (B, K)`` (or one sequence ``(K,)``) of PSC indices.

        Args:
            genes: PSC indices 0..2, K <= N segments of equal length.
            threads: rollouts in parallel (default and at most: numba's ``get_num_threads()``).

        Returns:
            ``E``, ``terminal``, ``clearance`` (m), ``final_error`` (rad) ``(B,)`` float;
            ``final_q``, ``final_v`` ``(B, 3)``; ``diverged``, ``singular`` ``(B,)`` bool;
            ``stop`` (last valid sample) and ``singular_events`` ``(B,)`` int64 (the fields of
            ``objectives.RawScores`` the peer computes).

        Raises:
            ScenarioError: bad genes.
        """
        g = np.asarray(genes)
        if g.ndim == 1:
            g = g[None, :]
        if g.ndim != 2 or g.shape[1] < 1 or g.shape[1] > self.N:
            raise ScenarioError(f"genes must be (B, K) with 1 <= K <= N = {self.N}, got shape {g.shape}")
        if g.dtype.kind not in "iu":
            raise ScenarioError(f"genes must be integer PSC indices, got dtype {g.dtype}")
        if g.size and (g.min() < 0 or g.max() >= self.n_psc):
            raise ScenarioError(f"genes must be PSC indices 0..{self.n_psc - 1}")
        g = np.ascontiguousarray(g, dtype=np.int64)
        B = g.shape[0]
        res = np.empty((B, NR + 6))
        nt = max(1, min(get_num_threads() if threads is None else int(threads), get_num_threads(), B))
        if B:
            _score_batch(
                g, self.N, self.dt, self.stop_on_singular, self.params, self.links, self.circles, self.x0, res, nt
            )
        return {
            "E": res[:, R_E].copy(),
            "terminal": res[:, R_TERM].copy(),
            "clearance": res[:, R_CLR].copy(),
            "final_error": res[:, R_FERR].copy(),
            "final_q": res[:, NR : NR + 3].copy(),
            "final_v": res[:, NR + 3 : NR + 6].copy(),
            "diverged": res[:, R_DIV] > 0.5,
            "singular": res[:, R_SING] > 0.5,
            "stop": res[:, R_STOP].astype(np.int64),
            "singular_events": res[:, R_NSING].astype(np.int64),
        }


def _require(ok: bool, what: str) -> None:
    if not ok:
        raise ScenarioError(
            f"the closed-form peer models only {SCENARIO!r} (the paper's 3R arm, joint 3 passive, "
            f"horizontal, frictionless, circles, no path, no torque limits): {what}; use "
            "CompiledEngine"
        )


def peer_model(task: Task | None = None, chain: ChainParams | None = None) -> PeerModel:
    """The peer of ``task`` (default: ``paper-4.1-obstacle``'s).

    Args:
        task: the task; it must be of the kind of ``paper-4.1-obstacle`` (module doc).
        chain: the arm's parameters (default ``kernel.planar_chain(task.arm)``); another one
            gives a deliberately different peer (e.g. a wrong mass, for tests).

    Raises:
        ScenarioError: the task is not one the peer models (the message says why).
    """
    if task is None:
        task = load_scenario(SCENARIO).task
    arm, family = task.arm, task.controllers
    _require(arm.planar, "the arm is spatial")
    _require(arm.n == 3, f"the arm has {arm.n} joints, not 3")
    _require(tuple(arm.passive) == (2,), f"the passive joints are {arm.passive}, not joint 3 alone")
    laws = tuple((c.regulated, c.free) for c in family)
    _require(laws == PAPER_LAWS, f"the PSCs are {laws}, not the paper's laws 1-3")
    _require(family.singular_policy == "infeasible", f"singular policy {family.singular_policy!r}")
    _require(family.torque_limit is None, "torque limits are set")
    _require(task.path_points is None, "the task has a tip path")
    if chain is None:
        chain = planar_chain(arm)
    _require(bool(np.all(chain.sign == 1.0)), f"joint axes {chain.sign.tolist()} are not all +z")
    _require(bool(np.all(chain.gravity == 0.0)), f"in-plane gravity {chain.gravity.tolist()}")
    _require(bool(np.all(chain.damping == 0.0) and np.all(chain.friction == 0.0)), "joint damping or friction")
    _require(
        bool(np.all(np.abs(chain.offset[1:, 1]) <= GEOMETRY_SLACK) and np.all(chain.offset[1:, 0] > 0)),
        f"the joints are not along the links' x axes: offsets {chain.offset.tolist()}",
    )
    _require(
        bool(np.all(np.abs(chain.com[:, 1]) <= GEOMETRY_SLACK)),
        f"the COMs are not on the links' x axes: {chain.com.tolist()}",
    )
    lengths = chain.offset[1:, 0]
    a, b = coefficients(chain.mass, lengths, chain.com[:, 0], chain.izz)
    scene = task.scene
    obstacles = () if scene is None else tuple(scene.obstacles)
    _require(len(obstacles) > 0, "the task has no obstacles")
    _require(all(o.shape == "circle" for o in obstacles), f"obstacle shapes {[o.shape for o in obstacles]}")
    geom = geometry_params(arm, scene)
    obs = geom.obstacles
    _require(
        bool(np.all(obs[:, 0] == KIND_SPHERE) and np.all(np.abs(obs[:, 3]) <= GEOMETRY_SLACK)),
        "an obstacle is out of the arm's plane",
    )
    has = geom.links[:, 0] >= 0.0
    _require(
        bool(np.all(np.abs(geom.links[has][:, [3, 6]]) <= GEOMETRY_SLACK) and np.all(chain.axial == 0.0)),
        "a link capsule is out of the plane",
    )
    P = np.zeros(NP)
    P[P_A1 : P_A3 + 1] = a
    P[P_B1 : P_B4 + 1] = b
    P[P_KP : P_KP + 3] = family.kp
    P[P_KV : P_KV + 3] = family.kv
    P[P_GQ : P_GQ + 3] = task.goal[:3]
    P[P_GV : P_GV + 3] = task.goal[3:]
    P[P_WQ : P_WQ + 3] = task.weights[:3]
    P[P_WV : P_WV + 3] = task.weights[3:]
    P[P_TOL] = family.singular_tol
    P[P_BASE : P_BASE + 2] = chain.offset[0]
    P[P_L1], P[P_L2] = lengths
    links = np.ascontiguousarray(geom.links[:, [0, 1, 2, 4, 5]], dtype=float)
    circles = np.ascontiguousarray(obs[:, [1, 2, 4]], dtype=float)
    return PeerModel(P, links, circles, np.array(task.x0, dtype=float), int(task.N), float(task.dt), len(family), True)


@lru_cache(maxsize=1)
def _default_model() -> PeerModel:
    return peer_model()


def peer_score(genes: Any, threads: int | None = None) -> dict[str, np.ndarray]:
    """Score ``genes (B, K)`` for ``paper-4.1-obstacle`` with the closed-form peer
    (``PeerModel.score``; the model is built once per process)."""
    return _default_model().score(genes, threads)
