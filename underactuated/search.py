"""The search of the switching sequence: pymoo's GA, then the stages of ``stages``.

Genes are categorical PSC indices: the initial population is uniform over the C(n, m)
categories, crossover is uniform (each gene copied from one parent, never averaged) and
mutation resets a gene to a different category with probability ``mutation`` (default 1/K).
pymoo's GA ranks by constraint violation first, then by objective (feasibility first), with
tournament selection on the same rule, elitist survival and duplicate elimination. The whole
population of a generation is scored by one batched call. One integer seed gives one result.

With real genes beside the sequence (``space``: gains, switching instants) the GA is
mixed-variable (``stages.MixedSampling`` / ``MixedCrossover`` / ``MixedMutation``), and the
stages after it (``search.stages``: ``"cmaes"`` on the real genes, ``"polish"`` of the sequence)
each start from the best row so far; each stage's random numbers come from its own seed drawn
from the run's (``numpy.random.SeedSequence([seed, stage index])``). Without real genes and with
the GA alone (the default) this is the paper's search, bit for bit.

Checkpoints: every ``checkpoint_every`` generations the GA's state (population, random state,
history) is written as data to ``checkpoint.json`` in the run directory (``checkpoint``);
``optimize(..., resume=True)`` validates it against the run and continues from it to the same
final result as an uninterrupted run. SIGINT (Ctrl-C) and SIGTERM finish the generation in
progress, write a checkpoint and raise ``RunInterrupted``; a second signal stops at once. After
the GA a checkpoint is written at the end of every stage; a stage interrupted part way is run
again from its start on ``--resume`` (each is deterministic, so the result is the same).
"""

from __future__ import annotations

import logging
import math
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pymoo.algorithms.soo.nonconvex.ga import GA, comp_by_cv_and_fitness
from pymoo.core.mutation import Mutation
from pymoo.core.problem import Problem
from pymoo.operators.crossover.ux import UniformCrossover
from pymoo.operators.sampling.rnd import IntegerRandomSampling
from pymoo.operators.selection.tournament import TournamentSelection

from . import checkpoint, stages
from .collision import COAL_BOX_TOLERANCE
from .engines import Engine
from .exceptions import EngineMismatch, RunInterrupted, UnderactuatedError
from .objectives import Evaluation, ObjectiveSettings, evaluate
from .replay import replay_check, violations
from .results import Generation, Result
from .scenario import Scenario
from .simulate import Trajectory

log = logging.getLogger(__name__)  # "underactuated.search": the CLI shows its info lines

#: Largest difference allowed between the search engine's and the reference engine's metrics of
#: the best sequence (relative above 1, absolute below: |a − b| / max(|a|, |b|, 1)).
CROSS_CHECK_TOLERANCE = 1e-9


class CategoricalMutation(Mutation):
    """Each gene, with probability ``prob_var``, becomes a uniformly drawn *other* category."""

    def __init__(self, n_categories: int, prob_var: float):
        super().__init__(prob=1.0)
        self.n_categories, self.rate = int(n_categories), float(prob_var)

    def _do(self, problem, X, random_state=None, **kwargs):
        X = np.asarray(X).copy()
        if self.n_categories < 2:
            return X
        hit = random_state.random(X.shape) < self.rate
        shift = random_state.integers(1, self.n_categories, size=X.shape)
        X[hit] = (X[hit] + shift[hit]) % self.n_categories
        return X


class SwitchingProblem(Problem):
    """pymoo problem: K integer genes in 0..C−1 (then the D real genes in [0, 1] of
    ``scenario.space``, if any), objective F, inequality constraints G ≤ 0."""

    def __init__(self, scenario: Scenario, engine: Engine):
        self.scenario, self.engine = scenario, engine
        self.rollouts = 0
        self.diverged = 0
        K, D = scenario.segments, scenario.space.n_ga_real
        if D == 0:
            bounds = {"xl": 0, "xu": scenario.n_psc - 1, "vtype": int}
        else:
            bounds = {"xl": np.zeros(K + D), "xu": np.r_[np.full(K, scenario.n_psc - 1.0), np.ones(D)],
                      "vtype": float}
        super().__init__(n_var=K + D, n_obj=1, n_ieq_constr=scenario.objective.n_constraints, **bounds)

    def score(self, genes: np.ndarray, reals: np.ndarray | None) -> Evaluation:
        """Score rows (``stages.Scorer``), counting rollouts and divergences; ``reals=None`` in a
        space with real genes is the paper's path (the GA of ``search.ga_reals = false``)."""
        if reals is None and self.scenario.space.n_real:
            ev = evaluate(self.engine.score(self.scenario.check_genes(genes)), self.scenario.objective)
        else:
            ev = self.scenario.score(genes, self.engine, reals)
        self.rollouts += len(genes)
        self.diverged += int(ev.diverged.sum())
        return ev

    def split(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """A GA row (or rows) as (genes (·, K) int, reals (·, D) or None)."""
        X = np.atleast_2d(np.asarray(X))
        K = self.scenario.segments
        return X[:, :K].round().astype(np.intp), (X[:, K:].astype(float) if X.shape[1] > K else None)

    def _evaluate(self, X, out, *args, **kwargs):
        ev = self.score(*self.split(X))
        out["F"] = ev.objective[:, None]
        out["G"] = ev.G


def _compare(pop, P, random_state=None, **kwargs):
    """pymoo's GA tournament (feasibility first, then objective), as a picklable function."""
    return comp_by_cv_and_fitness(pop, P, random_state=random_state, **kwargs)


def _algorithm(scenario: Scenario) -> GA:
    ga, K, D = scenario.config.ga, scenario.segments, scenario.space.n_ga_real
    if D == 0:  # the paper's search
        return GA(
            pop_size=ga.population,
            sampling=IntegerRandomSampling(),
            selection=TournamentSelection(func_comp=_compare),
            crossover=UniformCrossover(prob=ga.crossover),
            mutation=CategoricalMutation(scenario.n_psc, ga.mutation_rate(K)),
            eliminate_duplicates=True,
        )
    return GA(
        pop_size=ga.population,
        sampling=stages.MixedSampling(K, scenario.n_psc, scenario.space.neutral),
        selection=TournamentSelection(func_comp=_compare),
        crossover=stages.MixedCrossover(K, ga.crossover),
        mutation=stages.MixedMutation(K, scenario.n_psc, ga.mutation_rate(K), 1.0 / D),
        eliminate_duplicates=True,
    )


def _history_line(algorithm: GA, generation: int) -> Generation:
    pop = algorithm.pop
    F = pop.get("F")[:, 0]
    CV = pop.get("CV")[:, 0]
    feas = CV <= 0
    best = algorithm.opt[0]
    return Generation(
        generation=generation,
        evaluations=int(algorithm.evaluator.n_eval),
        best_fitness=float(best.F[0] if best.CV[0] <= 0 else ObjectiveSettings.infeasible_fitness(best.CV[0])),
        best_objective=float(best.F[0]),
        best_violation=float(best.CV[0]),
        feasible_fraction=float(feas.mean()),
        mean_objective_feasible=float(F[feas].mean()) if feas.any() else None,
    )


def _in_jupyter() -> bool:
    """Whether this runs in a Jupyter kernel (its output shows a bar redrawn with ``\\r``)."""
    ipython = sys.modules.get("IPython")
    try:
        shell = ipython.get_ipython() if ipython is not None else None
    except Exception:  # noqa: BLE001 - any IPython oddity: not Jupyter
        return False
    return shell is not None and getattr(shell, "kernel", None) is not None


class _Progress:
    """The GA's progress: a bar on a terminal (``enabled``: best, feasible fraction, rollouts/s,
    ETA), else a plain ``log.info`` line every tenth of the run or 30 s (piped, batch jobs)."""

    def __init__(self, total: int, enabled: bool, first: int = 0, rollouts: int = 0):
        self.total, self.enabled, self.start = total, enabled, time.perf_counter()
        self.first, self.rollouts0, self.said = first, rollouts, time.perf_counter()

    def text(self, line: Generation, rollouts: int) -> str:
        took = time.perf_counter() - self.start
        done = max(line.generation - self.first, 1)
        eta = took / done * (self.total - line.generation)
        rate = (rollouts - self.rollouts0) / took if took > 0 else 0.0
        state = f"best {line.best_objective:.4g}" + (
            "" if line.best_violation <= 0 else f" (infeasible, cv {line.best_violation:.3g})")
        return (f"{line.generation}/{self.total} gen  {state}  feasible {line.feasible_fraction:.0%}  "
                f"{rate:,.0f} rollouts/s  {took:.0f}s, ETA {eta:.0f}s")

    def update(self, line: Generation, rollouts: int) -> None:
        if self.enabled:
            bar = "#" * int(30 * line.generation / self.total)
            sys.stderr.write(f"\r[{bar:<30}] {self.text(line, rollouts)} ")
            sys.stderr.flush()
            return
        step = max(1, self.total // 10)
        if line.generation % step == 0 or line.generation == self.total or time.perf_counter() - self.said > 30:
            self.said = time.perf_counter()
            log.info("GA %s", self.text(line, rollouts))

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


#: Default limits of one run, checked before any rollout (``optimize(..., limits=...)``, CLI
#: ``--no-limits``): RK4 steps over the whole search (a paper run is 3e7) and memory, bytes.
MAX_RK4_STEPS = 2e10
MAX_MEMORY = 8 * 2**30


def work_estimate(scenario: Scenario) -> dict[str, float]:
    """What a run will cost at most: ``rollouts`` (population × generations and the budgets of
    the later stages), ``rk4_steps`` (× T/dt) and ``memory`` (bytes: the largest batch's
    trajectories and segment records)."""
    P, G, K, N, n = (scenario.population, scenario.generations, scenario.segments, scenario.n_steps,
                     scenario.arm.n)
    search = scenario.config.search
    rollouts = P * G
    for k in range(search.stages.count("cmaes")):
        rollouts += search.cmaes_budget(k)
    rollouts += search.stages.count("polish") * search.polish_rounds * K * (scenario.n_psc - 1)
    P = max(P, K * (scenario.n_psc - 1) if "polish" in search.stages else 0)  # the largest batch
    return {"rollouts": float(rollouts), "rk4_steps": float(rollouts * N),
            "memory": float(P * (K * (2 * n + 9) + 4 * (N + 1) * n) * 8)}


def check_work(scenario: Scenario, max_rk4_steps: float = MAX_RK4_STEPS, max_memory: float = MAX_MEMORY) -> None:
    """Refuse, before any work, a run beyond the limits (the error says how to raise them)."""
    w = work_estimate(scenario)
    if w["rk4_steps"] > max_rk4_steps:
        raise UnderactuatedError(
            f"the search's rollouts x T/dt = {w['rk4_steps']:.3g} RK4 steps exceeds the limit {max_rk4_steps:.3g} "
            "(a paper run is 3e7); lower the budget, or pass limits=None (CLI: --no-limits) to run it anyway")
    if w["memory"] > max_memory:
        raise UnderactuatedError(
            f"a generation needs about {w['memory'] / 2**30:.3g} GiB (population x (segments and T/dt)), over the "
            f"limit {max_memory / 2**30:.3g} GiB; lower population, segments or T/dt, or pass limits=None "
            "(CLI: --no-limits)")


def check_seed(seed: Any) -> int:
    """A GA seed: an integer >= 0 (the error names the bad value)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UnderactuatedError(f"seed = {seed!r}: must be an integer >= 0")
    return int(seed)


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
    """Find the best switching sequence of ``scenario`` with pymoo's GA.

    The best sequence is then re-scored by the reference engine (pooled Pinocchio): every
    saved metric and the saved trajectory come from it (``metrics["metrics_engine"]``), and
    ``metrics["cross_check"]`` holds the search engine's own scores and the largest difference
    of each metric between the two.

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
        checkpoint_dir: where ``checkpoint.pkl`` is written every ``checkpoint_every``
            generations (None: no checkpoints).
        resume: continue from ``checkpoint_dir/checkpoint.pkl``.
        progress: show a progress bar on stderr (default: when stderr is a terminal or this runs in
            a Jupyter kernel; otherwise a plain ``logging`` line every tenth of the run).
        engine: score with this engine (built from ``scenario.task``) instead of the
            scenario's own.
        limits: (RK4 steps, memory in bytes) a run may take (``work_estimate``), checked before
            any rollout; None: no limit.

    Raises:
        EngineMismatch: the search engine and the reference disagree on the best sequence by
            more than ``CROSS_CHECK_TOLERANCE`` (its ``result`` attribute holds the run).
    """
    seed = scenario.seed if seed is None else check_seed(seed)  # the config's seed is checked
    if time_limit is not None and not (isinstance(time_limit, (int, float)) and time_limit > 0):
        raise UnderactuatedError(f"time_limit = {time_limit!r}: seconds > 0 (or None)")
    if stagnation is not None and (not isinstance(stagnation, int) or isinstance(stagnation, bool) or stagnation < 1):
        raise UnderactuatedError(f"stagnation = {stagnation!r}: a number of generations >= 1 (or None)")
    if limits is not None:
        check_work(scenario, *limits)
    if checkpoint_dir is not None and not scenario.arm.urdf:
        raise UnderactuatedError("this arm was built from a Pinocchio model (Arm.from_pinocchio) and has no URDF: a "
                                 "checkpoint could not tell it from another; run without checkpoint_dir, or build "
                                 "the arm from its URDF")
    ckpt = Path(checkpoint_dir) / checkpoint.FILE if checkpoint_dir is not None else None
    setup_start = time.perf_counter()
    engine = scenario.engine_for(engine)
    reason = scenario.backend_reason if engine is scenario.runtime.built_engine else "engine passed to optimize"
    if not reason and engine.name == "compiled":
        reason = "the numba kernel, checked against Pinocchio and coal when built"
    log.info("backend: %s%s", engine.name, f" ({reason})" if reason else "")
    if engine.name == "compiled":
        from .kernel.engine import compiled_cache_present

        if compiled_cache_present() is False:
            log.warning("compiling the numba kernel: about a minute on 2 cores, once; later runs load it from the "
                        "cache in about a second")
    engine.warmup()  # compile (or load from numba's cache) before the clock
    setup = time.perf_counter() - setup_start
    start = time.perf_counter()
    problem = SwitchingProblem(scenario, engine)
    history: list[Generation] = []
    elapsed_before = 0.0
    algorithm = _algorithm(scenario)
    algorithm.setup(problem, termination=("n_gen", scenario.generations), seed=seed, verbose=False)
    stage_state: dict[str, Any] | None = None  # the best row and the stage log, once the GA is done
    if resume:
        if ckpt is None:
            raise UnderactuatedError("nothing to resume: no checkpoint directory was given")
        state = checkpoint.load(ckpt, scenario, seed)
        checkpoint.restore(algorithm, state)
        history, elapsed_before = list(state["history"]), state["elapsed"]
        problem.rollouts, problem.diverged = state["rollouts"], state["diverged"]
        stage_state = state.get("stages")
    show = (sys.stderr.isatty() or _in_jupyter()) if progress is None else progress
    bar = _Progress(scenario.generations, show, len(history), problem.rollouts)

    def save_checkpoint() -> None:
        assert ckpt is not None  # only called with a checkpoint directory
        ckpt.parent.mkdir(parents=True, exist_ok=True)
        checkpoint.save(ckpt, algorithm, scenario, seed, history, elapsed_before + time.perf_counter() - start,
                        problem.rollouts, problem.diverged, stage_state)

    stopped = "generations"  # what ended the search
    with _Signals() as signals:
        try:
            while stage_state is None and algorithm.has_next():
                algorithm.next()
                line = _history_line(algorithm, len(history) + 1)
                history.append(line)
                bar.update(line, problem.rollouts)
                saved = False
                if ckpt is not None and (line.generation % scenario.checkpoint_every == 0
                                         or not algorithm.has_next()):
                    save_checkpoint()
                    saved = True
                if callback is not None and _asks_to_stop(callback, line):
                    stopped = "callback"
                elif time_limit is not None and elapsed_before + time.perf_counter() - start >= time_limit:
                    stopped = "time_limit"
                elif stagnation is not None and _stagnant(history, stagnation):
                    stopped = "stagnation"
                if signals.received is not None:
                    if ckpt is not None and not saved:
                        save_checkpoint()
                    raise RunInterrupted(signals.received, line.generation, scenario.generations, ckpt)
                if stopped != "generations":
                    if ckpt is not None and not saved:
                        save_checkpoint()
                    break
        finally:
            bar.close()
        if stage_state is None:  # the GA's answer starts the later stages
            genes, reals = problem.split(algorithm.opt[0].X)
            if reals is None and scenario.space.n_real:  # a GA on the sequence alone: the neutral reals
                reals = scenario.space.neutral[None, :]
            stage_state = {"next": 1, "genes": genes[0], "reals": None if reals is None else reals[0],
                           "log": [{"stage": "ga", "rollouts": problem.rollouts, "skipped": False, "moved": True,
                                    "fitness": history[-1].best_fitness}]}  # the GA's best, as scored
            if stopped != "generations":
                stage_state["ga_stopped"] = stopped  # (a resume knows the GA ended early on purpose)
            if stopped in ("callback", "time_limit"):  # the search ends here: the later stages are skipped
                _skip_rest(scenario, stage_state, stopped)
            if len(scenario.search.stages) > 1 and ckpt is not None:
                save_checkpoint()
        else:  # resumed after the GA: what ended it
            stopped = str(stage_state.get("ga_stopped") or stage_state.get("stopped") or "generations")

        def halt() -> str | None:  # between stages: a callback that asked to stop, or the time limit
            if asked:
                return "callback"
            if time_limit is not None and elapsed_before + time.perf_counter() - start >= time_limit:
                return "time_limit"
            return None

        asked: list[bool] = []

        def on_line(line: Generation) -> None:
            if callback is not None and _asks_to_stop(callback, line):
                asked.append(True)

        _run_stages(scenario, problem, stage_state, history, seed, signals, on_line if callback else None,
                    save_checkpoint if ckpt is not None else None, ckpt, show, halt)
        stopped = str(stage_state.get("stopped") or stopped)
    genes = np.asarray(stage_state["genes"], dtype=np.intp)
    reals = None if stage_state["reals"] is None else np.asarray(stage_state["reals"], dtype=float)
    searched = scenario.score(genes[None, :], engine, None if reals is None else reals[None, :])
    reference = scenario.runtime.reference
    raw, trajectory = reference.score_with_trajectory(genes, scenario.schedule(reals, 1))
    ev = evaluate(raw, scenario.objective)
    wall = elapsed_before + time.perf_counter() - start  # the re-scoring included, as the GA's own
    passed = engine is not scenario.runtime.built_engine
    backend = (engine.name, "engine passed to optimize") if passed else None
    replay = replay_check(scenario, genes, reals, trajectory, ev, engine.name)
    metrics = result_metrics(scenario, genes, ev, trajectory, wall, problem.rollouts, problem.diverged, backend,
                             replay)
    if stopped != "generations":  # (a run to its last generation has no such key: the paper's metrics)
        metrics["stopped"] = stopped
    metrics["setup_s"] = float(setup)  # backend construction and kernel compilation, not in wall_time_s
    metrics["metrics_engine"] = reference.name
    metrics["stages"] = [dict(entry) for entry in stage_state["log"]]
    metrics["schedule"] = scenario.space.describe(reals)
    boxes = any(o.shape == "box" for o in scenario.obstacles)
    check = cross_check(searched, ev, engine.name, reference.name, scenario.objective, box_obstacles=boxes,
                        same_engine=engine is reference)
    metrics["cross_check"] = check
    result = Result(scenario, seed, genes, float(ev.fitness[0]), metrics, trajectory, tuple(history), reals)
    if not check["agree"]:
        worst = check["worst"]
        raise EngineMismatch(
            f"the {engine.name} engine and the {reference.name} reference disagree on the best sequence: "
            f"{worst} differs by {check['max_rel_diff']:.3g} (allowed {check['tolerances'][worst]:g})",
            result,
        )
    return result


class StopSearch(Exception):  # noqa: N818 - a request, not an error
    """Raised by an ``optimize`` callback to end the search with the best so far as the result."""


def _asks_to_stop(callback: Callable[[Generation], Any], line: Generation) -> bool:
    try:
        return bool(isinstance(answer := callback(line), (bool, np.bool_)) and answer)
    except StopSearch:
        return True


def _stagnant(history: list[Generation], window: int) -> bool:
    """The GA's best fitness has not improved over the last ``window`` generations."""
    ga = [h.best_fitness for h in history if h.stage == "ga"]
    return len(ga) > window and not min(ga[-window:]) < min(ga[:-window])


def stage_seed(seed: int, index: int) -> int:
    """The seed of stage ``index`` (1 = the first after the GA) of a run seeded ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def _skip_rest(scenario: Scenario, state: dict[str, Any], why: str) -> None:
    """Record the stages not yet run as skipped (the search was stopped by ``why``)."""
    for name in scenario.search.stages[int(state["next"]):]:
        state["log"].append({"stage": name, "rollouts": 0, "skipped": True, "moved": False,
                             "fitness": state["log"][-1]["fitness"], "why": f"stopped by {why}"})
    state["next"] = len(scenario.search.stages)
    state["stopped"] = why


def _run_stages(scenario: Scenario, problem: SwitchingProblem, state: dict[str, Any], history: list[Generation],
                seed: int, signals: _Signals, callback: Callable[[Generation], Any] | None,
                save: Callable[[], None] | None, ckpt: Path | None, show: bool,
                halt: Callable[[], str | None] = lambda: None) -> None:
    """Run the stages after the GA from ``state["next"]`` on, updating ``state`` (the best row,
    the stage log) and ``history``; checkpoint after each; a signal stops the stage in progress
    (it reruns from its start on resume)."""
    search = scenario.search
    names = search.stages
    for index in range(int(state["next"]), len(names)):
        why = halt()
        if why is not None:  # a callback asked to stop, or the time is up: the rest is skipped
            _skip_rest(scenario, state, why)
            if save is not None:
                save()
            break
        name = names[index]
        genes = np.asarray(state["genes"], dtype=np.intp)
        reals = None if state["reals"] is None else np.asarray(state["reals"], dtype=float)
        done_before = problem.rollouts
        cma_index = names[:index].count("cmaes")
        entry: dict[str, Any] = {"stage": name, "skipped": False}
        tuned = [e for e in state["log"] if e["stage"] == "cmaes" and not e["skipped"]]
        finer = bool(tuned) and search.cmaes_step(cma_index) < search.cmaes_step(cma_index - 1)
        if (name == "cmaes" and search.repeat_if_improved and tuned and not finer
                and not state["log"][-1].get("moved", True)):
            entry.update(rollouts=0, skipped=True, fitness=state["log"][-1]["fitness"], moved=False,
                         why="the sequence has not changed since the last CMA-ES, which had this step")
        else:
            start = problem.score(genes[None, :], None if reals is None else reals[None, :])
            stop = lambda: signals.received is not None  # noqa: E731
            try:
                if name == "cmaes":
                    assert reals is not None  # a "cmaes" stage needs real genes (SearchSettings checks)
                    res = stages.cmaes(problem.score, genes, reals, start, search.cmaes_budget(cma_index),
                                       search.cmaes_step(cma_index), stage_seed(seed, index), stop,
                                       popsize=search.cmaes_popsize(cma_index))
                else:
                    res = stages.polish(problem.score, genes, reals, start, scenario.n_psc, search.polish_rounds,
                                        stop)
            except stages.Stopped:
                rerun = "; --resume reruns it from its start" if ckpt is not None else ""
                raise RunInterrupted(str(signals.received), scenario.generations, scenario.generations, ckpt,
                                     f"in stage {index + 1}/{len(names)} ({name}{rerun})") from None
            state["genes"], state["reals"] = res.genes, res.reals
            # moved: the sequence changed since the last CMA-ES that ran (which clears it)
            moved = name == "polish" and (res.changed or bool(state["log"][-1].get("moved", True)))
            entry.update(rollouts=problem.rollouts - done_before, fitness=res.fitness, changed=res.changed,
                         moved=moved)
            base = history[-1].evaluations if history else 0
            for step in res.steps:
                line = Generation(len(history) + 1, base + 1 + step.rollouts, step.best_fitness, step.best_objective,
                                  step.best_violation, step.feasible_fraction, step.mean_objective_feasible, name)
                history.append(line)
                if callback is not None:
                    callback(line)
        state["log"].append(entry)
        state["next"] = index + 1
        if save is not None:
            save()
        said = (f"stage {index + 1}/{len(names)} {name}: best fitness {entry['fitness']:.6g}"
                f"{' (skipped)' if entry['skipped'] else ''}, {entry['rollouts']} rollouts")
        if show:
            sys.stderr.write(said + "\n")
        else:
            log.info(said)
        if signals.received is not None:
            raise RunInterrupted(signals.received, scenario.generations, scenario.generations, ckpt,
                                 f"after stage {index + 1}/{len(names)} ({name})")


class _Signals:
    """While active (in the main thread), SIGINT and SIGTERM set ``received`` (the signal's name)
    instead of stopping the process; a second signal gets the default behaviour."""

    def __init__(self) -> None:
        self.received: str | None = None
        self._old: dict[int, Any] = {}

    def _handle(self, signum: int, frame: Any) -> None:
        self.received = signal.Signals(signum).name
        for sig, old in self._old.items():  # the next one stops at once
            signal.signal(sig, old)

    def __enter__(self) -> _Signals:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


#: The continuous scores compared by the cross-check: (metrics name, Evaluation or RawScores field).
_CONTINUOUS = (("E", "E"), ("terminal_cost", "terminal"), ("objective", "objective"), ("fitness", "fitness"),
               ("min_clearance", "clearance"), ("max_path_deviation", "deviation"), ("final_error", "final_error"),
               ("final_q", "final_q"), ("final_qd", "final_v"))
#: The rollout's flags and counts, which must be equal.
_DISCRETE = ("stop", "diverged", "singular", "singular_events", "saturated_events")


def _value(ev: Evaluation, attr: str) -> np.ndarray:
    return np.asarray(getattr(ev.raw, attr) if hasattr(ev.raw, attr) else getattr(ev, attr), dtype=float)[0]


def cross_check(searched: Evaluation, reference: Evaluation, engine: str, reference_name: str,
                settings: ObjectiveSettings, *, box_obstacles: bool = False, same_engine: bool = False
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
    scenario: Scenario, genes: np.ndarray, ev: Evaluation, tr: Trajectory, wall: float, rollouts: int, diverged: int,
    backend: tuple[str, str] | None = None, replay: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``metrics`` object of ``result.json`` for the best sequence: its scores ``ev`` and
    its trajectory ``tr``, both from one engine; ``backend`` is (name, reason) of the engine
    that searched (default: the scenario's); ``replay`` the outcome of ``replay.replay_check``.

    ``feasible`` is true when the answer meets every tolerance of the task at dt (collision-free:
    clearance >= margin; on the path: deviation <= tolerance; within the final and rest
    tolerances; not failed), whatever the constraint handling (in penalty mode the GA's own
    notion, ``search_feasible``, ignores the first two), and its replay at dt/10 passes;
    ``infeasible_reasons`` says why not. ``peak_torque`` (N m per joint) stands beside the URDF's
    ``effort_limit``; ``effort_exceeded`` names the joints whose peak is above it."""
    name, reason = backend if backend is not None else (scenario.backend_used, scenario.backend_reason)
    reasons = violations(scenario, ev) + ([] if replay is None else list(replay["reasons"]))
    arm = scenario.arm
    peak = np.abs(tr.tau).max(axis=0)
    effort = np.asarray(arm.model.effortLimit, dtype=float)
    over = [arm.joint_names[j] for j in arm.active if peak[j] > effort[j]]
    clearance = float(ev.clearance[0]) if scenario.obstacles else None
    deviation = float(ev.deviation[0]) if scenario.path is not None else None
    return finite_or_null({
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
    })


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
