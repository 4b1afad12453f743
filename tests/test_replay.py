"""The dt/10 replay: a plan that only works at one time step is not called feasible."""

from __future__ import annotations

import numpy as np
import pytest

from underactuated import load_scenario, optimize, simulate
from underactuated.measure.replay import fine_engine, fine_task, replay_check
from underactuated.search import result_metrics
from underactuated.sim.task import Schedule

#: A sequence that near-singular steps of PSCs 1 and 2 make a time-step artefact (found by a
#: search over random sequences of this scenario; kept as data, its effect is measured below).
PLANTED = np.array([2, 1, 1, 2, 0, 1, 2, 0, 2, 0])


@pytest.fixture(scope="module")
def fallback():
    return load_scenario("paper-4.1-free", singular_policy="collocated", segments=10, T=4.0)


def test_the_planted_plan_depends_on_the_time_step(fallback):
    # independent of the replay's machinery: the plain per-state simulator at two steps
    sc = fallback
    coarse = simulate(sc.arm, sc.controllers, PLANTED, sc.x0, sc.goal, T=sc.T, dt=0.01)
    fine = simulate(sc.arm, sc.controllers, PLANTED, sc.x0, sc.goal, T=sc.T, dt=0.001)
    assert coarse.singular_events > 0 and not coarse.diverged
    assert np.abs(coarse.q[-1] - fine.q[-1]).max() > 0.5


def test_a_planted_near_singular_plan_is_refused(fallback):
    sc = fallback
    ev = sc.score(PLANTED[None], engine=sc.runtime.reference)
    tr = sc.trajectory(PLANTED)
    assert result_metrics(sc, PLANTED, ev, tr, 0.0, 1, 0)["feasible"]  # what the run said before
    for engine in ("pinocchio", "compiled"):
        replay = replay_check(sc, PLANTED, None, tr, ev, engine)
        assert not replay["passed"]
        assert replay["max_q_difference"] > 0.5 and replay["final_q_difference"] > 0.1
        assert any("depends on the time step" in r for r in replay["reasons"])
        m = result_metrics(sc, PLANTED, ev, tr, 0.0, 1, 0, replay=replay)
        assert m["feasible"] is False
        assert m["infeasible_reasons"] == replay["reasons"]
        assert m["replay"]["at_dt"]["final_error"] == pytest.approx(float(ev.final_error[0]))


def test_a_good_plan_passes_and_the_fine_replay_measures_the_same_task(fallback):
    sc = fallback.replace(
        obstacles=[{"shape": "circle", "center": [1.5, 1.5], "radius": 0.06}], final_tolerance=50.0, T=2.0
    )
    genes = np.zeros(10, dtype=np.intp)  # the collocated PSC throughout: regular everywhere (joint3 winds)
    ev = sc.score(genes[None], engine=sc.runtime.reference)
    replay = replay_check(sc, genes, None, sc.trajectory(genes), ev, "compiled")
    assert replay["passed"], replay["reasons"]
    assert replay["dt"] == pytest.approx(sc.dt / 10) and replay["factor"] == 10
    assert replay["max_q_difference"] < 1e-4
    at, fine = replay["at_dt"], replay["at_fine_dt"]
    for key in ("final_error", "final_velocity_max", "min_clearance"):
        assert fine[key] == pytest.approx(at[key], abs=1e-4)
    assert fine["E"] == pytest.approx(at["E"], rel=1e-4)  # over the same instants, not 10x as many
    # a tolerance the fine replay misses is named
    tight = sc.replace(final_tolerance=at["final_error"] * (1 - 1e-3), replay_tolerance=1e-12)
    ev = tight.score(genes[None], engine=tight.runtime.reference)
    replay = replay_check(tight, genes, None, tight.trajectory(genes), ev, "compiled")
    assert not replay["passed"]
    assert any(r.startswith("at dt/10: final error") for r in replay["reasons"])
    assert any("replay_tolerance 1e-12" in r for r in replay["reasons"])


@pytest.mark.parametrize("name", ["paper-4.1-obstacle", "paper-4.2-tracking", "spatial-4r-obstacle"])
def test_the_kernels_fine_replay_equals_the_references(name):
    sc = load_scenario(name, T=1.0, segments=10)
    task = fine_task(sc.task)
    kp, kv, starts = sc.space.tables(None)
    schedule = Schedule(kp, kv, starts * 10)
    compiled, reference = fine_engine(task, "compiled"), fine_engine(task, "pinocchio")
    assert (compiled.name, reference.name) == ("compiled", "pinocchio")
    C = sc.n_psc
    compared = 0
    # regular plans: at a singular step two engines (like two steps) may take different laws, and
    # then part by far more than round-off; that is what the replay itself detects
    for genes in np.array([[0] * 10, [0, C - 1] * 5, [(3 * k) % C for k in range(10)]]):
        rb, b = reference.score_with_trajectory(genes, schedule)
        a = compiled.trajectory(genes, schedule)
        assert a.stop == b.stop and a.singular_events == b.singular_events
        if b.singular_events:
            continue
        compared += 1
        np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(a.v, b.v, rtol=0, atol=1e-7)
        ra = compiled.score(genes[None], schedule)
        for key in ("E", "final_error", "clearance", "deviation"):
            np.testing.assert_allclose(getattr(ra, key), getattr(rb, key), rtol=1e-9, atol=1e-12)
    assert compared >= 2


def test_the_replay_keeps_a_precise_runs_switching_instants():
    sc = load_scenario(
        "paper-4.1-obstacle",
        T=2.0,
        segments=6,
        population=8,
        generations=2,
        **{"search.durations": "free", "search.gains": "global", "search.stages": ["ga"]},
    )
    res = optimize(sc, seed=0, progress=False)
    replay = res.metrics["replay"]
    assert replay["passed"], replay["reasons"]
    assert replay["max_q_difference"] < 1e-3  # equal instants: only the integration error is left
    kp, kv, starts = sc.space.tables(res.reals[None, :])
    fine = fine_engine(fine_task(sc.task), "pinocchio").trajectory(res.genes, Schedule(kp, kv, starts * 10))
    np.testing.assert_array_equal(fine.active[::10], res.trajectory.active)


def test_every_run_records_its_replay():
    sc = load_scenario("paper-4.1-obstacle", T=2.0, segments=10, population=8, generations=2)
    m = optimize(sc, seed=0, progress=False).metrics
    assert m["replay"]["engine"] == "compiled" and m["replay"]["dt"] == pytest.approx(0.001)
    assert m["feasible"] == (m["replay"]["passed"] and not m["infeasible_reasons"])
    ref = optimize(sc.replace(backend="pinocchio"), seed=0, progress=False).metrics
    assert ref["replay"]["engine"] == "pinocchio"
    assert ref["replay"]["max_q_difference"] == pytest.approx(m["replay"]["max_q_difference"], abs=1e-9)
