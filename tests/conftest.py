"""Shared pytest hooks: the header names the package under test (CI checks that the Quick start's
tests import the installed package, not the source tree)."""

from __future__ import annotations

from pathlib import Path

import pytest

import underactuated


def pytest_report_header(config):
    return f"underactuated under test: {Path(underactuated.__file__).parent}"


@pytest.fixture(scope="module")
def resting_acrobot_run(tmp_path_factory):
    """A saved acrobot run whose goal is its start (hanging at rest): a quick robustness suite."""
    import math

    import numpy as np

    from underactuated import load_scenario
    from underactuated.results import Result

    sc = load_scenario("acrobot-swingup", T=0.2, segments=2, goal=[-math.pi / 2, 0.0, 0.0, 0.0])
    result = Result.from_genes(sc, np.zeros(2, dtype=int), np.full(sc.space.n_real, 0.5))
    return result.save(tmp_path_factory.mktemp("rob") / "run", figures=False)
