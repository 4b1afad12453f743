"""Many robustness runs at once: the Pinocchio reference run by run, or the compiled kernel.

``simulate(controller, plants, disturbances, x0, N, dt, limit, ...)`` runs one controller on R
plants under R disturbances (``reference`` says what one run is) and returns what the success
tests need: the final states, the minimum link–obstacle distance and the maximum tip–path
distance over samples 0..N, and whether the run diverged. ``engine="kernel"`` computes the same
runs with ``kernel.perturbed`` (equal to the reference within the conformance tolerances);
``"pinocchio"`` is the reference.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import batch_repr
from ..exceptions import SimulationError
from .plants import Plant
from .reference import Disturbance, run_reference

__all__ = ["ENGINES", "Outcomes", "simulate"]

#: The engines ``simulate`` knows.
ENGINES = ("kernel", "pinocchio")


@dataclass(frozen=True, eq=False)
class Outcomes:
    """What R runs ended with.

    Attributes:
        final: the final states ``(R, 2n)`` = [q; v], rad and rad/s.
        clearance: minimum signed link–obstacle distance over the run ``(R,)``, m (inf: none).
        deviation: maximum tip distance from the path over the run ``(R,)``, m (0: no path).
        diverged: the state left the finite range ``(R,)``.
    """

    final: np.ndarray
    clearance: np.ndarray
    deviation: np.ndarray
    diverged: np.ndarray

    def __repr__(self) -> str:
        return batch_repr(self)


def simulate(
    controller: Any,
    plants: Sequence[Plant],
    disturbances: Sequence[Disturbance],
    x0: np.ndarray,
    N: int,
    dt: float,
    limit: np.ndarray,
    *,
    scene: Any = None,
    task: Any = None,
    engine: str = "kernel",
    threads: int | None = None,
) -> Outcomes:
    """R runs of ``controller`` (module doc): ``plants`` and ``disturbances`` of R each, from
    ``x0 (2n,)``, N steps of dt s, torques clipped to ``limit (n,)`` N m; ``scene`` (a
    ``robot.collision.Scene``, for the clearance) and ``task`` (a ``sim.task.Task`` with a path,
    for the deviation) may be None."""
    if engine not in ENGINES:
        raise SimulationError(f"engine = {engine!r}: choose one of {', '.join(ENGINES)}")
    if len(plants) != len(disturbances):
        raise SimulationError(f"{len(plants)} plants for {len(disturbances)} disturbances: give one of each per run")
    R = len(plants)
    n = plants[0].arm.n if R else 0
    for d in disturbances:
        if d is not None:
            d.check(N, n)
    if engine == "kernel":
        from ..kernel.perturbed_runs import perturbed_outcomes

        final, clearance, deviation, diverged, _, _ = perturbed_outcomes(
            controller, plants, disturbances, x0, N, dt, limit, scene=scene, task=task, threads=threads
        )
        return Outcomes(final, clearance, deviation, diverged)
    final = np.empty((R, 2 * n))
    clearance = np.full(R, np.inf)
    deviation = np.zeros(R)
    diverged = np.zeros(R, dtype=bool)
    for r, (p, d) in enumerate(zip(plants, disturbances, strict=True)):
        run = run_reference(controller, p, x0, N, dt, limit, d)
        final[r] = np.concatenate([run.q[-1], run.v[-1]])
        diverged[r] = run.diverged
        if scene is not None and scene.obstacles:
            clearance[r] = float(scene.clearance(run.q).min())
        if task is not None and task.path_points is not None:
            deviation[r] = float(task.path_deviation(scene_tip(p, run.q))[0])
    return Outcomes(final, clearance, deviation, diverged)


def scene_tip(plant: Plant, q: np.ndarray) -> np.ndarray:
    """Tip positions ``(1, N+1, d)`` of samples ``q (N+1, n)`` (the plant's kinematics are the
    model's: a change of inertia moves no frame)."""
    return plant.arm.tip_position(q)[None]
