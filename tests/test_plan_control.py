"""Plans as controllers (``underactuated.control``): the switching controller replays the saved
trajectory, the batched form equals the single one, the sampled feedback controller replays as
``oc.replay`` does, and the LQR hold is what its linear algebra says (finite differences of the
arm's own forward dynamics, closed-loop eigenvalues, a push it rejects)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from answers import random_result

from underactuated import robots
from underactuated.control import (
    FeedbackController,
    SwitchingController,
    closed_loop,
    convention,
    hanging_angle,
    linearise,
    lqr_hold,
)
from underactuated.exceptions import SimulationError
from underactuated.oc.solve import replay as oc_replay
from underactuated.results import Result

TINY = {"T": 2.0, "segments": 10}


def _controller(r: Result, **kw) -> SwitchingController:
    sc = r.scenario
    task = sc.runtime.task
    return SwitchingController(task.controllers, r.genes, task.goal, sc.T, sc.dt, sc.schedule(r.reals, 1), **kw)


@pytest.mark.parametrize(
    "name, over",
    [("paper-4.1-obstacle", TINY), ("paper-4.1-obstacle-precise", TINY), ("paper-4.2-tracking", TINY)],
)
def test_the_switching_controller_replays_the_saved_trajectory(name, over):
    r = random_result(name, **over)
    ctrl = _controller(r)
    task = r.scenario.runtime.task
    cl = closed_loop(task.arm, ctrl, task.x0, r.scenario.T)
    tr = r.trajectory
    assert np.abs(cl.q - tr.q).max() <= 1e-12
    assert np.abs(cl.v - tr.v).max() <= 1e-12
    assert np.abs(cl.tau - tr.tau).max() <= 1e-12
    # the saved torques are the law at the saved states, sample by sample
    X = np.concatenate([tr.q, tr.v], axis=1)
    assert np.abs(ctrl.batch(tr.t, X) - tr.tau).max() <= 1e-12


def test_the_batched_form_equals_the_single_form():
    r = random_result("paper-4.1-obstacle-precise", seed=3, **TINY)
    ctrl = _controller(r)
    rng = np.random.default_rng(1)
    X = rng.normal(scale=0.5, size=(40, 6))
    t = rng.uniform(0, r.scenario.T, 40)
    single = np.array([ctrl(ti, xi) for ti, xi in zip(t, X)])
    assert np.array_equal(ctrl.batch(t, X), single)
    assert np.array_equal(np.array([ctrl.get_control_output(xi, ti) for ti, xi in zip(t, X)]), single)
    assert np.all(single[:, list(r.scenario.runtime.task.arm.passive)] == 0.0)


def test_the_segment_follows_the_schedule():
    r = random_result("paper-4.1-obstacle", **TINY)
    ctrl = _controller(r)
    sc = r.scenario
    K, N = sc.segments, sc.n_steps
    for k in (0, 1, N // K - 1, N // K, N - 1, N):
        assert ctrl.segment(k * sc.dt) == min(k * K // N, K - 1)
    assert ctrl.segment(sc.T + 5.0) == K - 1


def test_the_feedback_controller_replays_as_oc_replay():
    arm = robots.load("acrobot")
    rng = np.random.default_rng(2)
    N, dt = 200, 0.01
    xs = np.cumsum(rng.normal(scale=0.01, size=(N + 1, 4)), axis=0)
    u = rng.normal(scale=0.5, size=(N, 1))
    K = rng.normal(scale=0.5, size=(N, 1, 4))
    x0 = xs[0] + 0.01
    q, v, tau = oc_replay(arm, x0, u, K, xs, dt)
    ctrl = FeedbackController(u, K, xs, arm.active, dt)
    cl = closed_loop(arm, ctrl, x0, N * dt)
    assert np.abs(cl.q - q).max() <= 1e-12
    assert np.abs(cl.v - v).max() <= 1e-12
    assert np.abs(cl.tau - tau).max() <= 1e-12


def test_the_linearisation_is_the_forward_dynamics_derivative():
    spec = robots.SPECS["acrobot"]
    import dataclasses

    from underactuated import Arm

    arm = Arm.from_spec(dataclasses.replace(spec, damping=(0.05, 0.1)))
    goal = np.array([math.pi / 2, 0.0, 0.0, 0.0])  # upright (q = 0 is horizontal)
    A, B, u = linearise(arm, goal)
    n, eps = 2, 1e-6

    def f(x, tau_a):
        tau = np.zeros(n)
        tau[list(arm.active)] = tau_a
        return np.concatenate([x[n:], arm.forward_dynamics(x[:n], x[n:], tau)])

    ua = u[list(arm.active)]
    A_fd = np.column_stack([(f(goal + eps * e, ua) - f(goal - eps * e, ua)) / (2 * eps) for e in np.eye(2 * n)])
    B_fd = np.column_stack([(f(goal, ua + eps * e) - f(goal, ua - eps * e)) / (2 * eps) for e in np.eye(1)])
    assert np.abs(A - A_fd).max() <= 1e-6 * max(1.0, np.abs(A).max())
    assert np.abs(B - B_fd).max() <= 1e-6 * max(1.0, np.abs(B).max())
    assert np.abs(f(goal, ua)).max() <= 1e-9  # u* holds the goal


def test_the_hold_is_stable_and_rejects_a_push():
    arm = robots.load("acrobot")
    goal = np.array([math.pi / 2, 0.0, 0.0, 0.0])
    dt = 0.01
    hold = lqr_hold(arm, goal, dt)
    assert hold.uncontrollable == 0
    assert np.abs(hold.eigenvalues).max() < 1.0
    assert np.abs(np.linalg.eigvals(hold.A - hold.B @ hold.K)).max() < 1.0
    # a plan of one step that ends at once in the hold, pushed by 0.02 rad on the passive joint
    ctrl = FeedbackController(np.zeros((1, 1)), np.zeros((1, 1, 4)), np.tile(goal, (2, 1)), arm.active, dt, hold=hold)
    pushed = goal + np.array([0.02, -0.02, 0.05, 0.0])
    cl = closed_loop(arm, ctrl, pushed, 8.0)
    err = np.abs(cl.x[-1] - goal).max()
    assert err <= 1e-4, err
    assert np.abs(cl.tau[:, 1]).max() <= arm.model.effortLimit[1]  # within the URDF's 10 N m
    # without the hold the upright acrobot falls
    free = FeedbackController(np.zeros((1, 1)), np.zeros((1, 1, 4)), np.tile(goal, (2, 1)), arm.active, dt)
    assert np.abs(closed_loop(arm, free, pushed, 3.0).q[-1] - goal[:2]).max() > 0.5


def test_an_arm_without_gravity_load_is_held_on_its_controllable_part():
    arm = robots.load("paper-3r")
    hold = lqr_hold(arm, [1.0, 1.0, 1.0], 0.01)
    assert hold.uncontrollable == 2  # the passive joint's angle and rate: no linear feedback moves them
    assert np.sum(np.isclose(np.abs(hold.eigenvalues), 1.0)) == 2
    with pytest.raises(SimulationError, match="region"):
        lqr_hold(arm, [1.0, 1.0, 1.0], 0.01, region=1.0)


def test_a_goal_that_is_no_equilibrium_has_no_hold():
    arm = robots.load("acrobot")
    with pytest.raises(SimulationError, match="not an equilibrium"):
        lqr_hold(arm, [0.3, 0.0, 0.0, 0.0], 0.01)


def test_the_double_pendulum_convention_measures_from_hanging_down():
    arm = robots.load("acrobot")
    assert hanging_angle(arm) == pytest.approx(-math.pi / 2, abs=1e-12)
    conv = convention(arm, "double_pendulum")
    x_tk = conv.to_toolkit(np.zeros((1, 4)))[0]
    assert np.abs(arm.bias(x_tk[:2], x_tk[2:])).max() <= 1e-12  # hanging at rest: no gravity torque
    pts = arm.frame_positions(x_tk[:2])
    assert (pts[-1] - pts[0]) @ arm.gravity > 0  # the tip is below the base
    with pytest.raises(SimulationError, match="planar arm with gravity"):
        convention(robots.load("paper-3r"), "double_pendulum")
    with pytest.raises(SimulationError, match="allowed"):
        convention(arm, "dp")


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda c: c(0.0, np.zeros(5)), "one state"),
        (lambda c: c.batch(0.0, np.zeros((2, 5))), r"\(B, 6\)"),
        (lambda c: c(-1.0, np.zeros(6)), "finite and >= 0"),
        (lambda c: c(float("nan"), np.zeros(6)), "finite and >= 0"),
        (lambda c: c(0.0, np.full(6, np.inf)), "NaN or inf"),
    ],
)
def test_bad_controller_calls_are_clear_errors(call, match):
    ctrl = _controller(random_result("paper-4.1-obstacle", **TINY))
    with pytest.raises(SimulationError, match=match):
        call(ctrl)


def test_cli_replay_prints_the_toolkits_figures_and_refuses_bad_settings(tmp_path, capsys):
    from underactuated.cli import main

    r = random_result("paper-4.1-obstacle", **TINY)
    run = r.save(tmp_path / "run", figures=False)
    assert main(["replay", str(run), "--hold", "1", "--json", str(tmp_path / "replay.json")]) == 0
    out = capsys.readouterr().out
    assert "final error at T (rad)" in out and "toolkit" in out
    import json

    doc = json.loads((tmp_path / "replay.json").read_text())
    assert doc["toolkit"]["final_error"] == pytest.approx(r.metrics["final_error"], abs=1e-12)
    assert main(["replay", str(run), "--hold", "-1"]) == 2
    assert "hold = -1.0 s" in capsys.readouterr().err
    assert main(["replay", str(run), "--dt", "0.003"]) == 2
    assert "must divide the scenario's dt" in capsys.readouterr().err
    assert main(["replay", str(run), "--json", str(run / "result.json")]) == 2  # never over a run's own file
    assert "result.json" in capsys.readouterr().err
