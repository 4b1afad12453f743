"""The corrected closed-form 3R model of docs/errata.md: the tests' independent oracle.

Written out from docs/errata.md, independently of the toolkit (which computes everything through
Pinocchio). Angles are relative; r_i is the COM distance of link i from its joint.
"""

from __future__ import annotations

import math

import numpy as np

#: Tab. 1 with rod inertia I = m l²/12: a = (a1, a2, a3), b = (b1, b2, b3, b4) (docs/errata.md).
PAPER_A = (0.063, 0.036, 0.009)
PAPER_B = (0.0135, 0.027, 0.0135, 0.0135)
G0 = 9.81


def coefficients(m, lens, r, inertia):
    """a1..a3 and b1..b4 from link masses, lengths, COM distances and izz."""
    a = (
        m[0] * r[0] ** 2 + (m[1] + m[2]) * lens[0] ** 2 + inertia[0],
        m[1] * r[1] ** 2 + m[2] * lens[1] ** 2 + inertia[1],
        m[2] * r[2] ** 2 + inertia[2],
    )
    b = (m[1] * lens[0] * r[1], m[2] * lens[0] * lens[1], m[2] * lens[1] * r[2], m[2] * lens[0] * r[2])
    return a, b


def mass_matrix(q, a=PAPER_A, b=PAPER_B):
    """Corrected M(q): m22 = a2 + a3 + 2 b3 cos q3 (the paper prints b3 without the factor 2)."""
    a1, a2, a3 = a
    b1, b2, b3, b4 = b
    c2, c3, c23 = math.cos(q[1]), math.cos(q[2]), math.cos(q[1] + q[2])
    m11 = a1 + a2 + a3 + 2 * (b1 + b2) * c2 + 2 * b3 * c3 + 2 * b4 * c23
    m12 = a2 + a3 + (b1 + b2) * c2 + 2 * b3 * c3 + b4 * c23
    m13 = a3 + b3 * c3 + b4 * c23
    m22 = a2 + a3 + 2 * b3 * c3
    m23 = a3 + b3 * c3
    m33 = a3
    return np.array([[m11, m12, m13], [m12, m22, m23], [m13, m23, m33]])


def bias(q, v, b=PAPER_B):
    """Corrected h(q, v) (the last term of h1 has q̇3 where the paper prints a3)."""
    b1, b2, b3, b4 = b
    d1, d2, d3 = v
    s2, s3, s23 = math.sin(q[1]), math.sin(q[2]), math.sin(q[1] + q[2])
    h1 = (
        -b4 * (d2 + d3) * (2 * d1 + d2 + d3) * s23
        - (b1 + b2) * (2 * d1 + d2) * d2 * s2
        - b3 * (2 * d1 + 2 * d2 + d3) * d3 * s3
    )
    h2 = d1**2 * ((b1 + b2) * s2 + b4 * s23) - b3 * (2 * d1 + 2 * d2 + d3) * d3 * s3
    h3 = d1**2 * b4 * s23 + b3 * (d1 + d2) ** 2 * s3
    return np.array([h1, h2, h3])


def gravity(q, m, lens, r, g0=G0):
    """Vertical-plane gravity terms G1..G3 (q = 0 horizontal, gravity along −y)."""
    c1, c12, c123 = math.cos(q[0]), math.cos(q[0] + q[1]), math.cos(q[0] + q[1] + q[2])
    G3 = g0 * m[2] * r[2] * c123
    G2 = g0 * (m[1] * r[1] + m[2] * lens[1]) * c12 + G3
    G1 = g0 * (m[0] * r[0] + (m[1] + m[2]) * lens[0]) * c1 + G2
    return np.array([G1, G2, G3])
