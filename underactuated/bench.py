"""Benchmark: the naive per-individual Pinocchio loop, the batched Pinocchio path and the compiled
kernel, side by side in one process for the paper arm (``paper-4.1-obstacle``).

The machine is shared and noisy: compare the ratios, which are measured in the same process a
few seconds apart, rather than the absolute rates. Rates count *full-length-equivalent*
rollouts (RK4 steps simulated / N), because a diverged or singular rollout stops early; the
populations used here are random sequences whose rollouts all run to T (screened once with the
compiled kernel), so the two measures agree.

    >>> from underactuated import bench
    >>> print(bench.format_report(bench.run()))          # doctest: +SKIP

``run(quick=True)`` is a seconds-long smoke version (small samples, a short GA).
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .engines import Engine, PinocchioEngine
from .kernel import CompiledEngine
from .scenario import Scenario, load_scenario
from .search import optimize
from .task import Task

#: The benchmark's scenario and seed.
SCENARIO = "paper-4.1-obstacle"
SEED = 0


def paper_run_wall(
    engine: Engine | None = None,
    *,
    scenario: Scenario | None = None,
    seed: int = SEED,
    generations: int | None = None,
    population: int | None = None,
) -> float:
    """Wall time (s) of a full GA run (``search.optimize``), the GA's own overhead included.

    Args:
        engine: the engine to score with (built from ``scenario.task``); None: the scenario's own.
        scenario: default ``paper-4.1-obstacle`` (100 × 300, K = 50).
        seed: GA seed.
        generations, population: overrides (for short smoke runs).
    """
    overrides = {k: v for k, v in (("generations", generations), ("population", population)) if v is not None}
    if scenario is None:
        scenario = load_scenario(SCENARIO, **overrides)
    elif overrides:
        scenario = scenario.replace(**overrides)
    start = time.perf_counter()
    optimize(scenario, seed=seed, progress=False, engine=engine)
    return time.perf_counter() - start


def _full_length_population(engine: CompiledEngine, B: int, K: int, n_psc: int,
                            rng: np.random.Generator) -> np.ndarray:
    """B random sequences whose rollouts run to T (screened with the compiled kernel)."""
    keep: list[np.ndarray] = []
    for _ in range(20):
        g = rng.integers(0, n_psc, (4 * B, K))
        raw = engine.score(g)
        keep.append(g[raw.stop == engine.N])
        if sum(len(k) for k in keep) >= B:
            break
    else:  # rarely: pad with the always-defined collocated sequence
        keep.append(np.zeros((B, K), dtype=np.int64))
    return np.concatenate(keep)[:B]


def _best_time(fn: Callable[[], Any], repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def _cold_compile_seconds() -> float | None:
    """First-call time of the kernels in a fresh process with an empty numba cache, s."""
    code = ("import time; t = time.perf_counter(); from underactuated import load_scenario; "
            f"load_scenario({SCENARIO!r}, backend='compiled').engine.warmup(); print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        try:
            out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                 timeout=900, check=True)
        except (subprocess.SubprocessError, OSError):
            return None
    try:
        return float(out.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return None


def _scaling_rate(n: int, T: float, B: int, repeat: int, rng: np.random.Generator) -> float:
    """Compiled full-length rollouts/s for a uniform n-link arm, last joint passive."""
    from .collision import Obstacle, Scene
    from .controllers import partly_stable_controllers
    from .model import Arm
    from .spec import ArmSpec

    arm = Arm.from_spec(ArmSpec.uniform(n, passive=[n - 1]))
    family = partly_stable_controllers(arm)
    scene = Scene.build(arm, [Obstacle("circle", (0.5, 0.5), radius=0.06)])
    goal = np.concatenate([np.ones(n), np.zeros(n)])
    weights = np.concatenate([np.full(n, 1e4), np.full(n, 100.0)])
    engine = CompiledEngine(Task(arm, family, np.zeros(2 * n), goal, weights, T, 0.01, scene), reuse=False)
    genes = _full_length_population(engine, B, 50, len(family), rng)
    engine.score(genes[:2])
    return len(genes) / _best_time(lambda: engine.score(genes), repeat)


def run(quick: bool = False) -> dict[str, Any]:
    """Measure everything (module doc).

    Args:
        quick: a seconds-long smoke run: T = 1 s instead of 10 s for every path (the ratios stay
            meaningful, the absolute rates are per 1-s rollout), small samples, a 3-generation GA,
            no cold-compile subprocess.

    Returns:
        ``rollouts_per_s`` {naive, pinocchio, compiled}, ``speedup_vs_naive`` (compiled /
        naive), ``speedup_vs_pinocchio`` (compiled / batched Pinocchio), ``pinocchio_vs_naive``,
        ``paper_run_wall_s`` (a GA run, compiled score with reuse, 100 × 300 unless quick, the GA's
        overhead included), ``paper_run`` (its settings and the backend's work counters),
        ``scoring_wall_s`` (300 generations' worth of ``CompiledEngine.score`` on B = 100, no reuse),
        ``compile_s`` (first call in a fresh process with an empty numba cache; None if quick),
        ``first_call_s`` (this process's first call: compile or numba-cache load), ``scaling``
        {3, 6, 12: compiled rollouts/s}, ``T``, ``samples`` and ``machine``.
    """
    T = 1.0 if quick else 10.0
    rng = np.random.default_rng(SEED)
    out: dict[str, Any] = {"scenario": SCENARIO, "quick": bool(quick), "T": T}
    scenario = load_scenario(SCENARIO, T=T)
    family = scenario.controllers
    K = scenario.segments
    start = time.perf_counter()
    engine = CompiledEngine(scenario.task, reuse=False)
    out["backend_setup_s"] = time.perf_counter() - start
    out["first_call_s"] = engine.warmup()
    genes = _full_length_population(engine, 100, K, len(family), rng)

    # naive: one rollout at a time with per-state Pinocchio calls and coal clearance
    n_naive = 2 if quick else 3
    serial = PinocchioEngine(scenario.task, pooled=False)

    def naive() -> None:
        serial.score(genes[:n_naive])

    t_naive = _best_time(naive, 1)
    # batched Pinocchio: Scenario.score (simulate_batch through ModelPool, coal clearance)
    B_pin = 100
    pin_scenario = scenario.replace(backend="pinocchio")
    t_pin = _best_time(lambda: pin_scenario.score(genes[:B_pin]), 1)
    # compiled, no reuse
    engine.score(genes[:2])
    t_comp = _best_time(lambda: engine.score(genes), 3 if quick else 5)
    rates = {"naive": n_naive / t_naive, "pinocchio": B_pin / t_pin, "compiled": len(genes) / t_comp}
    out["rollouts_per_s"] = rates
    out["speedup_vs_naive"] = rates["compiled"] / rates["naive"]
    out["speedup_vs_pinocchio"] = rates["compiled"] / rates["pinocchio"]
    out["pinocchio_vs_naive"] = rates["pinocchio"] / rates["naive"]
    out["samples"] = {"naive": n_naive, "pinocchio": B_pin, "compiled": len(genes)}

    # a paper run's scoring: 300 generations x 100 full-length rollouts through CompiledEngine.score
    gens = 3 if quick else 300
    start = time.perf_counter()
    for _ in range(gens):
        engine.score(genes)
    out["scoring_wall_s"] = (time.perf_counter() - start) * (300 / gens)

    # the GA with the compiled engine (reuse on), the GA's own overhead included
    ga_scenario = scenario.replace(backend="compiled", generations=3 if quick else scenario.generations)
    used = ga_scenario.engine
    out["paper_run_wall_s"] = paper_run_wall(scenario=ga_scenario)
    out["paper_run"] = {"population": ga_scenario.population, "generations": ga_scenario.generations,
                        "segments": K, "T": T, "backend": f"compiled (reuse={used.reuse})",
                        "via": "Scenario.score", "work": dict(used.stats)}

    out["compile_s"] = None if quick else _cold_compile_seconds()
    out["scaling"] = {n: _scaling_rate(n, T, 20 if quick else 50, 2 if quick else 3, rng) for n in (3, 6, 12)}
    out["machine"] = {"python": platform.python_version(), "cpus": os.cpu_count(),
                      "processor": platform.processor() or platform.machine()}
    return out


def format_report(d: dict[str, Any]) -> str:
    """A human-readable table of ``run()``'s dict."""
    r = d["rollouts_per_s"]
    s = d.get("samples", {})
    lines = [
        f"underactuated bench: {d.get('scenario', SCENARIO)}, T = {d.get('T', 10.0):g} s"
        f"{' (quick: short rollouts, small samples)' if d.get('quick') else ''}",
        "",
        f"{'path':<40}{'rollouts/s':>12}{'vs naive':>10}",
        f"{'naive (serial Pinocchio engine)':<40}{r['naive']:>12.3g}{1.0:>9.0f}x",
        f"{'pinocchio (Scenario.score, B=' + str(s.get('pinocchio', '?')) + ')':<40}"
        f"{r['pinocchio']:>12.3g}{d['pinocchio_vs_naive']:>9.0f}x",
        f"{'compiled (engine.score, B=' + str(s.get('compiled', '?')) + ', no reuse)':<40}"
        f"{r['compiled']:>12.4g}{d['speedup_vs_naive']:>9.0f}x",
        "",
        f"compiled / batched pinocchio: {d['speedup_vs_pinocchio']:.0f}x",
        f"scoring of a paper run (300 x 100 rollouts, no reuse): {d['scoring_wall_s']:.2f} s",
    ]
    pr = d.get("paper_run", {})
    work = pr.get("work", {})
    lines.append(
        f"GA run, compiled + reuse ({pr.get('population', '?')} x {pr.get('generations', '?')}, "
        f"K = {pr.get('segments', '?')}, through {pr.get('via', '?')}): {d['paper_run_wall_s']:.2f} s wall, "
        "GA overhead included")
    if work.get("rows"):
        steps_total = work["steps_simulated"] + work["steps_saved"]
        saved = work["steps_saved"] / steps_total if steps_total else 0.0
        lines.append(
            f"  rows {work['rows']}, distinct {work['unique']}, from cache {work['cached']}, simulated "
            f"{work['simulated']} (resumed from a prefix {work['resumed']}); RK4 steps saved by resuming "
            f"{100 * saved:.0f}%")
    compile_s = d.get("compile_s")
    lines.append(f"numba first compile (empty cache, fresh process): "
                 f"{'not measured' if compile_s is None else f'{compile_s:.1f} s'}; "
                 f"first call in this process: {d.get('first_call_s', float('nan')):.2f} s")
    sc = d.get("scaling", {})
    if sc:
        base = sc.get(3) or next(iter(sc.values()))
        lines.append("compiled scaling (uniform arm, last joint passive): " + ", ".join(
            f"n = {n}: {v:.4g}/s ({base / v:.2f}x the time of n = 3)" for n, v in sc.items()))
    return "\n".join(lines)


def to_json(d: dict[str, Any]) -> str:
    """``run()``'s dict as one JSON object (integer keys become strings)."""
    return json.dumps(d, default=float)


def main(argv: list[str] | None = None) -> int:
    """``python -m underactuated.bench [--json] [--quick]``: run and print the report (or JSON)."""
    import argparse

    parser = argparse.ArgumentParser(prog="underactuated bench", description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="seconds-long smoke run (T = 1 s, small samples)")
    args = parser.parse_args(argv)
    d = run(quick=args.quick)
    print(to_json(d) if args.json else format_report(d))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
