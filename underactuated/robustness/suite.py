"""The robustness suite: a controller on a scenario's task through the six categories of
double_pendulum's robustness benchmark (``categories``), each run's success tested and scored
as the benchmark scores it (``score``).

``robustness(scenario, controller, ...)`` builds the runs, their plants (identical changes share
one ``Plant``) and disturbances, runs them with ``engine.simulate`` a category at a time (in
batches that keep the noise streams under ``BATCH_BYTES``) and returns a ``Report``.

A model change that ``plants.plant`` refuses (e.g. a joint without a fixed axis to scale an
inertia about) is not simulated: its row says why (``refused``) and it counts as a
failure, so a score never claims a run nobody made.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import record_repr
from ..exceptions import ScenarioError, SimulationError
from ..sim.simulate import time_grid
from .categories import (
    CATEGORIES,
    GRIDS,
    PULSE_AMPLITUDE,
    PULSE_SPACING,
    PULSE_WIDTH,
    PULSES_PER_JOINT,
    Protocol,
    RunSpec,
    check_categories,
    runs,
)
from .engine import ENGINES, simulate
from .plants import GEAR_RATIO, Plant, plant
from .score import overall, scores, success

__all__ = [
    "BATCH_BYTES",
    "DEFAULT_FINAL_TOLERANCE",
    "DEFAULT_REST_TOLERANCE",
    "Report",
    "merge_reports",
    "robustness",
    "torque_limit",
]

#: The benchmark's final-angle tolerance, rad (used when neither argument nor scenario sets one).
DEFAULT_FINAL_TOLERANCE = 0.35
#: The benchmark's final-velocity tolerance, rad/s (likewise).
DEFAULT_REST_TOLERANCE = 1.0
#: Largest size of the noise or pulse streams of one ``simulate`` call, bytes.
BATCH_BYTES = 64 * 2**20


@dataclass(frozen=True, eq=False)
class Report:
    """What a robustness suite found.

    Attributes:
        rows: one dict per run: ``category``, ``parameter``, ``level``, ``value``, ``rep``,
            ``delay_steps``, ``final`` ([q; v] at the end, 2n numbers, rad and rad/s),
            ``clearance`` (m; None: no obstacle), ``deviation`` (m), ``diverged``, ``success``,
            ``refused`` (why the plant was refused, or None; then final, clearance, deviation and
            diverged are None and success False).
        scores: the score in [0, 1] of every category run, in ``CATEGORIES`` order.
        overall: the mean of ``scores``.
        settings: the protocol, tolerances, limits and grids (plain numbers).
        wall_time: seconds the suite took.
        engine: the engine that ran it (``engine.ENGINES``).
    """

    rows: tuple[dict[str, Any], ...]
    scores: dict[str, float]
    overall: float
    settings: dict[str, Any]
    wall_time: float
    engine: str

    def __repr__(self) -> str:
        return record_repr("Report", runs=len(self.rows), overall=round(self.overall, 4), engine=self.engine)

    def counts(self) -> dict[str, int]:
        """Runs per category, in ``CATEGORIES`` order."""
        return {c: sum(r["category"] == c for r in self.rows) for c in self.scores}


def torque_limit(task: Any) -> np.ndarray:
    """The actuator clip ``(n,)`` N m: the task's ``controllers.torque_limit`` if set, else the URDF
    effort limits where > 0 (else inf); 0 on passive joints."""
    arm = task.arm
    given = getattr(task.controllers, "torque_limit", None)
    if given is not None:
        lim = np.array(given, dtype=float).reshape(-1)
    else:
        lim = np.array(arm.model.effortLimit, dtype=float)
        lim[~(lim > 0)] = np.inf
    lim[list(arm.passive)] = 0.0
    return lim


def _tolerance(name: str, given: float | None, scenario_value: float | None, default: float) -> tuple[float, str]:
    if given is not None:
        if isinstance(given, bool) or not (np.isfinite(given) and given > 0):
            raise SimulationError(f"{name} = {given!r}: must be a finite number > 0")
        return float(given), "argument"
    if scenario_value is not None:
        return float(scenario_value), "scenario"
    return default, "default (the benchmark's; the scenario sets none)"


def _whole(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise SimulationError(f"{name} = {value!r}: must be a whole number >= {low}")
    return int(value)


def _plain(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _batches(specs: list[RunSpec], N: int, n: int) -> list[list[RunSpec]]:
    size = max(1, BATCH_BYTES // max(1, N * n * 8))
    return [specs[i : i + size] for i in range(0, len(specs), size)]


def robustness(
    scenario: Any,
    controller: Any,
    *,
    levels: int = 21,
    reps: int = 10,
    perturbation_runs: int = 50,
    seed: int = 0,
    engine: str = "kernel",
    categories: Any = None,
    final_tolerance: float | None = None,
    rest_tolerance: float | None = None,
    duration: float | None = None,
    threads: int | None = None,
) -> Report:
    """Score ``controller`` (``.batch(t, X (B, 2n))``, ``.reset()``, e.g. ``Result.controller()``)
    on ``scenario``'s task (module doc): from its x0, N = round(T / dt) steps of its dt (T:
    ``duration`` s if given, a multiple of dt), over ``levels`` grid points per category,
    ``reps`` runs per noise level and ``perturbation_runs`` pulse runs, common random numbers
    from ``seed``. ``categories``: names (``categories.CATEGORIES``), None for all.
    ``final_tolerance`` rad and ``rest_tolerance`` rad/s: the success test's (default the
    scenario's, else 0.35 and 1.0). ``engine``: ``"kernel"`` or ``"pinocchio"``.

    Raises:
        SimulationError: a bad argument, named, before any run.
        ScenarioError: ``duration`` not a positive multiple of the scenario's dt.
    """
    start = time.perf_counter()
    if engine not in ENGINES:
        raise SimulationError(f"engine = {engine!r}: choose one of {', '.join(ENGINES)}")
    if threads is not None:
        _whole("threads", threads, 1)
    wanted = check_categories(categories)
    task = scenario.runtime.task
    arm = task.arm
    n, dt = arm.n, float(scenario.dt)
    for name in ("batch", "reset"):
        if not callable(getattr(controller, name, None)):
            raise SimulationError(
                f"the controller ({type(controller).__name__}) has no {name}(): give a plan's controller"
            )
    if getattr(controller, "n", n) != n:
        raise SimulationError(f"the controller is for {controller.n} joints, the scenario's arm has {n}")
    T = float(scenario.T) if duration is None else duration
    try:
        N = time_grid(float(T), dt)
    except (SimulationError, TypeError, ValueError):
        raise ScenarioError(
            f"duration = {T!r} s: must be a positive multiple of the scenario's dt = {dt:g} s"
        ) from None
    protocol = Protocol(
        n,
        tuple(arm.active),
        N,
        dt,
        _whole("levels", levels, 2),
        _whole("reps", reps, 1),
        _whole("perturbation_runs", perturbation_runs, 1),
        _whole("seed", seed, 0),
    )
    ft, ft_from = _tolerance("final_tolerance", final_tolerance, scenario.final_tolerance, DEFAULT_FINAL_TOLERANCE)
    rt, rt_from = _tolerance("rest_tolerance", rest_tolerance, scenario.rest_tolerance, DEFAULT_REST_TOLERANCE)
    obstacles = bool(task.has_obstacles)
    path = task.path_points is not None
    path_tol = float(scenario.path_tolerance) if path else None
    limit = torque_limit(task)
    x0, goal = np.asarray(task.x0, dtype=float).reshape(-1), np.asarray(task.goal, dtype=float).reshape(-1)
    specs = runs(protocol, wanted)

    plants: dict[str, Plant | str] = {}  # facts of a change -> its plant, or why it was refused
    rows: list[dict[str, Any]] = []
    for category in wanted:
        mine = [s for s in specs if s.category == category]
        for batch in _batches(mine, N, n):
            made: list[Plant | str] = []
            for s in batch:
                key = repr(sorted(s.change.facts().items()))
                if key not in plants:
                    try:
                        plants[key] = plant(arm, s.change)
                    except SimulationError as exc:
                        plants[key] = str(exc)
                made.append(plants[key])
            go = [i for i, p in enumerate(made) if isinstance(p, Plant)]
            out = None
            if go:
                out = simulate(
                    controller,
                    [made[i] for i in go],  # type: ignore[misc]
                    [batch[i].disturbance() for i in go],
                    x0,
                    N,
                    dt,
                    limit,
                    scene=task.scene if obstacles else None,
                    task=task if path else None,
                    engine=engine,
                    threads=threads,
                )
                ok = success(
                    out.final,
                    goal,
                    out.diverged,
                    final_tolerance=ft,
                    rest_tolerance=rt,
                    clearance=out.clearance if obstacles else None,
                    deviation=out.deviation if path else None,
                    path_tolerance=path_tol,
                )
            where = {i: k for k, i in enumerate(go)}
            for i, s in enumerate(batch):
                row: dict[str, Any] = {
                    "category": s.category,
                    "parameter": s.parameter,
                    "level": s.level,
                    "value": s.value,
                    "rep": s.rep,
                    "delay_steps": s.delay,
                }
                if i in where and out is not None:
                    k = where[i]
                    row.update(
                        final=[_plain(x) for x in out.final[k]],
                        clearance=_plain(float(out.clearance[k])) if obstacles else None,
                        deviation=float(out.deviation[k]),
                        diverged=bool(out.diverged[k]),
                        success=bool(ok[k]),
                        refused=None,
                    )
                else:
                    row.update(
                        final=None, clearance=None, deviation=None, diverged=None, success=False, refused=made[i]
                    )
                rows.append(row)

    table = scores([r["category"] for r in rows], np.array([r["level"] for r in rows]), [r["success"] for r in rows])
    settings = {
        "arm": arm.name,
        "n": n,
        "active": list(arm.active),
        "passive": list(arm.passive),
        "duration": N * dt,
        "dt": dt,
        "N": N,
        "levels": protocol.levels,
        "reps": protocol.reps,
        "perturbation_runs": protocol.perturbation_runs,
        "seed": protocol.seed,
        "categories": list(wanted),
        "final_tolerance": ft,
        "final_tolerance_from": ft_from,
        "rest_tolerance": rt,
        "rest_tolerance_from": rt_from,
        "clearance_tested": obstacles,
        "path_tolerance": path_tol,
        "torque_limit": [_plain(x) for x in limit],
        "x0": x0.tolist(),
        "goal": goal.tolist(),
        "controller": type(getattr(controller, "controller", controller)).__name__,
        "observer": None
        if getattr(controller, "observer", None) is None
        else {k: float(getattr(controller.observer, k)) for k in ("dt", "alpha", "beta", "gamma")},
        "grids": {k: list(v) for k, v in GRIDS.items()},
        "gear_ratio": GEAR_RATIO,
        "pulses": {
            "per_joint": PULSES_PER_JOINT,
            "spacing": PULSE_SPACING,
            "width": list(PULSE_WIDTH),
            "amplitude": list(PULSE_AMPLITUDE),
        },
        "refused_runs": sum(r["refused"] is not None for r in rows),
        "threads": threads,
    }
    return Report(tuple(rows), table, overall(table), settings, time.perf_counter() - start, engine)


def merge_reports(reports: list[Report], wall_time: float) -> Report:
    """One ``Report`` of the suites of disjoint categories (e.g. run as separate tasks): the rows
    in ``CATEGORIES`` order, each category's score as its own suite computed it, their mean, the
    first report's settings with every category listed, and ``wall_time`` s."""
    if not reports:
        raise SimulationError("no reports to merge")
    order = {c: i for i, c in enumerate(CATEGORIES)}
    reports = sorted(reports, key=lambda r: min(order[c] for c in r.scores))
    table: dict[str, float] = {}
    for r in reports:
        twice = set(table) & set(r.scores)
        if twice:
            raise SimulationError(f"categories {sorted(twice)} are in more than one report")
        table.update(r.scores)
    settings = {**reports[0].settings, "categories": list(table)}
    settings["refused_runs"] = sum(r.settings["refused_runs"] for r in reports)
    rows = tuple(row for r in reports for row in r.rows)
    return Report(rows, table, overall(table), settings, float(wall_time), reports[0].engine)
