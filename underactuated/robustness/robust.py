"""The robust search's engine: every candidate scored on plants drawn around the model.

``RobustEngine(task, inner, settings)`` is an ``Engine`` (``sim.engines``). ``score(genes,
schedule)`` runs each candidate's switching controller (the PSC law on the nominal model, no
hold) on the ``settings.samples`` plants of ``model_draws`` with the compiled closed loop
(``kernel.perturbed``, its law evaluated at every RK4 stage as the simulator evaluates it, so
the unchanged plant gives the nominal search's own scores), then returns the raw scores the
objective reads with E, the terminal cost, the final error, the clearance and the path deviation
replaced by their ``measure`` over the plants (``"mean"``; ``"cvar"``: the mean of the worst
``cvar_fraction``; ``"worst"``), the worse direction being larger for the costs and smaller for
the clearance. The final state, the stop and the event counts are the nominal ones
(``inner``'s), which ``trajectory`` and ``warmup`` also pass through; a candidate that diverges
on any plant is diverged."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from .._repr import record_repr
from ..control.switching import SwitchingController
from ..sim.objectives import RawScores
from ..sim.task import Schedule
from .categories import GRIDS, model_change, model_parameters, parameter_kind
from .plants import Plant, PlantChange, plant

__all__ = ["RobustEngine", "aggregate", "model_draws"]


def model_draws(n: int, samples: int, seed: int) -> list[tuple[str, float, PlantChange]]:
    """``samples`` changes (parameter, value, change) of the model category, each one parameter
    of ``model_parameters(n)`` drawn uniformly, at a level drawn uniformly from its range."""
    gen = np.random.default_rng(np.random.SeedSequence([int(seed), 7919]))
    names = model_parameters(n)
    out = []
    for _ in range(int(samples)):
        name = names[int(gen.integers(len(names)))]
        lo, hi = GRIDS[parameter_kind(name)[0]]
        value = float(gen.uniform(lo, hi))
        out.append((name, value, model_change(name, value, n)))
    return out


def aggregate(values: np.ndarray, measure: str, fraction: float, worse: str = "max") -> np.ndarray:
    """The ``measure`` of ``values (B, S)`` over its plants ``(B,)`` (``worse``: "max" when larger is
    worse, "min" when smaller is)."""
    v = np.asarray(values, dtype=float)
    if measure == "mean":
        return v.mean(axis=1)
    ordered = np.sort(v, axis=1)
    if worse == "max":
        ordered = ordered[:, ::-1]
    if measure == "worst":
        return ordered[:, 0]
    k = max(1, math.ceil(fraction * v.shape[1]))
    return ordered[:, :k].mean(axis=1)


class RobustEngine:
    """An ``Engine`` whose scores are a candidate's measure over drawn plants (module doc)."""

    name = "robust"

    def __init__(self, task: Any, inner: Any, settings: Any):
        self.task, self.inner, self.settings = task, inner, settings
        arm = task.arm
        self.draws = model_draws(arm.n, settings.samples, settings.seed)
        cache: dict[str, Plant] = {}
        self.plants = [cache.setdefault(repr(c.facts()), plant(arm, c)) for _, _, c in self.draws]
        lim = task.controllers.torque_limit
        limit = np.full(arm.n, np.inf) if lim is None else np.asarray(lim, dtype=float).copy()
        limit[list(arm.passive)] = 0.0
        self.limit = limit
        #: Rollouts run on the drawn plants (S per candidate).
        self.rollouts = 0

    def __repr__(self) -> str:
        s = self.settings
        return record_repr("RobustEngine", inner=self.inner.name, samples=s.samples, measure=s.measure)

    def warmup(self) -> float:
        return float(self.inner.warmup())

    def trajectory(self, genes: Any, schedule: Schedule | None = None) -> Any:
        return self.inner.trajectory(genes, schedule)

    def plant_scores(self, genes: Any, schedule: Schedule | None = None) -> dict[str, np.ndarray]:
        """Per candidate and plant ``(B, S)``: ``E``, ``terminal``, ``final_error``, ``clearance``,
        ``deviation``, ``diverged``."""
        from ..kernel.perturbed_runs import perturbed_outcomes

        task = self.task
        G = np.asarray(genes)
        B, S, n = G.shape[0], len(self.plants), task.arm.n
        out = {k: np.empty((B, S)) for k in ("E", "terminal", "final_error", "clearance", "deviation", "diverged")}
        nothing = [None] * S
        for b in range(B):
            row = None if schedule is None else _row(schedule, b)
            ctrl = SwitchingController(task.controllers, G[b].astype(np.intp), task.goal, task.T, task.dt, row)
            final, clr, dev, div, E, term = perturbed_outcomes(
                ctrl,
                self.plants,
                nothing,
                task.x0,
                task.N,
                task.dt,
                self.limit,
                scene=task.scene,
                task=task,
                weights=task.weights,
                continuous=True,
            )
            out["E"][b], out["terminal"][b], out["clearance"][b], out["deviation"][b] = E, term, clr, dev
            out["final_error"][b] = np.abs(final[:, :n] - task.goal[:n]).max(axis=1)  # as RawScores: not wrapped
            out["diverged"][b] = div
        self.rollouts += B * S
        return out

    def score(self, genes: Any, schedule: Schedule | None = None) -> RawScores:
        """The nominal raw scores with the costs and distances replaced by their measure over
        the plants (module doc)."""
        nominal = self.inner.score(genes, schedule)
        per = self.plant_scores(genes, schedule)
        s = self.settings

        def agg(key: str, worse: str = "max") -> np.ndarray:
            return aggregate(per[key], s.measure, s.cvar_fraction, worse)

        clearance = agg("clearance", "min") if self.task.has_obstacles else nominal.clearance
        deviation = agg("deviation") if self.task.path_points is not None else nominal.deviation
        return replace(
            nominal,
            E=agg("E"),
            terminal=agg("terminal"),
            final_error=agg("final_error"),
            clearance=clearance,
            deviation=deviation,
            diverged=nominal.diverged | (per["diverged"] > 0.5).any(axis=1),
        )


def _row(schedule: Schedule, b: int) -> Schedule:
    """Row b of a schedule (a leading axis of 1 applies to every row)."""

    def pick(a: np.ndarray) -> np.ndarray:
        return a[:1] if a.shape[0] == 1 else a[b : b + 1]

    return Schedule(pick(schedule.kp), pick(schedule.kv), pick(schedule.starts))
