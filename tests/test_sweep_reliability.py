"""A sweep ends whatever the cluster does, and refuses early what would fail every cell.

- a scheduler killed mid-sweep, or a cluster whose only worker died (a task with retries left):
  the sweep ends with one clear line, every cell in the table (done or failed);
- a scheduler address of a scheme the sweep cannot use: one line naming it, before any work;
- ``mode = "zip"`` obeys the cell limit, as the product does, when the sweep file is read;
- a cost term whose module does not exist fails ``sweep --dry-run`` (found, not imported);
- a foreign checkpoint in a cell folder: the message names the folder and the remedy;
- a URDF edited after the cells were planned: a worker refuses to run another arm;
- SIGINT / SIGTERM of ``underactuated sweep``: no new cell, the table written, one line, 130 / 143.

The cluster tests are real: a ``dask scheduler`` and ``dask worker`` on 127.0.0.1, started here,
and signals sent to a real ``underactuated sweep`` process.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from underactuated import ArmSpec, ScenarioError, UnderactuatedError, generate_urdf
from underactuated.cli import main
from underactuated.sweep import cells, claim, load_sweep, read_table, run_cell, sweep

#: A cell of a fraction of a second (the compiled kernel), for the cells run in this process.
TINY = {"generations": 1, "population": 6, "segments": 5}
#: A cell of about a second: long enough for a signal or a kill mid-sweep.
SLOW = {"generations": 8, "population": 10, "checkpoint_every": 1}


def _write_spec(path: Path, settings: dict, seeds: list[int], extra: str = "") -> Path:
    body = f"scenario = 'paper-4.1-obstacle'\n{extra}[set]\n"
    body += "".join(f"{k} = {json.dumps(v)}\n" for k, v in settings.items())
    body += f"[axes]\nseed = {seeds}\n"
    path.write_text(body)
    return path


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(predicate, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _no_temporaries(out: Path) -> None:
    """Nothing half-written in the sweep folder: every file is whole (``atomic_write``)."""
    assert not [p for p in out.glob(".*.tmp")], list(out.iterdir())


# ------------------------------------------------------------------- 2. scheduler addresses
@pytest.mark.parametrize(
    ("address", "match"),
    [
        ("ucx://127.0.0.1:8786", "the scheme 'ucx://' is not supported"),
        ("inproc://x", "the scheme 'inproc://' is not supported"),
        ("tls://127.0.0.1:8786", "tls:// needs Dask's TLS settings"),
        ("garbage", "is not an address with a port"),
        ("tcp://127.0.0.1:99999", "is not an address with a port"),
    ],
)
def test_an_unusable_scheduler_address_is_one_line_before_any_work(address, match, tmp_path, capsys):
    f = _write_spec(tmp_path / "s.toml", TINY, [0])
    out = tmp_path / "o"
    assert main(["sweep", str(f), "--out", str(out), "--scheduler", address, "--connect-timeout", "1"]) == 2
    line = _error_line(capsys)
    assert match in line and repr(address) in line and "tcp://HOST:PORT" in line, line
    assert not out.exists()
    with pytest.raises(UnderactuatedError, match=match):  # the API too, before the folder is made
        sweep(load_sweep(f), scheduler=address, out=out, progress=False, connect_timeout=1)
    assert not out.exists()


# ------------------------------------------------------------------------ 3. the cell limit
def test_zip_mode_obeys_the_cell_limit_when_the_sweep_is_read(monkeypatch, tmp_path, capsys):
    from underactuated.sweep import spec as spec_module

    seeds = list(range(spec_module.MAX_CELLS + 1))
    for mode in ("zip", "product"):
        with pytest.raises(ScenarioError, match=rf"{len(seeds)} cells \(mode = '{mode}'\); at most"):
            load_sweep({"scenario": "paper-4.1-obstacle", "mode": mode, "axes": {"seed": seeds}})
    # an arm table's list of links counts each arm, in both modes
    monkeypatch.setattr(spec_module, "MAX_CELLS", 3)
    arms = [{"links": [2, 3, 4, 5], "passive": [-1]}]
    for mode, n in (("zip", 4), ("product", 16)):
        with pytest.raises(ScenarioError, match=rf"{n} cells .*at most 3"):
            load_sweep({"scenario": "paper-4.1-free", "mode": mode, "axes": {"arm": arms, "seed": [0, 1, 2, 3]}})
    f = tmp_path / "s.toml"
    f.write_text("scenario = 'paper-4.1-obstacle'\nmode = 'zip'\n[axes]\nseed = [0, 1, 2, 3]\n")
    assert main(["sweep", str(f), "--dry-run"]) == 2
    assert "4 cells (mode = 'zip'); at most 3" in _error_line(capsys)


# --------------------------------------------------------------- 4. a missing cost-term module
def test_a_missing_cost_term_module_fails_the_dry_run_without_importing_any(tmp_path, monkeypatch, capsys):
    marker = tmp_path / "imported"
    (tmp_path / "noisy_terms.py").write_text(
        f"from pathlib import Path\nPath({str(marker)!r}).write_text('ran')\ndef term(raw):\n    return raw.E * 0\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    ok = _write_spec(tmp_path / "ok.toml", TINY | {"cost_terms": ["noisy_terms:term"]}, [0, 1])
    assert main(["sweep", str(ok), "--dry-run"]) == 0
    assert not marker.exists()  # found, not run
    capsys.readouterr()
    for ref, what in (
        ("no_such_terms_xyz:term", "no module 'no_such_terms_xyz'"),
        ("no_such_pkg_xyz.terms:term", "no package 'no_such_pkg_xyz' (of module 'no_such_pkg_xyz.terms')"),
    ):
        bad = _write_spec(tmp_path / "bad.toml", TINY | {"cost_terms": [ref]}, [0, 1])
        assert main(["sweep", str(bad), "--dry-run"]) == 2
        line = _error_line(capsys)
        assert f"cost_terms entry {ref!r}" in line and what in line and "PYTHONPATH" in line, line
    # an axis of cost terms names the axis value; the real sweep refuses it before the folder is made
    spec = {
        "scenario": "paper-4.1-obstacle",
        "set": TINY,
        "axes": {"cost_terms": [["noisy_terms:term"], ["no_such_terms_xyz:term"]]},
    }
    with pytest.raises(ScenarioError, match=r"axis 'cost_terms', value \[\"no_such_terms_xyz:term\"\]"):
        sweep(spec, out=tmp_path / "o", workers=1, progress=False)
    assert not (tmp_path / "o").exists() and not marker.exists()


# ------------------------------------------------------------------ 5. a foreign checkpoint
def test_a_foreign_checkpoint_names_the_cell_folder_and_the_remedy(tmp_path):
    spec = load_sweep({"scenario": "paper-4.1-free", "set": TINY, "axes": {"seed": [0, 1]}})
    todo = cells(spec)
    claim(tmp_path, spec, todo)
    first = run_cell(todo[0], str(tmp_path))
    assert first["status"] == "ok", first["error"]
    foreign = Path(first["run_dir"]) / "checkpoint.json"  # a finished run keeps its checkpoint
    assert foreign.is_file()
    folder = tmp_path / "cells" / todo[1].dirname
    folder.mkdir(parents=True)
    shutil.copy(foreign, folder / "checkpoint.json")  # seed 0's, in seed 1's folder
    for _ in range(2):  # every rerun says the same
        row = run_cell(todo[1], str(tmp_path))
        assert row["status"] == "failed"
        assert f"the cell folder {str(folder)!r} holds a checkpoint.json that is not this cell's" in row["error"]
        assert "seed" in row["error"] and f"delete that cell folder (rm -r {folder})" in row["error"], row["error"]
    shutil.rmtree(folder)  # the remedy works
    assert run_cell(todo[1], str(tmp_path))["status"] == "ok"


# ------------------------------------------------------------- 6. a URDF edited after planning
def test_a_urdf_edited_after_the_cells_were_planned_is_refused(tmp_path):
    urdf = tmp_path / "my_arm.urdf"
    planned = generate_urdf(ArmSpec.uniform(3, passive=[2]))
    urdf.write_text(planned)
    f = tmp_path / "s.toml"
    f.write_text(
        "scenario = 'paper-4.1-obstacle'\n[set]\ngenerations = 1\npopulation = 6\nsegments = 5\n"
        "[axes]\narm = ['my_arm.urdf']\nseed = [0]\n"
    )
    spec = load_sweep(f)
    todo = cells(spec)  # planned: the key covers this arm's URDF text
    out = tmp_path / "out"
    claim(out, spec, todo)
    urdf.write_text(generate_urdf(ArmSpec.uniform(3, passive=[2], mass=2.0)))  # edited meanwhile
    row = run_cell(todo[0], str(out))
    assert row["status"] == "failed"
    assert f"the robot {str(urdf.resolve())!r} is not the arm this cell was planned with" in row["error"]
    assert "restore it, or run the sweep again" in row["error"], row["error"]
    assert not (Path(row["run_dir"]) / "result.json").exists()
    urdf.write_text(planned)  # restored: the planned arm runs
    row = run_cell(todo[0], str(out))
    assert row["status"] == "ok", row["error"]
    saved = json.loads((Path(row["run_dir"]) / "result.json").read_text())
    assert (Path(row["run_dir"]) / "robot.urdf").read_text() == planned
    assert saved["seed"] == 0


# ------------------------------------------------------------------ 1. a cluster that dies
def _scheduler(port: int, env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        ["dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )


def _worker(address: str, *extra: str, env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        ["dask", "worker", address, "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard", *extra],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
    )


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait()


@pytest.mark.slow
@pytest.mark.faults
def test_a_scheduler_killed_mid_sweep_ends_with_one_line_and_the_table(tmp_path):
    pytest.importorskip("distributed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_scheduler(port)]
    try:
        procs.append(_worker(address))
        seeds = list(range(6))
        f = _write_spec(tmp_path / "s.toml", SLOW, seeds)
        out = tmp_path / "out"
        client = subprocess.Popen(
            [sys.executable, "-m", "underactuated", "sweep", str(f), "--out", str(out), "--scheduler", address],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        procs.append(client)
        _wait(lambda: list(out.glob("cells/*/result.json")), 120, "a cell to finish")
        procs[0].kill()  # the scheduler, mid-sweep
        try:
            _, err = client.communicate(timeout=90)
        except subprocess.TimeoutExpired:
            pytest.fail("the sweep did not end within 90 s of its scheduler's death")
    finally:
        _stop(procs)
    assert client.returncode == 2, err
    assert "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"underactuated sweep: error: lost the Dask scheduler at {address}: "), last
    assert f"recorded as failed in {out / 'table.csv'}" in last and "run the same sweep again" in last
    table = read_table(out)
    assert sorted(r["axis.seed"] for r in table.rows) == seeds  # every cell, done or failed
    ok = [r for r in table.rows if r["status"] == "ok"]
    assert ok and all((Path(r["run_dir"]) / "result.json").is_file() for r in ok)
    failed = [r for r in table.rows if r["status"] == "failed"]
    assert failed and all(f"not finished: lost the Dask scheduler at {address}" in r["error"] for r in failed)
    _no_temporaries(out)


KILLER = """\
import os
import signal
from pathlib import Path


def kill_my_worker(raw):
    mark = Path(os.environ["KILL_MARK"])
    if not mark.exists():  # the first cell's worker process, once
        mark.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return raw.E * 0
"""

#: The sweep in a process of its own (bounded by the test's timeout), with short waits for workers.
DRIVER = """\
import sys
from underactuated.sweep import sweep
try:
    from underactuated.sweep import watch
    watch.NO_WORKERS_WAIT, watch.PROBE_EVERY = 3.0, 0.5
except ImportError:  # a version without the bounded wait: it runs as it is
    pass
try:
    sweep({spec!r}, scheduler={address!r}, out={out!r}, progress=False)
except Exception as exc:
    print(f"{{type(exc).__name__}}: {{exc}}")
    sys.exit(3)
"""


@pytest.mark.slow
@pytest.mark.faults
def test_a_worker_killed_with_retries_left_and_none_to_take_over_still_ends(tmp_path):
    """The scheduler gives up on the task at the first death (KilledWorker), the sweep resubmits
    it (retries left), and no worker is left to run it: the sweep ends, the cells failed."""
    pytest.importorskip("distributed")
    (tmp_path / "killer.py").write_text(KILLER)
    env = os.environ | {
        "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
        "KILL_MARK": str(tmp_path / "killed"),
        "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0",
    }
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    out = tmp_path / "out"
    spec = {"scenario": "paper-4.1-obstacle", "set": TINY | {"cost_terms": ["killer:kill_my_worker"]}}
    spec["axes"] = {"seed": [0, 1]}
    procs = [_scheduler(port, env)]
    try:
        procs.append(_worker(address, "--no-nanny", env=env))  # killed, it does not come back
        code = DRIVER.format(spec=spec, address=address, out=str(out))
        try:
            p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
        except subprocess.TimeoutExpired:
            pytest.fail("the sweep did not end within 120 s of its only worker's death")
    finally:
        _stop(procs)
    assert (tmp_path / "killed").is_file()  # the worker did die in the cell
    assert p.returncode == 3, p.stdout + p.stderr
    assert f"ClusterLost: the Dask scheduler at {address} has had no worker for" in p.stdout
    assert "start workers (dask worker" in p.stdout
    assert "resubmitted (1 of 2)" in (out / "sweep.log").read_text()
    table = read_table(out)
    assert [r["status"] for r in table.rows] == ["failed", "failed"]
    assert all("no worker for" in r["error"] for r in table.rows)


# ------------------------------------------------------------------------ 7. SIGINT, SIGTERM
def _locks(out: Path) -> list[str]:
    return [lock.parent.name for lock in out.glob("cells/*/.lock")]


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_the_sweep_writes_the_table_and_says_one_line(sig, code, tmp_path):
    pytest.importorskip("distributed")
    seeds = [0, 1, 2, 3, 4, 5]
    f = _write_spec(tmp_path / "s.toml", SLOW, seeds)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "underactuated", "sweep", str(f), "--out", str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait(lambda: list(out.glob("cells/*/result.json")) and _locks(out), 120, "a cell done and one running")
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=90)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    name = signal.Signals(sig).name
    assert lines[0].startswith(f"underactuated sweep: interrupted by {name}: "), lines[0]
    assert f"cells finished, the others not run; wrote {out / 'table.csv'}" in lines[0]
    assert "continue with: underactuated sweep" in lines[0]
    table = read_table(out)
    assert sorted(r["axis.seed"] for r in table.rows) == seeds
    ok = [r for r in table.rows if r["status"] == "ok"]
    assert 0 < len(ok) < len(seeds) and all((Path(r["run_dir"]) / "result.json").is_file() for r in ok)
    assert f"interrupted by {name}: {len(ok)} of {len(seeds)} cells finished" in lines[0]
    assert all("interrupted by" in r["error"] for r in table.rows if r["status"] == "failed")
    _no_temporaries(out)
    # the same command goes on from there: the finished cells are kept
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    kept = re.findall(r"(\d+) complete already", (out / "sweep.log").read_text())[-1]
    assert int(kept) >= len(ok)  # (a cell running at the signal may finish while the cluster closes)
    assert [r["status"] for r in read_table(out).rows] == ["ok"] * len(seeds)
