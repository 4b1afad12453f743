"""The versions a run records: Python's, the toolkit's and its dependencies' (``versions``), from
the installed distributions (``dist_version``)."""

from __future__ import annotations

import platform
from importlib import metadata


def dist_version(dist: str) -> str | None:
    """The installed version of the distribution ``dist``, or None."""
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def versions(*extra: str) -> dict[str, str]:
    """Python's and the installed versions of the toolkit, its dependencies and ``extra``."""
    out = {"python": platform.python_version()}
    for key, dist in (
        ("underactuated", "underactuated-psc"),
        *((d, d) for d in ("pin", "coal", "numpy", "pymoo", "yourdfpy", "numba", *extra)),
    ):
        version = dist_version(dist)
        if version is not None:
            out[key] = version
    return out


def erd_version() -> str:
    """The installed example-robot-data's version, or ``"none"``."""
    return dist_version("example-robot-data") or "none"
