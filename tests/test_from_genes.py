"""``Result.from_genes``: genes found by another optimiser become a run like any other, scored
by the reference with the same metrics as ``optimize``'s result for the same genes."""

from __future__ import annotations

import numpy as np
import pytest

from underactuated import Result, SimulationError, load_scenario, optimize
from underactuated.search import SwitchingProblem, build_algorithm

SMALL = dict(T=2.0, segments=8, population=12, generations=4)
#: Metrics that describe the search that ran, not the answer.
SEARCH_ONLY = {"wall_time_s", "rollouts", "diverged_fraction", "setup_s", "stages", "cross_check", "stopped"}


def _same_answer(a: Result, b: Result) -> None:
    assert a.genes.tolist() == b.genes.tolist() and a.fitness == b.fitness
    assert (a.reals is None) == (b.reals is None) and (a.reals is None or np.array_equal(a.reals, b.reals))
    for name in ("t", "q", "v", "tau", "tip"):
        np.testing.assert_array_equal(getattr(a.trajectory, name), getattr(b.trajectory, name), err_msg=name)
    keys = set(a.metrics) - SEARCH_ONLY - {"origin"}
    assert keys == set(b.metrics) - SEARCH_ONLY - {"origin"}
    for key in sorted(keys):
        assert a.metrics[key] == b.metrics[key], key


@pytest.mark.parametrize(
    "extra",
    [
        {},
        {
            "search.gains": "global",
            "search.durations": "free",
            "search.stages": ["ga", "cmaes"],
            "search.cmaes_rollouts": 40,
        },
    ],
    ids=["paper", "real-genes"],
)
def test_from_genes_equals_optimize_for_the_same_genes(tmp_path, extra):
    sc = load_scenario("paper-4.1-obstacle", **SMALL, **extra)
    res = optimize(sc, seed=3, progress=False)
    mine = Result.from_genes(sc, res.genes, res.reals, seed=3)
    _same_answer(mine, res)
    assert mine.history == () and mine.metrics["origin"] == "from_genes" and mine.metrics["rollouts"] == 0
    assert "replay" in mine.metrics and mine.metrics["feasible"] == res.metrics["feasible"]
    mine.save(tmp_path / "run", figures=False)
    back = Result.load(tmp_path / "run")
    assert back.genes.tolist() == mine.genes.tolist() and back.fitness == mine.fitness
    assert back.metrics["origin"] == "from_genes"


def test_pymoo_minimize_on_the_problem_then_from_genes():
    """Bring your own optimiser: pymoo's own ``minimize`` on ``SwitchingProblem``; its answer
    becomes a ``Result`` scored like optimize's."""
    from pymoo.optimize import minimize

    sc = load_scenario("paper-4.1-obstacle", **SMALL)
    problem = SwitchingProblem(sc, sc.engine)
    found = minimize(problem, build_algorithm(sc), ("n_gen", 3), seed=1, verbose=False)
    genes, _ = problem.split(found.X)
    res = Result.from_genes(sc, genes[0])
    assert res.genes.tolist() == genes[0].tolist()
    assert res.fitness == pytest.approx(float(sc.score(genes).fitness[0]), rel=1e-9)  # the search engine agrees


@pytest.mark.parametrize(
    "genes, reals, match",
    [
        ([0, 1, 2], None, r"genes of shape \(3,\): this scenario needs 8 PSC indices"),
        ([0, 1, 2, 3, 0, 0, 0, 0], None, r"whole numbers in 0..2"),
        ([0.5] + [0] * 7, None, r"whole numbers in 0..2"),
        ([0] * 8, [0.5], r"real_genes given, but this scenario has none"),
    ],
)
def test_from_genes_refuses_bad_genes(genes, reals, match):
    sc = load_scenario("paper-4.1-obstacle", **SMALL)
    with pytest.raises(SimulationError, match=match):
        Result.from_genes(sc, genes, reals)


def test_from_genes_needs_the_real_genes_of_a_space_that_has_them():
    sc = load_scenario("paper-4.1-obstacle", **SMALL, **{"search.durations": "free"})
    with pytest.raises(SimulationError, match=r"real_genes missing: this scenario has 8 real genes"):
        Result.from_genes(sc, [0] * 8)
    with pytest.raises(SimulationError, match=r"needs 8 numbers in \[0, 1\]"):
        Result.from_genes(sc, [0] * 8, [2.0] * 8)
