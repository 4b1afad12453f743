"""The stages after the GA: one contract, a registry by name, and the loop that runs them.

A stage (``Stage``) takes a ``StageJob`` — the scorer, the best row so far and its scores, its
place in ``SearchSettings.stages``, its seed and the stop request — and returns a
``algorithms.StageResult``; ``skip`` may decline to run (with the reason). ``STAGES`` maps the
names a scenario's ``search.stages`` uses to them: ``"cmaes"`` (CMA-ES on the real genes) and
``"refine"`` (the single-gene refinement of the sequence, named ``"polish"`` up to 0.1.0; not
the optimal-control polish of ``underactuated.oc``). A new stage is a class with ``run`` added to
``STAGES`` (and its name to ``space.STAGES``).

``run_stages`` runs them from ``state["next"]`` on, each from the best row so far, checkpointing
after each; a signal stops the stage in progress, which reruns from its start on resume (each is
deterministic, so the result is the same). Each stage's random numbers come from its own seed
drawn from the run's (``stage_seed``: ``numpy.random.SeedSequence([seed, stage index])``).
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ..exceptions import RunInterrupted
from ..results import Generation
from ..scenario import Scenario
from ..scenario.space import SearchSettings
from ..sim.objectives import Evaluation
from . import algorithms
from .problem import SwitchingProblem
from .stop import Signals

log = logging.getLogger("underactuated.search")  # the CLI shows its info lines


def stage_seed(seed: int, index: int) -> int:
    """The seed of stage ``index`` (1 = the first after the GA) of a run seeded ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


@dataclass(frozen=True)
class StageJob:
    """What a stage runs on: ``score`` (rows -> ``Evaluation``), the best ``genes (K,)`` and
    ``reals (D,)`` or None so far and their scores ``start``, the stage's ``index`` in
    ``search.stages`` and ``cma_index`` (CMA-ES stages before it), the run's ``seed``, ``stop``
    (True: a signal asks to stop), the ``search`` settings, the number of PSCs and the stage log so far."""

    score: algorithms.Scorer
    genes: np.ndarray
    reals: np.ndarray | None
    start: Evaluation
    index: int
    cma_index: int
    seed: int
    stop: algorithms.StopAsked
    search: SearchSettings
    n_psc: int
    log: tuple[dict[str, Any], ...]


class Stage(Protocol):
    """A search stage after the GA (module doc)."""

    name: str

    def skip(self, search: SearchSettings, cma_index: int, log: tuple[dict[str, Any], ...]) -> str | None:
        """Why the stage need not run (None: it runs)."""
        ...

    def run(self, job: StageJob) -> algorithms.StageResult:
        """Run the stage from the job's row; raise ``algorithms.Stopped`` when ``job.stop()``."""
        ...


class CMAESStage:
    """CMA-ES (the ``cma`` package) on the real genes with the sequence fixed."""

    name = "cmaes"

    def skip(self, search: SearchSettings, cma_index: int, log: tuple[dict[str, Any], ...]) -> str | None:
        tuned = [e for e in log if e["stage"] == "cmaes" and not e["skipped"]]
        finer = bool(tuned) and search.cmaes_step(cma_index) < search.cmaes_step(cma_index - 1)
        if search.repeat_if_improved and tuned and not finer and not log[-1].get("moved", True):
            return "the sequence has not changed since the last CMA-ES, which had this step"
        return None

    def run(self, job: StageJob) -> algorithms.StageResult:
        assert job.reals is not None  # a "cmaes" stage needs real genes (SearchSettings checks)
        s = job.search
        return algorithms.cmaes(
            job.score,
            job.genes,
            job.reals,
            job.start,
            s.cmaes_budget(job.cma_index),
            s.cmaes_step(job.cma_index),
            stage_seed(job.seed, job.index),
            job.stop,
            popsize=s.cmaes_popsize(job.cma_index),
        )


class RefineStage:
    """Best-improvement single-gene refinement of the sequence (the stage named ``"refine"``)."""

    name = "refine"

    def skip(self, search: SearchSettings, cma_index: int, log: tuple[dict[str, Any], ...]) -> str | None:
        return None

    def run(self, job: StageJob) -> algorithms.StageResult:
        return algorithms.refine(
            job.score, job.genes, job.reals, job.start, job.n_psc, job.search.refine_rounds, job.stop
        )


#: The stages a scenario's ``search.stages`` may name after ``"ga"``.
STAGES: dict[str, Stage] = {"cmaes": CMAESStage(), "refine": RefineStage()}


def skip_rest(scenario: Scenario, state: dict[str, Any], why: str) -> None:
    """Record the stages not yet run as skipped (the search was stopped by ``why``)."""
    for name in scenario.search.stages[int(state["next"]) :]:
        state["log"].append(
            {
                "stage": name,
                "rollouts": 0,
                "skipped": True,
                "moved": False,
                "fitness": state["log"][-1]["fitness"],
                "why": f"stopped by {why}",
            }
        )
    state["next"] = len(scenario.search.stages)
    state["stopped"] = why


def run_stages(
    scenario: Scenario,
    problem: SwitchingProblem,
    state: dict[str, Any],
    history: list[Generation],
    seed: int,
    signals: Signals,
    callback: Callable[[Generation], Any] | None,
    save: Callable[[], None] | None,
    ckpt: Path | None,
    show: bool,
    halt: Callable[[], str | None] = lambda: None,
) -> None:
    """Run the stages after the GA from ``state["next"]`` on, updating ``state`` (the best row,
    the stage log) and ``history``; checkpoint after each; a signal stops the stage in progress
    (it reruns from its start on resume); ``halt()`` names a reason to skip the rest, or None."""
    search = scenario.search
    names = search.stages
    for index in range(int(state["next"]), len(names)):
        why = halt()
        if why is not None:  # a callback asked to stop, or the time is up: the rest is skipped
            skip_rest(scenario, state, why)
            if save is not None:
                save()
            break
        name = names[index]
        stage = STAGES[name]
        genes = np.asarray(state["genes"], dtype=np.intp)
        reals = None if state["reals"] is None else np.asarray(state["reals"], dtype=float)
        done_before = problem.rollouts
        cma_index = names[:index].count("cmaes")
        entry: dict[str, Any] = {"stage": name, "skipped": False}
        declined = stage.skip(search, cma_index, tuple(state["log"]))
        if declined is not None:
            entry.update(rollouts=0, skipped=True, fitness=state["log"][-1]["fitness"], moved=False, why=declined)
        else:
            start = problem.score(genes[None, :], None if reals is None else reals[None, :])
            job = StageJob(
                problem.score,
                genes,
                reals,
                start,
                index,
                cma_index,
                seed,
                lambda: signals.received is not None,
                search,
                scenario.n_psc,
                tuple(state["log"]),
            )
            try:
                res = stage.run(job)
            except algorithms.Stopped:
                rerun = "; --resume reruns it from its start" if ckpt is not None else ""
                raise RunInterrupted(
                    str(signals.received),
                    scenario.generations,
                    scenario.generations,
                    ckpt,
                    f"in stage {index + 1}/{len(names)} ({name}{rerun})",
                ) from None
            state["genes"], state["reals"] = res.genes, res.reals
            # moved: the sequence changed since the last CMA-ES that ran (which clears it)
            moved = name == "refine" and (res.changed or bool(state["log"][-1].get("moved", True)))
            entry.update(rollouts=problem.rollouts - done_before, fitness=res.fitness, changed=res.changed, moved=moved)
            base = history[-1].evaluations if history else 0
            for step in res.steps:
                line = Generation(
                    len(history) + 1,
                    base + 1 + step.rollouts,
                    step.best_fitness,
                    step.best_objective,
                    step.best_violation,
                    step.feasible_fraction,
                    step.mean_objective_feasible,
                    name,
                )
                history.append(line)
                if callback is not None:
                    callback(line)
        state["log"].append(entry)
        state["next"] = index + 1
        if save is not None:
            save()
        said = (
            f"stage {index + 1}/{len(names)} {name}: best fitness {entry['fitness']:.6g}"
            f"{' (skipped)' if entry['skipped'] else ''}, {entry['rollouts']} rollouts"
        )
        if show:
            sys.stderr.write(said + "\n")
        else:
            log.info(said)
        if signals.received is not None:
            raise RunInterrupted(
                signals.received,
                scenario.generations,
                scenario.generations,
                ckpt,
                f"after stage {index + 1}/{len(names)} ({name})",
            )
