"""``trajectory.csv`` in double_pendulum's layout (``time, pos1.., vel1.., tau1..``), the columns
its ``load_trajectory`` reads by name, chosen by ``csv_layout`` / ``--csv-layout``."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from underactuated import UnderactuatedError, load_scenario, optimize
from underactuated.cli import main
from underactuated.results import load_result

SMALL = ["--set", "T=1.0", "--set", "segments=4", "--set", "population=4", "--set", "generations=1", "--no-figures"]


def _columns(path):
    """The CSV read by column name, as double_pendulum's loader reads it (pandas.read_csv)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_the_double_pendulum_layout_holds_the_trajectory_by_joint_order(tmp_path):
    sc = load_scenario("paper-4.1-obstacle", T=1.0, segments=4, population=4, generations=1)
    res = optimize(sc, seed=0, progress=False)
    res.save(tmp_path / "dp", figures=False, csv_layout="double_pendulum")
    cols = _columns(tmp_path / "dp" / "trajectory.csv")
    n = sc.arm.n
    names = ["time"] + [f"{k}{i + 1}" for k in ("pos", "vel", "tau") for i in range(n)]
    assert list(cols) == names
    tr = res.trajectory
    np.testing.assert_array_equal(cols["time"], tr.t)
    for i in range(n):
        np.testing.assert_array_equal(cols[f"pos{i + 1}"], tr.q[:, i])
        np.testing.assert_array_equal(cols[f"vel{i + 1}"], tr.v[:, i])
        np.testing.assert_array_equal(cols[f"tau{i + 1}"], tr.tau[:, i])
    assert np.all(cols[f"tau{sc.arm.passive[0] + 1}"] == 0)  # the passive joint takes no torque
    assert load_result(tmp_path / "dp").genes.tolist() == res.genes.tolist()  # the run still loads
    res.save(tmp_path / "toolkit", figures=False)  # the default is unchanged
    assert next(iter(_columns(tmp_path / "toolkit" / "trajectory.csv"))) == "t [s]"
    with pytest.raises(UnderactuatedError, match=r"csv_layout = 'dp'; allowed: toolkit, double_pendulum"):
        res.save(tmp_path / "bad", csv_layout="dp")
    assert not (tmp_path / "bad").exists()


def test_the_cli_flag_writes_it(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "paper-4.1-free", "--out", str(out), "--csv-layout", "double_pendulum", *SMALL]) == 0
    header = (out / "trajectory.csv").read_text().split("\n")[0]
    assert header == "time,pos1,pos2,pos3,vel1,vel2,vel3,tau1,tau2,tau3"
