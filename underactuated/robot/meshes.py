"""The one-line error of a URDF mesh that cannot be loaded (``Arm.from_urdf``): coal's and
Pinocchio's several lines of C++ location text become the mesh path, whether a file is there,
and what to do."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from ..exceptions import URDFError

_NOT_FOUND = re.compile(r"Mesh (.+?) could not be found")
_NO_RESOURCE = re.compile(r"Could not load resource (.+?)\s*$", re.MULTILINE)
_CPP_LINES = ("From file:", "in function:", "at line:", "message:", "Could not load resource", "Hint:")


def _candidates(name: str, dirs: Sequence[str]) -> list[Path]:
    """Where a mesh ``filename`` of the URDF may be: itself (absolute, ``file://``), or under each of
    ``dirs`` (``package://PKG/rest`` as ``DIR/PKG/rest`` and ``DIR/rest``)."""
    if name.startswith("file://"):
        return [Path(name[len("file://") :])]
    if name.startswith("package://"):
        rest = name[len("package://") :]
        tail = rest.split("/", 1)[1] if "/" in rest else rest
        return [Path(d) / p for d in dirs for p in (rest, tail)]
    return [Path(name)] if Path(name).is_absolute() else [Path(d) / name for d in dirs]


def _reason(text: str) -> str:
    """The lines of the loader's message that are not C++ locations, joined (``"File is empty"``)."""
    lines = [" ".join(line.split()) for line in text.splitlines()]
    kept = [line for line in lines if line and not line.startswith(_CPP_LINES)]
    return " ".join(kept).rstrip(".")


def geometry_error(exc: BaseException, dirs: Sequence[str], package_dirs_given: bool) -> URDFError:
    """A one-line ``URDFError`` for ``exc``, the error of building a URDF's geometry: the mesh's path,
    whether a file is there, and what to do (else the loader's message on one line)."""
    text = str(exc)
    missing, resource = _NOT_FOUND.search(text), _NO_RESOURCE.search(text)
    where = (
        f"looked in package_dirs {list(dirs)}"
        if package_dirs_given
        else f"looked next to the URDF ({', '.join(dirs) or 'no folder: the URDF is a string'})"
    )
    if missing is not None:  # Pinocchio found no file under any folder
        name = missing.group(1)
        found = [p for p in _candidates(name, dirs) if p.is_file()]
        exists = f"it exists at {found[0]} but was not found there" if found else "no such file exists"
        ecosystem = (
            ", or load an example-robot-data robot by Arm.from_example_robot_data(NAME) (scenarios: robot = "
            '"example-robot-data:NAME"), which finds its meshes'
            if name.startswith("package://")
            else ""
        )
        return URDFError(
            f"the URDF's mesh {name!r} cannot be loaded: {exists} ({where}); put the mesh file there, fix the "
            f"filename, or pass package_dirs=[...] (scenario: package_dirs) for package:// meshes{ecosystem}"
        )
    if resource is not None:  # coal's loader had a path: a file that is not there, or not a mesh it reads
        path = Path(resource.group(1))
        reason = _reason(text)
        if path.is_file():
            return URDFError(
                f"the URDF's mesh {str(path)!r} exists but cannot be read as a mesh ({reason}); replace it with a "
                "valid STL, DAE or OBJ file, or remove it from the URDF"
            )
        what = "is a folder, not a file" if path.is_dir() else "does not exist"
        return URDFError(
            f"the URDF's mesh {str(path)!r} {what} ({where}); put the mesh file there, fix the filename, or pass "
            "package_dirs=[...] (scenario: package_dirs) for package:// meshes"
        )
    reason = " ".join(text.split())
    return URDFError(
        f"cannot load the URDF's geometry: {reason}; check its meshes ({where}), or load an example-robot-data "
        'robot by Arm.from_example_robot_data(NAME) (scenarios: robot = "example-robot-data:NAME"), which finds its '
        "meshes"
    )
