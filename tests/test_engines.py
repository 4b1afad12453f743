"""Conformance suite: the same tests run against every engine.

Each engine is compared with an independent Pinocchio path: the pooled reference
(``"pinocchio"``, ModelPool batches) is checked against the serial one (per-state CRBA, RNEA,
ABA), and every other engine against the pooled reference. Cases: the three built-in scenarios,
the shipped arms (two passive joints, five links, vertical planes), a random vertical arm with
friction, damping, box and capsule obstacles and a polyline path, the collocated singular
policy (rows that meet singular steps and go on) and torque limits, and the paper's full
10-s horizon for trajectories. A new engine joins by adding one entry to ``ENGINES``.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from arms import spatial_urdf

from underactuated import (
    Arm,
    ArmSpec,
    Obstacle,
    PinocchioEngine,
    Task,
    load_scenario,
    partly_stable_controllers,
    robots,
)
from underactuated.exceptions import SimulationError
from underactuated.kernel import CompiledEngine
from underactuated.robot.collision import Scene
from underactuated.sim.objectives import RawScores
from underactuated.sim.task import Schedule

#: name -> factory(task). The reference of "pinocchio" is "pinocchio-serial"; of the others, "pinocchio".
ENGINES = {
    "pinocchio": lambda task: PinocchioEngine(task),
    "pinocchio-serial": lambda task: PinocchioEngine(task, pooled=False),
    "compiled": lambda task: CompiledEngine(task),
}
#: The engines a reference comparison runs for: "pinocchio-serial" is the reference of "pinocchio",
#: and comparing it back against "pinocchio" would check the same pair twice.
COMPARED = [name for name in ENGINES if name != "pinocchio-serial"]
CASES = (
    "paper-4.1-free",
    "paper-4.1-obstacle",
    "paper-4.2-tracking",
    "4r-2passive",
    "5r",
    "acrobot",
    "pendubot",
    "random-vertical",
    "collocated-policy",
    "torque-limit",
    "ur5",
    "random-spatial",
    "random-spatial-3",
)
T = 2.0
K = 10
ROWS = 8


def _scenario_task(name: str, **overrides) -> Task:
    return load_scenario(name, T=T, segments=K, **overrides).task


def _arm_task(arm: Arm, obstacles=(), path=None, policy: str = "infeasible", x0=None, torque_limit=None) -> Task:
    n = arm.n
    family = partly_stable_controllers(arm, singular_policy=policy, torque_limit=torque_limit)
    x0 = np.zeros(2 * n) if x0 is None else np.asarray(x0, dtype=float)
    goal = np.concatenate([np.full(n, 0.5), np.zeros(n)])
    scene = Scene.build(arm, list(obstacles)) if obstacles else None
    return Task(arm, family, x0, goal, np.ones(2 * n), T, 0.01, scene, path)


def _random_vertical() -> Task:
    rng = np.random.default_rng(5)
    n = 4
    lengths = rng.uniform(0.2, 0.4, n)
    spec = ArmSpec(
        lengths=lengths.tolist(),
        masses=rng.uniform(0.2, 0.5, n).tolist(),
        coms=(lengths * rng.uniform(0.3, 0.7, n)).tolist(),
        passive=[1, 3],
        damping=rng.uniform(0.0, 0.02, n).tolist(),
        friction=rng.uniform(0.0, 0.01, n).tolist(),
        plane="vertical",
        name="random4",
    )
    arm = Arm.from_spec(spec)
    obstacles = [
        Obstacle("box", (0.45, 0.35), size=(0.1, 0.2), angle=0.3),
        Obstacle("capsule", (-0.2, 0.6), radius=0.05, length=0.3, angle=-0.5),
    ]
    path = np.array([[1.2, 0.0], [0.8, 0.6], [0.3, 0.9]])
    return _arm_task(arm, obstacles, path)


def _random_spatial() -> Task:
    """A spatial 5-link chain with random axes, gravity, friction, sphere, box and capsule
    obstacles and a 3-D path."""
    arm = Arm.from_urdf(spatial_urdf(np.random.default_rng(11), 5))
    rng = np.random.default_rng(12)
    reach = arm.frame_positions(rng.uniform(-1.0, 1.0, (3, arm.n)))[:, 3]  # points the arm can meet
    obstacles = [
        Obstacle("sphere", tuple(reach[0]), radius=0.08),
        Obstacle("box", tuple(reach[1]), size=(0.1, 0.2, 0.15), angle=0.3),
        Obstacle("capsule", tuple(reach[2]), radius=0.05, length=0.3, angle=-0.5),
    ]
    path = arm.frame_positions(np.zeros((3, arm.n)) + np.linspace(0, 0.5, 3)[:, None])[:, -1]
    return _arm_task(arm, obstacles, path, policy="collocated", x0=np.r_[np.full(arm.n, 0.2), np.zeros(arm.n)])


@cache
def task(case: str) -> Task:
    if case == "paper-full-horizon":  # the paper's 10 s and K = 50
        return load_scenario("paper-4.1-obstacle").task
    if case.startswith("paper-"):
        return _scenario_task(case)
    if case == "collocated-policy":
        return load_scenario("paper-4.1-obstacle", T=4.0, segments=K, singular_policy="collocated").task
    if case == "torque-limit":
        return _scenario_task("paper-4.1-obstacle", torque_limit=(0.05, 0.05, 0.0))
    if case == "random-vertical":
        return _random_vertical()
    if case == "ur5":  # example-robot-data's meshes, no obstacles; rows fall back and go on
        ur5 = Arm.from_example_robot_data("ur5", passive=["elbow_joint"])
        return _arm_task(ur5, policy="collocated", x0=np.r_[0.1, -1.0, 1.2, 0.3, 0.5, 0.2, np.zeros(6)])
    if case == "random-spatial":
        return _random_spatial()
    if case == "random-spatial-3":  # n = 3 (the unrolled torque/LDL pieces), singular stops, torque limits
        arm = Arm.from_urdf(spatial_urdf(np.random.default_rng(13), 3))
        limit = tuple(0.0 if i in arm.passive else 2.0 for i in range(3))
        return _arm_task(
            arm,
            [Obstacle("sphere", tuple(arm.frame_positions(np.full((1, 3), 0.4))[0, 2]), radius=0.05)],
            torque_limit=limit,
            x0=np.r_[np.full(3, 0.1), np.zeros(3)],
        )
    return _arm_task(robots.load(case))


@cache
def engine(name: str, case: str):
    return ENGINES[name](task(case))


def reference_of(name: str, case: str):
    return engine("pinocchio-serial" if name == "pinocchio" else "pinocchio", case)


@cache
def genes(case: str) -> np.ndarray:
    t = task(case)
    k = 50 if case == "paper-full-horizon" else K
    rng = np.random.default_rng(len(case))
    if case == "collocated-policy":  # rows that meet singular steps, fall back and go on to T
        g = rng.integers(0, len(t.controllers), (400, k))
        raw = engine("pinocchio", case).score(g)
        g = np.concatenate([np.zeros((1, k), dtype=int), g[(raw.singular_events > 0) & (raw.stop == t.N)][: ROWS - 1]])
    else:
        g = rng.integers(0, len(t.controllers), (ROWS, k))
        g[0] = 0  # the collocated PSC alone: always defined
    return g


def test_the_cases_exercise_what_they_are_for():
    fall_back = engine("pinocchio", "collocated-policy").score(genes("collocated-policy"))
    assert len(fall_back) == ROWS and fall_back.singular_events[1:].min() > 0 and not fall_back.singular.any()
    assert engine("pinocchio", "torque-limit").score(genes("torque-limit")).saturated_events.min() > 0
    assert engine("pinocchio", "4r-2passive").score(genes("4r-2passive")).singular.any()
    random_arm = engine("pinocchio", "random-vertical").score(genes("random-vertical"))
    assert np.isfinite(random_arm.clearance).all() and (random_arm.deviation > 0).all()
    spatial = engine("pinocchio", "random-spatial").score(genes("random-spatial"))
    assert not task("random-spatial").arm.planar and task("random-spatial").path_points.shape[1] == 3
    assert (spatial.clearance < 0.05).any() and (spatial.deviation > 0).all() and (spatial.stop == T / 0.01).sum() >= 2
    assert (engine("pinocchio", "ur5").score(genes("ur5")).stop == T / 0.01).sum() >= 2
    three = engine("pinocchio", "random-spatial-3").score(genes("random-spatial-3"))
    assert three.saturated_events.max() > 0 and three.singular.any() and np.isfinite(three.clearance).all()


FLAGS = ("diverged", "singular", "stop", "singular_events", "saturated_events")


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("name", COMPARED)
def test_raw_scores_match_the_reference(name, case):
    raw, ref = engine(name, case).score(genes(case)), reference_of(name, case).score(genes(case))
    assert isinstance(raw, RawScores) and len(raw) == ROWS
    for key in FLAGS:
        np.testing.assert_array_equal(getattr(raw, key), getattr(ref, key), err_msg=key)
    ok = ~ref.failed  # after a blow-up the engines' rounding is amplified: only flags compare
    assert ok[0]
    t = task(case)
    boxes = t.has_obstacles and any(o.shape == "box" for o in t.scene.obstacles)
    np.testing.assert_allclose(raw.E[ok], ref.E[ok], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(raw.terminal[ok], ref.terminal[ok], rtol=1e-9, atol=1e-12)
    if t.has_obstacles:
        np.testing.assert_allclose(raw.clearance[ok], ref.clearance[ok], rtol=0, atol=1e-6 if boxes else 1e-9)
    else:
        assert np.all(np.isinf(raw.clearance)) and np.all(np.isinf(ref.clearance))
    np.testing.assert_allclose(raw.deviation[ok], ref.deviation[ok], rtol=0, atol=1e-9)
    if t.path_points is None:
        assert np.all(raw.deviation == 0)
    for key in ("final_error", "final_q", "final_v"):
        np.testing.assert_allclose(getattr(raw, key)[ok], getattr(ref, key)[ok], rtol=0, atol=1e-9, err_msg=key)


@pytest.mark.parametrize(
    "case",
    [
        "paper-4.1-obstacle",
        "paper-4.2-tracking",
        "4r-2passive",
        "random-vertical",
        "collocated-policy",
        "paper-full-horizon",
        "ur5",
        "random-spatial",
        "random-spatial-3",
    ],
)
@pytest.mark.parametrize("name", COMPARED)
def test_trajectory_matches_the_reference(name, case):
    g = genes(case)
    raw = reference_of(name, case).score(g)
    picked = [g[raw.stop == task(case).N][-1]]  # one that runs to T (row 0, the collocated one, does)
    picked += list(g[raw.singular][:1])  # and one stopped by a singular step, if any
    for seq in picked:
        ours, ref = engine(name, case).trajectory(seq), reference_of(name, case).trajectory(seq)
        for key in ("q", "v", "tau", "tip"):  # to 1e-9 of the signal's size (torques reach 1e3 N m)
            b = getattr(ref, key)
            np.testing.assert_allclose(
                getattr(ours, key), b, rtol=0, atol=1e-9 * max(1.0, np.abs(b).max()), err_msg=key
            )
        np.testing.assert_array_equal(ours.active, ref.active)
        np.testing.assert_array_equal(ours.genes, seq)
        assert (ours.stop, ours.diverged, ours.singular, ours.singular_events, ours.saturated_events) == (
            ref.stop,
            ref.diverged,
            ref.singular,
            ref.singular_events,
            ref.saturated_events,
        )
        assert ours.t.shape == (task(case).N + 1,)


@pytest.mark.parametrize("name", ENGINES)
def test_a_row_scores_the_same_alone_and_in_a_population(name):
    case = "paper-4.1-obstacle"
    e, g = engine(name, case), genes(case)
    whole = e.score(g)
    for b in (0, 3, ROWS - 1):
        alone = e.score(g[b : b + 1])
        for key in ("E", "clearance", "final_q", "stop", "diverged"):
            np.testing.assert_array_equal(getattr(alone, key)[0], getattr(whole, key)[b], err_msg=key)


@pytest.mark.parametrize("name", ENGINES)
def test_the_contract(name):
    case = "paper-4.1-obstacle"
    e = engine(name, case)
    assert e.name == name and e.task is task(case)
    assert isinstance(e.warmup(), float)
    empty = e.score(np.zeros((0, K), dtype=int))
    assert len(empty) == 0 and empty.final_q.shape == (0, 3)
    with pytest.raises(SimulationError, match="allowed 0..2"):
        e.score(np.full((2, K), 7))
    with pytest.raises(SimulationError, match="genes must be"):
        e.score(np.zeros((2, 2, 2), dtype=int))
    with pytest.raises(SimulationError, match="integer PSC indices"):
        e.score(np.full((1, K), 0.5))
    with pytest.raises(SimulationError, match="one sequence"):
        e.trajectory(np.zeros((2, K), dtype=int))
    with pytest.raises(SimulationError, match="allowed 0..2"):
        e.trajectory(np.full(K, 3))


# ------------------------------------------------------------------ schedules: real genes
SCHEDULED = [
    "paper-4.1-obstacle",
    "paper-4.2-tracking",
    "4r-2passive",
    "random-vertical",
    "collocated-policy",
    "torque-limit",
    "random-spatial",
    "random-spatial-3",
]


def random_schedule(t: Task, B: int, k: int, seed: int = 0) -> Schedule:
    """Per-row, per-PSC gains 0.5x..4x the family's and random segment starts."""
    rng = np.random.default_rng(seed)
    C, n = len(t.controllers), t.n
    kp = t.controllers.kp * np.exp(rng.uniform(np.log(0.5), np.log(4.0), (B, C, n)))
    kv = t.controllers.kv * np.exp(rng.uniform(np.log(0.5), np.log(4.0), (B, C, n)))
    starts = np.stack(
        [np.concatenate([[0], np.sort(rng.choice(np.arange(1, t.N), k - 1, replace=False))]) for _ in range(B)]
    )
    return Schedule(kp, kv, starts)


@pytest.mark.parametrize("case", SCHEDULED)
@pytest.mark.parametrize("name", COMPARED)
def test_scheduled_raw_scores_match_the_reference(name, case):
    g = genes(case)
    sched = random_schedule(task(case), len(g), g.shape[1], seed=len(case))
    raw, ref = engine(name, case).score(g, sched), reference_of(name, case).score(g, sched)
    for key in FLAGS:
        np.testing.assert_array_equal(getattr(raw, key), getattr(ref, key), err_msg=key)
    ok = ~ref.failed
    assert ok[0]  # row 0, the collocated PSC alone, is always defined
    np.testing.assert_allclose(raw.E[ok], ref.E[ok], rtol=1e-9, atol=1e-12)
    boxes = task(case).has_obstacles and any(o.shape == "box" for o in task(case).scene.obstacles)
    np.testing.assert_allclose(raw.clearance[ok], ref.clearance[ok], rtol=0, atol=1e-6 if boxes else 1e-9)
    np.testing.assert_allclose(raw.deviation[ok], ref.deviation[ok], rtol=0, atol=1e-9)
    for key in ("final_q", "final_v"):
        np.testing.assert_allclose(getattr(raw, key)[ok], getattr(ref, key)[ok], rtol=0, atol=1e-9, err_msg=key)
    plain = engine(name, case).score(g)  # the schedule matters: the scores differ from the paper's
    assert not np.allclose(plain.final_q[ok], raw.final_q[ok])


@pytest.mark.parametrize("name", COMPARED)
def test_scheduled_trajectory_matches_the_reference_and_switches_at_its_starts(name):
    case = "paper-4.1-obstacle"
    t = task(case)
    seq = np.array([0, 1, 0, 2, 0, 1, 0, 2, 0, 0])
    sched = random_schedule(t, 1, K, seed=3)
    ours, ref = engine(name, case).trajectory(seq, sched), reference_of(name, case).trajectory(seq, sched)
    for key in ("q", "v", "tau", "tip"):
        b = getattr(ref, key)
        np.testing.assert_allclose(getattr(ours, key), b, rtol=0, atol=1e-9 * max(1.0, np.abs(b).max()), err_msg=key)
    want = seq[np.searchsorted(sched.starts[0], np.arange(t.N + 1), side="right") - 1]  # the PSC of each step
    live = np.arange(t.N + 1) <= ours.stop  # after a stop the last sample repeats
    assert live.sum() > t.N // 4
    fell_back = live & (ours.active != want)
    assert np.all(ours.active[fell_back] == 0) and fell_back.sum() < 0.5 * live.sum()  # only singular fallbacks
    np.testing.assert_array_equal(ours.active, ref.active)


@pytest.mark.parametrize("name", ENGINES)
def test_the_neutral_schedule_is_no_schedule_bit_for_bit(name):
    """The family's own gains and K equal segments, given as a schedule, score exactly as None."""
    from underactuated.kernel.params import segment_boundaries

    case = "paper-4.1-obstacle"
    t, g = task(case), genes(case)
    C, n = len(t.controllers), t.n
    neutral = Schedule(
        np.broadcast_to(t.controllers.kp, (1, C, n)),
        np.broadcast_to(t.controllers.kv, (1, C, n)),
        segment_boundaries(t.N, K)[None, :],
    )
    a, b = engine(name, case).score(g, neutral), engine(name, case).score(g)
    for key in ("E", "terminal", "clearance", "final_q", "final_v", "stop", "singular_events"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


@pytest.mark.parametrize("name", ENGINES)
def test_scheduled_gains_impose_their_pd_error_dynamics(name):
    """Under the collocated PSC alone the actuated joints' errors obey ë + kv ė + kp e = 0 with
    the schedule's gains (closed form by the matrix exponential), not the family's."""
    case = "paper-4.1-obstacle"
    t = task(case)
    C, n = len(t.controllers), t.n
    kp = np.full((1, C, n), 2.0 * np.asarray(t.controllers.kp))
    kv = np.full((1, C, n), 0.5 * np.asarray(t.controllers.kv))
    kp[0, 1:] = 99.0  # other PSCs' gains must not leak into PSC 0
    sched = Schedule(kp, kv, np.arange(K)[None, :] * (t.N // K))
    tr = engine(name, case).trajectory(np.zeros(K, dtype=int), sched)
    ts = tr.t
    for j in t.arm.active:
        A = np.array([[0.0, 1.0], [-kp[0, 0, j], -kv[0, 0, j]]])
        w, V = np.linalg.eig(A)
        e0 = np.array([t.x0[j] - t.goal[j], t.x0[n + j]])
        e = np.real(V @ (np.exp(np.outer(w, ts)) * np.linalg.solve(V, e0)[:, None]))[0]
        np.testing.assert_allclose(tr.q[:, j] - t.goal[j], e, atol=1e-7)


@pytest.mark.parametrize("name", ENGINES)
def test_bad_schedules_are_refused(name):
    case = "paper-4.1-obstacle"
    t, e = task(case), engine(name, case)
    C, n = len(t.controllers), t.n
    good = random_schedule(t, 2, K)
    g = np.zeros((2, K), dtype=int)
    with pytest.raises(SimulationError, match=r"schedule.kp must be"):
        e.score(g, Schedule(np.ones((2, C + 1, n)), good.kv, good.starts))
    with pytest.raises(SimulationError, match="finite and > 0"):
        e.score(g, Schedule(-good.kp, good.kv, good.starts))
    bad = good.starts.copy()
    bad[0, 2] = bad[0, 1]
    with pytest.raises(SimulationError, match="increase strictly"):
        e.score(g, Schedule(good.kp, good.kv, bad))
    with pytest.raises(SimulationError, match="schedule must be"):
        e.score(g, {"kp": 1})
