"""Scenario config apart from its runtime; the end-of-run cross-check; old result files."""

from __future__ import annotations

import json
import shutil
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import tomllib

from underactuated import (
    EngineMismatch,
    GASettings,
    Result,
    Scenario,
    ScenarioConfig,
    ScenarioError,
    UnknownName,
    load_scenario,
    optimize,
)
from underactuated.scenario import parse_overrides

LEGACY = Path(__file__).parent / "golden" / "legacy-run"


@pytest.fixture(scope="module")
def obstacle():
    return load_scenario("paper-4.1-obstacle", T=1.0, segments=5, population=6, generations=2)


def test_config_keeps_the_toml_nesting(obstacle):
    text = (resources.files("underactuated") / "scenarios" / "paper-4.1-obstacle.toml").read_text()
    toml = tomllib.loads(text)
    d = load_scenario("paper-4.1-obstacle").to_dict()
    assert d["ga"] == {"population": toml["ga"]["population"], "generations": toml["ga"]["generations"],
                       "mutation": None, "crossover": 0.9, "checkpoint_every": 10}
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
    other = obstacle.replace(robot="5r", x0=[0.0] * 10, goal=[0.5] * 5 + [0.0] * 5, weights=[1.0] * 10, kp=None,
                             kv=None)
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
        "segments": 20, "backend": "pinocchio", "kp": [1, 2, 3]}


def test_a_toml_with_flat_ga_keys_still_loads(tmp_path):
    path = tmp_path / "flat.toml"
    path.write_text('robot = "paper-3r"\nx0 = [0, 0, 0, 0, 0, 0]\ngoal = [1, 1, 1, 0, 0, 0]\n'
                    'weights = [1, 1, 1, 1, 1, 1]\npopulation = 12\n')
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
    assert isinstance(Scenario.from_config(obstacle.config), Scenario)
