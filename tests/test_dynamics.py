"""Physics of ``Arm``: Pinocchio's M, h and forward dynamics against independent oracles.

Oracles (written here, not taken from the library):
- the corrected closed form of docs/errata.md for 3 links (M, h, vertical-plane gravity);
- for any planar n-link arm, the textbook Jacobian form
  M = Σ_i m_i J_iᵀ J_i + I_i j_iᵀ j_i and h = Σ_i m_i J_iᵀ (J̇_i v + g ŷ), with J_i the COM
  Jacobian in the plane and j_i = [1 … 1 0 … 0] the link's angular-velocity row.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from errata import PAPER_A, PAPER_B
from errata import bias as errata_h
from errata import coefficients as errata_ab
from errata import gravity as errata_G
from errata import mass_matrix as errata_M

from underactuated import Arm, ArmSpec, SimulationError, robots


# ------------------------------------------------------------------------------------ oracles
def planar_M_h(q, v, m, lens, r, izz, g0=0.0):
    """Jacobian-form M(q) and h(q, v) of a planar chain (gravity g0 along −y of the plane)."""
    n = len(q)
    th = np.cumsum(q)
    w = np.cumsum(v)  # absolute angular velocity of each link
    e = np.stack([np.cos(th), np.sin(th)], axis=1)
    e_perp = np.stack([-np.sin(th), np.cos(th)], axis=1)
    M = np.zeros((n, n))
    h = np.zeros(n)
    for i in range(n):
        J = np.zeros((2, n))
        for j in range(i + 1):
            J[:, j] = sum(lens[k] * e_perp[k] for k in range(j, i)) + r[i] * e_perp[i]
        jw = np.zeros(n)
        jw[: i + 1] = 1.0
        # COM acceleration at q̈ = 0 (centripetal terms only), plus gravity as a d'Alembert load.
        acc = -sum(lens[k] * w[k] ** 2 * e[k] for k in range(i)) - r[i] * w[i] ** 2 * e[i]
        M += m[i] * J.T @ J + izz[i] * np.outer(jw, jw)
        h += m[i] * J.T @ (acc + np.array([0.0, g0]))
    return M, h


def random_spec(rng, n, plane="horizontal", **kw):
    lengths = rng.uniform(0.1, 1.0, n)
    coms = lengths * rng.uniform(0.0, 1.0, n)
    passive = sorted(rng.choice(n, size=int(rng.integers(1, n)), replace=False).tolist())
    return ArmSpec(
        lengths=tuple(lengths), masses=tuple(rng.uniform(0.1, 2.0, n)), coms=tuple(coms),
        passive=passive, plane=plane, **kw,
    )


def rod_izz(spec):
    return [ine[5] for ine in spec.inertias]


@pytest.fixture(scope="module")
def paper():
    return robots.load("paper-3r")


# ------------------------------------------------------------------------------ paper arm
def test_errata_constants_follow_from_table_1():
    a, b = errata_ab([0.3] * 3, [0.3] * 3, [0.15] * 3, [0.3 * 0.3**2 / 12] * 3)
    np.testing.assert_allclose(a, PAPER_A, rtol=0, atol=1e-15)
    np.testing.assert_allclose(b, PAPER_B, rtol=0, atol=1e-15)


def test_paper_mass_matrix_equals_errata_closed_form(paper):
    rng = np.random.default_rng(0)
    for q in rng.uniform(-2 * np.pi, 2 * np.pi, (200, 3)):
        np.testing.assert_allclose(paper.mass_matrix(q), errata_M(q), rtol=0, atol=1e-12)


def test_paper_bias_equals_errata_closed_form(paper):
    rng = np.random.default_rng(1)
    for q, v in zip(rng.uniform(-2 * np.pi, 2 * np.pi, (200, 3)), rng.uniform(-5, 5, (200, 3)), strict=True):
        np.testing.assert_allclose(paper.bias(q, v), errata_h(q, v), rtol=0, atol=1e-12)


def test_paper_typos_are_not_reproduced(paper):
    """The printed m22 (a2 + a3 + b3 cos q3) and h1 (… a3 sin q3) differ from Pinocchio."""
    q, v = np.array([0.1, 0.2, 0.3]), np.array([0.5, -0.4, 1.2])
    a1, a2, a3 = PAPER_A
    b1, b2, b3, b4 = PAPER_B
    printed_m22 = a2 + a3 + b3 * math.cos(q[2])
    assert abs(paper.mass_matrix(q)[1, 1] - printed_m22) > 1e-3
    h = errata_h(q, v)
    printed_h1 = h[0] + b3 * (2 * v[0] + 2 * v[1] + v[2]) * (v[2] - a3) * math.sin(q[2])
    assert abs(paper.bias(q, v)[0] - printed_h1) > 1e-4


def test_vertical_three_link_matches_errata_with_gravity():
    """Distinct masses, lengths and COMs: M, h and G1..G3 of docs/errata.md (q = 0 horizontal, g along −y)."""
    m, lens, r = (1.0, 0.7, 0.5), (0.4, 0.3, 0.25), (0.15, 0.1, 0.2)
    spec = ArmSpec(lengths=lens, masses=m, coms=r, passive=[2], plane="vertical")
    arm = Arm.from_spec(spec)
    a, b = errata_ab(m, lens, r, [mi * li**2 / 12 for mi, li in zip(m, lens, strict=True)])
    rng = np.random.default_rng(2)
    for q, v in zip(rng.uniform(-np.pi, np.pi, (100, 3)), rng.uniform(-4, 4, (100, 3)), strict=True):
        G = errata_G(q, m, lens, r)
        np.testing.assert_allclose(arm.bias(q, np.zeros(3)), G, rtol=0, atol=1e-12)
        np.testing.assert_allclose(arm.bias(q, v), errata_h(q, v, b) + G, rtol=0, atol=1e-12)
        np.testing.assert_allclose(arm.mass_matrix(q), errata_M(q, a, b), rtol=0, atol=1e-12)
    # at q = 0 (horizontal) gravity pulls every joint clockwise: G > 0 holds the arm up
    assert np.all(arm.bias(np.zeros(3), np.zeros(3)) > 0.5)
    np.testing.assert_allclose(arm.bias(np.array([np.pi / 2, 0, 0]), np.zeros(3)), 0, atol=1e-12)


# ---------------------------------------------------------------------------- any n arms
@pytest.mark.parametrize("n", range(2, 11))
def test_mass_matrix_spd_and_equal_to_jacobian_form(n):
    rng = np.random.default_rng(100 + n)
    spec = random_spec(rng, n, plane="vertical" if n % 2 else "horizontal")
    arm = Arm.from_spec(spec)
    izz = rod_izz(spec)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, n)
        M = arm.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0
        M_ref, _ = planar_M_h(q, np.zeros(n), spec.masses, spec.lengths, spec.coms, izz)
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=1e-12 * np.abs(M_ref).max())


@pytest.mark.parametrize("n", range(2, 11))
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_bias_equals_jacobian_form(n, plane):
    rng = np.random.default_rng(200 + n)
    spec = random_spec(rng, n, plane=plane)
    arm = Arm.from_spec(spec)
    g0 = spec.gravity if plane == "vertical" else 0.0
    for _ in range(5):
        q, v = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n)
        _, h_ref = planar_M_h(q, v, spec.masses, spec.lengths, spec.coms, rod_izz(spec), g0)
        np.testing.assert_allclose(arm.bias(q, v), h_ref, rtol=0, atol=1e-12 * max(1.0, np.abs(h_ref).max()))


def test_gravity_only_in_the_vertical_plane():
    rng = np.random.default_rng(3)
    for n in (2, 3, 5):
        flat = Arm.from_spec(ArmSpec.uniform(n, passive=[n - 1]))
        up = Arm.from_spec(ArmSpec.uniform(n, passive=[n - 1], plane="vertical"))
        assert not flat.gravity_in_plane and up.gravity_in_plane
        for q in rng.uniform(-np.pi, np.pi, (20, n)):
            np.testing.assert_array_equal(flat.bias(q, np.zeros(n)), np.zeros(n))
        q = np.zeros(n)  # horizontal links: the largest gravity torques
        assert np.all(up.bias(q, np.zeros(n)) > 0.1)


# ------------------------------------------------------------------------------- friction
def test_joint_friction_sign_and_size():
    D, F = (0.1, 0.25, 0.05, 0.4), (0.03, 0.0, 0.2, 0.07)
    kw = dict(passive=[1, 3], plane="vertical")
    arm = Arm.from_spec(ArmSpec.uniform(4, damping=D, friction=F, **kw))
    bare = Arm.from_spec(ArmSpec.uniform(4, **kw))
    np.testing.assert_array_equal(arm.damping, D)
    np.testing.assert_array_equal(arm.friction, F)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 4)
        v = rng.uniform(0.1, 3.0, 4) * rng.choice([-1.0, 1.0], 4)
        expected = np.array(D) * v + np.array(F) * np.sign(v)
        np.testing.assert_allclose(arm.bias(q, v) - bare.bias(q, v), expected, rtol=0, atol=1e-12)
        # friction opposes motion: it removes power from the free arm
        M = bare.mass_matrix(q)
        dqdd = arm.forward_dynamics(q, v, np.zeros(4)) - bare.forward_dynamics(q, v, np.zeros(4))
        power = v @ M @ dqdd
        np.testing.assert_allclose(power, -v @ expected, rtol=1e-9)
        assert power < 0
    v = np.array([1.0, -1.0, 0.0, 2.0])
    np.testing.assert_allclose(
        arm.bias(np.zeros(4), v) - bare.bias(np.zeros(4), v),
        [0.1 + 0.03, -0.25, 0.0, 0.8 + 0.07], rtol=0, atol=1e-12,
    )


# ------------------------------------------------------------------- shapes and inversion
def test_batched_shapes_and_values(paper):
    rng = np.random.default_rng(5)
    Q, V, TAU = rng.normal(size=(3, 7, 3))
    assert paper.mass_matrix(Q[0]).shape == (3, 3)
    assert paper.bias(Q[0], V[0]).shape == (3,)
    assert paper.forward_dynamics(Q[0], V[0], TAU[0]).shape == (3,)
    Mb, hb, ab = paper.mass_matrix(Q), paper.bias(Q, V), paper.forward_dynamics(Q, V, TAU)
    assert Mb.shape == (7, 3, 3) and hb.shape == (7, 3) and ab.shape == (7, 3)
    for b in range(7):
        np.testing.assert_allclose(Mb[b], errata_M(Q[b]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(hb[b], errata_h(Q[b], V[b]), rtol=0, atol=1e-12)
        np.testing.assert_allclose(errata_M(Q[b]) @ ab[b] + errata_h(Q[b], V[b]), TAU[b], rtol=0, atol=1e-11)


@pytest.mark.parametrize("name", ["paper-3r", "4r-2passive", "acrobot", "friction"])
def test_forward_dynamics_inverts_inverse_dynamics(name):
    if name == "friction":
        arm = Arm.from_spec(ArmSpec.uniform(5, passive=[2], damping=0.2, friction=0.1, plane="vertical"))
    else:
        arm = robots.load(name)
    n = arm.n
    rng = np.random.default_rng(6)
    Q = rng.uniform(-np.pi, np.pi, (30, n))
    V = rng.uniform(-3, 3, (30, n))
    TAU = rng.uniform(-2, 2, (30, n))
    qdd = arm.forward_dynamics(Q, V, TAU)
    residual = np.einsum("bij,bj->bi", arm.mass_matrix(Q), qdd) + arm.bias(Q, V) - TAU
    assert np.abs(residual).max() < 1e-10 * max(1.0, np.abs(TAU).max())


def test_bad_shapes_raise(paper):
    with pytest.raises(SimulationError, match=r"\(3,\)"):
        paper.mass_matrix(np.zeros(4))
    with pytest.raises(SimulationError, match="batch sizes"):
        paper.bias(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(SimulationError):
        paper.forward_dynamics(np.zeros((2, 3)), np.zeros(3), np.zeros(3))
