"""``underactuated robustness RUN_DIR``: writes robustness.json, .csv and .png for a saved run,
prints the score table, and refuses bad flags with one line and exit code 2 before any run."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from underactuated.cli import main

FAST = ["--engine", "pinocchio", "--levels", "2", "--reps", "2", "--perturbation-runs", "2", "--duration", "0.04"]


@pytest.fixture(scope="module")
def run_dir(resting_acrobot_run):
    return resting_acrobot_run


def test_the_command_writes_its_three_files_and_prints_the_scores(run_dir, capsys):
    assert main(["robustness", str(run_dir), *FAST, "--seed", "3"]) == 0
    out = capsys.readouterr().out
    folder = run_dir / "robustness"
    doc = json.loads((folder / "robustness.json").read_text())
    assert doc["format"] == "underactuated-robustness/1" and doc["engine"] == "pinocchio"
    assert list(doc["scores"]) == ["model", "measurement_noise", "u_noise", "u_responsiveness", "delay", "perturbation"]
    assert doc["counts"] == {
        "model": 20,
        "measurement_noise": 4,
        "u_noise": 4,
        "u_responsiveness": 2,
        "delay": 2,
        "perturbation": 2,
    }
    assert doc["overall"] == pytest.approx(np.mean(list(doc["scores"].values())))
    s = doc["settings"]
    assert (s["seed"], s["levels"], s["reps"], s["N"], s["final_tolerance"], s["rest_tolerance"]) == (
        3,
        2,
        2,
        20,
        0.35,
        1.0,
    )
    assert len(doc["runs"]) == 34 and doc["wall_time"] > 0
    first = doc["runs"][0]
    assert set(first) >= {"category", "parameter", "level", "value", "rep", "final", "diverged", "success"}
    with open(folder / "robustness.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert len(table) == 34 and table[0]["category"] == "model" and table[0]["parameter"] == "Ir"
    assert [r["success"] == "True" for r in table] == [r["success"] for r in doc["runs"]]
    assert (folder / "robustness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for cat, score in doc["scores"].items():  # the printed table is the JSON's
        assert any(line.split()[:2] == [cat, f"{score:.3f}"] for line in out.splitlines())
    assert f"{doc['overall']:.3f}" in out and "wall time" in out


def test_json_output_and_an_out_folder(run_dir, tmp_path, capsys):
    out = tmp_path / "elsewhere"
    argv = ["robustness", str(run_dir), *FAST, "--categories", "delay,u_responsiveness", "--out", str(out), "--json"]
    assert main([*argv, "--final-tolerance", "0.5", "--rest-tolerance", "2"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc["scores"]) == ["u_responsiveness", "delay"] and doc["counts"] == {"u_responsiveness": 2, "delay": 2}
    saved = json.loads((out / "robustness.json").read_text())
    assert saved["settings"]["final_tolerance"] == 0.5 and saved["settings"]["rest_tolerance_from"] == "argument"
    assert saved["scores"] == doc["scores"] and set(doc["files"]) == {
        "robustness.json",
        "robustness.csv",
        "robustness.png",
    }


@pytest.mark.parametrize(
    "flags, shown",
    [
        (["--levels", "1"], "argument --levels"),
        (["--reps", "0"], "argument --reps"),
        (["--categories", "model,noise"], "'noise'"),
        (["--engine", "mujoco"], "argument --engine"),
        (["--final-tolerance", "-1"], "argument --final-tolerance"),
        (["--duration", "nan"], "argument --duration"),
    ],
)
def test_bad_flags_exit_2_with_one_line(run_dir, tmp_path, capsys, flags, shown):
    with pytest.raises(SystemExit) as info:
        main(["robustness", str(run_dir), "--out", str(tmp_path / "x"), *flags])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("underactuated robustness: error: ") and shown in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_a_duration_off_the_time_grid_is_one_line_before_any_run(run_dir, tmp_path, capsys):
    assert (
        main(["robustness", str(run_dir), "--engine", "pinocchio", "--duration", "0.003", "--out", str(tmp_path)]) == 2
    )
    err = capsys.readouterr().err
    assert "multiple of the scenario's dt = 0.002 s" in err and err.count("\n") == 1
    assert not (tmp_path / "robustness.json").exists()
    assert main(["robustness", str(tmp_path / "missing"), "--engine", "pinocchio"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_an_observer_in_front_goes_to_its_own_folder_and_is_recorded(run_dir, capsys):
    argv = ["robustness", str(run_dir), *FAST, "--categories", "measurement_noise", "--observer", "0.9,0.5,0.1"]
    assert main(argv) == 0
    doc = json.loads((run_dir / "robustness-observer" / "robustness.json").read_text())
    assert doc["settings"]["observer"] == {"dt": 0.002, "alpha": 0.9, "beta": 0.5, "gamma": 0.1}
    assert doc["settings"]["controller"] == "SwitchingController"
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["robustness", str(run_dir), *FAST, "--observer", "2,1,0"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) <= 2 and "alpha" in err[-1]
