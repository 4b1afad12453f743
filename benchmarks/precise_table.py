"""The precise search against the paper-faithful one, seed by seed, as a Markdown table.

    python benchmarks/precise_table.py [--seeds 0-4] [--tasks obstacle,tracking] [--set k=v ...]
                                       [--no-paper] [--json FILE]

For each task and seed it runs the paper-faithful built-in (``paper-4.1-obstacle`` or
``paper-4.2-tracking``) and its precise twin (``...-precise``) one after the other in this
process, and prints the end state, the clearance or deviation, E, the rollouts of each stage and
the wall time, with the ratios precise / paper-faithful measured side by side. A "targets" column
says which of the issue's targets each precise run meets. ``--set`` overrides settings of the
precise scenarios only (``--set search.cmaes_rollouts=[10000,3000]``); ``--no-paper`` skips the
paper-faithful runs (ratios are then not measured). ``--repeat R`` runs each pair R times,
alternating (paper, precise, paper, precise, ...), and reports each search's shortest wall time:
on a shared machine one slow spell otherwise moves a ratio by tenths (the answers of the R runs
are the same, one seed one result, and the script checks it). Every run starts with its engine's
reuse cache cleared: a repeat would otherwise find the first run's rows cached.
"""

from __future__ import annotations

import argparse
import json
import sys

from underactuated import load_scenario, optimize
from underactuated.scenario import parse_overrides

TASKS = {
    "obstacle": ("paper-4.1-obstacle", "paper-4.1-obstacle-precise"),
    "tracking": ("paper-4.2-tracking", "paper-4.2-tracking-precise"),
}
BUDGET = 60_000


def targets(task: str, m: dict, e_ratio: float, wall_ratio: float) -> str:
    """The issue's targets a precise run misses ('all' when it meets them)."""
    miss = []
    vmax = m["final_velocity_max"]
    if task == "obstacle":
        miss += ["final error"] * (m["final_error"] > 1e-3) + ["at rest"] * (vmax > 5e-3)
        miss += ["clearance"] * (m["min_clearance"] is None or m["min_clearance"] < 0.01)
        miss += ["wall time"] * (wall_ratio > 2.5)
    else:
        miss += ["deviation"] * (m["max_path_deviation"] is None or m["max_path_deviation"] > 0.010)
        miss += ["final error"] * (m["final_error"] > 2.5e-3)
    miss += ["budget"] * (m["rollouts"] > BUDGET) + ["E"] * (e_ratio > 1.3)
    return "all" if not miss else "misses " + ", ".join(miss)


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--tasks", default="obstacle,tracking")
    p.add_argument("--json", default=None, help="also append one JSON line per pair of runs to this file")
    p.add_argument("--set", action="append", default=[], help="override a setting of the precise scenarios")
    p.add_argument("--no-paper", action="store_true", help="run the precise scenarios only")
    p.add_argument("--repeat", type=int, default=1, help="runs of each pair (the shortest wall time counts)")
    a = p.parse_args(argv)
    overrides = parse_overrides(a.set)
    lo, _, hi = a.seeds.partition("-")
    seeds = range(int(lo), int(hi or lo) + 1)
    print(
        "| task | seed | search | final error (rad) | max abs qd(T) (rad/s) | clearance / deviation (m) | E "
        "| E ratio | rollouts (per stage) | wall (s) | wall ratio | feasible | targets |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for task in a.tasks.split(","):
        paper, precise = load_scenario(TASKS[task][0]), load_scenario(TASKS[task][1], **overrides)
        for seed in seeds:
            runs: dict = {}
            for _ in range(max(a.repeat, 1)):
                for label, sc in (("paper", paper), ("precise", precise)):
                    if label == "paper" and a.no_paper:
                        continue
                    engine = sc.engine_for(None)
                    if hasattr(engine, "clear_cache"):
                        engine.clear_cache()
                    m = optimize(sc, seed=seed, progress=False).metrics
                    if label in runs:
                        if m["E"] != runs[label]["E"] or m["final_q"] != runs[label]["final_q"]:
                            print(f"error: {label} seed {seed} gave another answer on a repeat", file=sys.stderr)
                            return 1
                        m = {
                            **runs[label],
                            "wall_time_s": min(runs[label]["wall_time_s"], m["wall_time_s"]),
                            "wall_times_s": runs[label]["wall_times_s"] + [m["wall_time_s"]],
                        }
                    else:
                        m = {**m, "wall_times_s": [m["wall_time_s"]]}
                    runs[label] = m
            base = runs.get("paper")
            for label, m in runs.items():
                e_ratio = m["E"] / base["E"] if base else float("nan")
                wall_ratio = m["wall_time_s"] / base["wall_time_s"] if base else float("nan")
                geo = m["min_clearance"] if task == "obstacle" else m["max_path_deviation"]
                per = " + ".join(f"{s['rollouts']}" + (" (skipped)" if s["skipped"] else "") for s in m["stages"])
                met = targets(task, m, e_ratio, wall_ratio) if label == "precise" else ""
                print(
                    f"| {task} | {seed} | {label} | {m['final_error']:.2e} | {m['final_velocity_max']:.2e} | "
                    f"{geo:.5f} | {m['E']:.4g} | {e_ratio:.3f} | {m['rollouts']} = {per} | {m['wall_time_s']:.1f} | "
                    f"{wall_ratio:.2f} | {m['feasible']} | {met} |",
                    flush=True,
                )
            if a.json:
                with open(a.json, "a") as fh:
                    fh.write(
                        json.dumps({"task": task, "seed": seed, "overrides": overrides, "runs": runs}, default=float)
                        + "\n"
                    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
