"""The built-in scenarios at seeds 0 and 1 reproduce, bit for bit, the answers recorded from main
before the scoring seams were re-cut (tests/golden/builtins.json, written by
tests/golden/record.py): the same genes, history, trajectory bytes and metrics.

Before the re-cut, a run's E, fitness, objective, terminal cost, clearance, deviation and
feasibility came from the search engine (the compiled kernel) and the rest from the Pinocchio
trajectory. Now every saved metric comes from the reference engine and the search engine's own
values are kept in ``metrics["cross_check"]["search_scores"]``: each recorded number is compared
with the value computed by the same engine as before.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "golden"))
from record import SCENARIOS, SEEDS, record  # noqa: E402

GOLDEN = json.loads((Path(__file__).parent / "golden" / "builtins.json").read_text())
#: Metrics that came from the search engine when the golden file was recorded.
FROM_SEARCH_ENGINE = ("fitness", "E", "objective", "terminal_cost", "min_clearance", "max_path_deviation")
#: Metrics added since (not in the golden file).
NEW = (
    "metrics_engine",
    "cross_check",
    "search_feasible",
    "stages",
    "schedule",
    "final_velocity_max",
    "effort_limit",
    "effort_exceeded",
    "replay",
    "infeasible_reasons",
    "limit_violation",
)


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("name", SCENARIOS)
def test_builtin_answers_are_bit_identical(name, seed):
    want = GOLDEN[f"{name}/seed{seed}"]
    got = record(name, seed)
    assert got["genes"] == want["genes"]
    assert got["history"] == want["history"]
    assert got["trajectory"] == want["trajectory"]
    metrics = dict(got["metrics"])
    check = metrics.pop("cross_check")
    assert metrics.pop("metrics_engine") == "pinocchio"
    assert metrics.pop("search_feasible") == want["metrics"]["feasible"]  # the GA's notion, as before
    stages = metrics.pop("stages")  # the paper's search: the GA alone, on the paper's gains and segments
    assert [s["stage"] for s in stages] == ["ga"] and stages[0]["rollouts"] == want["metrics"]["rollouts"]
    schedule = metrics.pop("schedule")
    assert schedule["gains_mode"] == "fixed" and schedule["durations_mode"] == "equal"
    assert len(schedule["switching_times"]) == len(want["genes"]) - 1
    assert metrics.pop("final_velocity_max") == max(abs(v) for v in want["metrics"]["final_qd"])
    assert metrics.pop("effort_limit") == [10.0, 10.0, 0.0]  # the paper arm's URDF limits
    assert metrics.pop("effort_exceeded") == [
        f"joint{j + 1}" for j in (0, 1) if want["metrics"]["peak_torque"][j] > 10.0
    ]
    assert metrics.pop("limit_violation") is None  # the built-ins enforce no joint limits
    replay = metrics.pop("replay")  # the dt/10 replay agrees: the feasibility of the golden answers stands
    assert replay["passed"] and replay["final_q_difference"] < 1e-4
    assert (not metrics.pop("infeasible_reasons")) == want["metrics"]["feasible"]
    assert set(metrics) == set(want["metrics"])
    search = check["search_scores"]
    for key, value in want["metrics"].items():
        if key in FROM_SEARCH_ENGINE:
            assert search[key] == value, key  # the search engine's value, bit for bit
        else:
            assert metrics[key] == value, key  # the reference trajectory's value, bit for bit
    assert search["fitness"] == want["fitness"]
    # the reference engine's values agree with the search engine's to the cross-check tolerance
    assert check["agree"] and check["checked"] and check["max_rel_diff"] <= 1e-9
    for key in FROM_SEARCH_ENGINE:
        if want["metrics"][key] is not None:
            assert metrics[key] == pytest.approx(want["metrics"][key], rel=1e-9, abs=1e-9), key
