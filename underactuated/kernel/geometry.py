"""The kernel's geometry, compiled: exact distances between segments, points and boxes, the
minimum signed link–obstacle distance of a configuration, the tip and its distance to a path.

Links are the capsules of ``Scene.capsules`` (a segment and a radius), obstacles the rows of the
obstacle table (``params.NO`` columns). Circles/spheres and capsules are closed forms; a box is
an exact segment–box distance when apart and the exact separating-axis penetration depth when
overlapping. The configuration's kinematics are read from the scratch rows ``S_CS, S_SN, S_PX,
S_PY`` (``dynamics.kinematics``).
"""

from __future__ import annotations

import math

from numba import njit

from .params import KIND_CAPSULE, KIND_SPHERE, S_CS, S_PX, S_PY, S_SN

__all__ = ["min_clearance", "path_distance", "point_seg_distance", "seg_seg_distance", "segment_clearance", "tip_point"]


@njit(cache=True, inline="always")
def seg_seg_distance(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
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
def point_seg_distance(px, py, pz, ax, ay, az, bx, by, bz):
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
def _seg_seg_distance_call(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
    return seg_seg_distance(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z)


@njit(cache=True)
def _point_box_distance(px, py, pz, hx, hy, hz):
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
        best = min(_point_box_distance(ax, ay, az, hx, hy, hz), _point_box_distance(bx, by, bz, hx, hy, hz))
        for i1 in range(2):
            s1 = 2.0 * i1 - 1.0
            for i2 in range(2):
                s2 = 2.0 * i2 - 1.0
                best = min(
                    best, _seg_seg_distance_call(ax, ay, az, bx, by, bz, -hx, s1 * hy, s2 * hz, hx, s1 * hy, s2 * hz)
                )
                best = min(
                    best, _seg_seg_distance_call(ax, ay, az, bx, by, bz, s1 * hx, -hy, s2 * hz, s1 * hx, hy, s2 * hz)
                )
                best = min(
                    best, _seg_seg_distance_call(ax, ay, az, bx, by, bz, s1 * hx, s2 * hy, -hz, s1 * hx, s2 * hy, hz)
                )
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
def segment_clearance(ax, ay, az, bx, by, bz, r, obs, best):
    """min(best, the signed distance of the capsule [a, b] of radius r to each obstacle)
    (obstacles turned about the z axis by their angle, as in the link's frame of a, b)."""
    for k in range(obs.shape[0]):
        kind = int(obs[k, 0])
        ox = obs[k, 1]
        oy = obs[k, 2]
        oz = obs[k, 3]
        if kind == KIND_SPHERE:
            dist = point_seg_distance(ox, oy, oz, ax, ay, az, bx, by, bz) - r - obs[k, 4]
        elif kind == KIND_CAPSULE:
            hl = obs[k, 5]
            ca = obs[k, 8]
            sa = obs[k, 9]
            dist = (
                seg_seg_distance(ax, ay, az, bx, by, bz, ox - hl * ca, oy - hl * sa, oz, ox + hl * ca, oy + hl * sa, oz)
                - r
                - obs[k, 4]
            )
        else:  # box: the segment in box coordinates (a rotation about z)
            ca = obs[k, 8]
            sa = obs[k, 9]
            ux = ax - ox
            uy = ay - oy
            wx = bx - ox
            wy = by - oy
            dist = (
                _seg_box_signed(
                    ca * ux + sa * uy,
                    -sa * ux + ca * uy,
                    az - oz,
                    ca * wx + sa * wy,
                    -sa * wx + ca * wy,
                    bz - oz,
                    obs[k, 5],
                    obs[k, 6],
                    obs[k, 7],
                )
                - r
            )
        if dist < best:
            best = dist
    return best


@njit(cache=True, inline="always")
def min_clearance(S, links, obs):
    """Minimum signed link–obstacle distance at the configuration whose kinematics are in S."""
    n = links.shape[0]
    best = math.inf
    for i in range(n):
        r = links[i, 0]
        if r < 0.0:
            continue
        c = S[S_CS, i]
        s = S[S_SN, i]
        px = S[S_PX, i]
        py = S[S_PY, i]
        ax = px + (c * links[i, 1] - s * links[i, 2])
        ay = py + (s * links[i, 1] + c * links[i, 2])
        az = links[i, 3]
        bx = px + (c * links[i, 4] - s * links[i, 5])
        by = py + (s * links[i, 4] + c * links[i, 5])
        bz = links[i, 6]
        best = segment_clearance(ax, ay, az, bx, by, bz, r, obs, best)
    return best


@njit(cache=True, inline="always")
def tip_point(S, tip_link, tipx, tipy):
    c = S[S_CS, tip_link]
    s = S[S_SN, tip_link]
    return S[S_PX, tip_link] + (c * tipx - s * tipy), S[S_PY, tip_link] + (s * tipx + c * tipy)


@njit(cache=True, inline="always")
def path_distance(px, py, path):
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
