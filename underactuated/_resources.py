"""Finding the shipped robot files in every install mode.

Places, in order: the folder named by ``UNDERACTUATED_ROBOTS``; the package data of a wheel
(``underactuated/_robots``); the source tree (``robots/`` next to the package, editable
installs and checkouts); ``<prefix>/share/underactuated/robots`` (CMake installs), for the
prefix that holds the package and for ``sys.prefix``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from .exceptions import ResourceNotFound, UnknownName

ENV_VAR = "UNDERACTUATED_ROBOTS"
_PACKAGE = Path(__file__).resolve().parent


def robot_dirs() -> list[Path]:
    """Every place that may hold robot files, in search order (existing or not)."""
    places = []
    if os.environ.get(ENV_VAR):
        places.append(Path(os.environ[ENV_VAR]))
    places.append(_PACKAGE / "_robots")
    places.append(_PACKAGE.parent / "robots")
    # <prefix>/lib/pythonX.Y/site-packages/underactuated -> <prefix>
    for prefix in (_PACKAGE.parents[3] if len(_PACKAGE.parents) > 3 else None, Path(sys.prefix)):
        if prefix is not None:
            places.append(prefix / "share" / "underactuated" / "robots")
    seen: list[Path] = []
    for p in places:
        if p not in seen:
            seen.append(p)
    return seen


def robots_dir() -> Path:
    """The first place that holds robot files; error listing every place looked at."""
    for place in robot_dirs():
        if place.is_dir() and any(place.glob("*.urdf")):
            return place
    raise ResourceNotFound(
        f"the robots folder (set {ENV_VAR} to a folder of .urdf files)", [str(p) for p in robot_dirs()]
    )


def robot_names() -> list[str]:
    """Names of the shipped robots (file stems of ``robots/*.urdf``)."""
    return sorted(p.stem for p in robots_dir().glob("*.urdf"))


def robot_urdf_path(name: str) -> Path:
    """Path of a shipped robot's URDF."""
    names = robot_names()
    if name not in names:  # also keeps names like "../x" from reaching outside the folder
        raise UnknownName("robot", name, names)
    return robots_dir() / f"{name}.urdf"


def robot_spec_path(name: str) -> Path:
    """Path of the spec (JSON) a shipped robot was generated from."""
    path = robot_urdf_path(name).with_suffix(".json")
    if not path.is_file():
        raise ResourceNotFound(f"the spec of robot {name!r}", [str(path)])
    return path
