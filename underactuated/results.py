"""Saving and loading a run directory.

``DIR/result.json``: ``format_version`` (``FORMAT_VERSION``), ``scenario`` (name), ``config``
(every scenario setting), ``robot`` (the source as written, and the SHA-256 of the run's copy
``DIR/robot.urdf``, from which the run loads: the directory is self-contained), ``joints``
(names, passive ones), ``units``, ``seed``,
``genes``, ``versions`` (package versions), ``metrics`` (see ``search.result_metrics``; every
number of it from one engine, ``metrics_engine``, with the search engine's own scores and their
differences under ``cross_check``) and ``history`` (one object per generation). ``config`` has
the scenario TOML's nesting (``ga`` a table); the flat ``config`` of older files still loads.
``DIR/trajectory.npz``: ``t, q, v, tau, genes, active, tip`` and the rollout's flags ``stop,
diverged, singular, singular_events, saturated_events``; ``DIR/trajectory.csv`` the same samples
by joint name with units, for tools that do not read npz (or, with ``csv_layout="double_pendulum"``,
in double_pendulum's ``time, pos1.., vel1.., tau1..``). Figures: ``ga_history.png``, ``joints.png``, ``motion.png``,
``psc_timeline.png``. ``DIR/checkpoint.json`` (``checkpoint.pkl`` in older runs) is the GA
checkpoint of a run in progress; ``DIR/.lock`` (``RunLock``) marks a run in progress.

Writing is safe against symlinks, kills and concurrent runs (the mechanics are in ``rundir``):

- every file is written by ``atomic_write`` (a fresh temporary file in the directory, moved into
  place), so a symlink planted at a file's name is replaced, never followed, and a reader never
  sees a part of a file; a run directory that is itself a symlink is refused;
- ``result.json`` is the commit marker, written last: ``save_result`` renders everything in
  memory first, then removes an old ``result.json``, writes the other files, then
  ``result.json``. A directory with a ``result.json`` holds one complete run; a kill part way
  leaves no ``result.json`` (``load_result`` then says it is not a run directory);
- a run holds ``RunLock(DIR)`` from its start to its end; a second run into the same directory
  is refused with "in use by PID ...";
- ``--force`` (``force=True``) replaces exactly ``FORCE_REPLACES`` (``RESULT_FILES``,
  ``animation.html`` and the checkpoint files) and leaves every other file alone.

Reading checks before it uses (``load_result``; ``check_run`` without the robot or the arrays'
data): ``result.json`` holds no NaN, Infinity or nesting beyond ``_toml.MAX_DEPTH``, and each array
of ``trajectory.npz`` is refused by its header (``check_npz``: dtype, and a shape within the run's
N + 1 samples, n joints and K genes) before its data is read or inflated (``read_npz``).
"""

from __future__ import annotations

import dataclasses
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._repr import html_table, record_repr
from .control import SwitchingController, switching_controller
from .exceptions import UnderactuatedError
from .measure import check_answer, measure
from .run_record import encode, robot_record, scenario_of
from .rundir import (  # noqa: F401  (check_output_dir, RunLock: the run directory's API, as before)
    CHECKPOINT_FILES,
    FORCE_REPLACES,
    RESULT_FILES,
    VIEW_FILES,
    RunLock,
    atomic_write,
    check_marker,
    check_output_dir,
    os_reason,
    write_marked,
)
from .safe_read import check_npz, read_json, read_npz
from .scenario import STAGES, Scenario, ScenarioConfig, stage_name
from .sim.simulate import Trajectory
from .trajectory_csv import check_csv_layout, trajectory_csv
from .versions import versions
from .viz import static_html


@dataclass(frozen=True)
class Generation:
    """One line of the search history: a GA generation, or a batch of a later stage (``stage``
    ``"cmaes"`` or ``"refine"``, an old ``"polish"`` read as ``"refine"``; ``evaluations`` counts
    the run's rollouts so far)."""

    generation: int
    evaluations: int
    best_fitness: float
    best_objective: float
    best_violation: float
    feasible_fraction: float
    mean_objective_feasible: float | None
    stage: str = "ga"

    def __post_init__(self) -> None:
        object.__setattr__(self, "stage", stage_name(self.stage))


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
        history: the search history, one entry per GA generation and per batch of later stages.
        reals: the best real genes ``(D,)`` in [0, 1] (``scenario.space``), or None when the
            scenario has none (the paper's search).
    """

    scenario: Scenario
    seed: int
    genes: np.ndarray
    fitness: float
    metrics: dict[str, Any]
    trajectory: Trajectory
    history: tuple[Generation, ...]
    reals: np.ndarray | None = None

    def __repr__(self) -> str:
        m = self.metrics
        return record_repr(
            "Result",
            self.scenario.name,
            seed=self.seed,
            fitness=self.fitness,
            feasible=m.get("feasible"),
            final_error=m.get("final_error"),
            K=len(self.genes),
            generations=sum(1 for h in self.history if h.stage == "ga"),
        )

    def _repr_html_(self) -> str:
        m = self.metrics
        rows = {
            "genes": " ".join(str(int(g)) for g in self.genes),
            "fitness": self.fitness,
            "feasible": m.get("feasible"),
            "why not": "; ".join(m.get("infeasible_reasons") or []) or "-",
            "final error (rad)": m.get("final_error"),
            "final velocity max (rad/s)": m.get("final_velocity_max"),
            "min clearance (m)": m.get("min_clearance"),
            "max path deviation (m)": m.get("max_path_deviation"),
            "peak torque (N m)": m.get("peak_torque"),
            "rollouts": m.get("rollouts"),
        }
        return html_table(repr(self), {k: v for k, v in rows.items() if v is not None})

    def save(
        self,
        out: str | Path,
        force: bool = False,
        figures: bool = True,
        html: bool = False,
        csv_layout: str = "toolkit",
    ) -> Path:
        """Write the run directory ``out`` (``save_result``; module doc); return its path.
        ``csv_layout``: ``trajectory.csv``'s columns (``trajectory_csv.CSV_LAYOUTS``: ``"toolkit"``, or
        ``"double_pendulum"`` for that benchmark's loaders). Does not take ``RunLock``: the
        caller holds it for the whole run."""
        return save_result(self, out, force=force, figures=figures, html=html, csv_layout=csv_layout)

    @staticmethod
    def load(out: str | Path, robot: str | Path | None = None) -> Result:
        """Read a run directory written by ``save`` (``robot``: its arm from this URDF file or shipped
        name, when the run's ``robot.urdf`` is gone; ``load_result``)."""
        return load_result(out, robot)

    def controller(self, hold: Any = True, convention: str | None = None, **lqr: Any) -> SwitchingController:
        """This run's plan as a controller another simulator or a robot can call:
        ``ctrl(t, x) -> tau (n,)``, ``ctrl.batch(t, X (B, 2n))``, ``ctrl.get_control_output(x, t)``
        (``control.plan``). It applies the simulator's law exactly (schedule, searched gains,
        singular policy, torque limits) and after T its LQR hold at the goal (``hold=True``; a
        ``control.Hold``; False for none; ``lqr``: ``Q``, ``R``, ``region`` of ``control.lqr_hold``).
        ``convention="double_pendulum"``: it takes states in that project's angles."""
        return switching_controller(self.scenario, self.genes, self.reals, hold=hold, convention=convention, **lqr)

    @classmethod
    def from_genes(cls, scenario: Scenario, genes: Any, real_genes: Any = None, *, seed: int = 0) -> Result:
        """The result of an answer found elsewhere (pymoo's own ``minimize`` on
        ``search.SwitchingProblem``, another optimiser, a hand-made sequence): ``genes (K,)`` PSC
        indices and ``real_genes (D,)`` in [0, 1] (None when the scenario has none), scored by
        the reference engine with the same metrics, dt/10 replay and trajectory as
        ``optimize``'s result for those genes. It saves, loads, shows and polishes like any run.

        ``history`` is empty; ``metrics["rollouts"]`` is 0 and ``metrics["origin"]`` is
        ``"from_genes"`` (no search ran here, so there is no ``cross_check`` or ``stages``).
        Bad genes raise a SimulationError naming the shape or values the scenario allows."""
        g, r = check_answer(scenario, genes, real_genes)
        answer = measure(scenario, g, r)
        metrics = {**answer.metrics, "origin": "from_genes"}
        return cls(scenario, int(seed), g, float(answer.evaluation.fitness[0]), metrics, answer.trajectory, (), r)


def _trajectory_npz(result: Result) -> bytes:
    tr = result.trajectory
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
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
    return buf.getvalue()


#: The layout of result.json and the files beside it: 2 adds ``robot.urdf``, ``trajectory.csv``,
#: ``format_version``, ``robot``, ``joints`` and ``units`` (files without it are version 1 and load);
#: 3 adds ``robot.model`` (``Arm.facts``: gravity, passive joints, limits, damping, friction), which
#: a load rebuilds and checks (version 2 files rebuild with Pinocchio's default gravity, as they ran).
FORMAT_VERSION = 3
#: Units of the trajectory's arrays and of the metrics.
UNITS = {
    "t": "s",
    "q": "rad",
    "v": "rad/s",
    "tau": "N m",
    "tip": "m",
    "final_error": "rad",
    "final_velocity_max": "rad/s",
    "min_clearance": "m",
    "max_path_deviation": "m",
    "peak_torque": "N m",
    "wall_time_s": "s",
}


def _result_json(result: Result) -> bytes:
    arm = result.scenario.arm
    doc = {
        "format_version": FORMAT_VERSION,
        "scenario": result.scenario.name,
        "config": result.scenario.to_dict(),
        "seed": result.seed,
        "genes": result.genes.tolist(),
        "real_genes": None if result.reals is None else np.asarray(result.reals, dtype=float).tolist(),
        "versions": versions(),
        "robot": robot_record(result.scenario),
        "joints": {"names": list(arm.joint_names), "passive": [arm.joint_names[i] for i in arm.passive]},
        "units": UNITS,
        "metrics": result.metrics,
        "history": [dataclasses.asdict(h) for h in result.history],
    }
    return encode(doc)


def save_result(
    result: Result,
    out: str | Path,
    force: bool = False,
    figures: bool = True,
    html: bool = False,
    csv_layout: str = "toolkit",
) -> Path:
    """Write ``result`` into the run directory ``out`` (module doc); return the path.

    Everything is rendered in memory first (a failure leaves the directory as it was); then an
    existing ``result.json`` is removed, ``trajectory.npz`` and the figures are written with
    ``atomic_write``, files of ``RESULT_FILES`` and ``VIEW_FILES`` the new result does not
    have (figures when ``figures=False``, ``animation.html`` unless ``html``: the page of
    ``viz.static_html``) are removed so the directory never mixes two runs, and ``result.json``
    is written last. An existing ``result.json`` is refused unless ``force``. A run directory that
    is a symlink is refused.

    This does not take ``RunLock(out)``: the caller holds it for the whole run (``runner.run_into``
    does), so that a second run cannot interleave its checkpoints and results with this one.
    """
    out = Path(out)
    result.scenario.config.require_portable("saving the run (Result.save)")
    check_csv_layout(csv_layout)
    check_marker(out, "result.json", force)
    doc = _result_json(result)
    files = {
        "trajectory.npz": _trajectory_npz(result),
        "trajectory.csv": trajectory_csv(result.trajectory, result.scenario.arm, csv_layout),
        "robot.urdf": result.scenario.arm.urdf.encode(),
    }
    if figures:
        from .viz.plots import render_figures  # here, not at the top: keeps matplotlib out of `import underactuated`

        files.update(render_figures(result))
    if html:
        files[VIEW_FILES[0]] = static_html(result).encode()
    return write_marked(out, "result.json", doc, files, (*RESULT_FILES, *VIEW_FILES))


# ------------------------------------------------------------------------------------ load
_TRAJECTORY_KEYS = (
    "t",
    "q",
    "v",
    "tau",
    "genes",
    "active",
    "tip",
    "stop",
    "diverged",
    "singular",
    "singular_events",
    "saturated_events",
)
_REQUIRED = ("config", "seed", "genes", "metrics")


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def generation_error(h: Any) -> str | None:
    """None if ``h`` is a valid line of a search history (``Generation``'s fields: whole counts
    >= 0, finite numbers, a feasible fraction in [0, 1], a known stage), else what is wrong."""
    names = [f.name for f in dataclasses.fields(Generation)]
    required = [k for k in names if k != "stage"]  # runs written before the staged search have no stage
    if not (isinstance(h, dict) and set(required) <= set(h) <= set(names)):
        return f"must be an object with {', '.join(names)}"
    if not (isinstance(h.get("stage", "ga"), str) and stage_name(h.get("stage", "ga")) in STAGES):
        return f"stage must be one of {', '.join(STAGES)}"
    for key in ("generation", "evaluations"):
        if not (_is_int(h[key]) and h[key] >= 0):
            return f"{key} must be an integer >= 0"
    for key in ("best_fitness", "best_objective", "best_violation", "feasible_fraction"):
        if not _is_number(h[key]):
            return f"{key} must be a finite number"
    if h["best_violation"] < 0 or not 0 <= h["feasible_fraction"] <= 1:
        return "best_violation must be >= 0 and feasible_fraction in [0, 1]"
    if not (h["mean_objective_feasible"] is None or _is_number(h["mean_objective_feasible"])):
        return "mean_objective_feasible must be a finite number or null"
    return None


def _read_doc(path: Path) -> dict[str, Any]:
    doc = read_json(path)
    if not isinstance(doc, dict):
        raise UnderactuatedError(
            f"{path} holds a JSON {type(doc).__name__}, not the object of a run ({', '.join(_REQUIRED)}, history)"
        )
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise UnderactuatedError(f"{path} lacks {', '.join(missing)} (a run's result.json has {', '.join(_REQUIRED)})")
    if not isinstance(doc["config"], dict):
        raise UnderactuatedError(f"{path}: 'config' must be an object of scenario settings, got {doc['config']!r:.80}")
    if not _is_int(doc["seed"]):
        raise UnderactuatedError(f"{path}: 'seed' must be an integer, got {doc['seed']!r:.80}")
    genes = doc["genes"]
    if not isinstance(genes, list) or not genes or not all(_is_int(g) and g >= 0 for g in genes):
        raise UnderactuatedError(f"{path}: 'genes' must be a non-empty list of PSC indices, got {genes!r:.80}")
    m = doc["metrics"]
    if not isinstance(m, dict) or not _is_number(m.get("fitness")):
        raise UnderactuatedError(f"{path}: 'metrics' must be an object with a finite number 'fitness', got {m!r:.80}")
    history = doc.get("history", [])
    if not isinstance(history, list):
        raise UnderactuatedError(f"{path}: 'history' must be a list of generations, got {history!r:.80}")
    for i, h in enumerate(history):
        why = generation_error(h)
        if why is not None:
            raise UnderactuatedError(f"{path}: history[{i}] {why}, got {h!r:.120}")
    return doc


def array_limits(scenario: Scenario) -> dict[str, tuple[int, ...]]:
    """The largest shape each array of a run's ``trajectory.npz`` may have for ``scenario``:
    N + 1 samples (N = T / dt), n joints, K genes, the flags scalars."""
    return _limits(round(scenario.config.T / scenario.config.dt) + 1, scenario.arm.n, scenario.segments)


def _limits(rows: int, n: int, K: int) -> dict[str, tuple[int, ...]]:
    return {
        "t": (rows,),
        "q": (rows, n),
        "v": (rows, n),
        "tau": (rows, n),
        "genes": (K,),
        "active": (rows,),
        "tip": (rows, 3),
        **{k: () for k in ("stop", "diverged", "singular", "singular_events", "saturated_events")},
    }


def check_run(out: str | Path) -> dict[str, Any]:
    """The ``result.json`` of the run directory ``out`` if it passes ``load_result``'s checks that
    need neither the robot nor the arrays' data: the document's (``_read_doc``), its config as a
    scenario's settings, its genes' count, and ``trajectory.npz`` holding every array with a
    numeric header within the config's shapes (``check_npz``). Else an ``UnderactuatedError``.
    What a sweep uses to count a cell complete, cheaply."""
    out = Path(out)
    path, npz = out / "result.json", out / "trajectory.npz"
    if not path.is_file():
        raise UnderactuatedError(f"no result.json in {str(out)!r}: not a run directory")
    doc = _read_doc(path)
    try:
        config = ScenarioConfig.from_dict(doc["config"])
    except UnderactuatedError as exc:
        raise UnderactuatedError(f"{path}: 'config' is not a valid scenario: {exc}") from exc
    if len(doc["genes"]) != config.segments:
        raise UnderactuatedError(f"{path}: 'genes' must be {config.segments} PSC indices (its config's segments)")
    if not npz.is_file():
        raise UnderactuatedError(f"{npz} is missing: the run directory is incomplete")
    try:
        found = check_npz(npz, _limits(round(config.T / config.dt) + 1, len(config.x0) // 2, config.segments))
    except UnderactuatedError:
        raise
    except Exception as exc:  # a damaged zip raises any of a dozen types
        raise UnderactuatedError(f"{npz} is damaged or truncated ({type(exc).__name__}: {exc})") from exc
    missing = [k for k in _TRAJECTORY_KEYS if k not in found]
    if missing:
        raise UnderactuatedError(f"{npz} lacks the arrays {', '.join(missing)}")
    return doc


def _read_arrays(path: Path, limits: dict[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """The arrays ``_TRAJECTORY_KEYS`` of a run's ``trajectory.npz``, within ``limits``
    (``array_limits`` of its scenario), by ``read_npz``."""
    return read_npz(path, {k: limits[k] for k in _TRAJECTORY_KEYS})


def _trajectory_of(arrays: dict[str, np.ndarray], path: Path, scenario: Scenario, genes: np.ndarray) -> Trajectory:
    def bad(key: str, what: str) -> UnderactuatedError:
        a = arrays[key]
        return UnderactuatedError(f"{path}: {key!r} ({a.dtype}, shape {a.shape}) must be {what}")

    for key, a in arrays.items():
        if a.dtype.kind not in "biuf":
            raise bad(key, "numeric")
    n = scenario.arm.n
    t = arrays["t"]
    if t.ndim != 1 or len(t) < 1:
        raise bad("t", "1-D sample times (N+1,)")
    n1 = len(t)
    for key in ("q", "v", "tau"):
        if arrays[key].shape != (n1, n):
            raise bad(key, f"({n1}, {n}): one row per sample, one column per joint of the arm")
    active = arrays["active"]
    if active.shape != (n1,) or active.dtype.kind not in "iu":
        raise bad("active", f"integer PSC indices ({n1},)")
    tip = arrays["tip"]
    if tip.ndim != 2 or tip.shape[0] != n1 or tip.shape[1] not in (0, 2, 3):
        raise bad("tip", f"({n1}, 2), ({n1}, 3) or ({n1}, 0)")
    if arrays["genes"].dtype.kind not in "iu" or not np.array_equal(arrays["genes"], genes):
        raise UnderactuatedError(f"{path}: its genes differ from result.json's: the directory mixes files of two runs")
    flags = {}
    for key in ("stop", "diverged", "singular", "singular_events", "saturated_events"):
        a = arrays[key]
        if a.shape != () or (key in ("diverged", "singular")) != (a.dtype.kind == "b"):
            raise bad(key, "a boolean" if key in ("diverged", "singular") else "an integer")
        if key not in ("diverged", "singular") and (a.dtype.kind not in "iu" or a < 0):
            raise bad(key, "a non-negative integer")
        flags[key] = a.item()
    if flags["stop"] >= n1:
        raise bad("stop", f"an index of a sample, below {n1}")
    return Trajectory(
        t=t,
        q=arrays["q"],
        v=arrays["v"],
        tau=arrays["tau"],
        active=active,
        tip=tip if tip.size else None,
        genes=arrays["genes"],
        diverged=bool(flags["diverged"]),
        singular=bool(flags["singular"]),
        singular_events=int(flags["singular_events"]),
        saturated_events=int(flags["saturated_events"]),
        stop=int(flags["stop"]),
    )


def load_result(out: str | Path, robot: str | Path | None = None) -> Result:
    """Read a run directory written by ``save_result``. A damaged one (truncated or missing
    files, missing keys, wrong types, files of two runs) raises ``UnderactuatedError`` naming
    the file and what is wrong; so does one without its ``robot.urdf`` whose source robot is not
    the URDF it used (``run_record.scenario_of``), unless ``robot`` (a URDF file or shipped name)
    is passed on purpose."""
    out = Path(out)
    path = out / "result.json"
    if not path.is_file():
        raise UnderactuatedError(f"no result.json in {str(out)!r}: not a run directory")
    doc = _read_doc(path)
    scenario = scenario_of(doc, path, robot)
    genes = np.asarray(doc["genes"])
    if len(genes) != scenario.segments or genes.max() >= scenario.n_psc:
        raise UnderactuatedError(
            f"{path}: 'genes' must be {scenario.segments} PSC indices below {scenario.n_psc} (its config's "
            f"segments and PSCs), got {doc['genes']!r:.80}"
        )
    D = scenario.space.n_real
    reals = doc.get("real_genes")
    if D == 0 and reals is not None:
        raise UnderactuatedError(
            f"{path}: 'real_genes' must be null (its config's search has no real genes), got {reals!r:.80}"
        )
    if D > 0 and not (
        isinstance(reals, list) and len(reals) == D and all(_is_number(x) and 0 <= x <= 1 for x in reals)
    ):
        raise UnderactuatedError(
            f"{path}: 'real_genes' must be {D} numbers in [0, 1] (its config's search space), got {reals!r:.80}"
        )
    npz = out / "trajectory.npz"
    tr = _trajectory_of(_read_arrays(npz, array_limits(scenario)), npz, scenario, genes)
    m = doc["metrics"]
    if isinstance(m.get("stages"), list):  # a stage under its old name ("polish") is the same stage
        m["stages"] = [
            {**e, "stage": stage_name(e["stage"])} if isinstance(e, dict) and isinstance(e.get("stage"), str) else e
            for e in m["stages"]
        ]
    history = tuple(Generation(**h) for h in doc.get("history", []))
    return Result(
        scenario,
        int(doc["seed"]),
        genes,
        float(m["fitness"]),
        m,
        tr,
        history,
        None if reals is None else np.asarray(reals, dtype=float),
    )
