"""A sweep's table without Dask: two real cells run in this process (``run_cell``, the task a
worker runs), their rows as a ``SweepTable`` and its pandas DataFrame; without pandas, the error
names the extra that installs it."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from underactuated.exceptions import MissingDependency
from underactuated.sweep import SweepTable, cells, claim, load_sweep, run_cell

if os.environ.get("CI"):  # CI installs the sweep extra: a missing pandas fails there instead of skipping
    import pandas as pd
else:
    pd = pytest.importorskip("pandas", reason='the sweep extra is not installed: pip install ".[sweep]"')


@pytest.fixture(scope="module")
def table(tmp_path_factory) -> SweepTable:
    spec = load_sweep(
        {
            "scenario": "paper-4.1-free",
            "set": {"generations": 1, "population": 6, "segments": 5},
            "axes": {"seed": [0, 1]},
        }
    )
    out = tmp_path_factory.mktemp("sweep")
    todo = cells(spec)
    claim(out, spec, todo)
    rows = tuple(run_cell(c, str(out)) for c in todo)
    assert [r["status"] for r in rows] == ["ok", "ok"], [r["error"] for r in rows]
    return SweepTable(rows, ("seed",))


def test_to_pandas_has_the_tables_columns_and_rows(table):
    df = table.to_pandas()  # issue 30: a ModuleNotFoundError, pandas being in no extra
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == table.columns and len(df) == len(table) == 2
    assert df["axis.seed"].tolist() == [0, 1] and df["status"].tolist() == ["ok", "ok"]
    assert df["final_error"].tolist() == table.column("final_error")
    assert df["genes"].tolist() == table.column("genes")


def test_without_pandas_to_pandas_names_the_extra(table, tmp_path):
    code = (
        "import sys; sys.modules['pandas'] = None\n"
        "from underactuated.sweep import SweepTable\n"
        "try:\n"
        "    SweepTable(({'cell': 'c', 'index': 0, 'status': 'ok'},), ()).to_pandas()\n"
        "except ImportError as e:\n"
        "    print(type(e).__name__, e)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.stdout.startswith(MissingDependency.__name__), p.stdout + p.stderr
    assert 'pip install ".[sweep]" in a source checkout' in p.stdout and "pip install pandas" in p.stdout
