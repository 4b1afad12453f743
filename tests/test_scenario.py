"""Scenario config apart from its runtime; the end-of-run cross-check; old result files."""

from __future__ import annotations

import json
import shutil
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from underactuated import (
    EngineMismatch,
    GASettings,
    Result,
    Scenario,
    ScenarioConfig,
    ScenarioError,
    UnderactuatedError,
    UnknownName,
    load_scenario,
    optimize,
)
from underactuated._toml import tomllib
from underactuated.scenario import parse_overrides

LEGACY = Path(__file__).parent / "golden" / "legacy-run"


@pytest.fixture(scope="module")
def obstacle():
    return load_scenario("paper-4.1-obstacle", T=1.0, segments=5, population=6, generations=2)


def test_config_keeps_the_toml_nesting(obstacle):
    text = (resources.files("underactuated") / "scenarios" / "paper-4.1-obstacle.toml").read_text()
    toml = tomllib.loads(text)
    d = load_scenario("paper-4.1-obstacle").to_dict()
    assert d["ga"] == {
        "population": toml["ga"]["population"],
        "generations": toml["ga"]["generations"],
        "mutation": None,
        "crossover": 0.9,
        "checkpoint_every": 10,
    }
    assert not set(d) & {"population", "generations", "mutation", "crossover", "checkpoint_every"}
    assert ScenarioConfig.from_dict(d) == load_scenario("paper-4.1-obstacle").config
    assert isinstance(obstacle.config.ga, GASettings)
    assert obstacle.population == 6 and obstacle.config.ga.population == 6


def test_replace_reuses_the_runtime_parts_it_does_not_touch(obstacle):
    ga = obstacle.replace(generations=7, constraint="penalty", seed=3)
    assert ga.runtime is obstacle.runtime and ga.generations == 7 and ga.objective.constraint == "penalty"
    longer = obstacle.replace(T=2.0)
    assert longer.arm is obstacle.arm and longer.controllers is obstacle.controllers
    assert longer.task is not obstacle.task and longer.task.N == 200
    gains = obstacle.replace(kp=[1.0, 2.0, 3.0])
    assert gains.arm is obstacle.arm and gains.controllers is not obstacle.controllers
    other = obstacle.replace(
        robot="5r", x0=[0.0] * 10, goal=[0.5] * 5 + [0.0] * 5, weights=[1.0] * 10, kp=None, kv=None
    )
    assert other.arm is not obstacle.arm and other.arm.n == 5
    assert obstacle.replace(**{"ga.population": 9}).population == 9


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"population": 1}, "population = 1"),
        ({"mutation": 1.5}, "mutation = 1.5"),
        ({"crossover": float("nan")}, "crossover = nan"),
        ({"T": 1.005}, "not a multiple"),
        ({"backend": "gpu"}, "backend = 'gpu'"),
        ({"seed": -1}, "seed = -1"),
        ({"x0": [0.0] * 5}, "x0 has 5 entries"),
        ({"path": "circle"}, "path = 'circle'"),
        ({"constraint": "soft"}, "constraint = 'soft'"),
    ],
)
def test_bad_settings_are_refused_at_the_boundary(obstacle, overrides, message):
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(")):
        obstacle.replace(**overrides)


def test_bad_settings_in_the_constructor_and_unknown_names():
    with pytest.raises(ScenarioError, match="segments = 0"):
        ScenarioConfig(name="x", robot="paper-3r", x0=[0] * 6, goal=[1] * 6, weights=[1] * 6, segments=0)
    with pytest.raises(ScenarioError, match="unknown \\[ga\\] keys \\['popsize'\\]"):
        ScenarioConfig(name="x", robot="paper-3r", x0=[0] * 6, goal=[1] * 6, weights=[1] * 6, ga={"popsize": 3})
    with pytest.raises(UnknownName, match="segmnets"):
        load_scenario("paper-4.1-free", segmnets=3)
    with pytest.raises(ScenarioError, match="expected key=value"):
        parse_overrides(["segments"])
    assert parse_overrides(["segments=20", "backend=pinocchio", "kp=[1, 2, 3]"]) == {
        "segments": 20,
        "backend": "pinocchio",
        "kp": [1, 2, 3],
    }


def test_a_toml_with_flat_ga_keys_still_loads(tmp_path):
    path = tmp_path / "flat.toml"
    path.write_text(
        'robot = "paper-3r"\nx0 = [0, 0, 0, 0, 0, 0]\ngoal = [1, 1, 1, 0, 0, 0]\n'
        "weights = [1, 1, 1, 1, 1, 1]\npopulation = 12\n"
    )
    sc = load_scenario(path)
    assert sc.population == 12 and sc.to_dict()["ga"]["population"] == 12


def test_a_result_written_before_the_recut_still_loads(tmp_path):
    out = tmp_path / "old"
    shutil.copytree(LEGACY, out)
    doc = json.loads((out / "result.json").read_text())
    assert "population" in doc["config"] and "ga" not in doc["config"]  # the old flat layout
    res = Result.load(out)
    assert res.scenario.population == doc["config"]["population"]
    assert res.scenario.segments == len(res.genes) == 5
    np.testing.assert_array_equal(res.genes, doc["genes"])
    assert res.metrics["final_q"] == doc["metrics"]["final_q"]
    # re-scoring the saved sequence with today's reference engine gives the saved final state
    tr = res.scenario.trajectory(res.genes)
    np.testing.assert_allclose(tr.q[-1], doc["metrics"]["final_q"], rtol=0, atol=1e-12)


def test_a_run_reports_its_cross_check(obstacle, tmp_path):
    res = optimize(obstacle, seed=0, progress=False)
    check = res.metrics["cross_check"]
    assert res.metrics["metrics_engine"] == "pinocchio" and check["engine"] == obstacle.backend_used
    assert check["agree"] and check["max_rel_diff"] <= 1e-9
    assert set(check["rel_diff"]) >= {"E", "fitness", "min_clearance", "final_q", "final_qd", "stop", "diverged"}
    res.save(tmp_path / "run", figures=False)
    saved = json.loads((tmp_path / "run" / "result.json").read_text())
    assert saved["metrics"]["cross_check"] == json.loads(json.dumps(check))
    assert saved["config"]["ga"]["population"] == 6


class _Skewed:
    """The scenario's engine with E scaled by (1 + 1e-6): a wrong engine the cross-check must catch."""

    def __init__(self, engine):
        self.inner, self.name, self.task = engine, "skewed", engine.task

    def score(self, genes):
        import dataclasses

        raw = self.inner.score(genes)
        return dataclasses.replace(raw, E=raw.E * (1 + 1e-6))

    def trajectory(self, genes):
        return self.inner.trajectory(genes)

    def warmup(self):
        return 0.0


def test_a_disagreeing_engine_is_an_error_not_a_footnote(obstacle):
    with pytest.raises(EngineMismatch, match="skewed engine and the pinocchio reference disagree") as info:
        optimize(obstacle, seed=0, progress=False, engine=_Skewed(obstacle.engine))
    res = info.value.result
    assert isinstance(res, Result) and res.metrics["cross_check"]["worst"] in ("E", "fitness", "objective")
    assert res.metrics["cross_check"]["max_rel_diff"] == pytest.approx(1e-6, rel=1e-3)


def test_an_engine_for_another_task_is_refused(obstacle):
    other = load_scenario("paper-4.1-free", T=1.0, segments=5)
    with pytest.raises(ScenarioError, match="built for another task"):
        optimize(obstacle, seed=0, progress=False, engine=other.engine)


@pytest.mark.parametrize(
    "overrides",
    [
        {"obstacles": [{"shape": "box", "center": [0.4, 0.3], "size": [0.1, 0.1]}]},
        {"singular_tol": 0.3},
        {"torque_limit": [0.05, 0.05, 0.0]},
        {"x0": [0.2, 0.0, 0.0, 0.0, 0.0, 0.0], "path": "tip-line"},
        {"backend": "pinocchio"},
        {"kp": [1.0, 2.0, 3.0], "kv": [1.0, 1.0, 1.0]},
        {"weights": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], "T": 2.0},
    ],
)
def test_replace_scores_as_a_fresh_load(obstacle, overrides):
    replaced = obstacle.replace(**overrides)
    fresh = load_scenario("paper-4.1-obstacle", **(dict(T=1.0, segments=5, population=6, generations=2) | overrides))
    genes = np.random.default_rng(1).integers(0, 3, (12, 5))
    a, b = replaced.score(genes), fresh.score(genes)
    for key in ("fitness", "objective", "E", "clearance", "deviation", "final_error"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    np.testing.assert_array_equal(a.G, b.G)
    assert replaced.config == fresh.config and replaced.backend_used == fresh.backend_used


def test_a_scenario_from_its_config_is_the_same_scenario(obstacle):
    again = Scenario.from_config(obstacle.config)
    assert again.runtime is not obstacle.runtime and again.config == obstacle.config
    genes = np.zeros((1, 5), dtype=int)
    np.testing.assert_array_equal(again.evaluate(genes), obstacle.evaluate(genes))


def test_a_toml_may_not_give_a_ga_setting_twice(tmp_path):
    path = tmp_path / "twice.toml"
    path.write_text(
        'robot = "paper-3r"\nx0 = [0, 0, 0, 0, 0, 0]\ngoal = [1, 1, 1, 0, 0, 0]\n'
        "weights = [1, 1, 1, 1, 1, 1]\npopulation = 7\n[ga]\npopulation = 9\n"
    )
    with pytest.raises(ScenarioError, match="population is given twice"):
        load_scenario(path)
    with pytest.raises(ScenarioError, match="ga must be a \\[ga\\] table"):
        ScenarioConfig.from_dict(
            {"name": "x", "robot": "paper-3r", "x0": [0] * 6, "goal": [1] * 6, "weights": [1] * 6, "ga": "big"}
        )


# ------------------------------------------------------------------ the cross-check itself
def _ev(settings, **changes):
    from underactuated.sim.objectives import RawScores, evaluate

    raw = dict(
        E=[4.5e6],
        terminal=[2.0],
        clearance=[0.003],
        deviation=[0.0],
        final_error=[0.02],
        final_q=[[1.0, 1.0, 1.0]],
        final_v=[[0.0, 0.01, 0.0]],
        diverged=[False],
        singular=[False],
        stop=[1000],
        singular_events=[0],
        saturated_events=[0],
    )
    raw.update(changes)
    return evaluate(RawScores(**{k: np.asarray(v) for k, v in raw.items()}), settings)


def test_cross_check_rules():
    from underactuated.search import cross_check
    from underactuated.sim.objectives import ObjectiveSettings

    s = ObjectiveSettings(has_obstacles=True)
    ref = _ev(s)
    same = cross_check(_ev(s), ref, "a", "b", s)
    assert same["agree"] and same["checked"] and same["max_rel_diff"] == 0.0
    assert same["search_scores"]["max_path_deviation"] is None and "max_path_deviation" not in same["rel_diff"]
    # relative above 1, absolute below
    big = cross_check(_ev(s, E=[4.5e6 * (1 + 2e-9)]), ref, "a", "b", s)
    assert not big["agree"] and big["worst"] in ("E", "objective", "fitness")
    assert big["max_rel_diff"] == pytest.approx(2e-9, rel=1e-6)
    small = cross_check(_ev(s, clearance=[0.003 + 5e-10]), ref, "a", "b", s)
    assert small["agree"] and small["rel_diff"]["min_clearance"] == pytest.approx(5e-10, rel=1e-6)
    # box clearances are held to coal's box accuracy only
    box = cross_check(_ev(s, clearance=[0.003 + 5e-7]), ref, "a", "b", s, box_obstacles=True)
    assert box["agree"] and box["tolerances"]["min_clearance"] == 1e-6
    assert not cross_check(_ev(s, clearance=[0.003 + 5e-7]), ref, "a", "b", s)["agree"]
    # NaN is a disagreement, and the report stays JSON-safe
    nan = cross_check(_ev(s, final_q=[[np.nan, 1.0, 1.0]]), ref, "a", "b", s)
    assert not nan["agree"] and nan["worst"] == "final_q" and nan["max_rel_diff"] == float("inf")
    assert nan["search_scores"]["final_q"] is None
    # flags and counts must be equal, also when both rollouts failed
    failed = dict(diverged=[True], stop=[400], E=[1e12])
    both = cross_check(_ev(s, **failed), _ev(s, **dict(failed, E=[2e12])), "a", "b", s)
    assert both["agree"] and not both["checked"]
    other_stop = cross_check(_ev(s, **failed), _ev(s, **dict(failed, stop=[401])), "a", "b", s)
    assert not other_stop["agree"] and other_stop["worst"] == "stop"
    assert not cross_check(_ev(s, saturated_events=[3]), ref, "a", "b", s)["agree"]


# ------------------------------------------------------------------ fuzz: clear error or valid result
BAD_VALUES = [
    "abc",
    "1.0",
    {"a": 1},
    [[1, 2], [3]],
    [],
    None,
    True,
    1e308,
    -1e308,
    float("nan"),
    [1, "2", 3, 4, 5, 6],
    [[[[1]]]],
    10**400,
    -1,
    0,
    1.5,
    ["0"] * 6,
    [True] * 6,
    [{"x": 1}] * 6,
]


@pytest.mark.parametrize(
    "key",
    [
        "name",
        "robot",
        "x0",
        "goal",
        "weights",
        "passive",
        "kp",
        "kv",
        "T",
        "dt",
        "segments",
        "terminal_weight",
        "constraint",
        "penalty",
        "path_penalty",
        "path_tolerance",
        "clearance_margin",
        "final_tolerance",
        "obstacles",
        "path",
        "singular_policy",
        "singular_tol",
        "torque_limit",
        "backend",
        "seed",
        "description",
        "ga.population",
        "ga.generations",
        "ga.mutation",
        "ga.crossover",
        "ga.checkpoint_every",
    ],
)
def test_any_bad_setting_is_a_clear_error_or_a_valid_scenario(key):
    import warnings

    base = load_scenario("paper-4.1-obstacle", T=1.0, segments=5, population=4, generations=1).to_dict()
    for value in BAD_VALUES:
        d = dict(base, ga=dict(base["ga"]))
        if key.startswith("ga."):
            d["ga"][key[3:]] = value
        else:
            d[key] = value
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            try:
                sc = Scenario.from_config(ScenarioConfig.from_dict(d))
                fitness = sc.evaluate(np.zeros((1, sc.segments), dtype=int))
            except UnderactuatedError as exc:
                assert str(exc), (key, value)
                continue
        assert fitness.shape == (1,) and not np.isnan(fitness).any(), (key, value)
        for k in ("x0", "goal", "weights"):  # what was accepted is numbers, not strings taken as numbers
            assert all(isinstance(x, float) for x in getattr(sc.config, k)), (key, value)


def test_bad_set_values_end_in_one_error_line(capsys):
    from underactuated.cli import main

    for item in (
        "x0=[[1, 2], [3]]",
        'weights=["1", "1", "1", "1", "1", "1"]',
        "T=1e400",
        "segments=2.5",
        "obstacles=5",
        "ga.population=[1]",
        "robot={a = 1}",
    ):
        assert main(["run", "paper-4.1-obstacle", "--set", item, "--out", "/nonexistent/never-written"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("underactuated run: error: "), (item, err)


def test_an_overflowing_metric_is_saved_as_null_not_lost(tmp_path):
    import warnings

    # weights that overflow every objective are refused before the search ...
    with pytest.raises(ScenarioError, match=r"weights = .*within ±1e\+12"):
        load_scenario("paper-4.1-obstacle", weights=[1e308] * 6)
    # ... and a metric that is not finite all the same is kept as null by finite_or_null, which
    # every run's metrics go through, and saved
    import dataclasses

    from underactuated.measure import finite_or_null

    sc = load_scenario("paper-4.1-obstacle", T=1.0, segments=5, population=4, generations=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        res = optimize(sc, seed=0, progress=False)
    metrics = finite_or_null({**res.metrics, "E": float("inf")})
    assert metrics["E"] is None and "E" in metrics["non_finite"]
    dataclasses.replace(res, metrics=metrics).save(tmp_path / "run", figures=False)
    saved = json.loads((tmp_path / "run" / "result.json").read_text())
    assert saved["metrics"]["E"] is None and saved["genes"] == res.genes.tolist()


def test_work_beyond_the_limits_is_refused_before_any_rollout(capsys):
    from underactuated.cli import main
    from underactuated.search import work_estimate

    huge = load_scenario("paper-4.1-obstacle", population=10_000_000)
    assert work_estimate(huge)["rk4_steps"] == 1e7 * 300 * 1000
    with pytest.raises(UnderactuatedError, match="RK4 steps exceeds the limit"):
        optimize(huge, seed=0, progress=False)
    wide = load_scenario("paper-4.1-obstacle", population=50_000, segments=1000, generations=1)
    assert work_estimate(wide)["memory"] > 8 * 2**30
    with pytest.raises(UnderactuatedError, match="GiB"):
        optimize(wide, seed=0, progress=False)
    assert main(["run", "paper-4.1-obstacle", "--set", "population=10000000", "--out", "/nonexistent/x"]) == 2
    assert "--no-limits" in capsys.readouterr().err


def test_library_calls_with_wrong_types_raise_toolkit_errors(tmp_path):
    from underactuated import Arm, SimulationError, URDFError, partly_stable_controllers, robots, simulate

    arm = robots.load("paper-3r")
    family = partly_stable_controllers(arm)
    with pytest.raises(SimulationError, match="x0 must be"):
        simulate(arm, family, [0], None, np.zeros(6))
    with pytest.raises(URDFError, match="source = 42"):
        Arm.from_urdf(42)
    with pytest.raises(UnderactuatedError, match="seed = 'a'"):
        optimize(load_scenario("paper-4.1-free", T=1.0, segments=5), seed="a", progress=False)
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b'robot = "paper-3r"\n# caf\xe9\n')
    with pytest.raises(ScenarioError, match="cannot be read as UTF-8"):
        load_scenario(bad)


# ------------------------------------------------------------------ scenarios built in code
def test_a_scenario_from_an_arm_in_code_runs_saves_and_loads(tmp_path):
    from underactuated import Arm, ArmSpec, Obstacle, Result, Scenario, optimize

    arm = Arm.from_spec(ArmSpec.uniform(3, passive=[1], length=0.28))
    sc = Scenario(
        robot=arm,
        x0=[0] * 6,
        goal=[1, 1, 1, 0, 0, 0],
        weights=[1e4] * 3 + [100] * 3,
        obstacles=[
            Obstacle("circle", (0.5, 0.5), radius=0.06),
            {"shape": "circle", "center": [0.1, 0.6], "radius": 0.03},
        ],
        generations=2,
        population=6,
        segments=6,
        T=2.0,
    )
    assert sc.arm is arm and sc.config.passive == ("joint2",) and len(sc.scene.obstacles) == 2
    res = optimize(sc, seed=1, progress=False)
    res.save(tmp_path / "run", figures=False)
    back = Result.load(tmp_path / "run")  # from the run's own robot.urdf
    assert back.scenario.arm.urdf == arm.urdf and back.scenario.arm.passive == (1,)
    assert back.genes.tolist() == res.genes.tolist() and back.metrics == res.metrics


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({}, "x0= is required"),
        (
            {"x0": [0] * 6, "goal": [0] * 6, "weights": [1] * 6, "obstacles": [{"shape": "blob", "center": [0, 0]}]},
            "obstacle shape 'blob'",
        ),
        ({"x0": [0] * 4, "goal": [0] * 6, "weights": [1] * 6}, "x0 has 4 entries"),
        ({"x0": [0] * 6, "goal": [0] * 6, "weights": [1] * 6, "passive": ["joint1"]}, "passive= comes from the Arm"),
    ],
)
def test_scenarios_in_code_are_checked_in_the_constructor(settings, match):
    from underactuated import Scenario

    with pytest.raises(ScenarioError, match=match):
        Scenario(robot=load_scenario("paper-4.1-obstacle").arm, **settings)
    with pytest.raises(ScenarioError, match="robot = 3"):
        Scenario(robot=3, x0=[0] * 6, goal=[0] * 6, weights=[1] * 6)


def test_cost_terms_add_to_the_objective_and_are_kept_by_reference(tmp_path):
    import cost_terms

    base = load_scenario("paper-4.1-obstacle", T=1.0, segments=4)
    with_term = base.replace(cost_terms=[cost_terms.final_speed])  # a function: kept as "module:function"
    assert with_term.config.cost_terms == ("cost_terms:final_speed",)
    genes = np.random.default_rng(0).integers(0, 3, (5, 4))
    ev0, ev1 = base.score(genes), with_term.score(genes)
    np.testing.assert_array_equal(ev1.objective, ev0.objective + cost_terms.final_speed(ev0.raw))
    assert with_term.to_dict()["cost_terms"] == ["cost_terms:final_speed"] and "cost_terms" not in base.to_dict()
    from underactuated import ScenarioConfig

    assert ScenarioConfig.from_dict(with_term.to_dict()).cost_terms == ("cost_terms:final_speed",)
    with pytest.raises(ScenarioError, match="cannot be imported"):  # imported when it scores, not before
        base.replace(cost_terms=["no_such_module:f"]).score(genes)
    with pytest.raises(ScenarioError, match="a reference"):
        base.replace(cost_terms=["not a reference"])
    with pytest.raises(ScenarioError, match="must return one number per row"):
        base.replace(cost_terms=["cost_terms:wrong_shape"]).score(genes)


def test_an_in_process_cost_term_scores_and_saving_it_says_why_not(tmp_path):
    """A lambda (or a notebook's function) is a cost term for exploring: it scores and the search
    runs in this process; a save, a checkpoint or a polish's files refuse, naming the term and
    what to do, and a checkpoint refuses before the search starts."""
    from underactuated import Result, optimize
    from underactuated.oc.files import save_polished

    base = load_scenario("paper-4.1-obstacle", T=1.0, segments=4, population=4, generations=2)
    term = lambda raw: 1e3 * raw.E  # noqa: E731
    sc = base.replace(cost_terms=[term])
    assert sc.config.cost_terms == (term,) and sc.config.in_process_terms == (term,)
    genes = np.random.default_rng(0).integers(0, 3, (5, 4))
    ev0, ev1 = base.score(genes), sc.score(genes)
    np.testing.assert_array_equal(ev1.objective, ev0.objective + 1e3 * ev0.raw.E)
    assert sc.to_dict()["cost_terms"] == [f"<in-process {term.__qualname__}>"]
    res = optimize(sc, seed=0, progress=False)
    assert isinstance(res, Result) and np.isfinite(res.fitness)
    with pytest.raises(
        ScenarioError, match=r"saving the run \(Result.save\) needs every cost term by reference.*lambda"
    ):
        res.save(tmp_path / "run")
    assert not (tmp_path / "run").exists()
    with pytest.raises(ScenarioError, match=r"a checkpoint \(checkpoint_dir, resume\) needs every cost term"):
        optimize(sc, seed=0, checkpoint_dir=tmp_path / "ck", progress=False, callback=pytest.fail)
    with pytest.raises(ScenarioError, match=r"saving the polish"):
        save_polished(None, res, tmp_path / "polished")  # type: ignore[arg-type]


def test_a_cost_term_of_the_script_being_run_runs_and_its_save_refuses(tmp_path):
    """A function defined in ``__main__`` (a script, a notebook) is kept in-process too."""
    import subprocess
    import sys

    script = tmp_path / "explore.py"
    script.write_text(
        "import sys\n"
        "from underactuated import load_scenario, optimize, ScenarioError\n"
        "def slow(raw):\n    return 1e3 * raw.E\n"
        "sc = load_scenario('paper-4.1-obstacle', T=1.0, segments=4, population=4, generations=2, cost_terms=[slow])\n"
        "res = optimize(sc, seed=0, progress=False)\n"
        "print('fitness', res.fitness)\n"
        "try:\n    res.save(sys.argv[1])\nexcept ScenarioError as exc:\n    print('refused:', exc)\n"
    )
    out = subprocess.run(
        [sys.executable, str(script), str(tmp_path / "run")], capture_output=True, text=True, timeout=300, check=True
    ).stdout
    assert "fitness" in out
    assert "refused: saving the run (Result.save) needs every cost term by reference" in out
    assert "'slow' is defined in the notebook or script being run (__main__)" in out
    assert not (tmp_path / "run").exists()


def test_loading_a_run_never_imports_the_cost_terms_it_names(tmp_path, monkeypatch):
    """A run directory is something people send each other: its cost_terms are not imported
    when it is loaded (only when the scenario scores, on purpose)."""
    import sys

    from underactuated import Result, optimize

    sc = load_scenario(
        "paper-4.1-obstacle", T=1.0, segments=4, population=4, generations=1, cost_terms=["cost_terms:final_speed"]
    )
    optimize(sc, seed=0, progress=False).save(tmp_path / "run", figures=False)
    doc = json.loads((tmp_path / "run" / "result.json").read_text())
    doc["config"]["cost_terms"] = ["planted_module:f"]
    (tmp_path / "run" / "result.json").write_text(json.dumps(doc))
    (tmp_path / "run" / "planted_module.py").write_text(
        f"open({str(tmp_path / 'ran')!r}, 'w').write('x')\ndef f(raw):\n    return raw.E\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path / "run"))  # even where it could be imported from
    back = Result.load(tmp_path / "run")
    assert back.scenario.config.cost_terms == ("planted_module:f",)
    assert not (tmp_path / "ran").exists() and "planted_module" not in sys.modules


def test_a_bad_singular_policy_is_named_before_the_robot_is_built():
    from underactuated.scenario import ScenarioConfig

    data = {
        "name": "x",
        "robot": "no-such-robot",
        "x0": [0.0] * 6,
        "goal": [0.0] * 6,
        "weights": [1.0] * 6,
        "singular_policy": "fallback",
    }
    with pytest.raises(ScenarioError, match="singular_policy = 'fallback'; allowed: infeasible, collocated"):
        ScenarioConfig.from_dict(data)
