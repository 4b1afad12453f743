"""Every course notebook runs top to bottom (nbclient) with the small GA budget, and is committed
with its outputs stripped."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason='notebook tests need the test extra: pip install ".[test]"')
nbclient = pytest.importorskip("nbclient", reason='notebook tests need the test extra: pip install ".[test]"')
pytest.importorskip("ipykernel", reason='notebook tests need the test extra: pip install ".[test]"')

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
PATHS = sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
CELL_TIMEOUT = 300  # s, per cell: the small GA budget takes seconds, a loaded 2-core CI machine more


def test_the_course_is_complete():
    assert [p.name[:2] for p in PATHS] == ["01", "02", "03", "04", "05", "06", "07", "08", "09"], [
        p.name for p in PATHS
    ]


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_notebook_is_stripped(path: Path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, f"{path.name}: outputs not stripped"


@pytest.mark.slow
@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_notebook_runs(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("UNDERACTUATED_NOTEBOOK_BUDGET", "small")
    monkeypatch.setenv("MPLBACKEND", "agg")
    # ipykernel's kernel.json starts "python": make that the interpreter running the tests
    monkeypatch.setenv("PATH", str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""))
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # quiet debugpy in the kernel
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(tmp_path)}},  # the kernel's working directory
    )
    start = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - start
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    if any(
        "optimize(" in c.source and "progress=False" not in c.source for c in nb.cells if c.cell_type == "code"
    ):  # the default progress in Jupyter is the bar
        streams = "".join(
            o.get("text", "")
            for c in nb.cells
            if c.cell_type == "code"
            for o in c.outputs
            if o.output_type == "stream" and o.get("name") == "stderr"
        )
        assert "gen  best" in streams and "rollouts/s" in streams, "no progress bar in the notebook's output"
    html = sorted((tmp_path / "output").glob("*.html"))
    assert html, "each notebook writes its meshcat scene as HTML into output/"
    assert all(p.stat().st_size > 100_000 for p in html)
    print(f"{path.name}: {elapsed:.1f} s")
