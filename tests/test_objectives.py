"""Objectives against independent facts: analytic 2-D distances, hand-computed deviations,
the paper's penalties written out, and the constraint ordering."""

from __future__ import annotations

import numpy as np
import pytest

from underactuated import robots
from underactuated.exceptions import ScenarioError
from underactuated.robot.collision import Obstacle, Scene, path_deviation
from underactuated.sim.objectives import INFEASIBLE, ObjectiveSettings, RawScores, evaluate, state_cost


def _segment_point_distance(p, a, b):
    ab = b - a
    t = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t * ab))


def _planar_joints(q, lengths):
    """Joint origins and tip of a planar chain (closed form), (n+1, 2)."""
    angles = np.cumsum(q)
    steps = np.stack([np.cos(angles), np.sin(angles)], axis=1) * np.asarray(lengths)[:, None]
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


@pytest.fixture(scope="module")
def arm():
    return robots.load("paper-3r")


def test_coal_capsule_circle_distance_matches_analytic(arm):
    centre, R = np.array([0.5, 0.5]), 0.06
    scene = Scene.build(arm, [Obstacle("circle", tuple(centre), radius=R)])
    r_link = arm.spec.radius[0] if arm.spec else 0.01
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (300, 3))
    # states that put a link through the circle, to test the inside (negative) branch too
    q[:50] = np.linspace(0.3, 0.6, 50)[:, None] * np.ones(3)
    d = scene.distances(q)[:, :, 0]
    inside = 0
    for k, qk in enumerate(q):
        pts = _planar_joints(qk, [0.3, 0.3, 0.3])
        for link in range(3):
            expected = _segment_point_distance(centre, pts[link], pts[link + 1]) - R - 0.01
            inside += expected < 0
            assert d[k, link] == pytest.approx(expected, abs=1e-9)
    assert inside > 5  # the inside branch was exercised
    assert r_link == 0.01


def test_straight_joint_motion_passes_through_the_obstacle(arm):
    scene = Scene.build(arm, [Obstacle("circle", (0.5, 0.5), radius=0.06)])
    s = np.linspace(0.0, 1.0, 1001)[:, None] * np.ones(3)
    clearance = scene.clearance(s)
    # a link's centre line passes (almost) through the centre: depth = circle + link radius
    assert clearance.min() == pytest.approx(-(0.06 + 0.01), abs=2e-3)


def test_box_and_capsule_obstacles_positive_distance(arm):
    q = np.zeros((1, 3))  # arm along +x from 0 to 0.9
    box = Obstacle("box", (0.45, 0.3), size=(0.2, 0.1))
    cap = Obstacle("capsule", (0.45, -0.3), radius=0.02, length=0.4, angle=0.0)
    scene = Scene.build(arm, [box, cap])
    d = scene.distances(q)[0]
    # box bottom edge at y = 0.25; link capsule surface at y = 0.01
    assert d[:, 0].min() == pytest.approx(0.25 - 0.01, abs=1e-9)
    # capsule obstacle axis at y = -0.3, radius 0.02
    assert d[:, 1].min() == pytest.approx(0.3 - 0.02 - 0.01, abs=1e-9)


def test_path_deviation_hand_computed():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    pts = np.array([[0.5, 0.2], [1.3, 0.5], [-0.3, -0.4], [2.0, 2.0], [1.0, 0.0]])
    expected = [0.2, 0.3, 0.5, np.hypot(1.0, 1.0), 0.0]
    np.testing.assert_allclose(path_deviation(pts, path), expected, atol=1e-15)
    batch = np.stack([pts, pts[::-1]])
    assert path_deviation(batch, path).shape == (2, 5)


def test_state_cost_is_eq9():
    rng = np.random.default_rng(0)
    q, v = rng.normal(size=(2, 11, 3)), rng.normal(size=(2, 11, 3))
    goal = np.r_[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    W = np.array([1e4, 1e4, 1e4, 100.0, 100.0, 100.0])
    E, terminal = state_cost(q, v, goal, W)
    for b in range(2):
        manual = sum(
            (np.r_[q[b, i], v[b, i]] - goal) @ np.diag(W) @ (np.r_[q[b, i], v[b, i]] - goal) for i in range(1, 11)
        )
        assert E[b] == pytest.approx(manual, rel=1e-13)
        e = np.r_[q[b, -1], v[b, -1]] - goal
        assert terminal[b] == pytest.approx(e @ (W * e), rel=1e-13)


def _raw(E, clearance, deviation=None, failed=None, final_error=None):
    B = len(clearance)
    failed = np.zeros(B, bool) if failed is None else np.asarray(failed)
    return RawScores(
        E=np.asarray(E, float) * np.ones(B),
        terminal=np.zeros(B),
        clearance=np.asarray(clearance, float),
        deviation=np.zeros(B) if deviation is None else np.asarray(deviation, float),
        final_error=np.zeros(B) if final_error is None else np.asarray(final_error, float),
        final_q=np.zeros((B, 3)),
        final_v=np.zeros((B, 3)),
        diverged=failed,
        singular=np.zeros(B, bool),
        stop=np.full(B, 1000),
        singular_events=np.zeros(B, int),
        saturated_events=np.zeros(B, int),
    )


def _settings(constraint, has_path=False, **kw):
    return ObjectiveSettings(
        constraint=constraint,
        has_obstacles=True,
        has_path=has_path,
        penalty=4000.0,
        path_penalty=800.0,
        path_tolerance=0.019,
        clearance_margin=0.0,
        **kw,
    )


def _combine(constraint, clearance, deviation=None, failed=None):
    return evaluate(_raw(1e6, clearance, deviation, failed), _settings(constraint, deviation is not None))


def test_paper_penalty_with_corrected_sign():
    ev = _combine("penalty", [0.01, 0.0, -0.05])
    # eq. (12) corrected: E + λ|d| for d <= 0 (penetration is penalised, not rewarded)
    np.testing.assert_allclose(ev.objective, [1e6, 1e6, 1e6 + 4000 * 0.05])
    ev = _combine("penalty", [1.0, 1.0], deviation=[0.01, 0.05])
    np.testing.assert_allclose(ev.objective, [1e6, 1e6 + 800 * 0.05])


def test_paper_penalty_cannot_keep_the_arm_clear_but_feasibility_first_does():
    # an intersecting sequence with a lower E beats a clear one under the paper's penalty ...
    raw = _raw([1.0e6, 1.2e6], [-0.05, 0.02])
    paper = evaluate(raw, _settings("penalty"))
    assert paper.fitness[0] < paper.fitness[1]
    # ... while feasibility first ranks every clear sequence ahead
    feas = evaluate(raw, _settings("feasibility"))
    assert feas.fitness[1] < feas.fitness[0]
    assert feas.feasible.tolist() == [False, True]
    assert feas.fitness[0] >= INFEASIBLE


def test_constraint_columns_and_final_tolerance():
    s = _settings("feasibility", has_path=True, final_tolerance=0.042)
    assert s.columns == ("failed", "clearance", "deviation", "final_error") and s.n_constraints == 4
    assert _settings("penalty", has_path=True).columns == ("failed",)
    ev = evaluate(_raw(1e6, [0.1, 0.1], [0.0, 0.0], final_error=[0.01, 0.05]), s)
    assert ev.feasible.tolist() == [True, False]
    np.testing.assert_allclose(ev.G[:, 3], [0.01 - 0.042, 0.05 - 0.042])
    assert ev.fitness[1] == pytest.approx(INFEASIBLE * (1 + 0.05 - 0.042))
    with pytest.raises(ScenarioError, match="constraint = 'soft'"):
        ObjectiveSettings(constraint="soft")


def test_failed_rollouts_are_infeasible_and_finite():
    ev = _combine("penalty", [0.1, 0.1], failed=[True, False])
    assert ev.feasible.tolist() == [False, True]
    assert np.all(np.isfinite(ev.fitness)) and ev.fitness[0] > ev.fitness[1]


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(shape="circle", center=(0.5, 0.5), radius=0.0),
        dict(shape="circle", center=(0.5, 0.5), radius=-1.0),
        dict(shape="box", center=(0.5, 0.5), size=(0.1, -0.2)),
        dict(shape="capsule", center=(0.5, 0.5), radius=0.1, length=0.0),
        dict(shape="triangle", center=(0.5, 0.5), radius=0.1),
        dict(shape="circle", center=(0.5,), radius=0.1),
        dict(shape="circle", center=(np.nan, 0.0), radius=0.1),
    ],
)
def test_bad_obstacles(kwargs):
    with pytest.raises(ScenarioError) as info:
        Obstacle(**kwargs)
    assert any(str(v) in str(info.value) for v in kwargs.values() if not isinstance(v, tuple)) or "center" in str(
        info.value
    )
