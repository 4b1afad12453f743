"""Record the built-in scenarios' answers at seeds 0 and 1 (full budget) as the golden file.

    python tests/golden/record.py tests/golden/builtins.json

The golden file pins today's genes, metrics and trajectory bytes; tests/test_golden.py checks that
a run reproduces them bit for bit. Re-record only when a change of the answers is intended, and
say so in the commit.
"""

from __future__ import annotations

import hashlib
import json
import sys

import numpy as np

from underactuated import load_scenario, optimize

SCENARIOS = ("paper-4.1-free", "paper-4.1-obstacle", "paper-4.2-tracking")
SEEDS = (0, 1)
#: Metrics that depend on the machine's clock, not on the answer.
TIMING = ("wall_time_s", "setup_s")


def digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def record(name: str, seed: int) -> dict:
    res = optimize(load_scenario(name), seed=seed, progress=False)
    tr = res.trajectory
    return {
        "genes": res.genes.tolist(),
        "fitness": res.fitness,
        "metrics": {k: v for k, v in res.metrics.items() if k not in TIMING},
        "trajectory": {k: digest(getattr(tr, k)) for k in ("q", "v", "tau", "active", "tip")},
        "history": digest(
            np.array([[h.best_fitness, h.best_objective, h.best_violation, h.feasible_fraction] for h in res.history])
        ),
    }


if __name__ == "__main__":
    out = {f"{name}/seed{seed}": record(name, seed) for name in SCENARIOS for seed in SEEDS}
    with open(sys.argv[1], "w") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
