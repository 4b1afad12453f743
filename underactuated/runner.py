"""A run into a run directory: ``run_into`` is the one place a run goes into a folder
(``underactuated run`` and each cell of a sweep call it; ``results`` describes the folder).

``run_dir_config`` reads the config and seed of the run a run directory holds (to resume it:
``underactuated run RUN_DIR --resume``).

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
import dataclasses
import json
from pathlib import Path
from typing import TYPE_CHECKING

from .exceptions import EngineMismatch, UnderactuatedError
from .run_record import check_recordable
from .rundir import RunLock
from .scenario import ERD_PREFIX, ScenarioConfig
from .search import MAX_MEMORY, MAX_RK4_STEPS, optimize
from .search.checkpoint import FILE as CHECKPOINT
from .trajectory_csv import check_csv_layout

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
    csv_layout: str = "toolkit",
    lock: RunLock | None = None,
) -> Result:
    """Run ``scenario`` into the run directory ``out`` (module doc) and return its result.

    Args:
        scenario: the task.
        out: the run directory; its checkpoints and, at the end, its result go there.
        seed, resume, progress, limits, time_limit, stagnation: as in ``search.optimize``
            (``resume``: from ``out``'s checkpoint).
        figures, html, csv_layout: as in ``Result.save``: the PNG figures, ``animation.html``,
            ``trajectory.csv``'s columns (checked before the search starts, with everything else a
            save needs: ``run_record.check_recordable``).
        lock: the ``RunLock`` on ``out`` the caller holds (a sweep cell takes its own, waiting
            for a busy cell); None: take ``RunLock(out)`` here, for the whole run.

    Raises:
        EngineMismatch: the run's cross-check failed; its result was saved (no figures) first.
        RunInterrupted: the search stopped (Ctrl-C, SIGTERM); its last checkpoint stays in ``out``.
    """
    out = Path(out)
    check_csv_layout(csv_layout)
    check_recordable(scenario, figures=figures, html=html)  # a save that would fail, before any rollout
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
        result.save(out, force=True, figures=figures, html=html, csv_layout=csv_layout)
    return result


def run_dir_config(run_dir: str | Path) -> tuple[ScenarioConfig, int]:
    """The config and seed of the run in the run directory ``run_dir``, to resume or extend it:
    its ``checkpoint.json``'s (where the search stands; a finished run keeps its checkpoint too),
    else its ``result.json``'s. The robot comes from the run's own ``robot.urdf`` when it has one
    (as ``Result.load`` does), so a URDF moved since still resumes.

    Raises:
        UnderactuatedError: ``run_dir`` is not a directory, holds neither file, or one that
            cannot be read.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UnderactuatedError(f"{str(run_dir)!r} is not a run directory (no such directory)")
    ckpt, result = run_dir / CHECKPOINT, run_dir / "result.json"
    if not ckpt.is_file():
        if not result.is_file():
            raise UnderactuatedError(
                f"{str(run_dir)!r} is a directory but not a run directory: it holds neither {CHECKPOINT} nor "
                "result.json"
            )
        from .results import Result  # here: reading the run record loads its views' modules

        done = Result.load(run_dir)
        return done.scenario.config, done.seed
    try:
        doc = json.loads(ckpt.read_text(encoding="utf-8"))
        config, seed = ScenarioConfig.from_dict(doc["config"]), doc["seed"]
    except (OSError, ValueError, KeyError, TypeError) as exc:  # ScenarioError is a ValueError
        raise UnderactuatedError(f"{ckpt} cannot be read as a checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise UnderactuatedError(f"{ckpt}: seed = {seed!r}, expected an integer")
    copy = run_dir / "robot.urdf"
    if copy.is_file() and not str(config.robot).startswith(ERD_PREFIX):  # its loader finds the meshes
        config = dataclasses.replace(config, robot_file=str(copy.resolve()))
    gravity = (doc.get("robot") or {}).get("gravity") if isinstance(doc.get("robot"), dict) else None
    if config.gravity is None and isinstance(gravity, list) and len(gravity) == 3:  # no URDF holds it
        config = dataclasses.replace(config, robot_gravity=tuple(float(g) for g in gravity))
    return config, seed
