"""Where the planar kernel's time goes, and the fixed cost of a CLI run, measured in one run.

    python benchmarks/profile_kernel.py [--repeat 7] [--skip-cli] [--set generations=300 ...]

Prints, for ``paper-4.1-obstacle`` (``path_distance`` on ``paper-4.2-tracking``):

1. the cost per call (ns) of each compiled piece of a stage (``kinematics``, ``mass_matrix``,
   ``bias``, ``is_singular``, ``psc_accelerations``, ``torque_and_forward`` and, within it,
   ``ldl_solve``; ``min_clearance``, ``tip_point``, ``path_distance`` and the per-sample
   objective ``_sample_cost``), each as a share of the whole ``rollout_row`` cost per RK4
   stage. The pieces are inlined into one small ``@njit`` driver loop that runs them on the
   states of real full-length rollouts (and the gene of each state's step); a piece's cost is
   the driver time with the piece and its inputs minus the time with its inputs alone. The sum
   of a stage's pieces is put beside the driver's full stage and ``rollout_row``'s own stage
   (the rest is the RK4 bookkeeping and the per-sample work spread over 4 stages).
2. the cost around the kernel: ``CompiledEngine.score`` (``reuse=False``) against the bare
   ``score_batch`` call on the same prepared arrays, for a few batch sizes; a serial ``@njit``
   loop of ``rollout_row`` against ``score_batch`` with one thread (prange's own cost); one
   thread against two.
3. the fixed cost of ``underactuated run paper-4.1-obstacle --out DIR``, in a fresh interpreter
   with a warm numba cache: the API calls ``cli._run`` makes, in order, each timed (imports,
   ``load_scenario`` and the model building, ``check_work``, engine construction with its
   self-check, the warm-up, the GA, the final trajectory through Pinocchio, saving and the
   figures), beside the wall time of the CLI command itself.

The machine may be shared: every figure is the best of ``--repeat`` interleaved timings, and the
report gives ratios and shares beside the seconds. Part 1 profiles the loop versions of the
pieces (``dynamics``); for the paper arm (n = 3) ``rollout_row`` runs the unrolled copies
(``unrolled``), so its stage costs less than the sum of the pieces listed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

SCENARIO = "paper-4.1-obstacle"
TRACKING = "paper-4.2-tracking"

# pieces of the driver (bits of its mask)
KIN, MASS, BIAS, SING, PSC, TAU, LDL, CLR, TIP, PATH, COST = (1 << k for k in range(11))
STAGE = KIN | MASS | BIAS | SING | PSC | TAU
#: (name, mask with the piece, mask of its inputs alone, calls per RK4 step of rollout_row)
#: (a step has 4 stages: kinematics at stages 2-4 and once per sample; the rest once per stage,
#: is_singular only for a non-collocated gene; per-sample work once per step)
PIECES = (
    ("kinematics", KIN, 0, 4),
    ("mass_matrix", KIN | MASS, KIN, 4),
    ("bias", KIN | BIAS, KIN, 4),
    ("is_singular", KIN | MASS | SING, KIN | MASS, 4),
    ("psc_accelerations", KIN | MASS | BIAS | PSC, KIN | MASS | BIAS, 4),
    ("torque_and_forward", KIN | MASS | BIAS | PSC | TAU, KIN | MASS | BIAS | PSC, 4),
    ("  of which ldl_solve", KIN | MASS | LDL, KIN | MASS, 4),
    ("min_clearance", KIN | CLR, KIN, 1),
    ("tip_point", KIN | TIP, KIN, 1),
    ("path_distance (4.2)", KIN | TIP | PATH, KIN | TIP, 1),
    ("_sample_cost", COST, 0, 1),
)


def _best(fn, repeat: int) -> float:
    best = math.inf
    for _ in range(max(1, repeat)):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _build_drivers():
    """The compiled drivers (built on first use: they inline the kernel's pieces)."""
    import numpy as np
    from numba import njit

    from underactuated.kernel.dynamics import (
        bias,
        is_singular,
        kinematics,
        ldl_solve,
        mass_matrix,
        psc_accelerations,
        torque_and_forward,
    )
    from underactuated.kernel.geometry import min_clearance, path_distance, tip_point
    from underactuated.kernel.params import NS, S_B, S_H, S_QDD, Recording
    from underactuated.kernel.rollout import _sample_cost, rollout_row

    @njit
    def drive(Q, V, G, chain, scene, KP, KV, mask, reps):
        """Run the pieces in ``mask`` on each state (Q[b], V[b]) with gene G[b], ``reps`` times."""
        J, gx, gy, ctrl, passive, tol = chain.J, chain.gx, chain.gy, chain.ctrl, chain.passive, chain.tol
        has_limit, tip_link, tipx, tipy = chain.has_limit, chain.tip_link, chain.tipx, chain.tipy
        links, obs, path = scene.links, scene.obs, scene.path
        B, n = Q.shape
        p = passive.shape[0]
        S = np.zeros((NS, n))
        M = np.zeros((n, n))
        L = np.zeros((n, n))
        A = np.zeros((p, p))
        Gs = np.zeros((p, p))
        q = np.zeros(n)
        v = np.zeros(n)
        sink = 0.0
        for _ in range(reps):
            for b in range(B):
                for j in range(n):
                    q[j] = Q[b, j]
                    v[j] = V[b, j]
                if mask & KIN:
                    kinematics(q, J, S)
                if mask & MASS:
                    mass_matrix(J, S, M)
                if mask & BIAS:
                    bias(J, gx, gy, v, S)
                c = G[b]
                if mask & SING:
                    if ctrl[c, 0] == 0 and is_singular(c, M, passive, ctrl, tol, A, Gs):
                        c = 0
                        sink += 1.0
                if mask & PSC:
                    psc_accelerations(c, q, v, J, KP, KV, M, passive, ctrl, A, S)
                if mask & TAU:
                    if torque_and_forward(J, M, L, passive, has_limit, S):
                        sink += 1.0
                if mask & LDL:
                    for j in range(n):
                        S[S_B, j] = v[j]
                    ldl_solve(M, L, S)
                if mask & CLR:
                    sink += min_clearance(S, links, obs)
                tx = 0.0
                ty = 0.0
                if mask & TIP:
                    tx, ty = tip_point(S, tip_link, tipx, tipy)
                    sink += tx
                if mask & PATH:
                    sink += path_distance(tx, ty, path)
                if mask & COST:
                    sink += _sample_cost(q, v, J)
                sink += S[S_QDD, n - 1] + M[0, n - 1] + S[S_H, 0] + q[0]
        return sink

    @njit
    def serial(genes, segs, KPs, KVs, starts, i0s, grid, chain, scene, res, recs, store):
        """score_batch's work on one thread without prange (and without its private copies)."""
        n = chain.J.shape[0]
        dummy = np.empty((1, n))
        out = Recording(dummy, dummy, dummy, np.empty(1, dtype=np.int64), np.empty((1, 2)))
        res_b = np.empty(res.shape[1])
        recs_b = np.empty((recs.shape[1], recs.shape[2]))
        record = grid.N < 0
        for b in range(genes.shape[0]):
            rollout_row(
                genes[b],
                segs[0],
                KPs[0],
                KVs[0],
                starts[b],
                i0s[b],
                grid,
                chain,
                scene,
                res_b,
                recs_b,
                store,
                record,
                out,
            )
            res[b] = res_b

    return drive, serial


def _states(engine, genes):
    """(Q, V, G): the samples of the full rollouts of ``genes`` and the gene of each sample's step."""
    import numpy as np

    K, N = genes.shape[1], engine.N
    Q, V, G = [], [], []
    for g in genes:
        tr = engine.trajectory(g)
        i = np.arange(N + 1)
        Q.append(tr.q)
        V.append(tr.v)
        G.append(np.where(i == N, g[K - 1], g[np.minimum((i * K) // N, K - 1)]))
    return (
        np.ascontiguousarray(np.concatenate(Q)),
        np.ascontiguousarray(np.concatenate(V)),
        np.ascontiguousarray(np.concatenate(G), dtype=np.int64),
    )


def _population(engine, scenario, B, seed):
    import numpy as np
    from underactuated.bench_peer import full_length_population

    return full_length_population(engine, B, scenario.segments, len(scenario.controllers), np.random.default_rng(seed))


def _batch_args(engine, genes):
    """The arrays ``CompiledEngine._run`` hands to ``score_batch`` for ``reuse=False`` rows."""
    import numpy as np

    from underactuated.kernel.params import NREC, NRES, KernelGrid, segment_boundaries

    B, K = genes.shape
    n = engine.n
    grid = KernelGrid(engine.N, engine.task.dt, segment_boundaries(engine.N, K))
    starts = np.broadcast_to(engine._fresh_start(), (B, 2 * n + NREC)).copy()
    res = np.empty((B, NRES + 2 * n))
    recs = np.empty((B, 1, 2 * n + NREC))
    KP, KV = engine._gains
    return (
        np.ascontiguousarray(genes, dtype=np.int64),
        grid.boundaries[None, :],
        KP,
        KV,
        starts,
        np.zeros(B, dtype=np.int64),
        grid,
        engine._kchain,
        engine._kscene,
        res,
        recs,
        False,
    )


# ---------------------------------------------------------------------------------- 1. pieces
def profile_pieces(repeat: int) -> dict:
    import numba
    import numpy as np

    from underactuated.kernel import CompiledEngine
    from underactuated.kernel.rollout import score_batch
    from underactuated.scenario import load_scenario

    numba.set_num_threads(1)
    sc = load_scenario(SCENARIO)
    engine = CompiledEngine(sc.task, reuse=False)
    engine.warmup()
    genes = _population(engine, sc, 200, 0)
    Q, V, G = _states(engine, genes[:6])
    tr_sc = load_scenario(TRACKING)
    tr_engine = CompiledEngine(tr_sc.task, reuse=False)
    tr_engine.warmup()
    Qt, Vt, Gt = _states(tr_engine, _population(tr_engine, tr_sc, 6, 0))
    t = time.perf_counter()
    drive, _ = _build_drivers()
    KP, KV = (np.ascontiguousarray(a[0]) for a in engine._gains)
    KPt, KVt = (np.ascontiguousarray(a[0]) for a in tr_engine._gains)
    calls = {
        "obstacle": lambda mask, reps: drive(Q, V, G, engine._kchain, engine._kscene, KP, KV, mask, reps),
        "tracking": lambda mask, reps: drive(Qt, Vt, Gt, tr_engine._kchain, tr_engine._kscene, KPt, KVt, mask, reps),
    }
    for f in calls.values():
        f(STAGE | LDL | CLR | TIP | PATH | COST, 1)
    compile_s = time.perf_counter() - t
    # which scenario each mask runs on, and enough repetitions for ~30 ms a timing
    jobs = {(("tracking" if a & PATH else "obstacle"), m) for _, a, b, _ in PIECES for m in (a, b)}
    jobs |= {("obstacle", STAGE), ("obstacle", 0)}
    best = dict.fromkeys(jobs, math.inf)
    size = {"obstacle": Q.shape[0], "tracking": Qt.shape[0]}
    reps = {}
    for key in sorted(jobs):
        calls[key[0]](key[1], 1)
        one = _best(lambda key=key: calls[key[0]](key[1], 1), 2)
        reps[key] = max(1, int(0.03 / max(one, 1e-7)))
    for _ in range(repeat):  # interleaved rounds: the machine's noise hits every mask alike
        for key in sorted(jobs):
            dt = _best(lambda key=key: calls[key[0]](key[1], reps[key]), 1)
            best[key] = min(best[key], dt / (reps[key] * size[key[0]]) * 1e9)
    # rollout_row's cost per RK4 stage: full-length rollouts on one thread
    args = _batch_args(engine, genes)
    score_batch(*args, 1)
    t_batch = _best(lambda: score_batch(*args, 1), repeat)
    stages = genes.shape[0] * (4 * engine.N + 1)
    per_stage = t_batch / stages * 1e9
    rows = []
    for name, with_, inputs, per_step in PIECES:
        which = "tracking" if with_ & PATH else "obstacle"
        ns = max(0.0, best[(which, with_)] - best[(which, inputs)])
        rows.append((name, ns, per_step))
    non_colloc = float(np.mean(engine._kchain.ctrl[G, 0] == 0))
    return {
        "rows": rows,
        "per_stage_ns": per_stage,
        "driver_stage_ns": best[("obstacle", STAGE)] - best[("obstacle", 0)],
        "driver_base_ns": best[("obstacle", 0)],
        "compile_s": compile_s,
        "states": int(Q.shape[0]),
        "rollouts": int(genes.shape[0]),
        "rollout_us": t_batch / genes.shape[0] * 1e6,
        "non_collocated": non_colloc,
    }


def print_pieces(d: dict) -> None:
    st = d["per_stage_ns"]
    print(
        f"1. pieces of a stage ({SCENARIO}; path_distance on {TRACKING}), one thread, "
        f"{d['states']} states of real rollouts (drivers compiled in {d['compile_s']:.1f} s)"
    )
    print(
        f"   rollout_row: {d['rollout_us']:.1f} us per full-length rollout ({d['rollouts']} rollouts), "
        f"{st:.1f} ns per RK4 stage (4 per step)"
    )
    print(f"   {'piece':<22} {'ns/call':>8} {'x stage':>8} {'calls/step':>10} {'ns/step':>8} {'of a step':>9}")
    stage_sum = 0.0
    for name, ns, per_step in d["rows"]:
        if name in ("kinematics", "mass_matrix", "bias", "is_singular", "psc_accelerations", "torque_and_forward"):
            stage_sum += ns
        step = ns * per_step
        print(f"   {name:<22} {ns:8.1f} {ns / st:8.1%} {per_step:10d} {step:8.1f} {step / (4 * st):9.1%}")
    print(
        f"   is_singular: averaged over the genes of the states ({d['non_collocated']:.0%} non-collocated, "
        f"{d['rows'][3][1] / max(d['non_collocated'], 1e-9):.1f} ns per non-collocated call); kinematics: 3 stages "
        "+ 1 sample per step"
    )
    print(
        f"   sum of a stage's pieces  {stage_sum:8.1f} ns = {stage_sum / st:.1%} of rollout_row's stage; "
        f"the driver's own full stage {d['driver_stage_ns']:.1f} ns ({d['driver_stage_ns'] / st:.1%}), "
        f"its loop and state copy {d['driver_base_ns']:.1f} ns"
    )
    print(
        f"   rest of rollout_row's stage (RK4 bookkeeping, stage copies, per-sample work / 4): "
        f"{st - d['driver_stage_ns']:.1f} ns ({1 - d['driver_stage_ns'] / st:.1%})"
    )


# ---------------------------------------------------------------------------------- 2. around the kernel
def profile_overhead(repeat: int) -> dict:
    import numba

    from underactuated.kernel import CompiledEngine
    from underactuated.kernel.rollout import score_batch
    from underactuated.scenario import load_scenario

    sc = load_scenario(SCENARIO)
    engine = CompiledEngine(sc.task, reuse=False)
    engine.warmup()
    genes = _population(engine, sc, 400, 1)
    _, serial = _build_drivers()
    out: dict = {"sizes": [], "max_threads": numba.config.NUMBA_NUM_THREADS}
    numba.set_num_threads(1)
    for B in (1, 10, 100, 400):
        g = genes[:B]
        args = _batch_args(engine, g)
        engine.score(g)
        score_batch(*args, 1)
        t_engine = t_bare = math.inf
        for _ in range(repeat):
            t_engine = min(t_engine, _best(lambda g=g: engine.score(g), 1))
            t_bare = min(t_bare, _best(lambda args=args: score_batch(*args, 1), 1))
        out["sizes"].append((B, t_engine, t_bare))
    args = _batch_args(engine, genes)
    serial(*args)
    t_serial = t_one = t_two = math.inf
    two = min(2, numba.config.NUMBA_NUM_THREADS)
    for _ in range(repeat):
        numba.set_num_threads(1)
        t_serial = min(t_serial, _best(lambda: serial(*args), 1))
        t_one = min(t_one, _best(lambda: score_batch(*args, 1), 1))
        numba.set_num_threads(two)
        t_two = min(t_two, _best(lambda: score_batch(*args, two), 1))
    out.update(
        B=int(genes.shape[0]),
        serial=t_serial,
        one=t_one,
        two=t_two,
        threads=two,
        load=os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan"),
    )
    return out


def print_overhead(d: dict) -> None:
    print(f"\n2. around the kernel ({SCENARIO}, full-length rows, reuse=False; a negative overhead is noise)")
    print(f"   {'B':>5} {'engine.score':>13} {'score_batch':>12} {'overhead':>10} {'overhead/row':>13} {'share':>7}")
    for B, te, tb in d["sizes"]:
        over = te - tb
        print(
            f"   {B:5d} {te * 1e3:10.3f} ms {tb * 1e3:9.3f} ms {over * 1e6:7.1f} us {over / B * 1e6:10.2f} us "
            f"{over / te:7.1%}"
        )
    print(
        f"   B = {d['B']}: serial @njit loop of rollout_row {d['serial'] * 1e3:.1f} ms, score_batch 1 thread "
        f"{d['one'] * 1e3:.1f} ms (prange and private copies: {d['one'] / d['serial'] - 1:+.2%}), "
        f"{d['threads']} threads {d['two'] * 1e3:.1f} ms (speed-up x{d['one'] / d['two']:.2f}; load average "
        f"{d['load']:.2f})"
    )


# ---------------------------------------------------------------------------------- 3. the CLI's fixed cost
def _cli_child(out: str, overrides: list[str]) -> None:
    """In a fresh interpreter: what ``underactuated run SCENARIO --out OUT`` does, each part timed
    (printed as one JSON line)."""
    t: dict[str, float] = {}
    t0 = time.perf_counter()
    import numpy  # noqa: F401 - the imports in the order the package makes them, each timed

    t["import numpy"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    import pinocchio  # noqa: F401

    t["import pinocchio"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    import numba  # noqa: F401

    t["import numba"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    import underactuated.cli  # noqa: F401 - the entry point's own import (the package and the rest)

    t["import underactuated.cli (the rest)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    from underactuated.rundir import RunLock, check_output_dir
    from underactuated.scenario import load_scenario, parse_overrides
    from underactuated.search import check_work, optimize

    t["import scenario, search (cli._run)"] = time.perf_counter() - t0

    import underactuated.search.checkpoint as checkpoint
    import underactuated.viz.plots as plots
    from underactuated.kernel import CompiledEngine
    from underactuated.sim.engines import PinocchioEngine

    inner: dict[str, float] = {"checkpoint.save": 0.0, "final trajectory (Pinocchio)": 0.0, "figures": 0.0}

    def timed(key, fn):
        def wrapper(*a, **k):
            s = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                inner[key] += time.perf_counter() - s

        return wrapper

    checkpoint.save = timed("checkpoint.save", checkpoint.save)
    plots.render_figures = timed("figures", plots.render_figures)
    PinocchioEngine.score_with_trajectory = timed("final trajectory (Pinocchio)", PinocchioEngine.score_with_trajectory)

    t0 = time.perf_counter()
    scenario = load_scenario(SCENARIO, **parse_overrides(overrides))
    t["load_scenario (arm, PSCs, scene)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    check_work(scenario)
    check_output_dir(out, force=True, resume=False)
    t["check_work, check_output_dir"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    engine = scenario.engine_for(None)
    t["engine construction + self-check"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    CompiledEngine(scenario.task, check=False)
    t["  of which without the check (warm repeat)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    engine.warmup()
    t["engine warm-up (numba cache)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    scenario.runtime.reference  # noqa: B018 - built on first use (inside optimize otherwise)
    t["reference engine construction"] = time.perf_counter() - t0
    with RunLock(out):
        t0 = time.perf_counter()
        result = optimize(scenario, seed=scenario.seed, checkpoint_dir=out, progress=False)
        total = time.perf_counter() - t0
        t["GA (incl. checkpoints)"] = total - inner["final trajectory (Pinocchio)"]
        t["  of which checkpoint.save"] = inner["checkpoint.save"]
        t["final trajectory (Pinocchio)"] = inner["final trajectory (Pinocchio)"]
        t0 = time.perf_counter()
        result.save(out, force=True, figures=True, html=False)
        saved = time.perf_counter() - t0
    t["saving (result.json, npz, csv)"] = saved - inner["figures"]
    t["figures"] = inner["figures"]
    print(
        json.dumps(
            {
                "parts": t,
                "rollouts": result.metrics["rollouts"],
                "setup_s": result.metrics["setup_s"],
                "wall_time_s": result.metrics["wall_time_s"],
            }
        )
    )


def profile_cli(overrides: list[str], repeat: int) -> dict:
    """The child's breakdown, the bare interpreter, the CLI command's wall time (best of ``repeat``)."""
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = os.pathsep.join([root, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    sets = [x for item in overrides for x in ("--set", item)]
    best_child = None
    t_python = t_cli = math.inf
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(max(1, repeat)):
            t_python = min(t_python, _best(lambda: subprocess.run([sys.executable, "-c", "pass"], check=True), 1))
            out = os.path.join(tmp, f"child{k}")
            proc = subprocess.run(
                [sys.executable, os.path.abspath(__file__), "--cli-child", out, *sets],
                check=True,
                capture_output=True,
                text=True,
                env=env,
            )
            child = json.loads(proc.stdout.strip().splitlines()[-1])
            if best_child is None or sum(child["parts"].values()) < sum(best_child["parts"].values()):
                best_child = child
            cmd = [
                sys.executable,
                "-m",
                "underactuated",
                "run",
                SCENARIO,
                "--out",
                os.path.join(tmp, f"cli{k}"),
                "--quiet",
                *sets,
            ]
            t_cli = min(t_cli, _best(lambda cmd=cmd: subprocess.run(cmd, check=True, capture_output=True, env=env), 1))
    assert best_child is not None
    return {"child": best_child, "python": t_python, "cli": t_cli, "overrides": overrides}


def print_cli(d: dict) -> None:
    parts = d["child"]["parts"]
    total = sum(v for k, v in parts.items() if not k.startswith("  "))
    ga = parts["GA (incl. checkpoints)"]
    fixed = total - ga
    sets = " ".join(f"--set {x}" for x in d["overrides"])
    print(
        f"\n3. underactuated run {SCENARIO} --out DIR {sets}(fresh interpreter, warm numba cache; "
        f"{d['child']['rollouts']} rollouts)"
    )
    print(f"   {'part':<40} {'s':>8} {'of the run':>10} {'of the fixed cost':>17}")
    print(f"   {'interpreter start (python -c pass)':<40} {d['python']:8.3f}")
    for k, v in parts.items():
        fix = "" if k.startswith("GA") or k.startswith("  ") else f"{v / fixed:17.1%}"
        print(f"   {k:<40} {v:8.3f} {v / total:10.1%} {fix}")
    print(
        f"   {'sum (in-process)':<40} {total:8.3f}; fixed cost (all but the GA) {fixed:.3f} s = {fixed / total:.1%}"
        f" of the run; the GA {ga / d['child']['rollouts'] * 1e6:.1f} us per rollout"
    )
    print(
        f"   the CLI command itself: {d['cli']:.3f} s wall (in-process sum + interpreter start "
        f"{total + d['python']:.3f} s; the rest is argparse, logging, the lock and the prints)"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="timings per figure (best of)")
    parser.add_argument("--cli-repeat", type=int, default=1, help="CLI runs (best of)")
    parser.add_argument("--skip-cli", action="store_true", help="leave out part 3 (it runs the GA twice)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="scenario override for part 3, e.g. --set generations=50",
    )
    parser.add_argument("--cli-child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.cli_child is not None:
        _cli_child(args.cli_child, args.set)
        return 0
    print_pieces(profile_pieces(args.repeat))
    print_overhead(profile_overhead(args.repeat))
    if not args.skip_cli:
        print_cli(profile_cli(args.set, args.cli_repeat))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
