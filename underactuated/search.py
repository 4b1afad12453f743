"""GA search of the switching sequence with pymoo.

Genes are categorical PSC indices: the initial population is uniform over the C(n, m)
categories, crossover is uniform (each gene copied from one parent, never averaged) and
mutation resets a gene to a different category with probability ``mutation`` (default 1/K).
pymoo's GA ranks by constraint violation first, then by objective (feasibility first), with
tournament selection on the same rule, elitist survival and duplicate elimination. The whole
population of a generation is scored by one batched call. One integer seed gives one result.

Checkpoints: every ``checkpoint_every`` generations the algorithm (with its random state) is
pickled to ``checkpoint.pkl`` in the run directory; ``optimize(..., resume=True)`` continues
from it to the same final result as an uninterrupted run.
"""

from __future__ import annotations

import os
import pickle
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pymoo.algorithms.soo.nonconvex.ga import GA, comp_by_cv_and_fitness
from pymoo.core.mutation import Mutation
from pymoo.core.problem import Problem
from pymoo.operators.crossover.ux import UniformCrossover
from pymoo.operators.sampling.rnd import IntegerRandomSampling
from pymoo.operators.selection.tournament import TournamentSelection

from .exceptions import UnderactuatedError
from .objectives import INFEASIBLE, Evaluation
from .scenario import Scenario
from .simulate import Trajectory

CHECKPOINT = "checkpoint.pkl"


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
    """pymoo problem: K integer genes in 0..C−1, objective F, inequality constraints G ≤ 0."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.rollouts = 0
        self.diverged = 0
        self.last: Evaluation | None = None
        n_constr = (
            1
            + bool(scenario.obstacles and scenario.constraint == "feasibility")
            + bool(scenario.path is not None and scenario.constraint == "feasibility")
            + (scenario.final_tolerance is not None)
        )
        super().__init__(
            n_var=scenario.segments, n_obj=1, n_ieq_constr=n_constr, xl=0, xu=scenario.n_psc - 1, vtype=int
        )

    def _evaluate(self, X, out, *args, **kwargs):
        ev = self.scenario.score(np.asarray(X).round().astype(np.intp))
        self.rollouts += len(X)
        self.diverged += int(ev.diverged.sum())
        self.last = ev
        out["F"] = ev.objective[:, None]
        out["G"] = ev.G

    def __getstate__(self) -> dict[str, Any]:  # checkpoints hold the GA, not the arm
        state = self.__dict__.copy()
        state["scenario"] = None
        state["last"] = None
        return state


@dataclass(frozen=True)
class Generation:
    """One line of the GA history."""

    generation: int
    evaluations: int
    best_fitness: float
    best_objective: float
    best_violation: float
    feasible_fraction: float
    mean_objective_feasible: float | None


@dataclass(frozen=True, eq=False)
class Result:
    """The outcome of ``optimize``.

    Attributes:
        scenario: the scenario that was solved.
        seed: the GA seed.
        genes: best switching sequence ``(K,)``.
        fitness: its scalar fitness (``Scenario.evaluate``).
        metrics: the dict written to ``result.json["metrics"]``.
        trajectory: its full trajectory.
        history: the GA history, one entry per generation.
    """

    scenario: Scenario
    seed: int
    genes: np.ndarray
    fitness: float
    metrics: dict[str, Any]
    trajectory: Trajectory
    history: tuple[Generation, ...]

    def save(self, out: str | Path, force: bool = False, figures: bool = True) -> Path:
        from .results import save_result

        return save_result(self, out, force=force, figures=figures)

    @staticmethod
    def load(out: str | Path) -> Result:
        from .results import load_result

        return load_result(out)


def _compare(pop, P, random_state=None, **kwargs):
    """pymoo's GA tournament (feasibility first, then objective), as a picklable function."""
    return comp_by_cv_and_fitness(pop, P, random_state=random_state, **kwargs)


def _algorithm(scenario: Scenario) -> GA:
    return GA(
        pop_size=scenario.population,
        sampling=IntegerRandomSampling(),
        selection=TournamentSelection(func_comp=_compare),
        crossover=UniformCrossover(prob=scenario.crossover),
        mutation=CategoricalMutation(scenario.n_psc, scenario.mutation or 1.0 / scenario.segments),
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
        best_fitness=float(best.F[0] if best.CV[0] <= 0 else INFEASIBLE * (1 + best.CV[0])),
        best_objective=float(best.F[0]),
        best_violation=float(best.CV[0]),
        feasible_fraction=float(feas.mean()),
        mean_objective_feasible=float(F[feas].mean()) if feas.any() else None,
    )


class _Progress:
    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.start = total, enabled, time.perf_counter()

    def update(self, line: Generation) -> None:
        if not self.enabled:
            return
        done = line.generation / self.total
        bar = "#" * int(30 * done)
        state = f"best {line.best_objective:.4g}" + (
            "" if line.best_violation <= 0 else f" (infeasible, cv {line.best_violation:.3g})"
        )
        sys.stderr.write(
            f"\r[{bar:<30}] {line.generation}/{self.total} gen  {state}  {time.perf_counter() - self.start:.0f}s "
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def optimize(
    scenario: Scenario,
    seed: int | None = None,
    callback: Callable[[Generation], Any] | None = None,
    *,
    checkpoint_dir: str | Path | None = None,
    resume: bool = False,
    progress: bool | None = None,
) -> Result:
    """Find the best switching sequence of ``scenario`` with pymoo's GA.

    Args:
        scenario: the task (``load_scenario``).
        seed: GA seed (default: the scenario's).
        callback: called with each ``Generation`` line after it is done; raising stops the run
            (the last checkpoint stays on disk).
        checkpoint_dir: where ``checkpoint.pkl`` is written every ``checkpoint_every``
            generations (None: no checkpoints).
        resume: continue from ``checkpoint_dir/checkpoint.pkl``.
        progress: show a progress bar on stderr (default: when stderr is a terminal).
    """
    seed = scenario.seed if seed is None else int(seed)
    if seed < 0:
        raise UnderactuatedError(f"seed = {seed}: must be an integer >= 0")
    ckpt = Path(checkpoint_dir) / CHECKPOINT if checkpoint_dir is not None else None
    setup_start = time.perf_counter()
    if scenario.backend_used == "compiled":  # compile (or load from numba's cache) before the clock
        from .fast import warmup

        warmup()
    setup = time.perf_counter() - setup_start
    start = time.perf_counter()
    problem = SwitchingProblem(scenario)
    history: list[Generation] = []
    elapsed_before = 0.0
    if resume:
        if ckpt is None or not ckpt.is_file():
            raise UnderactuatedError(f"nothing to resume: no checkpoint at {ckpt}")
        try:
            with open(ckpt, "rb") as fh:
                saved = pickle.load(fh)
            algorithm, history, elapsed_before = saved["algorithm"], list(saved["history"]), saved["elapsed"]
            if saved["seed"] != seed or saved["config"] != scenario.to_dict():
                raise UnderactuatedError(
                    f"checkpoint {ckpt} belongs to another run (seed {saved['seed']}, or other settings); "
                    "resume with the same scenario and seed, or start afresh without --resume"
                )
        except UnderactuatedError:
            raise
        except Exception as exc:
            raise UnderactuatedError(
                f"checkpoint {ckpt} is corrupt ({type(exc).__name__}: {exc}); delete it to start afresh"
            ) from exc
        restored = algorithm.problem
        restored.scenario = scenario
        problem = restored
    else:
        algorithm = _algorithm(scenario)
        algorithm.setup(problem, termination=("n_gen", scenario.generations), seed=seed, verbose=False)
    show = sys.stderr.isatty() if progress is None else progress
    bar = _Progress(scenario.generations, show)
    try:
        while algorithm.has_next():
            algorithm.next()
            line = _history_line(algorithm, len(history) + 1)
            history.append(line)
            bar.update(line)
            if ckpt is not None and (line.generation % scenario.checkpoint_every == 0 or not algorithm.has_next()):
                ckpt.parent.mkdir(parents=True, exist_ok=True)
                tmp = ckpt.with_suffix(".tmp")
                with open(tmp, "wb") as fh:
                    pickle.dump(
                        {
                            "algorithm": algorithm,
                            "history": history,
                            "seed": seed,
                            "config": scenario.to_dict(),
                            "elapsed": elapsed_before + time.perf_counter() - start,
                        },
                        fh,
                    )
                os.replace(tmp, ckpt)
            if callback is not None:
                callback(line)
    finally:
        bar.close()
    best = algorithm.opt[0]
    genes = np.asarray(best.X).round().astype(np.intp)
    ev = scenario.score(genes[None, :])
    trajectory = scenario.trajectory(genes)
    wall = elapsed_before + time.perf_counter() - start
    metrics = result_metrics(scenario, genes, ev, trajectory, wall, problem.rollouts, problem.diverged)
    metrics["setup_s"] = float(setup)  # backend construction and kernel compilation, not in wall_time_s
    return Result(scenario, seed, genes, float(ev.fitness[0]), metrics, trajectory, tuple(history))


def result_metrics(
    scenario: Scenario, genes: np.ndarray, ev: Evaluation, tr: Trajectory, wall: float, rollouts: int, diverged: int
) -> dict[str, Any]:
    """The ``metrics`` object of ``result.json`` for the best sequence."""
    n = scenario.arm.n
    qd = np.asarray(scenario.goal[:n])
    clearance = float(ev.clearance[0]) if scenario.obstacles else None
    deviation = float(ev.deviation[0]) if scenario.path is not None else None
    return {
        "final_q": tr.q[-1].tolist(),
        "final_qd": tr.v[-1].tolist(),
        "final_error": float(np.abs(tr.q[-1] - qd).max()),
        "fitness": float(ev.fitness[0]),
        "E": float(ev.E[0]),
        "min_clearance": clearance,
        "max_path_deviation": deviation,
        "switches": int(np.count_nonzero(np.diff(genes))),
        "peak_torque": np.abs(tr.tau).max(axis=0).tolist(),
        "wall_time_s": float(wall),
        "rollouts": int(rollouts),
        "diverged_fraction": float(diverged / rollouts) if rollouts else 0.0,
        "feasible": bool(ev.feasible[0]),
        "objective": float(ev.objective[0]),
        "terminal_cost": float(ev.terminal[0]),
        "final_velocity_norm": float(np.linalg.norm(tr.v[-1])),
        "singular_events": int(tr.singular_events),
        "diverged": bool(tr.diverged),
        "constraint": scenario.constraint,
        "backend": scenario.backend_used,
        "backend_reason": scenario.backend_reason,
    }
