"""Without the ``oc`` extra (crocoddyl), the polish says how to install it, from the API and the
CLI, before any work; the rest of the toolkit does not need it. Skipped where crocoddyl runs."""

from __future__ import annotations

import pytest

from underactuated import PolishUnavailable, load_scenario, optimize
from underactuated import oc as P
from underactuated.cli import main

try:
    P.require_crocoddyl()
    pytest.skip("crocoddyl is installed and runs here: tests/test_polish.py covers the polish", allow_module_level=True)
except PolishUnavailable:
    pass


def test_polish_without_crocoddyl_names_the_extra(tmp_path, capsys):
    sc = load_scenario("paper-4.1-free", T=0.5, segments=5, population=6, generations=1, backend="pinocchio")
    result = optimize(sc, seed=0, progress=False)
    with pytest.raises(PolishUnavailable, match=r'pip install "\.\[oc\]" in a source checkout'):
        P.polish(result)
    P.PolishSettings(max_iterations=5)  # the settings need no crocoddyl
    run = tmp_path / "run"
    result.save(run, figures=False)
    assert main(["polish", str(run)]) == 2
    err = capsys.readouterr().err
    assert "underactuated polish: error:" in err and "[oc]" in err
    assert not (run / "polished").exists()
