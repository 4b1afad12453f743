"""The files of a polished motion: ``save_polished`` (``polish.json``, ``trajectory.npz``,
``trajectory.csv``, ``robot.urdf``, the figures and the HTML page, ``POLISH_FILES``),
``load_both`` (read back without crocoddyl), ``load_plan`` (its controller, ``PolishedPlan``)
and the motions as ``simulate.Trajectory``
(``as_trajectory``, ``both_motions``: the switching motion, then the polished one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import PolishError, UnderactuatedError
from ..robot.model import Arm
from ..rundir import POLISH_FILES as _POLISH_FILES
from .solve import Polished

#: The files of a polished run directory (``save_polished``); ``polish.json`` is written last.
POLISH_FILES = _POLISH_FILES


def _feedback_trajectory(arm: Arm, t: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> Any:
    """A motion under the polish's feedback as a ``simulate.Trajectory``: no PSC is in force, so
    ``active`` is all −1 and ``genes`` empty."""
    from ..sim.simulate import Trajectory

    N = q.shape[0] - 1
    return Trajectory(
        t=t,
        q=q,
        v=v,
        tau=tau,
        active=np.full(N + 1, -1, dtype=np.intp),
        tip=arm.tip_position(q),
        genes=np.zeros(0, dtype=np.intp),
        diverged=not bool(np.all(np.isfinite(q))),
        singular=False,
        singular_events=0,
        saturated_events=0,
        stop=N,
    )


def as_trajectory(polished: Polished, arm: Arm) -> Any:
    """The replayed motion as a ``simulate.Trajectory`` (for figures and metrics): no PSC is in
    force, so ``active`` is all −1 and ``genes`` empty."""
    return _feedback_trajectory(arm, polished.t, polished.q, polished.v, polished.tau)


def both_motions(result: Any, polished: Polished) -> Any:
    """The switching motion, then the polished one, as one ``simulate.Trajectory`` for the
    viewer: t runs on through both (the polished samples start one dt after T), ``active`` is the
    switching motion's PSCs, then −1 (no PSC: ``viz`` labels it as optimal-control feedback)."""
    return _one_after_the_other(result.trajectory, as_trajectory(polished, result.scenario.arm))


def _one_after_the_other(sw: Any, pol: Any) -> Any:
    from dataclasses import replace

    dt = float(sw.t[1] - sw.t[0]) if len(sw.t) > 1 else 0.0
    return replace(
        sw,
        t=np.concatenate([sw.t, sw.t[-1] + dt + pol.t]),
        q=np.concatenate([sw.q, pol.q]),
        v=np.concatenate([sw.v, pol.v]),
        tau=np.concatenate([sw.tau, pol.tau]),
        active=np.concatenate([sw.active, pol.active]),
        tip=None if sw.tip is None or pol.tip is None else np.concatenate([sw.tip, pol.tip]),
        stop=len(sw.t) + pol.stop,
    )


def load_both(out: Any) -> tuple[Any, Any]:
    """The switching run and the combined motion (``both_motions``) of a polished directory
    written by ``save_polished``: (``Result`` of its ``source_run``, or of the parent folder when
    that is gone; ``simulate.Trajectory``). Needs no crocoddyl.

    The run found must be the one polished (``source_identity`` of ``polish.json``: seed, genes
    and the robot.urdf's SHA-256; seed and genes only in older files): a polished folder copied
    beside another run raises ``PolishError`` rather than playing one run's motion, then
    another's polish."""
    import json
    from pathlib import Path

    from ..results import load_result
    from ..safe_read import read_npz

    out = Path(out)
    try:
        doc = json.loads((out / "polish.json").read_text())
        if not isinstance(doc, dict):
            raise ValueError(f"polish.json holds a {type(doc).__name__}, not an object")
    except (OSError, ValueError, RecursionError) as exc:
        raise PolishError(
            f"{out} is not a polished directory (polish.json and trajectory.npz of 'underactuated polish'): {exc}"
        ) from exc
    source = doc.get("source_run")
    run = Path(source) if isinstance(source, str) and (Path(source) / "result.json").exists() else out.parent
    result = load_result(run)
    rows, n = len(result.trajectory.t), result.scenario.arm.n  # the polish replays on the run's grid
    try:  # each array's header is checked before its data is read: nothing inflates beyond this
        arrays = read_npz(
            out / "trajectory.npz", {"t": (rows,), "q": (rows, n), "v": (rows, n), "tau": (rows, n)}, "a polish's"
        )
    except UnderactuatedError as exc:
        raise PolishError(f"{out} is not a polished directory of this run: {exc}") from exc
    if any(a.shape[0] != rows for a in arrays.values()) or any(
        a.shape[1:] != (n,) for k, a in arrays.items() if k != "t"
    ):
        raise PolishError(
            f"{out / 'trajectory.npz'} holds arrays of shapes {[a.shape for a in arrays.values()]}: a polish of this "
            f"run has t ({rows},) and q, v, tau ({rows}, {n})"
        )
    differs = _identity_differs(doc, result)
    if differs:
        raise PolishError(
            f"{out} is not the polish of the run in {run}: its {differs}; a polished folder belongs beside the run "
            f"it was made from: put it back there, or polish this run (underactuated polish {run})"
        )
    pol = _feedback_trajectory(result.scenario.arm, arrays["t"], arrays["q"], arrays["v"], arrays["tau"])
    return result, _one_after_the_other(result.trajectory, pol)


@dataclass(frozen=True, eq=False)
class PolishedPlan:
    """The controller arrays of a saved polish (``load_plan``): ``u (N, m)``, ``K (N, m, 2n)``,
    ``xs (N+1, 2n)`` and the ``active`` joints, as ``Polished`` has them."""

    u: np.ndarray
    K: np.ndarray
    xs: np.ndarray
    active: tuple[int, ...]

    def controller(self, result: Any, hold: Any = True, convention: str | None = None, **lqr: Any) -> Any:
        """``Polished.controller``: the saved feedback as a ``control.FeedbackController``."""
        from ..control import feedback_controller

        return feedback_controller(self, result.scenario, hold=hold, convention=convention, **lqr)


def load_plan(out: Any) -> tuple[Any, PolishedPlan]:
    """The run and the saved controller of a polished directory (checked as ``load_both`` checks
    it: the run it was made from, each array's header before its data). Needs no crocoddyl."""
    from pathlib import Path

    from ..safe_read import read_npz

    result, _ = load_both(out)
    N, n, m = len(result.trajectory.t) - 1, result.scenario.arm.n, len(result.scenario.arm.active)
    path = Path(out) / "trajectory.npz"
    limits = {"u": (N, m), "K": (N, m, 2 * n), "xs": (N + 1, 2 * n), "active": (m,)}
    try:
        a = read_npz(path, limits, "a polish's")
    except UnderactuatedError as exc:
        raise PolishError(f"{out} holds no controller of this run: {exc}") from exc
    shapes = {k: v.shape for k, v in a.items()}
    if shapes != limits or [int(j) for j in a["active"]] != list(result.scenario.arm.active):
        raise PolishError(f"{path}: the controller's arrays have shapes {shapes}; this run's polish has {limits}")
    return result, PolishedPlan(a["u"], a["K"], a["xs"], tuple(int(j) for j in a["active"]))


def _identity(result: Any) -> dict[str, Any]:
    """What ties a polish to its switching run (``polish.json``'s ``source_identity``)."""
    import hashlib

    return {
        "seed": result.seed,
        "genes": np.asarray(result.genes).tolist(),
        "real_genes": None if result.reals is None else np.asarray(result.reals, dtype=float).tolist(),
        "robot_sha256": hashlib.sha256((result.scenario.arm.urdf or "").encode()).hexdigest(),
    }


def _identity_differs(doc: dict[str, Any], result: Any) -> str:
    """How the run ``result`` differs from the one ``doc`` (a ``polish.json``) was made from, in
    words ("" if it is the same)."""
    held = doc.get("source_identity")
    if not isinstance(held, dict):  # an older polish.json: its seed and genes
        held = {"seed": doc.get("seed"), "genes": doc.get("genes"), "real_genes": doc.get("real_genes")}
    now = _identity(result)
    if held.get("seed") != now["seed"]:
        return f"seed is {held.get('seed')}, the run's is {now['seed']}"
    if held.get("genes") is None or not np.array_equal(np.asarray(held["genes"]), np.asarray(now["genes"])):
        return "genes (the PSC sequence) are not the run's"
    if held.get("real_genes") is not None and (
        now["real_genes"] is None or not np.array_equal(np.asarray(held["real_genes"]), np.asarray(now["real_genes"]))
    ):
        return "real genes are not the run's"
    if held.get("robot_sha256") not in (None, now["robot_sha256"]):
        return f"robot.urdf SHA-256 is {held['robot_sha256'][:12]}..., the run's is {now['robot_sha256'][:12]}..."
    return ""


def _polish_json(polished: Polished, result: Any, source: str | None) -> bytes:
    import dataclasses
    import json

    from ..measure import finite_or_null
    from ..results import FORMAT_VERSION, UNITS
    from ..versions import versions

    sc = result.scenario
    doc = {
        "format_version": FORMAT_VERSION,
        "kind": "polish",
        "scenario": sc.name,
        "config": sc.to_dict(),
        "seed": result.seed,
        "source_run": source,
        "source_identity": _identity(result),
        "genes": np.asarray(result.genes).tolist(),
        "real_genes": None if result.reals is None else np.asarray(result.reals, dtype=float).tolist(),
        "versions": versions("crocoddyl"),
        "joints": {
            "names": list(sc.arm.joint_names),
            "active": [sc.arm.joint_names[i] for i in polished.active],
            "passive": [sc.arm.joint_names[i] for i in sc.arm.passive],
        },
        "units": {**UNITS, "u": "N m", "K": "N m per state unit (rad, rad/s)"},
        "converged": polished.converged,
        "iterations": polished.iterations,
        "wall_time_s": polished.wall_time_s,
        "stages": [{**dataclasses.asdict(s), "converged": s.converged} for s in polished.stages],
        "settings": dataclasses.asdict(polished.settings),
        "metrics": finite_or_null(polished.metrics),
        "switching_metrics": {
            k: result.metrics.get(k)
            for k in (
                "final_error",
                "final_velocity_max",
                "min_clearance",
                "max_path_deviation",
                "peak_torque",
                "objective",
            )
        },
    }
    return (json.dumps(doc, indent=2, allow_nan=False, default=_plain) + "\n").encode()


def _plain(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, tuple):
        return list(x)
    raise TypeError(f"{type(x).__name__} is not JSON data")


def save_polished(
    polished: Polished,
    result: Any,
    out: Any,
    *,
    force: bool = False,
    figures: bool = True,
    html: bool = False,
    source: str | None = None,
    lock: bool = True,
) -> Any:
    """Write a polished motion beside its switching run into the directory ``out``:
    ``polish.json`` (solver stages, iterations, wall time, settings, the replay's metrics and the
    switching run's for comparison), ``trajectory.npz`` (t, q, v, tau of the replay at dt, the
    controller u, K, xs, the active joints), ``trajectory.csv`` (t, q, v, tau), ``robot.urdf`` and,
    with ``figures``, ``polish_joints.png`` and ``polish_motion.png`` comparing both motions, with
    ``html``, ``animation.html`` (``viz.static_html``: the switching motion, then the polished one).
    Every file is rendered first and written through a temporary file; ``polish.json`` last.
    An existing ``polish.json`` is refused unless ``force``; so is an ``out`` that is the run
    directory ``source`` or holds a run (``rundir.check_polish_out``). The write holds
    ``RunLock(out)`` (unless ``lock=False``: the caller holds it), so a second polish into the same
    folder at the same time is refused with "in use by PID ...". ``polish.json`` records the run's
    identity (``source_identity``: seed, genes, robot.urdf's SHA-256), checked by ``load_both``.
    Returns the directory."""
    import contextlib
    from pathlib import Path

    from ..rundir import RunLock, check_marker, check_polish_out

    out = Path(out)
    result.scenario.config.require_portable("saving the polish (save_polished)")
    check_polish_out(out, source)
    check_marker(out, "polish.json", force)
    with RunLock(out) if lock else contextlib.nullcontext():
        check_polish_out(out, source)  # again under the lock: nothing can have become a run meanwhile
        check_marker(out, "polish.json", force)
        return _write_polished(polished, result, out, figures=figures, html=html, source=source)


def _write_polished(polished: Polished, result: Any, out: Any, *, figures: bool, html: bool, source: str | None) -> Any:
    import io

    from ..rundir import write_marked

    arm = result.scenario.arm
    doc = _polish_json(polished, result, source)
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        t=polished.t,
        q=polished.q,
        v=polished.v,
        tau=polished.tau,
        u=polished.u,
        K=polished.K,
        xs=polished.xs,
        active=np.asarray(polished.active, dtype=np.int64),
    )
    names = [f"{k}_{j}" for k in ("q", "v", "tau") for j in arm.joint_names]
    rows = np.column_stack([polished.t, polished.q, polished.v, polished.tau])
    csv = io.StringIO()
    np.savetxt(csv, rows, delimiter=",", header=",".join(["t", *names]), comments="", fmt="%.17g")
    files = {
        "trajectory.npz": buf.getvalue(),
        "trajectory.csv": csv.getvalue().encode(),
        "robot.urdf": (arm.urdf or "").encode(),
    }
    if figures:
        from ..viz.plots import render_polish_figures

        files.update(render_polish_figures(result, as_trajectory(polished, arm)))
    if html:
        from ..viz import static_html

        T = result.scenario.T
        title = (
            f"{result.scenario.name} (seed {result.seed}): the switching motion (0-{T:g} s), then its "
            f"optimal-control polish (from {T + result.scenario.dt:g} s); polished final error "
            f"{polished.metrics['final_error']:.2g} rad"
        )
        files["animation.html"] = static_html(both_motions(result, polished), result.scenario, title=title).encode()
    return write_marked(out, "polish.json", doc, files, POLISH_FILES)
