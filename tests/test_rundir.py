"""The run directory on disk: symlinks replaced and never followed, result.json written last as the
commit marker, a lock held per run (stale locks taken over), output checks before any work,
`show --html` kept off the run's files, safe scenario names, and clear errors for damaged runs.
Real files in tmp_path and real processes; no mocks."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import stat
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from underactuated import load_scenario
from underactuated.cli import main
from underactuated.exceptions import UnderactuatedError
from underactuated.results import Generation, Result, load_result, save_result
from underactuated.rundir import (
    CHECKPOINT_FILES,
    FORCE_REPLACES,
    LOCK_FILE,
    RESULT_FILES,
    RunLock,
    check_output_dir,
    safe_run_name,
)
from underactuated.search import result_metrics

GENES_A = [0, 2, 1, 0]
GENES_B = [1, 1, 2, 2]
HISTORY = (Generation(1, 6, 1.0, 1.0, 0.0, 0.5, 1.0), Generation(2, 12, 0.5, 0.5, 0.0, 1.0, None))


def _result(scenario, genes) -> Result:
    genes = np.array(genes)
    tr = scenario.trajectory(genes)
    ev = scenario.score(genes[None, :])
    metrics = result_metrics(scenario, genes, ev, tr, 0.0, 1, 0)
    return Result(scenario, 0, genes, float(ev.fitness[0]), metrics, tr, HISTORY)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper-4.1-obstacle", T=2.0, segments=4)


@pytest.fixture(scope="module")
def result(scenario):
    return _result(scenario, GENES_A)


@pytest.fixture(scope="module")
def other(scenario):
    return _result(scenario, GENES_B)


@pytest.fixture(scope="module")
def saved(result, tmp_path_factory) -> Path:
    return save_result(result, tmp_path_factory.mktemp("saved") / "run")


@pytest.fixture
def run(saved, tmp_path) -> Path:
    """A fresh copy of a complete run directory (figures included) to damage or rewrite."""
    return Path(shutil.copytree(saved, tmp_path / "run"))


def _dead_pid() -> int:
    """The PID of a process that has finished (and been reaped)."""
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(done.stdout)
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    return pid


# ------------------------------------------------------------------------------ symlinks
@pytest.mark.parametrize("name", ["trajectory.npz", "joints.png", "ga_history.png", "result.json"])
def test_a_symlink_at_an_output_is_replaced_and_its_target_untouched(result, tmp_path, name):
    outside = tmp_path / "outside.txt"
    outside.write_bytes(b"not yours")
    out = tmp_path / "run"
    out.mkdir()
    (out / name).symlink_to(outside)
    save_result(result, out, force=True)  # force: the planted result.json counts as an existing one
    assert outside.read_bytes() == b"not yours"
    assert not (out / name).is_symlink() and (out / name).stat().st_size > 100
    assert sorted(p.name for p in out.iterdir()) == sorted(RESULT_FILES)  # no temporary files left
    back = load_result(out)
    np.testing.assert_array_equal(back.genes, GENES_A)


def test_every_output_symlinked_at_once_on_a_forced_rerun(result, other, run, tmp_path):
    targets = {}
    for name in RESULT_FILES:
        targets[name] = tmp_path / f"outside-{name}"
        targets[name].write_text(name)
        (run / name).unlink()
        (run / name).symlink_to(targets[name])
    save_result(other, run, force=True)
    for name, target in targets.items():
        assert target.read_text() == name, name
        assert not (run / name).is_symlink(), name
    np.testing.assert_array_equal(load_result(run).genes, GENES_B)


def test_save_figures_replaces_a_symlinked_figure(result, tmp_path):
    from underactuated.viz.plots import save_figures

    outside = tmp_path / "outside.png"
    outside.write_bytes(b"not yours")
    out = tmp_path / "figs"
    out.mkdir()
    (out / "motion.png").symlink_to(outside)
    assert sorted(save_figures(result, out)) == sorted(n for n in RESULT_FILES if n.endswith(".png"))
    assert outside.read_bytes() == b"not yours" and not (out / "motion.png").is_symlink()
    assert (out / "motion.png").read_bytes().startswith(b"\x89PNG")


def test_a_run_directory_that_is_a_symlink_is_refused(result, tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    for call in (
        lambda: save_result(result, link),
        lambda: check_output_dir(link),
        lambda: RunLock(link).acquire(),
    ):
        with pytest.raises(UnderactuatedError, match="link.*symbolic link"):
            call()
    assert list(real.iterdir()) == []


# ------------------------------------------------------------------------------ commit order
def test_result_json_is_written_last(result, tmp_path):
    run = save_result(result, tmp_path / "run")
    mtimes = {p.name: p.stat().st_mtime_ns for p in run.iterdir()}
    assert set(mtimes) == set(RESULT_FILES)
    assert all(mtimes["result.json"] >= t for t in mtimes.values())
    assert max(mtimes, key=mtimes.get) == "result.json"


def test_a_rerun_that_cannot_write_a_file_leaves_the_old_run_intact(other, run):
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    # a directory where trajectory.npz goes: the rerun fails before anything is replaced ...
    (run / "trajectory.npz").unlink()
    (run / "trajectory.npz").mkdir()
    with pytest.raises(UnderactuatedError, match=r"cannot write .*trajectory.npz.*nothing was replaced"):
        save_result(other, run, force=True)
    # ... the old result.json and every other file are as they were, and no temporary is left
    after = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    assert after == {k: v for k, v in before.items() if k != "trajectory.npz"}
    assert (run / "result.json").read_bytes() == before["result.json"]


def test_a_result_that_cannot_be_written_leaves_the_old_run_intact(result, run):
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    bad = Result(
        result.scenario,
        0,
        result.genes,
        result.fitness,
        {**result.metrics, "E": float("inf")},
        result.trajectory,
        result.history,
    )
    with pytest.raises(UnderactuatedError, match="nothing was written"):
        save_result(bad, run, force=True)
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_a_rerun_without_figures_removes_the_old_figures(other, run):
    (run / "notes.txt").write_text("keep me")
    save_result(other, run, force=True, figures=False)
    assert sorted(p.name for p in run.iterdir()) == [
        "notes.txt",
        "result.json",
        "robot.urdf",
        "trajectory.csv",
        "trajectory.npz",
    ]
    np.testing.assert_array_equal(load_result(run).genes, GENES_B)


def test_an_existing_result_needs_force(result, run):
    with pytest.raises(UnderactuatedError, match="result.json exists"):
        save_result(result, run)


KILLER = textwrap.dedent(
    """
    import sys
    import numpy as np
    from underactuated import load_scenario
    from underactuated.results import Result, save_result
    from underactuated.rundir import RunLock
    from underactuated.search import result_metrics

    sc = load_scenario("paper-4.1-obstacle", T=2.0, segments=4)
    results = []
    for genes in ({a}, {b}):
        genes = np.array(genes)
        tr = sc.trajectory(genes)
        ev = sc.score(genes[None, :])
        results.append(Result(sc, 0, genes, float(ev.fitness[0]), result_metrics(sc, genes, ev, tr, 0.0, 1, 0), tr, ()))
    with RunLock(sys.argv[1]):
        print("ready", flush=True)
        i = 0
        while True:  # reruns until killed, switching results (figures now and then: they are slow)
            save_result(results[i % 2], sys.argv[1], force=True, figures=i % 8 == 7)
            i += 1
    """
)


@pytest.mark.faults
def test_sigkill_during_reruns_never_leaves_a_mixed_run(tmp_path):
    out = tmp_path / "run"
    script = tmp_path / "killer.py"
    script.write_text(KILLER.format(a=GENES_A, b=GENES_B))
    outcomes = []
    for delay in (0.0, 0.01, 0.03, 0.07, 0.15, 0.4):
        proc = subprocess.Popen([sys.executable, str(script), str(out)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
        assert json.loads((out / LOCK_FILE).read_text())["pid"] == proc.pid  # it died holding the lock
        if (out / "result.json").exists():  # a complete run of one result, or none at all
            back = load_result(out)  # (checks that trajectory.npz holds the same genes)
            assert back.genes.tolist() in (GENES_A, GENES_B)
            outcomes.append("complete")
        else:
            with pytest.raises(UnderactuatedError, match="not a run directory"):
                load_result(out)
            outcomes.append("none")
        with RunLock(out):  # the dead writer's lock is stale: taken over silently
            pass
        assert not (out / LOCK_FILE).exists()
    assert len(outcomes) == 6


# ------------------------------------------------------------------------------ RunLock
def test_a_second_lock_is_refused_naming_the_pid(tmp_path):
    out = tmp_path / "run"
    with RunLock(out) as lock:
        holder = json.loads((out / LOCK_FILE).read_text())
        assert holder["pid"] == os.getpid() and holder["host"] == socket.gethostname()
        with pytest.raises(UnderactuatedError, match=rf"run directory {out} is in use by PID {os.getpid()}"):
            RunLock(out).acquire()
        # another process is refused too, with the same message
        code = f"from underactuated.rundir import RunLock\nRunLock({str(out)!r}).acquire()"
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert done.returncode != 0 and f"is in use by PID {os.getpid()}" in done.stderr
        assert lock.held and (out / LOCK_FILE).exists()
    assert not (out / LOCK_FILE).exists()


def test_the_lock_is_removed_when_the_run_raises(tmp_path):
    with pytest.raises(RuntimeError, match="boom"), RunLock(tmp_path / "run"):
        raise RuntimeError("boom")
    assert not (tmp_path / "run" / LOCK_FILE).exists()
    with RunLock(tmp_path / "run"):  # and can be taken again
        pass


@pytest.mark.parametrize("content", ["dead-pid", "empty", "garbage"])
def test_a_stale_lock_is_taken_over(tmp_path, content):
    out = tmp_path / "run"
    out.mkdir()
    text = {
        "dead-pid": json.dumps({"pid": _dead_pid(), "host": socket.gethostname(), "token": "x"}),
        "empty": "",  # its writer died between creating and writing it
        "garbage": "\x00\x01 not a lock",
    }[content]
    (out / LOCK_FILE).write_text(text)
    with RunLock(out):
        assert json.loads((out / LOCK_FILE).read_text())["pid"] == os.getpid()
    assert not (out / LOCK_FILE).exists()


def test_a_lock_of_another_host_is_refused_naming_it(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / LOCK_FILE).write_text(json.dumps({"pid": _dead_pid(), "host": "elsewhere.example", "token": "x"}))
    with pytest.raises(UnderactuatedError, match="in use by PID .* on host 'elsewhere.example'"):
        RunLock(out).acquire()
    assert (out / LOCK_FILE).exists()  # not ours to remove


def test_release_never_removes_another_holders_lock(tmp_path):
    out = tmp_path / "run"
    lock = RunLock(out).acquire()
    (out / LOCK_FILE).unlink()
    other = RunLock(out).acquire()  # e.g. someone deleted the file by hand and started a run
    lock.release()
    assert (out / LOCK_FILE).exists()
    other.release()
    assert not (out / LOCK_FILE).exists()


# ------------------------------------------------------------------------------ output checks
def test_check_output_dir_creates_and_probes_before_any_work(tmp_path):
    out = tmp_path / "a" / "b"
    assert check_output_dir(out) == out and out.is_dir() and list(out.iterdir()) == []
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(UnderactuatedError, match=r"cannot create output directory .*file/run.*Not a directory"):
        check_output_dir(blocker / "run")
    with pytest.raises(UnderactuatedError, match="exists and is not a directory"):
        check_output_dir(blocker)


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes into read-only folders")
def test_check_output_dir_refuses_a_read_only_directory(tmp_path):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        with pytest.raises(UnderactuatedError, match=r"cannot write into output directory .*ro.*Permission denied"):
            check_output_dir(out)
    finally:
        out.chmod(0o700)


@pytest.mark.skipif(not Path("/sys/kernel").is_dir(), reason="needs Linux sysfs")
def test_check_output_dir_refuses_a_directory_nobody_can_write(tmp_path):
    """sysfs takes no new files, not even from root: the probe fails before any work."""
    with pytest.raises(UnderactuatedError, match=r"cannot write into output directory '/sys'"):
        check_output_dir("/sys", force=True)
    with pytest.raises(UnderactuatedError, match=r"cannot create output directory '/sys/underactuated-run'"):
        check_output_dir("/sys/underactuated-run")


def test_force_names_exactly_what_it_replaces(run, result):
    (run / "notes.txt").write_text("mine")
    with pytest.raises(UnderactuatedError) as err:
        check_output_dir(run)
    for name in (*RESULT_FILES, *CHECKPOINT_FILES, "animation.html"):
        assert name in str(err.value), name
    assert set(FORCE_REPLACES) == {*RESULT_FILES, "animation.html", "checkpoint.json", "checkpoint.pkl"}
    check_output_dir(run, force=True)
    save_result(result, run, force=True)
    assert (run / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in run.iterdir()) == sorted([*RESULT_FILES, "notes.txt"])


def test_the_animation_is_written_with_the_result_and_a_stale_one_removed(run, result):
    save_result(result, run, force=True, figures=False, html=True)
    page = run / "animation.html"
    assert page.stat().st_size > 100_000 and "meshcat" in page.read_text().lower()
    assert page.stat().st_mtime_ns <= (run / "result.json").stat().st_mtime_ns  # result.json last
    save_result(result, run, force=True, figures=False)  # a re-run without --html: no stale page beside it
    assert not page.exists()


def test_a_directory_with_only_a_lock_counts_as_empty(tmp_path):
    out = tmp_path / "run"
    with RunLock(out):
        assert check_output_dir(out) == out


# ------------------------------------------------------------------------------ show --html
@pytest.mark.parametrize("name", ["result.json", "trajectory.npz", "motion.png", "checkpoint.json"])
def test_show_html_refuses_the_run_files(run, name, capsys):
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    assert main(["show", str(run), "--html", str(run / name)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and name in err and "error" in err
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_show_html_refuses_a_path_that_leads_to_a_run_file(run, tmp_path, capsys):
    before = (run / "result.json").read_bytes()
    via_link = tmp_path / "page.html"
    via_link.symlink_to(run / "result.json")
    assert main(["show", str(run), "--html", str(via_link)]) == 2
    hard = tmp_path / "hard.html"
    os.link(run / "trajectory.npz", hard)
    assert main(["show", str(run), "--html", str(hard)]) == 2
    assert main(["show", str(run), "--html", str(run / "sub" / ".." / "result.json")]) == 2
    assert (run / "result.json").read_bytes() == before
    capsys.readouterr()


def test_show_html_writes_other_names_even_inside_the_run(run, capsys):
    assert main(["show", str(run), "--html", str(run / "animation.html")]) == 0
    assert (run / "animation.html").stat().st_size > 10_000
    load_result(run)
    capsys.readouterr()


# ------------------------------------------------------------------------------ names
@pytest.mark.parametrize("name", ["paper-4.1-obstacle", "my_run.2", "A-b_c.d", "x"])
def test_safe_names_pass(name):
    assert safe_run_name(name) == name


@pytest.mark.parametrize(
    "name", ["../escape", "a/b", "/abs", "", ".", "..", ".hidden", "a b", "tab\t", "new\nline", "é", "a\\b", "x:y"]
)
def test_unsafe_names_are_refused(name):
    with pytest.raises(UnderactuatedError, match=r"\[A-Za-z0-9\._-\]") as err:
        safe_run_name(name)
    assert repr(name) in str(err.value) and "not starting with '.'" in str(err.value)


def test_non_string_names_are_refused():
    for name in (None, 42, b"run"):
        with pytest.raises(UnderactuatedError, match="cannot name a run directory"):
            safe_run_name(name)


# ------------------------------------------------------------------------------ damaged runs
def _rewrite_json(run: Path, change) -> None:
    doc = json.loads((run / "result.json").read_text())
    doc = change(doc)
    (run / "result.json").write_text(json.dumps(doc))


def _rewrite_npz(run: Path, change) -> None:
    with np.load(run / "trajectory.npz") as data:
        arrays = {k: data[k] for k in data.files}
    change(arrays)
    np.savez(run / "trajectory.npz", **arrays)


def _truncate(path: Path, keep: float) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def _corrupt_middle(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[200:260] = b"\0" * 60
    path.write_bytes(bytes(data))


DAMAGE = {
    # result.json
    "json-empty-object": ("result.json", lambda r: (r / "result.json").write_text("{}"), "lacks config"),
    "json-list": ("result.json", lambda r: (r / "result.json").write_text("[1, 2]"), "JSON list"),
    "json-string": ("result.json", lambda r: (r / "result.json").write_text('"run"'), "JSON str"),
    "json-null": ("result.json", lambda r: (r / "result.json").write_text("null"), "JSON NoneType"),
    "json-truncated": ("result.json", lambda r: _truncate(r / "result.json", 0.5), "not valid JSON"),
    "json-empty-file": ("result.json", lambda r: (r / "result.json").write_bytes(b""), "not valid JSON"),
    "json-not-utf8": ("result.json", lambda r: (r / "result.json").write_bytes(b"\xff\xfe{}"), "not valid JSON"),
    "no-metrics": (
        "result.json",
        lambda r: _rewrite_json(r, lambda d: {k: v for k, v in d.items() if k != "metrics"}),
        "lacks metrics",
    ),
    "seed-string": ("result.json", lambda r: _rewrite_json(r, lambda d: {**d, "seed": "a"}), "'seed' must be"),
    "seed-bool": ("result.json", lambda r: _rewrite_json(r, lambda d: {**d, "seed": True}), "'seed' must be"),
    "genes-table": ("result.json", lambda r: _rewrite_json(r, lambda d: {**d, "genes": {"a": 1}}), "'genes' must be"),
    "genes-floats": (
        "result.json",
        lambda r: _rewrite_json(r, lambda d: {**d, "genes": [0.5, 1, 2, 0]}),
        "'genes' must be",
    ),
    "genes-short": ("result.json", lambda r: _rewrite_json(r, lambda d: {**d, "genes": [0, 1]}), "'genes' must be 4"),
    "genes-no-psc": (
        "result.json",
        lambda r: _rewrite_json(r, lambda d: {**d, "genes": [0, 1, 2, 9]}),
        "PSC indices below 3",
    ),
    "metrics-list": ("result.json", lambda r: _rewrite_json(r, lambda d: {**d, "metrics": [1]}), "'metrics' must be"),
    "fitness-string": (
        "result.json",
        lambda r: _rewrite_json(r, lambda d: {**d, "metrics": {**d["metrics"], "fitness": "low"}}),
        "finite number 'fitness'",
    ),
    "config-list": ("result.json", lambda r: _rewrite_json(r, lambda d: {**d, "config": [1]}), "'config' must be"),
    "config-empty": ("result.json", lambda r: _rewrite_json(r, lambda d: {**d, "config": {}}), "not a valid scenario"),
    "config-wrong-type": (
        "result.json",
        lambda r: _rewrite_json(r, lambda d: {**d, "config": {**d["config"], "segments": "four"}}),
        "not a valid scenario",
    ),
    "config-goal-table": (
        "result.json",
        lambda r: _rewrite_json(r, lambda d: {**d, "config": {**d["config"], "goal": {"a": 1}}}),
        "not a valid scenario",
    ),
    "history-string": (
        "result.json",
        lambda r: _rewrite_json(r, lambda d: {**d, "history": "long"}),
        "'history' must be",
    ),
    "history-entry": (
        "result.json",
        lambda r: _rewrite_json(r, lambda d: {**d, "history": [{"generation": 1}]}),
        r"history\[0\]",
    ),
    # trajectory.npz
    "npz-missing": ("trajectory.npz", lambda r: (r / "trajectory.npz").unlink(), "is missing"),
    "npz-empty": ("trajectory.npz", lambda r: (r / "trajectory.npz").write_bytes(b""), "damaged or truncated"),
    "npz-truncated": ("trajectory.npz", lambda r: _truncate(r / "trajectory.npz", 0.5), "damaged or truncated"),
    "npz-nearly-whole": ("trajectory.npz", lambda r: _truncate(r / "trajectory.npz", 0.98), "damaged or truncated"),
    "npz-corrupt": ("trajectory.npz", lambda r: _corrupt_middle(r / "trajectory.npz"), "damaged or truncated"),
    "npz-is-npy": (
        "trajectory.npz",
        lambda r: np.save(r / "trajectory.npy", np.arange(3)) or (r / "trajectory.npy").replace(r / "trajectory.npz"),
        "not an .npz archive",
    ),
    "npz-is-text": ("trajectory.npz", lambda r: (r / "trajectory.npz").write_text("hello"), "damaged or truncated"),
    "npz-no-q": ("trajectory.npz", lambda r: _rewrite_npz(r, lambda a: a.pop("q")), "lacks the arrays q"),
    "npz-no-flags": ("trajectory.npz", lambda r: _rewrite_npz(r, lambda a: a.pop("stop")), "lacks the arrays stop"),
    "npz-q-shape": ("trajectory.npz", lambda r: _rewrite_npz(r, lambda a: a.update(q=a["q"][:, :2])), "'q'"),
    "npz-t-2d": ("trajectory.npz", lambda r: _rewrite_npz(r, lambda a: a.update(t=a["t"][:, None])), "'t'"),
    "npz-strings": ("trajectory.npz", lambda r: _rewrite_npz(r, lambda a: a.update(v=np.array(["a"]))), "numeric"),
    "npz-active-float": (
        "trajectory.npz",
        lambda r: _rewrite_npz(r, lambda a: a.update(active=a["active"] + 0.5)),
        "'active'",
    ),
    "npz-flag-array": ("trajectory.npz", lambda r: _rewrite_npz(r, lambda a: a.update(stop=np.arange(3))), "'stop'"),
    "npz-stop-range": ("trajectory.npz", lambda r: _rewrite_npz(r, lambda a: a.update(stop=np.array(10**6))), "'stop'"),
    "npz-other-run": (
        "trajectory.npz",
        lambda r: _rewrite_npz(r, lambda a: a.update(genes=np.array(GENES_B))),
        "mixes files of two runs",
    ),
}


@pytest.mark.parametrize("case", sorted(DAMAGE))
def test_a_damaged_run_directory_is_a_clear_error(run, case, capsys):
    file, damage, what = DAMAGE[case]
    damage(run)
    with pytest.raises(UnderactuatedError, match=what) as err:
        load_result(run)
    assert file in str(err.value)
    assert type(err.value) is UnderactuatedError or isinstance(err.value, UnderactuatedError)
    assert main(["show", str(run), "--html", str(run.parent / "page.html")]) == 2  # one line, no traceback
    out = capsys.readouterr()
    assert out.err.startswith("underactuated show: error: ") and file in out.err and "Traceback" not in out.err


def test_a_zip_with_a_bad_member_crc_is_a_clear_error(run):
    path = run / "trajectory.npz"
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as zf:
        for n, data in members.items():
            zf.writestr(n, data)
    data = bytearray(path.read_bytes())
    i = data.index(b"\x93NUMPY", data.index(b"q.npy"))  # flip bytes inside the stored q array
    data[i + 200 : i + 208] = b"\xff" * 8
    path.write_bytes(bytes(data))
    with pytest.raises(UnderactuatedError, match="trajectory.npz is damaged"):
        load_result(run)


def test_the_html_export_replaces_a_planted_symlink(tmp_path):
    from underactuated import load_scenario
    from underactuated.viz import export_html

    sc = load_scenario("paper-4.1-obstacle", T=0.5, segments=2)
    outside = tmp_path / "outside.txt"
    outside.write_text("keep me")
    run = tmp_path / "run"
    run.mkdir()
    (run / "animation.html").symlink_to(outside)
    export_html(sc.trajectory([0, 1]), run / "animation.html", scenario=sc)
    assert outside.read_text() == "keep me"
    assert not (run / "animation.html").is_symlink() and (run / "animation.html").stat().st_size > 100_000


# ------------------------------------------------------------------ self-contained runs
def test_a_moved_run_loads_without_its_robot_file(tmp_path):
    """The run keeps its URDF: moved elsewhere, with the original URDF deleted and the working
    directory changed, it loads, and the arm is the one the run used."""
    from underactuated import ArmSpec, generate_urdf

    urdf = tmp_path / "mine.urdf"
    urdf.write_text(generate_urdf(ArmSpec.uniform(3, passive=[2], length=0.25)))
    sc = load_scenario("paper-4.1-obstacle", robot=str(urdf), T=1.0, segments=4)
    res = _result(sc, np.array([0, 1, 2, 0]))
    save_result(res, tmp_path / "run", figures=False)
    os.replace(tmp_path / "run", tmp_path / "moved")
    urdf.unlink()
    back = Result.load(tmp_path / "moved")
    assert back.scenario.arm.urdf == res.scenario.arm.urdf
    assert back.scenario.config == sc.config  # the config as the run had it (robot as written)
    np.testing.assert_array_equal(back.trajectory.q, res.trajectory.q)
    doc = json.loads((tmp_path / "moved" / "result.json").read_text())
    assert doc["format_version"] == 3
    assert doc["joints"] == {"names": ["joint1", "joint2", "joint3"], "passive": ["joint3"]}
    assert doc["units"]["q"] == "rad" and doc["units"]["tau"] == "N m"
    (tmp_path / "moved" / "robot.urdf").write_text(generate_urdf(ArmSpec.uniform(3, passive=[2])))
    with pytest.raises(UnderactuatedError, match="not the URDF this run used"):
        Result.load(tmp_path / "moved")


def test_the_trajectory_csv_holds_the_npz_arrays(saved):
    import csv

    res = Result.load(saved)
    rows = list(csv.reader((saved / "trajectory.csv").read_text().splitlines()))
    head, body = rows[0], np.array(rows[1:], dtype=float)
    assert head[:2] == ["t [s]", "q joint1 [rad]"] and "tau joint3 [N m]" in head and "psc" in head
    tr = res.trajectory
    np.testing.assert_array_equal(body[:, 0], tr.t)
    np.testing.assert_array_equal(body[:, 1:4], tr.q)
    np.testing.assert_array_equal(body[:, 7:10], tr.tau)
    np.testing.assert_array_equal(body[:, head.index("psc")], tr.active)
    np.testing.assert_array_equal(body[:, -2:], tr.tip)


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_run_files_follow_the_umask(tmp_path, mask, mode):
    """Colleagues on a shared folder (or a web server) read a run as they read any file."""
    from underactuated.rundir import atomic_write

    old = os.umask(mask)
    try:
        path = atomic_write(tmp_path / "result.json", b"{}")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == mode


def test_a_saved_run_is_readable_by_others_under_umask_022(tmp_path):
    sc = load_scenario("paper-4.1-obstacle", T=1.0, segments=4)
    old = os.umask(0o022)
    try:
        save_result(_result(sc, np.array([0, 1, 2, 0])), tmp_path / "run", figures=False)
    finally:
        os.umask(old)
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in (tmp_path / "run").iterdir() if p.is_file()}
    assert modes and set(modes.values()) == {0o644}, modes
