"""Scenarios: a task and GA settings from a TOML file, as a frozen config and the runtime built from it.

A scenario TOML holds (defaults in brackets): ``robot`` (shipped name or URDF path, relative
to the file), ``passive`` [from the URDF], ``kp``, ``kv`` [``default_gains``], ``x0``, ``goal``
((2n,) [q; v], rad, rad/s), ``T`` [10 s], ``dt`` [0.01 s], ``segments`` K [50], ``weights``
W (2n,), ``terminal_weight`` [0], ``constraint`` ["feasibility" | "penalty"], ``penalty`` λ
[4000], ``path_penalty`` λ₁ [800], ``path_tolerance`` ε [0.019 m], ``clearance_margin`` [0 m],
``final_tolerance`` [none; rad, a constraint on max |q(T) − q_goal|],
``[[obstacles]]`` (see ``collision.Obstacle``), ``path`` (``"tip-line"`` or a list of points),
``singular_policy`` ["infeasible"], ``singular_tol`` [1e-2], ``torque_limit`` [none],
``gravity`` [what the robot declares: its spec, else Pinocchio's 9.81 m/s² along −z; a magnitude
along −z or a world vector (3,), m/s²], ``replay_tolerance`` [0.01 rad; the largest difference of
the final joint angles allowed between the plan at dt and its replay at dt/10],
``backend`` ["auto" | "pinocchio" | "compiled"], ``seed`` [0], ``description``,
``package_dirs`` [the URDF's folder and parents; folders for ``package://`` meshes],
``cost_terms`` [none; ``"module:function"`` terms added to the objective],
``rest_tolerance`` [none; rad/s, a constraint on max |q̇(T)|], a ``[ga]`` table:
``population`` [100], ``generations`` [300], ``mutation`` (per-gene probability) [1/K],
``crossover`` (probability) [0.9], ``checkpoint_every`` [10], and a ``[search]`` table
(``space.SearchSettings``: real genes for the gains and switching instants, and the stages GA,
CMA-ES, polish) [the paper's: fixed gains, equal segments, the GA alone].

- ``ScenarioConfig`` is that file as a frozen record with the same nesting (``config.ga`` is a
  ``GASettings``); it is validated when it is made (from TOML, overrides or the constructor)
  and needs no robot to exist.
- ``Runtime`` is what the config builds once: the arm, its PSCs, the obstacle scene, the tip
  path, the engines' ``Task`` and (lazily) the engine.
- ``Scenario`` pairs them; ``replace`` of settings that do not change the robot (GA settings,
  constraint handling, the horizon, ...) reuses the parts of the runtime they do not touch.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ._toml import tomllib
from .exceptions import ScenarioError, SimulationError, UnderactuatedError, UnknownName
from .robot.collision import Obstacle, Scene
from .robot.model import Arm, gravity_vector
from .robot.urdf import is_file
from .sim.controllers import SINGULAR_POLICIES, PSCFamily, partly_stable_controllers
from .sim.engines import BACKENDS, Engine, PinocchioEngine, make_engine
from .sim.objectives import CONSTRAINTS, Evaluation, ObjectiveSettings, evaluate
from .sim.simulate import BatchTrajectory, Trajectory, time_grid
from .sim.task import Task
from .space import SEARCH_KEYS, SearchSettings, SearchSpace

#: Settings that must be finite numbers (TOML integers are taken as floats).
_FLOAT_KEYS = ("T", "dt", "terminal_weight", "penalty", "path_penalty", "path_tolerance", "clearance_margin",
               "singular_tol", "replay_tolerance")
#: Keys of the ``[ga]`` table.
GA_KEYS = ("population", "generations", "mutation", "crossover", "checkpoint_every")


def builtin_names() -> list[str]:
    """Names of the built-in scenarios."""
    folder = resources.files("underactuated") / "scenarios"
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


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


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


#: Largest number of RK4 steps T / dt of one rollout (a scenario beyond it is refused).
MAX_STEPS = 1_000_000


def _numbers(key: str, values: tuple[Any, ...], depth: int = 1) -> tuple[Any, ...]:
    """``values`` as floats, each a finite number (or, at depth 2, a list of them)."""
    out = []
    for v in values:
        if depth == 2:
            if isinstance(v, (str, bytes, Mapping)) or not isinstance(v, (list, tuple)):
                raise ScenarioError(f"{key} must be a list of points (lists of numbers), got the entry {v!r}")
            out.append(_numbers(key, tuple(v)))
            continue
        f = _as_float(v) if _is_number(v) else None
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


def _reference(fn: Any) -> str:
    """``"module:function"`` of a module-level function (what a saved run can import again)."""
    ref = f"{getattr(fn, '__module__', None)}:{getattr(fn, '__qualname__', None)}"
    if ref.startswith("__main__:"):
        raise ScenarioError(f"cost term {fn!r} is defined in the script being run (__main__): no other process "
                            "can import it; put it in a module and give \"module:function\"")
    try:
        same = _cost_term(ref) is fn
    except ScenarioError:
        same = False
    if not same:
        raise ScenarioError(f"cost term {fn!r} cannot be kept with the scenario (a lambda, a local function or "
                            "an object): define it at module level and give it, or \"module:function\"")
    return ref


def _split_reference(ref: Any) -> tuple[str, str]:
    """``(module, function)`` of a ``cost_terms`` entry, or a ScenarioError naming the form."""
    import re

    if not isinstance(ref, str) or not re.fullmatch(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*", ref) or ref.startswith(
            "__main__:"):
        raise ScenarioError(f"cost_terms entry {ref!r}: a reference \"package.module:function\" to a function "
                            "term(raw: RawScores) -> (B,) added to the objective (not in __main__)")
    module, name = ref.split(":")
    return module, name


def _cost_term(ref: Any) -> Any:
    """The callable a ``cost_terms`` entry ``"package.module:function"`` names (imported now)."""
    import importlib

    module, name = _split_reference(ref)
    try:
        fn = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ScenarioError(f"cost_terms entry {ref!r} cannot be imported ({type(exc).__name__}: {exc}); it must "
                            "be importable wherever the scenario runs (its workers and later loads too)") from None
    if not callable(fn):
        raise ScenarioError(f"cost_terms entry {ref!r} is not callable")
    return fn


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
    """A scenario's settings, nested as in its TOML (module doc; SI units, radians).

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
    terminal_weight: float = 0.0
    constraint: str = "feasibility"
    penalty: float = 4000.0
    path_penalty: float = 800.0
    path_tolerance: float = 0.019
    clearance_margin: float = 0.0
    final_tolerance: float | None = None
    rest_tolerance: float | None = None
    obstacles: tuple[Obstacle, ...] = ()
    path: str | tuple[tuple[float, ...], ...] | None = None
    singular_policy: str = "infeasible"
    singular_tol: float = 1e-2
    torque_limit: tuple[float, ...] | str | None = None
    gravity: float | tuple[float, ...] | None = None
    replay_tolerance: float = 0.01
    backend: str = "auto"
    seed: int = 0
    description: str = ""
    ga: GASettings = field(default_factory=GASettings)
    search: SearchSettings = field(default_factory=SearchSettings)
    cost_terms: tuple[str, ...] = ()
    package_dirs: tuple[str, ...] | None = None
    base_dir: str | None = field(default=None, repr=False, compare=False)
    robot_file: str | None = field(default=None, repr=False, compare=False)
    robot_urdf: str | None = field(default=None, repr=False, compare=False)  # an Arm's URDF (Scenario(robot=arm))
    mesh_dirs: tuple[str, ...] | None = field(default=None, repr=False, compare=False)  # of a loaded run's copy
    # the gravity of a loaded run's copy or of an Arm object (what a URDF cannot hold)
    robot_gravity: tuple[float, ...] | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        put = lambda key, value: object.__setattr__(self, key, value)  # noqa: E731
        for key in ("name", "robot", "description", "constraint", "backend", "singular_policy"):
            if not isinstance(getattr(self, key), str):
                raise ScenarioError(f"{key} = {getattr(self, key)!r}: must be a string")
        if callable(self.cost_terms):
            put("cost_terms", (self.cost_terms,))
        if isinstance(self.package_dirs, str):
            put("package_dirs", (self.package_dirs,))
        for key in ("x0", "goal", "weights", "kp", "kv", "passive", "cost_terms", "package_dirs"):
            put(key, _tuple(key, getattr(self, key)))
        put("cost_terms", tuple(_reference(t) if callable(t) else t for t in self.cost_terms))
        for ref in self.cost_terms:  # the form only: a reference is imported when the scenario scores
            _split_reference(ref)      # (loading a run never runs code it names)
        for key in ("x0", "goal", "weights"):
            if getattr(self, key) is None:
                raise ScenarioError(f"{key} is required: a list of 2n numbers ([q; v])")
        for key in ("x0", "goal", "weights", "kp", "kv"):
            if getattr(self, key) is not None:
                put(key, _numbers(key, getattr(self, key)))
        if self.passive is not None and not all(isinstance(j, str) or _is_int(j) for j in self.passive):
            raise ScenarioError(f"passive = {list(self.passive)!r}: joint names or 0-based indices")
        if isinstance(self.obstacles, (str, bytes, Mapping)) or not isinstance(self.obstacles, (list, tuple)):
            raise ScenarioError(f"obstacles must be a list of [[obstacles]] tables, got {self.obstacles!r}")
        for o in self.obstacles:
            if not isinstance(o, (Obstacle, Mapping)):
                raise ScenarioError(f"each obstacle must be a table (shape, center, ...), got {o!r}")
        put("obstacles", tuple(o if isinstance(o, Obstacle) else Obstacle.from_dict(o) for o in self.obstacles))
        if self.torque_limit is not None and not isinstance(self.torque_limit, str):
            put("torque_limit", _numbers("torque_limit", tuple(_tuple("torque_limit", self.torque_limit))))
        if self.path is not None and not isinstance(self.path, str):
            put("path", _numbers("path", _tuple("path", self.path), depth=2))
        if self.gravity is not None:
            put("gravity", _gravity(self.gravity))
        if isinstance(self.ga, Mapping):
            unknown = sorted(set(self.ga) - set(GA_KEYS))
            if unknown:
                raise ScenarioError(f"unknown [ga] keys {unknown}; allowed: {list(GA_KEYS)}")
            put("ga", GASettings(**self.ga))
        elif not isinstance(self.ga, GASettings):
            raise ScenarioError(f"ga must be a [ga] table, got {self.ga!r}")
        if isinstance(self.search, Mapping):
            unknown = sorted(set(self.search) - set(SEARCH_KEYS))
            if unknown:
                raise ScenarioError(f"unknown [search] keys {unknown}; allowed: {list(SEARCH_KEYS)}")
            put("search", SearchSettings(**{k: tuple(v) if isinstance(v, list) else v  # type: ignore[arg-type]
                                            for k, v in self.search.items()}))
        elif not isinstance(self.search, SearchSettings):
            raise ScenarioError(f"search must be a [search] table, got {self.search!r}")
        for key in (*_FLOAT_KEYS, "final_tolerance", "rest_tolerance"):
            put(key, _as_float(getattr(self, key)))
        for key in _FLOAT_KEYS:
            value = getattr(self, key)
            if not isinstance(value, float) or not math.isfinite(value):
                raise ScenarioError(f"{key} = {value!r}: must be a finite number")
        try:
            steps = time_grid(self.T, self.dt)
        except (SimulationError, OverflowError) as exc:
            raise ScenarioError(f"T = {self.T}, dt = {self.dt}: {exc}") from exc
        if steps > MAX_STEPS:
            raise ScenarioError(f"T / dt = {steps} RK4 steps per rollout; at most {MAX_STEPS} are allowed")
        for key, low in (("segments", 1), ("seed", 0)):
            value = getattr(self, key)
            if not _is_int(value) or value < low:
                raise ScenarioError(f"{key} = {value!r}: must be an integer >= {low}")
        if self.constraint not in CONSTRAINTS:
            raise ScenarioError(f"constraint = {self.constraint!r}; allowed: {', '.join(CONSTRAINTS)}")
        if self.backend not in BACKENDS:
            raise ScenarioError(f"backend = {self.backend!r}; allowed: {', '.join(BACKENDS)}")
        if self.singular_policy not in SINGULAR_POLICIES:
            raise ScenarioError(f"singular_policy = {self.singular_policy!r}; allowed: {', '.join(SINGULAR_POLICIES)}")
        if self.replay_tolerance <= 0:
            raise ScenarioError(f"replay_tolerance = {self.replay_tolerance}: must be > 0 rad")
        for key in ("terminal_weight", "penalty", "path_penalty", "path_tolerance"):
            if getattr(self, key) < 0:
                raise ScenarioError(f"{key} = {getattr(self, key)}: must be >= 0")
        ft = self.final_tolerance
        if ft is not None and not (isinstance(ft, float) and math.isfinite(ft) and ft > 0):
            raise ScenarioError(f"final_tolerance = {ft!r}: must be > 0 rad (or absent)")
        rt = self.rest_tolerance
        if rt is not None and not (isinstance(rt, float) and math.isfinite(rt) and rt > 0):
            raise ScenarioError(f"rest_tolerance = {rt!r}: must be > 0 rad/s (or absent)")
        md = self.search.min_duration
        if md is not None and self.search.durations == "free" and self.segments * max(
                1, math.ceil(md / self.dt - 1e-9)) > steps:
            raise ScenarioError(f"search.min_duration = {md} s: K = {self.segments} segments of at least that "
                                f"exceed T = {self.T} s; at most {steps // self.segments * self.dt:g} s "
                                "(whole steps of dt)")
        if self.segments > round(self.T / self.dt):
            raise ScenarioError(f"segments = {self.segments} exceed the {round(self.T / self.dt)} time steps")
        if isinstance(self.path, str) and self.path != "tip-line":
            raise ScenarioError(f"path = {self.path!r}; allowed: 'tip-line' or a list of 2-D/3-D points")

    # ------------------------------------------------------------------ derived settings
    @property
    def objective(self) -> ObjectiveSettings:
        """How raw scores become objective, constraints and fitness."""
        return ObjectiveSettings(
            constraint=self.constraint, terminal_weight=self.terminal_weight, has_obstacles=bool(self.obstacles),
            has_path=self.path is not None, penalty=self.penalty, path_penalty=self.path_penalty,
            path_tolerance=self.path_tolerance, clearance_margin=self.clearance_margin,
            final_tolerance=self.final_tolerance, rest_tolerance=self.rest_tolerance,
            cost_terms=tuple(_cost_term(ref) for ref in self.cost_terms),
        )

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
            if f.name in _INTERNAL or (f.name in ("cost_terms", "package_dirs") and not v) or (
                    f.name == "gravity" and v is None) or (f.name == "replay_tolerance" and v == _REPLAY_TOLERANCE):
                continue  # (defaults left out: the config of the paper's scenarios as before)
            if f.name == "obstacles":
                v = [o.to_dict() for o in v]
            elif f.name == "ga":
                v = dataclasses.asdict(v)
            elif f.name == "search":
                v = v.to_dict()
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
        unknown = sorted(set(d) - _FIELDS)
        if unknown:
            raise ScenarioError(f"unknown scenario keys {unknown}; allowed: {sorted(_FIELDS | {'ga', 'search'})}")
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
        top: dict[str, Any] = {}
        ga: dict[str, Any] = {}
        search: dict[str, Any] = {}
        valid = sorted((_FIELDS - {"name"}) | {f"ga.{k}" for k in GA_KEYS} | set(GA_KEYS)
                       | {f"search.{k}" for k in SEARCH_KEYS})
        for key, value in overrides.items():
            k = key[3:] if key.startswith("ga.") else key
            if key.startswith("search.") and key[7:] in SEARCH_KEYS:
                search[key[7:]] = tuple(value) if isinstance(value, list) else value
            elif k in GA_KEYS:
                ga[k] = value
            elif k in _FIELDS and k != "name" and not key.startswith("ga."):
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
_FIELDS = {f.name for f in dataclasses.fields(ScenarioConfig)} - {*_INTERNAL, "ga", "search"}


# ---------------------------------------------------------------------------------- runtime
#: The config fields each part of the runtime is built from (a part is reused by ``replace``
#: when these and the parts it is built on are unchanged).
_ARM_KEYS = ("robot_source", "passive", "package_dirs", "gravity", "robot_gravity")
#: A scenario's ``robot`` that names an example-robot-data robot (its loader finds the meshes).
ERD_PREFIX = "example-robot-data:"
#: The ``robot`` of a scenario made from an ``Arm`` object (``Scenario(robot=arm)``).
ARM_PREFIX = "arm:"
_CONTROLLER_KEYS = ("kp", "kv", "singular_tol", "singular_policy", "torque_limit")
_TASK_KEYS = ("x0", "goal", "weights", "T", "dt", "path", "obstacles")


def _same(a: ScenarioConfig | None, b: ScenarioConfig, keys: tuple[str, ...]) -> bool:
    return a is not None and all(getattr(a, k) == getattr(b, k) for k in keys)


@dataclass(frozen=True, eq=False)
class Runtime:
    """What a config builds: the arm, its PSCs, the scene (every obstacle; maybe none), the
    desired tip path ``(P, d)`` or None, the engines' ``Task``, and the engine (built on first
    use: the compiled kernel checks itself against Pinocchio when it is made).

    Scenarios made from one another by ``replace`` share what they can, the engine included
    (its caches give bit-identical scores). Engines are not thread-safe: a thread that scores
    on its own needs its own ``Scenario.from_config(config)``.
    """

    arm: Arm
    controllers: PSCFamily
    scene: Scene
    path_points: np.ndarray | None
    task: Task
    backend: str

    @cached_property
    def _engine(self) -> tuple[Engine, str]:
        return make_engine(self.task, self.backend)

    @property
    def engine(self) -> Engine:
        """The scoring engine the config's ``backend`` selects."""
        return self._engine[0]

    @property
    def engine_reason(self) -> str:
        """Why the compiled kernel is not used ("" when it is)."""
        return self._engine[1]

    @property
    def built_engine(self) -> Engine | None:
        """The engine if it has been built, else None (without building it)."""
        built = self.__dict__.get("_engine")
        return None if built is None else built[0]

    @cached_property
    def reference(self) -> PinocchioEngine:
        """The reference engine (pooled Pinocchio): the one every result is re-scored with (the
        scoring engine itself when that is the pooled Pinocchio one; the kernel is never built
        for it)."""
        built = self.built_engine
        if isinstance(built, PinocchioEngine) and built.pooled:
            return built
        return PinocchioEngine(self.task)

    @classmethod
    def build(cls, config: ScenarioConfig, previous: Scenario | None = None, arm: Arm | None = None) -> Runtime:
        """Build the runtime of ``config``, reusing the parts of ``previous`` it shares (or with
        this ``arm`` instead of loading ``config.robot``)."""
        old = previous.config if previous is not None else None
        prev = previous.runtime if previous is not None else None
        if arm is None:
            arm = prev.arm if prev is not None and _same(old, config, _ARM_KEYS) else _load_arm(config)
        elif config.gravity is not None and not np.array_equal(arm.gravity, gravity_vector(config.gravity)):
            raise ScenarioError(f"gravity = {config.gravity!r} differs from the Arm's own {arm.gravity.tolist()} "
                                "m/s²: give it when making the Arm (Arm.from_urdf(..., gravity=...))")
        same_arm = prev is not None and arm is prev.arm
        if prev is not None and same_arm and _same(old, config, _CONTROLLER_KEYS):
            controllers = prev.controllers
        else:
            limit = config.torque_limit
            controllers = partly_stable_controllers(
                arm, config.kp, config.kv, singular_tol=config.singular_tol, singular_policy=config.singular_policy,
                torque_limit=np.array(limit) if isinstance(limit, tuple) else limit,
            )
        if prev is not None and same_arm and controllers is prev.controllers and _same(
                old, config, _TASK_KEYS + ("backend",)):
            return prev
        n = arm.n
        for key in ("x0", "goal"):
            value = np.asarray(getattr(config, key), dtype=float)
            if value.shape != (2 * n,):
                raise ScenarioError(f"{key} has {value.size} entries; the {n}-joint arm needs 2n = {2 * n} ([q; v])")
            if not np.all(np.isfinite(value)):
                raise ScenarioError(f"{key} = {value.tolist()} contains NaN or inf")
        w = np.asarray(config.weights, dtype=float)
        if w.shape != (2 * n,) or np.any(w < 0) or not np.all(np.isfinite(w)):
            raise ScenarioError(f"weights = {list(config.weights)}: need 2n = {2 * n} finite values >= 0")
        scene = (prev.scene if prev is not None and same_arm and _same(old, config, ("obstacles",))
                 else Scene.build(arm, config.obstacles))
        path = _path_points(config, arm)
        task = Task(arm, controllers, np.asarray(config.x0, dtype=float), np.asarray(config.goal, dtype=float), w,
                    config.T, config.dt, scene if config.obstacles else None, path)
        return cls(arm, controllers, scene, path, task, config.backend)


def _load_arm(config: ScenarioConfig) -> Arm:
    """The arm ``config.robot`` names: an example-robot-data robot through its loader, an Arm
    object's URDF text, or a URDF file or shipped name (with the package and mesh folders)."""
    passive = list(config.passive) if config.passive is not None else None
    gravity = config.gravity if config.gravity is not None else config.robot_gravity
    try:
        if config.robot.startswith(ERD_PREFIX) and config.robot_file is None:
            return Arm.from_example_robot_data(config.robot[len(ERD_PREFIX):], passive=passive, gravity=gravity)
        if config.robot.startswith(ARM_PREFIX) and config.robot_file is None:
            if config.robot_urdf is None:
                raise ScenarioError(
                    f"robot = {config.robot!r} was an Arm object without a URDF (Arm.from_pinocchio): it "
                    "cannot be built again; change the scenario with replace() on the Scenario itself")
            return Arm.from_urdf(config.robot_urdf, passive=passive, package_dirs=config.package_dirs,
                                 gravity=gravity)
        dirs = None if config.package_dirs is None else [
            str(Path(config.base_dir) / d) if config.base_dir and not Path(d).is_absolute() else d
            for d in config.package_dirs]
        if config.robot_file is not None and config.mesh_dirs:  # a run's copy: where its meshes were
            dirs = [*(dirs or []), *config.mesh_dirs]
        return Arm.from_urdf(config.robot_source, passive=passive, package_dirs=dirs, gravity=gravity)
    except UnderactuatedError as exc:
        where = f" (relative paths are taken from {config.base_dir})" if config.base_dir else ""
        raise ScenarioError(f"robot = {config.robot!r}{where}: {exc}") from exc


def _path_points(config: ScenarioConfig, arm: Arm) -> np.ndarray | None:
    """The desired tip path ``(P, d)`` (plane coordinates for planar arms), m."""
    if config.path is None:
        return None
    if isinstance(config.path, str):  # "tip-line" (checked by the config)
        n = arm.n
        return arm.tip_position(np.stack([np.asarray(config.x0[:n]), np.asarray(config.goal[:n])]))
    d = 2 if arm.planar else 3
    if len({len(p) for p in config.path}) != 1:
        raise ScenarioError(f"path must be a list of >= 2 points of {d} coordinates (m), got {config.path!r}")
    pts = np.asarray(config.path, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] != d or not np.all(np.isfinite(pts)):
        raise ScenarioError(f"path must be a list of >= 2 points of {d} coordinates (m), got {config.path!r}")
    return pts


# ---------------------------------------------------------------------------------- scenario
@dataclass(frozen=True, eq=False, init=False)
class Scenario:
    """A planning or tracking task: its ``config`` and the ``runtime`` built from it.

    The settings read as attributes (``sc.T``, ``sc.segments``, ``sc.population``, ...) are the
    config's (``ga`` settings included). Make one with ``load_scenario``, with
    ``Scenario.from_config``, or in code::

        Scenario(robot=arm, x0=[0] * 6, goal=[1, 1, 1, 0, 0, 0], weights=[1e4] * 3 + [100] * 3,
                 obstacles=[Obstacle("circle", (0.5, 0.5), radius=0.06)], generations=100)

    ``robot`` is an ``Arm`` (any: generated, from a URDF, from example-robot-data) or what a
    scenario file's ``robot`` takes (a shipped name or a URDF path); the other keywords are the
    scenario file's keys (``docs/scenario-files.md``; ``ga.``/``search.`` settings by name or
    dotted), obstacles as ``Obstacle`` objects or mappings. Everything is checked here
    (``ScenarioError``). An ``Arm``'s URDF is saved with each run (``robot.urdf``), so its runs
    load anywhere.
    """

    config: ScenarioConfig
    runtime: Runtime

    def __init__(self, config: ScenarioConfig | None = None, runtime: Runtime | None = None, /,
                 **settings: Any) -> None:
        if config is not None:
            if settings or not isinstance(config, ScenarioConfig) or not (runtime is None or isinstance(
                    runtime, Runtime)):
                raise ScenarioError("Scenario(config[, runtime]) takes a ScenarioConfig, or give keywords only: "
                                    "Scenario(robot=..., x0=..., goal=..., weights=..., ...)")
            runtime = runtime if runtime is not None else Runtime.build(config)
        else:
            if runtime is not None:
                raise ScenarioError("a runtime needs its ScenarioConfig: Scenario(config, runtime)")
            config, runtime = _from_keywords(settings)
        object.__setattr__(self, "config", config)
        object.__setattr__(self, "runtime", runtime)

    @classmethod
    def from_config(cls, config: ScenarioConfig, previous: Scenario | None = None) -> Scenario:
        """The scenario of ``config`` (reusing the runtime parts of ``previous`` it shares)."""
        return cls(config, Runtime.build(config, previous))


    def __getattr__(self, name: str) -> Any:  # only for names that are not attributes
        if name.startswith("_") or name in ("config", "runtime"):
            raise AttributeError(name)
        if name in _FIELDS or name == "base_dir":
            return getattr(self.config, name)
        if name in GA_KEYS:
            return getattr(self.config.ga, name)
        if name == "search":
            return self.config.search
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __repr__(self) -> str:
        return f"Scenario({self.config.name!r}, robot={self.config.robot!r}, K={self.config.segments})"

    # ------------------------------------------------------------------ runtime parts
    arm = property(lambda self: self.runtime.arm, doc="the arm")
    controllers = property(lambda self: self.runtime.controllers, doc="its PSC family")
    scene = property(lambda self: self.runtime.scene, doc="link–obstacle scene (coal)")
    path_points = property(lambda self: self.runtime.path_points, doc="desired tip path (P, d), m, or None")
    task = property(lambda self: self.runtime.task, doc="what the engines simulate and measure")
    engine = property(lambda self: self.runtime.engine, doc="the scoring engine the backend selects")
    @cached_property
    def objective(self) -> ObjectiveSettings:
        """The objective settings (built once: every scored batch reads them)."""
        return self.config.objective

    @cached_property
    def space(self) -> SearchSpace:
        """The genes: K PSC indices and the real genes of ``config.search`` (``space``)."""
        return SearchSpace(self.task, self.config.search, self.config.segments)

    @property
    def backend_used(self) -> str:
        """The engine ``score`` runs: ``"compiled"`` or ``"pinocchio"`` (``backend="auto"`` picks
        the compiled kernel for revolute serial chains with capsule links and primitive obstacles)."""
        return self.runtime.engine.name

    @property
    def backend_reason(self) -> str:
        """Why the compiled kernel is not used ("" when it is)."""
        return self.runtime.engine_reason

    @property
    def n_steps(self) -> int:
        return self.task.N

    @property
    def n_psc(self) -> int:
        return len(self.controllers)

    # ------------------------------------------------------------------ scoring
    def check_genes(self, genes: Any) -> np.ndarray:
        """Validate ``genes (B, K)`` (or ``(K,)``) with K = ``segments``; return ``(B, K)`` int64."""
        return self.task.check_genes(self._shape(genes))

    def engine_for(self, engine: Engine | None = None) -> Engine:
        """``engine`` if it was built from this scenario's task, else the scenario's own."""
        if engine is None:
            return self.runtime.engine
        if engine.task is not self.task:
            raise ScenarioError("the engine was built for another task: build it from this scenario's .task")
        return engine

    def _shape(self, genes: Any) -> Any:
        g = np.asarray(genes)
        if g.ndim not in (1, 2) or g.shape[-1] != self.config.segments:
            raise ScenarioError(
                f"genes must be (B, K) with K = segments = {self.config.segments}, got shape {np.shape(genes)}"
            )
        return g

    def score(self, genes: Any, engine: Engine | None = None, reals: Any = None) -> Evaluation:
        """Every score of a population ``genes (B, K)`` (``objectives.Evaluation``), by the
        scenario's engine or ``engine`` (one built from ``self.task``), with the real genes
        ``reals (B, D)`` of ``space`` (required when the space has any, else None)."""
        g = self._shape(genes)
        chosen = self.engine_for(engine)
        schedule = self.schedule(reals, g.shape[0] if g.ndim == 2 else 1)
        # an engine without real genes may implement score(genes) alone (the contract before schedules)
        raw = chosen.score(g) if schedule is None else chosen.score(g, schedule)
        return evaluate(raw, self.objective)

    def schedule(self, reals: Any, rows: int | None = None) -> Any:
        """The ``task.Schedule`` of real genes ``(B, D)`` (or ``(D,)``), None without real genes;
        a ``ScenarioError`` if they are missing, superfluous or misshapen."""
        space = self.space
        if space.n_real == 0:
            if reals is not None and np.size(reals):
                raise ScenarioError("this scenario has no real genes (search.gains = 'fixed', search.durations = "
                                    "'equal'): pass reals=None")
            return None
        if reals is None:
            raise ScenarioError(f"this scenario has {space.n_real} real genes ({space.settings.gains} gains, "
                                f"{space.settings.durations} durations): pass reals (B, {space.n_real}) in [0, 1]")
        try:
            U = np.atleast_2d(np.asarray(reals, dtype=float))
        except (TypeError, ValueError) as exc:
            raise ScenarioError(f"reals must be numbers (B, {space.n_real}), got {reals!r:.80}") from exc
        if U.ndim != 2 or U.shape[1] != space.n_real or (rows and U.shape[0] not in (1, rows)):
            raise ScenarioError(f"reals must be (B, {space.n_real}) or ({space.n_real},), got shape {np.shape(reals)}")
        if not np.all((U >= 0) & (U <= 1)):
            raise ScenarioError("reals must be in [0, 1] (the normalised coordinates of space.SearchSpace)")
        return space.decode(U)

    def evaluate(self, genes: Any, reals: Any = None) -> np.ndarray:
        """Scalar fitness ``(B,)`` of ``genes (B, K)`` (and their real genes, if the space has
        any): lower is better; every feasible row scores below every infeasible one
        (``objectives.INFEASIBLE``)."""
        return self.score(genes, reals=reals).fitness

    def rollouts(self, genes: Any, kinematics: bool = False, reals: Any = None) -> BatchTrajectory:
        """Simulate ``genes (B, K)`` (with ``reals``) from x0 toward the goal with the reference
        engine."""
        g = self._shape(genes)
        return self.runtime.reference.rollouts(g, kinematics=kinematics,
                                               schedule=self.schedule(reals, g.shape[0] if g.ndim == 2 else 1))

    def trajectory(self, genes: Any, engine: Engine | None = None, reals: Any = None) -> Trajectory:
        """The full trajectory (with tip positions) of one sequence ``(K,)`` (and its real genes
        ``(D,)``), by the reference engine or ``engine``."""
        g = self._shape(genes)
        if g.ndim == 2 and g.shape[0] == 1:
            g = g[0]
        chosen = self.runtime.reference if engine is None else self.engine_for(engine)
        schedule = self.schedule(reals, 1)
        return chosen.trajectory(g) if schedule is None else chosen.trajectory(g, schedule)

    # ------------------------------------------------------------------ config
    def to_dict(self) -> dict[str, Any]:
        """The config as plain data (``ScenarioConfig.to_dict``)."""
        return self.config.to_dict()

    def replace(self, **overrides: Any) -> Scenario:
        """A scenario with some settings changed (``ScenarioConfig.replace``), reusing the
        runtime parts the changed settings do not touch."""
        return Scenario.from_config(self.config.replace(**overrides), previous=self)


def _from_keywords(settings: dict[str, Any]) -> tuple[ScenarioConfig, Runtime]:
    """``Scenario(robot=..., ...)``: the config and runtime of keyword settings (an ``Arm`` used as is)."""
    if "robot" not in settings:
        raise ScenarioError("Scenario(...) needs robot=: an Arm, a shipped robot name or a URDF file")
    robot = settings.pop("robot")
    name = settings.pop("name", "custom")
    arm = robot if isinstance(robot, Arm) else None
    if arm is not None:
        if "passive" in settings:
            raise ScenarioError("passive= comes from the Arm itself: give it when making the Arm")
        settings["passive"] = [arm.joint_names[i] for i in arm.passive]
        if arm.package_dirs and "package_dirs" not in settings:
            settings["package_dirs"] = list(arm.package_dirs)
        robot = f"{ARM_PREFIX}{arm.name}"  # never a shipped name or a file: the Arm's URDF text is kept
    elif not isinstance(robot, (str, Path)):
        raise ScenarioError(f"robot = {robot!r}: an Arm, a shipped robot name or a URDF file path")
    top = {k: v for k, v in settings.items() if k in _FIELDS}
    for key in ("x0", "goal", "weights"):
        if key not in top:
            raise ScenarioError(f"{key}= is required: a list of 2n numbers ([q; v])")
    try:
        config = ScenarioConfig(name=name, robot=str(robot), **{k: top[k] for k in ("x0", "goal", "weights")})
    except TypeError as exc:  # pragma: no cover - the three are always given
        raise ScenarioError(str(exc)) from exc
    rest = {k: v for k, v in settings.items() if k not in ("x0", "goal", "weights")}
    config = config.replace(**rest) if rest else config
    if arm is None:
        return config, Runtime.build(config)
    config = dataclasses.replace(config, robot_urdf=arm.urdf or None, robot_gravity=tuple(arm.gravity.tolist()))
    return config, Runtime.build(config, arm=arm)

def parse_overrides(items: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """``["key=value", ...]`` (the CLI's ``--set``) as overrides for ``load_scenario``: each
    value is read as a TOML value (``segments=20``, ``kp=[4, 8, 14]``, ``backend="pinocchio"``),
    or taken as a bare string if it is not one."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError(f"--set {item!r}: expected key=value (e.g. --set segments=20)")
        try:
            out[key.strip()] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = value  # a bare string
    return out


def load_scenario(name_or_path: str | Path, **overrides: Any) -> Scenario:
    """Load a built-in scenario by name (``builtin_names()``) or a TOML file; apply overrides.

    Overrides use the field names (``segments=8``, ``generations=5``; ``ga.population`` is
    accepted too). Unknown names raise ``UnknownName`` listing the valid ones.
    """
    text = str(name_or_path)
    if text in builtin_names():
        raw = (resources.files("underactuated") / "scenarios" / f"{text}.toml").read_text()
        name, base_dir = text, None
    else:
        path = Path(text)
        if not (path.suffix == ".toml" or path.exists()):
            raise UnknownName("scenario", text, builtin_names())
        if not path.is_file():
            raise ScenarioError(f"scenario file {text!r} does not exist; built-in names: {', '.join(builtin_names())}")
        try:
            raw = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"scenario file {text!r} cannot be read as UTF-8 text: {exc}") from exc
        name, base_dir = path.stem, str(path.resolve().parent)
    try:
        data = tomllib.loads(raw)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {text!r} is not valid TOML: {exc}") from exc
    data.setdefault("name", name)
    try:
        config = ScenarioConfig.from_dict(data, base_dir)
    except ScenarioError as exc:
        raise ScenarioError(f"scenario {text!r}: {exc}") from exc
    if overrides:
        config = config.replace(**overrides)
    return Scenario.from_config(config)
