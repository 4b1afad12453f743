"""What a run may cost, checked before any rollout: RK4 steps and memory; and the seed's form."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import UnderactuatedError
from ..scenario import Scenario

#: Default limits of one run, checked before any rollout (``optimize(..., limits=...)``, CLI
#: ``--no-limits``): RK4 steps over the whole search (a paper run is 3e7) and memory, bytes.
MAX_RK4_STEPS = 2e10
MAX_MEMORY = 8 * 2**30


def work_estimate(scenario: Scenario) -> dict[str, float]:
    """What a run will cost at most: ``rollouts`` (population × generations and the budgets of
    the later stages), ``rk4_steps`` (× T/dt) and ``memory`` (bytes: the largest batch's
    trajectories and segment records)."""
    P, G, K, N, n = (scenario.population, scenario.generations, scenario.segments, scenario.n_steps, scenario.arm.n)
    search = scenario.config.search
    rollouts = P * G
    for k in range(search.stages.count("cmaes")):
        rollouts += search.cmaes_budget(k)
    rollouts += search.stages.count("refine") * search.refine_rounds * K * (scenario.n_psc - 1)
    P = max(P, K * (scenario.n_psc - 1) if "refine" in search.stages else 0)  # the largest batch
    return {
        "rollouts": float(rollouts),
        "rk4_steps": float(rollouts * N),
        "memory": float(P * (K * (2 * n + 9) + 4 * (N + 1) * n) * 8),
    }


def check_work(scenario: Scenario, max_rk4_steps: float = MAX_RK4_STEPS, max_memory: float = MAX_MEMORY) -> None:
    """Refuse, before any work, a run beyond the limits (the error says how to raise them)."""
    w = work_estimate(scenario)
    if w["rk4_steps"] > max_rk4_steps:
        raise UnderactuatedError(
            f"the search's rollouts x T/dt = {w['rk4_steps']:.3g} RK4 steps exceeds the limit {max_rk4_steps:.3g} "
            "(a paper run is 3e7); lower the budget, or pass limits=None (CLI: --no-limits) to run it anyway"
        )
    if w["memory"] > max_memory:
        raise UnderactuatedError(
            f"a generation needs about {w['memory'] / 2**30:.3g} GiB (population x (segments and T/dt)), over the "
            f"limit {max_memory / 2**30:.3g} GiB; lower population, segments or T/dt, or pass limits=None "
            "(CLI: --no-limits)"
        )


def check_seed(seed: Any) -> int:
    """A GA seed: an integer >= 0 (the error names the bad value)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UnderactuatedError(f"seed = {seed!r}: must be an integer >= 0")
    return int(seed)
