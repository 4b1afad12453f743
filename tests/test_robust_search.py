"""The robust search (``search.robust``) and the observer in front of a controller.

The observer is checked against what its gains mean (the angles' backward difference; the raw
reading); the robust measures against hand-computed ones; a robust search against the nominal
search's answer scored on the same drawn plants (slow: the compiled closed loop compiles).
"""

from __future__ import annotations

import numpy as np
import pytest

from underactuated import load_scenario
from underactuated.control import Observed, Observer
from underactuated.exceptions import ScenarioError, SimulationError
from underactuated.robustness.categories import GRIDS, model_parameters, parameter_kind
from underactuated.robustness.robust import aggregate, model_draws
from underactuated.scenario.robust import RobustSettings, robust_settings
from underactuated.scenario.space import SearchSettings


class _Echo:
    """A controller that returns the velocities it is given as torques (n = 2)."""

    n, T, dt, N, hold, convention, sampled = 2, 1.0, 0.01, 100, None, None, True

    def reset(self) -> None:
        pass

    def batch(self, t, X):
        return np.asarray(X)[:, 2:].copy()


def test_the_default_observer_is_the_backward_difference_of_the_angles():
    dt = 0.01
    ctrl = Observed(_Echo(), Observer(dt))
    rng = np.random.default_rng(0)
    q = np.cumsum(rng.normal(size=(20, 2)), axis=0)
    v_noisy = rng.normal(size=(20, 2)) * 5
    seen = [ctrl(k * dt, np.r_[q[k], v_noisy[k]]) for k in range(20)]
    assert np.array_equal(seen[0], v_noisy[0])  # the first step takes the measurement
    for k in range(1, 20):
        assert np.allclose(seen[k], (q[k] - q[k - 1]) / dt, rtol=1e-12, atol=1e-9)
    ctrl.reset()
    assert np.array_equal(ctrl(0.0, np.r_[q[5], v_noisy[5]]), v_noisy[5])  # reset forgets


def test_an_observer_trusting_the_reading_passes_it_through():
    ctrl = Observed(_Echo(), Observer(0.01, alpha=1.0, beta=0.0, gamma=1.0))
    rng = np.random.default_rng(1)
    for k in range(10):
        y = rng.normal(size=4)
        assert np.allclose(ctrl(k * 0.01, y), y[2:], atol=1e-15)


@pytest.mark.parametrize("kw, word", [({"alpha": 0.0}, "alpha"), ({"beta": 3.0}, "beta"), ({"gamma": -0.1}, "gamma")])
def test_bad_observer_gains_are_refused(kw, word):
    with pytest.raises(SimulationError, match=word):
        Observer(0.01, **kw)
    with pytest.raises(SimulationError, match="dt"):
        Observer(0.0)


def test_the_robust_settings_are_checked_and_saved_only_when_set():
    assert "robust" not in SearchSettings().to_dict()
    s = SearchSettings(robust={"samples": 5, "measure": "worst"})
    assert s.robust == RobustSettings(samples=5, measure="worst")
    assert s.to_dict()["robust"] == {"samples": 5, "measure": "worst", "cvar_fraction": 0.25, "seed": 0}
    for bad, word in (
        ({"samples": 0}, "samples"),
        ({"measure": "median"}, "measure"),
        ({"cvar_fraction": 0.0}, "cvar_fraction"),
        ({"sample": 3}, "unknown"),
    ):
        with pytest.raises(ScenarioError, match=word):
            robust_settings(bad)
    sc = load_scenario("paper-4.1-obstacle", **{"search.robust": {"samples": 3}})
    assert sc.search.robust.samples == 3


def test_the_measures_over_plants():
    v = np.array([[1.0, 4.0, 2.0, 3.0], [0.0, 0.0, 0.0, 8.0]])
    assert aggregate(v, "mean", 0.25).tolist() == [2.5, 2.0]
    assert aggregate(v, "worst", 0.25).tolist() == [4.0, 8.0]
    assert aggregate(v, "cvar", 0.5).tolist() == [3.5, 4.0]  # the mean of the worst half
    assert aggregate(v, "worst", 0.25, worse="min").tolist() == [1.0, 0.0]
    assert aggregate(v, "cvar", 0.5, worse="min").tolist() == [1.5, 0.0]


def test_the_draws_change_one_model_parameter_within_its_range():
    a, b = model_draws(3, 30, seed=4), model_draws(3, 30, seed=4)
    assert [(p, v) for p, v, _ in a] == [(p, v) for p, v, _ in b]
    assert [(p, v) for p, v, _ in model_draws(3, 30, seed=5)] != [(p, v) for p, v, _ in a]
    for name, value, change in a:
        assert name in model_parameters(3)
        lo, hi = GRIDS[parameter_kind(name)[0]]
        assert lo <= value <= hi
        set_fields = {k for k in change.facts()}
        assert len(set_fields) == 1  # one parameter at a time


@pytest.mark.slow
def test_a_robust_search_is_at_least_as_good_on_its_plants_as_the_nominal_one(tmp_path):
    """On a sequence space the GA covers (K = 2, 3 PSCs: 9 sequences), the robust search's best
    scores at least as well on the drawn plants as the nominal search's best does."""
    from underactuated.robustness.robust import RobustEngine
    from underactuated.search import optimize

    over = {"T": 2.0, "segments": 2, "population": 12, "generations": 3}
    nominal = optimize(load_scenario("paper-4.1-obstacle", **over), seed=0)
    robust_sc = load_scenario("paper-4.1-obstacle", **over, **{"search.robust": {"samples": 4, "measure": "cvar"}})
    robust = optimize(robust_sc, seed=0)
    engine = RobustEngine(robust_sc.task, robust_sc.runtime.reference, robust_sc.search.robust)
    from underactuated.sim.objectives import evaluate

    fit = [float(evaluate(engine.score(r.genes[None, :]), robust_sc.objective).fitness[0]) for r in (nominal, robust)]
    assert fit[1] <= fit[0] + 1e-9 * abs(fit[0])
    m = robust.metrics["robust"]
    assert m["samples"] == 4 and len(m["E_per_plant"]) == 4 and m["rollouts"] > 0
    assert "robust" not in nominal.metrics
    from underactuated.results import Result

    back = Result.load(robust.save(tmp_path / "robust", figures=False))
    assert back.scenario.search.robust == robust_sc.search.robust
    assert back.metrics["robust"]["E"] == pytest.approx(m["E"])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-4.1-obstacle", "paper-4.2-tracking", "spatial-4r-obstacle"])
def test_the_robust_engine_on_the_unchanged_plant_gives_the_nominal_scores(name):
    """The robust engine's closed loop (the plan's law at every RK4 stage) on the model itself
    scores a population as the reference engine does; on a changed arm it runs as
    ``control.closed_loop`` on that arm (an independent RK4 on Pinocchio)."""
    from underactuated.control import closed_loop
    from underactuated.kernel.perturbed_runs import perturbed_trajectory
    from underactuated.robustness import PlantChange, plant
    from underactuated.robustness.robust import RobustEngine

    sc = load_scenario(name, T=1.0, segments=5)
    task = sc.task
    rng = np.random.default_rng(3)
    genes = rng.integers(0, sc.n_psc, (6, sc.segments))
    engine = RobustEngine(task, sc.runtime.reference, RobustSettings(samples=2))
    engine.plants = [plant(task.arm)] * 2
    per = engine.plant_scores(genes)
    nominal = sc.runtime.reference.score(genes)
    ran = nominal.stop == sc.n_steps  # (a singular stop ends the reference's rollout, not a controller's)
    assert ran.sum() >= 3
    assert np.allclose(per["E"][ran, 0], nominal.E[ran], rtol=1e-9)
    assert np.allclose(per["final_error"][ran, 0], nominal.final_error[ran], rtol=1e-9, atol=1e-12)
    if task.has_obstacles:
        assert np.allclose(per["clearance"][ran, 0], nominal.clearance[ran], rtol=1e-9, atol=1e-12)
    if task.path_points is not None:
        assert np.allclose(per["deviation"][ran, 0], nominal.deviation[ran], rtol=1e-9, atol=1e-12)
    b = int(np.flatnonzero(ran)[0])
    from underactuated.control import SwitchingController

    ctrl = SwitchingController(task.controllers, genes[b], task.goal, sc.T, sc.dt)
    changed = plant(task.arm, PlantChange(mass=np.full(task.n, 1.2), damping=np.full(task.n, 0.03)))
    cl = closed_loop(changed.arm, ctrl, task.x0, sc.T)
    q, v, _ = perturbed_trajectory(ctrl, changed, None, task.x0, sc.n_steps, sc.dt, engine.limit, continuous=True)
    assert np.all(np.abs(q - cl.q) <= 1e-9 * (1 + np.abs(cl.q)))  # (relative: a changed plant may run away)
    assert np.all(np.abs(v - cl.v) <= 1e-9 * (1 + np.abs(cl.v)))


def test_the_work_estimate_counts_the_drawn_plants():
    from underactuated.exceptions import UnderactuatedError
    from underactuated.search.limits import check_work, work_estimate

    plain = load_scenario("paper-4.1-obstacle")
    robust = load_scenario("paper-4.1-obstacle", **{"search.robust": {"samples": 9}})
    assert work_estimate(robust)["rollouts"] == 10 * work_estimate(plain)["rollouts"]
    limit = 2 * work_estimate(plain)["rk4_steps"]
    check_work(plain, max_rk4_steps=limit)
    with pytest.raises(UnderactuatedError, match="search.robust.samples"):
        check_work(robust, max_rk4_steps=limit)
