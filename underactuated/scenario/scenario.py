"""``Scenario``: a scenario's config and the runtime built from it, as one object that scores,
simulates and changes its settings; made from a config, from keywords, or by ``files.load_scenario``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .._repr import html_table
from ..exceptions import ScenarioError
from ..robot.collision import Obstacle
from ..robot.model import Arm
from ..sim.engines import Engine
from ..sim.objectives import Evaluation, ObjectiveSettings, evaluate
from ..sim.simulate import BatchTrajectory, Trajectory
from .config import SCENARIO_KEYS, ScenarioConfig
from .limits import LimitsTable
from .runtime import ARM_PREFIX, Runtime
from .space import SearchSettings, SearchSpace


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
    load anywhere (an ``Arm.from_pinocchio`` arm's is written from its model; one that no URDF
    can hold is refused here, with the reason).
    """

    config: ScenarioConfig
    runtime: Runtime

    def __init__(
        self, config: ScenarioConfig | None = None, runtime: Runtime | None = None, /, **settings: Any
    ) -> None:
        if config is not None:
            if (
                settings
                or not isinstance(config, ScenarioConfig)
                or not (runtime is None or isinstance(runtime, Runtime))
            ):
                raise ScenarioError(
                    "Scenario(config[, runtime]) takes a ScenarioConfig, or give keywords only: "
                    "Scenario(robot=..., x0=..., goal=..., weights=..., ...)"
                )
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

    # ------------------------------------------------------------------ settings (the config's, read-only)
    @property
    def name(self) -> str:
        """The scenario's name (a built-in's or its TOML file's stem unless set)."""
        return self.config.name

    @property
    def robot(self) -> str:
        """The robot as given: a shipped name, a URDF path or text, ``arm:``/``example-robot-data:``."""
        return self.config.robot

    @property
    def x0(self) -> tuple[float, ...]:
        """The initial state [q; v] (2n,), rad, rad/s."""
        return self.config.x0

    @property
    def goal(self) -> tuple[float, ...]:
        """The goal state [q; v] (2n,), rad, rad/s."""
        return self.config.goal

    @property
    def weights(self) -> tuple[float, ...]:
        """The weights W (2n,) of the error e_Nᵀ W e_N."""
        return self.config.weights

    @property
    def passive(self) -> tuple[str | int, ...] | None:
        """The passive joints, names or 0-based indices (None: the URDF's)."""
        return self.config.passive

    @property
    def kp(self) -> tuple[float, ...] | None:
        """The proportional gains (None: ``default_gains``)."""
        return self.config.kp

    @property
    def kv(self) -> tuple[float, ...] | None:
        """The derivative gains (None: ``default_gains``)."""
        return self.config.kv

    @property
    def T(self) -> float:
        """The horizon, s."""
        return self.config.T

    @property
    def dt(self) -> float:
        """The RK4 time step, s."""
        return self.config.dt

    @property
    def segments(self) -> int:
        """The number K of segments (integer genes of a sequence)."""
        return self.config.segments

    @property
    def terminal_weight(self) -> float:
        """The weight of the terminal term added to the objective (0: the paper's)."""
        return self.config.terminal_weight

    @property
    def constraint(self) -> str:
        """The constraint handling: ``"feasibility"`` or ``"penalty"``."""
        return self.config.constraint

    @property
    def penalty(self) -> float:
        """The clearance penalty λ of eq. (12)."""
        return self.config.penalty

    @property
    def path_penalty(self) -> float:
        """The path penalty λ₁ of eq. (13)."""
        return self.config.path_penalty

    @property
    def path_tolerance(self) -> float:
        """The path tolerance ε, m."""
        return self.config.path_tolerance

    @property
    def clearance_margin(self) -> float:
        """The clearance required from the obstacles, m (feasibility mode)."""
        return self.config.clearance_margin

    @property
    def final_tolerance(self) -> float | None:
        """The largest |q(T) − q_goal| allowed, rad (None: no such constraint)."""
        return self.config.final_tolerance

    @property
    def rest_tolerance(self) -> float | None:
        """The largest |q̇(T)| allowed, rad/s (None: no such constraint)."""
        return self.config.rest_tolerance

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles."""
        return self.config.obstacles

    @property
    def path(self) -> str | tuple[tuple[float, ...], ...] | None:
        """The desired tip path as given: ``"tip-line"``, points, or None."""
        return self.config.path

    @property
    def singular_policy(self) -> str:
        """What a singular PSC does (``controllers.SINGULAR_POLICIES``)."""
        return self.config.singular_policy

    @property
    def singular_tol(self) -> float:
        """The tolerance below which a PSC is singular."""
        return self.config.singular_tol

    @property
    def torque_limit(self) -> tuple[float, ...] | str | None:
        """The torque limits as given (None: none)."""
        return self.config.torque_limit

    @property
    def limits(self) -> str | LimitsTable | None:
        """The joint limits enforced, as given (None: none; ``"urdf"``; a ``limits.LimitsTable``);
        ``task.limits`` holds them per joint."""
        return self.config.limits

    @property
    def gravity(self) -> float | tuple[float, ...] | None:
        """The gravity as given, m/s² (None: what the robot declares)."""
        return self.config.gravity

    @property
    def replay_tolerance(self) -> float:
        """The largest difference of final joint angles between the plan and its replay, rad."""
        return self.config.replay_tolerance

    @property
    def backend(self) -> str:
        """The backend asked for: ``"auto"``, ``"pinocchio"`` or ``"compiled"``."""
        return self.config.backend

    @property
    def seed(self) -> int:
        """The scenario's seed."""
        return self.config.seed

    @property
    def description(self) -> str:
        """The scenario's description."""
        return self.config.description

    @property
    def cost_terms(self) -> tuple[str | Callable[[Any], Any], ...]:
        """The terms added to the objective: ``"module:function"`` references, and callables
        that live only in this process (``ScenarioConfig.in_process_terms``)."""
        return self.config.cost_terms

    @property
    def package_dirs(self) -> tuple[str, ...] | None:
        """The folders for ``package://`` meshes (None: the URDF's and parents)."""
        return self.config.package_dirs

    @property
    def base_dir(self) -> str | None:
        """The folder of the TOML file (relative robot paths resolve against it)."""
        return self.config.base_dir

    @property
    def population(self) -> int:
        """The GA's population size."""
        return self.config.ga.population

    @property
    def generations(self) -> int:
        """The GA's number of generations."""
        return self.config.ga.generations

    @property
    def mutation(self) -> float | None:
        """The GA's per-gene mutation probability (None: 1/K)."""
        return self.config.ga.mutation

    @property
    def crossover(self) -> float:
        """The GA's crossover probability."""
        return self.config.ga.crossover

    @property
    def checkpoint_every(self) -> int:
        """The checkpoint period, generations."""
        return self.config.ga.checkpoint_every

    @property
    def search(self) -> SearchSettings:
        """The ``[search]`` table (``space.SearchSettings``)."""
        return self.config.search

    def __repr__(self) -> str:
        return f"Scenario({self.config.name!r}, robot={self.config.robot!r}, K={self.config.segments})"

    def _repr_html_(self) -> str:
        c = self.config
        rows = {
            "robot": c.robot,
            "passive joints": tuple(self.arm.joint_names[i] for i in self.arm.passive),
            "T, dt, K": f"{c.T:g} s, {c.dt:g} s, {c.segments}",
            "PSCs": self.n_psc,
            "obstacles": len(c.obstacles),
            "tip path": "yes" if c.path is not None else "no",
            "constraint": c.constraint,
            "GA": f"population {c.ga.population} x {c.ga.generations} generations",
            "stages": " -> ".join(c.search.stages),
        }
        return html_table(repr(self), rows)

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
                raise ScenarioError(
                    "this scenario has no real genes (search.gains = 'fixed', search.durations = "
                    "'equal'): pass reals=None"
                )
            return None
        if reals is None:
            raise ScenarioError(
                f"this scenario has {space.n_real} real genes ({space.settings.gains} gains, "
                f"{space.settings.durations} durations): pass reals (B, {space.n_real}) in [0, 1]"
            )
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
        return self.runtime.reference.rollouts(
            g, kinematics=kinematics, schedule=self.schedule(reals, g.shape[0] if g.ndim == 2 else 1)
        )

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
        if not arm.urdf:  # now, not after a search: a run must save, load and polish
            raise ScenarioError(
                f"robot: the Arm {arm.name!r} has no URDF, so its runs could not be saved, loaded or "
                f"polished: {arm.urdf_error or 'it was made without one'}"
            )
        if "passive" in settings:
            raise ScenarioError("passive= comes from the Arm itself: give it when making the Arm")
        settings["passive"] = [arm.joint_names[i] for i in arm.passive]
        if arm.package_dirs and "package_dirs" not in settings:
            settings["package_dirs"] = list(arm.package_dirs)
        robot = f"{ARM_PREFIX}{arm.name}"  # never a shipped name or a file: the Arm's URDF text is kept
    elif not isinstance(robot, (str, Path)):
        raise ScenarioError(f"robot = {robot!r}: an Arm, a shipped robot name or a URDF file path")
    top = {k: v for k, v in settings.items() if k in SCENARIO_KEYS}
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
