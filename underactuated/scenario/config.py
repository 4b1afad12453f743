"""The scenario's settings: ``GASettings`` (the ``[ga]`` table) and ``ScenarioConfig`` (a
scenario file as a frozen, validated record that needs no robot to exist), with the references
``"module:function"`` of its cost terms.

A cost term is kept as ``"module:function"`` when another process can import it; a lambda, a
local function or one defined in a notebook or script (``__main__``) is kept as the callable
itself: it scores in this process, and what would need it elsewhere (``Result.save``, a
checkpoint, a resume, a polish's files) refuses with the reason (``ScenarioConfig.require_portable``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._repr import record_repr
from .._toml import MAX_DEPTH, nesting_error
from ..exceptions import ScenarioError, SimulationError, UnderactuatedError, UnknownName, did_you_mean
from ..robot.collision import Obstacle
from ..robot.model import gravity_vector
from ..robot.urdf import is_file
from ..sim.controllers import SINGULAR_POLICIES
from ..sim.engines import BACKENDS
from ..sim.objectives import CONSTRAINTS, ObjectiveSettings
from ..sim.simulate import time_grid
from .cost_terms import import_term, kept_term, reference, split_reference
from .limits import LimitsTable, check_limits
from .space import SEARCH_KEY_ALIASES, SEARCH_KEYS, SearchSettings, search_key

#: Settings that must be finite numbers (TOML integers are taken as floats).
_FLOAT_KEYS = (
    "T",
    "dt",
    "terminal_weight",
    "penalty",
    "path_penalty",
    "path_tolerance",
    "clearance_margin",
    "singular_tol",
    "replay_tolerance",
)
#: Keys of the ``[ga]`` table.
GA_KEYS = ("population", "generations", "mutation", "crossover", "checkpoint_every")


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _as_float(value: Any) -> Any:
    """TOML integers as floats; anything else unchanged (validated by the caller)."""
    if not _is_int(value):
        return value
    try:
        return float(value)
    except OverflowError:
        return math.inf  # refused as not finite by the caller


def _is_real(value: Any) -> bool:
    """An int or a float, not a bool (finite or not: the caller checks)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


#: Largest number of RK4 steps T / dt of one rollout (a scenario beyond it is refused).
MAX_STEPS = 1_000_000
#: Largest state weight (each of ``weights``), ``terminal_weight``, ``penalty`` and
#: ``path_penalty``: the objective sums weight · error² over up to ``MAX_STEPS`` samples, and a
#: penalty multiplies a violation; beyond it every objective overflows to inf and the search
#: compares nothing (the paper's weights are 1e4, its penalties 4000 and 800).
WEIGHT_MAX = 1e12
#: Largest magnitude of a start or goal state entry (rad, rad/s), a PD gain (``kp``, ``kv``) and
#: a torque limit (N m): beyond them a step's arithmetic overflows (the paper's gains are ≤ 14).
STATE_MAX, GAIN_MAX, TORQUE_MAX = 1e4, 1e9, 1e9
#: Largest magnitude of a length setting (``path_tolerance``, ``clearance_margin``, a path
#: point's coordinate), m: ``spec.LENGTH_BOUNDS``' upper bound, as for the links and obstacles.
LENGTH_MAX = 1e3
#: Longest time step ``dt``, s (T is then at most ``MAX_STEPS`` s).
DT_MAX = 1.0
#: Largest tolerance (``singular_tol``, ``replay_tolerance``, ``final_tolerance``,
#: ``rest_tolerance``; rad, rad/s): beyond it a tolerance accepts everything.
TOLERANCE_MAX = 1e6
#: Bounds of settings (a list's entries each), and what they are.
_BOUNDS: dict[str, tuple[float, str]] = {
    "x0": (STATE_MAX, "rad, rad/s: STATE_MAX"),
    "goal": (STATE_MAX, "rad, rad/s: STATE_MAX"),
    "weights": (WEIGHT_MAX, "WEIGHT_MAX"),
    "kp": (GAIN_MAX, "GAIN_MAX"),
    "kv": (GAIN_MAX, "GAIN_MAX"),
    "torque_limit": (TORQUE_MAX, "N m: TORQUE_MAX"),
    "terminal_weight": (WEIGHT_MAX, "WEIGHT_MAX"),
    "penalty": (WEIGHT_MAX, "WEIGHT_MAX"),
    "path_penalty": (WEIGHT_MAX, "WEIGHT_MAX"),
    "path_tolerance": (LENGTH_MAX, "m: LENGTH_MAX"),
    "clearance_margin": (LENGTH_MAX, "m: LENGTH_MAX"),
    "dt": (DT_MAX, "s: DT_MAX"),
    "singular_tol": (TOLERANCE_MAX, "TOLERANCE_MAX"),
    "replay_tolerance": (TOLERANCE_MAX, "rad: TOLERANCE_MAX"),
    "final_tolerance": (TOLERANCE_MAX, "rad: TOLERANCE_MAX"),
    "rest_tolerance": (TOLERANCE_MAX, "rad/s: TOLERANCE_MAX"),
}


def _check_bound(key: str, values: Any) -> None:
    """A ScenarioError unless each number of ``values`` (a number, a tuple of them or of points)
    is within ±``_BOUNDS[key]`` (``path``: ``LENGTH_MAX``)."""
    bound, unit = _BOUNDS[key] if key in _BOUNDS else (LENGTH_MAX, "m: LENGTH_MAX")
    flat = [
        x for v in (values if isinstance(values, tuple) else (values,)) for x in (v if isinstance(v, tuple) else (v,))
    ]
    if any(abs(x) > bound for x in flat):
        raise ScenarioError(f"{key} = {_short(values)}: each value must be within ±{bound:g} ({unit}, scenario.config)")


def _short(value: Any) -> str:
    """``repr(value)`` cut to 80 characters."""
    text = repr(list(value) if isinstance(value, tuple) else value)
    return text if len(text) <= 80 else text[:77] + "..."


def _numbers(key: str, values: tuple[Any, ...], depth: int = 1) -> tuple[Any, ...]:
    """``values`` as floats, each a finite number (or, at depth 2, a list of them)."""
    out = []
    for v in values:
        if depth == 2:
            if isinstance(v, (str, bytes, Mapping)) or not isinstance(v, (list, tuple)):
                raise ScenarioError(f"{key} must be a list of points (lists of numbers), got the entry {v!r}")
            out.append(_numbers(key, tuple(v)))
            continue
        f = _as_float(v) if _is_real(v) else None
        if f is None or not math.isfinite(f):
            raise ScenarioError(f"{key} entries must be finite numbers (m, rad, s), got {v!r}")
        out.append(f)
    return tuple(out)


# ---------------------------------------------------------------------------------- config
@dataclass(frozen=True)
class GASettings:
    """The ``[ga]`` table: population size, generations, per-gene mutation probability (None:
    1/K), crossover probability and the checkpoint period in generations."""

    population: int = 100
    generations: int = 300
    mutation: float | None = None
    crossover: float = 0.9
    checkpoint_every: int = 10

    def __post_init__(self) -> None:
        for key in ("population", "generations", "checkpoint_every"):
            value = getattr(self, key)
            if not _is_int(value) or value < 1:
                raise ScenarioError(f"{key} = {value!r}: must be an integer >= 1")
        if self.population < 2:
            raise ScenarioError(f"population = {self.population}: must be >= 2")
        for key in ("mutation", "crossover"):
            object.__setattr__(self, key, _as_float(getattr(self, key)))
        if not isinstance(self.crossover, float) or not math.isfinite(self.crossover):
            raise ScenarioError(f"crossover = {self.crossover!r}: must be a finite number")
        if self.mutation is not None and not (isinstance(self.mutation, float) and 0 < self.mutation <= 1):
            raise ScenarioError(f"mutation = {self.mutation}: a per-gene probability in (0, 1]")
        if not 0 <= self.crossover <= 1:
            raise ScenarioError(f"crossover = {self.crossover}: a probability in [0, 1]")

    def mutation_rate(self, segments: int) -> float:
        """The per-gene mutation probability for K = ``segments`` genes."""
        return self.mutation or 1.0 / segments


def _gravity(value: Any) -> float | tuple[float, ...]:
    """The ``gravity`` key: a magnitude (m/s², along −z) as a float or a world vector as a tuple."""
    try:
        gravity_vector(value)  # the checks, with the bad value named
    except UnderactuatedError as exc:
        raise ScenarioError(str(exc)) from None
    return float(value) if np.ndim(value) == 0 else tuple(float(x) for x in value)


def _tuple(key: str, value: Any) -> Any:
    if value is None or isinstance(value, tuple):
        return value
    if isinstance(value, str) and key == "passive":
        return (value,)
    if np.isscalar(value) or isinstance(value, Mapping):
        raise ScenarioError(f"{key} must be a list, got {value!r}")
    return tuple(value)


@dataclass(frozen=True)
class ScenarioConfig:
    """A scenario's settings, nested as in its TOML (``underactuated.scenario``'s doc; SI units, radians).

    Sequences are stored as tuples; ``obstacles`` as ``collision.Obstacle``; ``ga`` as
    ``GASettings``. ``base_dir`` is the folder of the TOML file (relative robot paths resolve
    against it). Everything that can be checked without building the robot is checked here.
    """

    name: str
    robot: str
    x0: tuple[float, ...]
    goal: tuple[float, ...]
    weights: tuple[float, ...]
    passive: tuple[str | int, ...] | None = None
    kp: tuple[float, ...] | None = None
    kv: tuple[float, ...] | None = None
    T: float = 10.0
    dt: float = 0.01
    segments: int = 50
    terminal_weight: float = ObjectiveSettings.terminal_weight
    constraint: str = ObjectiveSettings.constraint
    penalty: float = ObjectiveSettings.penalty
    path_penalty: float = ObjectiveSettings.path_penalty
    path_tolerance: float = ObjectiveSettings.path_tolerance
    clearance_margin: float = ObjectiveSettings.clearance_margin
    final_tolerance: float | None = ObjectiveSettings.final_tolerance
    rest_tolerance: float | None = ObjectiveSettings.rest_tolerance
    obstacles: tuple[Obstacle, ...] = ()
    path: str | tuple[tuple[float, ...], ...] | None = None
    singular_policy: str = "infeasible"
    singular_tol: float = 1e-2
    torque_limit: tuple[float, ...] | str | None = None
    limits: str | LimitsTable | None = None
    gravity: float | tuple[float, ...] | None = None
    replay_tolerance: float = 0.01
    backend: str = "auto"
    seed: int = 0
    description: str = ""
    ga: GASettings = field(default_factory=GASettings)
    search: SearchSettings = field(default_factory=SearchSettings)
    cost_terms: tuple[str | Callable[[Any], Any], ...] = ()
    package_dirs: tuple[str, ...] | None = None
    base_dir: str | None = field(default=None, repr=False, compare=False)
    robot_file: str | None = field(default=None, repr=False, compare=False)
    robot_urdf: str | None = field(default=None, repr=False, compare=False)  # an Arm's URDF (Scenario(robot=arm))
    mesh_dirs: tuple[str, ...] | None = field(default=None, repr=False, compare=False)  # of a loaded run's copy
    # the gravity of a loaded run's copy or of an Arm object (what a URDF cannot hold)
    robot_gravity: tuple[float, ...] | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        put = lambda key, value: object.__setattr__(self, key, value)  # noqa: E731
        for f in dataclasses.fields(self):  # before any check recurses into a value or its repr
            where = nesting_error(getattr(self, f.name))
            if where is not None:
                raise ScenarioError(f"{f.name}: {where} nests lists or tables more than {MAX_DEPTH} levels deep")
        _check_strings(self)
        _check_sequences(self, put)
        _check_world(self, put)
        _check_tables(self, put)
        steps = _check_numbers(self, put)
        _check_ranges(self, steps)

    # ------------------------------------------------------------------ derived settings
    @property
    def objective(self) -> ObjectiveSettings:
        """How raw scores become objective, constraints and fitness."""
        return ObjectiveSettings(
            constraint=self.constraint,
            terminal_weight=self.terminal_weight,
            has_obstacles=bool(self.obstacles),
            has_path=self.path is not None,
            penalty=self.penalty,
            path_penalty=self.path_penalty,
            path_tolerance=self.path_tolerance,
            clearance_margin=self.clearance_margin,
            final_tolerance=self.final_tolerance,
            rest_tolerance=self.rest_tolerance,
            has_limits=self.limits is not None,
            cost_terms=tuple(t if callable(t) else import_term(t) for t in self.cost_terms),
        )

    def __repr__(self) -> str:
        return record_repr(
            "ScenarioConfig",
            self.name,
            robot=self.robot,
            T=self.T,
            dt=self.dt,
            K=self.segments,
            obstacles=len(self.obstacles),
            path=self.path is not None,
            constraint=self.constraint,
            population=self.ga.population,
            generations=self.ga.generations,
        )

    @property
    def in_process_terms(self) -> tuple[Callable[[Any], Any], ...]:
        """The cost terms kept as callables (no other process can import them)."""
        return tuple(t for t in self.cost_terms if callable(t))

    def require_portable(self, what: str) -> None:
        """Raise a ScenarioError if ``what`` (e.g. ``"saving the run"``) needs this config in
        another process or later and a cost term lives only in this one (a lambda, a local
        function, a function of the notebook or script), saying why and what to do."""
        for term in self.in_process_terms:
            try:
                reference(term)
            except ScenarioError as exc:
                raise ScenarioError(
                    f"{what} needs every cost term by reference, to import it again: {exc}. Scoring in this "
                    "process (optimize, evaluate, plots) works as it is"
                ) from None

    @property
    def robot_source(self) -> str | Path:
        """The robot as ``Arm.from_urdf`` takes it: a URDF file next to the TOML (a relative path
        joined to ``base_dir``) if there is one, else ``robot`` as written, which
        ``Arm.from_urdf`` resolves (a file, else a shipped robot name) like every other caller."""
        if self.robot_file is not None:  # a run directory's own copy of the URDF (results.load_result)
            return Path(self.robot_file)
        p = Path(self.robot)
        if self.base_dir and not p.is_absolute() and is_file(Path(self.base_dir) / p):
            return Path(self.base_dir) / p
        return self.robot

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain data with the TOML's nesting (``ga`` a table); ``from_dict`` reads it back."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if (
                f.name in _INTERNAL
                or (f.name in ("cost_terms", "package_dirs") and not v)
                or (f.name in ("gravity", "limits") and v is None)
                or (f.name == "replay_tolerance" and v == _REPLAY_TOLERANCE)
            ):
                continue  # (defaults left out: the config of the paper's scenarios as before)
            if f.name == "obstacles":
                v = [o.to_dict() for o in v]
            elif f.name == "ga":
                v = dataclasses.asdict(v)
            elif f.name == "search":
                v = v.to_dict()
            elif isinstance(v, LimitsTable):
                v = v.to_dict()
            elif f.name == "cost_terms":  # an in-process term by its name (require_portable refuses to save it)
                v = [t if isinstance(t, str) else f"<in-process {getattr(t, '__qualname__', t)!s}>" for t in v]
            elif f.name == "robot" and self.robot_file is None and isinstance(self.robot_source, Path):
                v = str(self.robot_source)  # a file next to the TOML: keep it findable
            elif isinstance(v, tuple):
                v = [list(x) if isinstance(x, tuple) else x for x in v]
            out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: str | None = None) -> ScenarioConfig:
        """A config from plain data (``to_dict``, a parsed TOML, or the flat ``config`` of a
        ``result.json`` written before ``[ga]`` was kept as a table)."""
        d = dict(data)
        where = nesting_error(d)
        if where is not None:
            raise ScenarioError(f"{where} nests lists or tables more than {MAX_DEPTH} levels deep")
        ga = d.pop("ga", None) or {}
        if not isinstance(ga, (Mapping, GASettings)):
            raise ScenarioError(f"ga must be a [ga] table, got {ga!r}")
        ga = dataclasses.asdict(ga) if isinstance(ga, GASettings) else dict(ga)
        for key in GA_KEYS:  # the flat layout
            if key in d:
                if key in ga:
                    raise ScenarioError(f"{key} is given twice, at the top level and in [ga]: keep one")
                ga[key] = d.pop(key)
        search = d.pop("search", None) or {}
        if not isinstance(search, (Mapping, SearchSettings)):
            raise ScenarioError(f"search must be a [search] table, got {search!r}")
        unknown = sorted(set(d) - SCENARIO_KEYS)
        if unknown:
            allowed = sorted(SCENARIO_KEYS | {"ga", "search"})
            raise ScenarioError(f"unknown scenario keys {unknown}; allowed: {allowed}{did_you_mean(unknown, allowed)}")
        for key in ("name", "robot", "x0", "goal", "weights"):
            if key not in d:
                raise ScenarioError(f"{key!r} is missing (required: name, robot, x0, goal, weights)")
        try:
            return cls(**d, ga=ga, search=search, base_dir=base_dir)  # type: ignore[arg-type]
        except TypeError as exc:
            raise ScenarioError(f"bad scenario settings: {exc}") from exc

    def replace(self, **overrides: Any) -> ScenarioConfig:
        """A copy with some settings changed: field names (``segments=8``), GA settings by name
        or as ``ga.population`` (``population=20`` works too), search settings as
        ``search.gains``. Unknown names raise ``UnknownName`` listing the valid ones."""
        where = nesting_error(overrides)
        if where is not None:
            raise ScenarioError(f"{where} nests lists or tables more than {MAX_DEPTH} levels deep")
        top: dict[str, Any] = {}
        ga: dict[str, Any] = {}
        search: dict[str, Any] = {}
        valid = sorted(
            (SCENARIO_KEYS - {"name"})
            | {f"ga.{k}" for k in GA_KEYS}
            | set(GA_KEYS)
            | {f"search.{k}" for k in SEARCH_KEYS}
        )
        for key, value in overrides.items():
            k = key[3:] if key.startswith("ga.") else key
            if key.startswith("search.") and search_key(key[7:]) in SEARCH_KEYS:
                search[search_key(key[7:])] = tuple(value) if isinstance(value, list) else value
            elif k in GA_KEYS:
                ga[k] = value
            elif k in SCENARIO_KEYS and k != "name" and not key.startswith("ga."):
                top[k] = value
            else:
                raise UnknownName("scenario setting", key, valid)
        if ga:
            top["ga"] = dataclasses.replace(self.ga, **ga)
        if search:
            top["search"] = dataclasses.replace(self.search, **search)
        if "robot" in top or "package_dirs" in top:  # another robot: not the loaded run's copy or Arm
            top.update(robot_file=None, robot_urdf=None, mesh_dirs=None, robot_gravity=None)
        return dataclasses.replace(self, **top)


#: Fields the loaders set (not scenario file keys; not compared, not written).
_INTERNAL = ("base_dir", "robot_file", "robot_urdf", "mesh_dirs", "robot_gravity")
#: The default ``replay_tolerance``, rad (left out of ``to_dict`` when unchanged).
_REPLAY_TOLERANCE = 0.01
#: The top-level settings of a scenario (its file's keys outside the ``[ga]`` and ``[search]`` tables).
SCENARIO_KEYS = frozenset({f.name for f in dataclasses.fields(ScenarioConfig)} - {*_INTERNAL, "ga", "search"})


# ---------------------------------------------------------------------------------- the checks
# ``ScenarioConfig.__post_init__`` runs them in this order; those given ``put`` also store the
# normalised values (tuples, floats, ``Obstacle``, ``GASettings``, ``SearchSettings``).
def _check_strings(c: ScenarioConfig) -> None:
    """The settings that must be strings."""
    for key in ("name", "robot", "description", "constraint", "backend", "singular_policy"):
        if not isinstance(getattr(c, key), str):
            raise ScenarioError(f"{key} = {getattr(c, key)!r}: must be a string")


def _check_sequences(c: ScenarioConfig, put: Callable[[str, Any], None]) -> None:
    """The lists as tuples: the states, weights and gains as finite floats, the cost terms as
    references of the right form, the passive joints as names or indices."""
    if callable(c.cost_terms):
        put("cost_terms", (c.cost_terms,))
    if isinstance(c.package_dirs, str):
        put("package_dirs", (c.package_dirs,))
    for key in ("x0", "goal", "weights", "kp", "kv", "passive", "cost_terms", "package_dirs"):
        put(key, _tuple(key, getattr(c, key)))
    put("cost_terms", tuple(kept_term(t) if callable(t) else t for t in c.cost_terms))
    for ref in c.cost_terms:  # the form only: a reference is imported when the scenario scores
        if not callable(ref):  # (loading a run never runs code it names); a callable: in-process
            split_reference(ref)
    for key in ("x0", "goal", "weights"):
        if getattr(c, key) is None:
            raise ScenarioError(f"{key} is required: a list of 2n numbers ([q; v])")
    for key in ("x0", "goal", "weights", "kp", "kv"):
        if getattr(c, key) is not None:
            put(key, _numbers(key, getattr(c, key)))
    if c.passive is not None and not all(isinstance(j, str) or _is_int(j) for j in c.passive):
        raise ScenarioError(f"passive = {list(c.passive)!r}: joint names or 0-based indices")


def _check_world(c: ScenarioConfig, put: Callable[[str, Any], None]) -> None:
    """The obstacles as ``Obstacle`` objects, the torque limit and the path as finite floats,
    the gravity as a magnitude or a vector, the joint limits (``limits.check_limits``)."""
    if isinstance(c.obstacles, (str, bytes, Mapping)) or not isinstance(c.obstacles, (list, tuple)):
        raise ScenarioError(f"obstacles must be a list of [[obstacles]] tables, got {c.obstacles!r}")
    for o in c.obstacles:
        if not isinstance(o, (Obstacle, Mapping)):
            raise ScenarioError(f"each obstacle must be a table (shape, center, ...), got {o!r}")
    put("obstacles", tuple(o if isinstance(o, Obstacle) else Obstacle.from_dict(o) for o in c.obstacles))
    if c.torque_limit is not None and not isinstance(c.torque_limit, str):
        put("torque_limit", _numbers("torque_limit", tuple(_tuple("torque_limit", c.torque_limit))))
    if c.path is not None and not isinstance(c.path, str):
        put("path", _numbers("path", _tuple("path", c.path), depth=2))
    if c.gravity is not None:
        put("gravity", _gravity(c.gravity))
    put("limits", check_limits(c.limits))


def _check_tables(c: ScenarioConfig, put: Callable[[str, Any], None]) -> None:
    """The ``[ga]`` and ``[search]`` tables as ``GASettings`` and ``SearchSettings``."""
    if isinstance(c.ga, Mapping):
        unknown = sorted(set(c.ga) - set(GA_KEYS))
        if unknown:
            raise ScenarioError(
                f"unknown [ga] keys {unknown}; allowed: {list(GA_KEYS)}{did_you_mean(unknown, GA_KEYS)}"
            )
        put("ga", GASettings(**c.ga))
    elif not isinstance(c.ga, GASettings):
        raise ScenarioError(f"ga must be a [ga] table, got {c.ga!r}")
    if isinstance(c.search, Mapping):
        unknown = sorted(set(c.search) - set(SEARCH_KEYS) - set(SEARCH_KEY_ALIASES))
        if unknown:
            raise ScenarioError(
                f"unknown [search] keys {unknown}; allowed: {list(SEARCH_KEYS)}{did_you_mean(unknown, SEARCH_KEYS)}"
            )
        both = [(old, new) for old, new in SEARCH_KEY_ALIASES.items() if old in c.search and new in c.search]
        if both:
            old, new = both[0]
            raise ScenarioError(f"[search] has both {new!r} and {old!r} (its old name): keep {new!r}")
        put(
            "search",
            SearchSettings(
                **{
                    search_key(k): tuple(v) if isinstance(v, list) else v  # type: ignore[arg-type]
                    for k, v in c.search.items()
                }
            ),
        )
    elif not isinstance(c.search, SearchSettings):
        raise ScenarioError(f"search must be a [search] table, got {c.search!r}")


def _check_numbers(c: ScenarioConfig, put: Callable[[str, Any], None]) -> int:
    """The real settings as finite floats, the time grid, the integer settings; the number of
    RK4 steps T / dt."""
    for key in (*_FLOAT_KEYS, "final_tolerance", "rest_tolerance"):
        put(key, _as_float(getattr(c, key)))
    for key in _FLOAT_KEYS:
        value = getattr(c, key)
        if not isinstance(value, float) or not math.isfinite(value):
            raise ScenarioError(f"{key} = {value!r}: must be a finite number")
    try:
        steps = time_grid(c.T, c.dt)
    except (SimulationError, OverflowError) as exc:
        raise ScenarioError(f"T = {c.T}, dt = {c.dt}: {exc}") from exc
    if steps > MAX_STEPS:
        raise ScenarioError(f"T / dt = {steps} RK4 steps per rollout; at most {MAX_STEPS} are allowed")
    for key, low in (("segments", 1), ("seed", 0)):
        value = getattr(c, key)
        if not _is_int(value) or value < low:
            raise ScenarioError(f"{key} = {value!r}: must be an integer >= {low}")
    return steps


def _check_ranges(c: ScenarioConfig, steps: int) -> None:
    """The choices among names, the signs and tolerances, and what must fit in the ``steps``
    time steps."""
    if c.constraint not in CONSTRAINTS:
        raise ScenarioError(f"constraint = {c.constraint!r}; allowed: {', '.join(CONSTRAINTS)}")
    if c.backend not in BACKENDS:
        raise ScenarioError(f"backend = {c.backend!r}; allowed: {', '.join(BACKENDS)}")
    if c.singular_policy not in SINGULAR_POLICIES:
        raise ScenarioError(f"singular_policy = {c.singular_policy!r}; allowed: {', '.join(SINGULAR_POLICIES)}")
    if c.replay_tolerance <= 0:
        raise ScenarioError(f"replay_tolerance = {c.replay_tolerance}: must be > 0 rad")
    for key in ("terminal_weight", "penalty", "path_penalty", "path_tolerance"):
        if getattr(c, key) < 0:
            raise ScenarioError(f"{key} = {getattr(c, key)}: must be >= 0")
    ft = c.final_tolerance
    if ft is not None and not (isinstance(ft, float) and math.isfinite(ft) and ft > 0):
        raise ScenarioError(f"final_tolerance = {ft!r}: must be > 0 rad (or absent)")
    rt = c.rest_tolerance
    if rt is not None and not (isinstance(rt, float) and math.isfinite(rt) and rt > 0):
        raise ScenarioError(f"rest_tolerance = {rt!r}: must be > 0 rad/s (or absent)")
    md = c.search.min_duration
    if md is not None and c.search.durations == "free" and c.segments * max(1, math.ceil(md / c.dt - 1e-9)) > steps:
        raise ScenarioError(
            f"search.min_duration = {md} s: K = {c.segments} segments of at least that "
            f"exceed T = {c.T} s; at most {steps // c.segments * c.dt:g} s "
            "(whole steps of dt)"
        )
    if c.segments > round(c.T / c.dt):
        raise ScenarioError(f"segments = {c.segments} exceed the {round(c.T / c.dt)} time steps")
    if isinstance(c.path, str) and c.path != "tip-line":
        raise ScenarioError(f"path = {c.path!r}; allowed: 'tip-line' or a list of 2-D/3-D points")
    if any(w < 0 for w in c.weights):
        raise ScenarioError(f"weights = {_short(c.weights)}: each must be >= 0 (a negative weight rewards the error)")
    for key in _BOUNDS:
        value = getattr(c, key)
        if value is not None and not isinstance(value, str):
            _check_bound(key, value)
    if isinstance(c.path, tuple):
        _check_bound("path", c.path)
