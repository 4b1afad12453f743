"""A run's controller replayed in the toolkit's simulator and, if asked, in MuJoCo, side by side.

``replay_run(result, engine="mujoco")`` builds the run's controller (``Result.controller``: the
switching one, or the polished one when ``polished`` is given), closes the loop for the plan's T
plus ``hold`` seconds in the toolkit's plant (``control.closed_loop``, the reference) and in the
other engine, and measures both the way a run is measured (``oc.solve.motion_metrics`` over
[0, T] at the scenario's dt) plus the state at the end of the hold. Samples of a finer MuJoCo step
are taken at the scenario's dt (the step must divide it). The difference is the other engine's
figure minus the toolkit's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..control.closed_loop import ClosedLoop, closed_loop
from ..exceptions import SimulationError
from .mujoco import INTEGRATORS, mujoco_plant, run_mujoco

ENGINES = ("toolkit", "mujoco")
#: The figures compared side by side (``motion_metrics`` keys), numbers or per-joint lists.
COMPARED = ("final_error", "final_velocity_max", "min_clearance", "max_path_deviation", "peak_torque", "E")
#: A replay's figures per engine (besides ``COMPARED``): the hold's end and the limits.
HELD = ("held_error", "held_velocity_max", "peak_torque_all", "torque_within_limit")
MAX_HOLD = 3600.0


def _check(engine: str, dt: float | None, hold: float, integrator: str, scenario_dt: float) -> int:
    """The sampling ratio scenario dt / dt, or an error naming the bad setting."""
    if engine not in ENGINES:
        raise SimulationError(f"engine = {engine!r}; allowed: {', '.join(ENGINES)}")
    if integrator not in INTEGRATORS:
        raise SimulationError(f"integrator = {integrator!r}; allowed: {', '.join(INTEGRATORS)}")
    if not (np.isfinite(hold) and 0 <= hold <= MAX_HOLD):
        raise SimulationError(f"hold = {hold} s: must be within [0, {MAX_HOLD:g}] s")
    if dt is None:
        return 1
    if not (np.isfinite(dt) and dt > 0):
        raise SimulationError(f"dt = {dt}: must be a finite number of seconds > 0")
    ratio = int(round(scenario_dt / dt))
    if ratio < 1 or abs(ratio * dt - scenario_dt) > 1e-9 * scenario_dt:
        raise SimulationError(
            f"dt = {dt} s must divide the scenario's dt = {scenario_dt} s (e.g. {scenario_dt / 10:g})"
        )
    return ratio


def _figures(scenario: Any, genes: np.ndarray, run: ClosedLoop, ratio: int, limit: np.ndarray | None) -> dict[str, Any]:
    from ..oc.solve import motion_metrics

    N = scenario.n_steps
    q, v, tau = run.q[::ratio], run.v[::ratio], run.tau[::ratio]
    m = motion_metrics(scenario, q[: N + 1], v[: N + 1], tau[: N + 1], genes)
    out = {k: m.get(k) for k in COMPARED}
    out["final_q"] = m.get("final_q")
    out["held_error"] = float(np.abs(q[-1] - scenario.task.goal[: scenario.arm.n]).max())
    out["held_velocity_max"] = float(np.abs(v[-1]).max())
    out["peak_torque_all"] = np.abs(run.tau).max(axis=0).tolist()
    out["torque_within_limit"] = None if limit is None else bool(np.all(np.abs(run.tau) <= limit + 1e-9))
    out["diverged"] = bool(run.diverged)
    return out


def _difference(a: Any, b: Any) -> Any:
    if a is None or b is None or isinstance(a, bool):
        return None
    if isinstance(a, list):
        return [None if x is None or y is None else float(y - x) for x, y in zip(a, b)]
    return float(b - a)


def replay_run(
    result: Any,
    *,
    polished: Any = None,
    engine: str = "toolkit",
    dt: float | None = None,
    hold: float = 0.0,
    integrator: str = "rk4",
    urdf: str | None = None,
) -> dict[str, Any]:
    """Replay a run's controller (module doc).

    Args:
        result: the run (``Result``); polished: its ``Polished`` to replay instead, or None.
        engine: ``"toolkit"`` alone, or ``"mujoco"`` beside it.
        dt: MuJoCo's step, s (default the scenario's dt); it must divide the scenario's dt.
        hold: seconds run after T, in the controller's hold.
        integrator: MuJoCo's (``INTEGRATORS``).
        urdf: the URDF text MuJoCo compiles (default: the run's robot file as loaded).

    Returns:
        ``{"toolkit": figures, "mujoco": figures, "difference": {...}, "settings": {...}}``
        (no ``"mujoco"`` or ``"difference"`` for the toolkit alone); figures are ``COMPARED`` and
        ``HELD`` (and ``final_q``, ``diverged``).
    """
    sc = result.scenario
    ratio = _check(engine, dt, float(hold), integrator, sc.dt)
    ctrl = result.controller(hold=hold > 0) if polished is None else polished.controller(result, hold=hold > 0)
    task = sc.runtime.task
    T = sc.T + float(hold)
    limit = getattr(ctrl, "limit", None)
    if limit is None and ctrl.hold is not None:
        limit = ctrl.hold.limit
    genes = np.asarray(result.genes)
    ours = closed_loop(task.arm, ctrl, task.x0, T)
    out: dict[str, Any] = {"toolkit": _figures(sc, genes, ours, 1, limit)}
    settings = {"engine": engine, "hold_s": float(hold), "controller": type(ctrl).__name__}
    if engine == "mujoco":
        text = urdf if urdf is not None else task.arm.urdf
        if not text:
            raise SimulationError(
                f"{task.arm.name} has no URDF for MuJoCo to compile: {task.arm.urdf_error or 'none kept'}"
            )
        step = sc.dt if dt is None else float(dt)
        plant = mujoco_plant(text, task.arm, step, integrator)
        theirs = run_mujoco(plant, ctrl, task.x0, T)
        out["mujoco"] = _figures(sc, genes, theirs, ratio, limit)
        out["difference"] = {
            k: _difference(out["toolkit"].get(k), out["mujoco"].get(k)) for k in (*COMPARED, "held_error")
        }
        settings.update(dt=step, integrator=integrator)
    out["settings"] = settings
    return out
