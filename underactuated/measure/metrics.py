"""A run's metrics and the cross-check of its answer between the search engine and the reference.

``result_metrics`` is the ``metrics`` object of ``result.json`` (from one engine's scores and
trajectory, with the dt/10 replay's outcome); ``cross_check`` compares the search engine's scores of
the best answer with the reference engine's; ``finite_or_null`` keeps result.json free of NaN and inf.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..robot.collision import COAL_BOX_TOLERANCE
from ..scenario import Scenario
from ..sim.objectives import Evaluation, ObjectiveSettings
from ..sim.simulate import Trajectory
from .replay import limit_violation, violations

#: Largest difference allowed between the search engine's and the reference engine's metrics of
#: the best sequence (relative above 1, absolute below: |a − b| / max(|a|, |b|, 1)).
CROSS_CHECK_TOLERANCE = 1e-9


#: The continuous scores compared by the cross-check: (metrics name, Evaluation or RawScores field).
_CONTINUOUS = (
    ("E", "E"),
    ("terminal_cost", "terminal"),
    ("objective", "objective"),
    ("fitness", "fitness"),
    ("min_clearance", "clearance"),
    ("max_path_deviation", "deviation"),
    ("final_error", "final_error"),
    ("final_q", "final_q"),
    ("final_qd", "final_v"),
)
#: The rollout's flags and counts, which must be equal.
_DISCRETE = ("stop", "diverged", "singular", "singular_events", "saturated_events")


def _value(ev: Evaluation, attr: str) -> np.ndarray:
    return np.asarray(getattr(ev.raw, attr) if hasattr(ev.raw, attr) else getattr(ev, attr), dtype=float)[0]


def cross_check(
    searched: Evaluation,
    reference: Evaluation,
    engine: str,
    reference_name: str,
    settings: ObjectiveSettings,
    *,
    box_obstacles: bool = False,
    same_engine: bool = False,
) -> dict[str, Any]:
    """Compare one sequence's scores from the search engine and the reference.

    Every continuous metric is compared by |a − b| / max(|a|, |b|, 1) (relative above 1,
    absolute below; the largest over a metric's entries; NaN counts as inf), against
    ``CROSS_CHECK_TOLERANCE``, except the clearance with box obstacles, which is held to coal's
    box accuracy (``collision.COAL_BOX_TOLERANCE``). The rollout's flags, stop step and event
    counts must be equal (else inf). When the rollout failed (diverged or singular) in both
    engines only those are checked: the numbers after a blow-up are reproduced by no two
    floating-point engines (``checked`` is then False).

    Returns:
        The ``cross_check`` object of ``result.json``: ``engine``, ``reference``,
        ``same_engine`` (the search engine is the reference: the check is trivial),
        ``tolerances`` and ``rel_diff`` per metric, ``max_rel_diff`` and ``worst`` (the metric
        furthest beyond or closest to its tolerance), ``checked``, ``agree`` and
        ``search_scores`` (the search engine's values; null where not finite or not part of
        the task).
    """
    search_scores: dict[str, Any] = {}
    diffs: dict[str, float] = {}
    tolerances: dict[str, float] = {}
    absent = {"min_clearance": not settings.has_obstacles, "max_path_deviation": not settings.has_path}
    for name, attr in _CONTINUOUS:
        if absent.get(name):  # not part of the task: null in the metrics too
            search_scores[name] = None
            continue
        a, b = _value(searched, attr), _value(reference, attr)
        search_scores[name] = a.tolist() if np.all(np.isfinite(a)) else None
        with np.errstate(invalid="ignore", over="ignore"):  # inf == inf agrees; NaN never does
            scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1.0)
            d = float(np.max(np.where(a == b, 0.0, np.abs(a - b) / scale)))
        diffs[name] = d if np.isfinite(d) else float("inf")
        tolerances[name] = COAL_BOX_TOLERANCE if name == "min_clearance" and box_obstacles else CROSS_CHECK_TOLERANCE
    both_failed = bool(searched.raw.failed[0] and reference.raw.failed[0])
    compared = [] if both_failed else list(diffs)
    for name in _DISCRETE:
        a, b = getattr(searched.raw, name)[0], getattr(reference.raw, name)[0]
        search_scores[name] = a.item()
        diffs[name] = 0.0 if a == b else float("inf")
        tolerances[name] = 0.0
        compared.append(name)
    worst = max(compared, key=lambda k: (diffs[k] > tolerances[k], diffs[k] / max(tolerances[k], 1e-300)))
    return {
        "engine": engine,
        "reference": reference_name,
        "same_engine": bool(same_engine),
        "checked": not both_failed,
        "agree": all(diffs[k] <= tolerances[k] for k in compared),
        "max_rel_diff": diffs[worst],
        "worst": worst,
        "tolerances": tolerances,
        "rel_diff": diffs,
        "search_scores": search_scores,
    }


def result_metrics(
    scenario: Scenario,
    genes: np.ndarray,
    ev: Evaluation,
    tr: Trajectory,
    wall: float,
    rollouts: int,
    diverged: int,
    backend: tuple[str, str] | None = None,
    replay: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``metrics`` object of ``result.json`` for the best sequence: its scores ``ev`` and
    its trajectory ``tr``, both from one engine; ``backend`` is (name, reason) of the engine
    that searched (default: the scenario's); ``replay`` the outcome of ``replay.replay_check``.

    ``feasible`` is true when the answer meets every tolerance of the task at dt (collision-free:
    clearance >= margin; on the path: deviation <= tolerance; within the final and rest
    tolerances; not failed), whatever the constraint handling (in penalty mode the GA's own
    notion, ``search_feasible``, ignores the first two), and its replay at dt/10 passes;
    ``infeasible_reasons`` says why not. ``peak_torque`` (N m per joint) stands beside the URDF's
    ``effort_limit``; ``effort_exceeded`` names the joints whose peak is above it.
    ``limit_violation`` is ``{"position": rad, "velocity": rad/s}``, the largest excess over the
    trajectory's samples of the scenario's joint limits (0 within them; null without ``limits``)."""
    name, reason = backend if backend is not None else (scenario.backend_used, scenario.backend_reason)
    reasons = violations(scenario, ev) + ([] if replay is None else list(replay["reasons"]))
    arm = scenario.arm
    peak = np.abs(tr.tau).max(axis=0)
    effort = np.asarray(arm.model.effortLimit, dtype=float)
    over = [arm.joint_names[j] for j in arm.active if peak[j] > effort[j]]
    clearance = float(ev.clearance[0]) if scenario.obstacles else None
    deviation = float(ev.deviation[0]) if scenario.path is not None else None
    return finite_or_null(
        {
            "final_q": tr.q[-1].tolist(),
            "final_qd": tr.v[-1].tolist(),
            "final_error": float(ev.final_error[0]),
            "fitness": float(ev.fitness[0]),
            "E": float(ev.E[0]),
            "min_clearance": clearance,
            "max_path_deviation": deviation,
            "switches": int(np.count_nonzero(np.diff(genes))),
            "peak_torque": peak.tolist(),
            "effort_limit": [float(x) if math.isfinite(x) else None for x in effort],
            "effort_exceeded": over,
            "limit_violation": limit_violation(ev.raw) if scenario.task.limits is not None else None,
            "wall_time_s": float(wall),
            "rollouts": int(rollouts),
            "diverged_fraction": float(diverged / rollouts) if rollouts else 0.0,
            "feasible": not reasons,
            "infeasible_reasons": reasons,
            "search_feasible": bool(ev.feasible[0]),
            "objective": float(ev.objective[0]),
            "terminal_cost": float(ev.terminal[0]),
            # a correctly rounded sum, not BLAS's dot, whose kernel (and last bit) depends on the CPU
            "final_velocity_norm": math.sqrt(math.fsum(float(x) * float(x) for x in tr.v[-1])),
            "final_velocity_max": float(np.abs(tr.v[-1]).max()),
            "singular_events": int(tr.singular_events),
            "diverged": bool(tr.diverged),
            "constraint": scenario.constraint,
            "backend": name,
            "backend_reason": reason,
            **({} if replay is None else {"replay": replay}),
        }
    )


def finite_or_null(metrics: dict[str, Any]) -> dict[str, Any]:
    """Metrics with every non-finite number (extreme settings can overflow one) as null, and
    their names under ``non_finite`` (result.json holds no NaN or inf; a finished run is kept)."""
    bad = []

    def clean(key: str, v: Any) -> Any:
        if isinstance(v, float) and not np.isfinite(v):
            bad.append(key)
            return None
        if isinstance(v, list):
            return [clean(key, x) for x in v]
        if isinstance(v, dict):
            return {k: clean(f"{key}.{k}", x) for k, x in v.items()}
        return v

    out = {k: clean(k, v) for k, v in metrics.items()}
    if bad:
        out["non_finite"] = sorted(set(bad))
    return out
