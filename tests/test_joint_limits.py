"""Joint position and velocity limits (the scenario key ``limits``) against independent facts.

- a tight table on the paper's free task: the unconstrained GA answer leaves it (numpy, from the
  saved ``trajectory.npz``); scored under the limits that answer is infeasible and its reasons name
  the limits, at dt and at dt/10; the search under the limits finds an answer within them, and
  ``metrics.limit_violation`` is numpy's violation of the saved trajectory;
- ``"urdf"`` reads the URDF's lower, upper and velocity limits (against yourdfpy), absurd ones as none;
- bad values are one-line errors before any rollout (the CLI exits 2);
- ``backend = "auto"`` takes the Pinocchio reference, with the reason; ``"compiled"`` refuses;
- in the ``[oc]`` venv: the polish with limits keeps its replay within them, where the polish
  without them leaves them (skipped without crocoddyl, as tests/test_polish.py).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from underactuated import ArmSpec, Result, Scenario, load_scenario, optimize
from underactuated.exceptions import ScenarioError
from underactuated.robot.urdf import generate_urdf
from underactuated.scenario import ScenarioConfig, parse_overrides
from underactuated.scenario.runtime import make_engine
from underactuated.sim.engines import PinocchioEngine

#: A short version of the paper's free task (q: 0 -> 1 rad in 2 s), and limits its GA answer leaves.
SHORT = dict(T=2.0, segments=10, population=20, generations=8)
TABLE = {"lower": [-0.5] * 3, "upper": [1.3] * 3, "velocity": [3.0] * 3}
REASON = "the compiled kernel does not model joint limits"


def violation(q: np.ndarray, v: np.ndarray, table: dict) -> tuple[float, float]:
    """max(q − upper, lower − q, 0) and max(|v| − velocity, 0) over samples and joints: numpy, by hand."""
    n = q.shape[1]
    lower = np.array(table.get("lower", [-np.inf] * n), dtype=float)
    upper = np.array(table.get("upper", [np.inf] * n), dtype=float)
    vel = np.array(table.get("velocity", [np.inf] * n), dtype=float)
    pos = max(0.0, float(np.max(q - upper)), float(np.max(lower - q)))
    return pos, max(0.0, float(np.max(np.abs(v) - vel)))


def saved_trajectory(result: Result, folder) -> tuple[np.ndarray, np.ndarray, dict]:
    result.save(folder)
    with np.load(folder / "trajectory.npz") as data:
        q, v = data["q"], data["v"]
    return q, v, json.loads((folder / "result.json").read_text())


@pytest.fixture(scope="module")
def free():
    """The unconstrained answer (the compiled kernel, as today)."""
    return optimize(load_scenario("paper-4.1-free", **SHORT), seed=0, progress=False)


def test_the_unconstrained_answer_leaves_the_limits_and_is_infeasible_under_them(free, tmp_path):
    q, v, saved = saved_trajectory(free, tmp_path / "free")
    pos, vel = violation(q, v, TABLE)
    assert pos > 0.05  # it does leave them (q3 to ~1.42 rad > 1.3): the test below means something
    assert saved["metrics"]["limit_violation"] is None and saved["metrics"]["feasible"]  # not enforced by default
    limited = load_scenario("paper-4.1-free", **SHORT, limits=TABLE)
    assert "limits" in limited.objective.columns
    scored = Result.from_genes(limited, free.genes)
    q2, v2, saved2 = saved_trajectory(scored, tmp_path / "scored")
    np.testing.assert_array_equal(q2, q)  # the same motion
    m = saved2["metrics"]
    assert m["limit_violation"]["position"] == pytest.approx(pos, rel=1e-12, abs=1e-15)
    assert m["limit_violation"]["velocity"] == pytest.approx(vel, rel=1e-12, abs=1e-15)
    assert not m["feasible"] and not m["search_feasible"]
    assert any(r.startswith("joint limits exceeded: position limits by") for r in m["infeasible_reasons"])
    assert any(r.startswith("at dt/10: joint limits exceeded") for r in m["infeasible_reasons"])
    assert m["replay"]["at_fine_dt"]["limit_violation"]["position"] >= pos - 1e-3  # finer samples see as much
    assert saved2["config"]["limits"] == TABLE  # recorded, and read back
    back = Result.load(tmp_path / "scored")
    assert back.scenario.task.limits is not None and back.scenario.config.limits == limited.config.limits


@pytest.mark.slow  # a GA on the Pinocchio reference (~10 s)
def test_the_search_under_limits_respects_them(free, tmp_path):
    limited = load_scenario("paper-4.1-free", **SHORT, limits=TABLE)
    res = optimize(limited, seed=0, progress=False)
    q, v, saved = saved_trajectory(res, tmp_path / "limited")
    m = saved["metrics"]
    pos, vel = violation(q, v, TABLE)
    assert m["backend"] == "pinocchio" and m["backend_reason"] == REASON
    assert m["limit_violation"] == {
        "position": pytest.approx(pos, abs=1e-15),
        "velocity": pytest.approx(vel, abs=1e-15),
    }
    if m["feasible"]:
        assert pos <= 0 and vel <= 0
    if pos > 0 or vel > 0:
        assert not m["feasible"] and any("joint limits exceeded" in r for r in m["infeasible_reasons"])
    assert m["feasible"]  # at this seed the GA finds an answer within them (the unconstrained one is not)
    assert res.genes.tolist() != free.genes.tolist()


def test_penalty_mode_keeps_limits_a_constraint():
    sc = load_scenario("paper-4.1-free", T=1.0, segments=5, constraint="penalty", limits=TABLE)
    assert sc.objective.columns == ("failed", "limits")
    plain = load_scenario("paper-4.1-free", T=1.0, segments=5, constraint="penalty")
    assert plain.objective.columns == ("failed",)  # unchanged without limits


# ------------------------------------------------------------------------------ "urdf"
def test_urdf_reads_the_urdf_limits(tmp_path):
    yourdfpy = pytest.importorskip("yourdfpy")
    spec = ArmSpec.uniform(3, passive=[2], lower=[-1.0, -2.0, -0.5], upper=[1.5, 2.5, 3.0], velocity=[4.0, 6.0, 9.0])
    text = generate_urdf(spec)
    # joint3 without position limits: absurd bounds are none
    marker = 'lower="-0.5" upper="3.0"'
    assert marker in text
    path = tmp_path / "arm.urdf"
    path.write_text(text.replace(marker, 'lower="-1e12" upper="1e12"'))
    robot = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    joints = [robot.joint_map[f"joint{i + 1}"].limit for i in range(3)]
    sc = Scenario(robot=str(path), x0=[0.0] * 6, goal=[0.5, 0.5, 0.5, 0, 0, 0], weights=[1.0] * 6, limits="urdf")
    lim = sc.task.limits
    assert lim.lower.tolist()[:2] == [j.lower for j in joints[:2]] == [-1.0, -2.0]
    assert lim.upper.tolist()[:2] == [j.upper for j in joints[:2]] == [1.5, 2.5]
    assert joints[2].lower == -1e12 and lim.lower[2] == -math.inf and lim.upper[2] == math.inf
    assert lim.velocity.tolist() == [j.velocity for j in joints] == [4.0, 6.0, 9.0]
    assert sc.runtime.engine_reason == REASON


# ------------------------------------------------------------------------------ bad values
BAD = [
    ({"upper": [1.0, 1.0]}, "limits.upper has 2 entries; the 3-joint arm"),
    ({"lower": [0.5, 0.0, 0.0], "upper": [0.2, 1.0, 1.0]}, "joint 0 has lower 0.5 > upper 0.2"),
    ({"velocity": [1.0, -2.0, 1.0]}, "limits.velocity has the entry -2.0: a velocity limit must be > 0"),
    ({"upper": ["1", 1.0, 1.0]}, "limits.upper has the entry '1': each must be a number"),
    ("urd", "limits = 'urd'; allowed: absent"),
    ({"uper": [1.0] * 3}, "unknown limits keys ['uper']"),
    ({"upper": 1.0}, "limits.upper = 1.0: must be a list"),
    ({"lower": [0.1, -1.0, -1.0]}, "x0 is outside the joint limits"),
    ({"upper": [1e5, 1.0, 1.0]}, "within ±10000"),
    ({"lower": [-1.0] * 3, "upper": [1.0] * 2}, "the lists have different lengths"),
    ({}, "empty table"),
]


@pytest.mark.parametrize("value, message", BAD)
def test_bad_limits_are_one_line_errors_before_any_rollout(value, message, monkeypatch):
    def no_rollout(*args, **kwargs):  # pragma: no cover - must not be reached
        raise AssertionError("a rollout ran before the limits were checked")

    monkeypatch.setattr(PinocchioEngine, "rollouts", no_rollout)
    with pytest.raises(ScenarioError) as info:
        load_scenario("paper-4.1-free", limits=value)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_the_cli_refuses_bad_limits_with_exit_2(tmp_path, capsys):
    from underactuated.cli import main

    for value, message in (
        ("{velocity=[1.0, -1.0, 1.0]}", "a velocity limit must be > 0 rad/s"),
        ("{upper=[1.0, 1.0]}", "limits.upper has 2 entries; the 3-joint arm"),
        ('"urd"', "limits = 'urd'; allowed: absent (none), 'urdf'"),
    ):
        rc = main(["run", "paper-4.1-free", "--out", str(tmp_path / "run"), "--set", f"limits={value}", "--quiet"])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and message in err, err
        assert not (tmp_path / "run" / "result.json").exists()


def test_limits_from_toml_and_overrides(tmp_path):
    assert parse_overrides(["limits=urdf"]) == {"limits": "urdf"}
    assert parse_overrides(["limits={upper=[1, inf, 2]}"]) == {"limits": {"upper": [1, math.inf, 2]}}
    path = tmp_path / "s.toml"
    path.write_text(
        'robot = "paper-3r"\nx0 = [0, 0, 0, 0, 0, 0]\ngoal = [1, 1, 1, 0, 0, 0]\nweights = [1, 1, 1, 1, 1, 1]\n'
        "[limits]\nupper = [1.5, inf, 2.0]\nvelocity = [5, 5, 5]\n"
    )
    sc = load_scenario(path)
    assert sc.task.limits.upper.tolist() == [1.5, math.inf, 2.0] and sc.task.limits.lower.tolist() == [-math.inf] * 3
    data = sc.config.to_dict()
    assert data["limits"] == {"upper": [1.5, None, 2.0], "velocity": [5.0, 5.0, 5.0]}  # JSON-safe: null is none
    assert ScenarioConfig.from_dict(json.loads(json.dumps(data, allow_nan=False))) == sc.config
    assert "limits" not in load_scenario("paper-4.1-free").config.to_dict()  # unchanged configs without limits


# ------------------------------------------------------------------------------ engines
def test_auto_takes_the_reference_and_compiled_refuses():
    sc = load_scenario("paper-4.1-free", T=1.0, segments=5, limits=TABLE)
    assert isinstance(sc.runtime.engine, PinocchioEngine) and sc.runtime.engine_reason == REASON
    engine, reason = make_engine(sc.task, "auto")
    assert isinstance(engine, PinocchioEngine) and reason == REASON
    with pytest.raises(ScenarioError, match="backend = 'compiled' is not available: the compiled kernel does not"):
        make_engine(sc.task, "compiled")
    compiled = load_scenario("paper-4.1-free", T=1.0, segments=5, limits="urdf", backend="compiled")
    with pytest.raises(ScenarioError, match=REASON):
        optimize(compiled, seed=0, progress=False)
    assert make_engine(load_scenario("paper-4.1-free", T=1.0, segments=5).task, "auto")[1] == ""  # as before


# ------------------------------------------------------------------------------ the polish
def test_the_polish_with_limits_stays_within_them():
    import os

    from underactuated import oc as P

    try:
        P.require_crocoddyl()
    except P.PolishUnavailable as exc:
        if os.environ.get("UNDERACTUATED_REQUIRE_OC"):  # CI's venv with the extra: a skip would hide a broken install
            raise
        pytest.skip(str(exc))
    short = dict(T=1.0, segments=5, population=8, generations=2, backend="pinocchio")
    table = {"upper": [1.5] * 3, "velocity": [10.0] * 3}
    result = optimize(load_scenario("paper-4.1-free", **short), seed=0, progress=False)
    free = P.polish(result)
    assert free.metrics["limit_violation"] is None
    pos, vel = violation(free.q, free.v, table)
    assert pos > 0.3 and vel > 1.0  # the polish without limits leaves them (q2 to ~2.3 rad, |q̇2| ~15 rad/s)
    limited = Result.from_genes(load_scenario("paper-4.1-free", **short, limits=table), result.genes)
    assert violation(limited.trajectory.q, limited.trajectory.v, table) == (0.0, 0.0)  # the warm start is within
    polished = P.polish(limited)
    m = polished.metrics
    pos, vel = violation(polished.q, polished.v, table)
    tol = 1e-3  # the barrier starts limit_buffer = 1e-3 inside; a quadratic barrier may end a little beyond
    assert pos <= tol and vel <= tol
    assert m["limit_violation"] == {
        "position": pytest.approx(pos, abs=1e-12),
        "velocity": pytest.approx(vel, abs=1e-12),
    }
    assert m["fine"]["limit_violation"]["position"] <= tol and m["fine"]["limit_violation"]["velocity"] <= tol
    assert m["final_error"] < 1e-3 and m["feasible"]
