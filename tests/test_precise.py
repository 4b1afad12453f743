"""The precise search: real genes (gains, switching instants) beside the PSC sequence, the at-rest
end state, and the staged search GA → CMA-ES → refine → CMA-ES (issue 10)."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from underactuated import load_scenario
from underactuated.exceptions import ScenarioError, UnderactuatedError
from underactuated.kernel import CompiledEngine
from underactuated.results import load_result
from underactuated.scenario import parse_overrides
from underactuated.search import optimize
from underactuated.search.algorithms import neighbours, refine
from underactuated.sim.objectives import evaluate

SMALL = dict(
    T=2.0, segments=8, population=12, generations=4, clearance_margin=0.01, final_tolerance=0.05, rest_tolerance=0.5
)
STAGED = {
    "search.gains": "global",
    "search.durations": "free",
    "search.stages": ["ga", "cmaes", "refine", "cmaes"],
    "search.cmaes_rollouts": [120, 60],
    "search.refine_rounds": 3,
    "search.repeat_if_improved": False,
}


def small(**extra):
    return load_scenario("paper-4.1-obstacle", **{**SMALL, **STAGED, **extra})


# ------------------------------------------------------------------------------ settings
@pytest.mark.parametrize(
    "key, value, match",
    [
        ("search.gain_range", [0.0, 2.0], r"gain_range .* 0 < lo < hi"),
        ("search.gain_range", [3.0, 2.0], r"gain_range .* 0 < lo < hi"),
        ("search.gain_range", [1.0], r"gain_range .* \[lo, hi\]"),
        ("search.min_duration", 5.0, r"min_duration = 5.0 s: K = 50 .* at most 0.2 s \(whole steps of dt\)"),
        ("search.min_duration", -0.1, r"min_duration = -0.1: must be > 0"),
        ("search.duration_ratio", 1.0, r"duration_ratio = 1.0: must be > 1"),
        ("search.duration_ratio", 1e308, r"duration_ratio = 1e\+308: must be > 1 and at most 1e\+06"),
        ("search.gain_range", [0.5, 1e308], r"gain_range = \[0.5, 1e\+308\]: scales must be within \[0.001, 1000\]"),
        ("search.gain_range", [1e-9, 2.0], r"scales must be within"),
        ("search.min_duration", 1e308, r"min_duration = 1e\+308: must be > 0 s and at most 1e\+06 s"),
        ("search.cmaes_rollouts", [10**30], r"cmaes_rollouts = 10{30}: must be at most 1,000,000,000"),
        ("search.cmaes_population", [10**30], r"cmaes_population = 10{30}: must be at most 1,000,000"),
        ("search.refine_rounds", 10**30, r"refine_rounds = 10{30}: must be at most 1,000,000"),
        ("search.duration_ratio", "wide", r"duration_ratio = 'wide': must be a finite number"),
        ("rest_tolerance", 0.0, r"rest_tolerance = 0.0: must be > 0"),
        ("final_tolerance", -1.0, r"final_tolerance = -1.0: must be > 0"),
        ("search.cmaes_rollouts", [0], r"cmaes_rollouts = 0: must be an integer >= 1"),
        ("search.refine_rounds", 0, r"refine_rounds = 0: must be an integer >= 1"),
        ("search.stages", ["cmaes", "ga"], r"the first stage, and only it, must be 'ga'"),
        ("search.stages", ["ga", "anneal"], r"unknown stage 'anneal'"),
        ("search.gains", "local", r"search.gains = 'local'; allowed: fixed, global, per-psc"),
        ("search.durations", "random", r"search.durations = 'random'; allowed: equal, free"),
        ("search.cmaes_sigma", 2.0, r"cmaes_sigma = 2.0: must be in \(0, 1\]"),
        ("search.cmaes_sigma", [0.2, 0.0], r"cmaes_sigma = 0.0: must be in \(0, 1\]"),
        ("search.cmaes_sigma", [0.2, 0.1], r"cmaes_sigma = \[0.2, 0.1\]: one value or one per 'cmaes' stage \(0\)"),
        ("search.cmaes_population", 3, r"cmaes_population = 3: must be an integer >= 4"),
        ("search.cmaes_population", [16, 8], r"cmaes_population = \[16, 8\]: one value or one per 'cmaes' stage \(0\)"),
    ],
)
def test_bad_search_settings_are_clear_errors_before_any_rollout(key, value, match):
    base = {"search.gains": "global", "search.durations": "free"}
    with pytest.raises(ScenarioError, match=match):
        load_scenario("paper-4.1-obstacle", **{**{k: v for k, v in base.items() if k != key}, key: value})


def test_a_cmaes_stage_without_real_genes_is_refused():
    with pytest.raises(ScenarioError, match="'cmaes', which tunes real genes, but there are none"):
        load_scenario("paper-4.1-obstacle", **{"search.stages": ["ga", "cmaes"]})


def test_search_settings_come_from_set_and_toml(tmp_path):
    over = parse_overrides(['search.gains="per-psc"', "search.gain_range=[0.5, 2.0]", 'search.durations="free"'])
    sc = load_scenario("paper-4.1-obstacle", **over)
    C, m, K = sc.n_psc, len(sc.arm.active), sc.segments
    assert sc.space.n_real == 2 * C * m + K
    toml = tmp_path / "s.toml"
    toml.write_text(
        'robot = "paper-3r"\nx0 = [0,0,0,0,0,0]\ngoal = [1,1,1,0,0,0]\nweights = [1,1,1,1,1,1]\n'
        '[search]\ngains = "global"\nstages = ["ga", "refine"]\n'
    )
    sc2 = load_scenario(toml)
    assert sc2.search.gains == "global" and sc2.search.stages == ("ga", "refine") and sc2.space.n_real == 6
    assert load_scenario("paper-4.1-obstacle").search.stages == ("ga",)  # the paper's search is the default


# ------------------------------------------------------------------------------ decoding
def test_real_genes_decode_to_the_stated_gains_and_instants():
    sc = load_scenario(
        "paper-4.1-obstacle", **{"search.gains": "global", "search.durations": "free", "search.min_duration": 0.05}
    )
    space, fam = sc.space, sc.controllers
    n, K, N = sc.arm.n, sc.segments, sc.n_steps
    u = np.zeros(space.n_real)
    u[:n] = 1.0  # kp scales at the top of the range: 4x
    u[n : 2 * n] = 0.0  # kv at the bottom: 0.5x
    u[2 * n :] = np.linspace(0, 1, K)
    sched = space.decode(u[None, :])
    np.testing.assert_allclose(sched.kp[0], np.broadcast_to(4.0 * np.asarray(fam.kp), (sc.n_psc, n)))
    np.testing.assert_allclose(sched.kv[0], np.broadcast_to(0.5 * np.asarray(fam.kv), (sc.n_psc, n)))
    d = np.diff(np.append(sched.starts[0], N))
    assert sched.starts[0, 0] == 0 and d.sum() == N and d.min() >= 5  # the floor: 0.05 s = 5 steps
    w = 0.25 + np.linspace(0, 1, K)
    np.testing.assert_allclose(d - 5, w / w.sum() * (N - 5 * K), atol=1.0)  # the shares, rounded to steps
    neutral = space.decode(space.neutral[None, :])
    np.testing.assert_allclose(neutral.kp[0], np.broadcast_to(fam.kp, (sc.n_psc, n)), rtol=1e-12)


@pytest.mark.parametrize("ratio", [5.0, 21.0])
def test_the_duration_ratio_is_the_longest_segment_over_the_shortest(ratio):
    """One segment at u = 0 and the rest at u = 1: with a floor of one step, the long ones are
    ``duration_ratio`` times the short one (to the rounding of whole steps)."""
    sc = load_scenario(
        "paper-4.1-obstacle", **{"search.durations": "free", "search.duration_ratio": ratio, "segments": 10}
    )
    u = np.ones(sc.space.n_real)
    u[3] = 0.0
    d = np.diff(np.append(sc.space.starts(u[None, :])[0], sc.n_steps))
    assert d.sum() == sc.n_steps and sc.search.duration_ratio == ratio
    short, long = d[3] - 1, np.delete(d, 3) - 1  # minus the floor
    assert np.all(np.abs(long / short - ratio) < 2.0 / short * ratio)
    assert sc.search.to_dict()["duration_ratio"] == ratio


def test_mixed_genes_score_the_same_on_both_engines():
    sc = load_scenario(
        "paper-4.1-obstacle", T=3.0, segments=12, **{"search.gains": "per-psc", "search.durations": "free"}
    )
    rng = np.random.default_rng(4)
    genes = rng.integers(0, sc.n_psc, (6, sc.segments))
    genes[0] = 0
    reals = rng.random((6, sc.space.n_real))
    a = sc.score(genes, CompiledEngine(sc.task), reals)
    b = sc.score(genes, sc.runtime.reference, reals)
    np.testing.assert_array_equal(a.raw.stop, b.raw.stop)
    ok = ~b.failed
    assert ok[0]
    np.testing.assert_allclose(a.E[ok], b.E[ok], rtol=1e-9)
    np.testing.assert_allclose(a.raw.final_v[ok], b.raw.final_v[ok], atol=1e-9)
    np.testing.assert_allclose(a.clearance[ok], b.clearance[ok], atol=1e-9)
    with pytest.raises(ScenarioError, match=r"pass reals \(B, "):
        sc.score(genes)


def test_the_rest_constraint_is_a_column_and_decides_feasibility():
    sc = load_scenario("paper-4.1-free", T=2.0, segments=5, rest_tolerance=1e-3)
    assert sc.objective.columns[-1] == "final_velocity"
    ev = sc.score(np.zeros((1, 5), dtype=int))
    vmax = np.abs(ev.raw.final_v[0]).max()
    assert vmax > 1e-3 and ev.G[0, -1] == pytest.approx(vmax - 1e-3) and not ev.feasible[0]
    loose = sc.replace(rest_tolerance=2 * vmax).score(np.zeros((1, 5), dtype=int))
    assert loose.G[0, -1] < 0


# ------------------------------------------------------------------------------ stages
def test_polish_reaches_the_exhaustive_optimum_of_its_neighbourhood():
    """K = 3, C = 3: all 27 sequences scored once, independently; the polish walks the same
    steepest-descent path through that table and stops where no single flip is better."""
    sc = load_scenario("paper-4.1-obstacle", T=2.0, segments=3)
    table = {}
    every = np.array(list(itertools.product(range(3), repeat=3)))
    for g, f in zip(every, sc.score(every).fitness, strict=True):
        table[tuple(g)] = f
    for start in ([2, 2, 2], [1, 0, 2], [0, 0, 0]):
        s = np.array(start)
        res = refine(lambda G, R: sc.score(G), s, None, sc.score(s[None, :]), 3, rounds=20)
        walk = tuple(start)
        while True:  # steepest descent through the table, first neighbour in order on a tie
            options = [tuple(n) for n in neighbours(np.array(walk), 3)]
            best = min(options, key=lambda o: table[o])
            if not table[best] < table[walk]:
                break
            walk = best
        assert tuple(res.genes) == walk and res.fitness == table[walk]
        assert all(table[walk] <= table[tuple(n)] for n in neighbours(res.genes, 3))


def test_the_staged_search_is_deterministic_per_seed_and_records_every_stage():
    a, b = optimize(small(), seed=3, progress=False), optimize(small(), seed=3, progress=False)
    assert np.array_equal(a.genes, b.genes) and np.array_equal(a.reals, b.reals) and a.fitness == b.fitness
    assert [h.stage for h in a.history] == [h.stage for h in b.history]
    stages = a.metrics["stages"]
    assert [s["stage"] for s in stages] == ["ga", "cmaes", "refine", "cmaes"]
    assert {h.stage for h in a.history} == {"ga", "cmaes", "refine"}
    cma = stages[1]
    assert cma["changed"] and cma["fitness"] < stages[0]["fitness"]  # CMA-ES improves the GA's answer here
    assert 0 < cma["rollouts"] <= 120 + 1  # its budget and the start row
    # the answer is the last stage's best, re-scored by the reference
    assert a.fitness == pytest.approx(stages[-1]["fitness"], rel=1e-9)
    c = optimize(small(), seed=4, progress=False)
    assert not np.array_equal(c.reals, a.reals)


@pytest.mark.parametrize("stop_at", ["ga", "refine"])
def test_the_staged_search_resumes_to_the_same_result(tmp_path, stop_at):
    sc = small(checkpoint_every=1)
    whole = optimize(sc, seed=5, progress=False)

    class Stop(Exception):
        pass

    seen = []

    def callback(line):
        seen.append(line.stage)
        if (stop_at == "ga" and line.generation == 2) or (stop_at == "refine" and line.stage == "refine"):
            raise Stop

    with pytest.raises(Stop):
        optimize(sc, seed=5, progress=False, checkpoint_dir=tmp_path, callback=callback)
    saved = json.loads((tmp_path / "checkpoint.json").read_text())
    assert ("stages" in saved) == (stop_at == "refine")
    again = optimize(sc, seed=5, progress=False, checkpoint_dir=tmp_path, resume=True)
    assert np.array_equal(again.genes, whole.genes) and np.array_equal(again.reals, whole.reals)
    assert again.fitness == whole.fitness and again.metrics["stages"] == whole.metrics["stages"]
    assert again.history == whole.history  # every line, GA and stages, as uninterrupted
    for key in ("rollouts", "diverged_fraction", "E", "final_q", "final_velocity_max"):
        assert again.metrics[key] == whole.metrics[key], key


def test_the_old_stage_name_polish_is_read_as_refine(tmp_path):
    """Files of 0.1.0 named the refinement stage "polish" (key polish_rounds): a scenario, a
    checkpoint and a result.json written with those names still load, as the new names."""
    old = {**STAGED, "search.stages": ["ga", "cmaes", "polish", "cmaes"], "search.polish_rounds": 3}
    del old["search.refine_rounds"]
    sc = load_scenario("paper-4.1-obstacle", **{**SMALL, **old, "checkpoint_every": 1})
    assert sc.search.stages == ("ga", "cmaes", "refine", "cmaes") and sc.search.refine_rounds == 3
    assert sc.to_dict()["search"]["stages"] == ["ga", "cmaes", "refine", "cmaes"]
    toml = tmp_path / "old.toml"
    toml.write_text(
        'robot = "paper-3r"\nx0 = [0,0,0,0,0,0]\ngoal = [1,1,1,0,0,0]\nweights = [1,1,1,1,1,1]\n'
        '[search]\ngains = "global"\nstages = ["ga", "polish"]\npolish_rounds = 2\n'
    )
    assert load_scenario(toml).search.refine_rounds == 2
    toml.write_text(toml.read_text() + "refine_rounds = 4\n")
    with pytest.raises(ScenarioError, match=r"both 'refine_rounds' and 'polish_rounds' \(its old name\)"):
        load_scenario(toml)
    # a checkpoint stopped in the refinement, rewritten with the old name, resumes to the same run
    whole = optimize(small(checkpoint_every=1), seed=5, progress=False)

    class Stop(Exception):
        pass

    def callback(line):
        if line.stage == "refine":
            raise Stop

    with pytest.raises(Stop):
        optimize(sc, seed=5, progress=False, checkpoint_dir=tmp_path, callback=callback)
    path = tmp_path / "checkpoint.json"
    text = path.read_text()
    assert '"refine"' in text and "refine_rounds" in text
    path.write_text(text.replace('"refine"', '"polish"').replace("refine_rounds", "polish_rounds"))
    again = optimize(sc, seed=5, progress=False, checkpoint_dir=tmp_path, resume=True)
    assert np.array_equal(again.genes, whole.genes) and again.fitness == whole.fitness
    assert again.history == whole.history and again.metrics["stages"] == whole.metrics["stages"]
    # a result.json with the old names loads, its history under the new name
    whole.save(tmp_path / "run")
    doc = tmp_path / "run" / "result.json"
    doc.write_text(doc.read_text().replace('"refine"', '"polish"').replace("refine_rounds", "polish_rounds"))
    loaded = load_result(tmp_path / "run")
    assert {h.stage for h in loaded.history} == {"ga", "cmaes", "refine"}
    assert loaded.scenario.search.stages == sc.search.stages
    assert [e["stage"] for e in loaded.metrics["stages"]] == ["ga", "cmaes", "refine", "cmaes"]


def test_a_checkpoint_of_another_search_space_is_refused(tmp_path):
    sc = small(checkpoint_every=1)
    optimize(sc, seed=1, progress=False, checkpoint_dir=tmp_path)
    other = sc.replace(**{"search.gains": "per-psc"})
    with pytest.raises(UnderactuatedError, match=r"search.gains 'global' -> 'per-psc'"):
        optimize(other, seed=1, progress=False, checkpoint_dir=tmp_path, resume=True)


def test_a_staged_result_saves_and_reloads_its_real_genes(tmp_path):
    res = optimize(small(), seed=2, progress=False)
    res.save(tmp_path / "run", figures=True)
    doc = json.loads((tmp_path / "run" / "result.json").read_text())
    assert len(doc["real_genes"]) == res.scenario.space.n_real
    sched = doc["metrics"]["schedule"]
    assert sched["gains_mode"] == "global" and len(sched["switching_times"]) == res.scenario.segments - 1
    assert sum(sched["segment_durations"]) == pytest.approx(res.scenario.T)
    assert doc["metrics"]["final_velocity_max"] == pytest.approx(np.abs(res.trajectory.v[-1]).max())
    back = load_result(tmp_path / "run")
    np.testing.assert_array_equal(back.reals, res.reals)
    again = back.scenario.trajectory(back.genes, reals=back.reals)  # the saved motion is reproducible
    np.testing.assert_array_equal(again.q, res.trajectory.q)
    raw = back.scenario.runtime.reference.score(back.genes[None, :], back.scenario.schedule(back.reals, 1))
    assert evaluate(raw, back.scenario.objective).fitness[0] == res.fitness


def test_neutral_real_genes_are_the_papers_equal_segments_for_any_k():
    from underactuated.kernel.params import segment_boundaries

    for K in (7, 30, 50, 64):  # N = 1000 is a multiple of 50 only
        sc = load_scenario("paper-4.1-obstacle", segments=K, **{"search.durations": "free"})
        np.testing.assert_array_equal(sc.space.starts(sc.space.neutral[None, :])[0], segment_boundaries(sc.n_steps, K))


def test_a_second_cmaes_runs_only_if_a_polish_moved_the_sequence():
    res = optimize(small(**{"search.repeat_if_improved": True}), seed=0, progress=False)
    ga, cma1, pol, cma2 = res.metrics["stages"]
    assert not cma1["skipped"] and cma2["skipped"] == (not pol["changed"])
    if cma2["skipped"]:
        assert cma2["rollouts"] == 0 and "not changed" in cma2["why"]
    # with no CMA-ES before it, a CMA-ES after a polish that found nothing still runs
    first = optimize(
        small(
            **{
                "search.stages": ["ga", "refine", "cmaes"],
                "search.cmaes_rollouts": [120],
                "search.repeat_if_improved": True,
            }
        ),
        seed=0,
        progress=False,
    )
    assert not first.metrics["stages"][2]["skipped"] and first.metrics["stages"][2]["rollouts"] > 0
    # a finer second round runs on the same sequence, a coarser one does not
    for sigmas, runs in (([0.2, 0.01], True), ([0.2, 0.3], False)):
        res = optimize(
            small(**{"search.repeat_if_improved": True, "search.refine_rounds": 1, "search.cmaes_sigma": sigmas}),
            seed=0,
            progress=False,
        )
        ga, cma1, pol, cma2 = res.metrics["stages"]
        assert cma2["skipped"] == (not runs and not pol["changed"])
        assert runs or pol["changed"] or cma2["rollouts"] == 0


@pytest.fixture(scope="module")
def staged_checkpoint(tmp_path_factory):
    """The checkpoint of a staged run stopped after its first CMA-ES stage, as JSON text."""
    out = tmp_path_factory.mktemp("staged")

    class Stop(Exception):
        pass

    def callback(line):
        if line.stage == "refine":
            raise Stop

    with pytest.raises(Stop):
        optimize(small(), seed=5, progress=False, checkpoint_dir=out, callback=callback)
    return (out / "checkpoint.json").read_text()


@pytest.mark.parametrize(
    "damage, match",
    [
        (lambda d: d["stages"]["log"][1].pop("fitness"), r"stages.log\[1\] must have"),
        (lambda d: d["stages"]["log"][1].update(fitness="low"), r"stages.log\[1\] must have"),
        (lambda d: d["stages"]["genes"].__setitem__(0, 1.7), "stages.genes must be 8 PSC indices"),
        (lambda d: d["stages"]["genes"].__setitem__(0, 1e30), "stages.genes must be 8 PSC indices"),
        (lambda d: d["stages"].update(reals=None), "stages.reals must be"),
        (lambda d: d["stages"].update(next=9), "stages.next 9 is not in"),
        (lambda d: d["population"]["X"][0].__setitem__(0, 10**30), "population.X"),
        (lambda d: d["population"]["X"][0].__setitem__(0, 0.5), "not whole numbers"),
        (lambda d: d["history"][-1].update(stage="anneal"), r"stage must be one of ga, cmaes, refine"),
        (
            lambda d: d.update(generation=2, history=[h for h in d["history"] if h["stage"] == "ga"][:2]),
            "stage block at GA generation 2",
        ),
    ],
)
def test_a_damaged_stage_checkpoint_is_a_clear_error(tmp_path, staged_checkpoint, damage, match):
    doc = json.loads(staged_checkpoint)
    damage(doc)
    (tmp_path / "checkpoint.json").write_text(json.dumps(doc))
    with pytest.raises(UnderactuatedError, match=match):
        optimize(small(), seed=5, progress=False, checkpoint_dir=tmp_path, resume=True)


def test_reals_outside_their_box_are_refused():
    sc = small()
    with pytest.raises(ScenarioError, match=r"reals must be in \[0, 1\]"):
        sc.score(np.zeros((1, 8), dtype=int), reals=np.full((1, sc.space.n_real), 1.5))


def test_a_signal_during_the_stages_checkpoints_and_resumes_to_the_same_result(tmp_path):
    import os
    import signal

    from underactuated.exceptions import RunInterrupted

    sc = small()
    whole = optimize(sc, seed=6, progress=False)
    sent = []

    def callback(line):  # SIGINT to this process while the first CMA-ES stage reports
        if line.stage == "cmaes" and not sent:
            sent.append(line)
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(RunInterrupted, match=r"after stage 2/4 \(cmaes\), the GA done") as err:
        optimize(sc, seed=6, progress=False, checkpoint_dir=tmp_path, callback=callback)
    assert err.value.exit_code == 130
    assert json.loads((tmp_path / "checkpoint.json").read_text())["stages"]["next"] == 2
    again = optimize(sc, seed=6, progress=False, checkpoint_dir=tmp_path, resume=True)
    assert np.array_equal(again.reals, whole.reals) and again.history == whole.history


def test_a_ga_on_the_sequence_alone_is_the_papers_ga_then_the_stages_tune_the_reals():
    plain = load_scenario("paper-4.1-obstacle", **SMALL)
    alone = small(**{"search.ga_reals": False})
    a = optimize(plain, seed=7, progress=False)
    b = optimize(alone, seed=7, progress=False)
    ga_lines = [h for h in b.history if h.stage == "ga"]
    assert [h.best_fitness for h in ga_lines] == [h.best_fitness for h in a.history]  # the same GA, bit for bit
    assert b.metrics["stages"][0]["rollouts"] == a.metrics["rollouts"]
    assert b.metrics["stages"][1]["changed"]  # CMA-ES moved the reals away from the neutral start
    assert not np.allclose(b.reals, b.scenario.space.neutral)


def test_reflect_keeps_reals_in_the_unit_box_and_inside_it_changes_nothing():
    from underactuated.stages import reflect

    inside = np.linspace(0.0, 1.0, 11)
    np.testing.assert_array_equal(reflect(inside), inside)
    x = np.array([-0.25, 1.25, 2.5, -3.75, 7.0])
    np.testing.assert_allclose(reflect(x), [0.25, 0.75, 0.5, 0.25, 1.0])
    wide = np.random.default_rng(3).normal(0.5, 5.0, 10_000)
    y = reflect(wide)
    assert y.min() >= 0.0 and y.max() <= 1.0
    eps = 1e-9  # continuous at the mirrors
    for b in (0.0, 1.0, 2.0, -1.0):
        assert abs(reflect(np.array([b - eps]))[0] - reflect(np.array([b + eps]))[0]) < 1e-8


def test_each_cmaes_stage_runs_whole_generations_of_its_population():
    def cma(result):
        return [s["rollouts"] for s in result.metrics["stages"] if s["stage"] == "cmaes"]

    # 14 real genes (6 gain scales, 8 durations): cma's default population 4 + floor(3 ln 14) = 11;
    # budgets 120 and 60 in whole generations, plus each stage's start row
    assert cma(optimize(small(), seed=3, progress=False)) == [10 * 11 + 1, 5 * 11 + 1]
    assert cma(optimize(small(**{"search.cmaes_population": [8, 20]}), seed=3, progress=False)) == [
        15 * 8 + 1,
        3 * 20 + 1,
    ]
    assert small(**{"search.cmaes_population": 8}).config.search.cmaes_popsize(1) == 8


def test_each_cmaes_stage_takes_its_own_step_and_one_value_serves_all():
    sc = small(**{"search.cmaes_sigma": [0.3, 0.05]})
    assert [sc.config.search.cmaes_step(k) for k in (0, 1)] == [0.3, 0.05]
    one = small(**{"search.cmaes_sigma": 0.1}).config.search
    assert one.cmaes_sigma == (0.1,) and one.cmaes_step(1) == 0.1
    a = optimize(sc, seed=3, progress=False)
    b = optimize(small(**{"search.cmaes_sigma": [0.3, 0.3]}), seed=3, progress=False)
    first = [s for s in a.metrics["stages"] if s["stage"] == "cmaes"][0]
    assert first == [s for s in b.metrics["stages"] if s["stage"] == "cmaes"][0]  # the first round is the same
