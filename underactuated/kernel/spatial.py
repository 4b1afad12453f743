"""The kernel's spatial dynamics, compiled: kinematics, M(q) by CRBA and h(q, v) by RNEA for any
serial chain of revolute joints, the tip and the link–obstacle clearance in the world.

Spatial algebra in the world frame at the world origin (Featherstone's notation, angular part
first): joint i's motion subspace is S_i = (z_i, p_i × z_i) with z_i its world axis and p_i its
origin; a body's spatial inertia is given by its mass m, first moment h = m c (c its world COM)
and rotational inertia about the world origin I_O = R I_c Rᵀ + m (|c|² 1 − c cᵀ).

- M(q): composite rigid bodies from the tip, M_ij = S_iᵀ (I^C_j S_j) for i ≤ j (O(n²)).
- h(q, v): RNEA with q̈ = 0 and the base accelerating at −g (gravity), plus joint friction
  D v + F sign(v) as in ``Arm.bias`` (O(n)).

Each function works in place on the scratch ``W`` (rows ``params.W_*``), reads the spatial joint
table ``T3`` (columns ``params.T_*``) and is inlined into its caller, like ``dynamics``.
"""

from __future__ import annotations

import math

from numba import njit

from .geometry import segment_clearance
from .params import (
    J_DAMP,
    J_FRIC,
    S_H,
    T_A,
    T_C,
    T_I,
    T_M,
    T_P,
    T_R,
    W_F,
    W_H,
    W_IO,
    W_P,
    W_R,
    W_U,
    W_Z,
)

__all__ = ["bias3", "clearance3", "kinematics3", "mass_matrix3", "path_distance3", "tip3"]


@njit(cache=True, inline="always")
def kinematics3(q, T3, W):
    """World rotation, joint origin, axis, U = P × Z, first moment and rotational inertia about
    the world origin of every body into W."""
    n = q.shape[0]
    # parent body's rotation (row-major) and origin
    p00 = 1.0
    p01 = 0.0
    p02 = 0.0
    p10 = 0.0
    p11 = 1.0
    p12 = 0.0
    p20 = 0.0
    p21 = 0.0
    p22 = 1.0
    ox = 0.0
    oy = 0.0
    oz = 0.0
    for i in range(n):
        # the joint frame at q = 0: parent rotation times the fixed placement
        b00 = T3[i, T_R + 0]
        b01 = T3[i, T_R + 1]
        b02 = T3[i, T_R + 2]
        b10 = T3[i, T_R + 3]
        b11 = T3[i, T_R + 4]
        b12 = T3[i, T_R + 5]
        b20 = T3[i, T_R + 6]
        b21 = T3[i, T_R + 7]
        b22 = T3[i, T_R + 8]
        tx = T3[i, T_P + 0]
        ty = T3[i, T_P + 1]
        tz = T3[i, T_P + 2]
        px = ox + (p00 * tx + p01 * ty + p02 * tz)
        py = oy + (p10 * tx + p11 * ty + p12 * tz)
        pz = oz + (p20 * tx + p21 * ty + p22 * tz)
        j00 = p00 * b00 + p01 * b10 + p02 * b20
        j01 = p00 * b01 + p01 * b11 + p02 * b21
        j02 = p00 * b02 + p01 * b12 + p02 * b22
        j10 = p10 * b00 + p11 * b10 + p12 * b20
        j11 = p10 * b01 + p11 * b11 + p12 * b21
        j12 = p10 * b02 + p11 * b12 + p12 * b22
        j20 = p20 * b00 + p21 * b10 + p22 * b20
        j21 = p20 * b01 + p21 * b11 + p22 * b21
        j22 = p20 * b02 + p21 * b12 + p22 * b22
        # the joint's rotation about its local axis a (Rodrigues), applied on the right
        ax = T3[i, T_A + 0]
        ay = T3[i, T_A + 1]
        az = T3[i, T_A + 2]
        c = math.cos(q[i])
        s = math.sin(q[i])
        k = 1.0 - c
        r00 = c + k * ax * ax
        r01 = k * ax * ay - s * az
        r02 = k * ax * az + s * ay
        r10 = k * ay * ax + s * az
        r11 = c + k * ay * ay
        r12 = k * ay * az - s * ax
        r20 = k * az * ax - s * ay
        r21 = k * az * ay + s * ax
        r22 = c + k * az * az
        p00 = j00 * r00 + j01 * r10 + j02 * r20
        p01 = j00 * r01 + j01 * r11 + j02 * r21
        p02 = j00 * r02 + j01 * r12 + j02 * r22
        p10 = j10 * r00 + j11 * r10 + j12 * r20
        p11 = j10 * r01 + j11 * r11 + j12 * r21
        p12 = j10 * r02 + j11 * r12 + j12 * r22
        p20 = j20 * r00 + j21 * r10 + j22 * r20
        p21 = j20 * r01 + j21 * r11 + j22 * r21
        p22 = j20 * r02 + j21 * r12 + j22 * r22
        ox = px
        oy = py
        oz = pz
        W[W_R + 0, i] = p00
        W[W_R + 1, i] = p01
        W[W_R + 2, i] = p02
        W[W_R + 3, i] = p10
        W[W_R + 4, i] = p11
        W[W_R + 5, i] = p12
        W[W_R + 6, i] = p20
        W[W_R + 7, i] = p21
        W[W_R + 8, i] = p22
        W[W_P + 0, i] = px
        W[W_P + 1, i] = py
        W[W_P + 2, i] = pz
        # world axis z = J a (the rotation about a leaves a fixed)
        zx = j00 * ax + j01 * ay + j02 * az
        zy = j10 * ax + j11 * ay + j12 * az
        zz = j20 * ax + j21 * ay + j22 * az
        W[W_Z + 0, i] = zx
        W[W_Z + 1, i] = zy
        W[W_Z + 2, i] = zz
        W[W_U + 0, i] = py * zz - pz * zy
        W[W_U + 1, i] = pz * zx - px * zz
        W[W_U + 2, i] = px * zy - py * zx
        # COM and first moment
        m = T3[i, T_M]
        lx = T3[i, T_C + 0]
        ly = T3[i, T_C + 1]
        lz = T3[i, T_C + 2]
        cx = px + (p00 * lx + p01 * ly + p02 * lz)
        cy = py + (p10 * lx + p11 * ly + p12 * lz)
        cz = pz + (p20 * lx + p21 * ly + p22 * lz)
        W[W_H + 0, i] = m * cx
        W[W_H + 1, i] = m * cy
        W[W_H + 2, i] = m * cz
        # rotational inertia about the world origin: R I_c Rᵀ + m (|c|² 1 − c cᵀ)
        ixx = T3[i, T_I + 0]
        ixy = T3[i, T_I + 1]
        ixz = T3[i, T_I + 2]
        iyy = T3[i, T_I + 3]
        iyz = T3[i, T_I + 4]
        izz = T3[i, T_I + 5]
        a00 = p00 * ixx + p01 * ixy + p02 * ixz  # A = R I_c
        a01 = p00 * ixy + p01 * iyy + p02 * iyz
        a02 = p00 * ixz + p01 * iyz + p02 * izz
        a10 = p10 * ixx + p11 * ixy + p12 * ixz
        a11 = p10 * ixy + p11 * iyy + p12 * iyz
        a12 = p10 * ixz + p11 * iyz + p12 * izz
        a20 = p20 * ixx + p21 * ixy + p22 * ixz
        a21 = p20 * ixy + p21 * iyy + p22 * iyz
        a22 = p20 * ixz + p21 * iyz + p22 * izz
        cc = cx * cx + cy * cy + cz * cz
        W[W_IO + 0, i] = (a00 * p00 + a01 * p01 + a02 * p02) + m * (cc - cx * cx)
        W[W_IO + 1, i] = (a00 * p10 + a01 * p11 + a02 * p12) - m * cx * cy
        W[W_IO + 2, i] = (a00 * p20 + a01 * p21 + a02 * p22) - m * cx * cz
        W[W_IO + 3, i] = (a10 * p10 + a11 * p11 + a12 * p12) + m * (cc - cy * cy)
        W[W_IO + 4, i] = (a10 * p20 + a11 * p21 + a12 * p22) - m * cy * cz
        W[W_IO + 5, i] = (a20 * p20 + a21 * p21 + a22 * p22) + m * (cc - cz * cz)


@njit(cache=True, inline="always")
def mass_matrix3(T3, W, M):
    """Spatial CRBA: M (n, n) from the kinematics in W."""
    n = T3.shape[0]
    mc = 0.0
    hx = 0.0
    hy = 0.0
    hz = 0.0
    ixx = 0.0
    ixy = 0.0
    ixz = 0.0
    iyy = 0.0
    iyz = 0.0
    izz = 0.0
    for j in range(n - 1, -1, -1):
        mc = mc + T3[j, T_M]
        hx = hx + W[W_H + 0, j]
        hy = hy + W[W_H + 1, j]
        hz = hz + W[W_H + 2, j]
        ixx = ixx + W[W_IO + 0, j]
        ixy = ixy + W[W_IO + 1, j]
        ixz = ixz + W[W_IO + 2, j]
        iyy = iyy + W[W_IO + 3, j]
        iyz = iyz + W[W_IO + 4, j]
        izz = izz + W[W_IO + 5, j]
        zx = W[W_Z + 0, j]
        zy = W[W_Z + 1, j]
        zz = W[W_Z + 2, j]
        ux = W[W_U + 0, j]
        uy = W[W_U + 1, j]
        uz = W[W_U + 2, j]
        # F = I^C S_j: moment I_O z + h × u, force m u − h × z. (Written out here and twice in
        # bias3, with the generator's separate emitters in unroll.py: one helper for each ran ur5
        # rollouts 0.85-0.9x as fast, measured side by side; docs/results.md.)
        nx = (ixx * zx + ixy * zy + ixz * zz) + (hy * uz - hz * uy)
        ny = (ixy * zx + iyy * zy + iyz * zz) + (hz * ux - hx * uz)
        nz = (ixz * zx + iyz * zy + izz * zz) + (hx * uy - hy * ux)
        fx = mc * ux - (hy * zz - hz * zy)
        fy = mc * uy - (hz * zx - hx * zz)
        fz = mc * uz - (hx * zy - hy * zx)
        for i in range(j + 1):
            val = (
                W[W_Z + 0, i] * nx
                + W[W_Z + 1, i] * ny
                + W[W_Z + 2, i] * nz
                + W[W_U + 0, i] * fx
                + W[W_U + 1, i] * fy
                + W[W_U + 2, i] * fz
            )
            M[i, j] = val
            M[j, i] = val


@njit(cache=True, inline="always")
def bias3(J, T3, gx, gy, gz, v, W, S):
    """Spatial RNEA with q̈ = 0 (gravity as a base acceleration) plus joint friction: h into S[S_H]."""
    n = T3.shape[0]
    wx = 0.0  # body velocity (ω, v at the world origin)
    wy = 0.0
    wz = 0.0
    vx = 0.0
    vy = 0.0
    vz = 0.0
    aax = 0.0  # body acceleration
    aay = 0.0
    aaz = 0.0
    alx = -gx
    aly = -gy
    alz = -gz
    for i in range(n):
        qd = v[i]
        swx = W[W_Z + 0, i] * qd
        swy = W[W_Z + 1, i] * qd
        swz = W[W_Z + 2, i] * qd
        svx = W[W_U + 0, i] * qd
        svy = W[W_U + 1, i] * qd
        svz = W[W_U + 2, i] * qd
        # A += V ×ₘ s (with the parent's V: s × s = 0), then V += s
        aax = aax + (wy * swz - wz * swy)
        aay = aay + (wz * swx - wx * swz)
        aaz = aaz + (wx * swy - wy * swx)
        alx = alx + (vy * swz - vz * swy) + (wy * svz - wz * svy)
        aly = aly + (vz * swx - vx * swz) + (wz * svx - wx * svz)
        alz = alz + (vx * swy - vy * swx) + (wx * svy - wy * svx)
        wx = wx + swx
        wy = wy + swy
        wz = wz + swz
        vx = vx + svx
        vy = vy + svy
        vz = vz + svz
        m = T3[i, T_M]
        hx = W[W_H + 0, i]
        hy = W[W_H + 1, i]
        hz = W[W_H + 2, i]
        ixx = W[W_IO + 0, i]
        ixy = W[W_IO + 1, i]
        ixz = W[W_IO + 2, i]
        iyy = W[W_IO + 3, i]
        iyz = W[W_IO + 4, i]
        izz = W[W_IO + 5, i]
        # I A
        n1x = (ixx * aax + ixy * aay + ixz * aaz) + (hy * alz - hz * aly)
        n1y = (ixy * aax + iyy * aay + iyz * aaz) + (hz * alx - hx * alz)
        n1z = (ixz * aax + iyz * aay + izz * aaz) + (hx * aly - hy * alx)
        f1x = m * alx - (hy * aaz - hz * aay)
        f1y = m * aly - (hz * aax - hx * aaz)
        f1z = m * alz - (hx * aay - hy * aax)
        # I V
        n2x = (ixx * wx + ixy * wy + ixz * wz) + (hy * vz - hz * vy)
        n2y = (ixy * wx + iyy * wy + iyz * wz) + (hz * vx - hx * vz)
        n2z = (ixz * wx + iyz * wy + izz * wz) + (hx * vy - hy * vx)
        f2x = m * vx - (hy * wz - hz * wy)
        f2y = m * vy - (hz * wx - hx * wz)
        f2z = m * vz - (hx * wy - hy * wx)
        # F = I A + V ×f (I V) = I A + (ω × n2 + v × f2, ω × f2)
        W[W_F + 0, i] = n1x + (wy * n2z - wz * n2y) + (vy * f2z - vz * f2y)
        W[W_F + 1, i] = n1y + (wz * n2x - wx * n2z) + (vz * f2x - vx * f2z)
        W[W_F + 2, i] = n1z + (wx * n2y - wy * n2x) + (vx * f2y - vy * f2x)
        W[W_F + 3, i] = f1x + (wy * f2z - wz * f2y)
        W[W_F + 4, i] = f1y + (wz * f2x - wx * f2z)
        W[W_F + 5, i] = f1z + (wx * f2y - wy * f2x)
    nx = 0.0
    ny = 0.0
    nz = 0.0
    fx = 0.0
    fy = 0.0
    fz = 0.0
    for i in range(n - 1, -1, -1):
        nx = nx + W[W_F + 0, i]
        ny = ny + W[W_F + 1, i]
        nz = nz + W[W_F + 2, i]
        fx = fx + W[W_F + 3, i]
        fy = fy + W[W_F + 4, i]
        fz = fz + W[W_F + 5, i]
        tau = (
            W[W_Z + 0, i] * nx
            + W[W_Z + 1, i] * ny
            + W[W_Z + 2, i] * nz
            + W[W_U + 0, i] * fx
            + W[W_U + 1, i] * fy
            + W[W_U + 2, i] * fz
        )
        vi = v[i]
        sg = 1.0 if vi > 0.0 else (-1.0 if vi < 0.0 else (0.0 if vi == 0.0 else vi))
        S[S_H, i] = tau + (J[i, J_DAMP] * vi + J[i, J_FRIC] * sg)


@njit(cache=True, inline="always")
def _to_world(W, i, x, y, z):
    """Point (x, y, z) of body i's frame in the world."""
    return (
        W[W_P + 0, i] + (W[W_R + 0, i] * x + W[W_R + 1, i] * y + W[W_R + 2, i] * z),
        W[W_P + 1, i] + (W[W_R + 3, i] * x + W[W_R + 4, i] * y + W[W_R + 5, i] * z),
        W[W_P + 2, i] + (W[W_R + 6, i] * x + W[W_R + 7, i] * y + W[W_R + 8, i] * z),
    )


@njit(cache=True, inline="always")
def clearance3(W, links, obs):
    """Minimum signed link–obstacle distance at the configuration whose kinematics are in W
    (links in their joint frames, obstacles in the world)."""
    best = math.inf
    for i in range(links.shape[0]):
        r = links[i, 0]
        if r < 0.0:
            continue
        ax, ay, az = _to_world(W, i, links[i, 1], links[i, 2], links[i, 3])
        bx, by, bz = _to_world(W, i, links[i, 4], links[i, 5], links[i, 6])
        best = segment_clearance(ax, ay, az, bx, by, bz, r, obs, best)
    return best


@njit(cache=True, inline="always")
def tip3(W, tip_link, tipx, tipy, tipz):
    """World tip position."""
    return _to_world(W, tip_link, tipx, tipy, tipz)


@njit(cache=True, inline="always")
def path_distance3(px, py, pz, path):
    """Distance of a world point to a polyline (P, 3), as ``collision.path_deviation``."""
    best = math.inf
    for k in range(path.shape[0] - 1):
        ax = path[k, 0]
        ay = path[k, 1]
        az = path[k, 2]
        abx = path[k + 1, 0] - ax
        aby = path[k + 1, 1] - ay
        abz = path[k + 1, 2] - az
        denom = max(abx * abx + aby * aby + abz * abz, 1e-300)
        t = min(max(((px - ax) * abx + (py - ay) * aby + (pz - az) * abz) / denom, 0.0), 1.0)
        dx = px - (ax + t * abx)
        dy = py - (ay + t * aby)
        dz = pz - (az + t * abz)
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if d < best:
            best = d
    return best
