"""The Dask task: ``run_cell`` runs one cell into its run directory (under the cell's lock, one
cell at a time per process) and returns its row; ``prepare_worker`` warms a worker up, and
``quiet_worker`` silences it before its cluster is torn down (``quiet_logs``)."""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import shlex
import socket
import threading
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from .. import __version__
from ..exceptions import UnderactuatedError
from ..results import check_run
from ..rundir import LOCK_FILE, RunLock, atomic_write
from ..runner import run_into
from ..scenario import Scenario, ScenarioConfig
from ..search.checkpoint import FILE as CHECKPOINT
from ..search.checkpoint import load as load_checkpoint
from .cells import Cell
from .spec import SWEEP_FILE
from .table import doc_columns


# ------------------------------------------------------------------------------------- rows
def cell_row(cell: Cell, run_dir: Path, doc: Mapping[str, Any] | None, **info: Any) -> dict[str, Any]:
    row: dict[str, Any] = {
        "cell": cell.dirname,
        "index": cell.index,
        "status": "failed",
        "error": None,
        "worker": None,
        "cell_time_s": None,
        "started": None,
        "finished": None,
        "reused": False,
        "resumed": False,
        "run_dir": str(run_dir),
        "seed": cell.seed,
        "n_joints": None,
    }
    row.update({f"axis.{k}": v for k, v in cell.values})
    row.update(info)
    if doc is not None:  # the row's own columns win over the cell's metric keys (table.doc_columns)
        row.update(doc_columns(doc, row))
    return row


def complete(run_dir: Path, cell: Cell) -> dict[str, Any] | None:
    """The ``result.json`` of this cell if the directory holds its complete result, else None."""
    try:
        mark = json.loads((run_dir / "cell.json").read_text(encoding="utf-8"))
        doc = check_run(run_dir)  # result.json loads as a valid result; trajectory.npz's headers fit it
        doc_columns(doc)  # and its row's values have their types
    except (OSError, ValueError, RecursionError, UnderactuatedError):
        return None
    if not (isinstance(mark, dict) and mark.get("key") == cell.key and isinstance(doc, dict)):
        return None
    if doc.get("seed") != cell.seed or not isinstance(doc.get("metrics"), dict):
        return None
    if (doc["metrics"].get("cross_check") or {}).get("agree") is False:  # kept by a failed run: rerun it
        return None
    return doc


_CELL_LOCK = threading.Lock()  # one cell at a time per process: the compiled kernel's threads are its own


def _worker_name() -> tuple[str, int]:
    """The Dask worker's address and thread count (the process when not on a worker)."""
    try:
        from distributed import get_worker  # the optional [sweep] extra, on a worker only

        w = get_worker()
        return str(w.address), int(w.state.nthreads)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}", 0


def run_cell(cell: Cell, out: str, version: str | None = None) -> dict[str, Any]:
    """Run one cell into ``out/cells/<cell.dirname>`` (the Dask task; ``sweep`` module doc) and
    return its row. A complete result already there is returned as it is (``reused``); a
    checkpoint is resumed; an error of the cell itself is returned in the row (``status``
    ``"failed"``), not raised."""
    start = time.perf_counter()
    worker, nthreads = _worker_name()
    root = Path(out)
    run_dir = root / "cells" / cell.dirname
    if version is not None and version != __version__:
        return cell_row(
            cell,
            run_dir,
            None,
            worker=worker,
            error=(
                f"this worker has underactuated {__version__}, the sweep {version}: install the same version on every "
                "worker"
            ),
        )
    if not (root / SWEEP_FILE).is_file():
        return cell_row(
            cell,
            run_dir,
            None,
            worker=worker,
            error=(
                f"the sweep folder {str(root)!r} is not visible on worker {worker}: workers need the folder on a "
                "shared file system"
            ),
        )
    done = complete(run_dir, cell)
    if done is not None:
        return cell_row(
            cell, run_dir, done, status="ok", reused=True, worker=worker, cell_time_s=time.perf_counter() - start
        )
    with _CELL_LOCK:
        if nthreads:  # on a worker: its threads for the kernel, one cell at a time (else the caller's)
            import numba  # loaded with the kernel on first use, not by import underactuated(.sweep)

            numba.set_num_threads(max(1, min(nthreads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
        began = time.time()
        try:
            with _take(run_dir, worker) as lock:
                mark = {"key": cell.key, "index": cell.index, "values": dict(cell.values), "seed": cell.seed}
                atomic_write(
                    run_dir / "cell.json", (json.dumps({**mark, "running_on": worker}, indent=2) + "\n").encode()
                )
                base_dir = None
                if cell.urdf is not None:
                    atomic_write(run_dir / "arm.urdf", cell.urdf.encode())
                    base_dir = str(run_dir.resolve())
                scenario = Scenario.from_config(ScenarioConfig.from_dict(dict(cell.config), base_dir=base_dir))
                check_arm(cell, scenario)
                resume = (run_dir / CHECKPOINT).is_file()
                if resume:
                    check_checkpoint(run_dir, scenario, cell.seed)
                # an EngineMismatch run is kept for inspection, as `run` keeps it (and run again later)
                run_into(
                    scenario, run_dir, seed=cell.seed, resume=resume, progress=False, figures=cell.figures, lock=lock
                )
                doc = json.loads((run_dir / "result.json").read_text(encoding="utf-8"))
                took = time.perf_counter() - start
                info = {
                    "worker": worker,
                    "cell_time_s": took,
                    "started": began,
                    "finished": time.time(),
                    "resumed": resume,
                }
                atomic_write(run_dir / "cell.json", (json.dumps({**mark, **info}, indent=2) + "\n").encode())
            return cell_row(cell, run_dir, doc, status="ok", **info)
        except CellBusy:
            raise  # not the cell's failure: the sweep submits it again
        except Exception as exc:  # noqa: BLE001 - a cell's own failure is its row, the sweep goes on
            return cell_row(
                cell,
                run_dir,
                None,
                worker=worker,
                error=f"{type(exc).__name__}: {exc}",
                cell_time_s=time.perf_counter() - start,
                started=began,
                finished=time.time(),
            )


def check_arm(cell: Cell, scenario: Scenario) -> None:
    """Refuse to run ``cell`` with another arm than the one planned: its robot file edited since
    the sweep was planned (the cell's key, ``arm_sha256``, covers the planned URDF text)."""
    if cell.arm_sha256 is None:
        return
    now = hashlib.sha256(scenario.arm.urdf.encode()).hexdigest()
    if now != cell.arm_sha256:
        raise UnderactuatedError(
            f"the robot {str(cell.config.get('robot'))!r} is not the arm this cell was planned with (its URDF's "
            f"SHA-256 is now {now[:12]}..., planned {cell.arm_sha256[:12]}...): the file changed since the sweep "
            "started; restore it, or run the sweep again to plan the cells with the new arm"
        )


def check_checkpoint(run_dir: Path, scenario: Scenario, seed: int) -> None:
    """Refuse a ``checkpoint.json`` in a cell folder that is not this cell's (another scenario,
    setting or seed, or not a checkpoint at all), naming the folder to delete."""
    try:
        load_checkpoint(run_dir / CHECKPOINT, scenario, seed)
    except UnderactuatedError as exc:
        why = str(exc).split(". Resume with")[0].split("; delete it")[0]
        raise UnderactuatedError(
            f"the cell folder {str(run_dir)!r} holds a {CHECKPOINT} that is not this cell's ({why}); delete that "
            f"cell folder (rm -r {shlex.quote(str(run_dir))}) and run the sweep again: the cell then starts afresh"
        ) from None


class CellBusy(UnderactuatedError):
    """A cell's directory is locked by a run that may still be going on (another worker the
    scheduler still knows); the sweep submits the cell again later."""


#: Seconds a task waits for a busy cell's lock before it gives the cell back to the sweep.
BUSY_WAIT = 10.0


@contextlib.contextmanager
def _take(run_dir: Path, worker: str) -> Iterator[Any]:
    """The cell's ``RunLock``, taken. A lock of a dead process on this host is stale (``RunLock``);
    one from another host is stale when the worker that wrote it (``cell.json``'s ``running_on``)
    is no longer one of the scheduler's workers. Otherwise wait ``BUSY_WAIT`` s, then ``CellBusy``."""
    run_dir.mkdir(parents=True, exist_ok=True)
    end = time.monotonic() + BUSY_WAIT
    while True:
        lock = RunLock(run_dir)
        try:
            lock.acquire()
            break
        except UnderactuatedError as exc:
            if "in use" not in str(exc):
                raise
            try:
                holder = json.loads((run_dir / "cell.json").read_text(encoding="utf-8")).get("running_on")
            except (OSError, ValueError, AttributeError):
                holder = None
            live = _live_workers()
            if holder and holder != worker and live is not None and holder not in live:
                os.unlink(run_dir / LOCK_FILE)  # its worker is gone from the cluster: nobody runs it
                continue
            if time.monotonic() > end:
                raise CellBusy(f"cell {run_dir.name}: {exc}") from None
            time.sleep(0.5)
    try:
        yield lock
    finally:
        lock.release()


def _live_workers() -> set[str] | None:
    """Addresses of the scheduler's workers (None when not on a Dask worker)."""
    try:
        from distributed import get_client, get_worker  # the optional [sweep] extra, on a worker only

        get_worker()
    except (ImportError, ValueError):
        return None
    return set(get_client().nthreads())  # every worker's address


def prepare_worker() -> None:
    """Import what a cell needs (Pinocchio, pymoo, the kernel) on a worker ahead of its first cell."""
    from .. import kernel, search  # noqa: F401 - deferred: these imports are the call's job


#: The loggers a cluster's teardown silences: Dask's, and tornado's (its event loop's callbacks).
TEARDOWN_LOGGERS = ("distributed", "tornado")


def quiet_logs(level: int = logging.CRITICAL) -> dict[str, int]:
    """Raise the ``TEARDOWN_LOGGERS`` and every logger under them that has a level of its own to
    ``level`` at least, in this process; return their former levels (for ``restore_logs``).

    A teardown cuts heartbeats and comms short, and Dask logs each as an error with its traceback
    ("Failed to communicate with scheduler during heartbeat", ``CommClosedError``): noise once
    every result is in."""
    names = set(TEARDOWN_LOGGERS)
    for name, logger in list(logging.Logger.manager.loggerDict.items()):
        if isinstance(logger, logging.Logger) and logger.level and name.startswith(tuple(f"{n}." for n in names)):
            names.add(name)
    former = {name: logging.getLogger(name).level for name in sorted(names)}
    for name, old in former.items():
        logging.getLogger(name).setLevel(max(old, level))
    return former


def restore_logs(former: Mapping[str, int]) -> None:
    """Put back the levels ``quiet_logs`` returned."""
    for name, old in former.items():
        logging.getLogger(name).setLevel(old)


def quiet_worker() -> None:
    """Run on every worker (``Client.run``) before its cluster closes: ``quiet_logs`` there, for
    good (the worker process ends with the cluster)."""
    quiet_logs()
