"""A run into a run directory: ``run_into`` is the one place a run goes into a folder
(``underactuated run`` and each cell of a sweep call it; ``results`` describes the folder).

The sequence: hold ``RunLock(out)`` from the start of the search to the end of the save (or the
lock on ``out`` the caller already holds), search with ``optimize`` (its checkpoints in ``out``,
resumed from there on request), then save the result into ``out`` (``Result.save``, replacing
the files of a result there: the caller has checked the folder, ``rundir.check_output_dir``).
A finished run whose metrics engine disagrees with the search engine (``EngineMismatch``) is
saved all the same, without figures, for inspection, and the error is raised again; a run that
stops in any other way (``RunInterrupted``: its checkpoint stays) saves nothing.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import TYPE_CHECKING

from .exceptions import EngineMismatch, UnderactuatedError
from .rundir import RunLock
from .search import MAX_MEMORY, MAX_RK4_STEPS, optimize

if TYPE_CHECKING:
    from .results import Result
    from .scenario import Scenario


def run_into(
    scenario: Scenario,
    out: str | Path,
    *,
    seed: int | None = None,
    resume: bool = False,
    progress: bool | None = None,
    limits: tuple[float, float] | None = (MAX_RK4_STEPS, MAX_MEMORY),
    time_limit: float | None = None,
    stagnation: int | None = None,
    figures: bool = True,
    html: bool = False,
    lock: RunLock | None = None,
) -> Result:
    """Run ``scenario`` into the run directory ``out`` (module doc) and return its result.

    Args:
        scenario: the task.
        out: the run directory; its checkpoints and, at the end, its result go there.
        seed, resume, progress, limits, time_limit, stagnation: as in ``search.optimize``
            (``resume``: from ``out``'s checkpoint).
        figures, html: as in ``Result.save``: the PNG figures, ``animation.html``.
        lock: the ``RunLock`` on ``out`` the caller holds (a sweep cell takes its own, waiting
            for a busy cell); None: take ``RunLock(out)`` here, for the whole run.

    Raises:
        EngineMismatch: the run's cross-check failed; its result was saved (no figures) first.
        RunInterrupted: the search stopped (Ctrl-C, SIGTERM); its last checkpoint stays in ``out``.
    """
    out = Path(out)
    if lock is not None and not (lock.held and lock.out == out):
        raise UnderactuatedError(f"run_into({str(out)!r}, lock=...): the lock given is not held on that directory")
    with RunLock(out) if lock is None else contextlib.nullcontext(lock):  # one run per directory
        try:
            result = optimize(
                scenario,
                seed=seed,
                checkpoint_dir=out,
                resume=resume,
                progress=progress,
                limits=limits,
                time_limit=time_limit,
                stagnation=stagnation,
            )
        except EngineMismatch as exc:  # keep the finished run for inspection, then fail
            if exc.result is not None:
                exc.result.save(out, force=True, figures=False)
            raise
        result.save(out, force=True, figures=figures, html=html)
    return result
