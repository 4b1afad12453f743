"""What a run may cost, checked before any rollout: RK4 steps and memory; and the seed's form."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..exceptions import UnderactuatedError
from ..scenario import Scenario

#: Default limits of one run, checked before any rollout (``optimize(..., limits=...)``, CLI
#: ``--no-limits``): RK4 steps over the whole search (a paper run is 3e7) and memory, bytes.
MAX_RK4_STEPS = 2e10
MAX_MEMORY = 8 * 2**30


def cmaes_popsize(scenario: Scenario, k: int) -> int:
    """The rows of a generation of the k-th (0-based) ``"cmaes"`` stage: ``search.cmaes_population``,
    or ``cma``'s default 4 + ⌊3 ln D⌋ for D real genes (``search.algorithms.cmaes``)."""
    lam = scenario.config.search.cmaes_popsize(k)
    return int(lam) if lam is not None else 4 + int(3 * math.log(max(scenario.space.n_real, 1)))


def _batches(scenario: Scenario) -> list[tuple[str, float]]:
    """The batches of the search as (what sets it, bytes): the GA's population, each CMA-ES stage's
    generation (its rows' trajectories and its samples and covariance) and a refinement round."""
    K, N, n, D = scenario.segments, scenario.n_steps, scenario.arm.n, scenario.space.n_real
    row = (K * (2 * n + 9) + 4 * (N + 1) * n) * 8  # a row's trajectories and segment records
    search = scenario.config.search
    out = [(f"population = {scenario.population}", float(scenario.population * row))]
    for k in range(search.stages.count("cmaes")):
        lam = cmaes_popsize(scenario, k)
        if lam <= search.cmaes_budget(k):  # (a budget below one generation scores nothing)
            named = "search.cmaes_population" if search.cmaes_popsize(k) is not None else "CMA-ES's default population"
            out.append(
                (f"{named} = {lam} (CMA-ES stage {k + 1})", float(lam * row + (4 * lam * (D + K) + 4 * D * D) * 8))
            )
    if "refine" in search.stages:
        out.append(
            (f"a refinement round ({K * (scenario.n_psc - 1)} neighbours)", float(K * (scenario.n_psc - 1) * row))
        )
    return out


def _rollouts(scenario: Scenario) -> list[tuple[str, float]]:
    """The rollouts of the search by the setting that gives them."""
    P, G, K = scenario.population, scenario.generations, scenario.segments
    search = scenario.config.search
    out = [(f"population x generations = {P} x {G}", float(P * G))]
    for k in range(search.stages.count("cmaes")):
        out.append(
            (f"search.cmaes_rollouts = {search.cmaes_budget(k)} (CMA-ES stage {k + 1})", float(search.cmaes_budget(k)))
        )
    refine = search.stages.count("refine") * search.refine_rounds * K * (scenario.n_psc - 1)
    if refine:
        out.append((f"search.refine_rounds = {search.refine_rounds}", float(refine)))
    return out


def work_estimate(scenario: Scenario) -> dict[str, float]:
    """What a run will cost at most: ``rollouts`` (population × generations and the budgets of
    the later stages; × (1 + samples) under ``search.robust``), ``rk4_steps`` (× T/dt) and
    ``memory`` (bytes: the largest batch's trajectories and segment records: the GA's
    population, a CMA-ES generation with its samples and covariance, or a refinement round)."""
    rollouts = sum(r for _, r in _rollouts(scenario))
    robust = scenario.config.search.robust
    if robust is not None:  # each candidate also runs on the drawn plants
        rollouts *= 1 + robust.samples
    return {
        "rollouts": float(rollouts),
        "rk4_steps": float(rollouts * scenario.n_steps),
        "memory": max(b for _, b in _batches(scenario)),
    }


def check_work(scenario: Scenario, max_rk4_steps: float = MAX_RK4_STEPS, max_memory: float = MAX_MEMORY) -> None:
    """Refuse, before any work, a run beyond the limits (the error names the setting that costs most
    and says how to raise the limits)."""
    w = work_estimate(scenario)
    if w["rk4_steps"] > max_rk4_steps:
        most = max(_rollouts(scenario), key=lambda part: part[1])[0]
        if scenario.config.search.robust is not None:
            most += f", times 1 + search.robust.samples = {1 + scenario.config.search.robust.samples}"
        raise UnderactuatedError(
            f"the search's rollouts x T/dt = {w['rk4_steps']:.3g} RK4 steps exceeds the limit {max_rk4_steps:.3g} "
            f"(a paper run is 3e7; most from {most}); lower the budget, or pass limits=None (CLI: --no-limits) "
            "to run it anyway"
        )
    if w["memory"] > max_memory:
        most = max(_batches(scenario), key=lambda part: part[1])[0]
        raise UnderactuatedError(
            f"a batch of {most} needs about {w['memory'] / 2**30:.3g} GiB (its rows x (segments and T/dt)), over "
            f"the limit {max_memory / 2**30:.3g} GiB; lower it, segments or T/dt, or pass limits=None "
            "(CLI: --no-limits)"
        )


def check_seed(seed: Any) -> int:
    """A GA seed: an integer >= 0 (the error names the bad value)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UnderactuatedError(f"seed = {seed!r}: must be an integer >= 0")
    return int(seed)
