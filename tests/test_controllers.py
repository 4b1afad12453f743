"""Partly stable controllers: family size, regulated sets, the PSC equations, the paper's laws
(5)–(7) with the corrected model, singular detection and bad input.

The PSC equations are checked against facts the test computes itself: the PD law on S, the
passive rows M[P,:] q̈ + h_P = 0, and ABA(τ) = q̈ for τ_A = M[A,:] q̈ + h_A, τ_P = 0.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
from errata import PAPER_A, PAPER_B
from errata import bias as errata_h
from errata import mass_matrix as errata_M

from underactuated import Arm, ArmSpec, SimulationError, partly_stable_controllers, robots, simulate

A1, A2, A3 = PAPER_A
B1, B2, B3, B4 = PAPER_B
Q3_SINGULAR = math.acos(-A3 / B3)  # m32 = a3 + b3 cos q3 = 0 at |q3| = 2.3005 rad


def errata_h3(q, v):
    return errata_h(q, v)[2]


def arm_4r2p():
    return robots.load("4r-2passive")


ARMS = {
    "paper-3r": lambda: robots.load("paper-3r"),
    "4r-2passive": arm_4r2p,
    "5r-2passive": lambda: Arm.from_spec(ArmSpec.uniform(5, passive=[1, 4], length=0.2, mass=0.2)),
    "acrobot": lambda: robots.load("acrobot"),
    "pendubot": lambda: robots.load("pendubot"),
    "3r-vertical-friction": lambda: Arm.from_spec(
        ArmSpec.uniform(3, passive=[0], damping=0.05, friction=0.02, plane="vertical")
    ),
}


def psc_reference(arm, S, q, v, q_goal, kp, kv):
    """q̈ and τ of the PSC regulating S, solved here from Pinocchio's M and h."""
    n, P, A = arm.n, list(arm.passive), list(arm.active)
    U = [i for i in range(n) if i not in S]
    M, h = arm.mass_matrix(q), arm.bias(q, v)
    qdd = np.zeros(n)
    qdd[list(S)] = kp[list(S)] * (q_goal[list(S)] - q[list(S)]) - kv[list(S)] * v[list(S)]
    qdd[U] = np.linalg.solve(M[np.ix_(P, U)], -h[P] - M[np.ix_(P, list(S))] @ qdd[list(S)])
    tau = np.zeros(n)
    tau[A] = M[A, :] @ qdd + h[A]
    return qdd, tau, M, h


def well_conditioned(M, P, U, ratio=0.02):
    A = M[np.ix_(P, U)]
    return np.linalg.svd(A, compute_uv=False)[-1] > ratio * np.linalg.norm(M[P, :], 2)


# -------------------------------------------------------------------------- family size
@pytest.mark.parametrize(
    "n, passive, count",
    [
        (2, [0], 2),
        (3, [2], 3),
        (3, [0, 1], 3),
        (4, [1, 3], 6),
        (4, [3], 4),
        (5, [1, 4], 10),
        (5, [4], 5),
        (6, [0, 2, 4], 20),
        (7, [6], 7),
    ],
)
def test_family_size_is_n_choose_m(n, passive, count):
    arm = Arm.from_spec(ArmSpec.uniform(n, passive=passive))
    fam = partly_stable_controllers(arm)
    assert len(fam) == count == arm.n_psc
    m = n - len(passive)
    sets = [c.regulated for c in fam]
    assert len(set(sets)) == count and all(len(S) == m for S in sets)
    assert all(tuple(sorted(S)) == S for S in sets)
    for k, c in enumerate(fam):
        assert c.index == k
        assert sorted(c.regulated + c.free) == list(range(n))
    active = tuple(i for i in range(n) if i not in passive)
    assert fam[0].regulated == active and fam[0].collocated
    assert not any(c.collocated for c in list(fam)[1:])


def test_paper_numbering_of_regulated_sets():
    fam = partly_stable_controllers(robots.load("paper-3r"))
    assert [c.regulated for c in fam] == [(0, 1), (0, 2), (1, 2)]  # laws 1, 2, 3 of the paper
    assert [c.free for c in fam] == [(2,), (1,), (0,)]
    np.testing.assert_array_equal(fam.kp, [4, 8, 14])
    np.testing.assert_array_equal(fam.kv, [2, 4, 2])


def test_four_link_two_passive_regulated_sets():
    fam = partly_stable_controllers(arm_4r2p())
    assert fam[0].regulated == (0, 2)
    assert sorted(c.regulated for c in fam) == [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    np.testing.assert_array_equal(fam.regulated, [[c in fam[k].regulated for c in range(4)] for k in range(len(fam))])


# -------------------------------------------------------------------- PSC equations
@pytest.mark.parametrize("name", list(ARMS))
def test_every_psc_regulates_its_set_and_aba_returns_its_qdd(name):
    arm = ARMS[name]()
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    kp = rng.uniform(1, 20, arm.n)
    kv = rng.uniform(0.5, 8, arm.n)
    fam = partly_stable_controllers(arm, kp, kv)
    P = list(arm.passive)
    checked = 0
    for _ in range(25):
        q = rng.uniform(-np.pi, np.pi, arm.n)
        v = rng.uniform(-2, 2, arm.n)
        q_goal = rng.uniform(-np.pi, np.pi, arm.n)
        for c in fam:
            M = arm.mass_matrix(q)
            if not well_conditioned(M, P, list(c.free)):
                continue
            qdd, sing = fam.accelerations(
                np.array([c.index]), q[None], v[None], M[P][None], arm.bias(q, v)[P][None], q_goal
            )
            assert not sing[0]
            qdd = qdd[0]
            ref_qdd, tau, M, h = psc_reference(arm, c.regulated, q, v, q_goal, kp, kv)
            scale = max(1.0, np.abs(ref_qdd).max())
            np.testing.assert_allclose(qdd, ref_qdd, rtol=0, atol=1e-10 * scale)
            # passive rows: M[P,:] q̈ + h_P = 0, i.e. τ_P = 0 is consistent with q̈
            bound = 1e-12 * max(1.0, np.abs(h).max(), np.abs(M).max() * scale)
            assert np.abs(M[P] @ qdd + h[P]).max() < bound
            # the physics (ABA) driven by τ (τ_P = 0) reproduces the PSC's q̈
            np.testing.assert_allclose(arm.forward_dynamics(q, v, tau), qdd, rtol=0, atol=1e-9 * scale)
            checked += 1
    assert checked >= 10 * len(fam)


@pytest.mark.parametrize("name", ["paper-3r", "4r-2passive", "5r-2passive", "3r-vertical-friction"])
def test_simulated_passive_torque_is_exactly_zero(name):
    arm = ARMS[name]()
    fam = partly_stable_controllers(arm, singular_policy="collocated")
    n, P, A = arm.n, list(arm.passive), list(arm.active)
    genes = list(range(len(fam)))
    x_goal = np.r_[np.full(n, 0.5), np.zeros(n)]
    tr = simulate(arm, fam, genes, np.zeros(2 * n), x_goal, T=0.05 * len(genes), dt=0.01)
    assert np.all(tr.tau[:, P] == 0.0)
    assert np.abs(tr.tau[:, A]).max() > 1e-3
    assert set(tr.active.tolist()) <= set(genes)


# ------------------------------------------------------------------ the paper's laws (5)–(7)
def paper_laws(q, v, qd, kp, kv):
    """Eq. (5)–(7) with the corrected model: q̈ of laws 1, 2, 3 (desired velocity/acceleration 0)."""
    M = errata_M(q)
    m31, m32, m33 = M[2]
    h3 = errata_h3(q, v)
    pd = kp * (qd - q) - kv * v
    law1 = np.array([pd[0], pd[1], -(h3 + m31 * pd[0] + m32 * pd[1]) / m33])
    law2 = np.array([pd[0], -(h3 + m31 * pd[0] + m33 * pd[2]) / m32, pd[2]])
    law3 = np.array([-(h3 + m32 * pd[1] + m33 * pd[2]) / m31, pd[1], pd[2]])
    return law1, law2, law3, (m31, m32)


def test_paper_laws_equal_psc_accelerations():
    arm = robots.load("paper-3r")
    kp, kv = np.array([4.0, 8.0, 14.0]), np.array([2.0, 4.0, 2.0])
    fam = partly_stable_controllers(arm)
    rng = np.random.default_rng(7)
    n_checked = 0
    for _ in range(200):
        q, v, qd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3, 3, 3), rng.uniform(-np.pi, np.pi, 3)
        *laws, (m31, m32) = paper_laws(q, v, qd, kp, kv)
        if min(abs(m31), abs(m32)) < 2e-3:
            continue
        M, h = arm.mass_matrix(q), arm.bias(q, v)
        qdd, sing = fam.accelerations(
            np.arange(3),
            np.tile(q, (3, 1)),
            np.tile(v, (3, 1)),
            np.tile(M[[2]], (3, 1, 1)),
            np.tile(h[[2]], (3, 1)),
            qd,
        )
        assert not sing.any()
        for k in range(3):
            np.testing.assert_allclose(qdd[k], laws[k], rtol=1e-11, atol=1e-11)
        n_checked += 1
    assert n_checked > 150


# ------------------------------------------------------------------------- singularities
def test_singular_m32_detected_for_psc1_never_for_psc0():
    arm = robots.load("paper-3r")
    fam = partly_stable_controllers(arm)
    assert abs(A3 + B3 * math.cos(Q3_SINGULAR)) < 1e-15
    assert abs(Q3_SINGULAR - 2.3005) < 1e-4
    rng = np.random.default_rng(8)
    q = rng.uniform(-np.pi, np.pi, (40, 3))
    q[:20, 2] = Q3_SINGULAR
    q[10:20, 2] *= -1
    v = rng.uniform(-1, 1, (40, 3))
    M, h = arm.mass_matrix(q), arm.bias(q, v)
    goal = np.ones(3)
    qdd1, sing1 = fam.accelerations(np.ones(40, int), q, v, M[:, [2]], h[:, [2]], goal)
    qdd0, sing0 = fam.accelerations(np.zeros(40, int), q, v, M[:, [2]], h[:, [2]], goal)
    assert sing1[:20].all()
    assert not sing0.any()
    np.testing.assert_array_equal(qdd1[:20], qdd0[:20])  # the fallback is the collocated PSC
    assert np.all(np.isfinite(qdd1))
    # away from m32 = 0 (|m32| well above 1 % of the row) PSC 1 is not flagged
    m32 = A3 + B3 * np.cos(q[20:, 2])
    far = np.abs(m32) > 0.03 * np.linalg.norm(M[20:, 2, :], axis=1)
    assert far.sum() > 5 and not sing1[20:][far].any()
    # PSC 0 over a grid of the whole workspace, including both singular q3
    grid = np.stack(np.meshgrid(*[np.linspace(-np.pi, np.pi, 13)] * 2, [Q3_SINGULAR, -Q3_SINGULAR, 0.0]), -1)
    grid = grid.reshape(-1, 3)
    Mg, hg = arm.mass_matrix(grid), arm.bias(grid, np.zeros_like(grid))
    _, s0 = fam.accelerations(np.zeros(len(grid), int), grid, 0 * grid, Mg[:, [2]], hg[:, [2]], goal)
    assert not s0.any()


def test_singular_m31_detected_for_psc2():
    arm = robots.load("paper-3r")
    fam = partly_stable_controllers(arm)
    q = np.array([[0.2, math.acos(-1 / 3), math.pi], [0.2, -math.acos(-1 / 3), math.pi]])  # m31 = 0
    np.testing.assert_allclose(errata_M(q[0])[2, 0], 0, atol=1e-15)
    M, h = arm.mass_matrix(q), arm.bias(q, np.zeros((2, 3)))
    _, sing = fam.accelerations(np.full(2, 2), q, np.zeros((2, 3)), M[:, [2]], h[:, [2]], np.ones(3))
    assert sing.all()


def test_singular_fallback_is_counted_in_simulation():
    arm = robots.load("paper-3r")
    x = np.r_[0.3, 0.2, Q3_SINGULAR, 0, 0, 0]  # start and goal on m32 = 0: PSC 1 stays singular
    fall = partly_stable_controllers(arm, singular_policy="collocated")
    tr = simulate(arm, fall, [1], x, x, T=0.2)
    assert tr.singular_events == 4 * 20 + 1 and not tr.singular and tr.feasible
    assert np.all(tr.active == 0)
    stop = partly_stable_controllers(arm, singular_policy="infeasible")
    tr = simulate(arm, stop, [1], x, x, T=0.2)
    assert tr.singular and not tr.feasible and tr.stop == 0 and tr.singular_events >= 1
    # the collocated PSC on the same state: never singular
    tr = simulate(arm, stop, [0], x, x, T=0.2)
    assert tr.singular_events == 0 and tr.feasible


# ------------------------------------------------------------------------- torque limits
def test_torque_limit_saturates_active_joints_only():
    arm = robots.load("paper-3r")
    fam = partly_stable_controllers(arm, torque_limit=[0.05, 0.05, -1.0])
    tr = simulate(arm, fam, [0], np.zeros(6), np.r_[1, 1, 1, 0, 0, 0], T=0.5)
    assert tr.saturated_events > 0
    assert np.abs(tr.tau[:, :2]).max() <= 0.05
    assert np.all(tr.tau[:, 2] == 0.0)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(kp=[4, 0, 14]), r"kp = \[4\.0, 0\.0, 14\.0\]"),
        (dict(kp=[4, -8, 14]), r"-8"),
        (dict(kv=[2, 4, float("nan")]), r"kv = .*nan"),
        (dict(kp=[4, 8]), r"kp must have 3 entries.*\(2,\)"),
        (dict(kv=[[2, 4, 2]]), r"kv must have 3 entries.*\(1, 3\)"),
        (dict(singular_policy="ignore"), r"'ignore'"),
        (dict(singular_tol=0.0), r"singular_tol = 0\.0"),
        (dict(torque_limit=[1, 0, 1]), r"torque_limit"),
        (dict(torque_limit="effort"), r"'effort'"),
    ],
)
def test_bad_controller_input_raises(kwargs, match):
    arm = robots.load("paper-3r")
    with pytest.raises(SimulationError, match=match):
        partly_stable_controllers(arm, **kwargs)


# ------------------------------------------------------------------ single-state torques
def test_psc_torque_of_one_state_imposes_the_pd_error_dynamics_on_the_paper_arm():
    """τ from ``PSC.torque`` at one state, applied through the errata's closed-form model
    (M q̈ + h = τ), gives q̈_S = kp e + kv ė on the regulated joints and τ_P = 0."""
    arm = robots.load("paper-3r")
    fam = partly_stable_controllers(arm)
    rng = np.random.default_rng(7)
    q, v = rng.uniform(-1.5, 1.5, 3), rng.uniform(-1, 1, 3)
    goal = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    for psc in fam:
        tau = psc.torque(q, v, goal)
        assert tau.shape == (3,) and tau[2] == 0.0
        qdd = np.linalg.solve(errata_M(q), tau - errata_h(q, v))
        S = list(psc.regulated)
        want = fam.kp * (goal[:3] - q) + fam.kv * (goal[3:] - v)
        np.testing.assert_allclose(qdd[S], want[S], rtol=1e-9, atol=1e-9)
    # a goal of positions alone means at rest there
    np.testing.assert_array_equal(fam[1].torque(q, v, goal[:3]), fam[1].torque(q, v, goal))


def test_family_torques_batch_equals_the_simulators_first_torque():
    arm = robots.load("paper-3r")
    fam = partly_stable_controllers(arm)
    x0 = np.array([0.2, -0.3, 0.4, 0.1, 0.0, -0.2])
    goal = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    for k in range(len(fam)):
        tr = simulate(arm, fam, genes=[k, 0], x0=x0, x_goal=goal, T=0.1, dt=0.01)
        tau, singular = fam.torques(k, x0[:3], x0[3:], goal)
        np.testing.assert_allclose(tau, tr.tau[0], rtol=0, atol=1e-12)
        assert singular is False
    Q = np.tile(x0[:3], (3, 1))
    V = np.tile(x0[3:], (3, 1))
    tau, singular = fam.torques(np.arange(3), Q, V, goal)
    assert tau.shape == (3, 3) and singular.shape == (3,)
    np.testing.assert_array_equal(tau[1], fam[1].torque(x0[:3], x0[3:], goal))


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda f: f.torques(3, np.zeros(3), np.zeros(3), np.ones(3)), "PSC indices 0..2"),
        (lambda f: f.torques(0, np.zeros(2), np.zeros(2), np.ones(3)), "q and v must both be"),
        (lambda f: f.torques(0, np.zeros(3), np.zeros(3), np.ones(4)), "goal must be"),
    ],
)
def test_bad_torque_calls_name_the_problem(call, match):
    with pytest.raises(SimulationError, match=match):
        call(partly_stable_controllers(robots.load("paper-3r")))


def test_torques_with_a_searched_schedules_gains_equal_what_the_run_applied():
    from underactuated import load_scenario

    sc = load_scenario("paper-4.1-obstacle", T=1.0, segments=4, **{"search.gains": "per-psc"})
    reals = np.random.default_rng(3).uniform(0, 1, sc.space.n_real)
    genes = np.array([1, 0, 2, 1])
    tr = sc.trajectory(genes, reals=reals)
    schedule = sc.schedule(reals, 1)
    gains = (np.asarray(schedule.kp)[0], np.asarray(schedule.kv)[0])
    tau, _ = sc.controllers.torques(int(genes[0]), tr.q[0], tr.v[0], sc.goal, gains=gains)
    np.testing.assert_allclose(tau, tr.tau[0], atol=1e-12)
    plain, _ = sc.controllers.torques(int(genes[0]), tr.q[0], tr.v[0], sc.goal)
    assert not np.allclose(plain, tr.tau[0])  # the family's own gains are not the searched ones
