"""The switching motion against its optimal-control polish, seed by seed, as a Markdown table.

    python benchmarks/polish_table.py [--seeds 0-4] [--tasks obstacle,tracking]
                                      [--obstacle SCENARIO] [--tracking SCENARIO]
                                      [--set k=v ...] [--polish k=v ...] [--json FILE]

For each task and seed it runs ``optimize`` on the scenario (``paper-4.1-obstacle-precise`` and
``paper-4.2-tracking`` by default; ``--set`` overrides their settings) and then ``polish`` on the
result (``--polish`` sets ``PolishSettings`` fields, e.g. ``--polish max_iterations=100``), and
prints one row for the switching motion and one for the polished controller replayed in the
toolkit's simulator: end state, clearance or path deviation, peak torque, FDDP iterations per
continuation stage, wall time, whether FDDP converged, the same end state replayed at dt/10, and
which targets the polished motion misses. It needs the ``oc`` extra (crocoddyl).
"""

from __future__ import annotations

import argparse
import json
import sys

from underactuated import load_scenario, optimize
from underactuated.oc import PolishSettings, polish
from underactuated.scenario import parse_overrides

TASKS = {"obstacle": "paper-4.1-obstacle-precise", "tracking": "paper-4.2-tracking"}
WALL_LIMIT = 120.0  # s per polish


def targets(task: str, m: dict, wall: float) -> str:
    """The targets a polished motion misses ('all' when it meets them)."""
    miss = []
    if task == "obstacle":
        miss += ["final error"] * (m["final_error"] > 1e-5) + ["at rest"] * (m["final_velocity_max"] > 1e-5)
        miss += ["clearance"] * (m["min_clearance"] is None or m["min_clearance"] < 0.01)
    else:
        miss += ["deviation"] * (m["max_path_deviation"] is None or m["max_path_deviation"] > 1e-3)
        miss += ["final error"] * (m["final_error"] > 1e-4)
    miss += ["wall time"] * (wall > WALL_LIMIT)
    return "all" if not miss else "misses " + ", ".join(miss)


def _row(
    task: str,
    seed: int,
    label: str,
    m: dict,
    geo_key: str,
    iterations: str,
    wall: float,
    converged: str,
    fine: str,
    met: str,
) -> str:
    geo = m[geo_key]
    return (
        f"| {task} | {seed} | {label} | {m['final_error']:.2e} | {m['final_velocity_max']:.2e} | "
        f"{'n/a' if geo is None else f'{geo:.5f}'} | {max(m['peak_torque']):.4g} | {iterations} | {wall:.1f} | "
        f"{converged} | {fine} | {met} |"
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--tasks", default="obstacle,tracking")
    p.add_argument("--obstacle", default=TASKS["obstacle"], help="scenario of the obstacle task")
    p.add_argument("--tracking", default=TASKS["tracking"], help="scenario of the tracking task")
    p.add_argument("--set", action="append", default=[], help="override a scenario setting (both tasks)")
    p.add_argument("--polish", action="append", default=[], help="set a PolishSettings field")
    p.add_argument("--json", default=None, help="also append one JSON line per task and seed to this file")
    a = p.parse_args(argv)
    overrides = parse_overrides(a.set)
    settings = PolishSettings(**parse_overrides(a.polish))
    lo, _, hi = a.seeds.partition("-")
    seeds = range(int(lo), int(hi or lo) + 1)
    print(
        "| task | seed | motion | final error (rad) | max abs qd(T) (rad/s) | clearance / deviation (m) "
        "| peak abs tau (N m) | FDDP iterations | wall (s) | converged | dt/10: final error, max abs qd(T) "
        "| targets |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for task in a.tasks.split(","):
        if task not in TASKS:
            print(f"error: unknown task {task!r}; valid: {', '.join(TASKS)}", file=sys.stderr)
            return 2
        sc = load_scenario(getattr(a, task), **overrides)
        geo_key = "min_clearance" if task == "obstacle" else "max_path_deviation"
        for seed in seeds:
            res = optimize(sc, seed=seed, progress=False)
            m = res.metrics
            print(_row(task, seed, "switching", m, geo_key, "", m["wall_time_s"], "", "", ""), flush=True)
            pol = polish(res, settings)
            pm, fine = pol.metrics, pol.metrics["fine"]
            its = " + ".join(str(s.iterations) for s in pol.stages)
            ended = "yes" if pol.converged else "no (" + pol.stages[-1].reason + ")"
            print(
                _row(
                    task,
                    seed,
                    "polished",
                    pm,
                    geo_key,
                    its,
                    pol.wall_time_s,
                    ended,
                    f"{fine['final_error']:.2e}, {fine['final_velocity_max']:.2e}",
                    targets(task, pm, pol.wall_time_s),
                ),
                flush=True,
            )
            if a.json:
                with open(a.json, "a") as fh:
                    fh.write(
                        json.dumps(
                            {
                                "task": task,
                                "seed": seed,
                                "scenario": sc.config.name,
                                "overrides": overrides,
                                "switching": m,
                                "polished": pm,
                                "stages": [s.__dict__ | {"converged": s.converged} for s in pol.stages],
                            },
                            default=float,
                        )
                        + "\n"
                    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
