"""A sweep's results: ``SweepTable`` (one row per cell, as CSV, JSONL, Markdown or pandas),
``read_table`` of a finished sweep folder, and ``summary_figure`` (the PNG of its metrics)."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._toml import MAX_DEPTH, nesting_error
from ..exceptions import MissingDependency, UnderactuatedError
from .spec import SWEEP_FILE, TABLE_JSONL

#: Columns of every row before the axes and the metrics.
ROW_HEAD = (
    "cell",
    "index",
    "status",
    "error",
    "worker",
    "cell_time_s",
    "started",
    "finished",
    "reused",
    "resumed",
    "run_dir",
    "seed",
    "n_joints",
)


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _numbers(x: Any) -> bool:
    return isinstance(x, list) and all(_number(v) for v in x)


#: The metrics a row's readers use (``to_markdown``, ``summary_figure``), with the check of each
#: (absent is allowed: a row then has no value; present, it must pass).
METRIC_CHECKS: dict[str, tuple[Any, str]] = {
    "fitness": (_number, "a finite number"),
    "final_error": (lambda x: x is None or _number(x), "a finite number or null"),
    "E": (lambda x: x is None or _number(x), "a finite number or null (one that overflowed)"),
    "wall_time_s": (lambda x: _number(x) and x >= 0, "a number of seconds >= 0"),
    "switches": (lambda x: isinstance(x, int) and not isinstance(x, bool) and x >= 0, "an integer >= 0"),
    "feasible": (lambda x: isinstance(x, bool), "true or false"),
    "min_clearance": (lambda x: x is None or _number(x), "a finite number or null"),
    "max_path_deviation": (lambda x: x is None or _number(x), "a finite number or null"),
    "final_q": (_numbers, "a list of finite numbers"),
}


def doc_columns(doc: Mapping[str, Any], own: Iterable[str] = ()) -> dict[str, Any]:
    """The columns a cell's row takes from its ``result.json`` ``doc``: every metric whose name is
    not one of the row's own columns (``own``: ``ROW_HEAD``, the ``axis.*`` columns, ``genes``,
    ``real_genes``; those always keep the row's values), then ``n_joints``, ``genes`` and
    ``real_genes``. A metric of ``METRIC_CHECKS`` of the wrong type, or genes that are not PSC
    indices, raise an ``UnderactuatedError`` naming the key."""
    metrics = doc.get("metrics")
    if not isinstance(metrics, Mapping):
        raise UnderactuatedError(f"'metrics' must be an object, got {type(metrics).__name__}")
    for key, (ok, what) in METRIC_CHECKS.items():
        if key in metrics and not ok(metrics[key]):
            raise UnderactuatedError(f"metrics.{key} must be {what}, got {metrics[key]!r:.80}")
    genes, reals = doc.get("genes"), doc.get("real_genes")
    if not (isinstance(genes, list) and all(isinstance(g, int) and not isinstance(g, bool) and g >= 0 for g in genes)):
        raise UnderactuatedError(f"'genes' must be a list of PSC indices, got {genes!r:.80}")
    if not (reals is None or _numbers(reals)):
        raise UnderactuatedError(f"'real_genes' must be a list of numbers or null, got {reals!r:.80}")
    mine = {*ROW_HEAD, *own, "genes", "real_genes"}
    out = {k: v for k, v in metrics.items() if isinstance(k, str) and k not in mine and not k.startswith("axis.")}
    out.update(n_joints=len(metrics.get("final_q") or []) or None, genes=genes, real_genes=reals)
    return out


# ------------------------------------------------------------------------------------ table
@dataclass(frozen=True)
class SweepTable:
    """The rows of a sweep, one per cell in cell order (``ROW_HEAD``, ``axis.<name>`` for each
    axis, then every metric of the cell's ``result.json``, ``genes`` and ``real_genes``)."""

    rows: tuple[dict[str, Any], ...]
    axes: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def columns(self) -> list[str]:
        cols = list(ROW_HEAD) + [f"axis.{a}" for a in self.axes]
        for r in self.rows:
            cols += [k for k in r if k not in cols]
        return cols

    def column(self, name: str) -> list[Any]:
        """One column (None where a row has no value)."""
        return [r.get(name) for r in self.rows]

    def ok(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] == "ok"]

    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] != "ok"]

    def to_csv(self) -> str:
        """CSV text; lists and tables are JSON in their cell."""
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.columns, lineterminator="\n")
        w.writeheader()
        for r in self.rows:
            w.writerow({k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in r.items()})
        return buf.getvalue()

    def to_jsonl(self) -> str:
        return "".join(json.dumps(r, allow_nan=False) + "\n" for r in self.rows)

    def to_markdown(self) -> str:
        """The table of ``docs/results.md``: the axes, then final error, min clearance, max path
        deviation, feasible, E, switches and the cell's wall time."""
        f = lambda x: "–" if x is None else f"{x:.4f}"  # noqa: E731
        head = [
            *self.axes,
            "final error (rad)",
            "min clearance (m)",
            "max deviation (m)",
            "feasible",
            "E",
            "switches",
            "wall (s)",
        ]
        lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
        for r in self.rows:
            cells = [str(r.get(f"axis.{a}")) for a in self.axes]
            if r["status"] != "ok":
                cells += [f"failed: {r['error']}"] + [""] * 6
            else:
                cells += [
                    f(r.get("final_error")),
                    f(r.get("min_clearance")),
                    f(r.get("max_path_deviation")),
                    str(r.get("feasible")),
                    "–" if r.get("E") is None else f"{r['E']:.4g}",
                    str(r.get("switches")),
                    "–" if r.get("wall_time_s") is None else f"{r['wall_time_s']:.1f}",
                ]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def to_pandas(self) -> Any:
        """A pandas DataFrame: one row per cell, the ``columns`` in order (pandas comes with the
        ``[sweep]`` extra; ``MissingDependency`` says so without it)."""
        try:
            import pandas as pd  # the optional [sweep] extra: only this method needs it
        except ImportError as exc:
            raise MissingDependency(
                f"SweepTable.to_pandas needs pandas ({exc}): install the sweep extra "
                '(python3 -m pip install ".[sweep]" in a source checkout) or pip install pandas; '
                "to_csv, to_jsonl and to_markdown need nothing"
            ) from None
        return pd.DataFrame(list(self.rows), columns=self.columns)


def read_table(out: str | Path) -> SweepTable:
    """The table a finished sweep wrote into ``out``. Rows that are not objects with the
    ``ROW_HEAD`` columns, or whose metrics fail ``METRIC_CHECKS``, raise an ``UnderactuatedError``
    naming the file and the line."""
    out = Path(out)
    table = out / TABLE_JSONL
    try:
        doc = json.loads((out / SWEEP_FILE).read_text(encoding="utf-8"))
        axes = doc["spec"]["axes"]
        if not (isinstance(axes, list) and all(isinstance(a, str) for a in axes)):
            raise ValueError(f"{SWEEP_FILE}: spec.axes must be a list of axis names")
        rows = [json.loads(line) for line in table.read_text(encoding="utf-8").splitlines() if line]
    except (OSError, ValueError, KeyError, TypeError, RecursionError) as exc:
        raise UnderactuatedError(f"{str(out)!r} holds no finished sweep ({type(exc).__name__}: {exc})") from exc
    for i, row in enumerate(rows, 1):
        where = nesting_error(row)
        if where is not None:
            raise UnderactuatedError(f"{table} line {i}: {where} nests more than {MAX_DEPTH} levels deep")
        if not (isinstance(row, dict) and set(ROW_HEAD) <= set(row)):
            raise UnderactuatedError(f"{table} line {i}: a row must be an object with {', '.join(ROW_HEAD)}")
        if row["status"] not in ("ok", "failed"):
            raise UnderactuatedError(f"{table} line {i}: status must be 'ok' or 'failed', got {row['status']!r:.40}")
        for key, (ok, what) in METRIC_CHECKS.items():
            if key in row and row["status"] == "ok" and not ok(row[key]):
                raise UnderactuatedError(f"{table} line {i}: {key} must be {what}, got {row[key]!r:.80}")
    return SweepTable(tuple(rows), tuple(axes))


# ------------------------------------------------------------------------------------ figures
#: Metrics of the summary figure, with their axis labels.
SUMMARY_METRICS = (
    ("final_error", "final error (rad)"),
    ("E", "E"),
    ("min_clearance", "min clearance (m)"),
    ("max_path_deviation", "max path deviation (m)"),
    ("wall_time_s", "wall time (s)"),
)


def summary_figure(table: SweepTable) -> bytes | None:
    """A PNG: each metric against the first numeric axis (or the number of joints for an arm axis),
    one line per combination of the other axes but the seed, median with the min–max spread
    over seeds. None when no axis but the seed varies."""
    from matplotlib.figure import Figure  # keeps matplotlib out of import underactuated(.sweep)

    rows = table.ok()
    others = [a for a in table.axes if a != "seed"]
    if not rows or not others:
        return None
    x_axis = next(
        (
            a
            for a in others
            if all(
                isinstance(r.get(f"axis.{a}"), (int, float)) and not isinstance(r.get(f"axis.{a}"), bool) for r in rows
            )
        ),
        None,
    )
    if x_axis is None and "arm" in others:
        x_key, x_label, x_axis = "n_joints", "joints", "arm"
    elif x_axis is None:
        x_axis = others[0]
        x_key, x_label = f"axis.{x_axis}", x_axis
    else:
        x_key, x_label = f"axis.{x_axis}", x_axis
    group_axes = [a for a in others if a != x_axis]
    metrics = [(k, lab) for k, lab in SUMMARY_METRICS if any(isinstance(r.get(k), (int, float)) for r in rows)]
    fig = Figure(figsize=(4.2 * len(metrics), 3.4))
    axes = fig.subplots(1, len(metrics), squeeze=False)
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(str(r.get(f"axis.{a}")) for a in group_axes), []).append(r)
    xs_all = sorted({str(r.get(x_key)) for r in rows}, key=lambda s: (not _isnum(s), float(s) if _isnum(s) else 0, s))
    for ax, (key, label) in zip(axes[0], metrics):
        for g, members in groups.items():
            by_x: dict[str, list[float]] = {}
            for r in members:
                if isinstance(r.get(key), (int, float)):
                    by_x.setdefault(str(r.get(x_key)), []).append(float(r[key]))
            xs = [x for x in xs_all if x in by_x]
            pos = [float(x) if _isnum(x) else xs_all.index(x) for x in xs]
            med = [sorted(by_x[x])[len(by_x[x]) // 2] for x in xs]
            lo = [m - min(by_x[x]) for m, x in zip(med, xs)]
            hi = [max(by_x[x]) - m for m, x in zip(med, xs)]
            name = ", ".join(f"{a}={v}" for a, v in zip(group_axes, g)) or None
            ax.errorbar(pos, med, yerr=[lo, hi], marker="o", capsize=3, label=name)
        if not all(_isnum(x) for x in xs_all):
            ax.set_xticks(range(len(xs_all)), xs_all, rotation=20, fontsize=7)
        ax.set_xlabel(x_label)
        ax.set_ylabel(label)
        if key in ("final_error", "E") and all(isinstance(r.get(key), (int, float)) and r[key] > 0 for r in rows):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    if any(g for g in groups):
        axes[0][0].legend(fontsize=7)
    seeds = sorted({r["seed"] for r in rows})
    fig.suptitle(f"median and min–max over seeds {seeds}" if len(seeds) > 1 else f"seed {seeds[0]}", fontsize=9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def _isnum(s: str) -> bool:
    try:
        return math.isfinite(float(s))
    except ValueError:
        return False
