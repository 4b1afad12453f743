"""Folders the toolkit writes into, as they may be received: nothing written destroys a run.

Issue 29 ("data loss") and "a polished folder is not tied to its run":

- ``polish --out`` a run directory (its own, or another run's) is refused before a file of the run
  is replaced;
- ``show --html/--movie`` refuses any run's or polish's own file (result.json, polish.json,
  trajectory.npz, ...), of the folder shown or any other, and replaces a symlink planted at the
  output name instead of writing through it;
- symlinks planted at the parts of a sweep folder (sweep.log, cells, figures, the tables) are
  refused before anything is written through them;
- a polish into a folder another one is writing is refused with "in use by PID ...";
- a ``--force`` save that fails (a full file system, a directory at a file's name) leaves the old
  run exactly as it was and names the file and the OS's reason;
- a polished folder records its run (seed, genes, robot.urdf's SHA-256): beside another run it is
  refused instead of playing one run's motion, then another's polish.

Real runs of tiny budgets throughout; the polish tests are skipped, with the install command as
the reason, when crocoddyl is missing (as in test_polish.py).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from underactuated import UnderactuatedError, load_scenario, optimize
from underactuated.cli import main
from underactuated.results import load_result
from underactuated.rundir import RunLock


def _tiny(seed: int = 0):
    sc = load_scenario("paper-4.1-free", T=1.0, segments=5, population=8, generations=2, backend="pinocchio")
    return optimize(sc, seed=seed, progress=False)


def _snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (names relative to it) and its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def result():
    return _tiny(0)


@pytest.fixture(scope="module")
def other():
    """A second run, of another seed: another motion."""
    return _tiny(1)


@pytest.fixture
def run(result, tmp_path):
    out = tmp_path / "run"
    result.save(out)
    return out


@pytest.fixture(scope="module")
def crocoddyl():
    from underactuated import oc

    try:
        return oc.require_crocoddyl()
    except oc.PolishUnavailable as exc:
        if os.environ.get("UNDERACTUATED_REQUIRE_OC"):  # CI's venv with the extra: a skip would hide a broken install
            raise
        pytest.skip(str(exc))


@pytest.fixture(scope="module")
def polished(result, crocoddyl):
    from underactuated import oc

    return oc.polish(result, oc.PolishSettings(max_iterations=20))


# ------------------------------------------------------------------------------ --force saves
def test_a_force_save_into_a_full_file_system_leaves_the_old_run(run, other):
    """The file system refuses the new files (``RLIMIT_FSIZE``: EFBIG, "File too large", as a full
    disk refuses them): the old run is byte for byte as it was, result.json included, no
    temporary file is left, and the message names the file and the OS's reason."""
    before = _snapshot(run)
    other.save(run.parent / "other")
    code = f"""
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
from underactuated import UnderactuatedError
from underactuated.results import load_result
res = load_result({str(run.parent / "other")!r})
resource.setrlimit(resource.RLIMIT_FSIZE, (2000, 2000))
try:
    res.save({str(run)!r}, force=True)
except UnderactuatedError as exc:
    print(exc)
    sys.exit(2)
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "cannot write " + str(run) in done.stdout and "File too large" in done.stdout, done.stdout
    assert "nothing was replaced" in done.stdout
    assert _snapshot(run) == before  # result.json too: the old run is complete and the same
    assert sorted(p.name for p in run.iterdir()) == sorted(before)  # no temporary file left
    load_result(run)


def test_a_force_save_over_a_directory_at_a_file_name_leaves_the_old_run(run, other):
    (run / "ga_history.png").unlink()
    (run / "ga_history.png").mkdir()  # the new figure cannot go there
    before = _snapshot(run)
    with pytest.raises(UnderactuatedError, match=r"cannot write .*ga_history\.png: Is a directory"):
        other.save(run, force=True)
    assert _snapshot(run) == before
    assert load_result(run).seed == 0  # still the old run
    with pytest.raises(UnderactuatedError, match=r"ga_history\.png: Is a directory"):
        other.save(run, force=True, figures=False)  # it would have to be removed: also refused first
    assert _snapshot(run) == before


def test_a_force_save_replaces_a_planted_symlink_and_writes_the_new_run(run, other, tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    (run / "trajectory.csv").unlink()
    (run / "trajectory.csv").symlink_to(victim)
    other.save(run, force=True)
    assert victim.read_text() == "keep me" and not (run / "trajectory.csv").is_symlink()
    assert load_result(run).seed == 1 and not [p for p in run.iterdir() if p.name.endswith(".tmp")]


# ------------------------------------------------------------------------------- show outputs
def test_show_html_refuses_another_runs_files(run, other, tmp_path):
    second = other.save(tmp_path / "second")
    before = _snapshot(second)
    for name in ("result.json", "trajectory.npz", "robot.urdf"):
        assert main(["show", str(run), "--html", str(second / name)]) == 2
    assert _snapshot(second) == before
    page = tmp_path / "page.html"
    assert main(["show", str(run), "--html", str(page)]) == 0 and page.stat().st_size > 0
    assert main(["show", str(run), "--html", str(second / "animation.html")]) == 0  # the view file is free


def test_show_movie_replaces_a_planted_symlink_instead_of_writing_through_it(run, tmp_path, capsys):
    pytest.importorskip("PIL", reason="GIF movies need Pillow")
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    movie = tmp_path / "movie.gif"
    movie.symlink_to(victim)
    assert main(["show", str(run), "--movie", str(movie), "--fps", "5"]) == 0, capsys.readouterr().err
    assert victim.read_text() == "keep me"
    assert not movie.is_symlink() and movie.read_bytes()[:3] == b"GIF"
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]
    second = tmp_path / "second-run"
    shutil.copytree(run, second)
    assert main(["show", str(run), "--movie", str(second / "result.json")]) == 2  # refused before any frame
    assert (second / "result.json").read_bytes() == (run / "result.json").read_bytes()


# ------------------------------------------------------------------------------- sweep folders
@pytest.mark.parametrize("part", ["sweep.log", "cells", "figures", "table.csv"])
def test_a_symlink_at_a_part_of_a_sweep_folder_is_refused(part, tmp_path):
    pytest.importorskip("distributed", reason='the sweep extra is not installed: pip install ".[sweep]"')
    from underactuated.sweep import cells, claim, load_sweep, sweep

    spec = load_sweep({"scenario": "paper-4.1-free", "set": {"generations": 1, "population": 6}, "axes": {"seed": [0]}})
    out = tmp_path / "sweep"
    claim(out, spec, cells(spec))
    victim = tmp_path / "victim"
    if part in ("cells", "figures"):
        victim.mkdir()
    else:
        victim.write_text("keep me")
    (out / part).symlink_to(victim)
    with pytest.raises(UnderactuatedError, match=rf"sweep folder's {part} .* is a symbolic link"):
        sweep(spec, out=out, workers=1, progress=False)
    assert (victim.read_text() == "keep me") if victim.is_file() else not any(victim.iterdir())


# --------------------------------------------------------------------------------- polishes
def test_polish_out_a_run_directory_is_refused(result, polished, run, other, tmp_path, capsys):
    from underactuated import oc

    second = other.save(tmp_path / "second")
    before, before2 = _snapshot(run), _snapshot(second)
    with pytest.raises(UnderactuatedError, match="is the run directory itself"):
        oc.save_polished(polished, result, run, source=str(run))
    with pytest.raises(UnderactuatedError, match=r"holds a run \(result.json\).*RUN/polished"):
        oc.save_polished(polished, result, second, source=str(run), force=True)
    argv = ["polish", str(run), "--set", "max_iterations=3", "--no-figures", "--quiet"]
    assert main([*argv, "--out", str(run)]) == 2
    assert "run directory itself" in capsys.readouterr().err
    assert main([*argv, "--out", str(second), "--force"]) == 2
    assert _snapshot(run) == before and _snapshot(second) == before2


def test_show_of_a_polished_folder_refuses_its_own_and_its_runs_files(result, polished, run, tmp_path):
    from underactuated import oc

    out = oc.save_polished(polished, result, run / "polished", figures=False, source=str(run))
    before = _snapshot(run)
    for target in (out / "polish.json", out / "trajectory.npz", run / "result.json", run / "trajectory.npz"):
        assert main(["show", str(out), "--html", str(target)]) == 2
    link = tmp_path / "page.html"
    link.symlink_to(out / "polish.json")
    assert main(["show", str(out), "--html", str(link)]) == 2
    assert _snapshot(run) == before
    assert main(["show", str(out), "--html", str(out / "animation.html")]) == 0  # the page's own place


def test_a_second_polish_into_a_folder_in_use_is_refused(result, polished, run):
    from underactuated import oc

    with RunLock(run / "polished"):  # a polish writing there now
        with pytest.raises(UnderactuatedError, match=f"in use by PID {os.getpid()}"):
            oc.save_polished(polished, result, run / "polished", figures=False, source=str(run))
    assert not (run / "polished" / "polish.json").exists()
    oc.save_polished(polished, result, run / "polished", figures=False, source=str(run))
    assert not (run / "polished" / ".lock").exists()  # released after the write


def test_a_polished_folder_is_tied_to_its_run(result, polished, other, tmp_path, capsys):
    from underactuated import oc

    first = result.save(tmp_path / "first")
    second = other.save(tmp_path / "second")
    out = oc.save_polished(polished, result, first / "polished", figures=False, source=str(first))
    doc = json.loads((out / "polish.json").read_text())
    sha = json.loads((first / "result.json").read_text())["robot"]["sha256"]
    copy = hashlib.sha256((first / "robot.urdf").read_bytes()).hexdigest()
    assert doc["source_identity"]["robot_sha256"] == sha == copy
    assert doc["source_identity"]["seed"] == 0 and doc["source_identity"]["genes"] == result.genes.tolist()
    loaded, _ = oc.load_both(out)
    assert loaded.seed == 0
    shutil.copytree(out, second / "polished")
    shutil.rmtree(first)  # its run is gone: the folder now sits beside another run only
    with pytest.raises(oc.PolishError, match=r"is not the polish of the run in .*second.*seed is 0, the run's is 1"):
        oc.load_both(second / "polished")
    assert main(["show", str(second / "polished"), "--html", str(tmp_path / "page.html")]) == 2
    assert "is not the polish of the run" in capsys.readouterr().err and not (tmp_path / "page.html").exists()
    # the same seed and genes but another robot: the urdf's SHA-256 tells them apart
    doc["source_identity"]["robot_sha256"] = "0" * 64
    doc["seed"] = 1
    doc["source_identity"].update(seed=1, genes=other.genes.tolist(), real_genes=None)
    (second / "polished" / "polish.json").write_text(json.dumps(doc))
    with pytest.raises(oc.PolishError, match="robot.urdf SHA-256"):
        oc.load_both(second / "polished")
