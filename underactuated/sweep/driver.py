"""Running a sweep: ``sweep`` claims its folder (``claim``), keeps the cells complete there,
submits the others as ``run_cell`` tasks to a Dask client (``connect``, or an embedded
``LocalCluster``: ``local_client``, torn down by ``close_local``), resubmits a task that died with
its worker, reports progress and writes the table."""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .. import __version__
from ..exceptions import UnderactuatedError
from ..rundir import atomic_write, refuse_symlink, safe_run_name
from ..search.stop import Signals
from . import watch
from .cells import Cell, cells
from .spec import (
    CONNECT_TIMEOUT,
    LOG_FILE,
    SWEEP_FILE,
    TABLE_CSV,
    TABLE_JSONL,
    TABLE_MD,
    SweepSpec,
    check_scheduler,
    digest,
    load_sweep,
)
from .table import SweepTable, summary_figure
from .watch import ClusterLost, Stop, SweepInterrupted
from .worker import cell_row, complete, prepare_worker, quiet_logs, quiet_worker, restore_logs, run_cell

log = logging.getLogger("underactuated.sweep")


def _install_hint() -> str:
    return (
        'sweeps run on Dask: install the sweep extra (pip install ".[sweep]" in the source tree) or '
        "pip install 'dask[distributed]'"
    )


def _require_dask() -> Any:
    try:
        import distributed
    except ImportError as exc:  # the optional extra
        raise UnderactuatedError(f"dask.distributed is not installed ({exc}); {_install_hint()}") from None
    return distributed


# ------------------------------------------------------------------------------------- sweep
#: The parts of a sweep folder the sweep writes; none may be a symbolic link (``claim``).
PARTS = (SWEEP_FILE, LOG_FILE, "cells", "figures", TABLE_CSV, TABLE_JSONL, TABLE_MD)


def claim(out: Path, spec: SweepSpec, cells_: Sequence[Cell]) -> None:
    """Make ``out`` the folder of this sweep (its ``sweep.json``: the spec and every cell's key),
    or check that it is; refuse a folder of another sweep, or one holding anything else, and a
    folder or a part of it (``PARTS``) that is a symbolic link."""
    refuse_symlink(out, "sweep folder")
    if out.exists() and not out.is_dir():
        raise UnderactuatedError(f"sweep folder {str(out)!r} exists and is not a directory")
    for part in PARTS:  # a link there would be followed: the log appended to, figures and cells written, elsewhere
        refuse_symlink(out / part, f"the sweep folder's {part}")
    mark = out / SWEEP_FILE
    same = {k: v for k, v in spec.to_dict().items() if k not in ("retries", "description")}
    identity = digest({"spec": same, "cells": [c.key for c in cells_]})
    if mark.is_file():
        try:
            held = json.loads(mark.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise UnderactuatedError(f"{mark} is not readable ({exc}); give another --out") from exc
        if held.get("identity") != identity and held.get("version") not in (None, __version__):
            raise UnderactuatedError(
                f"{str(out)!r} holds the sweep {held.get('name')!r} made by underactuated {held['version']} (this is "
                f"{__version__}): its cells would all run again; give another --out"
            )
        if held.get("identity") != identity:
            raise UnderactuatedError(
                f"{str(out)!r} holds another sweep ({held.get('name')!r}, {len(held.get('cells', []))} cells, "
                "other settings); give another --out, or remove that folder to start it afresh"
            )
        return
    if out.is_dir() and any(out.iterdir()):
        raise UnderactuatedError(
            f"sweep folder {str(out)!r} exists, is not empty and holds no sweep; give another --out"
        )
    out.mkdir(parents=True, exist_ok=True)
    written = {**spec.to_dict(), "axes": [k for k, _ in spec.axes], "values": {k: list(v) for k, v in spec.axes}}
    doc = {
        "name": spec.name,
        "identity": identity,
        "version": __version__,
        "spec": written,
        "cells": [{"cell": c.dirname, "key": c.key, "values": dict(c.values), "seed": c.seed} for c in cells_],
    }
    atomic_write(mark, (json.dumps(doc, indent=2) + "\n").encode())


def local_client(workers: int | None) -> tuple[Any, Any]:
    """An embedded LocalCluster: ``workers`` processes (default: one per core) of one thread each,
    with one BLAS/OpenMP thread; and its client."""
    distributed = _require_dask()
    import dask  # the optional [sweep] extra, checked by _require_dask just above

    n = workers or max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
    env = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
        cluster = distributed.LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.ERROR
        )
    try:
        client = distributed.Client(cluster)
    except BaseException:
        cluster.close()
        raise
    try:
        client.run(prepare_worker)  # the imports, on every worker at once, before the first cell
    except BaseException:
        close_local(cluster, client)
        raise
    return cluster, client


#: Seconds the teardown of an embedded LocalCluster waits for each step (``close_local``).
CLOSE_TIMEOUT = 20.0


def close_local(
    cluster: Any, client: Any, timeout: float = CLOSE_TIMEOUT, say: Callable[[str], Any] = log.warning
) -> None:
    """Tear an embedded LocalCluster and its client down, quietly and in order: every worker
    silences its Dask loggers first (``quiet_worker``), then the client closes, then the cluster
    (its workers retire, then its scheduler), the Dask loggers of this process silenced meanwhile
    (``quiet_logs``). A teardown cuts heartbeats and comms short, which Dask would log as errors
    with tracebacks after a sweep that went well. A step that fails or outlasts ``timeout``
    seconds is told to ``say`` in one line, not raised: the results are in by then."""
    former = quiet_logs()
    try:
        done = threading.Event()

        def quiet() -> None:
            with contextlib.suppress(Exception):  # a worker gone, or the client closed meanwhile
                client.run(quiet_worker, on_error="ignore")
            done.set()

        # a daemon thread: a worker whose event loop is held (a cell interrupted) delays nothing
        threading.Thread(target=quiet, name="underactuated-quiet-workers", daemon=True).start()
        done.wait(min(timeout, 5.0))
        for what, close in (("client", client.close), ("local cluster", cluster.close)):
            try:
                close(timeout=timeout)
            except Exception as exc:  # noqa: BLE001 - the cluster's processes end with this one anyway
                say(f"dask: the {what} did not close cleanly within {timeout:g} s ({type(exc).__name__}: {exc})")
    finally:
        restore_logs(former)


def connect(address: str, timeout: float = CONNECT_TIMEOUT) -> Any:
    """A client of the scheduler at ``address``, or a clear error within ``timeout`` seconds."""
    check_scheduler(address)
    distributed = _require_dask()
    try:
        return distributed.Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:  # TypeError: e.g. TLS settings Dask cannot use
        raise UnderactuatedError(
            f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s "
            f"({type(exc).__name__}: {exc}); is `dask scheduler` running there?"
        ) from None


class _Reporter:
    """Progress lines (done/failed/remaining, ETA) on stderr and in the sweep log."""

    def __init__(self, out: Path, total: int, skipped: int, echo: bool):
        self.total, self.done, self.failed, self.skipped = total, 0, 0, skipped
        self.start, self.echo = time.perf_counter(), echo
        self.handler = logging.FileHandler(out / LOG_FILE, encoding="utf-8")
        self.handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
        log.addHandler(self.handler)
        log.setLevel(logging.INFO)

    def say(self, text: str) -> None:
        log.info(text)
        if self.echo:
            print(text, file=sys.stderr, flush=True)

    def cell(self, row: dict[str, Any], label: str) -> None:
        self.done += row["status"] == "ok"
        self.failed += row["status"] != "ok"
        finished = self.done + self.failed
        remaining = self.total - self.skipped - finished
        elapsed = time.perf_counter() - self.start
        eta = elapsed / finished * remaining if finished else math.nan
        what = "ok" if row["status"] == "ok" else f"FAILED: {row['error']}"
        what += " (resumed from its checkpoint)" if row.get("resumed") else ""
        t = row.get("cell_time_s")
        self.say(
            f"[{finished + self.skipped}/{self.total}] done {self.done + self.skipped}, failed {self.failed}, "
            f"remaining {remaining}, ETA {_clock(eta)}  cell {row['cell']} ({label}) {what}"
            + (f" in {t:.1f} s" if t is not None else "")
            + (f" on {row['worker']}" if row.get("worker") else "")
        )

    def note(self, text: str) -> None:
        """A line for the sweep log only (the caller says it on the terminal its own way)."""
        log.info(text)

    def close(self) -> None:
        log.removeHandler(self.handler)
        self.handler.close()


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s"


def _write_outputs(out: Path, table: SweepTable) -> None:
    for part in PARTS:  # checked again: the sweep may have run for hours since ``claim``
        refuse_symlink(out / part, f"the sweep folder's {part}")
    atomic_write(out / TABLE_CSV, table.to_csv().encode())
    atomic_write(out / TABLE_JSONL, table.to_jsonl().encode())
    atomic_write(out / TABLE_MD, table.to_markdown().encode())
    png = summary_figure(table)
    if png is not None:
        (out / "figures").mkdir(exist_ok=True)
        atomic_write(out / "figures" / "summary.png", png)


def default_out(spec: SweepSpec) -> Path:
    return Path("sweeps") / safe_run_name(spec.name)


def sweep(
    spec: SweepSpec | str | Path | Mapping[str, Any],
    client: Any = None,
    *,
    out: str | Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    on_row: Callable[[dict[str, Any]], Any] | None = None,
    todo: Sequence[Cell] | None = None,
    connect_timeout: float = CONNECT_TIMEOUT,
) -> SweepTable:
    """Run every cell of ``spec`` (``load_sweep``) and return the table (also written to ``out``:
    ``table.csv``, ``table.jsonl``, ``table.md``, ``figures/summary.png``, ``sweep.log``).

    Args:
        spec: a ``SweepSpec``, a sweep file or a mapping of its keys.
        client: a ``distributed.Client`` to run on (left open); default: a client of the scheduler
            at ``scheduler`` (an address such as ``tcp://10.0.0.1:8786``) if given, else of an
            embedded ``LocalCluster`` of ``workers`` single-threaded processes (default: one per
            core); either is closed at the end.
        out: the sweep folder (default ``sweeps/<name>``); cells already complete in it are not
            run again.
        progress: print a line per finished cell on stderr (default: yes); the log gets them anyway.
        on_row: called with each row as its cell finishes.
        todo: ``cells(spec)`` if the caller has it already.
        connect_timeout: seconds to wait for the scheduler at ``scheduler`` before a clear error.
    """
    spec = load_sweep(spec)
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool) or workers < 1):
        raise UnderactuatedError(f"workers = {workers!r}: an integer >= 1 (worker processes of the local cluster)")
    if workers is not None and (client is not None or scheduler is not None):
        raise UnderactuatedError("workers sizes the local cluster: leave it out with a client or a scheduler")
    if client is None and scheduler is not None:
        check_scheduler(scheduler)  # a scheme Dask cannot use here: refused before any cell is built
    todo = list(todo) if todo is not None else cells(spec)  # every check before the folder is touched
    _require_dask()
    out = Path(out) if out is not None else default_out(spec)
    if not (
        isinstance(connect_timeout, (int, float))
        and not isinstance(connect_timeout, bool)
        and math.isfinite(connect_timeout)
        and connect_timeout > 0
    ):
        raise UnderactuatedError(f"connect_timeout = {connect_timeout!r}: seconds > 0")
    # unreachable: before the folder is claimed
    own = connect(scheduler, connect_timeout) if client is None and scheduler is not None else None
    cluster = None
    try:
        claim(out, spec, todo)
        out = out.resolve()
        rows: dict[int, dict[str, Any]] = {}
        for cell in todo:
            doc = complete(out / "cells" / cell.dirname, cell)
            if doc is not None:
                rows[cell.index] = cell_row(
                    cell,
                    out / "cells" / cell.dirname,
                    doc,
                    status="ok",
                    reused=True,
                    **_cell_info(out / "cells" / cell.dirname),
                )
        reporter = _Reporter(out, len(todo), len(rows), progress is not False)
    except BaseException:
        if own is not None:
            own.close()
        raise
    reporter.say(
        f"sweep {spec.name}: {len(todo)} cells, {len(rows)} complete already, {len(todo) - len(rows)} to run -> {out}"
    )
    stop: Stop | None = None
    address = scheduler or "the local cluster"
    stack = contextlib.ExitStack()
    # SIGINT, SIGTERM: recorded (a second one acts at once) while the cells run and the cluster closes
    signals = stack.enter_context(Signals())
    try:
        pending = [c for c in todo if c.index not in rows]
        if pending and not signals.received:
            started = time.perf_counter()
            if own is not None:
                client = own
            elif client is None:
                cluster, client = local_client(workers)
                own = client
            address = str(client.scheduler.address)
            try:
                n = len(client.nthreads(callback_timeout=watch.PROBE_TIMEOUT))
            except Exception as exc:  # noqa: BLE001 - whatever the comm raises: no scheduler to run on
                raise UnderactuatedError(
                    f"the Dask scheduler at {address} does not answer ({type(exc).__name__}: {exc}); "
                    "is `dask scheduler` running there?"
                ) from None
            reporter.say(
                f"dask: {address}, {n} workers"
                + (f", started in {time.perf_counter() - started:.1f} s" if cluster is not None else "")
                + ("; waiting for workers to join" if n == 0 else "")
            )

            def submit(c: Cell) -> Any:
                return client.submit(
                    run_cell,
                    c,
                    str(out),
                    __version__,
                    pure=False,
                    key=f"underactuated-cell-{c.dirname}-{os.urandom(3).hex()}",
                )

            def record(c: Cell, row: dict[str, Any]) -> None:
                rows[c.index] = row
                reporter.cell(row, c.label())
                if on_row is not None:
                    on_row(row)

            stop = watch.run_tasks(
                client,
                pending,
                submit,
                spec.retries,
                record,
                lambda c, why: cell_row(c, out / "cells" / c.dirname, None, error=why),
                lambda c: _finished_row(out, c),
                reporter.say,
                signals,
                address,
            )
        if stop is None and signals.received and len(rows) < len(todo):  # before any cell was submitted
            stop = watch.Stop("signal", signals.received)
        if stop is not None:
            table = _end_early(out, spec, todo, rows, stop, reporter)
        else:
            table = SweepTable(tuple(rows[c.index] for c in todo), tuple(k for k, _ in spec.axes))
            _write_outputs(out, table)
            reporter.say(
                f"sweep {spec.name}: {len(table.ok())} ok, {len(table.failed())} failed; wrote {out / TABLE_CSV}"
            )
        if stop is not None and stop.kind == "signal":
            raise SweepInterrupted(stop.reason, len(table.ok()), len(todo), table, str(out / TABLE_CSV))
        if stop is not None:
            raise ClusterLost(
                f"{stop.reason}; the sweep ended with {len(table.ok())} of {len(todo)} cells done, the others "
                f"recorded as failed in {out / TABLE_CSV}; run the same sweep again (finished cells are kept) "
                "once the cluster is back",
                table,
            )
        return table
    except KeyboardInterrupt as exc:
        if not isinstance(exc, SweepInterrupted):
            reporter.say(
                f"sweep {spec.name}: interrupted with {len(todo) - len(rows)} cells not finished; "
                "finished cells are kept, the same command continues"
            )
        raise
    finally:
        former = quiet_logs() if stop is not None else None  # a lost scheduler's comms end noisily
        try:
            if cluster is not None:
                close_local(cluster, own, say=reporter.say)
            elif own is not None:
                with contextlib.suppress(Exception):  # its scheduler may be gone: nothing left to close
                    own.close(timeout=CLOSE_TIMEOUT)
        finally:
            if former is not None:
                restore_logs(former)
            reporter.close()
            stack.close()


def _finished_row(out: Path, cell: Cell) -> dict[str, Any] | None:
    """The row of ``cell`` if its directory holds its complete result (its task's row was lost)."""
    run_dir = out / "cells" / cell.dirname
    doc = complete(run_dir, cell)
    return None if doc is None else cell_row(cell, run_dir, doc, status="ok", **_cell_info(run_dir))


def _end_early(
    out: Path, spec: SweepSpec, todo: Sequence[Cell], rows: dict[int, dict[str, Any]], stop: Any, reporter: _Reporter
) -> SweepTable:
    """The table of a sweep that ended early (``stop``): every cell without a row gets one, from
    its directory if it completed there meanwhile, else failed with the reason; written as at the
    end of a sweep (each file whole, through ``atomic_write``)."""
    why = f"interrupted by {stop.reason}" if stop.kind == "signal" else stop.reason
    for c in todo:
        if c.index not in rows:
            row = _finished_row(out, c)
            rows[c.index] = row or cell_row(
                c, out / "cells" / c.dirname, None, error=f"not finished: {why}; the same sweep run again continues it"
            )
    table = SweepTable(tuple(rows[c.index] for c in todo), tuple(k for k, _ in spec.axes))
    _write_outputs(out, table)
    reporter.note(
        f"sweep {spec.name}: ended early ({why}): {len(table.ok())} ok, {len(table.failed())} failed or not run; "
        f"wrote {out / TABLE_CSV}"
    )
    return table


def _cell_info(run_dir: Path) -> dict[str, Any]:
    """Worker and time of a finished cell, from its ``cell.json``."""
    try:
        mark = json.loads((run_dir / "cell.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return {k: mark[k] for k in ("worker", "cell_time_s", "started", "finished", "resumed") if k in mark}
