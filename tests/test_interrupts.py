"""SIGINT and SIGTERM stop a run cleanly: the generation in progress finishes, a checkpoint is
written, one line says where it is and how to resume, the exit code is 130 / 143, no traceback;
the resumed run equals an uninterrupted one. Real processes, real signals."""

from __future__ import annotations

import json
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from underactuated import RunInterrupted, load_scenario, optimize

SETTINGS = ["generations=200", "population=40", "segments=20", "checkpoint_every=5"]


def _run(out: Path, *extra: str) -> subprocess.Popen:
    sets = [a for s in SETTINGS for a in ("--set", s)]
    return subprocess.Popen(
        [
            sys.executable,
            "-u",
            "-m",
            "underactuated",
            "run",
            "paper-4.1-obstacle",
            *sets,
            "--seed",
            "2",
            "--quiet",
            "--no-figures",
            "--out",
            str(out),
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _interrupt(out: Path, sig: int) -> tuple[int, str, dict]:
    proc = _run(out)
    deadline = time.monotonic() + 120
    while not (out / "checkpoint.json").exists():  # the search is under way
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no checkpoint within 120 s"
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err, json.loads((out / "checkpoint.json").read_text())


@pytest.mark.slow
def test_sigint_checkpoints_says_how_to_resume_and_resumes_exactly(tmp_path):
    out = tmp_path / "run"
    code, err, saved = _interrupt(out, signal.SIGINT)
    assert code == 130
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("underactuated run: interrupted by SIGINT after generation ")
    assert f"checkpoint {out / 'checkpoint.json'}" in lines[0]
    assert not (out / "result.json").exists()
    generation = int(lines[0].split("after generation ")[1].split("/")[0])
    assert saved["generation"] == generation < 200
    resume = shlex.split(lines[0].split("resume with: ")[1])
    assert resume[:2] == ["underactuated", "run"] and "--resume" in resume
    done = subprocess.run(
        [sys.executable, "-m", "underactuated", *resume[1:], "--quiet", "--no-figures"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    resumed = json.loads((out / "result.json").read_text())
    overrides = {k: int(v) for k, v in (s.split("=") for s in SETTINGS)}
    full = optimize(load_scenario("paper-4.1-obstacle", **overrides), seed=2, progress=False)
    np.testing.assert_array_equal(resumed["genes"], full.genes)
    assert resumed["metrics"]["fitness"] == full.fitness
    assert [h["best_objective"] for h in resumed["history"]] == [h.best_objective for h in full.history]


@pytest.mark.slow
def test_sigterm_exits_143_with_a_checkpoint(tmp_path):
    code, err, saved = _interrupt(tmp_path / "run", signal.SIGTERM)
    assert code == 143 and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("underactuated run: interrupted by SIGTERM")
    assert saved["generation"] >= 5


def test_the_library_raises_run_interrupted(tmp_path):
    sc = load_scenario("paper-4.1-obstacle", T=1.0, segments=5, population=6, generations=50)

    def send(line):
        if line.generation == 3:
            signal.raise_signal(signal.SIGINT)  # delivered to this (main) thread's handler

    with pytest.raises(RunInterrupted) as info:
        optimize(sc, seed=0, checkpoint_dir=tmp_path, callback=send, progress=False)
    assert info.value.exit_code == 130 and info.value.generation == 3
    assert json.loads((tmp_path / "checkpoint.json").read_text())["generation"] == 3
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handlers restored


@pytest.mark.slow
def test_a_second_run_into_a_directory_in_use_is_refused(tmp_path, capsys):
    from underactuated.cli import main

    out = tmp_path / "run"
    proc = _run(out)
    try:
        deadline = time.monotonic() + 120
        while not (out / "checkpoint.json").exists():
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        assert (
            main(["run", "paper-4.1-obstacle", "--out", str(out), "--force", "--quiet", "--set", "generations=2"]) == 2
        )
        err = capsys.readouterr().err
        assert f"is in use by PID {proc.pid}" in err and len(err.strip().splitlines()) == 1
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=120)
    assert proc.returncode == 143 and not (out / ".lock").exists()


def test_an_interrupt_stops_a_callers_except_exception_loop(tmp_path):
    """Ctrl-C inside optimize is a KeyboardInterrupt: a loop over seeds that catches Exception
    does not swallow it and go on to the next seed."""
    sc = load_scenario("paper-4.1-obstacle", T=1.0, segments=5, population=6, generations=50)

    def send(line):
        if line.generation == 2:
            signal.raise_signal(signal.SIGINT)

    done = []
    with pytest.raises(KeyboardInterrupt) as info:
        for seed in (0, 1, 2):
            try:
                optimize(sc, seed=seed, checkpoint_dir=tmp_path / str(seed), callback=send, progress=False)
            except Exception:  # noqa: BLE001 - what a user's loop does
                done.append(seed)
    assert done == []
    err = info.value
    assert isinstance(err, RunInterrupted) and not isinstance(err, Exception)
    assert err.checkpoint == tmp_path / "0" / "checkpoint.json" and err.exit_code == 130
    assert err.resume == f"optimize(scenario, seed, checkpoint_dir={str(tmp_path / '0')!r}, resume=True)"
