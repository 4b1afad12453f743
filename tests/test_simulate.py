"""Switched closed-loop simulation against independent facts.

- regulated joints follow the analytic solution of ë + K_v ė + K_p e = 0;
- the free arm (τ = 0, horizontal, no friction), integrated here by RK4 through
  ``arm.forward_dynamics``, conserves kinetic energy and angular momentum about the base (both
  computed here from planar kinematics, not from the library), with 4th-order convergence;
- batched and single rollouts agree; divergence is flagged without NaN; shapes, recorded τ,
  unenforced position limits, bad input.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from underactuated import (
    Arm,
    ArmSpec,
    SimulationError,
    partly_stable_controllers,
    robots,
    simulate,
    simulate_batch,
)

PAPER_GOAL = np.r_[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def paper():
    return robots.load("paper-3r")


# ------------------------------------------------------------------------------ oracles
def pd_error(t, e0, de0, kp, kv):
    """Solution e(t) of ë + kv ė + kp e = 0 with e(0) = e0, ė(0) = de0."""
    disc = kv * kv - 4.0 * kp
    if disc < 0:  # under-damped
        s, w = -kv / 2.0, np.sqrt(-disc) / 2.0
        return np.exp(s * t) * (e0 * np.cos(w * t) + (de0 - s * e0) / w * np.sin(w * t))
    if disc > 0:  # over-damped
        r = np.sqrt(disc)
        s1, s2 = (-kv + r) / 2.0, (-kv - r) / 2.0
        c1 = (de0 - s2 * e0) / (s1 - s2)
        return c1 * np.exp(s1 * t) + (e0 - c1) * np.exp(s2 * t)
    s = -kv / 2.0  # critically damped
    return (e0 + (de0 - s * e0) * t) * np.exp(s * t)


def planar_kinematics(q, spec):
    """Tip position of a planar chain in the plane frame (links along x at q = 0)."""
    th = np.cumsum(q, axis=-1)
    lengths = np.asarray(spec.lengths)
    return np.stack([(lengths * np.cos(th)).sum(-1), (lengths * np.sin(th)).sum(-1)], axis=-1)


def energy_momentum(q, v, spec, g0=0.0):
    """Kinetic energy, potential energy (g0 along −y) and angular momentum about the base (z)."""
    th, w = np.cumsum(q), np.cumsum(v)
    joint, joint_vel = np.zeros(2), np.zeros(2)
    T = V = L = 0.0
    for i in range(spec.n):
        e = np.array([np.cos(th[i]), np.sin(th[i])])
        e_perp = np.array([-np.sin(th[i]), np.cos(th[i])])
        m, r, izz = spec.masses[i], spec.coms[i], spec.inertias[i][5]
        c = joint + r * e
        cd = joint_vel + r * w[i] * e_perp
        T += 0.5 * m * cd @ cd + 0.5 * izz * w[i] ** 2
        V += m * g0 * c[1]
        L += m * (c[0] * cd[1] - c[1] * cd[0]) + izz * w[i]
        joint = joint + spec.lengths[i] * e
        joint_vel = joint_vel + spec.lengths[i] * w[i] * e_perp
    return T, V, L


def free_rk4(arm, q, v, dt, N):
    """Classic RK4 on q̈ = ABA(q, v, 0), the same scheme as the simulator's."""
    zero = np.zeros(arm.n)

    def f(q, v):
        return arm.forward_dynamics(q, v, zero)

    Q, V = [q], [v]
    for _ in range(N):
        a1 = f(q, v)
        v2 = v + 0.5 * dt * a1
        a2 = f(q + 0.5 * dt * v, v2)
        v3 = v + 0.5 * dt * a2
        a3 = f(q + 0.5 * dt * v2, v3)
        v4 = v + dt * a3
        a4 = f(q + dt * v3, v4)
        q, v = q + dt / 6 * (v + 2 * v2 + 2 * v3 + v4), v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        Q.append(q)
        V.append(v)
    return np.array(Q), np.array(V)


def psc_torque(arm, family, k, q, v, q_goal):
    """τ of PSC k at (q, v), solved here from Pinocchio's M and h."""
    S, P, A = list(family[k].regulated), list(arm.passive), list(arm.active)
    U = [i for i in range(arm.n) if i not in S]
    M, h = arm.mass_matrix(q), arm.bias(q, v)
    qdd = np.zeros(arm.n)
    qdd[S] = family.kp[S] * (q_goal[S] - q[S]) - family.kv[S] * v[S]
    qdd[U] = np.linalg.solve(M[np.ix_(P, U)], -h[P] - M[np.ix_(P, S)] @ qdd[S])
    tau = np.zeros(arm.n)
    tau[A] = M[A] @ qdd + h[A]
    return tau


# --------------------------------------------------------------------- PD error dynamics
PD_CASES = {
    # name: (robot, gains or None, x0, q_goal, T, damping regimes of the gains: sign of kv² − 4 kp)
    "paper/paper-gains": ("paper-3r", None, [0.3, -0.2, 0.1, 0.2, 0.1, -0.1], [0.5, 0.4, 0.1], 3.0, {-1}),
    "paper/over-damped": (
        "paper-3r",
        ([2.0, 3.0, 1.5], [5.0, 4.0, 3.0]),
        [0.3, -0.2, 0.1, 0.2, 0.1, -0.1],
        [0.5, 0.4, 0.1],
        3.0,
        {1},
    ),
    "4r-2passive": ("4r-2passive", None, [1.5, -0.1, 1.6, 1.0, 0.1, -0.2, 0.0, 0.1], [1.7, -0.3, 1.4, 0.8], 2.0, {-1}),
    "4r-2passive/mixed": (
        "4r-2passive",
        ([2.0, 4.0, 9.0, 1.0], [5.0, 4.0, 2.0, 3.0]),
        [1.5, -0.1, 1.6, 1.0, 0.1, -0.2, 0.0, 0.1],
        [1.7, -0.3, 1.4, 0.8],
        2.0,
        {-1, 0, 1},
    ),
}


@pytest.mark.parametrize("case", list(PD_CASES))
def test_regulated_joints_follow_the_pd_error_ode(case):
    robot, gains, x0, q_goal, T, regimes = PD_CASES[case]
    arm = robots.load(robot)
    n = arm.n
    fam = partly_stable_controllers(arm, *(gains or (None, None)), singular_policy="infeasible")
    x0, q_goal = np.asarray(x0), np.asarray(q_goal)
    assert {int(np.sign(kv * kv - 4 * kp)) for kp, kv in zip(fam.kp, fam.kv, strict=True)} == regimes
    worst = 0.0
    for c in fam:
        tr = simulate(arm, fam, [c.index], x0, np.r_[q_goal, np.zeros(n)], T=T, dt=0.01)
        assert tr.feasible and tr.singular_events == 0
        for j in c.regulated:
            e = pd_error(tr.t, q_goal[j] - x0[j], -x0[n + j], fam.kp[j], fam.kv[j])
            worst = max(worst, np.abs((q_goal[j] - tr.q[:, j]) - e).max())
        moved = [j for j in c.free if np.abs(tr.q[:, j] - x0[j]).max() > 1e-3]
        assert moved, "an unregulated joint should move (else the check is vacuous)"
    # RK4 on the linear error ODE: O(dt^4) global error; measured ≈ 1e-9 rad at dt = 0.01
    assert worst < 1e-7, worst


def test_pd_oracle_solves_its_ode():
    t = np.linspace(0, 3, 3001)
    for kp, kv in ((4.0, 2.0), (2.0, 5.0), (4.0, 4.0)):
        e = pd_error(t, 0.7, -0.3, kp, kv)
        de, dde = np.gradient(e, t), np.gradient(np.gradient(e, t), t)
        assert abs(e[0] - 0.7) < 1e-15 and abs(de[0] - (-0.3)) < 2e-3
        assert np.abs(dde + kv * de + kp * e)[5:-5].max() < 1e-4


# -------------------------------------------------------------------------- free system
def test_free_arm_conserves_energy_and_angular_momentum(paper):
    spec = robots.spec("paper-3r")
    q0, v0 = np.array([0.3, -0.5, 1.0]), np.array([1.0, -1.5, 2.0])
    # the oracle agrees with Pinocchio's own momentum/energy at the initial state
    T0, _, L0 = energy_momentum(q0, v0, spec)
    assert abs(T0 - 0.5 * v0 @ paper.mass_matrix(q0) @ v0) < 1e-15
    data = paper.model.createData()
    hg = pin.computeCentroidalMomentum(paper.model, data, q0, v0)
    L_pin = hg.angular + np.cross(data.com[0], hg.linear)
    assert abs(L_pin[2] - L0) < 1e-14 and np.abs(L_pin[:2]).max() < 1e-14
    drift = {}
    for dt in (0.01, 0.005):
        Q, V = free_rk4(paper, q0, v0, dt, int(round(10.0 / dt)))
        TL = np.array([energy_momentum(q, v, spec)[::2] for q, v in zip(Q, V, strict=True)])
        drift[dt] = np.abs(TL / TL[0] - 1).max(axis=0)
    # measured at dt = 0.01 over 10 s: energy 3.7e-8, angular momentum 2.0e-8 (relative)
    assert drift[0.01][0] < 1e-6 and drift[0.01][1] < 1e-6
    assert np.abs(V).max() > 1.0  # a real motion, not a rest state
    # 4th-order convergence of RK4: halving dt divides the drift by about 16
    ratio = drift[0.01] / drift[0.005]
    assert np.all((ratio > 10) & (ratio < 25)), ratio


def test_free_five_link_arm_conserves_energy_and_momentum():
    spec = ArmSpec(
        lengths=(0.3, 0.2, 0.25, 0.15, 0.2),
        masses=(0.5, 0.4, 0.3, 0.2, 0.2),
        coms=(0.12, 0.1, 0.1, 0.07, 0.05),
        passive=[1, 3],
    )
    arm = Arm.from_spec(spec)
    q0, v0 = np.array([0.2, -0.4, 0.9, 0.3, -1.0]), np.array([0.8, -1.0, 0.5, 1.5, -0.7])
    Q, V = free_rk4(arm, q0, v0, 0.01, 300)
    TL = np.array([energy_momentum(q, v, spec)[::2] for q, v in zip(Q, V, strict=True)])
    assert np.abs(TL / TL[0] - 1).max() < 1e-6


def test_vertical_free_arm_conserves_total_energy_and_friction_dissipates():
    spec = ArmSpec.uniform(3, passive=[2], plane="vertical")
    arm = Arm.from_spec(spec)
    q0, v0 = np.array([0.4, -0.3, 0.8]), np.array([0.5, 0.0, -1.0])
    # the falling chain whips (|v| ≈ 19 rad/s within 1 s): dt = 0.002 s, 1 s (drift ≈ 1.4e-7 J)
    Q, V = free_rk4(arm, q0, v0, 0.002, 500)
    E = np.array([sum(energy_momentum(q, v, spec, spec.gravity)[:2]) for q, v in zip(Q, V, strict=True)])
    swing = max(energy_momentum(q, v, spec)[0] for q, v in zip(Q, V, strict=True))
    assert swing > 1.0 and np.abs(E - E[0]).max() < 1e-6 * swing
    lossy = Arm.from_spec(ArmSpec.uniform(3, passive=[2], plane="vertical", damping=0.02, friction=0.01))
    Q, V = free_rk4(lossy, q0, v0, 0.002, 500)
    E = np.array([sum(energy_momentum(q, v, spec, spec.gravity)[:2]) for q, v in zip(Q, V, strict=True)])
    assert np.all(np.diff(E) < 1e-12) and E[0] - E[-1] > 0.01 * swing


# ----------------------------------------------------------------------- batch vs single
def test_batched_and_single_rollouts_agree(paper):
    fam = partly_stable_controllers(paper, singular_policy="collocated")
    rng = np.random.default_rng(11)
    genes = rng.integers(0, 3, (24, 50))
    # threads=1: the numbers do not depend on it (see the next test), and a loaded 2-core
    # machine makes Pinocchio's 2-thread parallel calls on a small batch very slow
    batch = simulate_batch(paper, fam, genes, np.zeros(6), PAPER_GOAL, T=10.0, dt=0.01, threads=1)
    ok = np.flatnonzero(~batch.diverged)[:3]
    assert ok.size == 3
    for b in ok:
        single = simulate(paper, fam, genes[b], np.zeros(6), PAPER_GOAL, T=10.0, dt=0.01)
        assert single.stop == batch.stop[b] == 1000 and not single.diverged
        for name in ("q", "v", "tip"):
            np.testing.assert_allclose(getattr(single, name), getattr(batch, name)[b], rtol=0, atol=1e-12, err_msg=name)
        # τ reaches ≈ 6 N m; the two engines form it differently (M q̈ + h vs RNEA(q, v, q̈))
        np.testing.assert_allclose(single.tau, batch.tau[b], rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(single.active, batch.active[b])
        assert single.singular_events == batch.singular_events[b]
    # measured: max |Δq|, |Δv| ≈ 2e-15 over 10 s for these non-diverging sequences, |Δτ| ≈ 1e-12


@pytest.mark.parametrize(
    "spec",
    [
        ArmSpec.uniform(3, passive=[2], plane="vertical", damping=(0.05, 0.02, 0.03), friction=(0.01, 0.0, 0.02)),
        ArmSpec.uniform(4, passive=[1, 3], plane="vertical", damping=0.01, friction=0.005),
    ],
    ids=["3r-vertical-friction", "4r-2passive-vertical-friction"],
)
def test_batched_and_single_agree_with_gravity_and_friction(spec):
    """The batch engine builds M[P,:] from a gravity-free RNEA and adds friction itself."""
    arm = Arm.from_spec(spec)
    n = arm.n
    fam = partly_stable_controllers(arm, singular_policy="collocated")
    # sequences that stay bounded (several PSCs of the 4-link arm have unstable zero dynamics
    # and blow up within a second; near a blow-up the two engines' rounding is amplified)
    genes = np.array([[0, 1, 0, 2] if n == 3 else [4, 0, 2, 0], [len(fam) - 1, 0, 0, 0]])
    x0 = np.r_[np.linspace(0.4, -0.4, n), np.linspace(-0.2, 0.3, n)]
    x_goal = np.r_[np.linspace(0.6, 0.2, n), np.zeros(n)]
    batch = simulate_batch(arm, fam, genes, x0, x_goal, T=1.0, threads=1)
    for b in range(2):
        single = simulate(arm, fam, genes[b], x0, x_goal, T=1.0)
        assert single.stop == batch.stop[b] == 100 and not single.diverged
        # relative: some of these runs reach |v| ≈ 30 rad/s (measured agreement ≈ 1e-13 relative);
        # the absolute floor scales with the run's peak (an entry crossing zero, say −0.0165 rad/s
        # when |v| reaches 30 rad/s elsewhere, differed by 1.7e-12 rad/s on an AMD EPYC machine)
        for got, want in ((single.q, batch.q[b]), (single.v, batch.v[b])):
            np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-12 * max(1.0, np.abs(want).max()))
        # τ is formed as M q̈ + h (single) and RNEA(q, v, q̈) (batch): rounding differs by ~1e-12 N m
        np.testing.assert_allclose(single.tau, batch.tau[b], rtol=1e-10, atol=1e-11)  # measured 2.5e-12 rel
        assert np.abs(single.tau[:, list(arm.active)]).max() > 0.1  # gravity is being held


def test_batch_of_different_initial_states(paper):
    fam = partly_stable_controllers(paper)
    rng = np.random.default_rng(12)
    x0 = np.c_[rng.uniform(-0.5, 0.5, (4, 3)), np.zeros((4, 3))]
    genes = np.array([[0, 1], [0, 2], [2, 0], [1, 1]])
    batch = simulate_batch(paper, fam, genes, x0, PAPER_GOAL, T=0.2, threads=2)
    one = simulate_batch(paper, fam, genes, x0, PAPER_GOAL, T=0.2, threads=1)
    np.testing.assert_array_equal(batch.q, one.q)
    np.testing.assert_array_equal(batch.tau, one.tau)
    for b in range(4):
        single = simulate(paper, fam, genes[b], x0[b], PAPER_GOAL, T=0.2)
        np.testing.assert_allclose(single.q, batch.q[b], rtol=0, atol=1e-13)
        np.testing.assert_array_equal(batch.q[b, 0], x0[b, :3])


# --------------------------------------------------------------------------- divergence
def test_divergence_is_flagged_without_nan(paper):
    fam = partly_stable_controllers(paper)
    tr = simulate(paper, fam, [1], np.zeros(6), PAPER_GOAL, T=10.0)
    assert tr.diverged and not tr.feasible and tr.stop < 1000
    for name in ("t", "q", "v", "tau", "tip"):
        assert np.all(np.isfinite(getattr(tr, name))), name
    after = tr.q[tr.stop + 1 :]
    np.testing.assert_array_equal(after, np.broadcast_to(tr.q[tr.stop], after.shape))
    assert np.abs(tr.v[tr.stop]).max() > 100  # it did blow up before being stopped
    batch = simulate_batch(paper, fam, np.array([[1], [0]]), np.zeros(6), PAPER_GOAL, T=10.0, threads=1)
    np.testing.assert_array_equal(batch.diverged, [True, False])
    assert batch.stop[0] == tr.stop and batch.stop[1] == 1000
    for name in ("q", "v", "tau", "tip"):
        assert np.all(np.isfinite(getattr(batch, name))), name


def test_state_beyond_bound_is_divergence(paper):
    fam = partly_stable_controllers(paper)
    # v3 = 2e6 rad/s exceeds DIVERGENCE_BOUND = 1e6 (the documented bound): stopped at the first step
    tr = simulate(paper, fam, [0], np.r_[0, 0, 0, 0, 0, 2e6], PAPER_GOAL, T=0.1)
    assert tr.diverged and tr.stop == 0 and np.all(np.isfinite(tr.q)) and np.all(np.isfinite(tr.tau))
    tr = simulate(paper, fam, [0], np.r_[0, 0, 0, 0, 0, 9e5], PAPER_GOAL, T=0.1)  # fast, within bound
    assert tr.feasible and tr.stop == 10


# -------------------------------------------------------------------- trajectory content
def test_trajectory_shapes_and_tip(paper):
    fam = partly_stable_controllers(paper)
    x0 = np.r_[0.1, 0.2, -0.3, 0.0, 0.0, 0.0]
    tr = simulate(paper, fam, [0, 2, 0], x0, PAPER_GOAL, T=0.3, dt=0.01)
    N = 30
    assert tr.t.shape == (N + 1,) and tr.active.shape == (N + 1,) and tr.tip.shape == (N + 1, 2)
    for name in ("q", "v", "tau"):
        assert getattr(tr, name).shape == (N + 1, 3)
    np.testing.assert_allclose(tr.t, 0.01 * np.arange(N + 1), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(tr.q[0], x0[:3])
    np.testing.assert_array_equal(tr.v[0], x0[3:])
    np.testing.assert_allclose(tr.tip, planar_kinematics(tr.q, robots.spec("paper-3r")), rtol=0, atol=1e-14)
    assert tr.x.shape == (N + 1, 6)


def test_recorded_tau_is_the_psc_torque_of_the_segment_gene(paper):
    fam = partly_stable_controllers(paper)
    genes = [0, 1, 2, 0]
    x0 = np.r_[0.1, 0.2, -0.3, 0.5, -0.2, 0.3]
    tr = simulate(paper, fam, genes, x0, PAPER_GOAL, T=0.4, dt=0.01)  # 10 steps per gene
    q_goal = PAPER_GOAL[:3]
    for i in range(41):
        k = min(i // 10, 3)  # gene of [t_i, t_i+1); the last sample uses the last gene
        ref = psc_torque(paper, fam, genes[k], tr.q[i], tr.v[i], q_goal)
        np.testing.assert_allclose(tr.tau[i], ref, rtol=1e-12, atol=1e-13, err_msg=f"sample {i}")
        assert tr.active[i] == genes[k]
        if i in (10, 20, 30):  # at a switch the new gene is used, and it makes a difference
            prev = psc_torque(paper, fam, genes[k - 1], tr.q[i], tr.v[i], q_goal)
            assert np.abs(prev - ref).max() > 1e-3


def test_position_limits_not_enforced(paper):
    fam = partly_stable_controllers(paper)
    tr = simulate(paper, fam, [0], np.zeros(6), PAPER_GOAL, T=10.0, dt=0.01)
    assert tr.feasible and tr.stop == 1000
    assert abs(tr.q[-1, 2] - (-21.7)) < 0.1  # the passive joint winds ≈ 3.5 turns
    np.testing.assert_allclose(tr.q[-1, :2], [1.0, 1.0], atol=1e-3)


# ----------------------------------------------------------------------------- bad input
BAD = [
    (dict(genes=[3]), r"gene 3 .*0\.\.2"),
    (dict(genes=[0, -1]), r"gene -1"),
    (dict(genes=[0.5]), r"integer"),
    (dict(genes=[float("nan")]), r"integer"),
    (dict(genes=[]), r"K >= 1"),
    (dict(genes=[[0, 1]]), r"1-D"),
    (dict(genes=["a"]), r"integer"),
    (dict(genes=[True]), r"integer"),
    (dict(T=0.0), r"T = 0\.0"),
    (dict(T=-1.0), r"T = -1\.0"),
    (dict(T=float("inf")), r"T = inf"),
    (dict(dt=0.0), r"dt = 0\.0"),
    (dict(dt=-0.01), r"dt = -0\.01"),
    (dict(T=10.0, dt=0.03), r"not a multiple"),
    (dict(T=0.1, dt=0.01, genes=[0] * 11), r"K = 11"),
    (dict(x0=np.zeros(5)), r"x0 .*\(5,\)"),
    (dict(x0=np.zeros((2, 6))), r"x0"),
    (dict(x_goal=np.zeros(7)), r"x_goal .*\(7,\)"),
    (dict(x0=np.r_[0, np.nan, 0, 0, 0, 0]), r"x0 contains NaN"),
    (dict(x_goal=np.r_[1, 1, np.inf, 0, 0, 0]), r"x_goal contains NaN or inf"),
]


@pytest.mark.parametrize("override, match", BAD)
def test_bad_simulation_input_raises(paper, override, match):
    fam = partly_stable_controllers(paper)
    kw = dict(genes=[0], x0=np.zeros(6), x_goal=PAPER_GOAL, T=1.0, dt=0.01)
    kw.update(override)
    with pytest.raises(SimulationError, match=match):
        simulate(paper, fam, **kw)


def test_bad_batch_input_raises(paper):
    fam = partly_stable_controllers(paper)
    with pytest.raises(SimulationError, match=r"\(B, K\)"):
        simulate_batch(paper, fam, np.zeros(3, dtype=int), np.zeros(6), PAPER_GOAL, T=1.0)
    with pytest.raises(SimulationError, match="x0 has 2 states"):
        simulate_batch(paper, fam, np.zeros((3, 2), dtype=int), np.zeros((2, 6)), PAPER_GOAL, T=1.0)
    with pytest.raises(SimulationError, match="gene 5"):
        simulate_batch(paper, fam, np.array([[0, 5]]), np.zeros(6), PAPER_GOAL, T=1.0)
    other = partly_stable_controllers(robots.load("paper-3r"))
    with pytest.raises(SimulationError, match="another Arm"):
        simulate(paper, other, [0], np.zeros(6), PAPER_GOAL, T=1.0)
