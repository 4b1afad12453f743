"""The optimal-control polish under signals, with a received run's cost terms, and with huge settings
(issue 29).

- SIGINT and SIGTERM stop ``underactuated polish`` as they stop ``run``: a real process, a real
  signal while FDDP iterates (several times: the abort of the crocoddyl bindings was
  intermittent); exit 130 / 143, one line saying so, no traceback, no abort, nothing written.
  In the library, ``polish`` raises ``PolishInterrupted`` (a ``KeyboardInterrupt``) with the best
  iterate.
- Polishing a received run folder does not import the module its ``result.json`` names as a cost
  term (a planted module that leaves a marker file when imported) unless asked
  (``trust_cost_terms`` / ``--trust-cost-terms``); a result made in this process keeps its terms.
- Every size-like ``PolishSettings`` field has an upper bound (a lower one for the point spacing),
  named with the value in the error, checked before any work.

The module is skipped, with the install command as the reason, when crocoddyl is missing or does
not run with the installed Pinocchio.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from underactuated import Result, load_scenario, optimize
from underactuated import oc as P
from underactuated.oc import problem as oc_problem
from underactuated.oc import settings as oc_settings
from underactuated.oc import solve as oc_solve

try:
    crocoddyl = P.require_crocoddyl()
except P.PolishUnavailable as exc:
    if os.environ.get("UNDERACTUATED_REQUIRE_OC"):  # CI's venv with the extra: a skip would hide a broken install
        raise
    pytest.skip(str(exc), allow_module_level=True)

#: A polish that iterates for minutes: FDDP's criterion and the cost criterion never end stage 1.
ENDLESS = ["max_iterations=100000", "cost_window=10000", "cost_tolerance=0", "stop_tolerance=1e-300"]
#: A polish of a few iterations.
QUICK = ["max_iterations=2", "terminal_weights=[1e2]", "substeps=2"]


@pytest.fixture(scope="module")
def result():
    """A cheap switching result of the paper's free task at T = 1 s (N = 100 steps)."""
    sc = load_scenario("paper-4.1-free", T=1.0, segments=5, population=8, generations=2, backend="pinocchio")
    return optimize(sc, seed=0, progress=False)


@pytest.fixture(scope="module")
def run_dir(result, tmp_path_factory):
    out = tmp_path_factory.mktemp("polish-reliability") / "run"
    result.save(out, figures=False)
    return out


def _polish(run: Path, *extra: str, cwd: Path | None = None, sets: list[str] = QUICK) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-u", "-m", "underactuated", "polish", str(run), "--no-figures"]
        + [a for s in sets for a in ("--set", s)]
        + list(extra),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
    )


# ------------------------------------------------------------------------------ signals
def _interrupt(run: Path, sig: int) -> tuple[int, str, str]:
    """Polish ``run`` in a child process, send ``sig`` once FDDP iterates; (exit code, stdout, stderr)."""
    proc = _polish(run, "--out", str(run.parent / "polished"), sets=ENDLESS)
    out: list[str] = []
    err: list[str] = []
    readers = [
        threading.Thread(target=lines.extend, args=(pipe,), daemon=True)
        for lines, pipe in ((out, proc.stdout), (err, proc.stderr))
    ]
    for r in readers:
        r.start()
    started = None
    deadline = time.monotonic() + 120
    try:
        while True:  # the stage line (or, from a version without it, 3 s after the run was loaded)
            assert proc.poll() is None, "".join(err)
            assert time.monotonic() < deadline, "the polish did not start iterating within 120 s"
            if any("polish stage 1/" in line for line in err):
                time.sleep(0.3)  # a few iterations under way
                break
            if started is None and any(line.startswith("polishing") for line in out):
                started = time.monotonic()
            if started is not None and time.monotonic() - started > 3:
                break
            time.sleep(0.02)
        proc.send_signal(sig)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    for r in readers:
        r.join(timeout=10)
    proc.stdout.close()
    proc.stderr.close()
    return proc.returncode, "".join(out), "".join(err)


@pytest.mark.parametrize(
    "sig, attempt",
    [
        (signal.SIGINT, 0),
        (signal.SIGTERM, 0),
        *[pytest.param(s, a, marks=pytest.mark.slow) for a in (1, 2) for s in (signal.SIGINT, signal.SIGTERM)],
    ],
)
def test_a_signal_stops_the_polish_with_one_line_and_nothing_written(run_dir, tmp_path, sig, attempt):
    run = tmp_path / "run"
    run.mkdir()
    for f in run_dir.iterdir():
        (run / f.name).write_bytes(f.read_bytes())
    code, _, err = _interrupt(run, sig)
    name = signal.Signals(sig).name
    assert code == (130 if sig == signal.SIGINT else 143), err
    assert "Traceback" not in err and "Aborted" not in err and "Fatal" not in err, err
    said = [line for line in err.splitlines() if line.startswith("underactuated polish:")]
    assert len(said) == 1, err
    assert said[0].startswith(f"underactuated polish: interrupted by {name} in stage 1/3 (w=100) after ")
    assert said[0].endswith("FDDP iterations; nothing written")
    assert err.strip().splitlines()[-1] == said[0]  # nothing after it
    assert not (run.parent / "polished").exists()


_LIBRARY = """
import signal, sys, crocoddyl, numpy as np
from underactuated import Result
from underactuated import oc as P

class Send(crocoddyl.CallbackAbstract):
    def __init__(self):
        crocoddyl.CallbackAbstract.__init__(self)
        self.n = 0
    def __call__(self, solver):
        self.n += 1
        if self.n == 5:
            signal.raise_signal(signal.SIGINT)  # in the C++ solve: the default handler would abort

send = Send()
result = Result.load(sys.argv[1])
try:
    P.polish(result, P.PolishSettings(max_iterations=100000, cost_window=10000, cost_tolerance=0), [send])
except Exception:
    print("an Exception, not an interrupt")
except P.PolishInterrupted as exc:
    assert isinstance(exc, KeyboardInterrupt) and exc.exit_code == 130 and exc.signal == "SIGINT"
    assert exc.where == "in stage 1/3 (w=100)" and exc.iterations == exc.stages[-1].iterations
    assert 5 <= exc.iterations <= 6 and exc.stages[-1].reason == "interrupted", (exc.iterations, exc.stages)
    N, n = result.scenario.task.N, result.scenario.arm.n
    assert exc.xs.shape == (N + 1, 2 * n) and exc.us.shape == (N, len(result.scenario.arm.active))
    assert np.isfinite(exc.xs).all() and np.isfinite(exc.us).all()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handlers restored
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    print("ok", exc)
"""


def test_the_library_raises_polish_interrupted_with_the_best_iterate(run_dir):
    """A signal raised inside FDDP's callback (C++ calling Python) ends the solve after at most
    one more iteration; run in a child process, as the abort it replaces kills the process."""
    done = subprocess.run([sys.executable, "-c", _LIBRARY, str(run_dir)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, (done.returncode, done.stdout, done.stderr)
    assert done.stdout.startswith("ok interrupted by SIGINT in stage 1/3 (w=100) after "), done.stdout


def test_interrupts_record_every_signal_and_restore_the_handlers():
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with P.Interrupts() as held:
        signal.raise_signal(signal.SIGTERM)
        signal.raise_signal(signal.SIGINT)  # a second one is recorded too: no default behaviour in C++
    assert held.received == "SIGTERM"
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


# ------------------------------------------------------------------------------ cost terms
def _plant(where: Path, name: str, value: float = 1000.0) -> Path:
    """A module ``name`` in ``where`` that writes ``where/name.imported`` when imported; its
    ``term`` adds ``value`` to every row's objective."""
    marker = where / f"{name}.imported"
    (where / f"{name}.py").write_text(
        "import pathlib\nimport numpy as np\n"
        f"pathlib.Path({str(marker)!r}).write_text('imported')\n"
        f"def term(raw):\n    return np.full(len(raw.E), {value!r})\n"
    )
    return marker


def _received(run_dir: Path, where: Path, module: str) -> Path:
    """A copy of ``run_dir`` in ``where`` whose result.json names ``module:term`` as a cost term."""
    run = where / "received"
    run.mkdir()
    for f in run_dir.iterdir():
        (run / f.name).write_bytes(f.read_bytes())
    doc = json.loads((run / "result.json").read_text())
    doc["config"]["cost_terms"] = [f"{module}:term"]
    (run / "result.json").write_text(json.dumps(doc))
    return run


def test_polishing_a_received_run_does_not_import_its_cost_terms_unless_trusted(run_dir, tmp_path):
    marker = _plant(tmp_path, "planted_term_cli")
    run = _received(run_dir, tmp_path, "planted_term_cli")
    proc = _polish(run, "--quiet", cwd=tmp_path)  # the planted module is importable from the cwd
    _, err = proc.communicate(timeout=300)
    assert proc.returncode in (0, 1), err
    assert not marker.exists(), "polish imported the module the received result.json names"
    doc = json.loads((run / "polished" / "polish.json").read_text())
    assert doc["metrics"]["cost_terms_skipped"] == ["planted_term_cli:term"]
    assert "planted_term_cli:term are left out" in err and "--trust-cost-terms" in err
    skipped = doc["metrics"]["objective"]

    proc = _polish(run, "--quiet", "--force", "--trust-cost-terms", cwd=tmp_path)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode in (0, 1), err
    assert marker.exists()  # asked for: imported, and scored
    doc = json.loads((run / "polished" / "polish.json").read_text())
    assert doc["metrics"]["cost_terms_skipped"] == []
    assert doc["metrics"]["objective"] == pytest.approx(skipped + 1000.0, rel=1e-12)


def test_the_library_leaves_a_loaded_runs_terms_out_and_keeps_its_own(run_dir, tmp_path, monkeypatch):
    marker = _plant(tmp_path, "planted_term_api")
    run = _received(run_dir, tmp_path, "planted_term_api")
    monkeypatch.syspath_prepend(str(tmp_path))
    loaded = Result.load(run)
    assert not marker.exists()  # loading imports nothing
    settings = P.PolishSettings(max_iterations=2, terminal_weights=(1e2,), substeps=2)
    first = P.polish(loaded, settings)
    assert not marker.exists() and first.metrics["cost_terms_skipped"] == ["planted_term_api:term"]
    trusted = P.polish(loaded, settings, trust_cost_terms=True)
    assert marker.exists() and trusted.metrics["cost_terms_skipped"] == []
    assert trusted.metrics["objective"] == pytest.approx(first.metrics["objective"] + 1000.0, rel=1e-12)
    # a result made here: its terms are the caller's own, imported by its search already
    sc = load_scenario(
        "paper-4.1-free",
        T=1.0,
        segments=5,
        population=8,
        generations=2,
        backend="pinocchio",
        cost_terms=["planted_term_api:term"],
    )
    own = P.polish(optimize(sc, seed=0, progress=False), settings)
    assert own.metrics["cost_terms_skipped"] == []


def test_an_unimportable_trusted_term_fails_before_the_solve(run_dir, tmp_path, monkeypatch):
    run = _received(run_dir, tmp_path, "no_such_module_anywhere")

    def refuse(*args, **kwargs):
        raise AssertionError("the problem was built before the cost terms were imported")

    monkeypatch.setattr(oc_solve, "build_problem", refuse)
    with pytest.raises(Exception, match="no_such_module_anywhere:term.*cannot be imported"):
        P.polish(Result.load(run), trust_cost_terms=True)


# ------------------------------------------------------------------------------ bounds
@pytest.mark.parametrize(
    "key, value, message",
    [
        ("terminal_weights", [1.0] * 21, "terminal_weights has 21 weights: 1 to 20"),
        ("max_iterations", 100_001, "max_iterations = 100001: must be an integer from 1 to 100000"),
        ("cost_window", 10_001, "cost_window = 10001: must be an integer from 1 to 10000"),
        ("substeps", 101, "substeps = 101: must be an integer from 2 to 100"),
        ("substeps", 10**9, "substeps = 1000000000: must be an integer from 2 to 100"),
        ("line_search", [2.0**-i for i in range(31)], "line_search has 31 step lengths: 1 to 30"),
        ("point_spacing", 1e-4, "point_spacing = 0.0001: at least 0.001 m"),
    ],
)
def test_size_like_settings_are_bounded(key, value, message):
    with pytest.raises(P.PolishError, match=message.replace("(", r"\(")):
        P.PolishSettings(**{key: value})


def test_the_bounds_themselves_are_allowed():
    s = P.PolishSettings(
        terminal_weights=[1.0] * oc_settings.MAX_STAGES,
        max_iterations=oc_settings.MAX_ITERATIONS,
        cost_window=oc_settings.MAX_COST_WINDOW,
        substeps=oc_settings.MAX_SUBSTEPS,
        line_search=[2.0**-i for i in range(oc_settings.MAX_LINE_SEARCH)],
        point_spacing=oc_settings.MIN_POINT_SPACING,
    )
    assert len(s.terminal_weights) == 20 and s.substeps == 100


def test_too_many_clearance_points_are_refused_before_the_problem_is_built(monkeypatch):
    sc = load_scenario("paper-4.1-obstacle", T=1.0, segments=5, population=6, generations=1, backend="pinocchio")
    res = optimize(sc, seed=0, progress=False)

    def refuse(*args, **kwargs):
        raise AssertionError("the problem was built: the point count was not checked first")

    monkeypatch.setattr(oc_solve, "build_problem", refuse)
    monkeypatch.setattr(oc_problem, "MAX_CLEARANCE_POINTS", 500)  # this arm's 0.9 m of links hold 903 at 1 mm
    oc_problem.check_inputs(res, P.PolishSettings(point_spacing=0.002))  # 453 points: within the bound
    with pytest.raises(P.PolishError, match=r"point_spacing = 0.001 puts 903 clearance points .* at most 500"):
        P.polish(res, P.PolishSettings(point_spacing=1e-3))


def test_the_cli_refuses_a_huge_setting_before_reading_the_run(tmp_path, capsys):
    from underactuated.cli import main

    run = tmp_path / "run"
    run.mkdir()
    (run / "result.json").write_text("not even JSON")  # it is never read
    assert main(["polish", str(run), "--set", "substeps=100000", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "substeps = 100000: must be an integer from 2 to 100" in err and len(err.strip().splitlines()) == 1
    assert not (run / "polished").exists()
