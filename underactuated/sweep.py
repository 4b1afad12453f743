"""Sweeps: one scenario over crossed (or zipped) axes of seeds, settings and arms; each cell is an
ordinary run directory, and the cells run as tasks on Dask (``dask.distributed``).

A sweep file (TOML; relative paths resolve against its folder)::

    scenario = "paper-4.1-obstacle"   # the base: a built-in name or a scenario TOML
    mode = "product"                  # "product": every combination; "zip": the axes side by side
    figures = false                   # the PNG figures of each cell's run directory
    retries = 2                       # resubmissions of a cell whose task died with its worker

    [set]                             # settings of every cell, as --set takes them
    generations = 100

    [axes]                            # one value of each axis per cell
    seed = [0, 1, 2, 3, 4]            # the run's seed (as `run --seed`)
    segments = [20, 50, 100]          # any scenario setting: segments, weights, kp, "search.gains", ...
    scenario = ["paper-4.1-free", "paper-4.1-obstacle"]   # the base itself
    arm = ["paper-3r", "my_arm.urdf", { links = [2, 4, 6], passive = [-1] }]

An ``arm`` value is a shipped robot name or a URDF file (its passive joints from the URDF), a
table ``{ robot = NAME_OR_FILE, passive = [...] }``, or a table of ``ArmSpec.uniform`` settings
(``links``, an integer or a list of them, one arm each, in order; ``passive``; ``length``,
``mass``, ``com``, and the other ``ArmSpec`` fields but ``lengths``, ``masses``, ``coms``). Passive
joints are names or 0-based indices, negative ones counting from the tip (``-1``: the last). Any
arm table may hold a ``set`` table of scenario settings for that arm. An arm's passive joints
replace the base scenario's ``passive``; for an arm with another number of joints than the base
scenario's, the per-joint settings the cell does not set are adapted: ``x0`` and ``goal`` repeat
the base's first joint's position and velocity, ``weights`` its first position and velocity
weight, and ``kp``, ``kv`` and ``torque_limit`` fall back to their defaults. Dotted keys
(``search.gains``, ``ga.population``) work in ``[set]`` and ``[axes]``.

- ``load_sweep`` reads and checks a sweep; ``cells`` expands it into ``Cell`` s, each checked
  (every axis value on its own first, so that an error names its axis) before any cell starts.
- ``sweep`` runs the cells on a Dask client (default: an embedded ``LocalCluster`` of one
  single-threaded worker process per core) and returns the ``SweepTable``. A cell's directory is
  ``OUT/cells/<hash>``, named by a hash of its full config; a cell whose ``result.json`` is there
  is not run again, a cell whose worker died resumes from its checkpoint on another worker, and a
  cell that fails on its own is recorded with its error while the others go on.
- ``run_cell`` is the task: the same ``optimize`` and ``Result.save`` as ``underactuated run``, so
  a cell's genes and metrics equal that run's bit for bit.

Workers must see ``OUT`` (one machine, or a shared file system on a cluster) and run the same
version of ``underactuated``.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import io
import itertools
import json
import logging
import math
import os
import socket
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._toml import tomllib
from .exceptions import ScenarioError, UnderactuatedError, UnknownName

log = logging.getLogger("underactuated.sweep")

#: Keys of a sweep file.
SWEEP_KEYS = ("scenario", "mode", "set", "axes", "figures", "retries", "description")
#: How axes combine.
MODES = ("product", "zip")
#: Axes that are not scenario settings.
SPECIAL_AXES = ("seed", "scenario", "arm")
#: Settings of an arm table besides ``ArmSpec``'s own fields.
ARM_TABLE_KEYS = ("links", "passive", "length", "mass", "com", "set")
#: Per-joint settings that an arm of another size adapts or drops (module doc).
_PER_JOINT = ("x0", "goal", "weights", "kp", "kv", "torque_limit", "passive")
#: Most cells a sweep may have (each is a full run).
MAX_CELLS = 100_000
#: The files of a sweep folder.
SWEEP_FILE, TABLE_CSV, TABLE_JSONL, TABLE_MD = "sweep.json", "table.csv", "table.jsonl", "table.md"
LOG_FILE = "sweep.log"
#: Seconds to wait for a scheduler given by address.
CONNECT_TIMEOUT = 10.0


def _install_hint() -> str:
    return ("sweeps run on Dask: install the sweep extra (pip install \".[sweep]\" in the source tree) or "
            "pip install 'dask[distributed]'")


def _require_dask() -> Any:
    try:
        import distributed
    except ImportError as exc:  # the optional extra
        raise UnderactuatedError(f"dask.distributed is not installed ({exc}); {_install_hint()}") from None
    return distributed


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _digest(obj: Any) -> str:
    return hashlib.sha256(_canonical(obj).encode()).hexdigest()


# ------------------------------------------------------------------------------------- spec
@dataclass(frozen=True)
class SweepSpec:
    """A sweep file as a frozen record (module doc). ``axes`` keeps the file's order: the first
    axis varies slowest. ``base_dir`` is the file's folder (None: the working directory)."""

    scenario: str
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    mode: str = "product"
    set: tuple[tuple[str, Any], ...] = ()
    figures: bool = False
    retries: int = 2
    description: str = ""
    name: str = "sweep"
    base_dir: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.scenario, str) or not (self.scenario or "scenario" in dict(self.axes)):
            raise ScenarioError(f"scenario = {self.scenario!r}: a built-in scenario name or a scenario TOML file")
        if self.mode not in MODES:
            raise ScenarioError(f"mode = {self.mode!r}: one of {', '.join(MODES)}")
        if not isinstance(self.figures, bool):
            raise ScenarioError(f"figures = {self.figures!r}: true or false")
        if not isinstance(self.retries, int) or isinstance(self.retries, bool) or not 0 <= self.retries <= 100:
            raise ScenarioError(f"retries = {self.retries!r}: an integer from 0 to 100")
        if not self.axes:
            raise ScenarioError("a sweep needs at least one axis in [axes] (e.g. seed = [0, 1, 2])")
        for key, values in self.axes:
            if not isinstance(values, tuple) or not values:
                raise ScenarioError(f"axis {key!r} is empty: give it a list of one or more values")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: str | None = None, name: str = "sweep") -> SweepSpec:
        """A spec from a parsed sweep file."""
        unknown = sorted(set(data) - set(SWEEP_KEYS))
        if unknown:
            raise ScenarioError(f"unknown sweep keys {unknown}; allowed: {', '.join(SWEEP_KEYS)}")
        axes = data.get("axes", {})
        if not isinstance(axes, Mapping):
            raise ScenarioError(f"axes must be a table of lists ([axes] seed = [0, 1]), got {axes!r}")
        if "scenario" not in data and "scenario" not in axes:
            raise ScenarioError("scenario is missing: the base scenario (a built-in name or a scenario TOML), "
                                "or a scenario axis")
        settings = data.get("set", {})
        if not isinstance(settings, Mapping):
            raise ScenarioError(f"set must be a table of scenario settings ([set] generations = 50), got {settings!r}")
        settings, axes = _flat(settings), _flat(axes)
        items = []
        for key, values in axes.items():
            if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, (list, tuple)):
                raise ScenarioError(f"axis {key!r} must be a list of values, got {values!r}")
            items.append((str(key), tuple(values)))
        return cls(scenario=data.get("scenario", ""), axes=tuple(items), mode=data.get("mode", "product"),
                   set=tuple((str(k), v) for k, v in settings.items()), figures=data.get("figures", False),
                   retries=data.get("retries", 2), description=str(data.get("description", "")), name=name,
                   base_dir=base_dir)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (``from_dict`` reads it back)."""
        return {"scenario": self.scenario, "mode": self.mode, "set": dict(self.set),
                "axes": {k: list(v) for k, v in self.axes}, "figures": self.figures, "retries": self.retries,
                "description": self.description}

    def resolve(self, value: str) -> str:
        """The absolute path of a file ``value`` names (relative to the sweep file's folder, else to
        the working directory), so that workers anywhere find it; else ``value`` (a built-in name)."""
        for folder in ([Path(self.base_dir)] if self.base_dir else []) + [Path.cwd()]:
            p = Path(value) if Path(value).is_absolute() else folder / value
            if p.is_file():
                return str(p.resolve())
        return value


def _flat(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"search": {"gains": x}}`` (TOML's reading of ``search.gains = x``) as ``{"search.gains": x}``."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, Mapping) and not prefix and k in ("search", "ga"):
            out.update(_flat(v, f"{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def load_sweep(source: SweepSpec | str | Path | Mapping[str, Any], base_dir: str | Path | None = None) -> SweepSpec:
    """A sweep from a TOML file, or from a mapping with its keys (``base_dir`` for relative paths)."""
    if isinstance(source, SweepSpec):
        return source
    if isinstance(source, Mapping):
        return SweepSpec.from_dict(source, None if base_dir is None else str(Path(base_dir).resolve()))
    path = Path(source)
    if not path.is_file():
        raise ScenarioError(f"sweep file {str(path)!r} does not exist (a TOML file with scenario = ... and [axes])")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(f"sweep file {str(path)!r} is not readable TOML: {exc}") from exc
    try:
        return SweepSpec.from_dict(data, str(path.resolve().parent), name=path.stem)
    except ScenarioError as exc:
        raise ScenarioError(f"sweep file {str(path)!r}: {exc}") from exc


# ------------------------------------------------------------------------------------ cells
@dataclass(frozen=True)
class Cell:
    """One run of a sweep: its axis values (``values``, as written, arms as labels), the
    scenario config as plain data, the seed, and the URDF text of a generated arm (written into
    the cell's directory by the worker). ``key`` is the hash of all of it."""

    index: int
    values: tuple[tuple[str, Any], ...]
    config: Mapping[str, Any]
    seed: int
    urdf: str | None
    key: str
    figures: bool = False

    @property
    def dirname(self) -> str:
        return self.key[:16]

    def label(self) -> str:
        return ", ".join(f"{k}={_short(v)}" for k, v in self.values)


def _short(value: Any) -> str:
    text = value if isinstance(value, str) else json.dumps(value)
    return text if len(text) <= 40 else text[:37] + "..."


@dataclass(frozen=True)
class _Arm:
    label: str
    robot: str                 # a shipped name or an absolute file path ("" for a generated arm)
    urdf: str | None           # the generated URDF
    n: int
    settings: tuple[tuple[str, Any], ...] = ()


#: ``ArmSpec`` fields an arm table may not set (``links``, ``length``, ``mass``, ``com`` and
#: ``passive`` stand for them).
_SPEC_TAKEN = ("lengths", "masses", "coms", "passive")


def _joints(passive: Any, n: int, where: str) -> list[Any]:
    """Passive joints of an arm table as names or 0-based indices; negative indices count from
    the tip (``-1``: the last joint)."""
    joints = passive if isinstance(passive, list) else [passive]
    out = []
    for p in joints:
        if isinstance(p, int) and not isinstance(p, bool):
            if not -n <= p < n:
                raise ScenarioError(f"{where}passive index {p} is out of range for {n} joints ({-n} to {n - 1})")
            p = p + n if p < 0 else p
        elif not isinstance(p, str):
            raise ScenarioError(f"{where}passive = {passive!r}: joint names or indices (negative from the tip)")
        out.append(p)
    return out


def _arms(spec: SweepSpec, value: Any) -> list[_Arm]:
    """The arms one ``arm`` axis value stands for (a table with a list of ``links``: several)."""
    from .model import Arm
    from .spec import DEFAULT_GRAVITY, ArmSpec
    from .urdf import generate_urdf

    if isinstance(value, str):
        value = {"robot": value}
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{value!r}: an arm is a robot name, a URDF file or a table such as "
                            "{ links = 4, passive = [-1] } or { robot = \"paper-3r\", passive = [\"joint2\"] }")
    table = dict(value)
    settings = table.pop("set", {})
    if not isinstance(settings, Mapping):
        raise ScenarioError(f"set = {settings!r}: a table of scenario settings for this arm")
    settings = tuple(_flat(settings).items())
    if "robot" in table:  # a named robot or a URDF file, with its passive joints or the URDF's
        name = table.pop("robot")
        passive = table.pop("passive", None)
        if table:
            raise ScenarioError(f"unknown keys {sorted(table)} beside robot; allowed: robot, passive, set")
        if not isinstance(name, str):
            raise ScenarioError(f"robot = {name!r}: a shipped robot name or a URDF file")
        source = spec.resolve(name)
        arm = Arm.from_urdf(source)
        if passive is not None:
            passive = _joints(passive, arm.n, "")
            arm = Arm.from_urdf(source, passive=passive)
        label = name if passive is None else f"{name}, passive {', '.join(arm.joint_names[i] for i in arm.passive)}"
        return [_Arm(label, source, None, arm.n, (("passive", passive),) + settings)]
    fields = ({f.name for f in dataclasses.fields(ArmSpec)} - set(_SPEC_TAKEN)) | set(ARM_TABLE_KEYS)
    unknown = sorted(set(table) - fields)
    if unknown:
        raise ScenarioError(f"unknown arm keys {unknown}; allowed: robot, {', '.join(sorted(fields))}")
    if "links" not in table or "passive" not in table:
        raise ScenarioError("an arm table needs links (an integer or a list) and passive (0-based indices, "
                            "negative from the tip)")
    links = table.pop("links")
    counts = links if isinstance(links, list) else [links]
    if not counts:
        raise ScenarioError("links = []: an integer >= 2 or a non-empty list of them")
    passive = table.pop("passive")
    extra = "".join(f", {k}={_short(v)}" for k, v in table.items())
    out = []
    for n in counts:
        if not isinstance(n, int) or isinstance(n, bool) or n < 2:
            raise ScenarioError(f"links = {n!r}: an integer >= 2")
        arm_spec = ArmSpec.uniform(n, passive=_joints(passive, n, f"links = {n}: "), **table)
        label = f"{n} links, passive {', '.join(f'joint{i + 1}' for i in arm_spec.passive)}{extra}"
        # a URDF holds no gravity: the spec's goes with the cell as its scenario key (unless it is
        # Pinocchio's default, which the cell gets anyway: cell keys stay as before)
        declared = () if arm_spec.gravity == DEFAULT_GRAVITY else (("gravity", arm_spec.gravity),)
        out.append(_Arm(label, "", generate_urdf(arm_spec), n, (("passive", None), *declared) + settings))
    return out


def _adapt(base: Any, n: int, given: Iterable[str]) -> dict[str, Any]:
    """Per-joint settings of ``base`` (a ScenarioConfig) for an arm of n joints that the cell does
    not set (module doc)."""
    out: dict[str, Any] = {}
    given = set(given)
    nb = len(base.x0) // 2
    if n == nb:
        return out
    for key in ("x0", "goal"):
        if key not in given:
            v = getattr(base, key)
            out[key] = [v[0]] * n + [v[nb]] * n
    if "weights" not in given:
        out["weights"] = [base.weights[0]] * n + [base.weights[nb]] * n
    for key in ("kp", "kv", "torque_limit"):
        if key not in given and getattr(base, key) is not None:
            out[key] = None
    return out


def _named(what: str, fn: Callable[..., Any]) -> Any:
    """``fn()``, its error prefixed with ``what`` (the axis, value or cell it is about)."""
    try:
        return fn()
    except UnderactuatedError as exc:
        raise ScenarioError(f"{what}: {exc}") from exc


def _expand(spec: SweepSpec) -> list[tuple[str, list[Any]]]:
    """The axes with each arm value replaced by the arms it stands for (``_Arm``)."""
    axes = []
    for key, values in spec.axes:
        if key == "arm":
            arms: list[Any] = []
            for v in values:
                arms += _named(f"axis 'arm', value {_short(v)}", lambda v=v: _arms(spec, v))
            labels = [a.label for a in arms]
            if len(set(labels)) != len(labels):
                dup = sorted({x for x in labels if labels.count(x) > 1})
                raise ScenarioError(f"axis 'arm' has the same arm twice: {dup}")
            axes.append((key, arms))
        else:
            axes.append((key, list(values)))
    return axes


def axis_sizes(spec: SweepSpec, todo: Sequence[Cell]) -> list[tuple[str, int]]:
    """Each axis with its number of values among the cells (an arm table with a list of links
    counts each arm)."""
    return [(k, len({_canonical(dict(c.values)[k]) for c in todo})) for k, _ in spec.axes]


def _combinations(spec: SweepSpec, axes: list[tuple[str, list[Any]]]) -> list[tuple[int, ...]]:
    """Index tuples into ``axes``: every combination (the first axis slowest) or, zipped, the i-th of each."""
    sizes = [len(v) for _, v in axes]
    if spec.mode == "zip":
        if len(set(sizes)) > 1:
            raise ScenarioError(f"mode = \"zip\" needs axes of equal length, got "
                                f"{ {k: len(v) for k, v in axes} } (an arm table with a list of links counts each)")
        return [(i,) * len(axes) for i in range(sizes[0])]
    total = math.prod(sizes)
    if total > MAX_CELLS:
        raise ScenarioError(f"the sweep has {total} cells; at most {MAX_CELLS} (sweep.MAX_CELLS)")
    return list(itertools.product(*(range(n) for n in sizes)))


def cells(spec: SweepSpec) -> list[Cell]:
    """The cells of ``spec``, each built and checked as a scenario (arms built, settings validated,
    the run's work limits checked) before any runs. ``[set]`` is checked first, then each axis value
    on its own (an error names its axis and value), then each cell (an error names the cell)."""
    from .scenario import Scenario, load_scenario
    from .search import check_seed, check_work

    settings = dict(spec.set)
    names = dict(spec.axes).get("scenario", (spec.scenario,))
    bases = {}
    for name in names:
        if not isinstance(name, str):
            raise ScenarioError(f"axis 'scenario', value {name!r}: a built-in name or a scenario TOML")
        where = "scenario" if "scenario" not in dict(spec.axes) else f"axis 'scenario', value {name!r}"
        plain = _named(where, lambda name=name: load_scenario(spec.resolve(name)))
        bases[name] = _named("[set]", lambda plain=plain: plain.replace(**settings))
    first = next(iter(bases.values()))
    shapes_vary = "arm" in dict(spec.axes) or len({len(b.config.x0) for b in bases.values()}) > 1
    for key, given in spec.axes:  # every key is known before any value is built
        if key in SPECIAL_AXES:
            continue
        try:
            first.config.replace(**{key: given[0]})
        except UnknownName as exc:
            raise UnknownName("sweep axis", key, [*SPECIAL_AXES, *exc.valid]) from None
        except UnderactuatedError:
            pass  # a bad value: reported below with its axis
        for v in given:  # each value alone; a per-joint one only as a setting when arms differ in size
            where = f"axis {key!r}, value {_short(v)}"
            if shapes_vary and key in _PER_JOINT:
                _named(where, lambda v=v, key=key: first.config.replace(**{key: v}))
            else:
                _named(where, lambda v=v, key=key: first.replace(**{key: v}))
    for v in dict(spec.axes).get("seed", ()):
        _named(f"axis 'seed', value {_short(v)}", lambda v=v: check_seed(v))
    axes = _expand(spec)
    from . import __version__

    out: list[Cell] = []
    previous: dict[Any, Scenario] = {}
    for index, combo in enumerate(_combinations(spec, axes)):
        values: list[tuple[str, Any]] = []
        seed, base_name, arm = None, spec.scenario, None
        over: dict[str, Any] = {}
        for (key, options), i in zip(axes, combo):
            v = options[i]
            if key == "arm":
                arm = v
                values.append((key, v.label))
                continue
            values.append((key, v))
            if key == "seed":
                seed = v
            elif key == "scenario":
                base_name = v
            else:
                over[key] = v
        base = bases[base_name]
        label = ", ".join(f"{k}={_short(v)}" for k, v in values)
        if arm is not None:
            arm_over = dict(arm.settings)
            over = {**_adapt(base.config, arm.n, set(over) | set(arm_over)), **arm_over, **over}
            over["robot"] = arm.robot if arm.urdf is None else "arm.urdf"
        reuse = (base_name, None if arm is None else arm.label)
        scenario = _named(f"cell {index} ({label})", lambda base=base, over=over, arm=arm, reuse=reuse: _build(
            base, over, arm, previous.get(reuse)))
        previous[reuse] = scenario
        _named(f"cell {index} ({label})", lambda sc=scenario: check_work(sc))
        config = scenario.config.to_dict()
        if arm is not None and arm.urdf is not None:
            config["robot"] = "arm.urdf"
        seed = base.seed if seed is None else int(seed)
        # the identity: what the run depends on; a file robot by its content, not its path
        same = dict(config, robot=config["robot"] if not Path(str(config["robot"])).is_absolute() else "<file>")
        identity = {"config": same, "seed": seed, "robot": hashlib.sha256(scenario.arm.urdf.encode()).hexdigest(),
                    "version": __version__}
        out.append(Cell(index, tuple(values), config, seed, None if arm is None else arm.urdf, _digest(identity),
                        spec.figures))
    unique = len({c.key for c in out})
    if unique != len(out):
        raise ScenarioError(f"the sweep has {len(out) - unique} duplicate cells (same config and seed): "
                            "remove repeated axis values")
    return out


def _build(base: Any, over: dict[str, Any], arm: _Arm | None, previous: Any) -> Any:
    """The scenario of one cell (a generated arm from its text; the worker writes the file),
    reusing the runtime of ``previous`` (a scenario of the same base and arm) where it can."""
    from .model import Arm
    from .scenario import Runtime, Scenario

    config = base.config.replace(**over)
    if arm is not None and arm.urdf is not None:
        made = previous.arm if previous is not None else Arm.from_urdf(arm.urdf, gravity=config.gravity)
        return Scenario(config, Runtime.build(config, previous, arm=made))
    return Scenario.from_config(config, previous=previous)


# ------------------------------------------------------------------------------------- rows
#: Columns of every row before the axes and the metrics.
ROW_HEAD = ("cell", "index", "status", "error", "worker", "cell_time_s", "started", "finished", "reused", "resumed",
            "run_dir", "seed", "n_joints")


def _row(cell: Cell, run_dir: Path, doc: Mapping[str, Any] | None, **info: Any) -> dict[str, Any]:
    row: dict[str, Any] = {"cell": cell.dirname, "index": cell.index, "status": "failed", "error": None,
                           "worker": None, "cell_time_s": None, "started": None, "finished": None,
                           "reused": False, "resumed": False, "run_dir": str(run_dir),
                           "seed": cell.seed, "n_joints": None}
    row.update({f"axis.{k}": v for k, v in cell.values})
    row.update(info)
    if doc is not None:
        metrics = doc.get("metrics", {})
        row["n_joints"] = len(metrics.get("final_q") or []) or None
        row["genes"] = doc.get("genes")
        row["real_genes"] = doc.get("real_genes")
        row.update(metrics)
    return row


def _complete(run_dir: Path, cell: Cell) -> dict[str, Any] | None:
    """The ``result.json`` of this cell if the directory holds its complete result, else None."""
    try:
        mark = json.loads((run_dir / "cell.json").read_text(encoding="utf-8"))
        doc = json.loads((run_dir / "result.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not (isinstance(mark, dict) and mark.get("key") == cell.key and isinstance(doc, dict)):
        return None
    if doc.get("seed") != cell.seed or not isinstance(doc.get("metrics"), dict):
        return None
    if not (run_dir / "trajectory.npz").is_file():
        return None
    if (doc["metrics"].get("cross_check") or {}).get("agree") is False:  # kept by a failed run: rerun it
        return None
    return doc


_CELL_LOCK = threading.Lock()  # one cell at a time per process: the compiled kernel's threads are its own


def _worker_name() -> tuple[str, int]:
    """The Dask worker's address and thread count (the process when not on a worker)."""
    try:
        from distributed import get_worker

        w = get_worker()
        return str(w.address), int(w.state.nthreads)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}", 0


def run_cell(cell: Cell, out: str, version: str | None = None) -> dict[str, Any]:
    """Run one cell into ``out/cells/<cell.dirname>`` (the Dask task; ``sweep`` module doc) and
    return its row. A complete result already there is returned as it is (``reused``); a
    checkpoint is resumed; an error of the cell itself is returned in the row (``status``
    ``"failed"``), not raised."""
    from . import __version__
    from .checkpoint import FILE as CHECKPOINT
    from .exceptions import EngineMismatch
    from .rundir import atomic_write
    from .scenario import Scenario, ScenarioConfig
    from .search import optimize

    start = time.perf_counter()
    worker, nthreads = _worker_name()
    root = Path(out)
    run_dir = root / "cells" / cell.dirname
    if version is not None and version != __version__:
        return _row(cell, run_dir, None, worker=worker, error=(
            f"this worker has underactuated {__version__}, the sweep {version}: install the same version on every "
            "worker"))
    if not (root / SWEEP_FILE).is_file():
        return _row(cell, run_dir, None, worker=worker, error=(
            f"the sweep folder {str(root)!r} is not visible on worker {worker}: workers need the folder on a "
            "shared file system"))
    done = _complete(run_dir, cell)
    if done is not None:
        return _row(cell, run_dir, done, status="ok", reused=True, worker=worker,
                    cell_time_s=time.perf_counter() - start)
    with _CELL_LOCK:
        if nthreads:  # on a worker: its threads for the kernel, one cell at a time (else the caller's)
            import numba

            numba.set_num_threads(max(1, min(nthreads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
        began = time.time()
        try:
            with _take(run_dir, worker):
                mark = {"key": cell.key, "index": cell.index, "values": dict(cell.values), "seed": cell.seed}
                atomic_write(run_dir / "cell.json", (json.dumps({**mark, "running_on": worker}, indent=2)
                                                     + "\n").encode())
                base_dir = None
                if cell.urdf is not None:
                    atomic_write(run_dir / "arm.urdf", cell.urdf.encode())
                    base_dir = str(run_dir.resolve())
                scenario = Scenario.from_config(ScenarioConfig.from_dict(dict(cell.config), base_dir=base_dir))
                resume = (run_dir / CHECKPOINT).is_file()
                try:
                    result = optimize(scenario, seed=cell.seed, checkpoint_dir=run_dir, resume=resume,
                                      progress=False)
                except EngineMismatch as exc:  # kept for inspection, as `run` keeps it (and run again later)
                    if exc.result is not None:
                        exc.result.save(run_dir, force=True, figures=False)
                    raise
                result.save(run_dir, force=True, figures=cell.figures)
                doc = json.loads((run_dir / "result.json").read_text(encoding="utf-8"))
                took = time.perf_counter() - start
                info = {"worker": worker, "cell_time_s": took, "started": began, "finished": time.time(),
                        "resumed": resume}
                atomic_write(run_dir / "cell.json", (json.dumps({**mark, **info}, indent=2) + "\n").encode())
            return _row(cell, run_dir, doc, status="ok", **info)
        except CellBusy:
            raise  # not the cell's failure: the sweep submits it again
        except Exception as exc:  # noqa: BLE001 - a cell's own failure is its row, the sweep goes on
            return _row(cell, run_dir, None, worker=worker, error=f"{type(exc).__name__}: {exc}",
                        cell_time_s=time.perf_counter() - start, started=began, finished=time.time())


class CellBusy(UnderactuatedError):
    """A cell's directory is locked by a run that may still be going on (another worker the
    scheduler still knows); the sweep submits the cell again later."""


#: Seconds a task waits for a busy cell's lock before it gives the cell back to the sweep.
BUSY_WAIT = 10.0


@contextlib.contextmanager
def _take(run_dir: Path, worker: str) -> Iterator[Any]:
    """The cell's ``RunLock``, taken. A lock of a dead process on this host is stale (``RunLock``);
    one from another host is stale when the worker that wrote it (``cell.json``'s ``running_on``)
    is no longer one of the scheduler's workers. Otherwise wait ``BUSY_WAIT`` s, then ``CellBusy``."""
    from .rundir import LOCK_FILE, RunLock

    run_dir.mkdir(parents=True, exist_ok=True)
    end = time.monotonic() + BUSY_WAIT
    while True:
        lock = RunLock(run_dir)
        try:
            lock.acquire()
            break
        except UnderactuatedError as exc:
            if "in use" not in str(exc):
                raise
            try:
                holder = json.loads((run_dir / "cell.json").read_text(encoding="utf-8")).get("running_on")
            except (OSError, ValueError, AttributeError):
                holder = None
            live = _live_workers()
            if holder and holder != worker and live is not None and holder not in live:
                os.unlink(run_dir / LOCK_FILE)  # its worker is gone from the cluster: nobody runs it
                continue
            if time.monotonic() > end:
                raise CellBusy(f"cell {run_dir.name}: {exc}") from None
            time.sleep(0.5)
    try:
        yield lock
    finally:
        lock.release()


def _live_workers() -> set[str] | None:
    """Addresses of the scheduler's workers (None when not on a Dask worker)."""
    try:
        from distributed import get_client, get_worker

        get_worker()
    except (ImportError, ValueError):
        return None
    return set(get_client().nthreads())  # every worker's address


# ------------------------------------------------------------------------------------ table
@dataclass(frozen=True)
class SweepTable:
    """The rows of a sweep, one per cell in cell order (``ROW_HEAD``, ``axis.<name>`` for each
    axis, then every metric of the cell's ``result.json``, ``genes`` and ``real_genes``)."""

    rows: tuple[dict[str, Any], ...]
    axes: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def columns(self) -> list[str]:
        cols = list(ROW_HEAD) + [f"axis.{a}" for a in self.axes]
        for r in self.rows:
            cols += [k for k in r if k not in cols]
        return cols

    def column(self, name: str) -> list[Any]:
        """One column (None where a row has no value)."""
        return [r.get(name) for r in self.rows]

    def ok(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] == "ok"]

    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] != "ok"]

    def to_csv(self) -> str:
        """CSV text; lists and tables are JSON in their cell."""
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.columns, lineterminator="\n")
        w.writeheader()
        for r in self.rows:
            w.writerow({k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in r.items()})
        return buf.getvalue()

    def to_jsonl(self) -> str:
        return "".join(json.dumps(r, allow_nan=False) + "\n" for r in self.rows)

    def to_markdown(self) -> str:
        """The table of ``docs/results.md``: the axes, then final error, min clearance, max path
        deviation, feasible, E, switches and the cell's wall time."""
        f = lambda x: "–" if x is None else f"{x:.4f}"  # noqa: E731
        head = [*self.axes, "final error (rad)", "min clearance (m)", "max deviation (m)", "feasible", "E",
                "switches", "wall (s)"]
        lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
        for r in self.rows:
            cells = [str(r.get(f"axis.{a}")) for a in self.axes]
            if r["status"] != "ok":
                cells += [f"failed: {r['error']}"] + [""] * 6
            else:
                cells += [f"{r['final_error']:.4f}", f(r.get("min_clearance")), f(r.get("max_path_deviation")),
                          str(r["feasible"]), f"{r['E']:.4g}", str(r["switches"]), f"{r['wall_time_s']:.1f}"]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def to_pandas(self) -> Any:
        """A pandas DataFrame (pandas must be installed)."""
        import pandas as pd

        return pd.DataFrame(list(self.rows), columns=self.columns)


def read_table(out: str | Path) -> SweepTable:
    """The table a finished sweep wrote into ``out``."""
    out = Path(out)
    try:
        doc = json.loads((out / SWEEP_FILE).read_text(encoding="utf-8"))
        rows = [json.loads(line) for line in (out / TABLE_JSONL).read_text(encoding="utf-8").splitlines() if line]
    except (OSError, ValueError) as exc:
        raise UnderactuatedError(f"{str(out)!r} holds no finished sweep ({exc})") from exc
    return SweepTable(tuple(rows), tuple(doc["spec"]["axes"]))


# ------------------------------------------------------------------------------------ figures
#: Metrics of the summary figure, with their axis labels.
SUMMARY_METRICS = (("final_error", "final error (rad)"), ("E", "E"), ("min_clearance", "min clearance (m)"),
                   ("max_path_deviation", "max path deviation (m)"), ("wall_time_s", "wall time (s)"))


def summary_figure(table: SweepTable) -> bytes | None:
    """A PNG: each metric against the first numeric axis (or the number of joints for an arm axis),
    one line per combination of the other axes but the seed, median with the min–max spread
    over seeds. None when no axis but the seed varies."""
    from matplotlib.figure import Figure

    rows = table.ok()
    others = [a for a in table.axes if a != "seed"]
    if not rows or not others:
        return None
    x_axis = next((a for a in others if all(isinstance(r.get(f"axis.{a}"), (int, float))
                                            and not isinstance(r.get(f"axis.{a}"), bool) for r in rows)), None)
    if x_axis is None and "arm" in others:
        x_key, x_label, x_axis = "n_joints", "joints", "arm"
    elif x_axis is None:
        x_axis = others[0]
        x_key, x_label = f"axis.{x_axis}", x_axis
    else:
        x_key, x_label = f"axis.{x_axis}", x_axis
    group_axes = [a for a in others if a != x_axis]
    metrics = [(k, lab) for k, lab in SUMMARY_METRICS if any(isinstance(r.get(k), (int, float)) for r in rows)]
    fig = Figure(figsize=(4.2 * len(metrics), 3.4))
    axes = fig.subplots(1, len(metrics), squeeze=False)
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(str(r.get(f"axis.{a}")) for a in group_axes), []).append(r)
    xs_all = sorted({str(r.get(x_key)) for r in rows}, key=lambda s: (not _isnum(s), float(s) if _isnum(s) else 0, s))
    for ax, (key, label) in zip(axes[0], metrics):
        for g, members in groups.items():
            by_x: dict[str, list[float]] = {}
            for r in members:
                if isinstance(r.get(key), (int, float)):
                    by_x.setdefault(str(r.get(x_key)), []).append(float(r[key]))
            xs = [x for x in xs_all if x in by_x]
            pos = [float(x) if _isnum(x) else xs_all.index(x) for x in xs]
            med = [sorted(by_x[x])[len(by_x[x]) // 2] for x in xs]
            lo = [m - min(by_x[x]) for m, x in zip(med, xs)]
            hi = [max(by_x[x]) - m for m, x in zip(med, xs)]
            name = ", ".join(f"{a}={v}" for a, v in zip(group_axes, g)) or None
            ax.errorbar(pos, med, yerr=[lo, hi], marker="o", capsize=3, label=name)
        if not all(_isnum(x) for x in xs_all):
            ax.set_xticks(range(len(xs_all)), xs_all, rotation=20, fontsize=7)
        ax.set_xlabel(x_label)
        ax.set_ylabel(label)
        if key in ("final_error", "E") and all(isinstance(r.get(key), (int, float)) and r[key] > 0 for r in rows):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    if any(g for g in groups):
        axes[0][0].legend(fontsize=7)
    seeds = sorted({r["seed"] for r in rows})
    fig.suptitle(f"median and min–max over seeds {seeds}" if len(seeds) > 1 else f"seed {seeds[0]}", fontsize=9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def _isnum(s: str) -> bool:
    try:
        return math.isfinite(float(s))
    except ValueError:
        return False


# ------------------------------------------------------------------------------------- sweep
def claim(out: Path, spec: SweepSpec, cells_: Sequence[Cell]) -> None:
    """Make ``out`` the folder of this sweep (its ``sweep.json``: the spec and every cell's key),
    or check that it is; refuse a folder of another sweep, or one holding anything else."""
    from .rundir import atomic_write, refuse_symlink

    refuse_symlink(out)
    if out.exists() and not out.is_dir():
        raise UnderactuatedError(f"sweep folder {str(out)!r} exists and is not a directory")
    mark = out / SWEEP_FILE
    same = {k: v for k, v in spec.to_dict().items() if k not in ("retries", "description")}
    identity = _digest({"spec": same, "cells": [c.key for c in cells_]})
    if mark.is_file():
        try:
            held = json.loads(mark.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise UnderactuatedError(f"{mark} is not readable ({exc}); give another --out") from exc
        from . import __version__

        if held.get("identity") != identity and held.get("version") not in (None, __version__):
            raise UnderactuatedError(
                f"{str(out)!r} holds the sweep {held.get('name')!r} made by underactuated {held['version']} (this is "
                f"{__version__}): its cells would all run again; give another --out")
        if held.get("identity") != identity:
            raise UnderactuatedError(
                f"{str(out)!r} holds another sweep ({held.get('name')!r}, {len(held.get('cells', []))} cells, "
                "other settings); give another --out, or remove that folder to start it afresh")
        return
    if out.is_dir() and any(out.iterdir()):
        raise UnderactuatedError(f"sweep folder {str(out)!r} exists, is not empty and holds no sweep; give "
                                 "another --out")
    out.mkdir(parents=True, exist_ok=True)
    from . import __version__

    written = {**spec.to_dict(), "axes": [k for k, _ in spec.axes], "values": {k: list(v) for k, v in spec.axes}}
    doc = {"name": spec.name, "identity": identity, "version": __version__, "spec": written,
           "cells": [{"cell": c.dirname, "key": c.key, "values": dict(c.values), "seed": c.seed} for c in cells_]}
    atomic_write(mark, (json.dumps(doc, indent=2) + "\n").encode())


def _local_client(workers: int | None) -> tuple[Any, Any]:
    """An embedded LocalCluster: ``workers`` processes (default: one per core) of one thread each,
    with one BLAS/OpenMP thread; and its client."""
    distributed = _require_dask()
    import dask

    n = workers or max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
    env = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                           dashboard_address=":0", silence_logs=logging.ERROR)
    client = distributed.Client(cluster)
    client.run(prepare_worker)  # the imports, on every worker at once, before the first cell
    return cluster, client


def prepare_worker() -> None:
    """Import what a cell needs (Pinocchio, pymoo, the kernel) on a worker ahead of its first cell."""
    from . import kernel, search  # noqa: F401


def connect(address: str, timeout: float = CONNECT_TIMEOUT) -> Any:
    """A client of the scheduler at ``address``, or a clear error within ``timeout`` seconds."""
    distributed = _require_dask()
    try:
        return distributed.Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise UnderactuatedError(f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s "
                                 f"({type(exc).__name__}: {exc}); is `dask scheduler` running there?") from None


class _Reporter:
    """Progress lines (done/failed/remaining, ETA) on stderr and in the sweep log."""

    def __init__(self, out: Path, total: int, skipped: int, echo: bool):
        self.total, self.done, self.failed, self.skipped = total, 0, 0, skipped
        self.start, self.echo = time.perf_counter(), echo
        self.handler = logging.FileHandler(out / LOG_FILE, encoding="utf-8")
        self.handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
        log.addHandler(self.handler)
        log.setLevel(logging.INFO)

    def say(self, text: str) -> None:
        log.info(text)
        if self.echo:
            import sys

            print(text, file=sys.stderr, flush=True)

    def cell(self, row: dict[str, Any], label: str) -> None:
        self.done += row["status"] == "ok"
        self.failed += row["status"] != "ok"
        finished = self.done + self.failed
        remaining = self.total - self.skipped - finished
        elapsed = time.perf_counter() - self.start
        eta = elapsed / finished * remaining if finished else math.nan
        what = "ok" if row["status"] == "ok" else f"FAILED: {row['error']}"
        what += " (resumed from its checkpoint)" if row.get("resumed") else ""
        t = row.get("cell_time_s")
        self.say(f"[{finished + self.skipped}/{self.total}] done {self.done + self.skipped}, failed {self.failed}, "
                 f"remaining {remaining}, ETA {_clock(eta)}  cell {row['cell']} ({label}) {what}"
                 + (f" in {t:.1f} s" if t is not None else "") + (f" on {row['worker']}" if row.get("worker") else ""))

    def close(self) -> None:
        log.removeHandler(self.handler)
        self.handler.close()


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s"


def _write_outputs(out: Path, table: SweepTable) -> None:
    from .rundir import atomic_write

    atomic_write(out / TABLE_CSV, table.to_csv().encode())
    atomic_write(out / TABLE_JSONL, table.to_jsonl().encode())
    atomic_write(out / TABLE_MD, table.to_markdown().encode())
    png = summary_figure(table)
    if png is not None:
        (out / "figures").mkdir(exist_ok=True)
        atomic_write(out / "figures" / "summary.png", png)


def default_out(spec: SweepSpec) -> Path:
    from .rundir import safe_run_name

    return Path("sweeps") / safe_run_name(spec.name)


def _retryable() -> tuple[type[BaseException], ...]:
    """Errors of a task that died outside its cell: its worker was lost, or the cell was busy."""
    kinds: list[type[BaseException]] = [CellBusy]
    for module, name in (("distributed", "KilledWorker"), ("distributed.scheduler", "KilledWorker"),
                         ("distributed.comm.core", "CommClosedError"), ("distributed.client", "FutureCancelledError"),
                         ("concurrent.futures", "CancelledError")):
        with contextlib.suppress(ImportError, AttributeError):
            kinds.append(getattr(__import__(module, fromlist=[name]), name))
    return tuple(kinds)


def sweep(
    spec: SweepSpec | str | Path | Mapping[str, Any],
    client: Any = None,
    *,
    out: str | Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    on_row: Callable[[dict[str, Any]], Any] | None = None,
    todo: Sequence[Cell] | None = None,
    connect_timeout: float = CONNECT_TIMEOUT,
) -> SweepTable:
    """Run every cell of ``spec`` (``load_sweep``) and return the table (also written to ``out``:
    ``table.csv``, ``table.jsonl``, ``table.md``, ``figures/summary.png``, ``sweep.log``).

    Args:
        spec: a ``SweepSpec``, a sweep file or a mapping of its keys.
        client: a ``distributed.Client`` to run on (left open); default: a client of the scheduler
            at ``scheduler`` (an address such as ``tcp://10.0.0.1:8786``) if given, else of an
            embedded ``LocalCluster`` of ``workers`` single-threaded processes (default: one per
            core); either is closed at the end.
        out: the sweep folder (default ``sweeps/<name>``); cells already complete in it are not
            run again.
        progress: print a line per finished cell on stderr (default: yes); the log gets them anyway.
        on_row: called with each row as its cell finishes.
        todo: ``cells(spec)`` if the caller has it already.
        connect_timeout: seconds to wait for the scheduler at ``scheduler`` before a clear error.
    """
    spec = load_sweep(spec)
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool) or workers < 1):
        raise UnderactuatedError(f"workers = {workers!r}: an integer >= 1 (worker processes of the local cluster)")
    if workers is not None and (client is not None or scheduler is not None):
        raise UnderactuatedError("workers sizes the local cluster: leave it out with a client or a scheduler")
    todo = list(todo) if todo is not None else cells(spec)  # every check before the folder is touched
    distributed = _require_dask()
    out = Path(out) if out is not None else default_out(spec)
    if not (isinstance(connect_timeout, (int, float)) and not isinstance(connect_timeout, bool)
            and math.isfinite(connect_timeout) and connect_timeout > 0):
        raise UnderactuatedError(f"connect_timeout = {connect_timeout!r}: seconds > 0")
    # unreachable: before the folder is claimed
    own = connect(scheduler, connect_timeout) if client is None and scheduler is not None else None
    cluster = None
    from . import __version__

    try:
        claim(out, spec, todo)
        out = out.resolve()
        rows: dict[int, dict[str, Any]] = {}
        for cell in todo:
            doc = _complete(out / "cells" / cell.dirname, cell)
            if doc is not None:
                rows[cell.index] = _row(cell, out / "cells" / cell.dirname, doc, status="ok", reused=True,
                                        **_cell_info(out / "cells" / cell.dirname))
        reporter = _Reporter(out, len(todo), len(rows), progress is not False)
    except BaseException:
        if own is not None:
            own.close()
        raise
    reporter.say(f"sweep {spec.name}: {len(todo)} cells, {len(rows)} complete already, {len(todo) - len(rows)} to run "
                 f"-> {out}")
    try:
        pending = [c for c in todo if c.index not in rows]
        if pending:
            started = time.perf_counter()
            if own is not None:
                client = own
            elif client is None:
                cluster, client = _local_client(workers)
                own = client
            n = len(client.nthreads())
            reporter.say(f"dask: {client.scheduler.address}, {n} workers"
                         + (f", started in {time.perf_counter() - started:.1f} s" if cluster is not None else "")
                         + ("; waiting for workers to join" if n == 0 else ""))

            def submit(c: Cell) -> Any:
                return client.submit(run_cell, c, str(out), __version__, pure=False,
                                     key=f"underactuated-cell-{c.dirname}-{os.urandom(3).hex()}")

            retryable = _retryable()
            futures = {submit(c): c for c in pending}
            tries = {c.index: 0 for c in pending}
            queue = distributed.as_completed(list(futures))
            for fut in queue:
                c = futures.pop(fut)
                try:
                    row = fut.result()
                except retryable as exc:  # the task died outside the cell (its worker, a busy lock)
                    if tries[c.index] < spec.retries:
                        tries[c.index] += 1
                        reporter.say(f"cell {c.dirname} ({c.label()}): {type(exc).__name__}: {exc}; resubmitted "
                                     f"({tries[c.index]} of {spec.retries})")
                        again = submit(c)
                        futures[again] = c
                        queue.add(again)
                        continue
                    row = _row(c, out / "cells" / c.dirname, None, error=f"{type(exc).__name__}: {exc}")
                except Exception as exc:  # noqa: BLE001 - e.g. a worker that cannot load the task: recorded
                    row = _row(c, out / "cells" / c.dirname, None, error=f"{type(exc).__name__}: {exc}")
                rows[c.index] = row
                reporter.cell(row, c.label())
                if on_row is not None:
                    on_row(row)
        table = SweepTable(tuple(rows[c.index] for c in todo), tuple(k for k, _ in spec.axes))
        _write_outputs(out, table)
        reporter.say(f"sweep {spec.name}: {len(table.ok())} ok, {len(table.failed())} failed; wrote {out / TABLE_CSV}")
        return table
    except KeyboardInterrupt:
        reporter.say(f"sweep {spec.name}: interrupted with {len(todo) - len(rows)} cells not finished; "
                     "finished cells are kept, the same command continues")
        raise
    finally:
        if own is not None:
            own.close()
        if cluster is not None:
            cluster.close()
        reporter.close()


def _cell_info(run_dir: Path) -> dict[str, Any]:
    """Worker and time of a finished cell, from its ``cell.json``."""
    try:
        mark = json.loads((run_dir / "cell.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return {k: mark[k] for k in ("worker", "cell_time_s", "started", "finished", "resumed") if k in mark}
