"""Sweeps on Dask: a cell equals the same run made alone, bit for bit; a killed worker or a killed
client loses and duplicates nothing; bad input is refused before any cell starts.

Real Dask throughout: an embedded LocalCluster of worker processes, and a `dask scheduler` with
two `dask worker` processes on 127.0.0.1 started here.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from underactuated import Result, ScenarioError, UnderactuatedError, UnknownName, load_scenario, optimize
from underactuated.sweep import cells, claim, connect, load_sweep, read_table, sweep

if os.environ.get("CI"):  # CI installs every extra: a missing one fails there instead of skipping
    import distributed  # noqa: F401
else:
    pytest.importorskip("distributed", reason='the sweep extra is not installed: pip install ".[sweep]"')

pytestmark = pytest.mark.slow

#: Small budgets: a cell takes a fraction of a second with the compiled kernel.
SMALL = {"generations": 3, "population": 10, "checkpoint_every": 1}
#: The Pinocchio engine with a few generations: a cell lasts seconds, long enough to be killed mid-way.
SLOW = {"generations": 6, "population": 10, "segments": 10, "checkpoint_every": 1, "backend": "pinocchio"}
#: Metrics that time the run (the only ones a sweep cell may differ in from a run made alone).
TIMING = {"wall_time_s", "setup_s"}


def spec6() -> dict:
    return {"scenario": "paper-4.1-obstacle", "set": SMALL, "axes": {"seed": [0, 1, 2], "segments": [10, 20]}}


def alone(name: str, seed: int, **settings) -> dict:
    """The run made one by one (the API `underactuated run` calls), as result.json-like data."""
    r = optimize(load_scenario(name, **settings), seed=seed, progress=False)
    return {"genes": r.genes.tolist(), "metrics": r.metrics}


def same_run(row: dict, ref: dict) -> None:
    assert row["status"] == "ok", row["error"]
    assert row["genes"] == ref["genes"]
    for key, value in ref["metrics"].items():
        if key not in TIMING:
            assert row[key] == value, key


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """The 6-cell sweep on an embedded LocalCluster of 2 worker processes."""
    out = tmp_path_factory.mktemp("sweep") / "six"
    seen = []
    table = sweep(spec6(), out=out, workers=2, progress=False, on_row=seen.append)
    return out, table, seen


def test_a_local_cluster_sweep_equals_the_runs_made_one_by_one(swept):
    out, table, seen = swept
    assert len(table) == 6 and len(seen) == 6
    assert [r["index"] for r in table.rows] == list(range(6))
    assert len({r["worker"] for r in table.rows}) == 2  # both worker processes ran cells
    for row in table.rows:
        ref = alone("paper-4.1-obstacle", row["axis.seed"], segments=row["axis.segments"], **SMALL)
        same_run(row, ref)
        assert not row["reused"]
    # the files: every row in CSV and JSON lines, the Markdown table and the summary figure
    assert read_table(out).rows == table.rows
    csv_lines = (out / "table.csv").read_text().splitlines()
    assert len(csv_lines) == 7 and csv_lines[0].startswith("cell,index,status")
    assert (out / "table.md").read_text().count("\n") == 8
    assert (out / "figures" / "summary.png").read_bytes()[:4] == b"\x89PNG"
    log = (out / "sweep.log").read_text()
    assert "6 cells, 0 complete already, 6 to run" in log and "[6/6]" in log


def test_a_cell_equals_underactuated_run_bit_for_bit(swept, tmp_path):
    from underactuated.cli import main

    out, table, _ = swept
    row = table.rows[3]  # seed 1, K = 20
    argv = ["run", "paper-4.1-obstacle", "--seed", "1", "--out", str(tmp_path / "run"), "--quiet", "--no-figures"]
    argv += [f"--set={k}={v}" for k, v in (SMALL | {"segments": 20}).items()]
    main(argv)
    ran = json.loads((tmp_path / "run" / "result.json").read_text())
    cell = json.loads((Path(row["run_dir"]) / "result.json").read_text())
    assert (row["axis.seed"], row["axis.segments"]) == (1, 20)
    assert cell["genes"] == ran["genes"] and cell["config"] == ran["config"] and cell["history"] == ran["history"]
    assert {k: v for k, v in cell["metrics"].items() if k not in TIMING} == {
        k: v for k, v in ran["metrics"].items() if k not in TIMING
    }


def test_a_rerun_skips_every_complete_cell(swept):
    out, table, _ = swept
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("cells/*/result.json")}
    again = sweep(spec6(), out=out, workers=2, progress=False)
    assert all(r["reused"] for r in again.rows)
    assert [r["genes"] for r in again.rows] == [r["genes"] for r in table.rows]
    assert {p: p.stat().st_mtime_ns for p in out.glob("cells/*/result.json")} == stamps


def test_an_output_folder_of_another_sweep_is_refused(swept, tmp_path):
    out, _, _ = swept
    other = spec6() | {"axes": {"seed": [5]}}
    with pytest.raises(UnderactuatedError, match="holds another sweep"):
        sweep(other, out=out, progress=False)
    (tmp_path / "junk.txt").write_text("x")
    with pytest.raises(UnderactuatedError, match="not empty and holds no sweep"):
        sweep(other, out=tmp_path, progress=False)


def test_a_cell_that_fails_is_recorded_and_the_others_finish(tmp_path):
    spec = load_sweep({"scenario": "paper-4.1-obstacle", "set": SMALL, "axes": {"seed": [0, 1, 2]}})
    todo = cells(spec)
    claim(tmp_path, spec, todo)
    (tmp_path / "cells").mkdir()
    (tmp_path / "cells" / todo[1].dirname).write_text("a file where the cell's directory goes")
    table = sweep(spec, out=tmp_path, workers=1, progress=False)
    status = [r["status"] for r in table.rows]
    assert status == ["ok", "failed", "ok"]
    assert "FileExistsError" in table.rows[1]["error"] or "NotADirectoryError" in table.rows[1]["error"]
    assert "failed: " in (tmp_path / "table.md").read_text()


def test_generated_arms_and_a_scenario_axis(tmp_path):
    spec = {
        "set": SMALL | {"segments": 8},
        "mode": "product",
        "axes": {"scenario": ["paper-4.1-free"], "arm": [{"links": [2, 4], "passive": [-1]}]},
    }
    table = sweep(spec, out=tmp_path, workers=1, progress=False)
    assert [r["n_joints"] for r in table.rows] == [2, 4]
    assert [r["axis.arm"] for r in table.rows] == ["2 links, passive joint2", "4 links, passive joint4"]
    for row in table.rows:
        assert row["status"] == "ok", row["error"]
        assert len(row["final_q"]) == row["n_joints"]
        assert (Path(row["run_dir"]) / "arm.urdf").is_file()  # the run directory holds its arm


#: A worker preload (a real Dask hook) that logs, as the worker closes, the error a heartbeat cut
#: short by the teardown logs: the noise a sweep that went well must not print (issue 30).
CUT_HEARTBEAT = """
import logging
from pathlib import Path

from distributed.comm.core import CommClosedError

def dask_teardown(worker):
    try:
        raise CommClosedError("in <TCP (closed) ConnectionPool.heartbeat_worker>: Stream is closed")
    except OSError:
        logging.getLogger("distributed.worker").exception("Failed to communicate with scheduler during heartbeat.")
    Path(MARK).write_text("yes")
"""


def test_a_sweep_that_went_well_ends_without_a_dask_traceback(tmp_path):
    preload = tmp_path / "cut_heartbeat.py"
    preload.write_text(f"MARK = {str(tmp_path / 'torn-down')!r}\n{CUT_HEARTBEAT}")  # Dask copies the file
    f = _write_spec(tmp_path / "s.toml", {"generations": 1, "population": 6}, [0])
    env = os.environ | {"DASK_DISTRIBUTED__WORKER__PRELOAD": json.dumps([str(preload)])}
    for i in range(3):  # the real race struck 1 sweep in 3 where it was seen
        (tmp_path / "torn-down").unlink(missing_ok=True)
        cmd = [
            sys.executable,
            "-m",
            "underactuated",
            "sweep",
            str(f),
            "--out",
            str(tmp_path / f"o{i}"),
            "--workers",
            "2",
        ]
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=180, env=env)
        assert p.returncode == 0, p.stderr
        assert "1 ok, 0 failed" in p.stderr
        assert "Traceback" not in p.stderr and "CommClosedError" not in p.stderr, p.stderr
        assert "Failed to communicate" not in p.stderr, p.stderr
        assert (tmp_path / "torn-down").read_text() == "yes"  # the workers' teardown did run (and log)


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("axes", "match"),
    [
        ({"segmnts": [10]}, "unknown sweep axis 'segmnts'"),
        ({"seed": []}, "axis 'seed' is empty"),
        ({"segments": [10, 0]}, "axis 'segments', value 0"),
        ({"seed": [0, -1]}, "axis 'seed', value -1"),
        ({"arm": ["paper-3r", {"links": 1, "passive": [0]}]}, "axis 'arm', value"),
        ({"scenario": ["paper-4.1-free", "no-such-scenario"]}, "axis 'scenario', value 'no-such-scenario'"),
        ({"arm": [{"links": [], "passive": [-1]}]}, r"links = \[\]"),
        ({"arm": [{"links": 3, "passive": [-4]}]}, "passive index -4 is out of range for 3 joints"),
        ({"arm": [{"links": 3, "passive": [0], "lengths": [1, 1, 1]}]}, r"unknown arm keys \['lengths'\].*'length'"),
        ({"arm": [{"robot": "paper-3r", "passive": 7}]}, "passive index 7 is out of range"),
        ({"weights": [[1.0, 2.0]]}, "axis 'weights', value"),
    ],
)
def test_bad_axes_are_refused_naming_the_axis_before_any_cell(axes, match, tmp_path):
    with pytest.raises((ScenarioError, UnknownName), match=match):
        sweep({"scenario": "paper-4.1-obstacle", "axes": axes}, out=tmp_path / "o", progress=False)
    assert not (tmp_path / "o").exists()  # nothing was started


def test_bad_sweep_files_are_refused(tmp_path):
    with pytest.raises(ScenarioError, match=r"unknown sweep keys \['axis'\].*; did you mean 'axes'\?"):
        load_sweep({"scenario": "paper-4.1-obstacle", "axis": {"seed": [0]}})
    with pytest.raises(ScenarioError, match="equal length"):
        cells(load_sweep({"scenario": "paper-4.1-obstacle", "mode": "zip", "axes": {"seed": [0, 1], "segments": [5]}}))
    with pytest.raises(ScenarioError, match="mode"):
        load_sweep({"scenario": "paper-4.1-obstacle", "mode": "cross", "axes": {"seed": [0]}})
    with pytest.raises(ScenarioError, match="duplicate cells"):
        cells(load_sweep({"scenario": "paper-4.1-obstacle", "axes": {"seed": [1, 1]}}))
    bad = tmp_path / "bad.toml"
    bad.write_text("scenario = 'paper-4.1-obstacle'\n[axes\n")
    with pytest.raises(ScenarioError, match="not readable TOML"):
        load_sweep(bad)


def test_set_errors_name_the_set_table():
    with pytest.raises(ScenarioError, match=r"\[set\]: unknown scenario setting 'generatons'"):
        cells(load_sweep({"scenario": "paper-4.1-obstacle", "set": {"generatons": 3}, "axes": {"seed": [0]}}))


def test_arm_tables_expand_in_axis_order_and_zip_counts_each_arm():
    arms = {"links": [2, 3], "passive": [-1]}
    crossed = cells(load_sweep({"scenario": "paper-4.1-obstacle", "axes": {"arm": [arms], "seed": [0, 1]}}))
    assert [c.label() for c in crossed] == [  # the first axis varies slowest, the arms included
        "arm=2 links, passive joint2, seed=0",
        "arm=2 links, passive joint2, seed=1",
        "arm=3 links, passive joint3, seed=0",
        "arm=3 links, passive joint3, seed=1",
    ]
    zipped = cells(
        load_sweep({"scenario": "paper-4.1-obstacle", "mode": "zip", "axes": {"arm": [arms], "seed": [0, 1]}})
    )
    assert [c.label() for c in zipped] == ["arm=2 links, passive joint2, seed=0", "arm=3 links, passive joint3, seed=1"]
    # the per-joint settings of the 3-joint base adapted to the 2-joint arm, kept for the 3-joint one
    assert [c.config["x0"] for c in zipped] == [[0.0] * 4, [0.0] * 6]
    assert [c.config["goal"] for c in zipped] == [[1.0, 1.0, 0.0, 0.0], [1.0, 1.0, 1.0, 0.0, 0.0, 0.0]]
    assert [c.config["kp"] for c in zipped] == [None, [4.0, 8.0, 14.0]]


def test_a_per_joint_axis_fits_the_arm_it_goes_with():
    spec = {
        "scenario": "paper-4.1-obstacle",
        "axes": {"arm": [{"links": 2, "passive": [-1]}], "x0": [[0, 0, 0, 0], [0.1, 0, 0, 0]]},
    }
    assert [c.config["x0"] for c in cells(load_sweep(spec))] == [[0, 0, 0, 0], [0.1, 0, 0, 0]]


def test_an_arm_replaces_the_base_passive_joints(tmp_path):
    base = tmp_path / "base.toml"
    text = (Path(__file__).parents[1] / "underactuated" / "scenarios" / "paper-4.1-obstacle.toml").read_text()
    base.write_text('passive = ["joint2"]\n' + text)
    spec = load_sweep(
        {
            "scenario": str(base),
            "axes": {"arm": [{"links": 3, "passive": [0]}, {"robot": "paper-3r", "passive": [-1]}, "paper-3r"]},
        }
    )
    todo = cells(spec)
    assert [c.label() for c in todo] == ["arm=3 links, passive joint1", "arm=paper-3r, passive joint3", "arm=paper-3r"]
    assert [c.config["passive"] for c in todo] == [None, [2], None]  # None: the arm's URDF says


def test_a_urdf_file_is_found_from_the_sweep_folder_and_the_key_ignores_where(tmp_path):
    from underactuated import ArmSpec, generate_urdf

    keys = []
    for folder in ("a", "b"):  # the same sweep in two places
        d = tmp_path / folder
        d.mkdir()
        (d / "my_arm.urdf").write_text(generate_urdf(ArmSpec.uniform(3, passive=[2])))
        (d / "s.toml").write_text(
            "scenario = 'paper-4.1-obstacle'\n[set]\nsearch.gains = 'global'\n[axes]\narm = ['my_arm.urdf']\n"
        )
        (cell,) = cells(load_sweep(d / "s.toml"))
        assert cell.config["robot"] == str((d / "my_arm.urdf").resolve())  # absolute: workers find it
        assert cell.config["search"]["gains"] == "global"  # a dotted key of [set]
        keys.append(cell.key)
    assert keys[0] == keys[1]


def test_a_cell_kept_after_a_failed_cross_check_runs_again(tmp_path):
    spec = {"scenario": "paper-4.1-obstacle", "set": SMALL, "axes": {"seed": [0]}}
    first = sweep(spec, out=tmp_path, workers=1, progress=False)
    doc_path = Path(first.rows[0]["run_dir"]) / "result.json"
    doc = json.loads(doc_path.read_text())
    doc["metrics"]["cross_check"]["agree"] = False  # what an EngineMismatch leaves behind
    doc_path.write_text(json.dumps(doc))
    again = sweep(spec, out=tmp_path, workers=1, progress=False)
    assert not again.rows[0]["reused"] and again.rows[0]["genes"] == first.rows[0]["genes"]


def test_a_lock_left_by_a_worker_gone_from_the_cluster_is_broken(tmp_path):
    spec = load_sweep({"scenario": "paper-4.1-obstacle", "set": SMALL, "axes": {"seed": [0]}})
    (cell,) = cells(spec)
    claim(tmp_path, spec, [cell])
    d = tmp_path / "cells" / cell.dirname
    d.mkdir(parents=True)
    (d / ".lock").write_text(json.dumps({"pid": 1, "host": "another-host", "token": "abc"}) + "\n")
    (d / "cell.json").write_text(json.dumps({"key": cell.key, "running_on": "tcp://10.9.9.9:1234"}))
    table = sweep(spec, out=tmp_path, workers=1, progress=False)
    assert table.rows[0]["status"] == "ok", table.rows[0]["error"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_is_a_clear_error_within_seconds():
    port = _free_port()  # nobody listens there
    t = time.perf_counter()
    with pytest.raises(UnderactuatedError, match=f"cannot reach the Dask scheduler at 'tcp://127.0.0.1:{port}'"):
        connect(f"tcp://127.0.0.1:{port}", timeout=3)
    assert time.perf_counter() - t < 15


def test_the_cli_names_an_unreachable_scheduler(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("scenario = 'paper-4.1-obstacle'\n[set]\ngenerations = 1\n[axes]\nseed = [0]\n")
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "underactuated",
            "sweep",
            str(f),
            "--out",
            str(tmp_path / "o"),
            "--scheduler",
            f"tcp://127.0.0.1:{_free_port()}",
            "--connect-timeout",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2
    assert "cannot reach the Dask scheduler" in p.stderr and "within 1 s" in p.stderr and "Traceback" not in p.stderr


def test_without_dask_the_error_says_what_to_install(tmp_path):
    code = (
        "import sys; sys.modules['distributed'] = None\n"
        "from underactuated.sweep import sweep\n"
        "try:\n"
        f"    sweep({{'scenario': 'paper-4.1-obstacle', 'axes': {{'seed': [0]}}}}, out={str(tmp_path / 'o')!r})\n"
        "except Exception as e:\n"
        "    print(type(e).__name__, e)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert "UnderactuatedError" in p.stdout and "pip install" in p.stdout and "[sweep]" in p.stdout


# ------------------------------------------------------------------------------ faults
def _write_spec(path: Path, settings: dict, seeds: list[int]) -> Path:
    body = "scenario = 'paper-4.1-obstacle'\n[set]\n"
    body += "".join(f"{k} = {json.dumps(v)}\n" for k, v in settings.items())
    body += f"[axes]\nseed = {seeds}\n"
    path.write_text(body)
    return path


def _locks(out: Path) -> list[tuple[int, str]]:
    """(PID, cell) of every cell in progress (its run lock)."""
    held = []
    for lock in out.glob("cells/*/.lock"):
        try:
            held.append((json.loads(lock.read_text())["pid"], lock.parent.name))
        except (OSError, ValueError, KeyError):
            pass
    return held


def _wait(predicate, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _valid_and_equal(out: Path, seeds: list[int], settings: dict, check: set[str]) -> None:
    """Every cell once and valid; the cells in ``check`` (the interrupted ones) equal to the run
    made alone."""
    from underactuated import Result

    table = read_table(out)
    assert sorted(r["axis.seed"] for r in table.rows) == seeds  # nothing lost, nothing twice
    assert len({r["cell"] for r in table.rows}) == len(seeds) == len(list(out.glob("cells/*/result.json")))
    assert check <= {r["cell"] for r in table.rows}
    for row in table.rows:
        assert row["status"] == "ok", row["error"]
        res = Result.load(row["run_dir"])  # every cell is a valid run directory
        assert np.array_equal(res.genes, row["genes"])
        if row["cell"] in check:
            same_run(row, alone("paper-4.1-obstacle", row["axis.seed"], **settings))


@pytest.mark.faults
def test_a_worker_killed_mid_cell_loses_and_duplicates_nothing(tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [
        subprocess.Popen(
            ["dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    ["dask", "worker", address, "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"],
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        seeds = [0, 1, 2, 3]
        f = _write_spec(tmp_path / "s.toml", SLOW, seeds)
        out = tmp_path / "out"
        client = subprocess.Popen(
            [sys.executable, "-m", "underactuated", "sweep", str(f), "--out", str(out), "--scheduler", address],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        # a cell in progress holds its run lock: kill the worker process that holds it
        # kill it once it has a checkpoint (the run lock says who runs it)
        victim, cell = _wait(
            lambda: [(p, c) for p, c in _locks(out) if (out / "cells" / c / "checkpoint.json").is_file()],
            120,
            "a cell to checkpoint",
        )[0]
        assert victim not in (p.pid for p in procs)  # a worker process, not the scheduler or a nanny
        os.kill(victim, signal.SIGKILL)
        stdout, stderr = client.communicate(timeout=300)
        assert client.returncode == 0, stderr
        assert "4 cells ok, 0 failed" in stdout
        _valid_and_equal(out, seeds, SLOW, {cell})
        (row,) = [r for r in read_table(out).rows if r["cell"] == cell]
        assert row["resumed"]  # it went on from the killed worker's checkpoint
    finally:
        for p in procs:
            p.kill()
            p.wait()


@pytest.mark.faults
def test_a_task_that_dies_with_its_worker_is_resubmitted(tmp_path):
    """With no failures allowed by the scheduler, a killed worker makes Dask give up on the task
    (KilledWorker); the sweep resubmits it and the cell completes from its checkpoint."""
    import threading

    import dask
    import distributed

    seeds = [0, 1]
    out = tmp_path / "out"
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0")
    client = distributed.Client(cluster)
    killed = []

    def kill_one():
        pid, cell = _wait(lambda: _locks(out), 120, "a cell to start")[0]
        os.kill(pid, signal.SIGKILL)
        killed.append(cell)

    try:
        killer = threading.Thread(target=kill_one)
        killer.start()
        table = sweep(
            {"scenario": "paper-4.1-obstacle", "set": SLOW, "axes": {"seed": seeds}}, client, out=out, progress=False
        )
        killer.join()
    finally:
        client.close()
        cluster.close()
    assert "resubmitted (1 of 2)" in (out / "sweep.log").read_text()
    assert [r["status"] for r in table.rows] == ["ok", "ok"]
    _valid_and_equal(out, seeds, SLOW, set(killed))


@pytest.mark.faults
def test_a_killed_sweep_client_reruns_only_the_missing_cells(tmp_path):
    seeds = [0, 1, 2, 3]
    f = _write_spec(tmp_path / "s.toml", SLOW, seeds)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "underactuated", "sweep", str(f), "--out", str(out), "--workers", "2"]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait(lambda: list(out.glob("cells/*/result.json")) and _locks(out), 180, "a cell done and one running")
        first.send_signal(signal.SIGKILL)
        first.wait()
    finally:
        first.kill()
    _wait(lambda: not _locks_alive(out), 30, "the killed client's workers to end")
    done = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("cells/*/result.json")}
    cut = {c for _, c in _locks(out)}  # cells the kill interrupted
    assert 0 < len(done) < len(seeds) and cut
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert f"{len(done)} complete already, {len(seeds) - len(done)} to run" in p.stderr
    assert {
        q.parent.name: q.stat().st_mtime_ns for q in out.glob("cells/*/result.json") if q.parent.name in done
    } == done  # the finished cells were not run again
    _valid_and_equal(out, seeds, SLOW, cut)


def _locks_alive(out: Path) -> list[int]:
    from underactuated.rundir import _pid_alive

    return [pid for pid, _ in _locks(out) if _pid_alive(pid)]


def test_a_generated_arms_gravity_reaches_its_cell(tmp_path):
    # a URDF holds no gravity: the arm table's goes with the cell as its scenario key
    arms = [{"links": 2, "passive": [-1], "plane": "vertical", "gravity": 3.7}, {"links": 2, "passive": [-1]}]
    spec = {"set": SMALL | {"segments": 8}, "scenario": "paper-4.1-free", "axes": {"arm": arms}}
    assert [c.config.get("gravity") for c in cells(load_sweep(spec))] == [3.7, None]
    table = sweep(spec, out=tmp_path, workers=1, progress=False)
    for row, g in zip(table.rows, ([0.0, 0.0, -3.7], [0.0, 0.0, -9.81]), strict=True):
        assert row["status"] == "ok", row["error"]
        doc = json.loads((Path(row["run_dir"]) / "result.json").read_text())
        assert doc["robot"]["model"]["gravity"] == g
        assert Result.load(row["run_dir"]).scenario.arm.gravity.tolist() == g
