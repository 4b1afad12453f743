"""The shipped ``acrobot-dfki`` is double_pendulum's benchmark acrobot (design C.1, model 1.0):
its M(q), Coriolis and gravity terms equal that project's closed form (joint-axis inertias
I = I_com + m r², angles from hanging down), and the built-in swing-up, planned by switching,
meets their success test at t = 10 s in the toolkit's simulator and in MuJoCo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from underactuated import load_scenario, optimize, robots
from underactuated.control import closed_loop, convention

# design C.1, model 1.0 (the table): SI units, COM inertias
M1, M2 = 0.5234602302310271, 0.6255677234174437
L1 = 0.2
R1, R2 = 0.2, 0.25569305436052964
IC1, IC2 = 0.010948790382272026, 0.009970894693799519
G = 9.81


def closed_form(q, v):
    """(M (2, 2), C(q, v) v (2,), gravity torque (2,)) in double_pendulum's angles."""
    I1, I2 = IC1 + M1 * R1**2, IC2 + M2 * R2**2
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    M = np.array([[I1 + I2 + M2 * L1**2 + 2 * M2 * L1 * R2 * c2, I2 + M2 * L1 * R2 * c2], [I2 + M2 * L1 * R2 * c2, I2]])
    Cv = np.array([-M2 * L1 * R2 * s2 * (2 * v[0] * v[1] + v[1] ** 2), M2 * L1 * R2 * s2 * v[0] ** 2])
    g = np.array(
        [
            M1 * G * R1 * math.sin(q[0]) + M2 * G * (L1 * math.sin(q[0]) + R2 * math.sin(q[0] + q[1])),
            M2 * G * R2 * math.sin(q[0] + q[1]),
        ]
    )
    return M, Cv, g


def test_the_arm_is_double_pendulums_acrobot():
    arm = robots.load("acrobot-dfki")
    assert arm.passive == (0,) and arm.model.effortLimit[1] == 6.0
    dp = convention(arm, "double_pendulum")
    rng = np.random.default_rng(0)
    for _ in range(20):
        x_dp = np.r_[rng.uniform(-np.pi, np.pi, 2), rng.normal(scale=3.0, size=2)]
        x_tk = dp.to_toolkit(x_dp[None])[0]
        q, v = x_tk[:2], x_tk[2:]
        M, Cv, g = closed_form(x_dp[:2], x_dp[2:])
        assert np.abs(arm.mass_matrix(q) - M).max() <= 1e-12
        assert np.abs(arm.bias(q, np.zeros(2)) - g).max() <= 1e-12
        assert np.abs(arm.bias(q, v) - arm.bias(q, np.zeros(2)) - Cv).max() <= 1e-12


def _success(x_dp: np.ndarray) -> bool:
    """double_pendulum's acrobot success test at t = 10 s (q1 taken mod 2π)."""
    q1 = x_dp[0] % (2 * math.pi)
    q2 = (x_dp[1] + math.pi) % (2 * math.pi) - math.pi
    return bool(abs(q1 - math.pi) < 0.35 and abs(q2) < 0.35 and np.all(np.abs(x_dp[2:]) < 1.0))


@pytest.mark.slow
def test_the_switching_swing_up_meets_their_success_test_in_both_simulators():
    sc = load_scenario("acrobot-swingup")
    r = optimize(sc, seed=0, progress=False)
    task = sc.runtime.task
    arm = task.arm
    dp = convention(arm, "double_pendulum")
    ctrl = r.controller(hold=False)
    ours = closed_loop(arm, ctrl, task.x0, sc.T)
    assert np.abs(ours.q - r.trajectory.q).max() <= 1e-12
    assert np.all(np.abs(ours.tau[:, 1]) <= 6.0 + 1e-12) and np.all(ours.tau[:, 0] == 0.0)
    assert _success(dp.from_toolkit(np.r_[ours.q[-1], ours.v[-1]]))
    mujoco = pytest.importorskip("mujoco", reason='the [mujoco] extra: python3 -m pip install ".[mujoco]"')
    from underactuated.plant import mujoco_plant, run_mujoco

    assert mujoco.__version__
    theirs = run_mujoco(mujoco_plant(arm.urdf, arm, sc.dt), ctrl, task.x0, sc.T)
    assert np.abs(theirs.q - ours.q).max() <= 1e-9
    assert _success(dp.from_toolkit(np.r_[theirs.q[-1], theirs.v[-1]]))
