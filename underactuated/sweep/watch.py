"""Waiting on a sweep's tasks, bounded: ``run_tasks`` submits the cells to a Dask client, hands
each row back as its cell finishes, resubmits a task that died outside its cell, and ends
whatever the cluster does. A scheduler that is lost or stops answering, a cluster without any
worker for ``NO_WORKERS_WAIT`` seconds, and SIGINT or SIGTERM (``search.stop.Signals``) end the
wait with a ``Stop`` saying why; the driver then records every cell not finished as failed,
writes the table and raises ``ClusterLost`` or ``SweepInterrupted``."""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ..exceptions import UnderactuatedError
from .cells import Cell
from .worker import CellBusy

#: Seconds between two looks at the futures and the signals while nothing finishes.
POLL = 0.2
#: Seconds without a finished cell after which the scheduler is asked whether it is alive and
#: how many workers it has (and again every as many seconds).
PROBE_EVERY = 5.0
#: Seconds a probe of the scheduler, or the fetch of a finished cell's row, may take: longer, and
#: the scheduler counts as lost.
PROBE_TIMEOUT = 30.0
#: Seconds the sweep waits while the cluster has no worker at all (none joined, or all died and
#: none came back) before it ends, the cells not run recorded as failed.
NO_WORKERS_WAIT = 600.0


class ClusterLost(UnderactuatedError):
    """A sweep's Dask cluster was lost (its scheduler gone or not answering, or no worker left):
    the sweep ended early. ``table`` holds a row of every cell, those not finished recorded as
    failed; it was written to the sweep folder. The same command continues the sweep."""

    def __init__(self, message: str, table: Any = None):
        self.table = table
        super().__init__(message)


class SweepInterrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a sweep: no cell was submitted after it, the table of the cells
    finished was written (the others recorded as failed), and finished cells are kept.

    A ``KeyboardInterrupt``, as ``RunInterrupted`` is. Attributes: ``signal`` (its name),
    ``finished`` and ``total`` (cells), ``table`` (the ``SweepTable`` written), ``exit_code`` (130
    for SIGINT, 143 for SIGTERM)."""

    def __init__(self, signal: str, finished: int, total: int, table: Any = None, where: str = ""):
        self.signal, self.finished, self.total, self.table = signal, finished, total, table
        self.exit_code = 143 if signal == "SIGTERM" else 130
        super().__init__(
            f"interrupted by {signal}: {finished} of {total} cells finished"
            + (f", the others not run; wrote {where}" if where else "")
        )


@dataclass(frozen=True)
class Stop:
    """Why ``run_tasks`` ended before every cell finished: ``kind`` ``"lost"`` (the cluster) or
    ``"signal"`` (``reason`` is then the signal's name)."""

    kind: str
    reason: str


def retryable() -> tuple[type[BaseException], ...]:
    """Errors of a task that died outside its cell: its worker was lost, or the cell was busy."""
    kinds: list[type[BaseException]] = [CellBusy]
    for module, name in (
        ("distributed", "KilledWorker"),
        ("distributed.scheduler", "KilledWorker"),
        ("distributed.comm.core", "CommClosedError"),
        ("distributed.client", "FutureCancelledError"),
        ("concurrent.futures", "CancelledError"),
    ):
        with contextlib.suppress(ImportError, AttributeError):
            kinds.append(getattr(__import__(module, fromlist=[name]), name))
    return tuple(kinds)


def _alive(client: Any) -> bool:
    """The client still holds its connection to the scheduler (it cancels every future when the
    connection drops, and tries to reconnect meanwhile: status ``connecting``)."""
    return getattr(client, "status", "running") == "running"


def cancel(client: Any, futures: Sequence[Any], timeout: float = 5.0) -> None:
    """Cancel ``futures`` without waiting more than ``timeout`` s (a scheduler that does not
    answer holds the call; the cluster forgets a closed client's tasks anyway)."""
    if not futures:
        return

    def go() -> None:
        with contextlib.suppress(Exception):
            client.cancel(list(futures))

    t = threading.Thread(target=go, name="underactuated-cancel-cells", daemon=True)
    t.start()
    t.join(timeout)


def run_tasks(
    client: Any,
    pending: Sequence[Cell],
    submit: Callable[[Cell], Any],
    retries: int,
    record: Callable[[Cell, dict[str, Any]], None],
    failed_row: Callable[[Cell, str], dict[str, Any]],
    finished_on_disk: Callable[[Cell], dict[str, Any] | None],
    say: Callable[[str], Any],
    signals: Any,
    address: str,
) -> Stop | None:
    """Run ``pending`` on ``client`` and ``record`` each cell's row as it finishes; None when
    every cell has its row, else the ``Stop`` that ended the wait early (the cells without a row
    are the driver's to record). A task that died outside its cell is resubmitted up to
    ``retries`` times (``say`` tells it), unless its cell is complete on disk already
    (``finished_on_disk``: its row, or None) or the scheduler is gone; then it is the cell's
    ``failed_row``. ``signals.received`` (a signal's name) stops the submissions and the wait."""
    import distributed  # the optional [sweep] extra, checked by the driver

    kinds: tuple[type[BaseException], ...] = (*retryable(), TimeoutError)  # TimeoutError: a row not fetched
    futures: dict[Any, Cell] = {}
    tries = {c.index: 0 for c in pending}
    for c in pending:
        if signals.received:
            break
        futures[submit(c)] = c
    queue = distributed.as_completed(list(futures))
    last = time.monotonic()  # the last finished cell or probe
    idle_since: float | None = None  # since when the cluster has had no worker

    def lost(reason: str) -> Stop:
        cancel(client, list(futures))
        return Stop("lost", reason)

    while futures:
        if signals.received:
            cancel(client, list(futures))
            return Stop("signal", str(signals.received))
        batch = queue.next_batch(block=False)
        if not batch:
            if not _alive(client):
                return lost(f"lost the Dask scheduler at {address}: its connection dropped")
            now = time.monotonic()
            if now - last >= PROBE_EVERY:
                last = now
                try:
                    workers = len(client.nthreads(callback_timeout=PROBE_TIMEOUT))
                except Exception as exc:  # noqa: BLE001 - whatever the comm raises: the scheduler is not answering
                    why = "no answer" if isinstance(exc, TimeoutError) else f"{type(exc).__name__}: {exc}"
                    return lost(
                        f"lost the Dask scheduler at {address}: it did not answer within {PROBE_TIMEOUT:g} s "
                        f"({' '.join(why.split())})"
                    )
                idle_since = None if workers else (idle_since if idle_since is not None else now)
                if idle_since is not None and now - idle_since >= NO_WORKERS_WAIT:
                    return lost(
                        f"the Dask scheduler at {address} has had no worker for {now - idle_since:.0f} s "
                        f"(sweep.watch.NO_WORKERS_WAIT = {NO_WORKERS_WAIT:g}); start workers (dask worker {address})"
                    )
            time.sleep(POLL)
            continue
        last, idle_since = time.monotonic(), None
        for fut in batch:
            c = futures.pop(fut)
            try:
                row = fut.result(timeout=PROBE_TIMEOUT)
            except kinds as exc:  # the task died outside the cell (its worker, a busy lock)
                why = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
                on_disk = finished_on_disk(c)
                if on_disk is not None:  # it finished, but its row was lost on the way back
                    row = on_disk
                elif not _alive(client):
                    futures[fut] = c  # not finished: the driver records it
                    return lost(f"lost the Dask scheduler at {address}: its connection dropped")
                elif tries[c.index] < retries and not signals.received:
                    tries[c.index] += 1
                    say(f"cell {c.dirname} ({c.label()}): {why}; resubmitted ({tries[c.index]} of {retries})")
                    again = submit(c)
                    futures[again] = c
                    queue.add(again)
                    continue
                else:
                    row = failed_row(c, why)
            except Exception as exc:  # noqa: BLE001 - e.g. a worker that cannot load the task: recorded
                row = failed_row(c, f"{type(exc).__name__}: {' '.join(str(exc).split())}")
            record(c, row)
    return None
