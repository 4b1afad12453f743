"""Physics of ``Arm``: Pinocchio's M, h and forward dynamics against independent oracles.

Oracles (written here, not taken from the library):
- the corrected closed form of docs/errata.md for 3 links (M, h, vertical-plane gravity);
- for any planar n-link arm, the textbook Jacobian form
  M = Σ_i m_i J_iᵀ J_i + I_i j_iᵀ j_i and h = Σ_i m_i J_iᵀ (J̇_i v + g ŷ), with J_i the COM
  Jacobian in the plane and j_i = [1 … 1 0 … 0] the link's angular-velocity row;
- for any spatial chain (``axes``, ``directions``), forward kinematics by Rodrigues' formula from
  the axes as given and M = Σ_i (m_i J_v,iᵀ J_v,i + J_ω,iᵀ R_i I_i R_iᵀ J_ω,i), with the rod
  inertia built as R diag(m r²/2, m l²/12, m l²/12) Rᵀ (R turning x onto the link);
- energy: the free frictionless arm conserves ½ vᵀ M v + Σ m_i g z_i along an RK4 run.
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
        lengths=tuple(lengths),
        masses=tuple(rng.uniform(0.1, 2.0, n)),
        coms=tuple(coms),
        passive=passive,
        plane=plane,
        **kw,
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
        [0.1 + 0.03, -0.25, 0.0, 0.8 + 0.07],
        rtol=0,
        atol=1e-12,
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


# ------------------------------------------------------------------------- spatial chains
LETTERS = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1), "-x": (-1, 0, 0), "-y": (0, -1, 0), "-z": (0, 0, -1)}


def unit(value):
    """A letter or a 3-vector as a unit numpy vector (the test's own reading of the spec's input)."""
    v = np.array(LETTERS[value] if isinstance(value, str) else value, dtype=float)
    return v / np.linalg.norm(v)


def rodrigues(axis, angle):
    """Rotation by ``angle`` about the unit ``axis``: I + sin θ K + (1 − cos θ) K²."""
    k = unit(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def x_onto(d):
    """A rotation taking the x axis onto the unit vector d."""
    x = np.array([1.0, 0.0, 0.0])
    k = np.cross(x, d)
    if np.linalg.norm(k) < 1e-12:
        return np.eye(3) if d[0] > 0 else rodrigues((0, 0, 1), math.pi)
    return rodrigues(k, math.atan2(np.linalg.norm(k), x @ d))


def random_spatial(rng, n, plane="horizontal"):
    """A random spatial chain: letters and raw (not unit) vectors for axes and directions, a
    full inertia tensor on some links. Returns the spec and the raw inputs the oracle reads."""

    def pick():
        if rng.random() < 0.4:
            return str(rng.choice(list(LETTERS)))
        return tuple(float(x) for x in rng.normal(size=3) * rng.uniform(0.2, 5.0))

    while True:
        axes = [pick() for _ in range(n)]
        w = [unit(a) for a in axes]
        if any(np.linalg.norm(np.cross(w[0], wi)) > 0.1 for wi in w):  # not all parallel: spatial
            break
    directions = [pick() for _ in range(n)]
    lengths = rng.uniform(0.1, 1.0, n)
    masses = rng.uniform(0.1, 2.0, n)
    radius = rng.uniform(0.005, 0.05, n)
    inertias = []
    for i in range(n):
        if rng.random() < 0.3:  # a full tensor tr(S) 1 − S of a second-moment matrix S: a real body
            A = rng.normal(size=(3, 3)) * 0.1
            S = masses[i] * (A @ A.T + 1e-3 * np.eye(3))
            t = np.trace(S) * np.eye(3) - S
            inertias.append((t[0, 0], t[0, 1], t[0, 2], t[1, 1], t[1, 2], t[2, 2]))
        else:
            inertias.append(None)
    passive = sorted(rng.choice(n, size=int(rng.integers(1, n)), replace=False).tolist())
    spec = ArmSpec(
        lengths=tuple(lengths),
        masses=tuple(masses),
        coms=tuple(lengths * rng.uniform(0.0, 1.0, n)),
        passive=passive,
        inertias=inertias,
        radius=tuple(radius),
        axes=axes,
        directions=directions,
        plane=plane,
    )
    return spec, dict(axes=axes, directions=directions, inertias=inertias)


def link_inertia(spec, raw, i):
    """Link i's inertia about its COM in its own frame, from the raw input (not spec.inertias)."""
    given = raw["inertias"][i]
    if given is not None:
        ixx, ixy, ixz, iyy, iyz, izz = given
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    m, length, r = spec.masses[i], spec.lengths[i], spec.radius[i]
    transverse = m * length**2 / 12
    R = x_onto(unit(raw["directions"][i]))
    return R @ np.diag([min(m * r**2 / 2, 2 * transverse), transverse, transverse]) @ R.T


def spatial_kinematics(spec, raw, q):
    """The test's own forward kinematics: joint origins (n, 3), world joint axes (n, 3), link
    rotations (n, 3, 3), COMs (n, 3) and the tip (3,), m."""
    n = len(q)
    R = rodrigues((1, 0, 0), math.pi / 2) if spec.plane == "vertical" else np.eye(3)
    p = np.zeros(3)
    origins, axes, rotations, coms = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3))
    for i in range(n):
        if i > 0:
            p = p + R @ (spec.lengths[i - 1] * unit(raw["directions"][i - 1]))
        origins[i], axes[i] = p, R @ unit(raw["axes"][i])
        R = R @ rodrigues(raw["axes"][i], q[i])
        rotations[i] = R
        coms[i] = p + R @ (spec.coms[i] * unit(raw["directions"][i]))
    tip = p + R @ (spec.lengths[-1] * unit(raw["directions"][-1]))
    return origins, axes, rotations, coms, tip


def spatial_M_g(spec, raw, q, g0):
    """Jacobian-form M(q) and the gravity torque Σ_i m_i J_v,iᵀ g0 ẑ (gravity −g0 along world z)."""
    n = len(q)
    origins, axes, rotations, coms, _ = spatial_kinematics(spec, raw, q)
    M, g = np.zeros((n, n)), np.zeros(n)
    for i in range(n):
        Jv, Jw = np.zeros((3, n)), np.zeros((3, n))
        for j in range(i + 1):
            Jv[:, j] = np.cross(axes[j], coms[i] - origins[j])
            Jw[:, j] = axes[j]
        I_world = rotations[i] @ link_inertia(spec, raw, i) @ rotations[i].T
        M += spec.masses[i] * Jv.T @ Jv + Jw.T @ I_world @ Jw
        g += spec.masses[i] * Jv.T @ np.array([0.0, 0.0, g0])
    return M, g


@pytest.mark.parametrize("n", range(2, 9))
def test_spatial_chain_matches_jacobian_form_and_own_kinematics(n):
    rng = np.random.default_rng(300 + n)
    spec, raw = random_spatial(rng, n, plane="vertical" if n % 2 else "horizontal")
    arm = Arm.from_spec(spec)
    assert not arm.planar
    worst = 0.0
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, n)
        M_ref, g_ref = spatial_M_g(spec, raw, q, spec.gravity)
        M = arm.mass_matrix(q)
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=1e-12 * np.abs(M_ref).max())
        np.testing.assert_allclose(arm.bias(q, np.zeros(n)), g_ref, rtol=0, atol=1e-12 * max(1.0, np.abs(g_ref).max()))
        _, _, _, _, tip = spatial_kinematics(spec, raw, q)
        np.testing.assert_allclose(arm.tip_position(q), tip, rtol=0, atol=1e-13)
        worst = max(worst, np.abs(M - M_ref).max() / np.abs(M_ref).max())
    assert worst < 1e-13  # measured: at most 1.5e-15 (n = 2..8)


def energy(arm, spec, raw, q, v):
    """½ vᵀ M v (Pinocchio's M) + Σ m_i g z_i (the test's own COM heights), J."""
    _, _, _, coms, _ = spatial_kinematics(spec, raw, q)
    return 0.5 * v @ arm.mass_matrix(q) @ v + spec.gravity * np.dot(spec.masses, coms[:, 2])


def rk4_energy_drift(arm, spec, raw, q, v, dt, duration=0.5):
    """RK4 run of the free arm (τ = 0): the largest |E(t) − E(0)| over the largest kinetic
    energy (the energy the motion exchanges with gravity), and the kinetic energies."""
    zero = np.zeros(arm.n)

    def f(q, v):
        return v, arm.forward_dynamics(q, v, zero)

    E0 = energy(arm, spec, raw, q, v)
    kinetic, drift = [], 0.0
    for _ in range(int(round(duration / dt))):
        k1 = f(q, v)
        k2 = f(q + dt / 2 * k1[0], v + dt / 2 * k1[1])
        k3 = f(q + dt / 2 * k2[0], v + dt / 2 * k2[1])
        k4 = f(q + dt * k3[0], v + dt * k3[1])
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v = v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        kinetic.append(0.5 * v @ arm.mass_matrix(q) @ v)
        drift = max(drift, abs(energy(arm, spec, raw, q, v) - E0))
    return drift / max(kinetic), np.array(kinetic)


@pytest.mark.parametrize("n", range(2, 9))
def test_free_spatial_arm_conserves_energy(n):
    rng = np.random.default_rng(400 + n)
    spec, raw = random_spatial(rng, n, plane="horizontal" if n % 2 else "vertical")
    arm = Arm.from_spec(spec)
    q, v = rng.uniform(-np.pi, np.pi, n), rng.uniform(-2.0, 2.0, n)
    drift, kinetic = rk4_energy_drift(arm, spec, raw, q, v, dt=1e-3)
    assert kinetic.max() > 1e-3 and np.ptp(kinetic) > 0.1 * kinetic.max()  # it moved, gravity did work
    assert drift < 1e-6  # measured at dt = 1 ms over 0.5 s: 1.4e-12 (n = 2) to 5.4e-8 (n = 5)
    # the drift is RK4's O(dt⁴) error, not a model mismatch: twice the step, about 16 times the drift
    coarse, _ = rk4_energy_drift(arm, spec, raw, q, v, dt=2e-3)
    assert coarse > 8 * drift


@pytest.mark.parametrize("axis", ["y", "x", "-y", (0.6, 0.0, 0.8)])
def test_parallel_axes_other_than_z_make_a_planar_arm(axis):
    """All axes parallel (some flipped): planar, and M is the planar Jacobian form's."""
    n = 4
    signs = [1, -1, 1, 1]
    axes = [tuple(s * c for c in unit(axis)) for s in signs]
    # links normal to the axis (so that the planar oracle's geometry holds): x_onto a normal vector
    normal = np.cross(unit(axis), [0.0, 0.0, 1.0] if abs(unit(axis)[2]) < 0.9 else [1.0, 0.0, 0.0])
    normal /= np.linalg.norm(normal)
    spec = ArmSpec(
        lengths=(0.3, 0.5, 0.2, 0.4),
        masses=(1.0, 0.5, 0.8, 0.3),
        coms=(0.1, 0.25, 0.2, 0.05),
        passive=[1],
        axes=axes,
        directions=[tuple(normal)] * n,
    )
    arm = Arm.from_spec(spec)
    assert arm.planar
    np.testing.assert_allclose(np.abs(arm.plane_frame.rotation[:, 2] @ unit(axis)), 1.0, atol=1e-12)
    rng = np.random.default_rng(11)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, n)
        M_ref, _ = planar_M_h(q * signs, np.zeros(n), spec.masses, spec.lengths, spec.coms, rod_izz_about(spec))
        M_ref = np.outer(signs, signs) * M_ref  # a flipped axis flips its joint's sign
        np.testing.assert_allclose(arm.mass_matrix(q), M_ref, rtol=0, atol=1e-12 * np.abs(M_ref).max())
        assert arm.tip_position(q).shape == (2,)
    mixed = Arm.from_spec(ArmSpec(**{**_fields(spec), "axes": ["z", "y", "y", "z"]}))
    assert not mixed.planar and mixed.tip_position(np.zeros(n)).shape == (3,)


def rod_izz_about(spec):
    """The rod's moment about the joint axes (normal to the links): m l²/12."""
    return [m * length**2 / 12 for m, length in zip(spec.masses, spec.lengths, strict=True)]


def _fields(spec):
    return {k: getattr(spec, k) for k in ("lengths", "masses", "coms", "passive")}
