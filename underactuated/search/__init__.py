"""The search of the switching sequence: pymoo's GA, then the stages after it.

One integer seed gives one result. Without real genes and with the GA alone (the default) this
is the paper's search, bit for bit. With real genes beside the sequence (``space``: gains,
switching instants) the GA is mixed-variable, and the stages after it (``search.stages``:
``"cmaes"`` on the real genes, ``"refine"`` the single-gene refinement of the sequence) each start
from the best row so far.

Checkpoints: every ``checkpoint_every`` generations the GA's state (population, random state,
history) is written as data to ``checkpoint.json`` in the run directory (``checkpoint``);
``optimize(..., resume=True)`` validates it against the run and continues from it to the same
final result as an uninterrupted run. SIGINT (Ctrl-C) and SIGTERM finish the generation in
progress, write a checkpoint and raise ``RunInterrupted``; a second signal stops at once. After
the GA a checkpoint is written at the end of every stage; a stage interrupted part way is run
again from its start on ``--resume`` (each is deterministic, so the result is the same).

Modules, in the order data flows through them: ``problem`` (the pymoo problem, operators and
algorithm), ``progress`` (the bar and log lines), ``stop`` (stop rules and signals),
``algorithms`` (CMA-ES and the single-gene refinement as functions), ``stages`` (the stage
contract, registry and loop), ``checkpoint`` (data-only checkpoints), ``limits`` (the work a run
may take), ``ga`` (the run's state and the GA loop), ``optimize`` (the composition). The answer's metrics,
the dt/10 replay and the cross-check are ``underactuated.measure``'s.
"""

from __future__ import annotations

from ..measure import CROSS_CHECK_TOLERANCE, cross_check, finite_or_null, result_metrics  # (moved to measure/)
from .ga import RunState, run_ga
from .limits import MAX_MEMORY, MAX_RK4_STEPS, check_seed, check_work, work_estimate
from .optimize import optimize
from .problem import CategoricalMutation, SwitchingProblem, build_algorithm
from .stages import STAGES, Stage, StageJob, run_stages, stage_seed
from .stop import Signals, StopRules, StopSearch

__all__ = [
    "CROSS_CHECK_TOLERANCE",
    "MAX_MEMORY",
    "MAX_RK4_STEPS",
    "STAGES",
    "CategoricalMutation",
    "RunState",
    "Signals",
    "Stage",
    "StageJob",
    "StopRules",
    "StopSearch",
    "SwitchingProblem",
    "build_algorithm",
    "check_seed",
    "check_work",
    "cross_check",
    "finite_or_null",
    "optimize",
    "result_metrics",
    "run_ga",
    "run_stages",
    "stage_seed",
    "work_estimate",
]
