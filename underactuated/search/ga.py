"""The GA phase of a run: its state, its checkpoints and the generation loop.

``RunState`` is what a run carries from the GA into the later stages and the final scoring: the
pymoo problem and algorithm, the history, the clock (resumed time included), the stage state
(the best row and the stage log, once the GA is done) and where checkpoints go. ``run_ga``
advances the GA generation by generation, writing ``checkpoint.json`` every ``checkpoint_every``
generations and at the end, until its budget, a stop rule or a signal ends it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pymoo.algorithms.soo.nonconvex.ga import GA

from ..exceptions import RunInterrupted, UnderactuatedError
from ..results import Generation
from ..scenario import Scenario
from ..sim.engines import Engine
from . import checkpoint
from .problem import SwitchingProblem, build_algorithm, history_line
from .progress import Progress
from .stages import skip_rest
from .stop import Signals, StopRules


@dataclass(eq=False)
class RunState:
    """A run in progress (module doc). ``stage_state`` is None while the GA runs."""

    scenario: Scenario
    seed: int
    problem: SwitchingProblem
    algorithm: GA
    ckpt: Path | None
    history: list[Generation] = field(default_factory=list)
    elapsed_before: float = 0.0
    start: float = field(default_factory=time.perf_counter)
    stage_state: dict[str, Any] | None = None

    @classmethod
    def begin(cls, scenario: Scenario, engine: Engine, seed: int, ckpt: Path | None, resume: bool) -> RunState:
        """A fresh run, or (``resume``) the one ``ckpt`` holds, validated against the scenario."""
        problem = SwitchingProblem(scenario, engine)
        algorithm = build_algorithm(scenario)
        algorithm.setup(problem, termination=("n_gen", scenario.generations), seed=seed, verbose=False)
        run = cls(scenario, seed, problem, algorithm, ckpt)
        if resume:
            if ckpt is None:
                raise UnderactuatedError("nothing to resume: no checkpoint directory was given")
            state = checkpoint.load(ckpt, scenario, seed)
            checkpoint.restore(algorithm, state)
            run.history, run.elapsed_before = list(state["history"]), state["elapsed"]
            problem.rollouts, problem.diverged = state["rollouts"], state["diverged"]
            run.stage_state = state.get("stages")
        return run

    def elapsed(self) -> float:
        """Seconds of search so far, resumed time included."""
        return self.elapsed_before + time.perf_counter() - self.start

    def save_checkpoint(self) -> None:
        """Write ``checkpoint.json`` (atomically) with the state after the last finished step."""
        assert self.ckpt is not None  # only called with a checkpoint directory
        self.ckpt.parent.mkdir(parents=True, exist_ok=True)
        checkpoint.save(
            self.ckpt,
            self.algorithm,
            self.scenario,
            self.seed,
            self.history,
            self.elapsed(),
            self.problem.rollouts,
            self.problem.diverged,
            self.stage_state,
        )


def run_ga(run: RunState, rules: StopRules, signals: Signals, show: bool) -> str:
    """Run the GA to its last generation or until a stop rule answers (module doc); then set up
    the later stages from its best row. Return why it ended (``"generations"`` or a rule's name).

    Raises:
        RunInterrupted: a signal arrived; the checkpoint after that generation is written.
    """
    sc, algorithm, history = run.scenario, run.algorithm, run.history
    stopped = "generations"
    bar = Progress(sc.generations, show, len(history), run.problem.rollouts)
    try:
        while run.stage_state is None and algorithm.has_next():
            algorithm.next()
            line = history_line(algorithm, len(history) + 1)
            history.append(line)
            bar.update(line, run.problem.rollouts)
            saved = False
            if run.ckpt is not None and (line.generation % sc.checkpoint_every == 0 or not algorithm.has_next()):
                run.save_checkpoint()
                saved = True
            rules.see(line)
            stopped = rules.reason(history, run.elapsed(), in_ga=True) or "generations"
            if signals.received is not None:
                if run.ckpt is not None and not saved:
                    run.save_checkpoint()
                raise RunInterrupted(signals.received, line.generation, sc.generations, run.ckpt)
            if stopped != "generations":
                if run.ckpt is not None and not saved:
                    run.save_checkpoint()
                break
    finally:
        bar.close()
    if run.stage_state is not None:  # resumed after the GA: what ended it
        return str(run.stage_state.get("ga_stopped") or run.stage_state.get("stopped") or "generations")
    genes, reals = run.problem.split(algorithm.opt[0].X)
    if reals is None and sc.space.n_real:  # a GA on the sequence alone: the neutral reals
        reals = sc.space.neutral[None, :]
    run.stage_state = {
        "next": 1,
        "genes": genes[0],
        "reals": None if reals is None else reals[0],
        "log": [
            {
                "stage": "ga",
                "rollouts": run.problem.rollouts,
                "skipped": False,
                "moved": True,
                "fitness": history[-1].best_fitness,
            }
        ],
    }  # the GA's best, as scored
    if stopped != "generations":
        run.stage_state["ga_stopped"] = stopped  # (a resume knows the GA ended early on purpose)
    if stopped in ("callback", "time_limit"):  # the search ends here: the later stages are skipped
        skip_rest(sc, run.stage_state, stopped)
    if len(sc.search.stages) > 1 and run.ckpt is not None:
        run.save_checkpoint()
    return stopped
