"""The kernel's rollouts, compiled: one rollout row, the parallel batch scorer, the recorded
trajectory and the probe of a stage's pieces (package doc).

The compiled functions take the chain, the scene and the time grid as named tuples of arrays and
scalars (``params.KernelChain``, ``KernelScene``, ``KernelGrid``); inside, they are unpacked
into locals once, so the inlined stage is the same code as with positional arguments. Chains
of 3 joints run the unrolled pieces of ``unrolled`` (bit-identical to the loops) in the rollout
and in the probe alike, so the construction-time checks see the code that scores.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..sim.simulate import DIVERGENCE_BOUND
from .dynamics import bias, is_singular, kinematics, mass_matrix, psc_accelerations, torque_and_forward
from .geometry import min_clearance, path_distance, tip_point
from .params import (
    J_GQ,
    J_GV,
    J_KP,
    J_KV,
    J_WQ,
    J_WV,
    NRES,
    NS,
    NW,
    NX,
    REC_ALIVE,
    REC_CLR,
    REC_DEV,
    REC_DIV,
    REC_E,
    REC_NSAT,
    REC_NSING,
    REC_SING,
    REC_STOP,
    RES_CLR,
    RES_DEV,
    RES_DIV,
    RES_E,
    RES_FERR,
    RES_NSAT,
    RES_NSING,
    RES_SING,
    RES_STOP,
    RES_TERM,
    S_H,
    S_QDD,
    S_TAU,
    X_A1,
    X_A2,
    X_A3,
    X_A4,
    X_Q,
    X_QN,
    X_QS,
    X_V,
    X_V2,
    X_V3,
    X_V4,
    X_VN,
    X_VS,
    KernelChain,
    KernelGrid,
    KernelScene,
    Recording,
)
from .spatial import bias3, clearance3, kinematics3, mass_matrix3, path_distance3, tip3
from .unrolled import bias_3, kinematics_3, mass_matrix_3, stage_3p1, torque_and_forward_3

__all__ = ["probe", "record_trajectory", "rollout_row", "sample_cost", "score_batch"]


@njit(cache=True)
def probe(q, v, index, chain, scene):
    """Every piece of a stage at states q, v (B, n) with PSC ``index[b]`` of ``chain``
    (``KernelChain``; its ``stop_on_singular`` is not used) and the obstacles of ``scene``
    (``KernelScene``; its path is not used), for the checks and tests: M (B, n, n), h (B, n),
    the PSC's q̈ (B, n), singular flags (B,), τ (B, n), the physics' q̈ (B, n), the minimum
    signed distance (B,) (inf without obstacles), tip (B, d) (d = 3 for a spatial chain, else 2)."""
    J, gx, gy, ctrl, passive, tol = chain.J, chain.gx, chain.gy, chain.ctrl, chain.passive, chain.tol
    has_limit, tip_link, tipx, tipy = chain.has_limit, chain.tip_link, chain.tipx, chain.tipy
    spatial, T3, gz, tipz = chain.spatial, chain.T3, chain.gz, chain.tipz
    links, obs = scene.links, scene.obs
    B, n = q.shape
    p = passive.shape[0]
    S = np.empty((NS, n))
    W = np.empty((NW, n))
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
    tip = np.empty((B, 3 if spatial else 2))
    C = ctrl.shape[0]
    KP = np.empty((C, n))
    KV = np.empty((C, n))
    for c in range(C):
        for j in range(n):
            KP[c, j] = J[j, J_KP]
            KV[c, j] = J[j, J_KV]
    fused = (not spatial) and n == 3 and p == 1
    for b in range(B):
        Mb = M[b]
        if spatial:
            kinematics3(q[b], T3, W)
            mass_matrix3(T3, W, Mb)
            bias3(J, T3, gx, gy, gz, v[b], W, S)
            if obs.shape[0] > 0:
                clr[b] = clearance3(W, links, obs)
            tip[b, 0], tip[b, 1], tip[b, 2] = tip3(W, tip_link, tipx, tipy, tipz)
        elif n == 3:  # the pieces rollout_row runs (the checks see them)
            kinematics_3(q[b], J, S)
            mass_matrix_3(J, S, Mb)
            bias_3(J, gx, gy, v[b], S)
            if obs.shape[0] > 0:
                clr[b] = min_clearance(S, links, obs)
            tip[b, 0], tip[b, 1] = tip_point(S, tip_link, tipx, tipy)
        else:
            kinematics(q[b], J, S)
            mass_matrix(J, S, Mb)
            bias(J, gx, gy, v[b], S)
            if obs.shape[0] > 0:
                clr[b] = min_clearance(S, links, obs)
            tip[b, 0], tip[b, 1] = tip_point(S, tip_link, tipx, tipy)
        h[b] = S[S_H]
        if fused:  # the generated stage rollout_row runs (the checks see it)
            _c, singular[b], _sat, qdd[b, 0], qdd[b, 1], qdd[b, 2] = stage_3p1(
                False, index[b], q[b], v[b], J, gx, gy, KP, KV, ctrl, passive, tol, has_limit, S
            )
            acc[b] = S[S_QDD]
            tau[b] = S[S_TAU]
            continue
        c = index[b]
        if ctrl[c, 0] == 0 and is_singular(c, Mb, passive, ctrl, tol, A, G):
            c = 0
            singular[b] = True
        psc_accelerations(c, q[b], v[b], J, KP, KV, Mb, passive, ctrl, A, S)
        qdd[b] = S[S_QDD]
        if n == 3:
            torque_and_forward_3(J, Mb, passive, has_limit, S)
        else:
            torque_and_forward(J, Mb, L, passive, has_limit, S)
        acc[b] = S[S_QDD]
        tau[b] = S[S_TAU]
    return M, h, qdd, singular, tau, acc, clr, tip


@njit(cache=True, inline="always")
def sample_cost(q, v, J):
    """e_iᵀ W e_i of one sample, in the order of ``objectives.state_cost``."""
    n = q.shape[0]
    s1 = 0.0
    s2 = 0.0
    for j in range(n):
        e = q[j] - J[j, J_GQ]
        s1 = s1 + e * e * J[j, J_WQ]
    for j in range(n):
        e = v[j] - J[j, J_GV]
        s2 = s2 + e * e * J[j, J_WV]
    return s1 + s2


@njit(cache=True)
def rollout_row(genes, seg, KP, KV, start, i0, grid, chain, scene, res, rec, store, record, out):
    """One rollout of ``genes (K,)`` whose segment k starts at step ``seg[k]`` (``seg[0] = 0``,
    increasing), with the PD gains ``KP, KV (C, n)`` per PSC, from the state record ``start``
    at sample ``i0`` (0, or the first step of a segment, with the record left there by an
    identical prefix), on the time grid ``grid`` (``KernelGrid``; its boundaries place the
    records) with ``chain`` (``KernelChain``) and ``scene`` (``KernelScene``).

    Writes the result row ``res`` and, if ``store``, the record of every later segment boundary
    into ``rec (K, R)`` (row k: the state at the first step of segment k and the partial sums
    including that sample); if ``record``, the trajectory into ``out`` (``Recording``: q, v,
    tau (N+1, n), active (N+1,), tip (N+1, d), d = 3 spatial, else 2). Each piece is inlined once
    (compile time).
    """
    N, dt, boundaries = grid.N, grid.dt, grid.boundaries
    J, gx, gy, ctrl, passive, tol = chain.J, chain.gx, chain.gy, chain.ctrl, chain.passive, chain.tol
    stop_on_singular, has_limit = chain.stop_on_singular, chain.has_limit
    tip_link, tipx, tipy = chain.tip_link, chain.tipx, chain.tipy
    spatial, T3, gz, tipz = chain.spatial, chain.T3, chain.gz, chain.tipz
    links, obs, path = scene.links, scene.obs, scene.path
    rq, rv, rtau, ract, rtip = out.q, out.v, out.tau, out.active, out.tip
    n = J.shape[0]
    p = passive.shape[0]
    K = genes.shape[0]
    has_obstacles = obs.shape[0] > 0
    has_path = path.shape[0] >= 2
    o = 2 * n
    S = np.empty((NS, n))
    W = np.empty((NW, n))
    X = np.empty((NX, n))
    M = np.empty((n, n))
    L = np.empty((n, n))
    A = np.empty((p, p))
    G = np.empty((p, p))
    q = X[X_Q]
    v = X[X_V]
    qs = X[X_QS]
    vs = X[X_VS]
    for j in range(n):
        q[j] = start[j]
        v[j] = start[n + j]
    E = start[o + REC_E]
    clr = start[o + REC_CLR]
    dev = start[o + REC_DEV]
    nsing = start[o + REC_NSING]
    nsat = start[o + REC_NSAT]
    alive = start[o + REC_ALIVE] > 0.5
    stop = start[o + REC_STOP]
    diverged = start[o + REC_DIV] > 0.5
    singular = start[o + REC_SING] > 0.5
    term = 0.0
    cost = 0.0
    h2 = 0.5 * dt
    sixth = dt / 6.0
    nb = 1  # next segment boundary to record
    while nb < K and boundaries[nb] <= i0:
        nb += 1
    sg = 0  # the segment of step i: the last k with seg[k] <= i
    while sg + 1 < K and seg[sg + 1] <= i0:
        sg += 1
    fused = (not spatial) and n == 3 and p == 1  # the paper arm's case: one generated stage
    new_sample = i0 == 0  # sample i's clearance and deviation are still to be counted
    need_cost = True  # the frozen state's cost is still to be computed
    for i in range(i0, N + 1):
        # ---- sample i: the kinematics for stage 1, clearance, tip, deviation
        if alive:
            if spatial:
                kinematics3(q, T3, W)
            elif n == 3:
                kinematics_3(q, J, S)
            else:
                kinematics(q, J, S)
            if new_sample:
                if has_obstacles:
                    d = clearance3(W, links, obs) if spatial else min_clearance(S, links, obs)
                    if d < clr:
                        clr = d
                if has_path or record:
                    if spatial:
                        tx, ty, tz = tip3(W, tip_link, tipx, tipy, tipz)
                    else:
                        tx, ty = tip_point(S, tip_link, tipx, tipy)
                        tz = 0.0
                    if has_path:
                        d = path_distance3(tx, ty, tz, path) if spatial else path_distance(tx, ty, path)
                        if d > dev:
                            dev = d
                    if record:
                        rtip[i, 0] = tx
                        rtip[i, 1] = ty
                        if spatial:
                            rtip[i, 2] = tz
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
            rec[nb, o + REC_E] = E
            rec[nb, o + REC_CLR] = clr
            rec[nb, o + REC_DEV] = dev
            rec[nb, o + REC_NSING] = nsing
            rec[nb, o + REC_NSAT] = nsat
            rec[nb, o + REC_ALIVE] = 1.0 if alive else 0.0
            rec[nb, o + REC_STOP] = stop
            rec[nb, o + REC_DIV] = 1.0 if diverged else 0.0
            rec[nb, o + REC_SING] = 1.0 if singular else 0.0
            nb += 1
        # ---- step i (only stage 1 at i = N: the torque of the last sample)
        if alive:
            while sg + 1 < K and seg[sg + 1] <= i:
                sg += 1
            gene = genes[K - 1] if i == N else genes[sg]
            any_singular = False
            for st in range(1 if i == N else 4):  # the RK4 stages of simulate.rollout
                if st == 1:
                    for j in range(n):
                        qs[j] = q[j] + h2 * v[j]
                        vs[j] = v[j] + h2 * X[X_A1, j]
                elif st == 2:
                    for j in range(n):
                        X[X_V2, j] = v[j] + h2 * X[X_A1, j]
                        X[X_V3, j] = v[j] + h2 * X[X_A2, j]
                        qs[j] = q[j] + h2 * X[X_V2, j]
                        vs[j] = X[X_V3, j]
                elif st == 3:
                    for j in range(n):
                        X[X_V4, j] = v[j] + dt * X[X_A3, j]
                        qs[j] = q[j] + dt * X[X_V3, j]
                        vs[j] = X[X_V4, j]
                else:
                    for j in range(n):
                        qs[j] = q[j]
                        vs[j] = v[j]
                if fused:  # the whole stage in locals (unrolled.stage_3p1: the same operations)
                    c, fell_back, saturated, _x0, _x1, _x2 = stage_3p1(
                        st > 0, gene, qs, vs, J, gx, gy, KP, KV, ctrl, passive, tol, has_limit, S
                    )
                    if fell_back:
                        nsing += 1.0
                        any_singular = True
                    if saturated:
                        nsat += 1.0
                else:
                    if spatial:
                        if st > 0:  # stage 1 uses the kinematics of sample i
                            kinematics3(qs, T3, W)
                        mass_matrix3(T3, W, M)
                        bias3(J, T3, gx, gy, gz, vs, W, S)
                    else:
                        if st > 0:
                            if n == 3:
                                kinematics_3(qs, J, S)
                            else:
                                kinematics(qs, J, S)
                        if n == 3:  # the unrolled copies (unroll.py): the same operations, bit-identical
                            mass_matrix_3(J, S, M)
                            bias_3(J, gx, gy, vs, S)
                        else:
                            mass_matrix(J, S, M)
                            bias(J, gx, gy, vs, S)
                    c = gene
                    if ctrl[c, 0] == 0 and is_singular(c, M, passive, ctrl, tol, A, G):
                        c = 0  # fall back to the collocated PSC for this stage
                        nsing += 1.0
                        any_singular = True
                    psc_accelerations(c, qs, vs, J, KP, KV, M, passive, ctrl, A, S)
                    if n == 3:
                        saturated = torque_and_forward_3(J, M, passive, has_limit, S)
                    else:
                        saturated = torque_and_forward(J, M, L, passive, has_limit, S)
                    if saturated:
                        nsat += 1.0
                for j in range(n):
                    X[X_A1 + st, j] = S[S_QDD, j]
                if st == 0 and record:
                    ract[i] = c
                    for j in range(n):
                        rtau[i, j] = S[S_TAU, j]
            if i == N:
                break
            bad = False
            for j in range(n):
                qn = q[j] + sixth * (v[j] + 2 * X[X_V2, j] + 2 * X[X_V3, j] + X[X_V4, j])
                vn = v[j] + sixth * (X[X_A1, j] + 2 * X[X_A2, j] + 2 * X[X_A3, j] + X[X_A4, j])
                X[X_QN, j] = qn
                X[X_VN, j] = vn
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
                    q[j] = X[X_QN, j]
                    v[j] = X[X_VN, j]
                new_sample = True
                need_cost = True
        elif i == N:
            break
        # ---- sample i + 1: E (a frozen state's cost is computed once and repeated)
        if need_cost:
            cost = sample_cost(q, v, J)
            need_cost = alive
        E = E + cost
        if i + 1 == N:
            term = cost
    ferr = 0.0
    for j in range(n):
        ferr = max(ferr, abs(q[j] - J[j, J_GQ]))
    res[RES_E] = E
    res[RES_TERM] = term
    res[RES_CLR] = clr
    res[RES_DEV] = dev
    res[RES_FERR] = ferr
    res[RES_DIV] = 1.0 if diverged else 0.0
    res[RES_SING] = 1.0 if singular else 0.0
    res[RES_NSING] = nsing
    res[RES_NSAT] = nsat
    res[RES_STOP] = stop
    res[NRES : NRES + n] = q
    res[NRES + n : NRES + 2 * n] = v


@njit(cache=True, parallel=True)
def score_batch(genes, segs, KPs, KVs, starts, i0s, grid, chain, scene, res, recs, store, threads):
    """Score the rows of ``genes (B, K)`` with their segment starts ``segs (B, K)`` and gains
    ``KPs, KVs (B, C, n)`` (a leading axis of 1: the same for every row) from their start
    records ``starts (B, R)`` at samples ``i0s (B,)`` into ``res (B, NRES + 2n)`` (and, if
    ``store``, their segment-boundary records into ``recs (B, K, R)``), in parallel: worker t
    takes rows t, t + threads, ... (rows come sorted by decreasing work, so the workers finish
    together whatever numba's own chunking)."""
    B = genes.shape[0]
    N, dt, boundaries = grid.N, grid.dt, grid.boundaries
    J, gx, gy, ctrl, passive, tol = chain.J, chain.gx, chain.gy, chain.ctrl, chain.passive, chain.tol
    stop_on_singular, has_limit = chain.stop_on_singular, chain.has_limit
    tip_link, tipx, tipy = chain.tip_link, chain.tipx, chain.tipy
    links, obs, path = scene.links, scene.obs, scene.path
    n = J.shape[0]
    record = N < 0  # False, typed as a run-time bool: one compiled rollout_row serves both callers
    for t in prange(threads):
        # private arrays only: reference counts of arrays shared by the threads (or of views
        # into them) would bounce between the cores at every step
        grid_t = KernelGrid(N, dt, boundaries.copy())
        chain_t = KernelChain(
            J.copy(),
            gx,
            gy,
            ctrl.copy(),
            passive.copy(),
            tol,
            stop_on_singular,
            has_limit,
            tip_link,
            tipx,
            tipy,
            chain.spatial,
            chain.T3.copy(),
            chain.gz,
            chain.tipz,
        )
        scene_t = KernelScene(links.copy(), obs.copy(), path.copy())
        res_b = np.empty(res.shape[1])
        recs_b = np.empty((recs.shape[1], recs.shape[2]))
        dummy = np.empty((1, n))
        out_t = Recording(dummy, dummy, dummy, np.empty(1, dtype=np.int64), np.empty((1, 2)))
        seg_t, kp_t, kv_t = segs[0].copy(), KPs[0].copy(), KVs[0].copy()  # shared by every row (leading axis 1)
        for b in range(t, B, threads):
            if segs.shape[0] > 1:
                seg_t = segs[b].copy()
            if KPs.shape[0] > 1:
                kp_t = KPs[b].copy()
            if KVs.shape[0] > 1:
                kv_t = KVs[b].copy()
            rollout_row(
                genes[b].copy(),
                seg_t,
                kp_t,
                kv_t,
                starts[b].copy(),
                i0s[b],
                grid_t,
                chain_t,
                scene_t,
                res_b,
                recs_b,
                store,
                record,
                out_t,
            )
            res[b] = res_b
            if store:
                recs[b] = recs_b


@njit(cache=True)
def record_trajectory(genes, seg, KP, KV, start, grid, chain, scene):
    """One recorded rollout of ``genes (K,)`` with segment starts ``seg (K,)`` and gains
    ``KP, KV (C, n)`` from the state record ``start``: (result row, q, v, tau, active, tip)."""
    N = grid.N
    n = chain.J.shape[0]
    res = np.empty(NRES + 2 * n)
    rec = np.empty((1, 1))
    out = Recording(
        np.empty((N + 1, n)),
        np.empty((N + 1, n)),
        np.zeros((N + 1, n)),
        np.zeros(N + 1, dtype=np.int64),
        np.empty((N + 1, 3 if chain.spatial else 2)),
    )
    record = N >= 0  # True and store False, as run-time bools (see score_batch)
    rollout_row(genes, seg, KP, KV, start, N - N, grid, chain, scene, res, rec, not record, record, out)
    return res, out.q, out.v, out.tau, out.active, out.tip
