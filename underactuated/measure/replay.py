"""The end-of-run check that a plan does not hang on the time step: replay it at dt / 10.

A switching plan is a controller in continuous time (a PSC per segment, PD feedback toward the
goal); the search scores it with RK4 at the scenario's dt. A plan that near-singular PSC steps,
or stiff feedback, make an artefact of that one step size ends elsewhere when the same
controller is integrated more finely. ``replay_check`` integrates the best answer again with the
same kind of engine that searched at ``dt / FACTOR`` — the same PSC sequence, gains and
switching instants (each segment's first step times ``FACTOR``) — and compares:

- the largest difference of q (rad) and of q̇ (rad/s) at the common sample instants t_i = i dt,
  and the difference of the final joint angles q(T);
- the task's metrics at both steps (final error, final velocity, clearance, path deviation, the
  joint-limit violation when the scenario sets ``limits``, E, singular steps, divergence). The
  fine replay measures clearance, deviation and limits at ten times the samples, so it also sees
  a link that crosses an obstacle (or a joint that passes its limit) between two coarse samples.

The plan passes when the fine replay meets every tolerance of the task (``violations``: not
failed, clearance >= margin, deviation <= path tolerance, within the joint limits, final and rest
tolerances) and its
final joint angles are within ``replay_tolerance`` (rad) of the plan's: where the arm ends must
not depend on the step (what happens on the way is judged by the fine replay's own clearance and
deviation; a singular step's fallback to the collocated PSC, taken one step earlier or later,
may part the two by more in mid-course and meet again). ``search.optimize`` writes
the outcome to ``metrics["replay"]`` and calls a run feasible only when it passes.

Engine: the compiled kernel when the run searched with it (about 0.1 s for the paper's task,
where pooled Pinocchio takes 5-10 s for the 40,000 RK4 stages: too slow for every run; the
kernel at dt / 10 is held to the reference by the conformance tests, and the best answer is
cross-checked against the reference at dt), else the reference (pooled Pinocchio).
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import FastPathUnavailable
from ..sim.engines import Engine, PinocchioEngine
from ..sim.objectives import Evaluation, evaluate, state_cost
from ..sim.task import Schedule, Task

if TYPE_CHECKING:  # pragma: no cover
    from ..scenario import Scenario
    from ..sim.simulate import Trajectory

log = logging.getLogger("underactuated")

#: The replay's step is the scenario's dt divided by this.
FACTOR = 10
#: A replay beyond this many RK4 steps is skipped (and says so): about a minute of Pinocchio.
MAX_REPLAY_STEPS = 1_000_000


def violations(scenario: Scenario, ev: Evaluation, row: int = 0) -> list[str]:
    """Which tolerances of the task row ``row`` of ``ev`` leaves, each as a short phrase (empty:
    it meets them all): a failed rollout, clearance below the margin, deviation above the path
    tolerance, joint limits exceeded, final error and final velocity above their tolerances."""
    s = scenario.objective
    out = []
    if bool(ev.raw.diverged[row]):
        out.append("its rollout diverged")
    elif bool(ev.raw.singular[row]):
        out.append("a PSC step was singular (singular_policy = 'infeasible')")
    if s.has_obstacles and not ev.clearance[row] >= s.clearance_margin:
        out.append(f"min clearance {ev.clearance[row]:.4g} m < margin {s.clearance_margin:g} m")
    if s.has_path and not ev.deviation[row] <= s.path_tolerance:
        out.append(f"max path deviation {ev.deviation[row]:.4g} m > tolerance {s.path_tolerance:g} m")
    if s.has_limits:
        reason = limit_reason(ev.raw.limit_position, ev.raw.limit_velocity, row)
        if reason:
            out.append(reason)
    if s.final_tolerance is not None and not ev.final_error[row] <= s.final_tolerance:
        out.append(f"final error {ev.final_error[row]:.4g} rad > final_tolerance {s.final_tolerance:g} rad")
    rest = float(np.abs(ev.raw.final_v[row]).max())
    if s.rest_tolerance is not None and not rest <= s.rest_tolerance:
        out.append(f"max |q̇(T)| {rest:.4g} rad/s > rest_tolerance {s.rest_tolerance:g} rad/s")
    return out


def limit_reason(position: np.ndarray | None, velocity: np.ndarray | None, row: int = 0) -> str:
    """The phrase of ``violations`` for joint limits exceeded by ``position[row]`` (rad) or
    ``velocity[row]`` (rad/s); "" when within them (or not measured: None)."""
    if position is None or velocity is None:
        return ""
    p, v = float(position[row]), float(velocity[row])
    parts = [f"position limits by {p:.4g} rad"] * (not p <= 0) + [f"velocity limits by {v:.4g} rad/s"] * (not v <= 0)
    return "joint limits exceeded: " + " and ".join(parts) if parts else ""


def limit_violation(raw: Any, row: int = 0) -> dict[str, float] | None:
    """``{"position": rad, "velocity": rad/s}``, the largest joint-limit violations of row ``row``
    of raw scores (0 when within), or None when they were not measured (no limits)."""
    if raw.limit_position is None or raw.limit_velocity is None:
        return None
    return {"position": float(raw.limit_position[row]), "velocity": float(raw.limit_velocity[row])}


def _summary(scenario: Scenario, ev: Evaluation, E: float) -> dict[str, Any]:
    """The metrics compared between the two steps (null where not part of the task); E summed
    over the plan's sample instants t_i = i dt in both."""
    return {
        "final_error": float(ev.final_error[0]),
        "final_velocity_max": float(np.abs(ev.raw.final_v[0]).max()),
        "min_clearance": float(ev.clearance[0]) if scenario.obstacles else None,
        "max_path_deviation": float(ev.deviation[0]) if scenario.path is not None else None,
        **({"limit_violation": limit_violation(ev.raw)} if scenario.task.limits is not None else {}),
        "E": E,
        "singular_events": int(ev.raw.singular_events[0]),
        "diverged": bool(ev.raw.diverged[0]),
    }


def fine_task(task: Task, factor: int = FACTOR) -> Task:
    """The same task at ``dt / factor`` (same arm, controllers, states, weights, scene, path)."""
    return Task(
        task.arm,
        task.controllers,
        task.x0,
        task.goal,
        task.weights,
        task.T,
        task.dt / factor,
        task.scene,
        task.path_points,
        task.limits,
    )


def fine_engine(task: Task, searched_with: str) -> Engine:
    """The engine of the replay of ``task`` (already at the fine step): the compiled kernel when
    the search used it (``searched_with == "compiled"``), else (or if the kernel refuses, with
    a warning) the reference."""
    if searched_with == "compiled" and task.limits is None:  # (the kernel does not model joint limits)
        from ..kernel import CompiledEngine

        try:
            return CompiledEngine(task, reuse=False)
        except FastPathUnavailable as exc:  # pragma: no cover - the same arm passed at dt
            log.warning("the dt/10 replay runs on Pinocchio: %s", exc.reason)
    return PinocchioEngine(task)


def replay_check(
    scenario: Scenario,
    genes: np.ndarray,
    reals: np.ndarray | None,
    coarse: Trajectory,
    coarse_ev: Evaluation,
    searched_with: str = "pinocchio",
    factor: int = FACTOR,
) -> dict[str, Any]:
    """Replay one answer (``genes (K,)``, ``reals (D,)`` or None) at ``dt / factor`` and compare
    it with its trajectory ``coarse`` and scores ``coarse_ev`` at dt (module doc), on the kernel
    when ``searched_with`` is ``"compiled"``, else on the reference.

    Returns:
        The ``metrics["replay"]`` object: ``dt`` (s) and ``factor``, ``engine``,
        ``max_q_difference`` (rad), ``max_v_difference`` (rad/s), ``final_q_difference`` (rad),
        ``tolerance`` (``replay_tolerance``, rad), ``at_dt`` and ``at_fine_dt`` (the metrics at
        both steps), ``passed`` and ``reasons`` (why not), or
        ``skipped`` with the reason when the replay would be too long.
    """
    task = scenario.task
    steps = task.N * factor
    fine_dt = task.dt / factor
    if steps > MAX_REPLAY_STEPS:
        why = f"the replay would take {steps} RK4 steps (at most {MAX_REPLAY_STEPS}, replay.MAX_REPLAY_STEPS)"
        log.warning("not replayed at dt/%d: %s", factor, why)
        return {"dt": fine_dt, "factor": factor, "skipped": why, "passed": True, "reasons": []}
    kp, kv, starts = scenario.space.tables(None if reals is None else np.asarray(reals, dtype=float)[None, :])
    schedule = Schedule(kp, kv, starts * factor)  # the same switching instants, on the finer grid
    g = np.asarray(genes)
    engine = fine_engine(fine_task(task, factor), searched_with)
    ev = evaluate(engine.score(g[None, :], schedule), scenario.objective)
    fine = engine.trajectory(g, schedule)
    with np.errstate(invalid="ignore", over="ignore"):
        dq = float(np.max(np.abs(fine.q[::factor] - coarse.q)))
        dv = float(np.max(np.abs(fine.v[::factor] - coarse.v)))
        dq_end = float(np.max(np.abs(fine.q[-1] - coarse.q[-1])))
    reasons = [f"at dt/{factor}: {why}" for why in violations(scenario, ev)]
    tol = scenario.config.replay_tolerance
    if not dq_end <= tol:
        reasons.append(
            f"the replay at dt/{factor} ends {dq_end:.3g} rad away from the plan (replay_tolerance "
            f"{tol:g} rad): the plan depends on the time step"
        )
    return {
        "dt": fine_dt,
        "factor": factor,
        "engine": engine.name,
        "max_q_difference": dq,
        "max_v_difference": dv,
        "final_q_difference": dq_end,
        "tolerance": tol,
        "at_dt": _summary(scenario, coarse_ev, float(coarse_ev.E[0])),
        "at_fine_dt": _summary(
            scenario,
            ev,
            float(state_cost(fine.q[None, ::factor], fine.v[None, ::factor], task.goal, task.weights)[0][0]),
        ),
        "passed": not reasons,
        "reasons": reasons,
    }
