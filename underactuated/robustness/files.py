"""A robustness ``Report``'s files, each written atomically (``rundir.atomic_write``):

* ``robustness.json``: ``{"format", "engine", "wall_time" (s), "settings", "scores" (category ->
  score), "overall", "counts" (category -> runs), "runs": [row, ...]}``, a row as
  ``suite.Report.rows`` says (non-finite numbers as null);
* ``robustness.csv``: one line per run: ``category, parameter, level, value, rep, delay_steps,
  q1..qn (rad), v1..vn (rad/s), clearance (m), deviation (m), diverged, success, refused``;
* ``robustness.png``: per category the success fraction against its level (model: over the
  parameters at each level index), the score in the panel's title.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..rundir import atomic_write, check_not_run_file, refuse_symlink
from .suite import Report

__all__ = ["FILES", "FORMAT", "figure_png", "report_csv", "report_document", "write_report"]

#: The files ``write_report`` writes.
FILES = ("robustness.json", "robustness.csv", "robustness.png")
#: The ``format`` of ``robustness.json``.
FORMAT = "underactuated-robustness/1"

_X_LABELS = {
    "model": "level index of each parameter's grid",
    "measurement_noise": "velocity noise sigma (rad/s)",
    "u_noise": "torque noise sigma (N m)",
    "u_responsiveness": "response factor k",
    "delay": "delay (s)",
    "perturbation": "run",
}


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def report_document(report: Report) -> dict[str, Any]:
    """The content of ``robustness.json`` (module doc), JSON-ready."""
    return _clean(
        {
            "format": FORMAT,
            "engine": report.engine,
            "wall_time": report.wall_time,
            "settings": report.settings,
            "scores": report.scores,
            "overall": report.overall,
            "counts": report.counts(),
            "runs": [dict(r) for r in report.rows],
        }
    )


def report_csv(report: Report) -> str:
    """The content of ``robustness.csv`` (module doc)."""
    n = int(report.settings["n"])
    head = ["category", "parameter", "level", "value", "rep", "delay_steps"]
    head += [f"q{i + 1}" for i in range(n)] + [f"v{i + 1}" for i in range(n)]
    head += ["clearance", "deviation", "diverged", "success", "refused"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)

    def cell(x: Any) -> str:
        if x is None or (isinstance(x, float) and not math.isfinite(x)):
            return ""
        if isinstance(x, float):
            return repr(x)
        return str(x)

    for r in report.rows:
        final = r["final"] if r["final"] is not None else [None] * (2 * n)
        base = [r["category"], r["parameter"], r["level"], r["value"], r["rep"], r["delay_steps"]]
        tail = [r["clearance"], r["deviation"], r["diverged"], r["success"], r["refused"]]
        w.writerow([cell(x) for x in (*base, *final, *tail)])
    return buf.getvalue()


def figure_png(report: Report) -> bytes:
    """``robustness.png`` (module doc) as PNG bytes (matplotlib, no display needed)."""
    from matplotlib.figure import Figure

    cats = list(report.scores)
    cols = min(3, len(cats))
    rows_n = math.ceil(len(cats) / cols)
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows_n))
    axes = fig.subplots(rows_n, cols, squeeze=False).reshape(-1)
    for ax, cat in zip(axes, cats, strict=False):
        mine = [r for r in report.rows if r["category"] == cat]
        levels = sorted({r["level"] for r in mine})
        xs, ys = [], []
        for level in levels:
            at = [r for r in mine if r["level"] == level]
            xs.append(level if cat == "model" else at[0]["value"])
            ys.append(float(np.mean([r["success"] for r in at])))
        ax.plot(xs, ys, marker="o", ms=3)
        if cat in ("measurement_noise", "u_noise"):
            ax.axhline(0.5, color="grey", lw=0.8, ls="--")
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel(_X_LABELS[cat], fontsize=8)
        ax.set_ylabel("success fraction", fontsize=8)
        ax.set_title(f"{cat}: {report.scores[cat]:.3f}", fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[len(cats) :]:
        ax.set_visible(False)
    fig.suptitle(f"robustness {report.overall:.3f} ({report.engine}, seed {report.settings['seed']})", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def write_report(report: Report, out: str | Path, *, figure: bool = True) -> dict[str, Path]:
    """Write ``FILES`` into the folder ``out`` (made if missing; a symlink is refused), each
    atomically; ``figure=False`` skips the PNG. Returns name -> path."""
    folder = Path(out)
    refuse_symlink(folder, "robustness folder")
    folder.mkdir(parents=True, exist_ok=True)
    docs = {
        "robustness.json": (json.dumps(report_document(report), indent=2, allow_nan=False) + "\n").encode(),
        "robustness.csv": report_csv(report).encode(),
    }
    if figure:
        docs["robustness.png"] = figure_png(report)
    written: dict[str, Path] = {}
    for name, data in docs.items():
        path = check_not_run_file(folder / name, f"robustness {name.split('.')[-1]} file")
        written[name] = atomic_write(path, data)
    return written
