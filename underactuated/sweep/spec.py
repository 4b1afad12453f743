"""The sweep file as data: ``SweepSpec`` (checked when made) and ``load_sweep``, the keys and
limits of a sweep file, the names of a sweep folder's files, and the canonical JSON digest that
names cells and sweeps. The format is the ``underactuated.sweep`` package doc's."""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._toml import MAX_DEPTH, NestingError, loads, nesting_error, tomllib
from ..exceptions import ScenarioError, UnderactuatedError, did_you_mean

#: Keys of a sweep file.
SWEEP_KEYS = ("scenario", "mode", "set", "axes", "figures", "retries", "description")
#: How axes combine.
MODES = ("product", "zip")
#: Axes that are not scenario settings.
SPECIAL_AXES = ("seed", "scenario", "arm")
#: Settings of an arm table besides ``ArmSpec``'s own fields.
ARM_TABLE_KEYS = ("links", "passive", "length", "mass", "com", "set")
#: Most cells a sweep may have (each is a full run).
MAX_CELLS = 100_000
#: The files of a sweep folder.
SWEEP_FILE, TABLE_CSV, TABLE_JSONL, TABLE_MD = "sweep.json", "table.csv", "table.jsonl", "table.md"
LOG_FILE = "sweep.log"
#: Seconds to wait for a scheduler given by address.
CONNECT_TIMEOUT = 10.0
#: The address schemes of a scheduler a sweep connects to (none: Dask's default, ``tcp``); ``tls``
#: only with Dask's TLS settings (``check_scheduler``).
SCHEDULER_SCHEMES = ("tcp", "tls")


def canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def digest(obj: Any) -> str:
    return hashlib.sha256(canonical(obj).encode()).hexdigest()


# ------------------------------------------------------------------------------------- spec
@dataclass(frozen=True)
class SweepSpec:
    """A sweep file as a frozen record (package doc). ``axes`` keeps the file's order: the first
    axis varies slowest. ``base_dir`` is the file's folder (None: the working directory)."""

    scenario: str
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    mode: str = "product"
    set: tuple[tuple[str, Any], ...] = ()
    figures: bool = False
    retries: int = 2
    description: str = ""
    name: str = "sweep"
    base_dir: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.scenario, str) or not (self.scenario or "scenario" in dict(self.axes)):
            raise ScenarioError(f"scenario = {self.scenario!r}: a built-in scenario name or a scenario TOML file")
        if self.mode not in MODES:
            raise ScenarioError(f"mode = {self.mode!r}: one of {', '.join(MODES)}")
        if not isinstance(self.figures, bool):
            raise ScenarioError(f"figures = {self.figures!r}: true or false")
        if not isinstance(self.retries, int) or isinstance(self.retries, bool) or not 0 <= self.retries <= 100:
            raise ScenarioError(f"retries = {self.retries!r}: an integer from 0 to 100")
        if not self.axes:
            raise ScenarioError("a sweep needs at least one axis in [axes] (e.g. seed = [0, 1, 2])")
        for key, values in self.axes:
            if not isinstance(values, tuple) or not values:
                raise ScenarioError(f"axis {key!r} is empty: give it a list of one or more values")
        sizes = [_axis_size(key, values) for key, values in self.axes]
        check_cells(math.prod(sizes) if self.mode == "product" else max(sizes), self.mode)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: str | None = None, name: str = "sweep") -> SweepSpec:
        """A spec from a parsed sweep file."""
        where = nesting_error(dict(data))
        if where is not None:
            raise ScenarioError(f"{where} nests lists or tables more than {MAX_DEPTH} levels deep")
        unknown = sorted(set(data) - set(SWEEP_KEYS))
        if unknown:
            raise ScenarioError(
                f"unknown sweep keys {unknown}; allowed: {', '.join(SWEEP_KEYS)}{did_you_mean(unknown, SWEEP_KEYS)}"
            )
        axes = data.get("axes", {})
        if not isinstance(axes, Mapping):
            raise ScenarioError(f"axes must be a table of lists ([axes] seed = [0, 1]), got {axes!r}")
        if "scenario" not in data and "scenario" not in axes:
            raise ScenarioError(
                "scenario is missing: the base scenario (a built-in name or a scenario TOML), or a scenario axis"
            )
        settings = data.get("set", {})
        if not isinstance(settings, Mapping):
            raise ScenarioError(f"set must be a table of scenario settings ([set] generations = 50), got {settings!r}")
        settings, axes = flat(settings), flat(axes)
        items = []
        for key, values in axes.items():
            if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, (list, tuple)):
                raise ScenarioError(f"axis {key!r} must be a list of values, got {values!r}")
            items.append((str(key), tuple(values)))
        return cls(
            scenario=data.get("scenario", ""),
            axes=tuple(items),
            mode=data.get("mode", "product"),
            set=tuple((str(k), v) for k, v in settings.items()),
            figures=data.get("figures", False),
            retries=data.get("retries", 2),
            description=str(data.get("description", "")),
            name=name,
            base_dir=base_dir,
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain data (``from_dict`` reads it back)."""
        return {
            "scenario": self.scenario,
            "mode": self.mode,
            "set": dict(self.set),
            "axes": {k: list(v) for k, v in self.axes},
            "figures": self.figures,
            "retries": self.retries,
            "description": self.description,
        }

    def resolve(self, value: str) -> str:
        """The absolute path of a file ``value`` names (relative to the sweep file's folder, else to
        the working directory), so that workers anywhere find it; else ``value`` (a built-in name)."""
        for folder in ([Path(self.base_dir)] if self.base_dir else []) + [Path.cwd()]:
            p = Path(value) if Path(value).is_absolute() else folder / value
            if p.is_file():
                return str(p.resolve())
        return value


def _axis_size(key: str, values: tuple[Any, ...]) -> int:
    """The values an axis stands for (an arm table with a list of ``links``: one per entry)."""
    if key != "arm":
        return len(values)
    return sum(
        len(v["links"]) if isinstance(v, Mapping) and isinstance(v.get("links"), list) and v["links"] else 1
        for v in values
    )


def check_cells(total: int, mode: str) -> None:
    """Refuse a sweep of more than ``MAX_CELLS`` cells, crossed or zipped alike (checked when the
    sweep file is read, before any cell is built, and again once the arm tables are expanded)."""
    if total > MAX_CELLS:
        raise ScenarioError(
            f"the sweep has {total} cells (mode = {mode!r}); at most {MAX_CELLS} (sweep.MAX_CELLS): split it into "
            "several sweeps"
        )


def check_scheduler(address: Any) -> str:
    """``address`` if a sweep can connect to it: ``tcp://HOST:PORT`` or ``HOST:PORT`` (Dask's default
    scheme, tcp), or ``tls://HOST:PORT`` when Dask's configuration holds the TLS settings of a client
    (``distributed.comm.tls.ca-file``, ``.client.cert``); else a ``UnderactuatedError`` naming the address
    and what is allowed (checked before any cell is built)."""
    allowed = "tcp://HOST:PORT or HOST:PORT (tls://HOST:PORT with Dask's TLS settings)"
    if not isinstance(address, str) or not address.strip():
        raise UnderactuatedError(f"scheduler {address!r}: give its address, {allowed}")
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in SCHEDULER_SCHEMES:
        raise UnderactuatedError(
            f"scheduler {address!r}: the scheme {scheme + '://'!r} is not supported; use {allowed}"
        )
    host, colon, port = rest.rpartition(":")
    if host.startswith("[") and host.endswith("]"):  # an IPv6 address
        host = host[1:-1]
    if (
        not colon
        or not host
        or not re.fullmatch(r"[A-Za-z0-9._:%-]+", host)
        or not port.isdigit()
        or not 1 <= int(port) <= 65535
    ):
        raise UnderactuatedError(f"scheduler {address!r} is not an address with a port (1 to 65535); use {allowed}")
    if scheme == "tls" and not _tls_configured():
        raise UnderactuatedError(
            f"scheduler {address!r}: tls:// needs Dask's TLS settings of a client (distributed.comm.tls.ca-file, "
            ".client.cert and .client.key in the Dask configuration, or DASK_DISTRIBUTED__COMM__TLS__CA_FILE and "
            "the like); set them, or use tcp://HOST:PORT"
        )
    return address


def _tls_configured() -> bool:
    try:
        import dask  # the optional [sweep] extra; without it, connecting says what to install
    except ImportError:
        return True
    return bool(dask.config.get("distributed.comm.tls.ca-file", None)) and bool(
        dask.config.get("distributed.comm.tls.client.cert", None)
    )


def flat(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"search": {"gains": x}}`` (TOML's reading of ``search.gains = x``) as ``{"search.gains": x}``."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, Mapping) and not prefix and k in ("search", "ga"):
            out.update(flat(v, f"{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def load_sweep(source: SweepSpec | str | Path | Mapping[str, Any], base_dir: str | Path | None = None) -> SweepSpec:
    """A sweep from a TOML file, or from a mapping with its keys (``base_dir`` for relative paths)."""
    if isinstance(source, SweepSpec):
        return source
    if isinstance(source, Mapping):
        return SweepSpec.from_dict(source, None if base_dir is None else str(Path(base_dir).resolve()))
    path = Path(source)
    if not path.is_file():
        raise ScenarioError(f"sweep file {str(path)!r} does not exist (a TOML file with scenario = ... and [axes])")
    try:
        data = loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, NestingError) as exc:
        raise ScenarioError(f"sweep file {str(path)!r} is not readable TOML: {exc}") from exc
    try:
        return SweepSpec.from_dict(data, str(path.resolve().parent), name=path.stem)
    except ScenarioError as exc:
        raise ScenarioError(f"sweep file {str(path)!r}: {exc}") from exc
