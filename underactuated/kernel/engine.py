"""``CompiledEngine``: a ``Task`` scored by the compiled chain kernel (package doc)."""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np
from numba import get_num_threads

from ..exceptions import FastPathUnavailable, SimulationError
from ..sim.objectives import RawScores
from ..sim.simulate import Trajectory
from ..sim.task import Schedule, Task
from .cache import ReuseCache
from .checks import chain_dynamics, chain_geometry, self_check
from .params import (
    NREC,
    NRES,
    REC_ALIVE,
    REC_CLR,
    REC_STOP,
    RES_CLR,
    RES_DEV,
    RES_DIV,
    RES_E,
    RES_FERR,
    RES_NSAT,
    RES_NSING,
    RES_SING,
    RES_STOP,
    RES_TERM,
    KernelGrid,
    SpatialParams,
    chain_params,
    controller_table,
    gain_tables,
    geometry_params,
    joint_table,
    kernel_chain,
    kernel_scene,
    segment_boundaries,
)
from .rollout import record_trajectory, score_batch

__all__ = ["CompiledEngine"]


class CompiledEngine:
    """Scores populations of switching sequences of a ``Task`` with the compiled kernel.

    Checks itself against Pinocchio (M, h, tip), ``PSCFamily.accelerations`` (q̈ and the singular
    test) and coal (distances) at construction. Not thread-safe (it keeps caches): one instance
    per task and thread. Rollouts run in parallel on numba's threads (``numba.set_num_threads``).

    Args:
        task: the arm, its PSCs, x0, goal, W, T, dt, the scene (or None) and the tip path (or
            None; plane points ``(P, 2)`` for planar arms, world points ``(P, 3)`` otherwise).
        reuse: skip duplicate rows, cache scored sequences and resume new ones from the
            segment-boundary state of their longest cached prefix (bit-identical to
            ``reuse=False``).
        cache_records: segment-boundary records kept for resumption (a ring buffer of
            (2n + 9) floats each plus a dict key: ~40 MB for n = 3 at the default; 200,000 keep
            about 40 generations of a K = 50 GA).
        cache_results: scored sequences kept (least recently used dropped first).
        check: compare with Pinocchio and coal at construction (leave True outside tests).
        seed: seed of the random states of that check.

    Raises:
        FastPathUnavailable: the arm, scene or path is not modelled, or the check failed (the
            reason says which and by how much).
    """

    name = "compiled"

    def __init__(
        self,
        task: Task,
        *,
        reuse: bool = True,
        cache_records: int = 200_000,
        cache_results: int = 200_000,
        check: bool = True,
        seed: int = 20240605,
    ):
        arm, family = task.arm, task.controllers
        self.task, self.arm, self.n = task, arm, arm.n
        self.N = task.N
        self.chain = chain_params(arm)
        self.geometry = geometry_params(arm, task.scene)
        self.has_obstacles = self.geometry.obstacles.shape[0] > 0
        self.has_path = task.path_points is not None
        if not family[0].collocated:
            raise FastPathUnavailable("PSC 0 is not the collocated controller")
        ctrl = controller_table(family)
        J = joint_table(self.chain, family, task.goal, task.weights)
        if check:
            self_check(arm, family, task.scene, self.chain, self.geometry, J, ctrl, seed)
        self._kchain = kernel_chain(
            self.chain,
            J,
            ctrl,
            np.array(arm.passive, dtype=np.int64),
            family.singular_tol,
            family.singular_policy == "infeasible",
            family.torque_limit is not None,
        )
        self._kscene = kernel_scene(self.geometry, self.n, task.path_points, isinstance(self.chain, SpatialParams))
        self._gains = gain_tables(family)
        self.reuse = bool(reuse)
        self._K: int | None = None
        self._grid = KernelGrid(self.N, task.dt, np.zeros(1, dtype=np.int64))
        self._cache = ReuseCache(cache_results, cache_records)
        #: Work counters: rows asked for, distinct rows, rows served from the cache, rows
        #: simulated (of which resumed from a prefix), RK4 steps simulated and skipped.
        self.stats = {
            "rows": 0,
            "unique": 0,
            "cached": 0,
            "simulated": 0,
            "resumed": 0,
            "steps_simulated": 0,
            "steps_saved": 0,
        }

    # ------------------------------------------------------------------ caches
    def __repr__(self) -> str:
        kind = "spatial" if isinstance(self.chain, SpatialParams) else "planar"
        return f"CompiledEngine({self.arm.name}, {kind}, reuse={self.reuse})"

    def clear_cache(self) -> None:
        """Forget every cached result and segment-boundary record."""
        self._cache.clear()

    def _setup_segments(self, K: int) -> None:
        if self._K == K:
            return
        self._K = K
        self._grid = KernelGrid(self.N, self.task.dt, segment_boundaries(self.N, K))
        self.clear_cache()

    def _fresh_start(self) -> np.ndarray:
        o = 2 * self.n
        start = np.zeros(o + NREC)
        start[:o] = self.task.x0
        start[o + REC_CLR] = math.inf
        start[o + REC_ALIVE] = 1.0
        start[o + REC_STOP] = self.N
        return start

    # ------------------------------------------------------------------ scoring
    def _run(
        self,
        genes: np.ndarray,
        starts: np.ndarray,
        i0s: np.ndarray,
        store: bool,
        grid: KernelGrid | None = None,
        schedule: Schedule | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        B, K = genes.shape
        grid = self._grid if grid is None else grid
        res = np.empty((B, NRES + 2 * self.n))
        recs = np.empty((B, K if store else 1, 2 * self.n + NREC))
        # longest rollouts first, dealt round-robin to the threads: they finish together
        order = np.argsort(i0s, kind="stable")
        inverse = np.empty_like(order)
        inverse[order] = np.arange(B)
        g, st, i0 = (np.ascontiguousarray(a[order]) for a in (genes, starts, i0s))
        if schedule is None:
            segs, (KP, KV) = grid.boundaries[None, :], self._gains
        else:
            # writable copies: numba compiles read-only arrays as another type
            pick = lambda a: np.array(a if a.shape[0] == 1 else a[order], order="C")  # noqa: E731
            segs, KP, KV = pick(schedule.starts), pick(schedule.kp), pick(schedule.kv)
        threads = max(1, min(get_num_threads(), B))
        score_batch(g, segs, KP, KV, st, i0, grid, self._kchain, self._kscene, res, recs, store, threads)
        return res[inverse], recs[inverse]

    def score(self, genes: Any, schedule: Schedule | None = None) -> RawScores:
        """Raw scores of a population ``genes (B, K)`` (or one sequence ``(K,)``) of PSC indices,
        with the family's gains and equal segments, or those of ``schedule``.

        Returns:
            ``objectives.RawScores`` (clearance inf without obstacles, deviation 0 without a path).

        Raises:
            SimulationError: bad genes (``Task.check_genes``) or schedule (``Task.check_schedule``).
        """
        g = self.task.check_genes(genes)
        B, K = g.shape
        schedule = self.task.check_schedule(schedule, B, K)
        self._setup_segments(K)
        self.stats["rows"] += B
        width = NRES + 2 * self.n
        if B == 0:
            return self._unpack(np.empty((0, width)))
        if not self.reuse or schedule is not None:  # prefixes are shared only under one schedule
            starts = np.broadcast_to(self._fresh_start(), (B, 2 * self.n + NREC)).copy()
            res, _ = self._run(g, starts, np.zeros(B, dtype=np.int64), False, schedule=schedule)
            self.stats["unique"] += B
            self.stats["simulated"] += B
            self.stats["steps_simulated"] += int(np.minimum(res[:, RES_STOP] + 1, self.N).sum())
            return self._unpack(res)
        out = self._cache.score(
            g,
            len(self.task.controllers),
            self._grid.boundaries,
            self.N,
            self._fresh_start(),
            width,
            self._run,
            self.stats,
        )
        return self._unpack(out)

    def _unpack(self, res: np.ndarray) -> RawScores:
        n, B = self.n, res.shape[0]
        return RawScores(
            E=res[:, RES_E].copy(),
            terminal=res[:, RES_TERM].copy(),
            clearance=res[:, RES_CLR].copy() if self.has_obstacles else np.full(B, np.inf),
            deviation=res[:, RES_DEV].copy() if self.has_path else np.zeros(B),
            final_error=res[:, RES_FERR].copy(),
            final_q=res[:, NRES : NRES + n].copy(),
            final_v=res[:, NRES + n : NRES + 2 * n].copy(),
            diverged=res[:, RES_DIV] > 0.5,
            singular=res[:, RES_SING] > 0.5,
            stop=res[:, RES_STOP].astype(np.int64),
            singular_events=res[:, RES_NSING].astype(np.int64),
            saturated_events=res[:, RES_NSAT].astype(np.int64),
        )

    def trajectory(self, genes: Any, schedule: Schedule | None = None) -> Trajectory:
        """The full rollout of one sequence ``genes (K,)`` (with ``schedule`` of one row, or the
        family's gains and equal segments), computed by the kernel, as a ``simulate.Trajectory``
        (t, q, v, tau, active, tip (plane coordinates for a planar arm, world for a spatial one),
        flags).

        Raises:
            SimulationError: ``genes`` is not one valid sequence, or a bad ``schedule``.
        """
        g = np.asarray(genes)
        if g.ndim != 1:
            raise SimulationError(f"trajectory takes one sequence (K,), got shape {g.shape}")
        g = self.task.check_genes(g)[0]
        schedule = self.task.check_schedule(schedule, 1, g.size)
        grid = KernelGrid(self.N, self.task.dt, segment_boundaries(self.N, g.size))
        if schedule is None:
            seg, KP, KV = grid.boundaries, self._gains[0][0], self._gains[1][0]
        else:
            seg, KP, KV = (np.array(a[0], order="C") for a in (schedule.starts, schedule.kp, schedule.kv))
        res, q, v, tau, active, tip = record_trajectory(
            g, seg, KP, KV, self._fresh_start(), grid, self._kchain, self._kscene
        )
        return Trajectory(
            t=np.arange(self.N + 1) * self.task.dt,
            q=q,
            v=v,
            tau=tau,
            active=active.astype(np.intp),
            tip=tip,
            genes=g.astype(np.intp),
            diverged=bool(res[RES_DIV] > 0.5),
            singular=bool(res[RES_SING] > 0.5),
            singular_events=int(res[RES_NSING]),
            saturated_events=int(res[RES_NSAT]),
            stop=int(res[RES_STOP]),
        )

    def warmup(self) -> float:
        """Compile (or load from numba's cache) this engine's kernels by scoring one row and one
        trajectory, leaving the caches and ``stats`` untouched; return the seconds taken."""
        start = time.perf_counter()
        grid = KernelGrid(self.N, self.task.dt, segment_boundaries(self.N, 1))
        genes = np.zeros((1, 1), dtype=np.int64)
        self._run(genes, self._fresh_start()[None, :].copy(), np.zeros(1, dtype=np.int64), True, grid)
        record_trajectory(
            genes[0],
            grid.boundaries,
            self._gains[0][0],
            self._gains[1][0],
            self._fresh_start(),
            grid,
            self._kchain,
            self._kscene,
        )
        return time.perf_counter() - start

    # ------------------------------------------------------------------ the kernel's pieces
    def dynamics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The kernel's M (B, n, n) and h (B, n) at states q, v (B, n)."""
        return chain_dynamics(self.chain, q, v)

    def clearance(self, q: np.ndarray) -> np.ndarray:
        """The kernel's minimum signed link–obstacle distance per state q (B, n), m."""
        return chain_geometry(self.chain, self.geometry, q)[0]

    def tip_position(self, q: np.ndarray) -> np.ndarray:
        """The kernel's tip position per state q (B, n), plane coordinates (B, 2) (world (B, 3) for
        a spatial arm), m."""
        return chain_geometry(self.chain, self.geometry, q)[1]


def compiled_cache_present() -> bool | None:
    """Whether numba's on-disk cache of the kernel's main function exists (True: a run loads it in
    about a second; False: the first run compiles it, tens of seconds); None if unknown."""
    try:
        from .rollout import score_batch

        return bool(os.path.exists(score_batch._cache._cache_file._index_path))  # type: ignore[attr-defined]
    except Exception:  # noqa: BLE001 - numba's private layout: unknown, never an error
        return None
