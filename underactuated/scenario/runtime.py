"""What a scenario's config builds once: ``Runtime`` (the arm, its PSCs, the obstacle scene, the
tip path, the engines' ``Task`` and, lazily, the engine), with the loading of the arm a config
names and its desired tip path; ``make_engine``, the choice between the compiled kernel and the
Pinocchio reference engine.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Protocol

import numpy as np

from .._repr import record_repr
from ..exceptions import FastPathUnavailable, ScenarioError, UnderactuatedError
from ..robot.collision import Scene
from ..robot.model import Arm, gravity_vector
from ..sim.controllers import PSCFamily, partly_stable_controllers
from ..sim.engines import BACKENDS, Engine, PinocchioEngine
from ..sim.task import Task
from .config import ScenarioConfig
from .limits import resolve_limits

#: The config fields each part of the runtime is built from (a part is reused by ``replace``
#: when these and the parts it is built on are unchanged).
_ARM_KEYS = ("robot_source", "passive", "package_dirs", "gravity", "robot_gravity")
#: A scenario's ``robot`` that names an example-robot-data robot (its loader finds the meshes).
ERD_PREFIX = "example-robot-data:"
#: The ``robot`` of a scenario made from an ``Arm`` object (``Scenario(robot=arm)``).
ARM_PREFIX = "arm:"
_CONTROLLER_KEYS = ("kp", "kv", "singular_tol", "singular_policy", "torque_limit")
_TASK_KEYS = ("x0", "goal", "weights", "T", "dt", "path", "obstacles", "limits")
#: Why ``make_engine`` does not take the compiled kernel for a task with joint limits.
NO_KERNEL_LIMITS = "the compiled kernel does not model joint limits"


def make_engine(task: Task, backend: str = "auto") -> tuple[Engine, str]:
    """The engine for ``backend`` and the reason the compiled kernel is not used ("" if it is).

    Raises:
        ScenarioError: ``backend`` is unknown, or ``"compiled"`` was asked for and the kernel
            cannot model the task (the reason is in the message).
    """
    if backend not in BACKENDS:
        raise ScenarioError(f"backend = {backend!r}; allowed: {', '.join(BACKENDS)}")
    if backend == "pinocchio":
        return PinocchioEngine(task), "backend = 'pinocchio' was asked for"
    if task.limits is not None:  # the kernel does not measure them (and is not changed to)
        if backend == "compiled":
            raise ScenarioError(f"backend = 'compiled' is not available: {NO_KERNEL_LIMITS} (limits is set)")
        return PinocchioEngine(task), NO_KERNEL_LIMITS
    from ..kernel import CompiledEngine  # lazily: numba loads only when a scenario scores

    try:
        return CompiledEngine(task), ""
    except FastPathUnavailable as exc:
        if backend == "compiled":
            raise ScenarioError(f"backend = 'compiled' is not available: {exc.reason}") from exc
        return PinocchioEngine(task), exc.reason


def _same(a: ScenarioConfig | None, b: ScenarioConfig, keys: tuple[str, ...]) -> bool:
    return a is not None and all(getattr(a, k) == getattr(b, k) for k in keys)


class _Built(Protocol):
    """What ``Runtime.build`` reuses the parts of: a config and the runtime built from it (a
    ``scenario.Scenario``)."""

    @property
    def config(self) -> ScenarioConfig: ...

    @property
    def runtime(self) -> Runtime: ...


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

    def __repr__(self) -> str:
        return record_repr(
            "Runtime",
            arm=self.arm.name,
            psc=len(self.controllers),
            obstacles=len(self.scene.obstacles),
            path=self.path_points is not None,
            backend=self.backend,
        )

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
    def build(cls, config: ScenarioConfig, previous: _Built | None = None, arm: Arm | None = None) -> Runtime:
        """Build the runtime of ``config``, reusing the parts of ``previous`` it shares (or with
        this ``arm`` instead of loading ``config.robot``)."""
        old = previous.config if previous is not None else None
        prev = previous.runtime if previous is not None else None
        if arm is None:
            arm = prev.arm if prev is not None and _same(old, config, _ARM_KEYS) else _load_arm(config)
        elif config.gravity is not None and not np.array_equal(arm.gravity, gravity_vector(config.gravity)):
            raise ScenarioError(
                f"gravity = {config.gravity!r} differs from the Arm's own {arm.gravity.tolist()} "
                "m/s²: give it when making the Arm (Arm.from_urdf(..., gravity=...))"
            )
        same_arm = prev is not None and arm is prev.arm
        if prev is not None and same_arm and _same(old, config, _CONTROLLER_KEYS):
            controllers = prev.controllers
        else:
            limit = config.torque_limit
            controllers = partly_stable_controllers(
                arm,
                config.kp,
                config.kv,
                singular_tol=config.singular_tol,
                singular_policy=config.singular_policy,
                torque_limit=np.array(limit) if isinstance(limit, tuple) else limit,
            )
        if (
            prev is not None
            and same_arm
            and controllers is prev.controllers
            and _same(old, config, _TASK_KEYS + ("backend",))
        ):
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
        scene = (
            prev.scene
            if prev is not None and same_arm and _same(old, config, ("obstacles",))
            else Scene.build(arm, config.obstacles)
        )
        path = _path_points(config, arm)
        limits = resolve_limits(config.limits, arm, config.x0, config.goal)
        task = Task(
            arm,
            controllers,
            np.asarray(config.x0, dtype=float),
            np.asarray(config.goal, dtype=float),
            w,
            config.T,
            config.dt,
            scene if config.obstacles else None,
            path,
            limits,
        )
        return cls(arm, controllers, scene, path, task, config.backend)


def _load_arm(config: ScenarioConfig) -> Arm:
    """The arm ``config.robot`` names: an example-robot-data robot through its loader, an Arm
    object's URDF text, or a URDF file or shipped name (with the package and mesh folders)."""
    passive = list(config.passive) if config.passive is not None else None
    gravity = config.gravity if config.gravity is not None else config.robot_gravity
    try:
        if config.robot.startswith(ERD_PREFIX) and config.robot_file is None:
            return Arm.from_example_robot_data(config.robot[len(ERD_PREFIX) :], passive=passive, gravity=gravity)
        if config.robot.startswith(ARM_PREFIX) and config.robot_file is None:
            if config.robot_urdf is None:
                raise ScenarioError(
                    f"robot = {config.robot!r} names an Arm object given to Scenario(robot=arm), and its "
                    "URDF is not here: give the Arm itself, a URDF file or a shipped robot name"
                )
            return Arm.from_urdf(config.robot_urdf, passive=passive, package_dirs=config.package_dirs, gravity=gravity)
        dirs = (
            None
            if config.package_dirs is None
            else [
                str(Path(config.base_dir) / d) if config.base_dir and not Path(d).is_absolute() else d
                for d in config.package_dirs
            ]
        )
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
