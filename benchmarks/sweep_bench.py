"""The same cells run serially in one process and as a sweep on a local Dask cluster, side by side.

    python benchmarks/sweep_bench.py [--cells 8] [--workers 2] [--scenario paper-4.1-obstacle] [--set k=v ...] [--json]

Three timings of the same cells (seeds 0..cells-1), in this order, each from an empty folder:
  serial        run_cell for each cell in this process, the kernel on all of numba's threads
                (what a loop over `underactuated run` does, without the interpreter start-ups);
  serial 1-th   the same with one kernel thread (what each sweep worker gets);
  sweep         sweep() on an embedded LocalCluster of --workers single-threaded processes,
                cluster start-up and worker imports included.
Prints the ratios (with and without the cluster's start-up, timed apart); the sweep machinery's
overhead per cell: the waits before a worker starts a cell (after the sweep call, or after its
previous cell) and from a cell's end until the client has its row, summed over cells / cells; the
workers' idle time per cell ((workers x the cells' wall - their own times) / cells, the uneven end
included); and this machine's ceiling: workers x a cell's time alone / its time beside the
others. Every cell's genes are checked equal across the three.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numba

from underactuated.scenario import parse_overrides
from underactuated.sweep import _local_client, cells, claim, close_local, load_sweep, run_cell, sweep


def serial(spec, out: Path, threads: int | None) -> tuple[float, list[dict]]:
    todo = cells(spec)
    claim(out, spec, todo)
    before = numba.get_num_threads()
    if threads:
        numba.set_num_threads(threads)
    try:
        t = time.perf_counter()
        rows = [run_cell(c, str(out)) for c in todo]
        return time.perf_counter() - t, rows
    finally:
        numba.set_num_threads(before)


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--cells", type=int, default=8)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scenario", default="paper-4.1-obstacle")
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    if a.cells < 1 or a.workers < 1:
        p.error("--cells and --workers must be >= 1")
    spec = load_sweep({"scenario": a.scenario, "set": parse_overrides(a.set), "axes": {"seed": list(range(a.cells))}})
    with tempfile.TemporaryDirectory() as tmp:
        t_serial, rows_serial = serial(spec, Path(tmp) / "serial", None)
        t_one, rows_one = serial(spec, Path(tmp) / "serial1", 1)
        t = time.perf_counter()
        cluster, client = _local_client(a.workers)  # what sweep() starts, timed apart
        t_start = time.perf_counter() - t
        try:
            t = time.perf_counter()
            t0 = time.time()
            got: dict[str, float] = {}  # when the client had each row (Unix time, as the rows' stamps)
            table = sweep(
                spec,
                client,
                out=Path(tmp) / "sweep",
                progress=False,
                on_row=lambda r: got.setdefault(r["cell"], time.time()),
            )
            t_cells = time.perf_counter() - t
        finally:
            close_local(cluster, client)  # as sweep() tears its own down
        t_sweep = t_start + t_cells
    for rows in (rows_serial, rows_one, table.rows):
        bad = [r for r in rows if r["status"] != "ok"]
        if bad:
            print(f"a cell failed: {bad[0]['error']}", file=sys.stderr)
            return 1
    genes = [r["genes"] for r in rows_serial]
    same = genes == [r["genes"] for r in rows_one] == [r["genes"] for r in table.rows]
    busy = sum(r["cell_time_s"] for r in table.rows)
    # the machinery itself: the wait before a worker starts a cell (after the sweep call, or after its
    # previous cell), and the wait from a cell's end until the client has its row
    waits = []
    for w in {r["worker"] for r in table.rows}:
        mine = sorted((r for r in table.rows if r["worker"] == w), key=lambda r: r["started"])
        waits += [mine[0]["started"] - t0] + [b["started"] - a["finished"] for a, b in zip(mine, mine[1:])]
    collect = [got[r["cell"]] - r["finished"] for r in table.rows]
    alone = sum(r["cell_time_s"] for r in rows_one) / len(rows_one)
    together = busy / len(table.rows)
    report = {
        "cells": a.cells,
        "workers": a.workers,
        "scenario": a.scenario,
        "set": a.set,
        "numba_threads_serial": numba.get_num_threads(),
        "serial_s": t_serial,
        "serial_1thread_s": t_one,
        "sweep_s": t_sweep,
        "speedup_vs_serial": t_serial / t_sweep,
        "speedup_vs_serial_1thread": t_one / t_sweep,
        "startup_s": t_start,
        "speedup_vs_serial_after_startup": t_serial / t_cells,
        "idle_per_cell_s": (a.workers * t_cells - busy) / a.cells,
        "dispatch_wait_mean_s": sum(waits) / len(waits),
        "collection_wait_mean_s": sum(collect) / len(collect),
        "overhead_per_cell_s": (sum(waits) + sum(collect)) / a.cells,
        "cell_alone_1thread_s": alone,
        "cell_on_worker_s": together,
        "ceiling_speedup_vs_serial_1thread": a.workers * alone / together,
        "same_genes": same,
    }
    if a.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{a.cells} cells of {a.scenario} {' '.join(a.set)}")
        print(f"  serial, one process ({report['numba_threads_serial']} kernel threads): {t_serial:8.1f} s")
        print(f"  serial, one process (1 kernel thread):  {t_one:8.1f} s")
        print(
            f"  sweep on {a.workers} local workers:            {t_sweep:8.1f} s "
            f"(cluster start and worker imports {t_start:.1f} s, cells {t_cells:.1f} s)"
        )
        print(
            f"  speed-up: {report['speedup_vs_serial']:.2f}x vs serial, "
            f"{report['speedup_vs_serial_1thread']:.2f}x vs serial on 1 thread "
            f"({report['speedup_vs_serial_after_startup']:.2f}x vs serial after the cluster's start)"
        )
        print(
            f"  sweep overhead per cell: {report['overhead_per_cell_s']:.3f} s (waiting for dispatch "
            f"{report['dispatch_wait_mean_s']:.3f} s, for collection {report['collection_wait_mean_s']:.3f} s on "
            f"average); idle workers per cell, the last cells' imbalance included: {report['idle_per_cell_s']:.2f} s"
        )
        print(
            f"  a cell alone on 1 thread {alone:.2f} s, on a worker beside the others {together:.2f} s: "
            f"this machine's ceiling for {a.workers} workers is {report['ceiling_speedup_vs_serial_1thread']:.2f}x "
            "vs serial on 1 thread"
        )
        print(f"  same genes in all three: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
