"""Reliability of a run from its settings to its saved folder (issue: run reliability).

- The CMA-ES stages' rollouts and population memory are in the work estimate: an oversized
  ``search.cmaes_population`` is refused before any rollout, the message naming it.
- What would make a run's save fail after its search (a joint name matplotlib cannot draw, a
  disagreement's infinity) is found before the search, or cannot happen.
- A user cost term that raises or calls ``sys.exit`` is a one-line error naming the term (exit 2).
- A run folder without its ``robot.urdf`` (or with ``"robot": null``) is refused unless its source
  builds the very URDF it used (a shipped robot), or the robot is passed on purpose.
- A URDF naming a missing or garbage mesh gives one line: the path, whether it exists, what to do.
- A signal while ``underactuated polish`` loads the run exits 143 / 130 with one line, nothing written.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from underactuated import ArmSpec, Result, generate_urdf, load_scenario
from underactuated.cli import main
from underactuated.exceptions import UnderactuatedError, URDFError
from underactuated.robot.model import Arm
from underactuated.search import check_work, work_estimate

CHEAP = ["T=1.0", "segments=4", "population=4", "generations=1", 'backend="pinocchio"']


def _sets(*items: str) -> list[str]:
    return [a for s in (*CHEAP, *items) for a in ("--set", s)]


# ------------------------------------------------------------------------------ 1. CMA-ES work
CMA = ['search.gains="global"', 'search.stages=["ga", "cmaes"]']


def test_an_oversized_cmaes_population_is_in_the_memory_estimate():
    sc = load_scenario("paper-4.1-free", T=1.0, segments=4, population=4, generations=1)
    cma = {"search.gains": "global", "search.stages": ["ga", "cmaes"], "search.cmaes_rollouts": 10**6}
    big = load_scenario(
        "paper-4.1-free", T=1.0, segments=4, population=4, generations=1, **cma, **{"search.cmaes_population": 10**6}
    )
    assert work_estimate(big)["memory"] > 8 * 2**30 > work_estimate(sc)["memory"]
    assert work_estimate(big)["rollouts"] == 4 + 10**6
    with pytest.raises(UnderactuatedError, match=r"search\.cmaes_population = 1000000 \(CMA-ES stage 1\)"):
        check_work(big)


def test_an_oversized_cmaes_population_is_refused_by_run_before_any_rollout(tmp_path, capsys):
    out = tmp_path / "run"
    start = time.perf_counter()
    code = main(
        ["run", "paper-4.1-free", "--out", str(out), "--no-figures", "--time-limit", "0.001"]
        + _sets(*CMA, "search.cmaes_population=1000000", "search.cmaes_rollouts=1000000")
    )
    err = capsys.readouterr().err
    assert code == 2 and "search.cmaes_population = 1000000" in err and "--no-limits" in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists() and time.perf_counter() - start < 30


# ------------------------------------------------------------------------------ 2. saves that fail late
def _math_urdf(tmp_path: Path) -> Path:
    text = generate_urdf(ArmSpec.uniform(3, passive=[2])).replace('"joint1"', '"j$\\x$1"')
    path = tmp_path / "math.urdf"
    path.write_text(text)
    return path


def test_a_joint_name_the_figures_cannot_draw_is_refused_before_any_rollout(tmp_path, capsys):
    from underactuated.runner import run_into

    urdf = _math_urdf(tmp_path)
    sc = load_scenario("paper-4.1-free", robot=str(urdf), T=1.0, segments=4, population=4, generations=1)
    with pytest.raises(UnderactuatedError, match=r"joint name 'j\$.*x\$1'.*--no-figures"):
        run_into(sc, tmp_path / "lib", progress=False)
    assert not (tmp_path / "lib").exists()
    out = tmp_path / "cli"
    assert main(["run", "paper-4.1-free", "--out", str(out)] + _sets(f'robot="{urdf}"')) == 2
    err = capsys.readouterr().err
    assert "joint name" in err and len(err.strip().splitlines()) == 1 and not out.exists()


# ------------------------------------------------------------------------------ 3. cost terms
@pytest.mark.parametrize(
    "term, said",
    [("raises", "raised RuntimeError: boom in the term"), ("exits", "called sys.exit(3)")],
)
def test_a_cost_term_that_raises_or_exits_is_one_line_naming_it(tmp_path, capsys, term, said):
    out = tmp_path / "run"
    code = main(
        ["run", "paper-4.1-free", "--out", str(out), "--no-figures"] + _sets(f'cost_terms=["cost_terms:{term}"]')
    )
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [line for line in err.strip().splitlines() if not line.startswith("backend:")]  # (the log line)
    assert len(lines) == 1 and f"cost term cost_terms:{term}" in lines[0] and said in lines[0], err
    assert "Traceback" not in err


def test_a_cost_term_module_that_fails_on_import_is_named(tmp_path, monkeypatch):
    from underactuated.exceptions import ScenarioError
    from underactuated.scenario.cost_terms import import_term

    (tmp_path / "bad_terms_exit.py").write_text("import sys\nsys.exit(4)\n")
    (tmp_path / "bad_terms_raise.py").write_text("raise RuntimeError('no import')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ScenarioError, match=r"bad_terms_exit called sys.exit\(4\)"):
        import_term("bad_terms_exit:f")
    with pytest.raises(ScenarioError, match="bad_terms_raise raised RuntimeError: no import"):
        import_term("bad_terms_raise:f")


# ------------------------------------------------------------------------------ 4. robot.urdf missing
def _saved(tmp_path: Path, robot: str) -> Path:
    sc = load_scenario("paper-4.1-obstacle", robot=robot, T=1.0, segments=4)
    out = tmp_path / "run"
    Result.from_genes(sc, np.array([0, 1, 2, 0])).save(out, figures=False)
    return out


def test_a_run_without_its_robot_urdf_is_refused_unless_the_robot_is_passed(tmp_path):
    urdf = tmp_path / "mine.urdf"
    urdf.write_text(generate_urdf(ArmSpec.uniform(3, passive=[2], length=0.25)))
    run = _saved(tmp_path, str(urdf))
    used = (run / "robot.urdf").read_text()
    (run / "robot.urdf").unlink()
    urdf.write_text(generate_urdf(ArmSpec.uniform(3, passive=[2], length=0.3)))  # the source changed since
    with pytest.raises(UnderactuatedError, match=r"has no robot\.urdf .*not the URDF this run used.*robot=") as info:
        Result.load(run)
    assert str(run) in str(info.value) and "\n" not in str(info.value)
    kept = tmp_path / "kept.urdf"
    kept.write_text(used)
    assert Result.load(run, robot=kept).scenario.arm.urdf == used  # passed on purpose: loads
    urdf.unlink()  # the source gone: the same remedy
    with pytest.raises(UnderactuatedError, match=r"has no robot\.urdf.*cannot be built.*robot="):
        Result.load(run)


def test_a_run_recording_no_robot_is_refused(tmp_path):
    run = _saved(tmp_path, "paper-3r")
    doc = json.loads((run / "result.json").read_text())
    doc["robot"] = None
    (run / "result.json").write_text(json.dumps(doc))
    with pytest.raises(UnderactuatedError, match=r'records no robot \("robot": null.*robot='):
        Result.load(run)
    assert Result.load(run, robot="paper-3r").scenario.arm.n == 3


def test_a_shipped_robot_by_name_loads_without_its_copy_when_it_is_the_same(tmp_path):
    run = _saved(tmp_path, "paper-3r")
    (run / "robot.urdf").unlink()
    assert Result.load(run).scenario.arm.n == 3  # the shipped file builds the recorded URDF (its SHA-256)
    doc = json.loads((run / "result.json").read_text())
    doc["robot"]["sha256"] = "0" * 64  # a shipped robot of another version
    (run / "result.json").write_text(json.dumps(doc))
    with pytest.raises(UnderactuatedError, match="not the URDF this run used"):
        Result.load(run)


# ------------------------------------------------------------------------------ 5. meshes
def _mesh_urdf(tmp_path: Path, filename: str) -> Path:
    text = generate_urdf(ArmSpec.uniform(3, passive=[2]))
    old = '<cylinder radius="0.01" length="0.3"/>'
    i = text.index(old, text.index("<collision"))
    path = tmp_path / "meshy.urdf"
    path.write_text(text[:i] + f'<mesh filename="{filename}"/>' + text[i + len(old) :])
    return path


def test_a_missing_mesh_is_one_line_naming_it(tmp_path):
    with pytest.raises(URDFError) as info:
        Arm.from_urdf(_mesh_urdf(tmp_path, "meshes/nothere.stl"))
    msg = str(info.value)
    assert "\n" not in msg and "'meshes/nothere.stl'" in msg and "no such file exists" in msg
    assert "package_dirs" in msg and "From file" not in msg


def test_a_garbage_mesh_is_one_line_naming_it(tmp_path, capsys):
    (tmp_path / "junk.stl").write_bytes(b"\x00junk\xff" * 20)
    urdf = _mesh_urdf(tmp_path, "junk.stl")
    with pytest.raises(URDFError) as info:
        Arm.from_urdf(urdf)
    msg = str(info.value)
    assert "\n" not in msg and str(tmp_path / "junk.stl") in msg and "exists but cannot be read" in msg
    assert "From file" not in msg and "in function" not in msg
    assert main(["info", str(urdf)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


# ------------------------------------------------------------------------------ 6. polish signals
def _crocoddyl() -> bool:
    from underactuated import oc

    try:
        oc.require_crocoddyl()
    except oc.PolishUnavailable:
        return False
    return True


@pytest.mark.slow
@pytest.mark.skipif(not _crocoddyl(), reason="the polish needs crocoddyl (the oc extra)")
@pytest.mark.parametrize("sig, code", [("SIGTERM", 143), ("SIGINT", 130)])
def test_a_signal_while_polish_loads_the_run_exits_with_one_line(tmp_path, sig, code):
    from underactuated import optimize

    sc = load_scenario("paper-4.1-free", T=1.0, segments=5, population=8, generations=2, backend="pinocchio")
    run = tmp_path / "run"
    optimize(sc, seed=0, progress=False).save(run, figures=False)
    out = tmp_path / "polished"
    # a real signal to the process, sent from inside the load of the run (before the solve's handlers)
    child = textwrap.dedent(f"""
        import os, signal, sys
        import underactuated.results as results
        from underactuated.cli import main

        load = results.load_result

        def loading(*args, **kwargs):
            os.kill(os.getpid(), signal.{sig})
            return load(*args, **kwargs)

        results.load_result = loading
        sys.exit(main(["polish", {str(run)!r}, "--out", {str(out)!r}, "--no-figures"]))
    """)
    done = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=300)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == code, done.stderr
    assert len(lines) == 1 and sig in lines[0] and "nothing written" in lines[0], done.stderr
    assert not out.exists() and "polishing" not in done.stdout


def _catches_sigterm(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = next((line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), "0")
    return bool(int(mask, 16) & (1 << (15 - 1)))


@pytest.mark.parametrize(
    "argv, ready",
    [
        (["show", "{run}", "--hold", "60"], "viewer:"),  # a long command without its own handlers
        (["bench"], None),
    ],
    ids=["show", "bench"],
)
def test_sigterm_of_a_command_without_its_own_handler_exits_143_with_one_line(tmp_path, argv, ready):
    """``run``, ``polish`` and ``sweep`` handle SIGTERM themselves; every other command stops on it
    as on Ctrl-C, with one line and exit 143 (the default handler ended it at −15, silently)."""
    import signal
    import time

    from underactuated import optimize

    run = tmp_path / "run"
    if "{run}" in argv:
        sc = load_scenario("paper-4.1-free", T=1.0, segments=5, population=8, generations=2, backend="pinocchio")
        optimize(sc, seed=0, progress=False).save(run, figures=False)
    args = [a.replace("{run}", str(run)) for a in argv]
    proc = subprocess.Popen(
        [sys.executable, "-m", "underactuated", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        if ready is not None:
            assert proc.stdout is not None
            line = proc.stdout.readline()
            assert ready in line, line
        else:  # inside the command: its SIGTERM handler is installed (Linux's SigCgt mask, bit 15)
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not _catches_sigterm(proc.pid):
                time.sleep(0.05)
            time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    lines = err.strip().splitlines()
    assert proc.returncode == 143, err
    assert lines and "SIGTERM" in lines[-1] and "Traceback" not in err, err
