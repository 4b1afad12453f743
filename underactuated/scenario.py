"""Scenarios: an arm, a task and GA settings, from a TOML file; ``evaluate`` scores genes.

A scenario TOML holds (defaults in brackets): ``robot`` (shipped name or URDF path, relative
to the file), ``passive`` [from the URDF], ``kp``, ``kv`` [``default_gains``], ``x0``, ``goal``
((2n,) [q; v], rad, rad/s), ``T`` [10 s], ``dt`` [0.01 s], ``segments`` K [50], ``weights``
W (2n,), ``terminal_weight`` [0], ``constraint`` ["feasibility" | "penalty"], ``penalty`` λ
[4000], ``path_penalty`` λ₁ [800], ``path_tolerance`` ε [0.019 m], ``clearance_margin`` [0 m],
``final_tolerance`` [none; rad, a constraint on max |q(T) − q_goal|],
``[[obstacles]]`` (see ``collision.Obstacle``), ``path`` (``"tip-line"`` or a list of points),
``singular_policy`` ["infeasible"], ``singular_tol`` [1e-2], ``torque_limit`` [none],
``backend`` ["auto"], ``seed`` [0], and a ``[ga]`` table: ``population`` [100],
``generations`` [300], ``mutation`` (per-gene probability) [1/K], ``crossover`` (probability)
[0.9], ``checkpoint_every`` [10].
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
import tomllib

from .collision import Obstacle, Scene, path_deviation
from .controllers import PSCFamily, partly_stable_controllers
from .exceptions import ScenarioError, UnderactuatedError, UnknownName
from .model import Arm
from .objectives import CONSTRAINTS, Evaluation, combine, state_cost
from .simulate import BatchTrajectory, Trajectory, check_inputs, simulate_batch, time_grid

BACKENDS = ("auto", "pinocchio", "compiled")
#: Settings that must be finite numbers (TOML integers are taken as floats).
_FLOAT_KEYS = ("T", "dt", "terminal_weight", "penalty", "path_penalty", "path_tolerance", "clearance_margin",
               "singular_tol", "crossover")
_GA_KEYS = ("population", "generations", "mutation", "crossover", "checkpoint_every")


def builtin_names() -> list[str]:
    """Names of the built-in scenarios."""
    folder = resources.files("underactuated") / "scenarios"
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


@dataclass(frozen=True, eq=False)
class Scenario:
    """A planning or tracking task; see the module doc for the fields and units."""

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
    obstacles: tuple[Obstacle, ...] = ()
    path: str | tuple[tuple[float, ...], ...] | None = None
    singular_policy: str = "infeasible"
    singular_tol: float = 1e-2
    torque_limit: tuple[float, ...] | str | None = None
    backend: str = "auto"
    seed: int = 0
    population: int = 100
    generations: int = 300
    mutation: float | None = None
    crossover: float = 0.9
    checkpoint_every: int = 10
    description: str = ""
    base_dir: str | None = field(default=None, repr=False)

    # ------------------------------------------------------------------ validation
    def __post_init__(self) -> None:
        for key in _FLOAT_KEYS:
            value = getattr(self, key)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                raise ScenarioError(f"{key} = {value!r}: must be a finite number")
        time_grid(self.T, self.dt)
        for key in ("segments", "population", "generations", "checkpoint_every", "seed"):
            value = getattr(self, key)
            if not isinstance(value, int) or isinstance(value, bool) or value < (0 if key == "seed" else 1):
                raise ScenarioError(f"{key} = {value!r}: must be an integer >= {0 if key == 'seed' else 1}")
        if self.population < 2:
            raise ScenarioError(f"population = {self.population}: must be >= 2")
        if self.constraint not in CONSTRAINTS:
            raise ScenarioError(f"constraint = {self.constraint!r}; allowed: {', '.join(CONSTRAINTS)}")
        if self.backend not in BACKENDS:
            raise ScenarioError(f"backend = {self.backend!r}; allowed: {', '.join(BACKENDS)}")
        for key in ("terminal_weight", "penalty", "path_penalty", "path_tolerance"):
            if getattr(self, key) < 0:
                raise ScenarioError(f"{key} = {getattr(self, key)}: must be >= 0")
        if self.final_tolerance is not None and not (
            isinstance(self.final_tolerance, (int, float)) and math.isfinite(self.final_tolerance)
            and self.final_tolerance > 0
        ):
            raise ScenarioError(f"final_tolerance = {self.final_tolerance!r}: must be > 0 rad (or absent)")
        if self.mutation is not None and not 0 < self.mutation <= 1:
            raise ScenarioError(f"mutation = {self.mutation}: a per-gene probability in (0, 1]")
        if not 0 <= self.crossover <= 1:
            raise ScenarioError(f"crossover = {self.crossover}: a probability in [0, 1]")
        if self.segments > round(self.T / self.dt):
            raise ScenarioError(f"segments = {self.segments} exceed the {round(self.T / self.dt)} time steps")
        n = self.arm.n
        for key in ("x0", "goal"):
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != (2 * n,):
                raise ScenarioError(f"{key} has {value.size} entries; the {n}-joint arm needs 2n = {2 * n} ([q; v])")
            if not np.all(np.isfinite(value)):
                raise ScenarioError(f"{key} = {value.tolist()} contains NaN or inf")
        w = np.asarray(self.weights, dtype=float)
        if w.shape != (2 * n,) or np.any(w < 0) or not np.all(np.isfinite(w)):
            raise ScenarioError(f"weights = {list(self.weights)}: need 2n = {2 * n} finite values >= 0")
        if self.path is not None:
            _ = self.path_points  # validates
        _ = self.controllers  # validates gains and policy

    # ------------------------------------------------------------------ derived objects
    @cached_property
    def arm(self) -> Arm:
        from ._resources import robot_names

        source: str | Path = self.robot
        if self.robot not in robot_names():
            p = Path(self.robot)
            if not p.is_absolute() and self.base_dir:
                p = Path(self.base_dir) / p
            source = p
        try:
            return Arm.from_urdf(source, passive=list(self.passive) if self.passive is not None else None)
        except UnderactuatedError as exc:
            raise ScenarioError(f"robot = {self.robot!r}: {exc}") from exc

    @cached_property
    def controllers(self) -> PSCFamily:
        return partly_stable_controllers(
            self.arm,
            self.kp,
            self.kv,
            singular_tol=self.singular_tol,
            singular_policy=self.singular_policy,
            torque_limit=self.torque_limit if not isinstance(self.torque_limit, tuple) else np.array(self.torque_limit),
        )

    @cached_property
    def scene(self) -> Scene:
        return Scene.build(self.arm, self.obstacles)

    @cached_property
    def path_points(self) -> np.ndarray | None:
        """The desired tip path ``(P, d)`` (plane coordinates for planar arms), m."""
        if self.path is None:
            return None
        n = self.arm.n
        if isinstance(self.path, str):
            if self.path != "tip-line":
                raise ScenarioError(f"path = {self.path!r}; allowed: 'tip-line' or a list of 2-D/3-D points")
            q = np.stack([np.asarray(self.x0[:n]), np.asarray(self.goal[:n])])
            return self.arm.tip_position(q)
        pts = np.asarray(self.path, dtype=float)
        d = 2 if self.arm.planar else 3
        if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] != d or not np.all(np.isfinite(pts)):
            raise ScenarioError(f"path must be a list of >= 2 points of {d} coordinates (m), got {self.path!r}")
        return pts

    @cached_property
    def _compiled(self):
        """(backend name, CompiledBackend or None, reason the compiled path is not used)."""
        if self.backend == "pinocchio":
            return "pinocchio", None, "backend = 'pinocchio' was asked for"
        from .fast import CompiledBackend, FastPathUnavailable

        try:
            return "compiled", CompiledBackend.from_scenario(self), ""
        except FastPathUnavailable as exc:
            if self.backend == "compiled":
                raise ScenarioError(f"backend = 'compiled' is not available: {exc.reason}") from exc
            return "pinocchio", None, exc.reason

    @property
    def backend_used(self) -> str:
        """``"compiled"`` or ``"pinocchio"``: what ``score`` runs (``backend="auto"`` picks the
        compiled kernel for planar revolute chains with primitive obstacles)."""
        return self._compiled[0]

    @property
    def backend_reason(self) -> str:
        """Why the compiled kernel is not used ("" when it is)."""
        return self._compiled[2]

    @property
    def n_steps(self) -> int:
        return time_grid(self.T, self.dt)

    @property
    def n_psc(self) -> int:
        return len(self.controllers)

    # ------------------------------------------------------------------ scoring
    def rollouts(self, genes: np.ndarray, kinematics: bool = False) -> BatchTrajectory:
        """Simulate ``genes (B, K)`` from x0 toward the goal."""
        return simulate_batch(
            self.arm, self.controllers, genes, self.x0, self.goal, self.T, self.dt, kinematics=kinematics
        )

    def check_genes(self, genes: Any) -> np.ndarray:
        g = np.asarray(genes)
        if g.ndim == 1:
            g = g[None, :]
        if g.ndim != 2 or g.shape[1] != self.segments:
            raise ScenarioError(
                f"genes must be (B, K) with K = segments = {self.segments}, got shape {np.shape(genes)}"
            )
        g, _, _ = check_inputs(self.arm, self.controllers, g, np.asarray(self.x0), np.asarray(self.goal), self.n_steps)
        return g

    def score(self, genes: Any) -> Evaluation:
        """Every score of a population ``genes (B, K)`` (``objectives.Evaluation``)."""
        g = self.check_genes(genes)
        fast = self._compiled[1]
        if fast is None:
            return self.score_trajectories(self.rollouts(g))
        raw = fast.score_raw(g)
        return self._combine(raw["E"], raw["terminal"], raw["clearance"], raw["deviation"], raw["final_error"],
                             raw["failed"], raw["diverged"])

    def score_trajectories(self, bt: BatchTrajectory) -> Evaluation:
        n = self.arm.n
        goal = np.asarray(self.goal, dtype=float)
        E, terminal = state_cost(bt.q, bt.v, goal, np.asarray(self.weights, dtype=float))
        B = bt.q.shape[0]
        flat = bt.q.reshape(-1, n)
        clearance = self.scene.clearance(flat).reshape(B, -1).min(axis=1) if self.obstacles else np.full(B, np.inf)
        if self.path_points is not None:
            tip = bt.tip if bt.tip is not None else self.arm.tip_position(flat).reshape(B, bt.q.shape[1], -1)
            deviation = path_deviation(tip, self.path_points).max(axis=1)
        else:
            deviation = np.zeros(B)
        final_error = np.abs(bt.q[:, -1] - goal[:n]).max(axis=1)
        return self._combine(E, terminal, clearance, deviation, final_error, bt.diverged | bt.singular, bt.diverged)

    def _combine(self, E, terminal, clearance, deviation, final_error, failed, diverged) -> Evaluation:
        return combine(
            E, terminal, clearance, deviation, final_error, failed, diverged,
            constraint=self.constraint,
            terminal_weight=self.terminal_weight,
            has_obstacles=bool(self.obstacles),
            has_path=self.path_points is not None,
            penalty=self.penalty,
            path_penalty=self.path_penalty,
            path_tolerance=self.path_tolerance,
            clearance_margin=self.clearance_margin,
            final_tolerance=self.final_tolerance,
        )

    def evaluate(self, genes: Any) -> np.ndarray:
        """Scalar fitness ``(B,)`` of ``genes (B, K)``: lower is better; every feasible
        sequence scores below every infeasible one (``objectives.INFEASIBLE``)."""
        return self.score(genes).fitness

    def trajectory(self, genes: Any) -> Trajectory:
        """The full trajectory (with tip positions) of one sequence ``(K,)``."""
        return self.rollouts(self.check_genes(genes), kinematics=True)[0]

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name == "base_dir":
                continue
            v = getattr(self, f.name)
            if f.name == "obstacles":
                v = [o.to_dict() for o in v]
            elif isinstance(v, tuple):
                v = [list(x) if isinstance(x, tuple) else x for x in v]
            elif f.name == "robot" and self.base_dir and not Path(v).is_absolute():
                from ._resources import robot_names

                if v not in robot_names():  # a file next to the TOML: keep it findable
                    v = str(Path(self.base_dir) / v)
            out[f.name] = v
        return out

    def replace(self, **overrides: Any) -> Scenario:
        return _build(self.to_dict() | _normalise_overrides(overrides, self.to_dict()), self.base_dir)


def _normalise_overrides(overrides: Mapping[str, Any], current: Mapping[str, Any]) -> dict[str, Any]:
    out = {}
    valid = [k for k in current if k != "name"] + [f"ga.{k}" for k in _GA_KEYS]
    for key, value in overrides.items():
        k = key[3:] if key.startswith("ga.") and key[3:] in _GA_KEYS else key
        if k not in current or k == "name":
            raise UnknownName("scenario setting", key, valid)
        out[k] = value
    return out


def _build(data: Mapping[str, Any], base_dir: str | None) -> Scenario:
    d = dict(data)
    d["obstacles"] = tuple(o if isinstance(o, Obstacle) else Obstacle.from_dict(o) for o in d.get("obstacles", ()))
    for key in ("x0", "goal", "weights", "kp", "kv", "passive"):
        if d.get(key) is not None:
            if np.isscalar(d[key]) and key != "passive":
                raise ScenarioError(f"{key} must be a list, got {d[key]!r}")
            d[key] = tuple(d[key]) if not isinstance(d[key], str) else (d[key],)
    if isinstance(d.get("torque_limit"), list):
        d["torque_limit"] = tuple(d["torque_limit"])
    if isinstance(d.get("path"), list):
        d["path"] = tuple(tuple(p) if isinstance(p, (list, tuple)) else p for p in d["path"])
    for key in _FLOAT_KEYS:
        if isinstance(d.get(key), int) and not isinstance(d.get(key), bool):
            d[key] = float(d[key])
    if isinstance(d.get("final_tolerance"), int) and not isinstance(d.get("final_tolerance"), bool):
        d["final_tolerance"] = float(d["final_tolerance"])
    if isinstance(d.get("mutation"), int) and not isinstance(d.get("mutation"), bool):
        d["mutation"] = float(d["mutation"])
    return Scenario(**d, base_dir=base_dir)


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
        raw, name, base_dir = path.read_text(), path.stem, str(path.resolve().parent)
    try:
        data = tomllib.loads(raw)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {text!r} is not valid TOML: {exc}") from exc
    ga = data.pop("ga", {})
    unknown_ga = sorted(set(ga) - set(_GA_KEYS))
    if unknown_ga:
        raise ScenarioError(f"unknown [ga] keys {unknown_ga}; allowed: {list(_GA_KEYS)}")
    data.update(ga)
    data.setdefault("name", name)
    fields = {f.name for f in dataclasses.fields(Scenario)} - {"base_dir"}
    unknown = sorted(set(data) - fields)
    if unknown:
        raise ScenarioError(f"unknown scenario keys {unknown} in {text!r}; allowed: {sorted(fields)}")
    for key in ("robot", "x0", "goal", "weights"):
        if key not in data:
            raise ScenarioError(f"scenario {text!r} is missing {key!r}")
    scenario = _build(data, base_dir)
    return scenario.replace(**overrides) if overrides else scenario
