"""GA search: determinism, resume, agreement with exhaustive enumeration, the scoring hook."""

from __future__ import annotations

import itertools
import json
import pathlib
import pickle

import numpy as np
import pytest

from underactuated import Result, load_scenario, optimize
from underactuated.exceptions import ScenarioError, UnderactuatedError, UnknownName
from underactuated.sim.objectives import INFEASIBLE


@pytest.fixture(scope="module")
def small():
    # a short horizon and few genes keep the GA cheap; the physics is the paper's
    return load_scenario("paper-4.1-obstacle", T=4.0, segments=5, population=16, generations=12)


def test_same_seed_same_result(small):
    a = optimize(small, seed=3, progress=False)
    b = optimize(small, seed=3, progress=False)
    np.testing.assert_array_equal(a.genes, b.genes)
    assert a.fitness == b.fitness
    assert [h.best_objective for h in a.history] == [h.best_objective for h in b.history]
    np.testing.assert_array_equal(a.trajectory.q, b.trajectory.q)


def test_ga_finds_the_enumerated_optimum(small):
    genes = np.array(list(itertools.product(range(small.n_psc), repeat=small.segments)))
    fitness = small.evaluate(genes)
    best = genes[np.argmin(fitness)]
    result = optimize(small, seed=0, progress=False)
    assert result.fitness == pytest.approx(fitness.min(), rel=1e-12)
    np.testing.assert_array_equal(result.genes, best)
    assert result.metrics["rollouts"] < len(genes)  # it did not just enumerate


@pytest.mark.parametrize("kill_at", [3, 7, 11])
def test_resume_equals_uninterrupted(small, tmp_path, kill_at):
    sc = small.replace(checkpoint_every=3)
    full = optimize(sc, seed=1, progress=False)

    class Killed(Exception):
        pass

    def kill(line):
        if line.generation == kill_at:
            raise Killed

    with pytest.raises(Killed):
        optimize(sc, seed=1, checkpoint_dir=tmp_path, callback=kill, progress=False)
    saved = json.loads((tmp_path / "checkpoint.json").read_text())  # plain data, no pickle
    assert saved["generation"] == len(saved["history"]) == 3 * (kill_at // 3)  # the last one before the kill
    resumed = optimize(sc, seed=1, checkpoint_dir=tmp_path, resume=True, progress=False)
    np.testing.assert_array_equal(resumed.genes, full.genes)
    assert resumed.fitness == full.fitness
    assert [h.best_objective for h in resumed.history] == [h.best_objective for h in full.history]
    assert [h.evaluations for h in resumed.history] == [h.evaluations for h in full.history]
    assert resumed.metrics["rollouts"] == full.metrics["rollouts"]


def test_resume_refuses_a_corrupt_or_foreign_checkpoint(small, tmp_path):
    (tmp_path / "checkpoint.json").write_text("{not json")
    with pytest.raises(UnderactuatedError, match="corrupt"):
        optimize(small, seed=0, checkpoint_dir=tmp_path, resume=True, progress=False)
    optimize(small.replace(generations=2), seed=0, checkpoint_dir=tmp_path, progress=False)
    with pytest.raises(UnderactuatedError, match="another run: seed 0 -> 5"):
        optimize(small.replace(generations=2), seed=5, checkpoint_dir=tmp_path, resume=True, progress=False)
    # more generations alone would extend the run (test_resume_with_more_generations_extends_a_finished_run)
    with pytest.raises(UnderactuatedError, match=r"another run: segments 5 -> 6\."):
        optimize(small.replace(segments=6), seed=0, checkpoint_dir=tmp_path, resume=True, progress=False)
    # the checkpoint period cannot change the result: it does not block a resume
    optimize(
        small.replace(generations=2, checkpoint_every=7), seed=0, checkpoint_dir=tmp_path, resume=True, progress=False
    )
    with pytest.raises(UnderactuatedError, match="nothing to resume"):
        optimize(small, seed=0, checkpoint_dir=tmp_path / "empty", resume=True, progress=False)
    doc = json.loads((tmp_path / "checkpoint.json").read_text())
    doc["population"]["X"][0][0] = 99
    (tmp_path / "checkpoint.json").write_text(json.dumps(doc))
    with pytest.raises(UnderactuatedError, match="corrupt .*genes outside 0..2"):
        optimize(small.replace(generations=2), seed=0, checkpoint_dir=tmp_path, resume=True, progress=False)


def test_a_planted_pickle_never_runs(small, tmp_path):
    marker = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):
            return (pathlib.Path.touch, (marker,))

    (tmp_path / "checkpoint.pkl").write_bytes(pickle.dumps(Payload()))
    with pytest.raises(UnderactuatedError, match="never loaded"):
        optimize(small, seed=0, checkpoint_dir=tmp_path, resume=True, progress=False)
    assert not marker.exists()
    pickle.loads((tmp_path / "checkpoint.pkl").read_bytes())  # the payload is live: loading it runs it
    assert marker.exists()


def test_resume_refuses_a_changed_robot(tmp_path):
    from underactuated import robots

    urdf = tmp_path / "arm.urdf"
    urdf.write_text(robots.path("paper-3r").read_text())
    toml = tmp_path / "mine.toml"
    toml.write_text(
        'robot = "arm.urdf"\nx0 = [0,0,0,0,0,0]\ngoal = [0.5,0.5,0.5,0,0,0]\nT = 1.0\nsegments = 4\n'
        "weights = [1,1,1,0.1,0.1,0.1]\n[ga]\npopulation = 4\ngenerations = 3\ncheckpoint_every = 1\n"
    )
    out = tmp_path / "run"

    def stop(line):
        if line.generation == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        optimize(load_scenario(toml), seed=0, checkpoint_dir=out, callback=stop, progress=False)
    # the same project in another folder resumes: the URDF's content is what counts, not its path
    moved = tmp_path / "moved"
    moved.mkdir()
    for f in (urdf, toml):
        (moved / f.name).write_text(f.read_text())
    full = optimize(load_scenario(toml), seed=0, progress=False)
    resumed = optimize(load_scenario(moved / "mine.toml"), seed=0, checkpoint_dir=out, resume=True, progress=False)
    np.testing.assert_array_equal(resumed.genes, full.genes)
    urdf.write_text(urdf.read_text().replace('<mass value="0.3"', '<mass value="0.31"', 1))
    with pytest.raises(UnderactuatedError, match="the robot's URDF content changed"):
        optimize(load_scenario(toml), seed=0, checkpoint_dir=out, resume=True, progress=False)


def test_evaluate_hook_orders_feasible_first(small):
    rng = np.random.default_rng(0)
    genes = rng.integers(0, small.n_psc, (40, small.segments))
    ev = small.score(genes)
    fitness = small.evaluate(genes)
    assert fitness.shape == (40,) and np.all(np.isfinite(fitness))
    assert ev.feasible.any() and (~ev.feasible).any()
    assert fitness[ev.feasible].max() < fitness[~ev.feasible].min()
    assert np.all(fitness[~ev.feasible] >= INFEASIBLE)
    with pytest.raises(ScenarioError, match="K = segments = 5"):
        small.evaluate(genes[:, :3])
    with pytest.raises(UnderactuatedError, match="not a PSC index"):
        small.evaluate(np.full((1, 5), 7))


def test_result_round_trip(small, tmp_path):
    r = optimize(small.replace(generations=2), seed=0, progress=False)
    r.save(tmp_path / "run")
    back = Result.load(tmp_path / "run")
    np.testing.assert_array_equal(back.genes, r.genes)
    np.testing.assert_allclose(back.trajectory.q, r.trajectory.q)
    for flag in ("stop", "diverged", "singular", "singular_events", "saturated_events"):
        assert getattr(back.trajectory, flag) == getattr(r.trajectory, flag), flag
    assert back.metrics == r.metrics
    assert back.scenario.to_dict() == r.scenario.to_dict()
    with pytest.raises(UnderactuatedError, match="exists"):
        r.save(tmp_path / "run")


def test_load_scenario_overrides_and_errors():
    sc = load_scenario("paper-4.1-free", segments=8)
    assert sc.segments == 8 and sc.generations == 300 and sc.population == 100
    assert load_scenario("paper-4.1-free", **{"ga.population": 7}).population == 7
    with pytest.raises(UnknownName, match="paper-4.1-free"):
        load_scenario("paper-9")
    with pytest.raises(UnknownName, match="segments"):
        load_scenario("paper-4.1-free", segmets=8)
    with pytest.raises(ScenarioError, match="2n = 6"):
        load_scenario("paper-4.1-free", goal=[1.0, 1.0, 1.0])
    with pytest.raises(ScenarioError, match="radius"):
        load_scenario("paper-4.1-free", obstacles=[{"shape": "circle", "center": [0.5, 0.5], "radius": -0.1}])
    with pytest.raises(ScenarioError, match="path"):
        load_scenario("paper-4.1-free", path=[[0.0, 0.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0]])
    with pytest.raises(ScenarioError, match="path"):
        load_scenario("paper-4.1-free", path=[[0.0, 0.0]])
    with pytest.raises(ScenarioError, match="constraint"):
        load_scenario("paper-4.1-free", constraint="hope")


def test_scenario_toml_file(tmp_path):
    from underactuated import robots

    urdf = tmp_path / "arm.urdf"
    urdf.write_text(robots.path("paper-3r").read_text())
    toml = tmp_path / "mine.toml"
    toml.write_text(
        'robot = "arm.urdf"\nx0 = [0,0,0,0,0,0]\ngoal = [0.5,0.5,0.5,0,0,0]\nT = 1.0\nsegments = 4\n'
        'weights = [1,1,1,0.1,0.1,0.1]\n[[obstacles]]\nshape = "box"\ncenter = [0.5, -0.5]\nsize = [0.1, 0.1]\n'
        "[ga]\npopulation = 4\ngenerations = 1\n"
    )
    sc = load_scenario(toml)
    assert sc.name == "mine" and sc.arm.n == 3 and sc.obstacles[0].shape == "box"
    assert sc.evaluate(np.zeros((2, 4), dtype=int)).shape == (2,)
    toml.write_text("robot = [")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(toml)


def test_the_obstacle_constraint_changes_the_answer():
    budget = dict(population=30, generations=30)
    free = load_scenario("paper-4.1-free", **budget)
    obstacle = load_scenario("paper-4.1-obstacle", **budget)
    unconstrained = optimize(free, seed=0, progress=False)
    # the best motion without the obstacle sweeps a link through it ...
    assert obstacle.score(unconstrained.genes[None]).clearance[0] < -0.05
    constrained = optimize(obstacle, seed=0, progress=False)
    # ... and with it the GA answers differently, and clear of it over the whole run
    assert not np.array_equal(constrained.genes, unconstrained.genes)
    assert constrained.metrics["min_clearance"] > 0
    # the paper's penalty (sign corrected) does not keep it clear at the paper's weights
    penalised = optimize(obstacle.replace(constraint="penalty"), seed=0, progress=False)
    d = penalised.metrics["min_clearance"]
    assert d < 0  # through the obstacle: λ|d| ≈ 280 is nothing next to E ≈ 4.5e6
    assert penalised.metrics["objective"] == pytest.approx(penalised.metrics["E"] + 4000.0 * abs(d), rel=1e-12)


def test_final_tolerance_is_a_constraint():
    sc = load_scenario("paper-4.1-free", population=20, generations=10, final_tolerance=0.05)
    r = optimize(sc, seed=0, progress=False)
    ev = sc.score(r.genes[None])
    assert ev.G.shape[1] == 2  # failure + final error
    assert (r.metrics["final_error"] <= 0.05) == bool(ev.feasible[0])
    with pytest.raises(ScenarioError, match="final_tolerance"):
        load_scenario("paper-4.1-free", final_tolerance=-1.0)


def test_backends_give_the_same_scores():
    sc = load_scenario("paper-4.1-obstacle")
    assert sc.backend_used == "compiled" and sc.backend_reason == ""
    ref = sc.replace(backend="pinocchio")
    assert ref.backend_used == "pinocchio"
    genes = np.random.default_rng(5).integers(0, 3, (30, sc.segments))
    a, b = sc.score(genes), ref.score(genes)
    np.testing.assert_array_equal(a.feasible, b.feasible)
    ok = ~a.failed
    np.testing.assert_allclose(a.E[ok], b.E[ok], rtol=1e-9)
    np.testing.assert_allclose(a.clearance[ok], b.clearance[ok], atol=1e-9)
    np.testing.assert_allclose(a.final_error[ok], b.final_error[ok], atol=1e-9)
    five = load_scenario("paper-4.1-free").replace(
        robot="5r", x0=[0.0] * 10, goal=[0.5] * 5 + [0.0] * 5, weights=[1.0] * 10, kp=None, kv=None
    )
    assert five.backend_used == "compiled"  # any planar chain takes the kernel


# ------------------------------------------------------------------ ending a search early
SMALL_RUN = {"T": 2.0, "segments": 6, "population": 8, "generations": 12}


def test_a_callback_that_stops_gives_the_result_of_that_many_generations():
    from underactuated import StopSearch

    sc = load_scenario("paper-4.1-obstacle", **SMALL_RUN)
    by_return = optimize(sc, seed=3, callback=lambda line: line.generation >= 4, progress=False)

    def raise_at_4(line):
        if line.generation >= 4:
            raise StopSearch

    by_raise = optimize(sc, seed=3, callback=raise_at_4, progress=False)
    four = optimize(sc.replace(generations=4), seed=3, progress=False)
    for res in (by_return, by_raise):
        assert res.metrics["stopped"] == "callback" and len(res.history) == 4
        assert res.genes.tolist() == four.genes.tolist() and res.fitness == four.fitness
    assert "stopped" not in four.metrics  # a run to its last generation: the metrics as always


def test_a_time_limit_ends_the_ga_and_skips_the_later_stages():
    sc = load_scenario(
        "paper-4.1-obstacle", **SMALL_RUN, **{"search.gains": "global", "search.stages": ["ga", "cmaes"]}
    )
    res = optimize(sc, seed=0, time_limit=1e-6, progress=False)
    assert res.metrics["stopped"] == "time_limit" and len(res.history) == 1
    assert [(s["stage"], s["skipped"]) for s in res.metrics["stages"]] == [("ga", False), ("cmaes", True)]


def test_stagnation_ends_the_ga_when_its_best_stops_improving():
    sc = load_scenario("paper-4.1-obstacle", **(SMALL_RUN | {"generations": 60}))
    res = optimize(sc, seed=1, stagnation=3, progress=False)
    best = [h.best_fitness for h in res.history]
    assert res.metrics["stopped"] == "stagnation" and len(best) < 60

    def stagnant(i):  # generations i-2..i brought nothing below the best of 0..i-3
        return i >= 3 and not min(best[i - 2 : i + 1]) < min(best[: i - 2])

    assert stagnant(len(best) - 1)  # it stopped at the first generation that ended 3 without improvement
    assert not any(stagnant(i) for i in range(len(best) - 1))


@pytest.mark.parametrize(
    ("kwargs", "match"), [({"time_limit": 0}, "time_limit = 0"), ({"stagnation": 0}, "stagnation = 0")]
)
def test_bad_termination_settings_are_refused(kwargs, match):
    with pytest.raises(UnderactuatedError, match=match):
        optimize(load_scenario("paper-4.1-obstacle", **SMALL_RUN), **kwargs)


@pytest.mark.parametrize("stages", [["ga"], ["ga", "refine"]])
def test_resume_with_more_generations_extends_a_finished_run(tmp_path, stages):
    """A finished run resumed with more generations equals a run made with that many from the
    start (and its later stages run again from the longer GA's answer)."""
    sc = load_scenario(
        "paper-4.1-obstacle", **(SMALL_RUN | {"generations": 4, "checkpoint_every": 2}), **{"search.stages": stages}
    )
    short = optimize(sc, seed=5, checkpoint_dir=tmp_path, progress=False)
    longer = sc.replace(generations=7)
    extended = optimize(longer, seed=5, checkpoint_dir=tmp_path, resume=True, progress=False)
    fresh = optimize(longer, seed=5, progress=False)
    assert len(short.history) < len(extended.history)
    assert extended.genes.tolist() == fresh.genes.tolist() and extended.fitness == fresh.fitness
    assert extended.history == fresh.history
    assert extended.metrics["rollouts"] == fresh.metrics["rollouts"]
    with pytest.raises(UnderactuatedError, match=r"ga.generations 7 -> 3"):  # fewer than it ran: another run
        optimize(sc.replace(generations=3), seed=5, checkpoint_dir=tmp_path, resume=True, progress=False)


def test_a_run_stopped_early_with_stages_resumes_and_a_stop_between_stages_works(tmp_path):
    sc = load_scenario(
        "paper-4.1-obstacle",
        **(SMALL_RUN | {"generations": 30, "checkpoint_every": 100}),
        **{"search.stages": ["ga", "refine", "refine"]},
    )
    done = optimize(sc, seed=2, stagnation=2, checkpoint_dir=tmp_path, progress=False)
    again = optimize(sc, seed=2, checkpoint_dir=tmp_path, resume=True, progress=False)  # not "corrupt"
    assert done.metrics["stopped"] == again.metrics["stopped"] == "stagnation"
    assert again.genes.tolist() == done.genes.tolist() and again.fitness == done.fitness
    # a callback that asks to stop on a stage's line: the stages after it are skipped
    res = optimize(sc, seed=2, callback=lambda line: line.stage == "refine", progress=False)
    assert res.metrics["stopped"] == "callback"
    assert [(s["stage"], s["skipped"]) for s in res.metrics["stages"]] == [
        ("ga", False),
        ("refine", False),
        ("refine", True),
    ]
