"""``optimize``: one search composed of its parts, the way pymoo composes ``minimize``.

limits and stop rules checked -> engine prepared -> ``ga.RunState`` (fresh or resumed) -> the GA
(``ga.run_ga``) -> the later stages (``stages.run_stages``) -> the best answer re-scored by the
reference engine, replayed at dt/10 (``replay``) and cross-checked (``metrics``) -> ``Result``.
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import EngineMismatch
from ..measure import cross_check, finite_or_null, measure
from ..results import Generation, Result
from ..scenario import Scenario
from ..sim.engines import Engine
from . import checkpoint
from .ga import RunState, run_ga
from .limits import MAX_MEMORY, MAX_RK4_STEPS, check_seed, check_work
from .progress import in_jupyter
from .stages import run_stages
from .stop import Signals, StopRules

log = logging.getLogger("underactuated.search")  # the CLI shows its info lines


def optimize(
    scenario: Scenario,
    seed: int | None = None,
    callback: Callable[[Generation], Any] | None = None,
    *,
    checkpoint_dir: str | Path | None = None,
    resume: bool = False,
    progress: bool | None = None,
    engine: Engine | None = None,
    limits: tuple[float, float] | None = (MAX_RK4_STEPS, MAX_MEMORY),
    time_limit: float | None = None,
    stagnation: int | None = None,
) -> Result:
    """Find the best switching sequence of ``scenario`` with pymoo's GA (then its later stages).

    The best sequence is then re-scored by the reference engine (pooled Pinocchio): every
    saved metric and the saved trajectory come from it (``metrics["metrics_engine"]``), and
    ``metrics["cross_check"]`` holds the search engine's own scores and the largest difference
    of each metric between the two; ``metrics["replay"]`` its replay at dt/10.

    Args:
        scenario: the task (``load_scenario``).
        seed: GA seed, an integer >= 0 (default: the scenario's).
        callback: called with each ``Generation`` line after it is done; returning ``True`` (or
            raising ``StopSearch``) ends the search there and the best so far is the result
            (``metrics["stopped"] = "callback"``); raising anything else stops the run (the
            last checkpoint stays on disk).
        time_limit: seconds of search (resumed time included) after which the GA ends at the
            generation in progress and the later stages are skipped (``"time_limit"``).
        stagnation: the GA ends when its best fitness has not improved for this many
            generations (``"stagnation"``); the later stages still run.
        checkpoint_dir: where ``checkpoint.json`` is written every ``checkpoint_every``
            generations and after every later stage (None: no checkpoints).
        resume: continue from ``checkpoint_dir/checkpoint.json``.
        progress: show a progress bar on stderr (default: when stderr is a terminal or this runs in
            a Jupyter kernel; otherwise a plain ``logging`` line every tenth of the run).
        engine: score with this engine (built from ``scenario.task``) instead of the
            scenario's own.
        limits: (RK4 steps, memory in bytes) a run may take (``work_estimate``), checked before
            any rollout; None: no limit.

    Raises:
        RunInterrupted: SIGINT or SIGTERM (a ``KeyboardInterrupt``; the checkpoint is written).
        EngineMismatch: the search engine and the reference disagree on the best sequence by
            more than ``CROSS_CHECK_TOLERANCE`` (its ``result`` attribute holds the run).
    """
    seed = scenario.seed if seed is None else check_seed(seed)  # the config's seed is checked
    rules = StopRules(callback, time_limit, stagnation)
    if limits is not None:
        check_work(scenario, *limits)
    ckpt = _checkpoint_file(scenario, checkpoint_dir)
    setup_start = time.perf_counter()
    engine, passed = _prepared(scenario, engine)
    setup = time.perf_counter() - setup_start
    run = RunState.begin(scenario, engine, seed, ckpt, resume)
    show = (sys.stderr.isatty() or in_jupyter()) if progress is None else progress
    with Signals() as signals:
        stopped = run_ga(run, rules, signals, show)
        assert run.stage_state is not None  # the GA has set up the later stages

        def halt() -> str | None:  # between stages: a callback that asked to stop, or the time limit
            return rules.reason(run.history, run.elapsed(), in_ga=False)

        run_stages(
            scenario,
            run.problem,
            run.stage_state,
            run.history,
            seed,
            signals,
            rules.see,
            run.save_checkpoint if ckpt is not None else None,
            ckpt,
            show,
            halt,
        )
        stopped = str(run.stage_state.get("stopped") or stopped)
    return _finish(run, engine, passed, stopped, setup)


def _checkpoint_file(scenario: Scenario, checkpoint_dir: str | Path | None) -> Path | None:
    if checkpoint_dir is not None:  # a checkpoint must be resumable in another process
        scenario.config.require_portable("a checkpoint (checkpoint_dir, resume)")
    return Path(checkpoint_dir) / checkpoint.FILE if checkpoint_dir is not None else None


def robust_metrics(engine: Any, scenario: Scenario, genes: np.ndarray, reals: np.ndarray | None) -> dict[str, Any]:
    """The robust search's figures of the best row beside the nominal metrics: its settings, the
    drawn plants, and per plant and as the measure E, the final error (rad) and, where the task
    has them, the clearance (m) and the path deviation (m); the rollouts run on the drawn plants."""
    from ..robustness.robust import aggregate

    s = engine.settings
    schedule = scenario.schedule(None if reals is None else reals[None, :], 1)
    per = engine.plant_scores(genes[None, :], schedule)
    out: dict[str, Any] = {**s.to_dict(), "plants": [{"parameter": p, "value": v} for p, v, _ in engine.draws]}
    keys = [("E", "max"), ("final_error", "max")]
    keys += [("clearance", "min")] if scenario.task.has_obstacles else []
    keys += [("deviation", "max")] if scenario.task.path_points is not None else []
    for key, worse in keys:
        out[key] = float(aggregate(per[key], s.measure, s.cvar_fraction, worse)[0])
        out[f"{key}_per_plant"] = [float(x) for x in per[key][0]]
    out["diverged_plants"] = int((per["diverged"][0] > 0.5).sum())
    out["rollouts"] = int(engine.rollouts)
    return finite_or_null(out)


def _prepared(scenario: Scenario, engine: Engine | None) -> tuple[Engine, bool]:
    """The search engine, compiled or loaded from numba's cache before the clock, and whether it
    was passed in (not the scenario's own); the log says which and why."""
    engine = scenario.engine_for(engine)
    passed = engine is not scenario.runtime.built_engine
    reason = "engine passed to optimize" if passed else scenario.backend_reason
    if not reason and engine.name == "compiled":
        reason = "the numba kernel, checked against Pinocchio and coal when built"
    log.info("backend: %s%s", engine.name, f" ({reason})" if reason else "")
    if engine.name == "compiled":
        from ..kernel.engine import compiled_cache_present

        if compiled_cache_present() is False:
            log.warning(
                "compiling the numba kernel: about a minute on 2 cores, once; later runs load it from the "
                "cache in about a second"
            )
    robust = scenario.search.robust
    if robust is not None:  # every candidate on plants drawn around the model (scenario.robust)
        from ..robustness.robust import RobustEngine

        engine = RobustEngine(scenario.task, engine, robust)
        log.info(
            "robust search: %d plants per candidate, measure %s (%s engine for the nominal scores)",
            robust.samples,
            robust.measure,
            engine.inner.name,
        )
    engine.warmup()
    return engine, passed


def _finish(run: RunState, engine: Engine, passed: bool, stopped: str, setup: float) -> Result:
    """The best row re-scored by the reference (metrics and trajectory), replayed at dt/10 and
    cross-checked against the search engine's own scores: the ``Result``."""
    scenario, state = run.scenario, run.stage_state
    assert state is not None
    genes = np.asarray(state["genes"], dtype=np.intp)
    reals = None if state["reals"] is None else np.asarray(state["reals"], dtype=float)
    from ..robustness.robust import RobustEngine

    robust_engine, engine = (engine, engine.inner) if isinstance(engine, RobustEngine) else (None, engine)
    searched = scenario.score(genes[None, :], engine, None if reals is None else reals[None, :])
    reference = scenario.runtime.reference
    answer = measure(
        scenario,
        genes,
        reals,
        searched_with=engine.name,
        backend=(engine.name, "engine passed to optimize") if passed else None,
        rollouts=run.problem.rollouts,
        diverged=run.problem.diverged,
        elapsed=run.elapsed,  # the re-scoring included, as the GA's own
    )
    ev, trajectory, metrics = answer.evaluation, answer.trajectory, dict(answer.metrics)
    measured = {k: metrics.pop(k) for k in ("metrics_engine", "schedule")}  # (result.json's key order as before)
    if stopped != "generations":  # (a run to its last generation has no such key: the paper's metrics)
        metrics["stopped"] = stopped
    metrics["setup_s"] = float(setup)  # backend construction and kernel compilation, not in wall_time_s
    metrics["metrics_engine"] = measured["metrics_engine"]
    metrics["stages"] = [dict(entry) for entry in state["log"]]
    metrics["schedule"] = measured["schedule"]
    boxes = any(o.shape == "box" for o in scenario.obstacles)
    check = cross_check(
        searched,
        ev,
        engine.name,
        reference.name,
        scenario.objective,
        box_obstacles=boxes,
        same_engine=engine is reference,
    )
    metrics["cross_check"] = finite_or_null(check)  # (a disagreement's inf as null: the run is saved to inspect)
    if robust_engine is not None:
        metrics["robust"] = robust_metrics(robust_engine, scenario, genes, reals)
    result = Result(scenario, run.seed, genes, float(ev.fitness[0]), metrics, trajectory, tuple(run.history), reals)
    if not check["agree"]:
        worst = check["worst"]
        raise EngineMismatch(
            f"the {engine.name} engine and the {reference.name} reference disagree on the best sequence: "
            f"{worst} differs by {check['max_rel_diff']:.3g} (allowed {check['tolerances'][worst]:g})",
            result,
        )
    return result
