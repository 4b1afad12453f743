"""Random answers for the tests: a run of random genes that runs to T (shared by
tests/test_plan_control.py and tests/test_robustness_plants.py)."""

from __future__ import annotations

import numpy as np

from underactuated import load_scenario
from underactuated.results import Result


def random_result(name: str, seed: int = 0, **over) -> Result:
    """``Result.from_genes`` of random genes (and real genes) of scenario ``name`` with ``over``,
    the first of up to 50 draws that runs to T (a singular stop freezes the state; no controller
    does)."""
    sc = load_scenario(name, **over)
    rng = np.random.default_rng(seed)
    for _ in range(50):
        genes = rng.integers(0, sc.n_psc, sc.segments)
        reals = rng.uniform(0.2, 0.8, sc.space.n_real) if sc.space.n_real else None
        r = Result.from_genes(sc, genes, reals)
        if r.trajectory.stop == sc.n_steps and not r.trajectory.diverged:
            return r
    raise AssertionError("no answer ran to T")
