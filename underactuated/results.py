"""Saving and loading a run directory.

``DIR/result.json``: ``scenario`` (name), ``config`` (every scenario setting), ``seed``,
``genes``, ``versions`` (package versions), ``metrics`` (see ``search.result_metrics``; every
number of it from one engine, ``metrics_engine``, with the search engine's own scores and their
differences under ``cross_check``) and ``history`` (one object per generation). ``config`` has
the scenario TOML's nesting (``ga`` a table); the flat ``config`` of older files still loads.
``DIR/trajectory.npz``: ``t, q, v, tau, genes, active, tip`` and the rollout's flags ``stop,
diverged, singular, singular_events, saturated_events``. Figures: ``ga_history.png``, ``joints.png``, ``motion.png``,
``psc_timeline.png``. ``DIR/checkpoint.pkl`` is the GA checkpoint of a run in progress.
"""

from __future__ import annotations

import dataclasses
import json
import platform
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import UnderactuatedError
from .scenario import Scenario, ScenarioConfig
from .simulate import Trajectory


@dataclass(frozen=True)
class Generation:
    """One line of the GA history."""

    generation: int
    evaluations: int
    best_fitness: float
    best_objective: float
    best_violation: float
    feasible_fraction: float
    mean_objective_feasible: float | None


@dataclass(frozen=True, eq=False)
class Result:
    """The outcome of ``search.optimize``.

    Attributes:
        scenario: the scenario that was solved.
        seed: the GA seed.
        genes: best switching sequence ``(K,)``.
        fitness: its scalar fitness, from the engine that computed the metrics.
        metrics: the dict written to ``result.json["metrics"]``.
        trajectory: its full trajectory (from the same engine as the metrics).
        history: the GA history, one entry per generation.
    """

    scenario: Scenario
    seed: int
    genes: np.ndarray
    fitness: float
    metrics: dict[str, Any]
    trajectory: Trajectory
    history: tuple[Generation, ...]

    def save(self, out: str | Path, force: bool = False, figures: bool = True) -> Path:
        """Write the run directory ``out`` (module doc); return its path."""
        return save_result(self, out, force=force, figures=figures)

    @staticmethod
    def load(out: str | Path) -> Result:
        """Read a run directory written by ``save``."""
        return load_result(out)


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
    out = Path(out)
    path = out / "result.json"
    if not path.is_file():
        raise UnderactuatedError(f"no result.json in {str(out)!r}: not a run directory")
    try:
        doc: dict[str, Any] = json.loads(path.read_text())
        data = np.load(out / "trajectory.npz")
    except (OSError, ValueError) as exc:
        raise UnderactuatedError(f"run directory {str(out)!r} is unreadable: {exc}") from exc
    scenario = Scenario.from_config(ScenarioConfig.from_dict(doc["config"]))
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
