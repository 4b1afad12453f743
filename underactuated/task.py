"""``Task``: what every engine is asked to simulate and measure, in one frozen record.

A task is an arm with its PSC family, the start and goal states, the weights W of the state
cost, the time grid and what to measure besides E: the link–obstacle scene and the desired tip
path. Engines (``engines``, ``kernel``) take a ``Task`` and return ``objectives.RawScores``;
how the raw scores are combined is not part of the task (``objectives.ObjectiveSettings``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .collision import Scene, path_deviation
from .controllers import PSCFamily
from .exceptions import SimulationError
from .model import Arm
from .simulate import check_inputs, time_grid


@dataclass(frozen=True, eq=False)
class Task:
    """A rollout task.

    Attributes:
        arm: the arm; controllers: its PSC family (built for this ``arm`` object).
        x0, goal: initial and goal states ``(2n,)`` = [q; v], rad and rad/s.
        weights: W ``(2n,)`` of the state cost E.
        T, dt: horizon and RK4 step, s (T a multiple of dt).
        scene: link–obstacle scene, or None for no obstacles.
        path_points: desired tip path ``(P, d)`` (plane coordinates for planar arms), m, or None.
    """

    arm: Arm
    controllers: PSCFamily
    x0: np.ndarray
    goal: np.ndarray
    weights: np.ndarray
    T: float = 10.0
    dt: float = 0.01
    scene: Scene | None = None
    path_points: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.controllers.arm is not self.arm:
            raise SimulationError("the controllers were built for another Arm object")
        if self.scene is not None and self.scene.arm is not self.arm:
            raise SimulationError("the scene was built for another Arm object")
        n = self.arm.n
        for name in ("x0", "goal", "weights"):
            value = np.array(getattr(self, name), dtype=float).reshape(-1)
            if value.shape != (2 * n,) or not np.all(np.isfinite(value)):
                raise SimulationError(f"{name} must be 2n = {2 * n} finite numbers ([q; v]), got {value.tolist()}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "T", float(self.T))
        object.__setattr__(self, "dt", float(self.dt))
        time_grid(self.T, self.dt)
        if self.path_points is not None:
            pts = np.array(self.path_points, dtype=float)
            if pts.ndim != 2 or pts.shape[0] < 2 or not np.all(np.isfinite(pts)):
                raise SimulationError(f"path_points must be (P >= 2, d) finite points, got shape {pts.shape}")
            pts.setflags(write=False)
            object.__setattr__(self, "path_points", pts)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.arm.n

    @property
    def N(self) -> int:
        """Number of RK4 steps T / dt."""
        return time_grid(self.T, self.dt)

    @property
    def has_obstacles(self) -> bool:
        return self.scene is not None and len(self.scene.obstacles) > 0

    def check_genes(self, genes: Any) -> np.ndarray:
        """Validate a population ``(B, K)`` (or one sequence ``(K,)``) of PSC indices; return it
        as a C-contiguous ``(B, K)`` int64 array. Raises ``SimulationError`` naming the bad value."""
        g = np.asarray(genes)
        if g.ndim == 1:
            g = g[None, :]
        g, _, _ = check_inputs(self.arm, self.controllers, g, self.x0, self.goal, self.N)
        return np.ascontiguousarray(g, dtype=np.int64)

    def path_deviation(self, tip: np.ndarray) -> np.ndarray:
        """Max distance of tip positions ``(B, N+1, d)`` from the desired path ``(B,)``, m."""
        if self.path_points is None:
            return np.zeros(tip.shape[0])
        return path_deviation(tip, self.path_points).max(axis=1)
