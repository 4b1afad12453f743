"""Reading the files of folders people send each other, as data and within bounds: ``read_json``
(no NaN, no infinity, no number that overflows a float, at most ``_toml.MAX_DEPTH`` levels of
nesting) and ``read_npz`` (each array's .npy header checked by ``check_npz`` before its data is
read, so that a small file cannot inflate to gigabytes; never a pickle)."""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ._toml import MAX_DEPTH, nesting_error
from .exceptions import UnderactuatedError
from .rundir import os_reason


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number JSON allows (result.json is written without NaN or Infinity)")


def _finite_float(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):
        raise ValueError(f"{text[:40]} overflows a float")
    return x


def read_json(path: Path) -> Any:
    """The JSON document of ``path``, or an ``UnderactuatedError`` naming the file: unreadable, not
    UTF-8 JSON, a NaN or Infinity, a number beyond a float, or nesting deeper than ``MAX_DEPTH``."""
    try:
        doc = json.loads(path.read_bytes().decode("utf-8"), parse_constant=_no_constant, parse_float=_finite_float)
    except OSError as exc:
        raise UnderactuatedError(f"{path} is unreadable: {os_reason(exc)}") from exc
    except (ValueError, RecursionError) as exc:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise UnderactuatedError(f"{path} is not valid JSON (damaged or truncated?): {exc}") from exc
    where = nesting_error(doc)
    if where is not None:
        raise UnderactuatedError(f"{path}: {where} nests lists or objects more than {MAX_DEPTH} levels deep")
    return doc


def check_npz(path: Path, limits: dict[str, tuple[int, ...]]) -> set[str]:
    """Refuse ``path`` (an .npz) unless each array named in ``limits`` has, by its .npy header
    read from the zip member (no data read, nothing inflated), a numeric dtype and a shape of the
    same number of dimensions with each extent at most the limit's. A small file whose arrays
    would inflate to gigabytes is refused here, naming the array and the shape it claims.
    Returns the names of ``limits`` the archive holds."""
    with zipfile.ZipFile(path) as zf:
        members = {info.filename: info for info in zf.infolist()}
        for key, limit in limits.items():
            info = members.get(f"{key}.npy")
            if info is None:
                continue  # a missing array is named by the caller
            with zf.open(info) as fh:
                version = np.lib.format.read_magic(fh)
                if version == (1, 0):
                    shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
                elif version in ((2, 0), (3, 0)):
                    shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
                else:
                    raise UnderactuatedError(f"{path}: array {key!r} has an unknown .npy version {version}")
            if dtype.kind not in "biuf" or dtype.hasobject:
                raise UnderactuatedError(f"{path}: array {key!r} has dtype {dtype}; it must be numeric")
            if len(shape) != len(limit) or any(int(s) > m for s, m in zip(shape, limit)):
                raise UnderactuatedError(
                    f"{path}: array {key!r} claims shape {tuple(shape)} ({dtype}); this run's is at most "
                    f"{limit} (refused before reading its data)"
                )
    return {key for key in limits if f"{key}.npy" in members}


def read_npz(path: Path, limits: dict[str, tuple[int, ...]], what: str = "a run's") -> dict[str, np.ndarray]:
    """The arrays named in ``limits`` of the .npz ``path``, each checked by its header first
    (``check_npz``: numeric, within its limit's shape) so that nothing is inflated beyond what the
    file should hold; every one of them must be there. Any damage (a truncated or bad zip, a
    missing array, a header beyond its limit) is an ``UnderactuatedError`` naming the file and
    the array. Other readers of a run's files (``oc.files.load_both``) call it with their limits."""
    if not path.is_file():
        raise UnderactuatedError(f"{path} is missing: the run directory is incomplete")
    try:
        found = check_npz(path, limits)
        missing = [k for k in limits if k not in found]
        if missing:
            raise UnderactuatedError(f"{path} lacks the arrays {', '.join(missing)} ({what} has {', '.join(limits)})")
        with open(path, "rb") as fh:  # np.load(path) leaks its file when the zip is damaged
            data = np.load(fh, allow_pickle=False)
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise UnderactuatedError(f"{path} is not an .npz archive")
            with data:
                return {k: data[k] for k in limits}
    except OSError as exc:
        raise UnderactuatedError(f"{path} is unreadable: {os_reason(exc)}") from exc
    except UnderactuatedError:
        raise
    except zipfile.BadZipFile as exc:
        raise UnderactuatedError(f"{path} is damaged or truncated, or not an .npz archive ({exc})") from exc
    except MemoryError as exc:
        raise UnderactuatedError(f"{path}: its arrays do not fit in memory (damaged or another run's?)") from exc
    except Exception as exc:  # a damaged zip raises any of a dozen types (BadZipFile, EOFError, zlib.error, ...)
        raise UnderactuatedError(f"{path} is damaged or truncated ({type(exc).__name__}: {exc})") from exc
