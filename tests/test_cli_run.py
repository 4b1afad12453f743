"""`underactuated run` end to end with a small budget: every result.json field and the figures."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from underactuated import ScenarioError, load_scenario
from underactuated.cli import main

SMALL = ["--set", "T=2.0", "--set", "segments=4", "--set", "population=6", "--set", "generations=2", "--quiet"]


@pytest.mark.parametrize("scenario", ["paper-4.1-obstacle", "paper-4.2-tracking"])
def test_run_writes_every_field_and_figure(scenario, tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", scenario, "--out", str(out), "--seed", "2", *SMALL])
    doc = json.loads((out / "result.json").read_text())
    # exit 0 with a feasible answer, 1 (and a line saying so) when the tiny budget found none
    assert code == (0 if doc["metrics"]["feasible"] else 1)
    if code == 1:
        assert "no feasible sequence found" in capsys.readouterr().err
    assert doc["seed"] == 2 and doc["scenario"] == scenario
    assert doc["config"]["segments"] == 4 and doc["config"]["T"] == 2.0
    assert {"python", "pin", "coal", "numpy", "pymoo"} <= set(doc["versions"])
    m = doc["metrics"]
    for key in (
        "final_q",
        "final_qd",
        "final_error",
        "fitness",
        "E",
        "min_clearance",
        "max_path_deviation",
        "switches",
        "peak_torque",
        "wall_time_s",
        "rollouts",
        "diverged_fraction",
    ):
        assert key in m, key
    assert len(m["final_q"]) == 3 and len(m["final_qd"]) == 3 and len(m["peak_torque"]) == 3
    assert m["final_error"] == pytest.approx(max(abs(a - b) for a, b in zip(m["final_q"], doc["config"]["goal"])))
    assert m["peak_torque"][2] == 0.0  # passive joint
    assert 0 <= m["diverged_fraction"] <= 1 and m["rollouts"] >= 6 and m["wall_time_s"] > 0
    assert 0 <= m["switches"] <= 3 and m["switches"] == int(np.count_nonzero(np.diff(doc["genes"])))
    if scenario == "paper-4.1-obstacle":
        assert isinstance(m["min_clearance"], float) and m["max_path_deviation"] is None
    else:
        assert m["min_clearance"] is None and isinstance(m["max_path_deviation"], float)
    assert all(math.isfinite(x) for x in (m["fitness"], m["E"]))
    with np.load(out / "trajectory.npz") as data:
        assert set(data.files) >= {"t", "q", "v", "tau", "genes", "active", "tip"}
        assert data["q"].shape == (201, 3) and data["tip"].shape == (201, 2)
        np.testing.assert_allclose(data["q"][-1], m["final_q"])
    for fig in ("ga_history.png", "joints.png", "motion.png", "psc_timeline.png"):
        assert (out / fig).stat().st_size > 5000, fig
    assert len(doc["history"]) == 2
    assert "wrote" in capsys.readouterr().out or code == 1


def test_run_refuses_existing_dir_and_bad_input(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main(["run", "paper-4.1-free", "--out", str(out), *SMALL]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["run", "paper-4.1-free", "--out", str(out), "--force", *SMALL]) == 0
    assert (out / "notes.txt").read_text() == "keep me"  # never delete a user's files
    assert main(["run", "paper-9", "--out", str(tmp_path / "x")]) == 2
    assert "paper-4.1-obstacle" in capsys.readouterr().err
    assert main(["run", "paper-4.1-free", "--out", str(tmp_path / "y"), "--set", "segmnts=3"]) == 2
    assert "segmnts" in capsys.readouterr().err
    assert main(["run", "paper-4.1-free", "--out", str(tmp_path / "z"), "--set", "goal=[1, 1]"]) == 2
    assert "goal" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_scenarios_lists_builtins(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in ("paper-4.1-free", "paper-4.1-obstacle", "paper-4.2-tracking"):
        assert name in out


def test_run_html_and_show(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "paper-4.1-free", "--out", str(out), "--no-figures", "--html", *SMALL]) == 0
    page = (out / "animation.html").read_text()
    assert "<html" in page.lower() and "animation" in page.lower()
    capsys.readouterr()
    assert main(["show", str(out), "--html", str(tmp_path / "again.html")]) == 0
    assert "wrote" in capsys.readouterr().out and (tmp_path / "again.html").stat().st_size > 10000
    assert main(["show", str(out), "--hold", "0.2"]) == 0
    assert "http://127.0.0.1:" in capsys.readouterr().out
    assert main(["show", str(tmp_path / "missing")]) == 2
    assert "result.json" in capsys.readouterr().err


def test_penalty_mode_does_not_call_a_collision_feasible(tmp_path, capsys):
    out = tmp_path / "run"
    # the paper's penalty at its weights lets the GA pass through the obstacle (docs/results.md)
    code = main(
        [
            "run",
            "paper-4.1-obstacle",
            "--out",
            str(out),
            "--set",
            "constraint=penalty",
            "--set",
            "population=30",
            "--set",
            "generations=30",
            "--quiet",
            "--no-figures",
        ]
    )
    m = json.loads((out / "result.json").read_text())["metrics"]
    assert m["min_clearance"] < 0 and m["search_feasible"] and not m["feasible"]
    assert code == 1 and "no feasible sequence found" in capsys.readouterr().err


def test_run_time_limit_and_stagnation_end_the_search_early(tmp_path, capsys):
    base = [
        "--set",
        "T=2.0",
        "--set",
        "segments=4",
        "--set",
        "population=6",
        "--set",
        "generations=40",
        "--quiet",
        "--no-figures",
    ]
    main(["run", "paper-4.1-obstacle", "--out", str(tmp_path / "a"), "--time-limit", "1e-6", *base])
    doc = json.loads((tmp_path / "a" / "result.json").read_text())
    assert doc["metrics"]["stopped"] == "time_limit" and len(doc["history"]) == 1
    main(["run", "paper-4.1-obstacle", "--out", str(tmp_path / "b"), "--stagnation", "2", *base])
    doc = json.loads((tmp_path / "b" / "result.json").read_text())
    assert doc["metrics"]["stopped"] == "stagnation" and len(doc["history"]) < 40
    assert main(["run", "paper-4.1-obstacle", "--out", str(tmp_path / "c"), "--stagnation", "0", *base]) == 2
    assert "stagnation = 0" in capsys.readouterr().err


def test_a_piped_run_says_its_backend_and_progress_in_plain_lines(tmp_path):
    import subprocess
    import sys

    cmd = [
        sys.executable,
        "-m",
        "underactuated",
        "run",
        "paper-4.1-obstacle",
        "--out",
        str(tmp_path / "a"),
        "--set",
        "T=2.0",
        "--set",
        "segments=4",
        "--set",
        "population=6",
        "--set",
        "generations=20",
        "--no-figures",
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)  # stderr is a pipe: no bar
    assert "backend: compiled (the numba kernel" in p.stderr
    lines = [x for x in p.stderr.splitlines() if x.startswith("GA ")]
    assert [x.split()[1] for x in lines] == [f"{g}/20" for g in range(2, 21, 2)]  # every tenth of the run
    assert "rollouts/s" in lines[-1] and "ETA" in lines[-1] and "\r" not in p.stderr
    q = subprocess.run(
        cmd[:6] + [str(tmp_path / "b")] + cmd[7:] + ["--quiet"], capture_output=True, text=True, timeout=300
    )
    assert "backend:" not in q.stderr and "GA " not in q.stderr


def test_the_kernel_cache_is_known_present_or_absent(tmp_path):
    import subprocess
    import sys

    code = "from underactuated.kernel.engine import compiled_cache_present as c; print(c())"
    env = dict(__import__("os").environ, NUMBA_CACHE_DIR=str(tmp_path))  # an empty cache: a first run
    cold = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert cold.stdout.strip() == "False"
    from underactuated import load_scenario

    load_scenario("paper-4.1-obstacle").engine.warmup()  # compiled or loaded: the cache is there now
    from underactuated.kernel.engine import compiled_cache_present

    assert compiled_cache_present() is True


# ------------------------------------------------------------------------------ issue 30
TINY = ["--set", "population=6", "--quiet", "--no-figures"]


def test_a_run_directory_resumes_from_its_own_config(tmp_path, capsys):
    one, two, fresh = tmp_path / "one", tmp_path / "two", tmp_path / "fresh"
    for d in (one, two):
        assert main(["run", "paper-4.1-free", "--seed", "3", "--set", "generations=2", "--out", str(d), *TINY]) == 0
    (two / "result.json").unlink()  # as a run stopped after its last checkpoint: checkpoint.json only
    assert main(["run", "paper-4.1-free", "--seed", "3", "--set", "generations=4", "--out", str(fresh), *TINY]) == 0
    capsys.readouterr()
    # extended from the run's own config and seed (3, not the scenario's 0), into the run directory
    for d in (one, two):
        assert main(["run", str(d), "--resume", "--set", "generations=4", *TINY]) == 0
        assert f"seed 3 -> {d}" in capsys.readouterr().out
        got, ref = (json.loads((p / "result.json").read_text()) for p in (d, fresh))
        assert got["genes"] == ref["genes"] and got["history"] == ref["history"] and got["seed"] == 3
        assert got["config"]["ga"]["generations"] == 4
    assert main(["run", str(one), "--set", "generations=6", *TINY]) == 2
    assert "is a directory, not a scenario: pass --resume" in capsys.readouterr().err
    assert main(["run", str(one), "--resume", "--out", str(tmp_path / "other"), *TINY]) == 2
    assert "resumes into itself" in capsys.readouterr().err
    with pytest.raises(ScenarioError, match="is a directory, not a scenario file"):
        load_scenario(str(one))  # the API says what it is too
    (tmp_path / "empty").mkdir()
    assert main(["run", str(tmp_path / "empty"), "--resume", *TINY]) == 2
    assert "holds neither checkpoint.json nor result.json" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("scenario", "shown", "absent"),
    [
        ("paper-4.1-free", [], ["clearance", "path deviation", "null"]),
        ("paper-4.1-obstacle", ["min clearance"], ["path deviation", "null"]),
        ("paper-4.2-tracking", ["max path deviation"], ["clearance", "null"]),
    ],
)
def test_the_result_line_names_only_the_measures_the_run_has(scenario, shown, absent, tmp_path, capsys):
    main(["run", scenario, "--out", str(tmp_path / "run"), *SMALL, "--no-figures"])
    captured = capsys.readouterr()
    line = next(x for x in captured.out.splitlines() if x.startswith("final q"))
    for text in shown:
        assert f"{text} " in line and " m  feasible" in line, line
    for text in absent:
        assert text not in line and text not in captured.err, line


def test_a_mistyped_setting_gets_a_suggestion(tmp_path, capsys):
    assert main(["run", "paper-4.1-free", "--out", str(tmp_path / "a"), "--set", "generation=5"]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario setting 'generation'" in err and err.rstrip().endswith(
        "did you mean 'generations' or 'ga.generations'?"
    )
    assert main(["run", "paper-4.1-free", "--out", str(tmp_path / "a"), "--set", "zzzz=5"]) == 2
    assert "did you mean" not in capsys.readouterr().err  # nothing close: no guess
    assert not (tmp_path / "a").exists()


def test_a_mistyped_key_of_a_scenario_file_gets_a_suggestion(tmp_path, capsys):
    toml = tmp_path / "mine.toml"
    base = 'robot = "paper-3r"\nx0 = [0,0,0,0,0,0]\ngoal = [1,1,1,0,0,0]\nweights = [1,1,1,1,1,1]\n'
    for text, guess in (
        (base + "segmnts = 4\n", "did you mean 'segments'?"),
        (base + "[ga]\npopulaton = 4\n", "did you mean 'population'?"),
        (base + "[search]\ngain = 'global'\n", "did you mean 'gains'"),
    ):
        toml.write_text(text)
        assert main(["run", str(toml), "--out", str(tmp_path / "out")]) == 2
        assert guess in capsys.readouterr().err
