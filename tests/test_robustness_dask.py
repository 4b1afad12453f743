"""The robustness suite split into tasks: merged reports equal one process's, and the Dask path
(one task per category on a real LocalCluster) gives the same rows and scores."""

from __future__ import annotations

import pytest

from underactuated.exceptions import SimulationError
from underactuated.results import Result
from underactuated.robustness.suite import merge_reports, robustness

FAST = {"engine": "pinocchio", "levels": 2, "reps": 2, "perturbation_runs": 2, "duration": 0.04}


@pytest.fixture(scope="module")
def run_dir(resting_acrobot_run):
    return resting_acrobot_run


def _same(a, b):
    assert a.scores == b.scores and a.overall == b.overall
    strip = lambda rows: [{k: v for k, v in r.items()} for r in rows]  # noqa: E731
    assert strip(a.rows) == strip(b.rows)


def test_merged_category_reports_equal_one_report(run_dir):
    r = Result.load(run_dir)
    ctrl = r.controller(hold=True)
    whole = robustness(r.scenario, ctrl, categories=["u_responsiveness", "delay", "model"], **FAST)
    parts = [robustness(r.scenario, ctrl, categories=[c], **FAST) for c in ("delay", "model", "u_responsiveness")]
    merged = merge_reports(parts, 1.0)
    _same(merged, whole)
    assert merged.settings["categories"] == ["model", "u_responsiveness", "delay"]
    with pytest.raises(SimulationError, match="more than one report"):
        merge_reports([parts[0], parts[0]], 1.0)


@pytest.mark.slow
def test_the_dask_path_gives_the_rows_of_one_process(run_dir, tmp_path):
    """``--scheduler local``: one task per category on a real LocalCluster of 2 processes, in a
    subprocess of its own (a cluster's nannies change this process's numba environment)."""
    pytest.importorskip("distributed", reason='the sweep extra is not installed: pip install ".[sweep]"')
    import json
    import subprocess
    import sys

    flags = ["--engine", "pinocchio", "--levels", "2", "--reps", "2", "--perturbation-runs", "2", "--duration", "0.04"]
    docs = {}
    for name, extra in (("one", []), ("dask", ["--scheduler", "local", "--workers", "2"])):
        out = tmp_path / name
        cmd = [sys.executable, "-m", "underactuated", "robustness", str(run_dir), *flags, *extra, "--out", str(out)]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        docs[name] = json.loads((out / "robustness.json").read_text())
    assert docs["dask"]["scores"] == docs["one"]["scores"] and docs["dask"]["overall"] == docs["one"]["overall"]
    assert docs["dask"]["runs"] == docs["one"]["runs"] and len(docs["one"]["runs"]) == 34
