"""The parts of a run's ``result.json`` known before its search: the robot record (``robot_record``),
the encoding that refuses what JSON cannot hold (``encode``), the checks ``runner.run_into`` makes
before any rollout so that saving cannot fail after the search (``check_recordable``), and the
arm of a saved run built again and checked against its record (``scenario_of``)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path
from typing import Any

from .exceptions import UnderactuatedError
from .scenario import ERD_PREFIX, Scenario, ScenarioConfig
from .versions import erd_version, versions


def _loader(robot: str) -> dict[str, Any]:
    """The loader of an ecosystem robot (``scenario.ERD_PREFIX``) with its version, else nothing."""
    if not robot.startswith(ERD_PREFIX):
        return {}
    return {"loader": {"name": "example-robot-data", "robot": robot[len(ERD_PREFIX) :], "version": erd_version()}}


def robot_record(scenario: Scenario) -> dict[str, Any]:
    """``result.json["robot"]``: the source as written, the SHA-256 of the URDF (the run's
    ``robot.urdf``), where its meshes were found, the loader, the gravity's source and the model."""
    arm = scenario.arm
    return {
        "source": scenario.config.robot,
        "file": "robot.urdf",
        "sha256": hashlib.sha256(arm.urdf.encode()).hexdigest(),
        "package_dirs": list(arm.package_dirs),
        **_loader(scenario.config.robot),
        "gravity_source": arm.gravity_source,
        "model": arm.facts(),
    }


def encode(doc: dict[str, Any], what: str = "result.json") -> bytes:
    """``doc`` as indented JSON bytes, or an UnderactuatedError naming the first key JSON cannot
    hold (NaN, infinity, an object of another type)."""
    try:
        return (json.dumps(doc, indent=2, allow_nan=False) + "\n").encode()
    except (ValueError, TypeError) as exc:
        key = next((k for k, v in doc.items() if _unholdable(v)), None)
        named = f" ({key!r}: {' '.join(str(exc).split())})" if key is not None else f" ({exc})"
        raise UnderactuatedError(f"{what} cannot hold this result{named}; nothing was written") from exc


def _unholdable(value: Any) -> bool:
    try:
        json.dumps(value, allow_nan=False)
    except (ValueError, TypeError):
        return True
    return False


def _label_error(label: str) -> str | None:
    """Why matplotlib cannot draw ``label`` (math text between ``$`` it cannot parse), or None."""
    if "$" not in label:  # (no math text: matplotlib is not imported)
        return None
    from matplotlib import cbook
    from matplotlib.mathtext import MathTextParser

    if not cbook.is_math_text(label):
        return None
    try:
        MathTextParser("path").parse(label)
    except ValueError as exc:
        return " ".join(str(exc).split())
    return None


def check_recordable(scenario: Scenario, figures: bool = True, html: bool = False) -> None:
    """Refuse, before any rollout, a run whose save would fail after its search: the settings,
    robot record, joints and versions of its ``result.json`` (what JSON cannot hold), its figures'
    labels (joint names that matplotlib reads as math text it cannot parse) and, with ``html``, a
    playback too long for ``animation.html``. A cost term only in this process is refused by
    ``optimize`` when it checkpoints (``ScenarioConfig.require_portable``)."""
    scenario.config.require_portable("saving the run (Result.save)")
    arm = scenario.arm
    parts = {
        "scenario": scenario.name,
        "config": scenario.to_dict(),
        "robot": robot_record(scenario),
        "joints": {"names": list(arm.joint_names)},
        "versions": versions(),
    }
    for key, value in parts.items():
        if _unholdable(value):
            try:
                encode({key: value})
            except UnderactuatedError as exc:
                raise UnderactuatedError(f"{exc} (checked before the search: nothing was run)") from None
    if figures:
        for name in arm.joint_names:
            why = _label_error(name)
            if why is not None:
                raise UnderactuatedError(
                    f"joint name {name!r} is math text matplotlib cannot draw in the figures ({why}); rename the "
                    "joint in the URDF, or run without figures (figures=False, CLI: --no-figures)"
                )
    if html:
        from .viz import check_playback

        check_playback(scenario.T)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _is_vector(x: Any, n: int) -> bool:
    return isinstance(x, list) and len(x) == n and all(_is_number(v) for v in x)


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _remedy(folder: Path) -> str:
    return (
        f"restore {folder / 'robot.urdf'} (the run's own copy of its URDF), or pass the robot on purpose: "
        f"Result.load({str(folder)!r}, robot=URDF_FILE_OR_NAME)"
    )


def scenario_of(doc: dict[str, Any], path: Path, robot_given: str | Path | None = None) -> Scenario:
    """The scenario of the run whose ``result.json`` is ``path`` (``doc``), its arm built again and
    checked against the record: from the run's own ``robot.urdf`` (its SHA-256 the recorded one),
    an example-robot-data robot from its loader (the same SHA-256), or ``robot_given`` (a URDF file
    or a shipped name, passed on purpose: only the recorded model is checked). A run without its
    copy is loaded from its source robot only when that builds the recorded URDF (a shipped robot
    of the same version); else, and when result.json records no robot, an UnderactuatedError
    naming the folder and the remedy. A result.json of format 1 (before the copy) naming a shipped
    robot loads that robot."""
    folder, copy = path.parent, path.parent / "robot.urdf"
    robot = doc.get("robot")
    record = robot if isinstance(robot, dict) else {}
    ecosystem = str(doc["config"].get("robot", "")).startswith(ERD_PREFIX)  # its loader finds the meshes
    has_copy = copy.is_file() and not ecosystem and robot_given is None
    if robot_given is None and _legacy_shipped(doc):  # format 1 predates the copy: the shipped robot it names
        robot_given = _given_file(doc["config"]["robot"])
    if robot_given is None and not isinstance(record.get("sha256"), str):
        raise UnderactuatedError(
            f'{folder}: result.json records no robot ("robot": null or missing), so the arm of '
            f"{doc['config'].get('robot')!r} as it is now cannot be checked against the run's; {_remedy(folder)}"
        )
    if has_copy and hashlib.sha256(copy.read_bytes()).hexdigest() != record.get("sha256"):
        raise UnderactuatedError(f"{copy} is not the URDF this run used (its SHA-256 differs from result.json's)")
    facts = record.get("model")
    if facts is not None and not (isinstance(facts, dict) and _is_vector(facts.get("gravity"), 3)):
        raise UnderactuatedError(
            f"{path}: 'robot.model' must be an object with 'gravity' (3 numbers, m/s²), got {facts!r:.120}"
        )
    try:
        config = ScenarioConfig.from_dict(doc["config"])
        if facts is not None and config.gravity is None:  # what the run was planned with (no URDF holds it)
            config = dataclasses.replace(config, robot_gravity=tuple(float(x) for x in facts["gravity"]))
        if robot_given is not None:
            config = dataclasses.replace(config, robot_file=str(_given_file(robot_given)))
        elif has_copy:
            config = dataclasses.replace(config, robot_file=str(copy.resolve()))
        meshes = record.get("package_dirs")
        if (robot_given is not None or has_copy) and isinstance(meshes, list) and meshes:
            if all(isinstance(d, str) for d in meshes):
                config = dataclasses.replace(config, mesh_dirs=tuple(meshes))  # where its meshes were found
        scenario = Scenario.from_config(config)
    except UnderactuatedError as exc:
        if robot_given is None and not has_copy and not ecosystem:  # the source robot is gone or broken
            raise UnderactuatedError(
                f"{folder} has no robot.urdf and its source robot {doc['config'].get('robot')!r} cannot be built "
                f"({exc}); {_remedy(folder)}"
            ) from exc
        raise UnderactuatedError(f"{path}: 'config' is not a valid scenario: {exc}") from exc
    except (TypeError, ValueError, KeyError, AttributeError, IndexError, OverflowError, RecursionError) as exc:
        raise UnderactuatedError(f"{path}: 'config' is not a valid scenario ({type(exc).__name__}: {exc})") from exc
    if robot_given is None and not has_copy and _sha(scenario.arm.urdf) != record.get("sha256"):
        if ecosystem:
            loader = record.get("loader") or {}
            raise UnderactuatedError(
                f"{path}: {config.robot} is not the URDF this run used: the run had example-robot-data "
                f"{loader.get('version', '?')}, this machine has {erd_version()}; its URDF is kept in {copy}"
            )
        raise UnderactuatedError(
            f"{folder} has no robot.urdf and its source robot {config.robot!r} is not the URDF this run used "
            f"(its SHA-256 differs from result.json's); {_remedy(folder)}"
        )
    if facts is not None:
        now = scenario.arm.facts()
        differ = [k for k in now if facts.get(k) != now[k]]  # JSON keeps every float exactly
        if differ:
            raise UnderactuatedError(
                f"{path}: the arm built again is not the one this run was planned on: "
                + "; ".join(f"{k} {facts.get(k)!r:.80} -> {now[k]!r:.80}" for k in differ)
            )
    return scenario


def _legacy_shipped(doc: dict[str, Any]) -> bool:
    """A result.json of format 1 (no ``format_version``, no ``robot``: written before runs kept their
    ``robot.urdf``) whose robot is a shipped one by name, which it can only mean."""
    from .robot import registry

    name = doc["config"].get("robot")
    return "format_version" not in doc and "robot" not in doc and isinstance(name, str) and name in registry.names()


def _given_file(robot: str | Path) -> Path:
    """The URDF file of a robot passed to ``Result.load(..., robot=)``: a file, or a shipped name."""
    p = Path(robot)
    if p.is_file():
        return p.resolve()
    from .robot import registry

    if isinstance(robot, str) and robot in registry.names():
        return registry.path(robot)
    raise UnderactuatedError(
        f"robot={str(robot)!r}: neither a URDF file nor a shipped robot (underactuated.robots.names())"
    )
