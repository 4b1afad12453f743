"""A sweep's cells: ``cells`` expands a ``SweepSpec`` into ``Cell`` s (arm tables built into
arms, axes crossed or zipped), each built and checked as a scenario before any runs."""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import itertools
import json
import math
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import __version__
from ..exceptions import ScenarioError, UnderactuatedError, UnknownName, did_you_mean
from ..robot.model import Arm
from ..robot.spec import DEFAULT_GRAVITY, ArmSpec
from ..robot.urdf import generate_urdf
from ..scenario import Runtime, Scenario, load_scenario
from ..scenario.cost_terms import split_reference
from ..search import check_seed, check_work
from .spec import ARM_TABLE_KEYS, SPECIAL_AXES, SweepSpec, canonical, check_cells, digest, flat

#: Per-joint settings that an arm of another size adapts or drops (package doc).
_PER_JOINT = ("x0", "goal", "weights", "kp", "kv", "torque_limit", "passive")


# ------------------------------------------------------------------------------------ cells
@dataclass(frozen=True)
class Cell:
    """One run of a sweep: its axis values (``values``, as written, arms as labels), the
    scenario config as plain data, the seed, and the URDF text of a generated arm (written into
    the cell's directory by the worker). ``key`` is the hash of all of it; ``arm_sha256`` the
    SHA-256 of the arm's URDF as planned (a worker refuses a robot file edited since)."""

    index: int
    values: tuple[tuple[str, Any], ...]
    config: Mapping[str, Any]
    seed: int
    urdf: str | None
    key: str
    figures: bool = False
    arm_sha256: str | None = None  # the planned arm's URDF (the worker's must be the same)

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
    robot: str  # a shipped name or an absolute file path ("" for a generated arm)
    urdf: str | None  # the generated URDF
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
    if isinstance(value, str):
        value = {"robot": value}
    if not isinstance(value, Mapping):
        raise ScenarioError(
            f"{value!r}: an arm is a robot name, a URDF file or a table such as "
            '{ links = 4, passive = [-1] } or { robot = "paper-3r", passive = ["joint2"] }'
        )
    table = dict(value)
    settings = table.pop("set", {})
    if not isinstance(settings, Mapping):
        raise ScenarioError(f"set = {settings!r}: a table of scenario settings for this arm")
    settings = tuple(flat(settings).items())
    if "robot" in table:  # a named robot or a URDF file, with its passive joints or the URDF's
        name = table.pop("robot")
        passive = table.pop("passive", None)
        if table:
            raise ScenarioError(
                f"unknown keys {sorted(table)} beside robot; allowed: robot, passive, set"
                + did_you_mean(sorted(table), ("robot", "passive", "set"))
            )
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
        raise ScenarioError(
            f"unknown arm keys {unknown}; allowed: robot, {', '.join(sorted(fields))}"
            + did_you_mean(unknown, {"robot", *fields})
        )
    if "links" not in table or "passive" not in table:
        raise ScenarioError(
            "an arm table needs links (an integer or a list) and passive (0-based indices, negative from the tip)"
        )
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
    not set (package doc)."""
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


def check_cost_terms(terms: Iterable[Any], where: str = "") -> None:
    """Refuse a ``"module:function"`` cost term whose module cannot be found here, before any cell
    runs, without importing (running) it: ``importlib.util.find_spec`` of its top-level package,
    which for a top-level name looks the module up without executing it (a dotted name's parents
    would run: the top-level package stands for them). In-process callables are skipped."""
    for ref in terms:
        if callable(ref):
            continue
        module, _ = split_reference(ref)
        top = module.partition(".")[0]
        try:
            found = top in sys.modules or importlib.util.find_spec(top) is not None
        except (ImportError, ValueError):  # a broken finder or spec: not importable either
            found = False
        if not found:
            what = f"module {top!r}" if top == module else f"package {top!r} (of module {module!r})"
            raise ScenarioError(
                f"{where}cost_terms entry {ref!r}: no {what} can be imported here; install it or put its "
                "folder on PYTHONPATH (the sweep and every worker import it), or fix the name"
            )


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
    return [(k, len({canonical(dict(c.values)[k]) for c in todo})) for k, _ in spec.axes]


def _combinations(spec: SweepSpec, axes: list[tuple[str, list[Any]]]) -> list[tuple[int, ...]]:
    """Index tuples into ``axes``: every combination (the first axis slowest) or, zipped, the i-th of each."""
    sizes = [len(v) for _, v in axes]
    if spec.mode == "zip":
        if len(set(sizes)) > 1:
            raise ScenarioError(
                f'mode = "zip" needs axes of equal length, got '
                f"{ {k: len(v) for k, v in axes} } (an arm table with a list of links counts each)"
            )
        check_cells(sizes[0], spec.mode)
        return [(i,) * len(axes) for i in range(sizes[0])]
    check_cells(math.prod(sizes), spec.mode)
    return list(itertools.product(*(range(n) for n in sizes)))


def cells(spec: SweepSpec) -> list[Cell]:
    """The cells of ``spec``, each built and checked as a scenario (arms built, settings validated,
    the run's work limits checked) before any runs. ``[set]`` is checked first, then each axis value
    on its own (an error names its axis and value), then each cell (an error names the cell)."""
    settings = dict(spec.set)
    names = dict(spec.axes).get("scenario", (spec.scenario,))
    bases = {}
    for name in names:
        if not isinstance(name, str):
            raise ScenarioError(f"axis 'scenario', value {name!r}: a built-in name or a scenario TOML")
        where = "scenario" if "scenario" not in dict(spec.axes) else f"axis 'scenario', value {name!r}"
        plain = _named(where, lambda name=name: load_scenario(spec.resolve(name)))
        bases[name] = _named("[set]", lambda plain=plain: plain.replace(**settings))
        label = f"scenario {name!r}" if where == "scenario" else where
        check_cost_terms(bases[name].config.cost_terms, f"{label}{' with [set]' if settings else ''}: ")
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
            if key == "cost_terms":
                check_cost_terms(v if isinstance(v, list) else [v], f"{where}: ")
    for v in dict(spec.axes).get("seed", ()):
        _named(f"axis 'seed', value {_short(v)}", lambda v=v: check_seed(v))
    axes = _expand(spec)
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
        scenario = _named(
            f"cell {index} ({label})",
            lambda base=base, over=over, arm=arm, reuse=reuse: _build(base, over, arm, previous.get(reuse)),
        )
        previous[reuse] = scenario
        _named(f"cell {index} ({label})", lambda sc=scenario: check_work(sc))
        config = scenario.config.to_dict()
        if arm is not None and arm.urdf is not None:
            config["robot"] = "arm.urdf"
        seed = base.seed if seed is None else int(seed)
        # the identity: what the run depends on; a file robot by its content, not its path
        same = dict(config, robot=config["robot"] if not Path(str(config["robot"])).is_absolute() else "<file>")
        arm_sha256 = hashlib.sha256(scenario.arm.urdf.encode()).hexdigest()
        identity = {
            "config": same,
            "seed": seed,
            "robot": arm_sha256,
            "version": __version__,
        }
        out.append(
            Cell(
                index,
                tuple(values),
                config,
                seed,
                None if arm is None else arm.urdf,
                digest(identity),
                spec.figures,
                arm_sha256,
            )
        )
    seen: set[str] = set()
    for c in out:  # the terms the axes set, each module once
        refs = [r for r in c.config.get("cost_terms") or () if isinstance(r, str) and r not in seen]
        seen.update(refs)
        check_cost_terms(refs, f"cell {c.index} ({c.label()}): ")
    unique = len({c.key for c in out})
    if unique != len(out):
        raise ScenarioError(
            f"the sweep has {len(out) - unique} duplicate cells (same config and seed): remove repeated axis values"
        )
    return out


def _build(base: Any, over: dict[str, Any], arm: _Arm | None, previous: Any) -> Any:
    """The scenario of one cell (a generated arm from its text; the worker writes the file),
    reusing the runtime of ``previous`` (a scenario of the same base and arm) where it can."""
    config = base.config.replace(**over)
    if arm is not None and arm.urdf is not None:
        made = previous.arm if previous is not None else Arm.from_urdf(arm.urdf, gravity=config.gravity)
        return Scenario(config, Runtime.build(config, previous, arm=made))
    return Scenario.from_config(config, previous=previous)
