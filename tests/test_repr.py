"""Interactive use: every public object has a one-line repr (a notebook cell or a log line shows
what it is, not its arrays, Pinocchio dumps or URDF), the run record and the scenario a small HTML
table, and ``import underactuated as ua`` reaches the subpackages as attributes (PEP 562)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import underactuated as ua
from underactuated import load_scenario, optimize

#: Longest repr allowed (the settings records keep the dataclass repr: every setting, one line).
LIMIT = 300


@pytest.fixture(scope="module")
def run():
    sc = load_scenario("paper-4.1-obstacle", T=2.0, segments=8, population=12, generations=2)
    return sc, optimize(sc, seed=0, progress=False)


def _objects(sc, res):
    ev = sc.score(np.zeros((2, 8), dtype=int))
    return {
        "Scenario": sc,
        "ScenarioConfig": sc.config,
        "Runtime": sc.runtime,
        "GASettings": sc.config.ga,
        "SearchSettings": sc.search,
        "SearchSpace": sc.space,
        "PSCFamily": sc.controllers,
        "PSC": sc.controllers[0],
        "Task": sc.task,
        "Schedule": sc.schedule(None, 1),
        "Result": res,
        "Trajectory": res.trajectory,
        "BatchTrajectory": sc.runtime.reference.rollouts(np.zeros((2, 8), dtype=int)),
        "Generation": res.history[0],
        "Evaluation": ev,
        "RawScores": ev.raw,
        "ObjectiveSettings": sc.objective,
        "PinocchioEngine": sc.runtime.reference,
        "engine": sc.engine,
        "Arm": sc.arm,
        "Obstacle": sc.obstacles[0],
    }


def test_every_public_object_has_a_one_line_repr(run):
    sc, res = run
    for name, obj in _objects(sc, res).items():
        text = repr(obj)
        assert "\n" not in text and len(text) <= LIMIT, f"{name}: {len(text)} characters: {text[:300]}"
        assert " object at 0x" not in text, f"{name} has the default repr: {text}"


def test_the_record_and_the_scenario_show_as_small_html_tables(run):
    sc, res = run
    for obj, words in ((res, ("fitness", "feasible", "final error")), (sc, ("passive joints", "constraint"))):
        html = obj._repr_html_()
        assert html.startswith("<table>") and len(html) < 4000
        assert all(w in html for w in words)


def test_subpackages_are_attributes_of_the_package():
    code = (
        "import sys, underactuated as ua\n"
        "assert 'matplotlib' not in sys.modules and 'meshcat' not in sys.modules\n"
        "print(ua.robots.names()[0], ua.viz.__name__, ua.plots.__name__, ua.sweep.__name__)\n"
        "assert 'robots' in dir(ua)\n"
        "try:\n    ua.no_such_thing\nexcept AttributeError as e:\n    print(e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0].split()[1:] == ["underactuated.viz", "underactuated.viz.plots", "underactuated.sweep"]
    assert out[1] == "module 'underactuated' has no attribute 'no_such_thing'"
    assert ua.robots.load("paper-3r").n == 3
