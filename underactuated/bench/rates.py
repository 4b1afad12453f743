"""The closed-form peer's rate beside the kernel's: ``peer_rate(B, repeat)`` measures the peer's
full-length rollouts/s as ``bench`` measures the kernel, and ``side_by_side(B, repeat)`` measures
the kernel and the peer on the same population, alternating the timings (best of ``repeat``
each), and reports the ratio kernel / peer.

    >>> from underactuated.bench import rates
    >>> rates.side_by_side(400, 3)["ratio"]          # doctest: +SKIP
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numba import get_num_threads

from ..exceptions import ScenarioError
from ..kernel import CompiledEngine
from ..scenario import load_scenario
from .peer import SCENARIO, SEED, PeerModel, peer_model


def full_length_population(engine: CompiledEngine, B: int, K: int, n_psc: int, rng: np.random.Generator) -> np.ndarray:
    """B random sequences whose rollouts run to T, screened with the kernel (as ``bench`` does)."""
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


def _setup(B: int, seed: int, repeat: int = 1) -> tuple[CompiledEngine, PeerModel, np.ndarray]:
    if int(B) < 1 or int(repeat) < 1:
        raise ScenarioError(f"B = {B}, repeat = {repeat}: both must be >= 1")
    scenario = load_scenario(SCENARIO)
    engine = CompiledEngine(scenario.task, reuse=False)
    model = peer_model(scenario.task)
    genes = full_length_population(engine, B, scenario.segments, len(scenario.controllers), np.random.default_rng(seed))
    engine.score(genes[:2])  # compile or load both before timing
    model.score(genes[:2])
    return engine, model, genes


def _timed(fn: Any) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def peer_rate(B: int = 400, repeat: int = 3, seed: int = SEED) -> float:
    """The peer's full-length rollouts/s on ``B`` random full-length sequences of
    ``paper-4.1-obstacle`` (best of ``repeat`` calls of ``PeerModel.score``), as ``bench`` times
    ``CompiledEngine(task, reuse=False).score``."""
    _, model, genes = _setup(B, seed, repeat)
    best = min(_timed(lambda: model.score(genes)) for _ in range(max(1, repeat)))
    return len(genes) / best


def side_by_side(B: int = 400, repeat: int = 3, seed: int = SEED) -> dict[str, Any]:
    """The kernel's and the peer's full-length rollouts/s on the same population, measured in one
    run: the timings alternate (kernel, peer, kernel, ...), best of ``repeat`` each.

    Returns:
        ``kernel`` and ``peer`` (rollouts/s), ``ratio`` (kernel / peer: below 1, the peer is
        faster), ``B``, ``repeat``, ``threads``, and ``max_abs_dE_rel``, ``max_abs_dq`` (the two
        engines' disagreement on that population, relative E and rad).
    """
    engine, model, genes = _setup(B, seed, repeat)
    t_kernel, t_peer = math.inf, math.inf
    for _ in range(max(1, repeat)):
        t_kernel = min(t_kernel, _timed(lambda: engine.score(genes)))
        t_peer = min(t_peer, _timed(lambda: model.score(genes)))
    raw, peer = engine.score(genes), model.score(genes)
    rates = {"kernel": len(genes) / t_kernel, "peer": len(genes) / t_peer}
    return {
        **rates,
        "ratio": rates["kernel"] / rates["peer"],
        "B": len(genes),
        "repeat": int(repeat),
        "threads": int(get_num_threads()),
        "max_abs_dE_rel": float(np.max(np.abs(peer["E"] - raw.E) / np.abs(raw.E))),
        "max_abs_dq": float(np.max(np.abs(peer["final_q"] - raw.final_q))),
    }


def main(argv: list[str] | None = None) -> int:
    """``python -m underactuated.bench.rates [--B 400] [--repeat 3]``: print ``side_by_side``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m underactuated.bench.rates", description=__doc__.splitlines()[0])
    parser.add_argument("--B", type=int, default=400, help="population size")
    parser.add_argument("--repeat", type=int, default=3, help="timings per engine (best of)")
    args = parser.parse_args(argv)
    d = side_by_side(args.B, args.repeat)
    print(
        f"{SCENARIO}, B = {d['B']}, best of {d['repeat']}, {d['threads']} threads: kernel {d['kernel']:.4g}/s, "
        f"peer {d['peer']:.4g}/s, kernel / peer = {d['ratio']:.3f} (max |dE|/E {d['max_abs_dE_rel']:.2e}, "
        f"max |dq| {d['max_abs_dq']:.2e} rad)"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
