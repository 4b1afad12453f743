"""The package ships ``py.typed``: its annotations must type-check, or users' type checkers would
flag their correct calls (``ArmSpec(lengths=[...])``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # ~25 s of mypy: the slow tier (and pre-commit's ruff) keep it in CI
def test_the_package_is_typed_and_mypy_is_clean(tmp_path):
    pytest.importorskip("mypy", reason='mypy comes with the test extra: pip install ".[test]"')
    assert (REPO / "underactuated" / "py.typed").is_file()
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy",
            "--cache-dir",
            str(tmp_path / "cache"),
            "--config-file",
            str(REPO / "pyproject.toml"),
            str(REPO / "underactuated"),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=REPO,
    )
    assert p.returncode == 0, p.stdout[-3000:]
    assert "Success: no issues found" in p.stdout


def test_a_users_correct_calls_type_check(tmp_path):
    pytest.importorskip("mypy", reason='mypy comes with the test extra: pip install ".[test]"')
    user = tmp_path / "user.py"
    user.write_text(
        "from underactuated import ArmSpec, Arm, Scenario, Obstacle, partly_stable_controllers\n"
        "spec = ArmSpec(lengths=[0.3, 0.3], masses=[0.3, 0.3], coms=[0.15, 0.15], passive=['joint2'], radius=0.01)\n"
        "arm = Arm.from_spec(ArmSpec.uniform(3, passive=[2]))\n"
        "sc = Scenario(robot=arm, x0=[0.0] * 6, goal=[1.0] * 3 + [0.0] * 3, weights=[1.0] * 6,\n"
        "              obstacles=[Obstacle('circle', (0.5, 0.5), radius=0.06)])\n"
        "tau = partly_stable_controllers(arm)[0].torque([0.0] * 3, [0.0] * 3, [1.0] * 3)\n"
        "import numpy as np\n"
        "from underactuated import robots, simulate, simulate_batch, load_scenario, optimize\n"
        "pscs = partly_stable_controllers(robots.load('paper-3r'))\n"
        "tr = simulate(pscs.arm, pscs, genes=[0, 2, 1, 0], x0=np.zeros(6), x_goal=[1, 1, 1, 0, 0, 0])\n"
        "batch = simulate_batch(pscs.arm, pscs, [[0, 1], [2, 0]], np.zeros(6), [1, 1, 1, 0, 0, 0])\n"
        "t2, singular = pscs.torques([0, 2], np.zeros((2, 3)), np.zeros((2, 3)), [1, 1, 1, 0, 0, 0])\n"
        "res = optimize(load_scenario('paper-4.1-obstacle', segments=20), seed=0, time_limit=60.0)\n"
    )
    p = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "cache"), "--ignore-missing-imports", str(user)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stdout[-3000:]
