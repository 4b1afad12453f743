"""Scenario files: the built-in scenarios, TOML files, and the CLI's ``--set key=value``
overrides, read into a ``Scenario``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from .._toml import MAX_DEPTH, NestingError, loads, nesting_error, tomllib
from ..exceptions import ScenarioError, UnknownName
from .config import ScenarioConfig
from .scenario import Scenario


def builtin_names() -> list[str]:
    """Names of the built-in scenarios."""
    folder = resources.files("underactuated") / "scenarios"
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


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
            out[key.strip()] = loads(f"v = {value}")["v"]
        except NestingError:
            raise ScenarioError(
                f"--set {key.strip()}=...: its value nests lists more than {MAX_DEPTH} levels deep"
            ) from None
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
        if path.is_dir():
            raise ScenarioError(
                f"{text!r} is a directory, not a scenario file (a run directory: Result.load reads it, "
                "`underactuated run DIR --resume` continues it)"
            )
        if not path.is_file():
            raise ScenarioError(f"scenario file {text!r} does not exist; built-in names: {', '.join(builtin_names())}")
        try:
            raw = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"scenario file {text!r} cannot be read as UTF-8 text: {exc}") from exc
        name, base_dir = path.stem, str(path.resolve().parent)
    try:
        data = loads(raw)
    except (tomllib.TOMLDecodeError, NestingError) as exc:
        raise ScenarioError(f"scenario {text!r} is not valid TOML: {exc}") from exc
    data.setdefault("name", name)
    try:
        config = ScenarioConfig.from_dict(data, base_dir)
    except ScenarioError as exc:
        raise ScenarioError(f"scenario {text!r}: {exc}") from exc
    if overrides:
        where = nesting_error(overrides)
        if where is not None:
            raise ScenarioError(f"override {where} nests lists or tables more than {MAX_DEPTH} levels deep")
        config = config.replace(**overrides)
    return Scenario.from_config(config)
