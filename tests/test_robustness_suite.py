"""The robustness suite (``underactuated.robustness``: categories, score, suite): the run list of
double_pendulum's robustness benchmark for n links, what each category changes, its pulses, the
common random numbers, the scores and the success test, and a tiny suite on real Pinocchio."""

from __future__ import annotations

import math

import numpy as np
import pytest

from underactuated import load_scenario
from underactuated.exceptions import ScenarioError, SimulationError
from underactuated.results import Result
from underactuated.robustness import categories as cats
from underactuated.robustness import suite as suite_module
from underactuated.robustness.categories import CATEGORIES, Protocol, model_parameters, pulse_parameters, runs
from underactuated.robustness.score import category_score, overall, scores, success
from underactuated.robustness.suite import robustness, torque_limit

ACRO = Protocol(n=2, active=(1,), N=5000, dt=0.002)  # the benchmark's acrobot: 10 s at 0.002 s


def _by(specs, category, parameter=None):
    return [s for s in specs if s.category == category and s.parameter == parameter]


# ---------------------------------------------------------------- the run list


def test_the_run_list_has_the_benchmarks_counts_for_two_and_three_links():
    specs = runs(ACRO)
    counts = {c: sum(s.category == c for s in specs) for c in CATEGORIES}
    assert counts == {
        "model": 210,
        "measurement_noise": 210,
        "u_noise": 210,
        "u_responsiveness": 21,
        "delay": 21,
        "perturbation": 50,
    }
    assert set(model_parameters(2)) == {"Ir", "m1r1", "I1", "b1", "cf1", "m2r2", "m2", "I2", "b2", "cf2"}
    three = runs(Protocol(n=3, active=(0, 2), N=10, dt=0.01), ["model"])
    names = model_parameters(3)
    assert len(names) == 15 and "m1" not in names and {"m2", "m3", "m3r3", "cf3"} <= set(names)
    assert len(three) == 15 * 21 and {s.parameter for s in three} == set(names)
    few = runs(Protocol(n=2, active=(1,), N=10, dt=0.01, levels=3, reps=2, perturbation_runs=4), ["u_noise", "delay"])
    assert [s.category for s in few] == ["u_noise"] * 6 + ["delay"] * 3


@pytest.mark.parametrize(
    "name, field, default, lo, hi",
    [
        ("m1r1", "lever", 1.0, 0.75, 1.25),
        ("m2r2", "lever", 1.0, 0.75, 1.25),
        ("I1", "inertia", 1.0, 0.75, 1.25),
        ("m2", "mass", 1.0, 0.75, 1.25),
        ("b2", "damping", 0.0, -0.1, 0.1),
        ("cf1", "coulomb", 0.0, -0.2, 0.2),
    ],
)
def test_a_model_run_changes_exactly_its_parameter(name, field, default, lo, hi):
    mine = _by(runs(ACRO, ["model"]), "model", name)
    link = int(name[-1]) - 1
    assert [s.level for s in mine] == list(range(21))
    for s in mine:
        assert s.value == pytest.approx(lo + (hi - lo) * s.level / 20, abs=1e-12)
        expected = np.full(2, default)
        expected[link] = s.value
        np.testing.assert_array_equal(getattr(s.change, field), expected)
        assert set(s.change.facts()) <= {field}  # nothing else set (a zero/one entry may be omitted)
        assert s.change.rotor == 0.0 and s.delay == 0 and s.rep == 0
        d = s.disturbance()
        assert d.velocity_noise is None and d.torque_noise is None and d.pulses is None and d.response == 1.0


def test_the_motor_inertia_and_the_other_categories_keep_the_nominal_plant():
    ir = _by(runs(ACRO, ["model"]), "model", "Ir")
    assert [s.change.rotor for s in ir] == pytest.approx(list(np.arange(21) * 1e-4 / 20), abs=1e-15)
    assert all(s.change.facts().keys() <= {"rotor"} for s in ir)
    others = [s for s in runs(ACRO) if s.category != "model"]
    assert all(s.change.facts() == {} for s in others)


def test_noise_is_gaussian_of_the_levels_sigma_and_torque_noise_spares_the_passive_joint():
    p = Protocol(n=3, active=(0, 2), N=4000, dt=0.002, levels=3, reps=2)
    for category, top in (("measurement_noise", 0.5), ("u_noise", 1.1)):
        specs = runs(p, [category])
        assert [s.value for s in specs] == pytest.approx([0, 0, top / 2, top / 2, top, top])
        for s in specs:
            d = s.disturbance()
            a = d.velocity_noise if category == "measurement_noise" else d.torque_noise
            other = d.torque_noise if category == "measurement_noise" else d.velocity_noise
            assert other is None and d.pulses is None and d.delay == 0
            assert a.shape == (4000, 3)
            noisy = [0, 1, 2] if category == "measurement_noise" else [0, 2]
            if category == "u_noise":
                assert np.all(a[:, 1] == 0.0)
            if s.value == 0:
                assert np.all(a == 0.0)
                continue
            for j in noisy:  # sd of a sample sd is sigma / sqrt(2N): ~1.1 %; 5 % is > 4 of them
                assert np.std(a[:, j]) == pytest.approx(s.value, rel=0.05)
                assert abs(np.mean(a[:, j])) < 4 * s.value / math.sqrt(4000)


def test_the_delay_is_truncated_as_the_benchmark_truncates_it():
    specs = runs(ACRO, ["delay"])
    assert [s.value for s in specs] == pytest.approx(list(np.arange(21) * 0.002), abs=1e-15)
    for s in specs:
        assert s.delay == int(s.value / 0.002) and s.disturbance().delay == s.delay
    # int(), not round(): at dt 0.01 the 0.006 s level is 0 steps (round would say 1), and at dt
    # 0.1 ms float division puts 0.022 s at 219.99999999999997, so 219 steps, as the benchmark gets
    coarse = runs(Protocol(n=2, active=(1,), N=10, dt=0.01), ["delay"])
    assert coarse[3].value == pytest.approx(0.006) and coarse[3].delay == 0
    assert [s.delay for s in coarse[::5]] == [0, 1, 2, 3, 4]  # 0, 0.01, ..., 0.04 s
    fine = runs(Protocol(n=2, active=(1,), N=10, dt=1e-4), ["delay"])
    assert fine[11].value == pytest.approx(0.022) and fine[11].delay == 219 and round(fine[11].value / 1e-4) == 220


def test_the_response_factor_is_the_levels_value():
    specs = runs(ACRO, ["u_responsiveness"])
    assert [s.disturbance().response for s in specs] == pytest.approx(list(np.linspace(0.1, 2.0, 21)))


# ---------------------------------------------------------------- pulses


def test_pulses_follow_the_benchmarks_generator():
    T = 10.0
    for seed in range(100):
        mu, sigma, a = pulse_parameters(np.random.default_rng(seed), 2, T)
        assert mu.shape == sigma.shape == a.shape == (2, 3)
        c = np.sort(mu.reshape(-1))
        assert c[0] >= 1.0 and np.all(np.diff(c) >= 1.0 - 1e-12) and c[-1] <= T - 1.0
        assert np.all((sigma >= 0.05) & (sigma <= 0.1))
        assert np.all((np.abs(a) >= 0.5) & (np.abs(a) <= 5.0))
    signs = np.concatenate([np.sign(pulse_parameters(np.random.default_rng(s), 2, T)[2]).ravel() for s in range(20)])
    assert {-1.0, 1.0} <= set(signs)


def test_a_perturbation_run_is_the_sum_of_its_gaussians_on_every_joint():
    p = Protocol(n=2, active=(1,), N=5000, dt=0.002, perturbation_runs=3, seed=7)
    specs = runs(p, ["perturbation"])
    assert [s.level for s in specs] == [0, 1, 2]
    s = specs[1]
    d = s.disturbance()
    assert d.pulses.shape == (5000, 2) and d.velocity_noise is None and d.torque_noise is None
    mu, sigma, a = pulse_parameters(np.random.default_rng(np.random.SeedSequence([7, 5, 1, 0])), 2, 10.0)
    for j in range(2):
        assert np.abs(d.pulses[:, j]).max() > 0.4  # the passive joint 0 is pushed too
        for k in (0, 1234, 2500, 4999):
            t = k * 0.002
            want = sum(a[j, i] * math.exp(-((t - mu[j, i]) ** 2) / (2 * sigma[j, i] ** 2)) for i in range(3))
            assert d.pulses[k, j] == pytest.approx(want, abs=1e-12)
        peak = int(round(mu[j, 0] / 0.002))
        assert abs(d.pulses[peak, j]) >= 0.5 * 0.99


def test_a_short_horizon_spaces_the_pulses_evenly():
    T, P = 0.2, 6
    mu, _, _ = pulse_parameters(np.random.default_rng(3), 2, T)
    np.testing.assert_allclose(np.sort(mu.ravel()), np.arange(1, P + 1) * T / (P + 1), atol=1e-12)
    c, d = cats.pulse_centres(np.random.default_rng(0), 10.0, 6)
    assert d == 1.0 and np.all(np.diff(c) >= 1.0)


# ---------------------------------------------------------------- common random numbers


def test_the_draws_depend_only_on_seed_category_level_and_rep():
    p = Protocol(n=2, active=(1,), N=200, dt=0.002, levels=3, reps=2, perturbation_runs=2, seed=11)

    def streams(protocol):
        out = {}
        for s in runs(protocol, ["measurement_noise", "u_noise", "perturbation"]):
            d = s.disturbance()
            out[(s.category, s.level, s.rep)] = next(
                x for x in (d.velocity_noise, d.torque_noise, d.pulses) if x is not None
            )
        return out

    a, b = streams(p), streams(p)
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    other = streams(Protocol(n=2, active=(1,), N=200, dt=0.002, levels=3, reps=2, perturbation_runs=2, seed=12))
    assert all(not np.array_equal(a[k], other[k]) for k in a if np.any(a[k]))
    # the exact stream: SeedSequence([seed, category number, level, rep]), scaled by sigma
    raw = np.random.default_rng(np.random.SeedSequence([11, 1, 2, 1])).standard_normal((200, 2))
    np.testing.assert_array_equal(a[("measurement_noise", 2, 1)], 0.5 * raw)
    assert not np.array_equal(a[("measurement_noise", 2, 0)], a[("measurement_noise", 2, 1)])
    assert not np.array_equal(a[("perturbation", 0, 0)], a[("perturbation", 1, 0)])


# ---------------------------------------------------------------- scores and the success test


def test_scores_are_computed_as_the_benchmark_computes_them():
    levels = np.array([0, 0, 0, 1, 1, 2, 2, 2])
    ok = np.array([1, 1, 0, 1, 0, 0, 0, 0], dtype=bool)  # 2/3, 1/2 (not > 0.5), 0/3
    assert category_score("u_noise", levels, ok) == pytest.approx(1 / 3)
    assert category_score("measurement_noise", levels, ok) == pytest.approx(1 / 3)
    assert category_score("delay", levels, ok) == pytest.approx(3 / 8)
    table = scores(["model"] * 4 + ["u_noise"] * 8, np.r_[0, 1, 2, 3, levels], np.r_[[1, 1, 1, 0], ok].astype(bool))
    assert table == pytest.approx({"model": 0.75, "u_noise": 1 / 3})
    assert list(table) == ["model", "u_noise"]
    assert overall(table) == pytest.approx((0.75 + 1 / 3) / 2)
    with pytest.raises(SimulationError, match="'noise'"):
        category_score("noise", levels, ok)
    with pytest.raises(SimulationError, match="at least one"):
        overall({})


def test_the_success_test_on_hand_made_final_states():
    goal = np.array([math.pi / 2, 0.0, 0.0, 0.0])
    up = goal[:2]
    final = np.array(
        [
            [*(up + [0.34, -0.34]), 0.99, -0.99],  # inside
            [*(up + [0.36, 0.0]), 0.0, 0.0],  # angle out
            [*(up + [0.0, 0.0]), 0.0, 1.01],  # velocity out
            [up[0] + 2 * math.pi + 0.1, -2 * math.pi, 0.0, 0.0],  # a full turn away: wrapped, inside
            [-up[0], 0.0, 0.0, 0.0],  # hanging
            [*up, 0.0, 0.0],  # at the goal, but diverged
        ]
    )
    diverged = np.array([0, 0, 0, 0, 0, 1], dtype=bool)
    got = success(final, goal, diverged, final_tolerance=0.35, rest_tolerance=1.0)
    assert got.tolist() == [True, False, False, True, False, False]
    clear = success(
        final, goal, diverged, final_tolerance=0.35, rest_tolerance=1.0, clearance=np.r_[1, 1, 1, -1e-3, 1, 1]
    )
    assert clear.tolist() == [True, False, False, False, False, False]
    dev = np.r_[0.02, 0, 0, 0.01, 0, 0]
    path = success(final, goal, diverged, final_tolerance=0.35, rest_tolerance=1.0, deviation=dev, path_tolerance=0.019)
    assert path.tolist() == [False, False, False, True, False, False]
    assert success(final, goal, diverged, final_tolerance=0.4, rest_tolerance=1.1).tolist()[:3] == [True, True, True]
    with pytest.raises(SimulationError, match="rest_tolerance"):
        success(final, goal, diverged, final_tolerance=0.35, rest_tolerance=0.0)


# ---------------------------------------------------------------- the suite on Pinocchio


@pytest.fixture(scope="module")
def resting():
    """An acrobot plan whose goal is its start (hanging at rest): only the disturbances move it."""
    sc = load_scenario("acrobot-swingup", T=0.2, segments=2, goal=[-math.pi / 2, 0.0, 0.0, 0.0])
    result = Result.from_genes(sc, np.zeros(2, dtype=int), np.full(sc.space.n_real, 0.5))
    return result


def test_a_tiny_suite_scores_what_its_rows_say(resting, monkeypatch):
    built = []
    real_plant = suite_module.plant
    monkeypatch.setattr(suite_module, "plant", lambda arm, change: built.append(change) or real_plant(arm, change))
    ctrl = resting.controller(hold=True)
    rep = robustness(
        resting.scenario, ctrl, levels=3, reps=2, perturbation_runs=2, seed=1, engine="pinocchio", duration=0.1
    )
    assert rep.engine == "pinocchio" and rep.settings["N"] == 50 and rep.settings["duration"] == pytest.approx(0.1)
    assert rep.counts() == {
        "model": 30,
        "measurement_noise": 6,
        "u_noise": 6,
        "u_responsiveness": 3,
        "delay": 3,
        "perturbation": 2,
    }
    assert len(built) == len({repr(sorted(c.facts().items())) for c in built})  # one Plant per distinct change
    assert rep.settings["final_tolerance"] == 0.35 and rep.settings["final_tolerance_from"] == "scenario"
    assert rep.settings["torque_limit"] == [0.0, 6.0]
    goal = np.array([-math.pi / 2, 0, 0, 0])
    for r in rep.rows:  # the success column is the test on the row's own final state
        if r["refused"] is not None:
            assert r["success"] is False and r["final"] is None and r["parameter"] in ("m1r1", "m2r2", "m2", "I2")
            continue
        x = np.array(r["final"])
        err = np.abs((x[:2] - goal[:2] + math.pi) % (2 * math.pi) - math.pi).max()
        assert r["success"] == (not r["diverged"] and err < 0.35 and np.abs(x[2:]).max() < 1.0)
    nominal = [r for r in rep.rows if r["category"] == "model" and r["value"] == 1.0 and r["refused"] is None]
    assert nominal and all(r["success"] for r in nominal)  # the equilibrium holds on its own model
    pushed = [r for r in rep.rows if r["category"] == "perturbation"]
    assert all(np.abs(np.array(r["final"]) - goal).max() > 1e-3 for r in pushed)  # the pulses move it
    for c, v in rep.scores.items():  # recomputed here from the rows, by the benchmark's rules
        mine = [r for r in rep.rows if r["category"] == c]
        if c in ("measurement_noise", "u_noise"):
            per = [np.mean([r["success"] for r in mine if r["level"] == k]) for k in range(3)]
            assert v == pytest.approx(sum(m > 0.5 for m in per) / 3)
        else:
            assert v == pytest.approx(np.mean([r["success"] for r in mine]))
    assert rep.overall == pytest.approx(np.mean(list(rep.scores.values())))


def test_overrides_and_categories(resting):
    ctrl = resting.controller(hold=True)
    rep = robustness(
        resting.scenario,
        ctrl,
        levels=2,
        categories=["delay", "u_responsiveness"],
        engine="pinocchio",
        duration=0.02,
        final_tolerance=1e-6,
        rest_tolerance=5.0,
    )
    assert list(rep.scores) == ["u_responsiveness", "delay"] and len(rep.rows) == 4
    assert rep.settings["final_tolerance"] == 1e-6 and rep.settings["final_tolerance_from"] == "argument"
    assert torque_limit(resting.scenario.runtime.task).tolist() == [0.0, 6.0]


@pytest.mark.parametrize(
    "kw, error, match",
    [
        ({"levels": 1}, SimulationError, "levels = 1"),
        ({"reps": 0}, SimulationError, "reps = 0"),
        ({"perturbation_runs": 2.5}, SimulationError, "perturbation_runs = 2.5"),
        ({"seed": -1}, SimulationError, "seed = -1"),
        ({"engine": "mujoco"}, SimulationError, "kernel, pinocchio"),
        ({"categories": ["model", "noise"]}, SimulationError, "'noise'"),
        ({"duration": 0.003}, ScenarioError, "multiple of the scenario's dt"),
        ({"duration": -1.0}, ScenarioError, "duration = -1.0"),
        ({"final_tolerance": 0.0}, SimulationError, "final_tolerance = 0.0"),
        ({"threads": 0}, SimulationError, "threads = 0"),
    ],
)
def test_bad_arguments_are_refused_before_any_run(resting, monkeypatch, kw, error, match):
    def no_run(*a, **k):
        raise AssertionError("a run started")

    monkeypatch.setattr(suite_module, "simulate", no_run)
    with pytest.raises(error, match=match):
        robustness(resting.scenario, resting.controller(hold=True), engine=kw.pop("engine", "pinocchio"), **kw)
