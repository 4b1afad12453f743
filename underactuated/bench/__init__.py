"""Benchmark: the naive per-individual Pinocchio loop, the batched Pinocchio path and the compiled
kernel, side by side in one process for the paper arm (``paper-4.1-obstacle``); the kernel against
a closed-form peer of the same rollout (``bench.peer``); a spatial arm (example-robot-data's ur5,
elbow passive) compiled against batched Pinocchio; and the kernel's cost growth with n for planar
and spatial chains.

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

from ..kernel import CompiledEngine, chain_dynamics, chain_params
from ..scenario import Scenario, load_scenario
from ..search import optimize
from ..sim.engines import Engine, PinocchioEngine
from ..sim.task import Task
from .rates import full_length_population, side_by_side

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


def _best_time(fn: Callable[[], Any], repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def _cold_compile_seconds() -> float | None:
    """First-call time of the kernels in a fresh process with an empty numba cache, s."""
    code = (
        "import time; t = time.perf_counter(); from underactuated import load_scenario; "
        f"load_scenario({SCENARIO!r}, backend='compiled').engine.warmup(); print(time.perf_counter() - t)"
    )
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        try:
            out = subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=900, check=True
            )
        except (subprocess.SubprocessError, OSError):
            return None
    try:
        return float(out.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return None


def _spatial_spec(n: int) -> Any:
    """A uniform spatial n-link arm (axes cycling z, y, x; last joint passive; zero gravity)."""
    from ..robot.spec import ArmSpec

    axes = [("z", "y", "x")[i % 3] for i in range(n)]
    return ArmSpec(
        lengths=(0.3,) * n,
        masses=(0.3,) * n,
        coms=(0.15,) * n,
        passive=[n - 1],
        axes=axes,
        gravity=0.0,
        name=f"spatial{n}",
    )


def _uniform_task(n: int, T: float, spatial: bool) -> Task:
    from ..robot.collision import Obstacle, Scene
    from ..robot.model import Arm
    from ..robot.spec import ArmSpec
    from ..sim.controllers import partly_stable_controllers

    arm = Arm.from_spec(_spatial_spec(n) if spatial else ArmSpec.uniform(n, passive=[n - 1]))
    family = partly_stable_controllers(arm, singular_policy="collocated" if spatial else "infeasible")
    center = (0.5, 0.5, 0.0) if spatial else (0.5, 0.5)
    scene = Scene.build(arm, [Obstacle("sphere" if spatial else "circle", center, radius=0.06)])
    goal = np.concatenate([np.full(n, 0.5 if spatial else 1.0), np.zeros(n)])
    weights = np.concatenate([np.full(n, 1e4), np.full(n, 100.0)])
    return Task(arm, family, np.zeros(2 * n), goal, weights, T, 0.01, scene)


def _scaling_rate(n: int, T: float, B: int, repeat: int, rng: np.random.Generator, spatial: bool = False) -> float:
    """Compiled full-length rollouts/s for a uniform n-link arm, last joint passive, one obstacle."""
    engine = CompiledEngine(_uniform_task(n, T, spatial), reuse=False)
    genes = full_length_population(engine, B, 50, len(engine.task.controllers), rng)
    engine.score(genes[:2])
    return len(genes) / _best_time(lambda: engine.score(genes), repeat)


def _dynamics_ns(n: int, spatial: bool, states: int = 2000, repeat: int = 3) -> float:
    """ns per state of the kernel's stage pieces (kinematics, M, h, PSC law, τ, LDLᵀ solve, tip) for
    a uniform n-link arm, one thread (``kernel.chain_dynamics``, which runs them all)."""
    from ..robot.model import Arm
    from ..robot.spec import ArmSpec

    arm = Arm.from_spec(_spatial_spec(n) if spatial else ArmSpec.uniform(n, passive=[n - 1]))
    chain = chain_params(arm)
    rng = np.random.default_rng(n)
    q, v = rng.uniform(-3, 3, (states, n)), rng.normal(0, 1, (states, n))
    chain_dynamics(chain, q[:2], v[:2])
    return 1e9 * _best_time(lambda: chain_dynamics(chain, q, v), repeat) / states


def _ur5(T: float, B_comp: int, B_pin: int, repeat: int, rng: np.random.Generator) -> dict[str, Any]:
    """ur5 (example-robot-data), elbow passive, no obstacles, collocated singular policy: compiled
    and batched Pinocchio full-length rollouts/s of T s at dt = 0.01 on the same sequences, both
    on numba's thread count (Pinocchio's pool gets as many OpenMP threads)."""
    from numba import get_num_threads

    from ..robot.model import Arm
    from ..sim.controllers import partly_stable_controllers

    arm = Arm.from_example_robot_data("ur5", passive=["elbow_joint"])
    n = arm.n
    x0 = np.r_[0.1, -1.0, 1.2, 0.3, 0.5, 0.2, np.zeros(n)]
    goal = np.r_[0.6, -0.6, 1.0, 0.0, 0.8, 0.5, np.zeros(n)]
    task = Task(
        arm,
        partly_stable_controllers(arm, singular_policy="collocated"),
        x0,
        goal,
        np.r_[np.full(n, 1e4), np.full(n, 100.0)],
        T,
        0.01,
    )
    engine = CompiledEngine(task, reuse=False)
    genes = full_length_population(engine, B_comp, 20, len(task.controllers), rng)
    engine.score(genes[:2])
    t_comp = _best_time(lambda: engine.score(genes), repeat)
    threads = int(get_num_threads())
    pin = PinocchioEngine(task, threads=threads)
    t_pin = _best_time(lambda: pin.score(genes[:B_pin]), 1)
    rates = {"compiled": len(genes) / t_comp, "pinocchio": B_pin / t_pin}
    return {
        "rollouts_per_s": rates,
        "threads": threads,
        "ratio": rates["compiled"] / rates["pinocchio"],
        "steps": task.N,
        "samples": {"compiled": len(genes), "pinocchio": B_pin},
        "paper_run_s": 30_000 / rates["compiled"] * (10.0 / T),
    }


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
        {3, 6, 12: compiled rollouts/s}, ``scaling_spatial`` (the same for a spatial chain),
        ``dynamics_ns`` {"planar", "spatial": {3, 6, 12, 24: ns per state of a stage's pieces}},
        ``closed_form`` (``rates.side_by_side``: kernel and peer rollouts/s, ratio),
        ``ur5`` (compiled and batched Pinocchio rollouts/s, ratio, the time of a paper-sized run),
        ``T``, ``samples`` and ``machine``.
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
    genes = full_length_population(engine, 100, K, len(family), rng)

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
    out["paper_run"] = {
        "population": ga_scenario.population,
        "generations": ga_scenario.generations,
        "segments": K,
        "T": T,
        "backend": f"compiled (reuse={used.reuse})",
        "via": "Scenario.score",
        "work": dict(used.stats),
    }

    out["compile_s"] = None if quick else _cold_compile_seconds()
    out["scaling"] = {n: _scaling_rate(n, T, 20 if quick else 50, 2 if quick else 3, rng) for n in (3, 6, 12)}
    out["scaling_spatial"] = {
        n: _scaling_rate(n, T, 20 if quick else 50, 2 if quick else 3, rng, spatial=True) for n in (3, 6, 12)
    }
    out["dynamics_ns"] = {
        kind: {n: _dynamics_ns(n, kind == "spatial", 200 if quick else 2000) for n in (3, 6, 12, 24)}
        for kind in ("planar", "spatial")
    }
    out["closed_form"] = side_by_side(50 if quick else 400, 2 if quick else 5)
    out["ur5"] = _ur5(T, 20 if quick else 100, 4 if quick else 10, 2 if quick else 3, rng)
    out["machine"] = {
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
    }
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
        "GA overhead included"
    )
    if work.get("rows"):
        steps_total = work["steps_simulated"] + work["steps_saved"]
        saved = work["steps_saved"] / steps_total if steps_total else 0.0
        lines.append(
            f"  rows {work['rows']}, distinct {work['unique']}, from cache {work['cached']}, simulated "
            f"{work['simulated']} (resumed from a prefix {work['resumed']}); RK4 steps saved by resuming "
            f"{100 * saved:.0f}%"
        )
    compile_s = d.get("compile_s")
    lines.append(
        f"numba first compile (empty cache, fresh process): "
        f"{'not measured' if compile_s is None else f'{compile_s:.1f} s'}; "
        f"first call in this process: {d.get('first_call_s', float('nan')):.2f} s"
    )
    cf = d.get("closed_form")
    if cf:
        lines.append(
            f"closed-form 3R peer (bench.peer, B = {cf['B']}): kernel {cf['kernel']:.4g}/s, peer "
            f"{cf['peer']:.4g}/s: kernel / peer = {cf['ratio']:.2f}"
        )
    ur5 = d.get("ur5")
    if ur5:
        r5 = ur5["rollouts_per_s"]
        lines.append(
            f"spatial ur5 (elbow passive, {ur5['steps']}-step rollouts, {ur5.get('threads', '?')} threads "
            f"each): compiled {r5['compiled']:.4g}/s, batched pinocchio {r5['pinocchio']:.3g}/s: "
            f"{ur5['ratio']:.0f}x; a 30,000-rollout run of 10-s rollouts: ~{ur5['paper_run_s']:.0f} s "
            "of scoring"
        )
    for key, label in (("scaling", "planar"), ("scaling_spatial", "spatial")):
        sc = d.get(key, {})
        if sc:
            base = sc.get(3) or next(iter(sc.values()))
            lines.append(
                f"compiled scaling, {label} uniform arm, last joint passive, one obstacle: "
                + ", ".join(f"n = {n}: {v:.4g}/s ({base / v:.2f}x the time of n = 3)" for n, v in sc.items())
            )
    dyn = d.get("dynamics_ns", {})
    for kind, per in dyn.items():
        ns = {int(k): v for k, v in per.items()}
        if 6 in ns and 24 in ns:
            slope = math.log(ns[24] / ns[6]) / math.log(4.0)
            lines.append(
                f"stage pieces per state, {kind} (kinematics, M, h, PSC, τ, LDLᵀ, tip): "
                + ", ".join(f"n = {n}: {v:.0f} ns" for n, v in ns.items())
                + f"; growth n = 6 -> 24 ~ n^{slope:.2f}"
            )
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
