"""One answer measured by the reference: genes (and real genes) in, the evaluation, trajectory
and ``result.json`` metrics out, whoever found the genes (``search.optimize``, or another
optimiser through ``Result.from_genes``)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import SimulationError
from ..scenario import Scenario
from ..sim.objectives import Evaluation, evaluate
from ..sim.simulate import Trajectory
from .metrics import result_metrics
from .replay import replay_check


@dataclass(frozen=True, eq=False)
class Measured:
    """An answer as the reference engine sees it.

    Attributes:
        genes: the PSC sequence ``(K,)``.
        reals: the real genes ``(D,)`` in [0, 1], or None (the scenario has none).
        evaluation: its scores (one row).
        trajectory: its trajectory at dt, with tip positions.
        metrics: the ``result.json`` metrics (the dt/10 replay included).
    """

    genes: np.ndarray
    reals: np.ndarray | None
    evaluation: Evaluation
    trajectory: Trajectory
    metrics: dict[str, Any]


def check_answer(scenario: Scenario, genes: Any, reals: Any = None) -> tuple[np.ndarray, np.ndarray | None]:
    """``genes (K,)`` as PSC indices and ``reals`` as ``(D,)`` in [0, 1] (None without real genes),
    or a SimulationError naming the bad value and what the scenario allows."""
    K, C, D = scenario.segments, scenario.n_psc, scenario.space.n_real
    g = np.asarray(genes)
    if g.shape != (K,) or not np.issubdtype(g.dtype, np.number) or not np.all(np.isfinite(g)):
        raise SimulationError(f"genes of shape {g.shape}: this scenario needs {K} PSC indices (K = {K})")
    if np.any(g != np.round(g)) or g.min() < 0 or g.max() >= C:
        raise SimulationError(f"genes {g.tolist()!r:.80}: PSC indices must be whole numbers in 0..{C - 1}")
    if D == 0:
        if reals is not None:
            raise SimulationError("real_genes given, but this scenario has none (search.gains fixed, durations equal)")
        return g.astype(np.intp), None
    if reals is None:
        raise SimulationError(f"real_genes missing: this scenario has {D} real genes in [0, 1] (search space)")
    r = np.asarray(reals, dtype=float)
    if r.shape != (D,) or not np.all((r >= 0) & (r <= 1)):
        raise SimulationError(f"real_genes of shape {r.shape}: this scenario needs {D} numbers in [0, 1]")
    return g.astype(np.intp), r


def measure(
    scenario: Scenario,
    genes: np.ndarray,
    reals: np.ndarray | None,
    *,
    searched_with: str | None = None,
    backend: tuple[str, str] | None = None,
    rollouts: int = 0,
    diverged: int = 0,
    elapsed: Any = None,
) -> Measured:
    """Score ``genes (K,)`` and ``reals (D,) | None`` with the scenario's reference engine, replay
    the answer at dt/10 (with the kind of engine that searched, ``searched_with``; default the
    scenario's) and build its metrics. ``backend`` (name, reason), ``rollouts`` and ``diverged``
    describe the search that found it; ``elapsed()`` gives its wall time in s (taken after the
    reference's scoring, as the GA's own; default: this call's time)."""
    start = time.perf_counter()
    reference = scenario.runtime.reference
    raw, trajectory = reference.score_with_trajectory(genes, scenario.schedule(reals, 1))
    ev = evaluate(raw, scenario.objective)
    wall = elapsed() if elapsed is not None else time.perf_counter() - start
    engine = searched_with if searched_with is not None else scenario.backend_used
    replay = replay_check(scenario, genes, reals, trajectory, ev, engine)
    metrics = result_metrics(scenario, genes, ev, trajectory, wall, rollouts, diverged, backend, replay)
    metrics["metrics_engine"] = reference.name
    metrics["schedule"] = scenario.space.describe(reals)
    return Measured(genes, reals, ev, trajectory, metrics)
