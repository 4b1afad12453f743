"""The algorithms of the search's stages after the GA: CMA-ES on the real genes and the
single-gene polish of the sequence, as plain functions of a scorer (``stages`` wraps each in the
stage contract and runs them in the order of ``SearchSettings.stages``).

Every stage ranks by the scalar ``Evaluation.fitness`` of the one scoring contract (feasible
rows by their objective, ahead of every infeasible row, which rank by violation), draws its
random numbers from its own ``numpy.random.Generator`` (no global state) and is deterministic
for a seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..sim.objectives import Evaluation

#: Scores rows of genes: ``(genes (B, K) int, reals (B, D) or None) -> Evaluation``.
Scorer = Callable[[np.ndarray, np.ndarray | None], Evaluation]
#: Asked after every batch; True stops the stage (``Stopped``).
StopAsked = Callable[[], bool]


class Stopped(Exception):
    """A stage was asked to stop (a signal): its partial work is dropped; it reruns from its start."""


@dataclass(frozen=True)
class Step:
    """One batch of a stage, for the history: rollouts of the stage so far, the best row so far
    (fitness, objective, violation) and the batch's feasible fraction and mean feasible objective."""

    rollouts: int
    best_fitness: float
    best_objective: float
    best_violation: float
    feasible_fraction: float
    mean_objective_feasible: float | None


class _Best:
    """The best row seen by a stage (lowest fitness; the start row until one beats it)."""

    def __init__(self, genes: np.ndarray, reals: np.ndarray | None, ev: Evaluation):
        self.genes, self.reals = np.asarray(genes).copy(), None if reals is None else np.asarray(reals).copy()
        self.fitness, self.objective = float(ev.fitness[0]), float(ev.objective[0])
        self.violation = float(ev.violation[0])
        self.steps: list[Step] = []
        self.used = 0

    def update(self, genes: np.ndarray, reals: np.ndarray | None, ev: Evaluation) -> int:
        f = np.asarray(ev.fitness, dtype=float)
        self.used += len(f)
        k = int(np.argmin(f))
        if f[k] < self.fitness:
            self.genes = np.asarray(genes[k]).copy()
            self.reals = None if reals is None else np.asarray(reals[k]).copy()
            self.fitness, self.objective, self.violation = float(f[k]), float(ev.objective[k]), float(ev.violation[k])
        feas = np.asarray(ev.feasible)
        self.steps.append(
            Step(
                self.used,
                self.fitness,
                self.objective,
                self.violation,
                float(feas.mean()),
                float(np.asarray(ev.objective)[feas].mean()) if feas.any() else None,
            )
        )
        return k


# ---------------------------------------------------------------------------------- CMA-ES
@dataclass(frozen=True)
class StageResult:
    """What a stage ends with: the best genes ``(K,)`` and reals ``(D,)`` (or None), their
    fitness, objective and violation, the rollouts the stage scored, one ``Step`` per batch, and
    whether it moved away from its start."""

    genes: np.ndarray
    reals: np.ndarray | None
    fitness: float
    objective: float
    violation: float
    rollouts: int
    steps: tuple[Step, ...]
    changed: bool


def _result(best: _Best, start_fitness: float) -> StageResult:
    return StageResult(
        best.genes,
        best.reals,
        best.fitness,
        best.objective,
        best.violation,
        best.used,
        tuple(best.steps),
        bool(best.fitness < start_fitness),
    )


def reflect(x: np.ndarray) -> np.ndarray:
    """Map any reals into [0, 1] by mirroring at the bounds (the identity inside, continuous,
    period 2): CMA-ES samples freely and each candidate is scored at its image."""
    t = np.mod(np.asarray(x, dtype=float), 2.0)
    return np.where(t > 1.0, 2.0 - t, t)


def cmaes(
    score: Scorer,
    genes: np.ndarray,
    reals: np.ndarray,
    start: Evaluation,
    budget: int,
    sigma: float,
    seed: int,
    stop: StopAsked | None = None,
    popsize: int | None = None,
) -> StageResult:
    """CMA-ES (the ``cma`` package) on the real genes in [0, 1]^D with the sequence ``genes``
    fixed, from ``reals`` (scored ``start``: one row, not counted here), for at most ``budget``
    rollouts in whole generations of ``popsize`` rows (None: ``cma``'s default 4 + ⌊3 ln D⌋; a
    budget below one generation scores nothing); keeps the best row ever scored. The bounds are kept by
    ``reflect`` (vectorised) rather than by ``cma``'s per-coordinate bound transform, which cost
    more than the rollouts' own bookkeeping at D ~ 50."""
    import cma
    from threadpoolctl import threadpool_limits

    rng = np.random.default_rng(seed)
    opts = {
        "seed": np.nan,
        "randn": lambda *shape: rng.standard_normal(shape),
        "maxfevals": budget,
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
        "tolfun": 1e-14,
        "tolx": 1e-12,
        "CMA_active": True,
    }
    if popsize is not None:
        opts["popsize"] = int(popsize)
    es = cma.CMAEvolutionStrategy(np.clip(reals, 0.0, 1.0).tolist(), sigma, opts)
    best = _Best(genes, reals, start)
    lam = int(es.popsize)
    # CMA-ES's eigendecompositions on one BLAS thread: idle OpenBLAS threads spin and take the
    # cores from the kernel's threads (measured: the stage ran 1.9x slower on 2 cores)
    with threadpool_limits(limits=1, user_api="blas"):
        while not es.stop() and best.used + lam <= budget:
            Y = es.ask()
            X = reflect(np.asarray(Y))
            G = np.broadcast_to(np.asarray(genes), (len(X), np.size(genes)))
            ev = score(G, X)
            best.update(G, X, ev)
            es.tell(Y, np.asarray(ev.fitness, dtype=float).tolist())
            if stop is not None and stop():
                raise Stopped
    return _result(best, float(start.fitness[0]))


# ---------------------------------------------------------------------------------- polish
def neighbours(genes: np.ndarray, n_psc: int) -> np.ndarray:
    """All K·(C − 1) sequences that differ from ``genes (K,)`` in one gene ``(K (C − 1), K)``,
    gene by gene, categories in increasing order."""
    g = np.asarray(genes, dtype=np.intp)
    K = g.size
    out = np.repeat(g[None, :], K * (n_psc - 1), axis=0)
    row = 0
    for k in range(K):
        for c in range(n_psc):
            if c != g[k]:
                out[row, k] = c
                row += 1
    return out


def refine(
    score: Scorer,
    genes: np.ndarray,
    reals: np.ndarray | None,
    start: Evaluation,
    n_psc: int,
    rounds: int,
    stop: StopAsked | None = None,
) -> StageResult:
    """Best-improvement single-gene refinement: each round scores all K·(C − 1) ``neighbours`` of the
    best sequence as one batch (the real genes fixed) and moves to the best of them if it is
    better (the first in order on a tie); stops after ``rounds`` rounds or at a local optimum of
    that neighbourhood."""
    best = _Best(genes, reals, start)
    for _ in range(rounds):
        flips = neighbours(best.genes, n_psc)
        R = None if reals is None else np.broadcast_to(reals, (len(flips), np.size(reals)))
        before = best.fitness
        best.update(flips, R, score(flips, R))
        if stop is not None and stop():
            raise Stopped
        if not best.fitness < before:
            break
    return _result(best, float(start.fitness[0]))


#: The name ``refine`` had up to 0.1.0 (``underactuated.stages.polish``), kept for one release.
polish = refine
