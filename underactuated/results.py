"""Saving and loading a run directory.

``DIR/result.json``: ``scenario`` (name), ``config`` (every scenario setting), ``seed``,
``genes``, ``versions`` (package versions), ``metrics`` (see ``search.result_metrics``) and
``history`` (one object per generation). ``DIR/trajectory.npz``: ``t, q, v, tau, genes,
active, tip`` and the rollout's flags ``stop, diverged, singular, singular_events,
saturated_events``. Figures: ``ga_history.png``, ``joints.png``, ``motion.png``,
``psc_timeline.png``. ``DIR/checkpoint.pkl`` is the GA checkpoint of a run in progress.
"""

from __future__ import annotations

import dataclasses
import json
import platform
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import UnderactuatedError

if TYPE_CHECKING:
    from .search import Result

RESULT_FILES = ("result.json", "trajectory.npz", "ga_history.png", "joints.png", "motion.png", "psc_timeline.png")


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in ("underactuated", "pin", "coal", "numpy", "pymoo", "yourdfpy", "numba"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    return out


def check_output_dir(out: str | Path, force: bool = False, resume: bool = False) -> Path:
    """Refuse an existing output directory unless ``force`` or ``resume`` (before any work)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UnderactuatedError(f"output path {str(out)!r} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not (force or resume):
        raise UnderactuatedError(
            f"output directory {str(out)!r} exists and is not empty; pass --force to write into it "
            "(only the result files are replaced, nothing else is deleted) or --resume to continue a run"
        )
    return out


def save_result(result: Result, out: str | Path, force: bool = False, figures: bool = True) -> Path:
    """Write ``result`` into the run directory ``out`` (module doc); return the path."""
    out = Path(out)
    if out.is_dir() and (out / "result.json").exists() and not force:
        raise UnderactuatedError(f"{out / 'result.json'} exists; pass force=True (--force) to replace it")
    out.mkdir(parents=True, exist_ok=True)
    tr = result.trajectory
    np.savez_compressed(
        out / "trajectory.npz",
        t=tr.t,
        q=tr.q,
        v=tr.v,
        tau=tr.tau,
        genes=result.genes,
        active=tr.active,
        tip=tr.tip if tr.tip is not None else np.zeros((len(tr.t), 0)),
        stop=tr.stop,
        diverged=tr.diverged,
        singular=tr.singular,
        singular_events=tr.singular_events,
        saturated_events=tr.saturated_events,
    )
    doc = {
        "scenario": result.scenario.name,
        "config": result.scenario.to_dict(),
        "seed": result.seed,
        "genes": result.genes.tolist(),
        "versions": versions(),
        "metrics": result.metrics,
        "history": [dataclasses.asdict(h) for h in result.history],
    }
    tmp = out / "result.json.tmp"
    tmp.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    tmp.replace(out / "result.json")
    if figures:
        from .plots import save_figures

        save_figures(result, out)
    return out


def load_result(out: str | Path) -> Result:
    """Read a run directory written by ``save_result``."""
    from .scenario import _build
    from .search import Generation, Result
    from .simulate import Trajectory

    out = Path(out)
    path = out / "result.json"
    if not path.is_file():
        raise UnderactuatedError(f"no result.json in {str(out)!r}: not a run directory")
    try:
        doc: dict[str, Any] = json.loads(path.read_text())
        data = np.load(out / "trajectory.npz")
    except (OSError, ValueError) as exc:
        raise UnderactuatedError(f"run directory {str(out)!r} is unreadable: {exc}") from exc
    scenario = _build(doc["config"], None)
    m = doc["metrics"]
    tip = data["tip"] if data["tip"].size else None
    tr = Trajectory(
        t=data["t"],
        q=data["q"],
        v=data["v"],
        tau=data["tau"],
        active=data["active"],
        tip=tip,
        genes=data["genes"],
        diverged=bool(data["diverged"]),
        singular=bool(data["singular"]),
        singular_events=int(data["singular_events"]),
        saturated_events=int(data["saturated_events"]),
        stop=int(data["stop"]),
    )
    history = tuple(Generation(**h) for h in doc.get("history", []))
    return Result(scenario, int(doc["seed"]), np.asarray(doc["genes"]), float(m["fitness"]), m, tr, history)
