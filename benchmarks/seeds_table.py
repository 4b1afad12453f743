"""Metrics of the built-in scenarios over seeds and numbers of segments K, as a Markdown table.

    python benchmarks/seeds_table.py [--seeds 0-4] [--segments 20,50,100] [--scenarios a,b] [--set k=v ...]

Each cell is one full GA run (the scenario's population and generations unless overridden).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from underactuated import load_scenario, optimize
from underactuated.scenario import parse_overrides


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--segments", default="50")
    p.add_argument("--scenarios", default="paper-4.1-free,paper-4.1-obstacle,paper-4.2-tracking")
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--json", default=None, help="also append one JSON line per run to this file")
    a = p.parse_args(argv)
    lo, _, hi = a.seeds.partition("-")
    seeds = range(int(lo), int(hi or lo) + 1)
    overrides = parse_overrides(a.set)
    print(
        "| scenario | K | seed | final error (rad) | min clearance (m) | max deviation (m) | feasible | E "
        "| switches | wall (s) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in a.scenarios.split(","):
        for K in (int(k) for k in a.segments.split(",")):
            sc = load_scenario(name, segments=K, **overrides)
            for seed in seeds:
                t = time.perf_counter()
                r = optimize(sc, seed=seed, progress=False)
                m = r.metrics
                f = lambda x: "–" if x is None else f"{x:.4f}"  # noqa: E731
                print(
                    f"| {name} | {K} | {seed} | {m['final_error']:.4f} | {f(m['min_clearance'])} | "
                    f"{f(m['max_path_deviation'])} | {m['feasible']} | {m['E']:.4g} | {m['switches']} | "
                    f"{time.perf_counter() - t:.1f} |",
                    flush=True,
                )
                if a.json:
                    with open(a.json, "a") as fh:
                        fh.write(
                            json.dumps({"scenario": name, "K": K, "seed": seed, "overrides": overrides, "metrics": m})
                            + "\n"
                        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
