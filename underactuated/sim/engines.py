"""Engines: a ``Task`` and a population of genes in, ``objectives.RawScores`` out.

Every engine offers the same three calls (``Engine``): ``score(genes (B, K)) -> RawScores``,
``trajectory(genes (K,)) -> Trajectory`` and ``warmup() -> seconds``. Genes are validated once,
by the engine, with ``Task.check_genes``.

- ``PinocchioEngine(task)`` (name ``"pinocchio"``): the reference. The population is simulated
  in one batch through Pinocchio's ``ModelPool`` (``simulate.PooledDynamics``); clearances come
  from coal, tip positions from Pinocchio's frame kinematics.
- ``PinocchioEngine(task, pooled=False)`` (``"pinocchio-serial"``): one rollout at a time with
  per-state CRBA, RNEA and ABA (``simulate.SerialDynamics``): the naive loop, kept as a
  second reference and a benchmark baseline.
- ``kernel.CompiledEngine(task)`` (``"compiled"``): the numba kernel for serial revolute chains
  (planar and spatial), a fast path that checks itself against Pinocchio and coal when it is built.

``scenario.runtime.make_engine(task, backend)`` (a layer above the kernel, so this one never
imports it) picks one: ``"pinocchio"``, ``"compiled"`` (or an error saying why not) or ``"auto"``
(the kernel where it models the task, else the reference, with the reason). The kernel does not
model joint limits (``Task.limits``): only these engines measure them.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from ..exceptions import SimulationError
from .objectives import RawScores, state_cost
from .simulate import BatchTrajectory, PooledDynamics, SerialDynamics, Trajectory, rollout
from .task import Schedule, Task

#: What a scenario's ``backend`` may ask for.
BACKENDS = ("auto", "pinocchio", "compiled")


class Engine(Protocol):
    """The scoring contract every engine implements (module doc)."""

    name: str
    task: Task

    def score(self, genes: Any, schedule: Schedule | None = None) -> RawScores:
        """Raw scores of a population ``genes (B, K)`` of PSC indices (with per-row gains and
        segment starts if ``schedule``; else the family's gains and equal segments)."""
        ...

    def trajectory(self, genes: Any, schedule: Schedule | None = None) -> Trajectory:
        """The full rollout of one sequence ``genes (K,)``, with tip positions."""
        ...

    def warmup(self) -> float:
        """Prepare for scoring (compile, load caches); return the seconds taken."""
        ...


def raw_scores(task: Task, bt: BatchTrajectory) -> RawScores:
    """The raw scores of simulated rollouts ``bt`` (B rollouts of N + 1 samples).

    E and the terminal term from the samples (``objectives.state_cost``), the clearance from
    coal over every sample and link–obstacle pair, the deviation from the tip positions (those
    of ``bt`` if it has them, else Pinocchio's frame kinematics); the joint-limit violations over
    every sample when the task has limits (``task.JointLimits.violation``).
    """
    n = task.n
    B = len(bt)
    E, terminal = state_cost(bt.q, bt.v, task.goal, task.weights)
    flat = bt.q.reshape(-1, n)
    if task.has_obstacles and B:
        assert task.scene is not None  # has_obstacles: the task has its scene
        clearance = task.scene.clearance(flat).reshape(B, -1).min(axis=1)
    else:
        clearance = np.full(B, np.inf)
    if task.path_points is not None and B:
        tip = bt.tip if bt.tip is not None else task.arm.tip_position(flat).reshape(B, bt.q.shape[1], -1)
        deviation = task.path_deviation(tip)
    else:
        deviation = np.zeros(B)
    final_error = np.abs(bt.q[:, -1] - task.goal[:n]).max(axis=1)
    limit_position: np.ndarray | None = None
    limit_velocity: np.ndarray | None = None
    if task.limits is not None:
        limit_position, limit_velocity = task.limits.violation(bt.q, bt.v)
    return RawScores(
        E=E,
        terminal=terminal,
        clearance=clearance,
        deviation=deviation,
        final_error=final_error,
        final_q=bt.q[:, -1].copy(),
        final_v=bt.v[:, -1].copy(),
        diverged=bt.diverged.copy(),
        singular=bt.singular.copy(),
        stop=bt.stop.copy(),
        singular_events=bt.singular_events.copy(),
        saturated_events=bt.saturated_events.copy(),
        limit_position=limit_position,
        limit_velocity=limit_velocity,
    )


class PinocchioEngine:
    """The reference engine: Pinocchio dynamics, coal distances (module doc).

    Args:
        task: what to simulate and measure.
        pooled: simulate the population in one ``ModelPool`` batch (True, ``"pinocchio"``) or
            one rollout at a time with per-state calls (False, ``"pinocchio-serial"``).
        threads: Pinocchio OpenMP threads of the pooled path (default 1; see ``simulate_batch``).
    """

    def __init__(self, task: Task, *, pooled: bool = True, threads: int | None = None):
        if threads is not None and not pooled:
            raise SimulationError(f"threads = {threads!r}: only the pooled engine runs on several threads")
        self.task = task
        self.pooled = bool(pooled)
        self.name = "pinocchio" if self.pooled else "pinocchio-serial"
        self._dynamics = PooledDynamics(task.arm, threads) if self.pooled else SerialDynamics(task.arm)

    def __repr__(self) -> str:
        return f"PinocchioEngine({self.task.arm.name}, pooled={self.pooled})"

    def _rollouts(self, g: np.ndarray, kinematics: bool, schedule: Schedule | None = None) -> BatchTrajectory:
        task = self.task
        x0 = np.broadcast_to(task.x0, (g.shape[0], 2 * task.n))
        if self.pooled or g.shape[0] <= 1:
            return rollout(
                self._dynamics,
                task.controllers,
                g.astype(np.intp),
                x0,
                task.goal,
                task.N,
                task.dt,
                kinematics,
                schedule,
            )

        def row(a: np.ndarray, b: int) -> np.ndarray:
            return a if a.shape[0] == 1 else a[b : b + 1]

        parts = [
            self._rollouts(
                g[b : b + 1],
                kinematics,
                None
                if schedule is None
                else Schedule(row(schedule.kp, b), row(schedule.kv, b), row(schedule.starts, b)),
            )
            for b in range(g.shape[0])
        ]
        return BatchTrajectory(
            t=parts[0].t,
            tip=np.concatenate([p.tip for p in parts]) if kinematics else None,
            **{
                k: np.concatenate([getattr(p, k) for p in parts])
                for k in (
                    "q",
                    "v",
                    "tau",
                    "active",
                    "genes",
                    "diverged",
                    "singular",
                    "singular_events",
                    "saturated_events",
                    "stop",
                )
            },
        )

    def rollouts(self, genes: Any, kinematics: bool = False, schedule: Schedule | None = None) -> BatchTrajectory:
        """Simulate a population ``genes (B, K)`` (with ``schedule``, see ``Engine.score``);
        tip positions too if ``kinematics``."""
        g = self.task.check_genes(genes)
        return self._rollouts(g, kinematics, self.task.check_schedule(schedule, *g.shape))

    def score(self, genes: Any, schedule: Schedule | None = None) -> RawScores:
        """Raw scores of a population ``genes (B, K)`` (``raw_scores`` of its rollouts)."""
        return raw_scores(self.task, self.rollouts(genes, schedule=schedule))

    def trajectory(self, genes: Any, schedule: Schedule | None = None) -> Trajectory:
        """The rollout of one sequence ``genes (K,)`` with tip positions."""
        g = np.asarray(genes)
        if g.ndim != 1:
            raise SimulationError(f"trajectory takes one sequence (K,), got shape {g.shape}")
        return self.rollouts(g[None, :], kinematics=True, schedule=schedule)[0]

    def score_with_trajectory(self, genes: Any, schedule: Schedule | None = None) -> tuple[RawScores, Trajectory]:
        """Raw scores and the trajectory of one sequence ``genes (K,)`` from one rollout."""
        g = np.asarray(genes)
        if g.ndim != 1:
            raise SimulationError(f"score_with_trajectory takes one sequence (K,), got shape {g.shape}")
        bt = self.rollouts(g[None, :], kinematics=True, schedule=schedule)
        return raw_scores(self.task, bt), bt[0]

    def warmup(self) -> float:
        """Nothing to compile: 0 s."""
        return 0.0
