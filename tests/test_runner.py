"""``runner.run_into``, the one place a run goes into a folder: under the run's lock, the result
saved at the end; a failed cross-check saved without figures, then raised (the CLI says so)."""

from __future__ import annotations

import pytest

from underactuated import EngineMismatch, UnderactuatedError, load_scenario, runner
from underactuated.cli import main
from underactuated.rundir import LOCK_FILE, RunLock

SMALL = dict(T=2.0, segments=4, population=6, generations=2)
FIGURES = ("ga_history.png", "joints.png", "motion.png", "psc_timeline.png")


@pytest.fixture
def scenario():
    return load_scenario("paper-4.1-free", **SMALL)


def _watch(monkeypatch, mismatch: bool = False) -> list[bool]:
    """``runner.optimize`` as it is, noting whether the run's lock is there while it runs (and, with
    ``mismatch``, raising ``EngineMismatch`` with its result, as a failed cross-check does)."""
    real, locked = runner.optimize, []

    def optimize(scenario, *, checkpoint_dir, **kwargs):
        locked.append((checkpoint_dir / LOCK_FILE).is_file())
        result = real(scenario, checkpoint_dir=checkpoint_dir, **kwargs)
        if mismatch:
            raise EngineMismatch("the skewed engine and the pinocchio reference disagree", result)
        return result

    monkeypatch.setattr(runner, "optimize", optimize)
    return locked


def test_a_run_goes_into_its_folder_under_its_lock(scenario, tmp_path, monkeypatch):
    locked = _watch(monkeypatch)
    out = tmp_path / "run"
    result = runner.run_into(scenario, out, seed=2, progress=False)
    assert locked == [True] and not (out / LOCK_FILE).exists()
    assert (out / "result.json").is_file() and all((out / f).is_file() for f in FIGURES)
    assert result.seed == 2 and not (out / "animation.html").exists()


def test_a_failed_cross_check_is_kept_without_figures_then_raised(scenario, tmp_path, monkeypatch):
    _watch(monkeypatch, mismatch=True)
    out = tmp_path / "run"
    with pytest.raises(EngineMismatch, match="disagree"):
        runner.run_into(scenario, out, seed=2, progress=False, html=True)
    assert (out / "result.json").is_file() and not (out / LOCK_FILE).exists()
    assert not any((out / f).exists() for f in (*FIGURES, "animation.html"))


def test_the_cli_says_where_the_failed_run_is(tmp_path, monkeypatch, capsys):
    _watch(monkeypatch, mismatch=True)
    out = tmp_path / "run"
    sets = [x for k, v in SMALL.items() for x in ("--set", f"{k}={v}")]
    assert main(["run", "paper-4.1-free", "--out", str(out), "--seed", "2", "--quiet", *sets]) == 2
    err = capsys.readouterr().err
    assert f"wrote {out / 'result.json'} (its cross_check failed)" in err
    assert "underactuated run: error: the skewed engine" in err and (out / "result.json").is_file()


def test_a_lock_the_caller_holds_is_used_and_must_be_held(scenario, tmp_path, monkeypatch):
    locked = _watch(monkeypatch)
    out = tmp_path / "cell"
    with RunLock(out) as lock:
        runner.run_into(scenario, out, seed=2, progress=False, figures=False, lock=lock)
        assert (out / LOCK_FILE).is_file()  # still the caller's
    assert locked == [True] and (out / "result.json").is_file()
    with pytest.raises(UnderactuatedError, match="not held"):
        runner.run_into(scenario, out, seed=2, progress=False, lock=RunLock(out))
    with RunLock(tmp_path / "other") as other, pytest.raises(UnderactuatedError, match="not held"):
        runner.run_into(scenario, out, seed=2, progress=False, lock=other)
