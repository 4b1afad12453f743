"""The closed-form benchmark peer (``underactuated.bench.peer``) against the compiled kernel.

The peer and ``CompiledEngine(task, reuse=False)`` compute the same mathematics with different
rounding (closed-form M, h and LDLᵀ against CRBA, RNEA and a generic LDLᵀ). Many random
switching sequences of ``paper-4.1-obstacle`` are chaotic (near-singular switches, a passive joint
that winds, divergence to 1e6): they amplify rounding differences of 1e-16 by up to ~1e15. So the
comparison is made against each row's own rounding sensitivity, measured with the peer alone: the
spread of its results when m3 is perturbed by ±1e-15 relative (a few ulps). Measured on 300
seeded K = 50 rows (and rows of K = 1, 13, 1000):

- flags agree exactly on every row: diverged, singular, the stop sample and the number of
  singular stages (about 45 % of random rows diverge and 30 % stop singular);
- each row's disagreement is at most 8x its sensitivity (asserted: ``FACTOR`` = 100 times, plus
  a floor ``FLOOR`` of a few ulps);
- on the rows whose sensitivity is below 1e-12 (193 of 300, among them 72 of the 76 full-length
  rows, 78 singular stops and 43 divergences): E within 5e-12 relative, clearance within 7e-13 m,
  final q within 7e-13 and final q̇ within 3e-12 relative to max(1, |·|) (asserted:
  ``WELL_TOLERANCE``); on the full-length rows E agrees within 4e-13. The ill-conditioned rest
  (mostly diverged rows) disagree by as much as their sensitivity allows (up to 0.3 relative in E
  for a row that blows up, 1e-10 m in clearance).

The comparison can fail: a peer with m3 off by 1e-9 relative (or 1 %) breaks it on every row (1e-12:
on 71 % of them).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from underactuated.exceptions import ScenarioError
from underactuated.kernel import CompiledEngine, planar_chain
from underactuated.scenario import load_scenario
from underactuated.sim.task import Task

#: The benchmark is the checkout's, not the wheel's: against an installed package these tests
#: skip, and CI runs them from the source tree (``python -m pytest tests/test_bench_peer.py``).
bench_peer = pytest.importorskip(
    "underactuated.bench.peer", reason="underactuated.bench is a source checkout's: run python -m pytest from it"
)
rates = pytest.importorskip("underactuated.bench.rates")

#: The compared quantities: name -> the scale a difference is measured in ("rel": relative to
#: max(1, |kernel value|) per row; "abs": absolute).
QUANTITIES = {
    "E": "rel",
    "terminal": "rel",
    "clearance": "abs",
    "final_error": "abs",
    "final_q": "rel",
    "final_v": "rel",
}
FLAGS = ("diverged", "singular", "stop", "singular_events")
#: Allowed disagreement: FACTOR x the row's rounding sensitivity + FLOOR (measured: <= 8x).
FACTOR = 100.0
FLOOR = {"E": 1e-13, "terminal": 1e-13, "clearance": 1e-14, "final_error": 1e-13, "final_q": 1e-13, "final_v": 1e-13}
#: Rows whose sensitivity is below WELL (every quantity) must agree within WELL_TOLERANCE.
WELL = 1e-12
WELL_TOLERANCE = {
    "E": 1e-10,
    "terminal": 1e-10,
    "clearance": 1e-12,
    "final_error": 1e-11,
    "final_q": 1e-11,
    "final_v": 1e-10,
}
PERTURBATION = 1e-15


@pytest.fixture(scope="module")
def task() -> Task:
    return load_scenario(bench_peer.SCENARIO).task


@pytest.fixture(scope="module")
def engine(task) -> CompiledEngine:
    return CompiledEngine(task, reuse=False)


@pytest.fixture(scope="module")
def peer(task) -> bench_peer.PeerModel:
    return bench_peer.peer_model(task)


def with_mass3(task: Task, factor: float) -> bench_peer.PeerModel:
    """The peer of ``task`` with link 3's mass multiplied by ``factor``."""
    chain = planar_chain(task.arm)
    mass = chain.mass.copy()
    mass[2] *= factor
    return bench_peer.peer_model(task, dataclasses.replace(chain, mass=mass))


def per_row(values: np.ndarray) -> np.ndarray:
    return np.abs(values) if values.ndim == 1 else np.abs(values).max(axis=1)


def differences(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per-row differences of a from b (``QUANTITIES``' scales)."""
    out = {}
    for name, scale in QUANTITIES.items():
        d = per_row(a[name] - b[name])
        out[name] = d / np.maximum(1.0, per_row(b[name])) if scale == "rel" else d
    return out


def as_dict(raw) -> dict[str, np.ndarray]:
    return {k: getattr(raw, k) for k in (*QUANTITIES, *FLAGS)}


def sensitivity(task: Task, peer_scores: dict[str, np.ndarray], genes: np.ndarray) -> dict[str, np.ndarray]:
    """Each row's spread under m3 · (1 ± PERTURBATION), per quantity."""
    sens = {name: np.zeros(len(genes)) for name in QUANTITIES}
    for sign in (1.0, -1.0):
        d = differences(with_mass3(task, 1.0 + sign * PERTURBATION).score(genes), peer_scores)
        for name in QUANTITIES:
            sens[name] = np.maximum(sens[name], d[name])
    return sens


def violations(diff: dict[str, np.ndarray], sens: dict[str, np.ndarray]) -> np.ndarray:
    """Rows where some quantity disagrees by more than FACTOR x sensitivity + FLOOR."""
    bad = np.zeros(len(diff["E"]), dtype=bool)
    for name in QUANTITIES:
        bad |= diff[name] > FACTOR * sens[name] + FLOOR[name]
    return bad


@pytest.fixture(scope="module")
def compared(task, engine, peer):
    """300 seeded random K = 50 rows, with both engines' scores and the rows' sensitivities."""
    genes = np.random.default_rng(20240605).integers(0, 3, (300, 50))
    genes[:3] = np.arange(3)[:, None]  # each law alone over the whole horizon
    mine = peer.score(genes)
    theirs = as_dict(engine.score(genes))
    return genes, mine, theirs, sensitivity(task, mine, genes)


def test_the_population_covers_every_outcome(compared):
    _, _, theirs, _ = compared
    full = theirs["stop"] == 1000
    assert full.sum() >= 30 and theirs["diverged"].sum() >= 30 and theirs["singular"].sum() >= 30


def test_flags_agree_exactly(compared):
    _, mine, theirs, _ = compared
    for name in FLAGS:
        assert np.array_equal(mine[name], theirs[name]), name


def test_scores_agree_within_each_rows_rounding_sensitivity(compared):
    _, mine, theirs, sens = compared
    diff = differences(mine, theirs)
    bad = violations(diff, sens)
    assert not bad.any(), {name: (diff[name][bad], sens[name][bad]) for name in QUANTITIES}


def test_well_conditioned_rows_agree_tightly(compared):
    _, mine, theirs, sens = compared
    well = np.all([sens[name] < WELL for name in QUANTITIES], axis=0)
    assert well.sum() >= 150  # measured 205 of 300
    assert theirs["diverged"][well].sum() >= 10 and theirs["singular"][well].sum() >= 10
    diff = differences(mine, theirs)
    for name in QUANTITIES:
        assert diff[name][well].max() <= WELL_TOLERANCE[name], (name, diff[name][well].max())


def test_a_stopped_rollout_is_frozen_at_its_last_valid_state(task, compared):
    _, mine, _, _ = compared
    e = np.concatenate([mine["final_q"], mine["final_v"]], axis=1) - task.goal
    cost = np.einsum("bi,i,bi->b", e, task.weights, e)  # sample N repeats the final state
    assert np.allclose(mine["terminal"], cost, rtol=1e-12, atol=0)
    assert (mine["stop"] < 1000).sum() >= 60


@pytest.mark.parametrize("K", [1, 13, 1000])
def test_other_segment_counts_agree(task, engine, peer, K):
    genes = np.random.default_rng(K).integers(0, 3, (40, K))
    mine, theirs = peer.score(genes), as_dict(engine.score(genes))
    for name in FLAGS:
        assert np.array_equal(mine[name], theirs[name]), name
    assert not violations(differences(mine, theirs), sensitivity(task, mine, genes)).any()


def test_a_wrong_mass_breaks_the_agreement(task, compared):
    genes, _, theirs, sens = compared
    for factor in (1.01, 1.0 + 1e-9):
        wrong = with_mass3(task, factor).score(genes)
        bad = violations(differences(wrong, theirs), sens)
        bad |= np.any([wrong[name] != theirs[name] for name in FLAGS], axis=0)
        assert bad.mean() > 0.9, (factor, bad.mean())


def test_a_wrong_obstacle_shifts_the_clearance_only(task, engine, peer):
    genes = np.zeros((1, 50), dtype=np.int64)
    moved = dataclasses.replace(peer, circles=peer.circles + np.array([[0.0, 0.0, 1e-6]]))
    a, b, raw = peer.score(genes), moved.score(genes), engine.score(genes)
    assert abs(a["clearance"][0] - raw.clearance[0]) < 1e-14
    assert b["clearance"][0] == pytest.approx(a["clearance"][0] - 1e-6, abs=1e-15)
    assert b["E"][0] == a["E"][0]


def test_threads_do_not_change_the_result(compared, peer):
    genes, mine, _, _ = compared
    one = peer.score(genes[:40], threads=1)
    for name in (*QUANTITIES, *FLAGS):
        assert np.array_equal(one[name], mine[name][:40]), name


def test_the_module_function_is_the_scenarios_peer(compared):
    genes, mine, _, _ = compared
    out = bench_peer.peer_score(genes[:5])
    assert out.keys() == set(bench_peer.KEYS)
    assert np.array_equal(out["E"], mine["E"][:5])
    assert bench_peer.peer_score(genes[0])["E"].shape == (1,)


@pytest.mark.parametrize("name", ["paper-4.1-free", "paper-4.2-tracking"])
def test_other_scenarios_are_refused(name):
    with pytest.raises(ScenarioError, match="paper-4.1-obstacle"):
        bench_peer.peer_model(load_scenario(name).task)


def test_other_policies_and_limits_are_refused(task):
    from underactuated.sim.controllers import partly_stable_controllers

    for kwargs in ({"singular_policy": "collocated"}, {"torque_limit": [1.0, 1.0, 0.0]}):
        family = partly_stable_controllers(task.arm, task.controllers.kp, task.controllers.kv, **kwargs)
        with pytest.raises(ScenarioError, match="paper-4.1-obstacle"):
            bench_peer.peer_model(dataclasses.replace(task, controllers=family))


def test_bad_genes_are_refused(peer):
    for genes in (np.full((2, 5), 3), np.zeros((2, 1001), dtype=np.int64), np.zeros((2, 5)), np.zeros((2, 0), int)):
        with pytest.raises(ScenarioError):
            peer.score(genes)


def test_side_by_side_measures_both_on_one_population():
    d = rates.side_by_side(B=8, repeat=1)
    assert d["B"] == 8 and d["kernel"] > 0 and d["peer"] > 0
    assert d["ratio"] == pytest.approx(d["kernel"] / d["peer"])
    assert d["max_abs_dE_rel"] < 1e-9
    assert rates.peer_rate(B=8, repeat=1) > 0
