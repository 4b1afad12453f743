"""Closed-loop runs on perturbed plants, compiled: a plan controller on R plants under R
disturbances, each run the steps of ``robustness.reference`` (measure with delay and velocity
noise, command, actuate with response, torque noise, clip and pulses, RK4 of the plant).

The plant of run r is its own joint table (masses, COM, inertias, damping, friction: the
kernel's ``joint_table`` of the changed arm), plus a constant rotor matrix added to M(q) and a
smooth Coulomb term cf atan(100 v) added to h. The controller keeps its nominal model:

- a ``SwitchingController``: the PSC law of its segment on the nominal chain (the kernel's own
  ``psc_accelerations``, singular fallback to the collocated PSC), τ = M q̈ + h, τ_P = 0, the
  PSC saturation;
- a ``FeedbackController``: u_k + K_k (x*_k − y), clipped to its limit;
- either ending in its ``Hold`` (u* − K (y ⊖ x*), clipped; engaged after the plan's N steps or,
  with a region, latched once (y ⊖ x*)ᵀ P (y ⊖ x*) ≤ region), else the last step's law goes on.

The law is evaluated once per step on the measured state y (zero-order hold), as in the
reference; a ``continuous`` law (the robust search's) is evaluated at every RK4 stage on the
plant's state, the simulator's own way, so that the unchanged plant gives the simulator's runs.
Runs go in parallel over numba's threads, each worker with private copies of the shared tables
(as ``rollout.score_batch``). ``perturbed_runs`` builds the tables and calls these."""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

from ..sim.simulate import DIVERGENCE_BOUND
from .dynamics import bias, is_singular, kinematics, ldl_solve, mass_matrix, psc_accelerations
from .geometry import min_clearance, path_distance, tip_point
from .params import (
    J_LIM,
    NS,
    NW,
    S_B,
    S_H,
    S_QDD,
    KernelChain,
    KernelScene,
)
from .rollout import sample_cost
from .spatial import bias3, clearance3, kinematics3, mass_matrix3, path_distance3, tip3

__all__ = ["LAW_FEEDBACK", "LAW_SWITCHING", "Law", "Streams", "perturbed_batch", "perturbed_row"]

#: Law kinds.
LAW_SWITCHING, LAW_FEEDBACK = 0, 1
#: The arctan slope of the smooth Coulomb term (``robustness.plants.ATAN_SLOPE``).
ATAN_SLOPE = 100.0

#: A plan controller as tables: ``kind`` (LAW_*), ``steps`` (the plan's N), per step ``genes``
#: (N,) int64 and the PD gains ``KP, KV`` (C, n) (switching); ``U`` (N, n), ``KF`` (N, n, 2n),
#: ``XS`` (N + 1, 2n), ``flim`` (n,) (feedback; zero rows on passive joints); the hold:
#: ``has_hold``, ``hu`` (n,), ``hK`` (n, 2n), ``hx`` (2n,), ``hlim`` (n,), ``hP`` (2n, 2n) and
#: ``hregion`` (< 0: none); the observer in front of it (``control.Observed``): ``est`` and its
#: ``edt``, ``ealpha``, ``ebeta``, ``egamma``; ``continuous``: the law at every RK4 stage on the
#: plant's state (the simulator's own way, ``sim.simulate.rollout``) instead of once per step on
#: the measurement (no disturbance then).
Law = namedtuple(
    "Law",
    "kind steps genes KP KV U KF XS flim has_hold hu hK hx hlim hP hregion est edt ealpha ebeta egamma continuous",
)
#: The runs' plants and disturbances: ``JP`` (R, n, NJ), ``T3P`` (R, n, NT), ``rotor`` (R, n, n),
#: ``coulomb`` (R, n), ``delay`` (R,) int64, ``response`` (R,), and the streams ``vnoise``,
#: ``tnoise``, ``pulses`` (R, N, n) (or (R, 0, n): none).
Streams = namedtuple("Streams", "JP T3P rotor coulomb delay response vnoise tnoise pulses")


@njit(cache=True, inline="always")
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, inline="always")
def _nominal_torque(c, y, n, chain, KP, KV, S, W, M, A, G, tau):
    """The PSC c's torque at the measured state y (2n,) on the nominal chain into tau (n,)."""
    J, passive = chain.J, chain.passive
    q = y[:n]
    v = y[n:]
    if chain.spatial:
        kinematics3(q, chain.T3, W)
        mass_matrix3(chain.T3, W, M)
        bias3(J, chain.T3, chain.gx, chain.gy, chain.gz, v, W, S)
    else:
        kinematics(q, J, S)
        mass_matrix(J, S, M)
        bias(J, chain.gx, chain.gy, v, S)
    if chain.ctrl[c, 0] == 0 and is_singular(c, M, passive, chain.ctrl, chain.tol, A, G):
        c = 0
    psc_accelerations(c, q, v, J, KP, KV, M, passive, chain.ctrl, A, S)
    for i in range(n):
        s2 = 0.0
        for j in range(n):
            s2 = s2 + M[i, j] * S[S_QDD, j]
        tau[i] = s2 + S[S_H, i]
    for a in range(passive.shape[0]):
        tau[passive[a]] = 0.0
    if chain.has_limit:
        for i in range(n):
            lim = J[i, J_LIM]
            tau[i] = min(max(tau[i], -lim), lim)


@njit(cache=True)
def _command(k, y, n, chain, law, latched, S, W, M, A, G, e, tau):
    """The law's torque at step k for the measured state y into tau; returns the latch."""
    hold = k >= law.steps
    if law.has_hold:
        for j in range(2 * n):
            d = y[j] - law.hx[j]
            e[j] = _wrap(d) if j < n else d
        if law.hregion >= 0.0 and not latched:
            s = 0.0
            for i in range(2 * n):
                for j in range(2 * n):
                    s = s + e[i] * law.hP[i, j] * e[j]
            if s <= law.hregion:
                latched = True
        hold = hold or latched
    if hold:
        for i in range(n):
            s = law.hu[i]
            for j in range(2 * n):
                s = s - law.hK[i, j] * e[j]
            tau[i] = min(max(s, -law.hlim[i]), law.hlim[i])
        return latched
    ks = min(k, law.steps - 1)
    if law.kind == LAW_SWITCHING:
        _nominal_torque(law.genes[ks], y, n, chain, law.KP, law.KV, S, W, M, A, G, tau)
    else:
        for i in range(n):
            s = law.U[ks, i]
            for j in range(2 * n):
                s = s + law.KF[ks, i, j] * (law.XS[ks, j] - y[j])
            tau[i] = min(max(s, -law.flim[i]), law.flim[i])
    return latched


@njit(cache=True)
def _plant_forward(q, v, a, n, chain, JP, T3P, rot, cf, S, W, M, L):
    """The plant's kinematics of q and its q̈ for torque a into S[S_QDD]."""
    _kin(q, chain, JP, T3P, S, W)
    if chain.spatial:
        mass_matrix3(T3P, W, M)
        bias3(JP, T3P, chain.gx, chain.gy, chain.gz, v, W, S)
    else:
        mass_matrix(JP, S, M)
        bias(JP, chain.gx, chain.gy, v, S)
    for i in range(n):
        for j in range(n):
            M[i, j] = M[i, j] + rot[i, j]
        S[S_B, i] = a[i] - (S[S_H, i] + cf[i] * math.atan(ATAN_SLOPE * v[i]))
    ldl_solve(M, L, S)


@njit(cache=True, inline="always")
def _kin(q, chain, JP, T3P, S, W):
    if chain.spatial:
        kinematics3(q, T3P, W)
    else:
        kinematics(q, JP, S)


@njit(cache=True)
def _measure_sample(chain, scene, S, W, clr, dev):
    """Clearance and path distance of the sample whose kinematics are in S or W."""
    if scene.obs.shape[0] > 0:
        d = clearance3(W, scene.links, scene.obs) if chain.spatial else min_clearance(S, scene.links, scene.obs)
        clr = min(clr, d)
    if scene.path.shape[0] >= 2:
        if chain.spatial:
            tx, ty, tz = tip3(W, chain.tip_link, chain.tipx, chain.tipy, chain.tipz)
            d = path_distance3(tx, ty, tz, scene.path)
        else:
            tx, ty = tip_point(S, chain.tip_link, chain.tipx, chain.tipy)
            d = path_distance(tx, ty, scene.path)
        dev = max(dev, d)
    return clr, dev


@njit(cache=True)
def _sample_measures(q, chain, JP, T3P, scene, S, W, clr, dev):
    """The clearance and path distance of the sample q (folded into clr, dev)."""
    _kin(q, chain, JP, T3P, S, W)
    return _measure_sample(chain, scene, S, W, clr, dev)


@njit(cache=True)
def perturbed_row(r, x0, N, dt, limit, chain, law, scene, st, res, record, rq, rv, rtau):
    """Run r of the streams ``st`` (``Streams``) under ``law`` (``Law``) on the nominal ``chain``
    (``KernelChain``; its J for the controller, its gravity, tip and frames for the plant) and
    ``scene`` (``KernelScene``) into ``res`` (2n + 5,): final x, clearance, deviation, diverged,
    E over samples 1..N and the terminal sample's cost (goal and weights of the chain's J; a
    diverged run's later samples repeat its last state, as in ``rollout``).
    With ``record``: q, v (N+1, n) and the applied torques (N, n) into rq, rv, rtau."""
    n = x0.shape[0] // 2
    p = chain.passive.shape[0]
    JP, T3P, rot, cf = st.JP[r], st.T3P[r], st.rotor[r], st.coulomb[r]
    d = st.delay[r]
    kresp = st.response[r]
    has_vn = st.vnoise.shape[1] > 0
    has_tn = st.tnoise.shape[1] > 0
    has_pu = st.pulses.shape[1] > 0
    measured = scene.obs.shape[0] > 0 or scene.path.shape[0] >= 2  # else clearance and deviation stay inf, 0
    S = np.empty((NS, n))
    W = np.empty((NW, n))
    Sp = np.empty((NS, n))
    Wp = np.empty((NW, n))
    M = np.empty((n, n))
    Mp = np.empty((n, n))
    L = np.empty((n, n))
    A = np.empty((max(p, 1), max(p, 1)))
    G = np.empty((max(p, 1), max(p, 1)))
    hist = np.empty((d + 1, 2 * n))
    y = np.empty(2 * n)
    xh = np.empty(2 * n)
    e = np.zeros(2 * n)
    u = np.empty(n)
    a = np.zeros(n)
    q = x0[:n].copy()
    v = x0[n:].copy()
    qs = np.empty(n)
    vs = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    v2 = np.empty(n)
    v3 = np.empty(n)
    v4 = np.empty(n)
    qn = np.empty(n)
    vn = np.empty(n)
    clr = np.inf
    dev = 0.0
    E = 0.0
    term = 0.0
    diverged = False
    latched = False
    h2 = 0.5 * dt
    if record:
        rq[0, :] = q
        rv[0, :] = v
    cont = law.continuous
    for k in range(N):
        if not cont:  # the measurement, the observer, the command and the actuator, once per step
            slot = k % (d + 1)
            hist[slot, :n] = q
            hist[slot, n:] = v
            src = max(k - d, 0) % (d + 1)
            for j in range(2 * n):
                y[j] = hist[src, j]
            if has_vn:
                for j in range(n):
                    y[n + j] = y[n + j] + st.vnoise[r, k, j]
            if law.est:  # control.Observer.update, the same operations
                if k == 0:
                    for j in range(2 * n):
                        xh[j] = y[j]
                else:
                    for j in range(n):
                        qp = xh[j] + law.edt * xh[n + j]
                        vp = xh[n + j]
                        rr = y[j] - qp
                        xh[j] = qp + law.ealpha * rr
                        xh[n + j] = vp + (law.ebeta / law.edt) * rr + law.egamma * (y[n + j] - vp)
                for j in range(2 * n):
                    y[j] = xh[j]
            latched = _command(k, y, n, chain, law, latched, S, W, M, A, G, e, u)
            for j in range(n):
                aj = a[j] + kresp * (u[j] - a[j])
                if has_tn:
                    aj = aj + st.tnoise[r, k, j]
                aj = min(max(aj, -limit[j]), limit[j])
                if has_pu:
                    aj = aj + st.pulses[r, k, j]
                a[j] = aj
            if record:
                rtau[k, :] = a
        # RK4 of the plant with a held (the stages' pieces are calls: compiled once each)
        if measured:
            clr, dev = _sample_measures(q, chain, JP, T3P, scene, Sp, Wp, clr, dev)
        for stg in range(4):
            if stg == 0:
                for j in range(n):
                    qs[j] = q[j]
                    vs[j] = v[j]
            elif stg == 1:
                for j in range(n):
                    qs[j] = q[j] + h2 * v[j]
                    vs[j] = v[j] + h2 * k1[j]
                    v2[j] = vs[j]
            elif stg == 2:
                for j in range(n):
                    qs[j] = q[j] + h2 * v2[j]
                    vs[j] = v[j] + h2 * k2[j]
                    v3[j] = vs[j]
            else:
                for j in range(n):
                    qs[j] = q[j] + dt * v3[j]
                    vs[j] = v[j] + dt * k3[j]
                    v4[j] = vs[j]
            if cont:  # the plan's own law at every stage (no measurement, no actuator)
                for j in range(n):
                    y[j] = qs[j]
                    y[n + j] = vs[j]
                latched = _command(k, y, n, chain, law, latched, S, W, M, A, G, e, u)
                for j in range(n):
                    a[j] = min(max(u[j], -limit[j]), limit[j])
                if record and stg == 0:
                    rtau[k, :] = a
            _plant_forward(qs, vs, a, n, chain, JP, T3P, rot, cf, Sp, Wp, Mp, L)
            for j in range(n):
                if stg == 0:
                    k1[j] = Sp[S_QDD, j]
                elif stg == 1:
                    k2[j] = Sp[S_QDD, j]
                elif stg == 2:
                    k3[j] = Sp[S_QDD, j]
                else:
                    k4[j] = Sp[S_QDD, j]
        bad = False
        for j in range(n):
            qn[j] = q[j] + dt / 6.0 * (v[j] + 2 * v2[j] + 2 * v3[j] + v4[j])
            vn[j] = v[j] + dt / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j])
            if not (abs(qn[j]) < DIVERGENCE_BOUND and abs(vn[j]) < DIVERGENCE_BOUND):
                bad = True
        if bad:
            diverged = True
            term = sample_cost(q, v, chain.J)
            E = E + (N - k) * term
            if record:
                for i in range(k + 1, N + 1):
                    rq[i, :] = q
                    rv[i, :] = v
            break
        for j in range(n):
            q[j] = qn[j]
            v[j] = vn[j]
        c = sample_cost(q, v, chain.J)
        E = E + c
        if k + 1 == N:
            term = c
        if record:
            rq[k + 1, :] = q
            rv[k + 1, :] = v
    if measured and not diverged:  # sample N's measures
        clr, dev = _sample_measures(q, chain, JP, T3P, scene, Sp, Wp, clr, dev)
    res[:n] = q
    res[n : 2 * n] = v
    res[2 * n] = clr
    res[2 * n + 1] = dev
    res[2 * n + 2] = 1.0 if diverged else 0.0
    res[2 * n + 3] = E
    res[2 * n + 4] = term


@njit(cache=True, parallel=True)
def perturbed_batch(x0, N, dt, limit, chain, law, scene, st, res, threads):
    """Every run of ``st`` into ``res (R, 2n + 3)``; worker t takes runs t, t + threads, ..."""
    R = res.shape[0]
    n = x0.shape[0] // 2
    record = N < 0
    for t in prange(threads):
        chain_t = KernelChain(
            chain.J.copy(),
            chain.gx,
            chain.gy,
            chain.ctrl.copy(),
            chain.passive.copy(),
            chain.tol,
            chain.stop_on_singular,
            chain.has_limit,
            chain.tip_link,
            chain.tipx,
            chain.tipy,
            chain.spatial,
            chain.T3.copy(),
            chain.gz,
            chain.tipz,
        )
        law_t = Law(
            law.kind,
            law.steps,
            law.genes.copy(),
            law.KP.copy(),
            law.KV.copy(),
            law.U.copy(),
            law.KF.copy(),
            law.XS.copy(),
            law.flim.copy(),
            law.has_hold,
            law.hu.copy(),
            law.hK.copy(),
            law.hx.copy(),
            law.hlim.copy(),
            law.hP.copy(),
            law.hregion,
            law.est,
            law.edt,
            law.ealpha,
            law.ebeta,
            law.egamma,
            law.continuous,
        )
        scene_t = KernelScene(scene.links.copy(), scene.obs.copy(), scene.path.copy())
        x0_t = x0.copy()
        lim_t = limit.copy()
        row = np.empty(res.shape[1])
        dummy = np.empty((1, n))
        for r in range(t, R, threads):
            perturbed_row(r, x0_t, N, dt, lim_t, chain_t, law_t, scene_t, st, row, record, dummy, dummy, dummy)
            res[r] = row
