"""The kernel's planar dynamics, compiled: kinematics, M(q) by CRBA, h(q, v) by RNEA with joint
friction, the PSC law with its singular test, τ and the physics' q̈ by LDLᵀ (package doc).

Each function works in place on the rollout's scratch arrays (layouts in ``params``) and is
inlined into its caller (numba ``inline="always"``): a stage of a 3-link arm is a few hundred
floating-point operations, so call overhead matters (inlining is several times faster than calls
that pass arrays, at the price of a longer first compilation, which ``cache=True`` pays once).
"""

from __future__ import annotations

import math

from numba import njit

from .params import (
    J_CX,
    J_CY,
    J_DAMP,
    J_FRIC,
    J_GQ,
    J_IZZ,
    J_LIM,
    J_MASS,
    J_OX,
    J_OY,
    J_SIGN,
    S_AX,
    S_AY,
    S_B,
    S_CS,
    S_D,
    S_H,
    S_HX,
    S_HY,
    S_ID,
    S_JC,
    S_PD,
    S_PX,
    S_PY,
    S_QDD,
    S_RHS,
    S_SN,
    S_TAU,
    S_W,
    S_WX,
    S_WY,
    S_X,
)

__all__ = [
    "bias",
    "gauss_solve",
    "is_singular",
    "kinematics",
    "ldl_solve",
    "mass_matrix",
    "psc_accelerations",
    "sym_eig_extremes",
    "torque_and_forward",
]


@njit(cache=True, inline="always")
def kinematics(q, J, S):
    """Absolute link angles (cos, sin), joint positions P and world COM offsets into S."""
    n = q.shape[0]
    th = 0.0
    px = J[0, J_OX]
    py = J[0, J_OY]
    for i in range(n):
        if i > 0:
            c0 = S[S_CS, i - 1]
            s0 = S[S_SN, i - 1]
            px = px + (c0 * J[i, J_OX] - s0 * J[i, J_OY])
            py = py + (s0 * J[i, J_OX] + c0 * J[i, J_OY])
        th = th + J[i, J_SIGN] * q[i]
        c = math.cos(th)
        s = math.sin(th)
        S[S_CS, i] = c
        S[S_SN, i] = s
        S[S_PX, i] = px
        S[S_PY, i] = py
        S[S_WX, i] = c * J[i, J_CX] - s * J[i, J_CY]
        S[S_WY, i] = s * J[i, J_CX] + c * J[i, J_CY]


@njit(cache=True, inline="always")
def mass_matrix(J, S, M):
    """Planar CRBA: M (n, n) from the kinematics in S."""
    n = J.shape[0]
    mc = 0.0
    hx = 0.0
    hy = 0.0
    jc = 0.0
    for j in range(n - 1, -1, -1):
        if j < n - 1:
            rx = S[S_PX, j + 1] - S[S_PX, j]
            ry = S[S_PY, j + 1] - S[S_PY, j]
            jc = jc + 2.0 * (rx * hx + ry * hy) + mc * (rx * rx + ry * ry)
            hx = hx + mc * rx
            hy = hy + mc * ry
        m = J[j, J_MASS]
        wx = S[S_WX, j]
        wy = S[S_WY, j]
        jc = jc + (J[j, J_IZZ] + m * (wx * wx + wy * wy))
        hx = hx + m * wx
        hy = hy + m * wy
        mc = mc + m
        S[S_JC, j] = jc
        S[S_HX, j] = hx
        S[S_HY, j] = hy
    for j in range(n):
        sj = J[j, J_SIGN]
        pjx = S[S_PX, j]
        pjy = S[S_PY, j]
        jc = S[S_JC, j]
        hx = S[S_HX, j]
        hy = S[S_HY, j]
        for i in range(j + 1):
            val = J[i, J_SIGN] * sj * (jc + (pjx - S[S_PX, i]) * hx + (pjy - S[S_PY, i]) * hy)
            M[i, j] = val
            M[j, i] = val


@njit(cache=True, inline="always")
def bias(J, gx, gy, v, S):
    """Planar RNEA with zero acceleration plus joint friction: h into S[S_H]."""
    n = J.shape[0]
    w = 0.0
    ax = -gx
    ay = -gy
    for i in range(n):
        w = w + J[i, J_SIGN] * v[i]
        w2 = w * w
        S[S_AX, i] = ax - w2 * S[S_WX, i]
        S[S_AY, i] = ay - w2 * S[S_WY, i]
        if i < n - 1:
            ax = ax - w2 * (S[S_PX, i + 1] - S[S_PX, i])
            ay = ay - w2 * (S[S_PY, i + 1] - S[S_PY, i])
    fx = 0.0
    fy = 0.0
    nz = 0.0
    for i in range(n - 1, -1, -1):
        m = J[i, J_MASS]
        gxi = m * S[S_AX, i]
        gyi = m * S[S_AY, i]
        if i < n - 1:
            nz = nz + ((S[S_PX, i + 1] - S[S_PX, i]) * fy - (S[S_PY, i + 1] - S[S_PY, i]) * fx)
        nz = nz + (S[S_WX, i] * gyi - S[S_WY, i] * gxi)
        fx = fx + gxi
        fy = fy + gyi
        vi = v[i]
        sg = 1.0 if vi > 0.0 else (-1.0 if vi < 0.0 else (0.0 if vi == 0.0 else vi))
        S[S_H, i] = J[i, J_SIGN] * nz + (J[i, J_DAMP] * vi + J[i, J_FRIC] * sg)


@njit(cache=True, inline="always")
def ldl_solve(M, L, S):
    """x = M⁻¹ b for symmetric positive definite M by LDLᵀ: b from S[S_B] into S[S_QDD]
    (L: scratch; a non-positive pivot gives NaN, which the divergence test catches)."""
    n = M.shape[0]
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d = d - L[j, k] * S[S_W, k]
        S[S_D, j] = d
        inv = 1.0 / d if d > 0.0 else math.nan
        S[S_ID, j] = inv
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s = s - L[i, k] * (L[j, k] * S[S_D, k])
            L[i, j] = s * inv
        if j + 1 < n:  # W[k] = L[j+1, k] D[k] for the next pivot
            for k in range(j + 1):
                S[S_W, k] = L[j + 1, k] * S[S_D, k]
    for i in range(n):
        s = S[S_B, i]
        for k in range(i):
            s = s - L[i, k] * S[S_QDD, k]
        S[S_QDD, i] = s
    for i in range(n - 1, -1, -1):
        s = S[S_QDD, i] * S[S_ID, i]
        for k in range(i + 1, n):
            s = s - L[k, i] * S[S_QDD, k]
        S[S_QDD, i] = s


@njit(cache=True, inline="always")
def gauss_solve(A, S):
    """x = A⁻¹ b (p×p, partial pivoting): b from S[S_RHS] into S[S_X] (A, b are overwritten)."""
    p = A.shape[0]
    if p == 1:
        S[S_X, 0] = S[S_RHS, 0] / A[0, 0]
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
            tmp = S[S_RHS, k]
            S[S_RHS, k] = S[S_RHS, piv]
            S[S_RHS, piv] = tmp
        for i in range(k + 1, p):
            f = A[i, k] / A[k, k]
            for j in range(k, p):
                A[i, j] = A[i, j] - f * A[k, j]
            S[S_RHS, i] = S[S_RHS, i] - f * S[S_RHS, k]
    for i in range(p - 1, -1, -1):
        s = S[S_RHS, i]
        for j in range(i + 1, p):
            s = s - A[i, j] * S[S_X, j]
        S[S_X, i] = s / A[i, i]


@njit(cache=True, inline="always")
def sym_eig_extremes(G):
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
def is_singular(c, M, passive, ctrl, tol, A, G):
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
        lo, _hi = sym_eig_extremes(G)
        if which == 0:
            smin = math.sqrt(lo) if lo > 0.0 else 0.0
        else:
            ref = lo
    return smin < tol * ref


@njit(cache=True, inline="always")
def psc_accelerations(c, q, v, J, KP, KV, M, passive, ctrl, A, S):
    """The PSC c's q̈ into S[S_QDD] (S[S_H] holds h): the regulated joints' PD law with the
    gains ``KP[c], KV[c]`` (C, n), the free joints from the passive rows
    M[P,U] q̈_U = −h_P − M[P,S] q̈_S."""
    n = q.shape[0]
    p = passive.shape[0]
    m = n - p
    for j in range(n):
        S[S_PD, j] = KP[c, j] * (J[j, J_GQ] - q[j]) + KV[c, j] * (0.0 - v[j])
    for a in range(p):
        for b in range(p):
            A[a, b] = M[passive[a], ctrl[c, 1 + m + b]]
    for k in range(m):
        r = ctrl[c, 1 + k]
        S[S_QDD, r] = S[S_PD, r]
    for a in range(p):
        s2 = 0.0
        for k in range(m):
            r = ctrl[c, 1 + k]
            s2 = s2 + M[passive[a], r] * S[S_PD, r]
        S[S_RHS, a] = -S[S_H, passive[a]] - s2
    gauss_solve(A, S)
    for b in range(p):
        S[S_QDD, ctrl[c, 1 + m + b]] = S[S_X, b]


@njit(cache=True, inline="always")
def torque_and_forward(J, M, L, passive, has_limit, S):
    """τ = M q̈ + h, τ_P = 0, saturation; the physics' q̈ = M⁻¹(τ − h) into S[S_QDD].
    Returns whether a limit clipped τ (τ is left in S[S_TAU])."""
    n = M.shape[0]
    for i in range(n):
        s2 = 0.0
        for j in range(n):
            s2 = s2 + M[i, j] * S[S_QDD, j]
        S[S_TAU, i] = s2 + S[S_H, i]
    for a in range(passive.shape[0]):
        S[S_TAU, passive[a]] = 0.0
    saturated = False
    if has_limit:
        for i in range(n):
            t = S[S_TAU, i]
            lim = J[i, J_LIM]
            t2 = min(max(t, -lim), lim)
            if t2 != t:
                saturated = True
            S[S_TAU, i] = t2
    for i in range(n):
        S[S_B, i] = S[S_TAU, i] - S[S_H, i]
    ldl_solve(M, L, S)
    return saturated
