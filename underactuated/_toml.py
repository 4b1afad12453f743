"""TOML reading on every supported Python: ``tomllib`` (3.11+) or its backport ``tomli`` (3.10);
``loads`` (TOML text as a table, refusing nesting beyond ``MAX_DEPTH``) and ``nesting_error``
(the same bound on data from elsewhere: JSON files, ``--set`` values), checked without recursion."""

from __future__ import annotations

import sys
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 (Ubuntu 22.04, ROS 2 Humble)
    import tomli as tomllib

__all__ = ["MAX_DEPTH", "NestingError", "loads", "nesting_error", "tomllib"]

#: Deepest nesting of lists and tables a scenario, sweep, checkpoint or result file may have (a
#: scenario's deepest setting, a path of points in its table, has 3; deeper is refused before any
#: recursive step can exceed Python's recursion limit).
MAX_DEPTH = 32


class NestingError(ValueError):
    """Data nested deeper than ``MAX_DEPTH`` (its message names where)."""


def nesting_error(value: Any, limit: int = MAX_DEPTH) -> str | None:
    """None if ``value`` (dicts, lists and tuples of plain values) nests at most ``limit`` levels
    deep, else where it goes deeper (``"x0[0][0]…"``, ``"ga.population"``), found iteratively."""
    stack: list[tuple[Any, int, str]] = [(value, 0, "")]
    while stack:
        v, depth, where = stack.pop()
        if isinstance(v, dict):
            items: Any = ((f"{where}.{k}" if where else str(k), x) for k, x in v.items())
        elif isinstance(v, (list, tuple)):
            items = ((f"{where}[{i}]" if len(where) < 60 else where, x) for i, x in enumerate(v))
        else:
            continue
        if depth >= limit:
            return (where if len(where) < 60 else where[:60] + "…") or "the top level"
        stack.extend((x, depth + 1, w) for w, x in items)
    return None


def loads(text: str) -> dict[str, Any]:
    """``tomllib.loads(text)``; ``tomllib.TOMLDecodeError`` for bad TOML, ``NestingError`` (a
    ValueError) for nesting deeper than ``MAX_DEPTH``."""
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise NestingError(f"its lists or tables nest more than {MAX_DEPTH} levels deep") from None
    where = nesting_error(data)
    if where is not None:
        raise NestingError(f"{where} nests lists or tables more than {MAX_DEPTH} levels deep") from None
    return data
