"""Rollout speed and physics figures for the paper arm, measured side by side in one run.

    python benchmarks/rollouts.py [--seed 0] [--single 5] [--batch 100]

Prints:
- rollouts/s (and RK4 steps/s) of ``simulate`` (one Pinocchio call per state) on a small sample
  and of ``simulate_batch`` (``ModelPool``) on the whole population, and their ratio;
- the relative kinetic-energy and angular-momentum drift of the free arm (τ = 0, horizontal, no
  friction) integrated by RK4 at dt = 0.01 s over 10 s through ``arm.forward_dynamics``;
- the PD-error-dynamics residual: max |e(t) − e_analytic(t)| of the regulated joints, each PSC
  of the paper arm alone;
- the largest batched-vs-single difference on the sampled sequences.

Random sequences: K = 50 genes drawn uniformly from the 3 PSCs, T = 10 s, dt = 0.01 s, from
q = 0 at rest toward [1, 1, 1] (scenario 4.1). Many random sequences diverge and stop early,
so steps/s (simulated RK4 steps per second) is the fair speed figure; rollouts/s is also shown.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from underactuated import partly_stable_controllers, robots, simulate, simulate_batch

T, DT, K = 10.0, 0.01, 50
X0 = np.zeros(6)
GOAL = np.r_[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]


def energy_momentum(q, v, spec):
    """Kinetic energy and angular momentum about the base, from planar kinematics."""
    th, w = np.cumsum(q), np.cumsum(v)
    joint, joint_vel = np.zeros(2), np.zeros(2)
    kin = mom = 0.0
    for i in range(spec.n):
        e = np.array([np.cos(th[i]), np.sin(th[i])])
        e_perp = np.array([-np.sin(th[i]), np.cos(th[i])])
        m, r, izz = spec.masses[i], spec.coms[i], spec.inertias[i][5]
        c, cd = joint + r * e, joint_vel + r * w[i] * e_perp
        kin += 0.5 * m * cd @ cd + 0.5 * izz * w[i] ** 2
        mom += m * (c[0] * cd[1] - c[1] * cd[0]) + izz * w[i]
        joint, joint_vel = joint + spec.lengths[i] * e, joint_vel + spec.lengths[i] * w[i] * e_perp
    return kin, mom


def free_drift(arm, spec, dt=DT, horizon=T):
    q, v = np.array([0.3, -0.5, 1.0]), np.array([1.0, -1.5, 2.0])
    zero = np.zeros(arm.n)
    f = lambda q, v: arm.forward_dynamics(q, v, zero)  # noqa: E731
    ref = np.array(energy_momentum(q, v, spec))
    worst = np.zeros(2)
    for _ in range(int(round(horizon / dt))):
        a1 = f(q, v)
        v2 = v + 0.5 * dt * a1
        a2 = f(q + 0.5 * dt * v, v2)
        v3 = v + 0.5 * dt * a2
        a3 = f(q + 0.5 * dt * v2, v3)
        v4 = v + dt * a3
        a4 = f(q + dt * v3, v4)
        q, v = q + dt / 6 * (v + 2 * v2 + 2 * v3 + v4), v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        worst = np.maximum(worst, np.abs(np.array(energy_momentum(q, v, spec)) / ref - 1))
    return worst


def pd_error(t, e0, de0, kp, kv):
    disc = kv * kv - 4.0 * kp
    if disc < 0:
        s, w = -kv / 2.0, np.sqrt(-disc) / 2.0
        return np.exp(s * t) * (e0 * np.cos(w * t) + (de0 - s * e0) / w * np.sin(w * t))
    if disc > 0:
        r = np.sqrt(disc)
        s1, s2 = (-kv + r) / 2.0, (-kv - r) / 2.0
        c1 = (de0 - s2 * e0) / (s1 - s2)
        return c1 * np.exp(s1 * t) + (e0 - c1) * np.exp(s2 * t)
    s = -kv / 2.0
    return (e0 + (de0 - s * e0) * t) * np.exp(s * t)


def pd_residual(arm):
    fam = partly_stable_controllers(arm)
    x0, q_goal = np.array([0.3, -0.2, 0.1, 0.2, 0.1, -0.1]), np.array([0.5, 0.4, 0.1])
    worst = 0.0
    for c in fam:
        tr = simulate(arm, fam, [c.index], x0, np.r_[q_goal, np.zeros(3)], T=3.0, dt=DT)
        assert tr.feasible
        for j in c.regulated:
            e = pd_error(tr.t, q_goal[j] - x0[j], -x0[3 + j], fam.kp[j], fam.kv[j])
            worst = max(worst, float(np.abs(q_goal[j] - tr.q[:, j] - e).max()))
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--single", type=int, default=5, help="sequences run through simulate")
    ap.add_argument("--batch", type=int, default=100, help="population size for simulate_batch")
    args = ap.parse_args()

    arm = robots.load("paper-3r")
    spec = robots.spec("paper-3r")
    fam = partly_stable_controllers(arm)  # paper gains, default singular policy ("infeasible")
    genes = np.random.default_rng(args.seed).integers(0, len(fam), (args.batch, K))
    N = int(round(T / DT))
    print(f"paper arm, {args.batch} random gene sequences, K = {K}, T = {T} s, dt = {DT} s, seed {args.seed}")
    print(
        f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}, "
        f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', '(unset)')}"
    )

    simulate_batch(arm, fam, genes[:2, :5], X0, GOAL, T=0.1, dt=DT)  # warm-up (imports, pools)
    t0 = time.perf_counter()
    singles = [simulate(arm, fam, g, X0, GOAL, T=T, dt=DT) for g in genes[: args.single]]
    t_single = time.perf_counter() - t0
    steps_single = sum(tr.stop for tr in singles)

    timings = {}
    for threads in (None, 1):
        t0 = time.perf_counter()
        batch = simulate_batch(arm, fam, genes, X0, GOAL, T=T, dt=DT, threads=threads)
        timings[threads] = time.perf_counter() - t0
    steps_batch = int(batch.stop.sum())

    rs, rb = args.single / t_single, args.batch / timings[None]
    ss, sb = steps_single / t_single, steps_batch / timings[None]
    print("\n== speed (same process, same sequences) ==")
    print(
        f"simulate        : {args.single:4d} rollouts in {t_single:7.3f} s -> {rs:8.2f} rollouts/s, "
        f"{ss:10.0f} steps/s (mean {steps_single / args.single:.0f} of {N} steps)"
    )
    print(
        f"simulate_batch  : {args.batch:4d} rollouts in {timings[None]:7.3f} s -> {rb:8.2f} rollouts/s, "
        f"{sb:10.0f} steps/s (mean {steps_batch / args.batch:.0f} of {N} steps; default threads)"
    )
    print(f"simulate_batch  : threads=1 took {timings[1]:.3f} s -> {args.batch / timings[1]:.2f} rollouts/s")
    print(f"ratio batch/single: {rb / rs:.1f}x rollouts/s, {sb / ss:.1f}x steps/s")
    print(
        f"feasible in the population: {int((~batch.diverged & ~batch.singular).sum())}/{args.batch} "
        f"(diverged {int(batch.diverged.sum())}, singular {int(batch.singular.sum())})"
    )

    print("\n== batched vs single (sampled sequences) ==")
    worst_all, worst_ok = 0.0, 0.0
    for b, tr in enumerate(singles):
        same_stop = tr.stop == batch.stop[b] and tr.diverged == batch.diverged[b]
        d = max(np.abs(tr.q - batch.q[b]).max(), np.abs(tr.v - batch.v[b]).max())
        worst_all = max(worst_all, d)
        if tr.feasible:
            worst_ok = max(worst_ok, d)
        status = "diverged" if tr.diverged else "singular" if tr.singular else "ok"
        print(
            f"  seq {b}: stop {tr.stop:4d}/{batch.stop[b]:4d} {status:8s}"
            f" same flags/stop: {same_stop}  max|dq|,|dv| = {d:.2e}"
        )
    print(f"max difference: {worst_ok:.2e} on full-length rollouts, {worst_all:.2e} including stopped ones")

    print("\n== physics ==")
    drift = free_drift(arm, spec)
    print(
        f"free arm, RK4 dt = {DT}, 10 s: max relative drift of kinetic energy {drift[0]:.2e}, "
        f"of angular momentum about the base {drift[1]:.2e}"
    )
    print(f"PD error dynamics residual (each PSC alone, 3 s): {pd_residual(arm):.2e} rad")


if __name__ == "__main__":
    main()
