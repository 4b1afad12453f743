"""The robots/ registry: names, load, specs; each shipped file regenerates exactly from its spec."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import underactuated.robots as robots
from underactuated import Arm, ArmSpec, UnknownName, generate_urdf

REPO = Path(__file__).resolve().parents[1]
ROBOTS = REPO / "robots"
SHIPPED = sorted(p.stem for p in ROBOTS.glob("*.urdf"))


def test_the_issue_asks_for_these_arms():
    assert set(SHIPPED) >= {"paper-3r", "acrobot", "pendubot"}
    assert len(SHIPPED) >= 5


def test_names_are_the_shipped_files():
    assert robots.names() == SHIPPED
    assert sorted(robots.SPECS) == SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_urdf_regenerates_exactly_from_its_json_spec(name):
    spec = ArmSpec.load(ROBOTS / f"{name}.json")
    assert generate_urdf(spec) == (ROBOTS / f"{name}.urdf").read_text()


@pytest.mark.parametrize("name", SHIPPED)
def test_json_spec_is_the_registry_spec(name):
    spec = ArmSpec.load(ROBOTS / f"{name}.json")
    assert spec == robots.SPECS[name]
    assert json.loads((ROBOTS / f"{name}.json").read_text()) == robots.SPECS[name].to_dict()
    assert robots.spec(name) == robots.SPECS[name]


@pytest.mark.parametrize("name", SHIPPED)
def test_load_gives_the_spec_split(name):
    spec = robots.SPECS[name]
    arm = robots.load(name)
    assert isinstance(arm, Arm)
    assert arm.n == spec.n
    assert arm.passive == spec.passive and arm.passive_source == "urdf"
    assert arm.joint_names == spec.joint_names
    assert arm.n_psc == math.comb(spec.n, spec.n - len(spec.passive))
    assert robots.path(name).name == f"{name}.urdf"
    assert robots.path(name).read_text() == (ROBOTS / f"{name}.urdf").read_text()
    default_axes = all(a == (0.0, 0.0, 1.0) for a in spec.axes) and all(d == (1.0, 0.0, 0.0) for d in spec.directions)
    assert arm.planar == default_axes  # the spatial arms are the ones with other axes
    if arm.planar:
        assert arm.gravity_in_plane == (spec.plane == "vertical")


def test_load_with_passive_override():
    arm = robots.load("paper-3r", passive=["joint1"])
    assert arm.passive == (0,) and arm.passive_source == "argument"


def test_paper_arm_is_table_1():
    spec = robots.SPECS["paper-3r"]
    assert spec.lengths == (0.3, 0.3, 0.3)
    assert spec.masses == (0.3, 0.3, 0.3)
    assert spec.coms == (0.15, 0.15, 0.15)
    assert spec.passive == (2,)  # joint3
    assert spec.plane == "horizontal"
    assert [i[5] for i in spec.inertias] == pytest.approx([0.00225] * 3, rel=1e-15)  # rod m l²/12


def test_the_other_arms():
    assert robots.SPECS["acrobot"].passive == (0,) and robots.SPECS["pendubot"].passive == (1,)
    for name in ("acrobot", "pendubot"):
        assert robots.SPECS[name].plane == "vertical"
    four = [s for s in robots.SPECS.values() if s.n == 4]
    assert four and len(four[0].passive) == 2
    assert any(s.n == 5 for s in robots.SPECS.values())


def test_readme_table_lists_every_robot():
    readme = (ROBOTS / "README.md").read_text()
    for name in SHIPPED:
        spec = robots.SPECS[name]
        row = next(line for line in readme.splitlines() if line.startswith(f"| `{name}` |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[1] == str(spec.n)
        assert cells[2] == ", ".join(f"joint{i + 1}" for i in spec.passive)
        assert cells[-1] == str(math.comb(spec.n, spec.n - len(spec.passive)))


def test_build_writes_what_is_shipped(tmp_path):
    written = robots.build(tmp_path)
    assert sorted(p.name for p in written) == sorted(p.name for p in ROBOTS.iterdir() if p.is_file())
    for path in written:
        assert path.read_text() == (ROBOTS / path.name).read_text(), path.name


@pytest.mark.parametrize("call", [robots.load, robots.path, robots.spec])
def test_unknown_name_lists_valid_names(call):
    with pytest.raises(UnknownName) as info:
        call("paper-4r")
    message = str(info.value)
    assert "'paper-4r'" in message
    for name in SHIPPED:
        assert name in message
    assert isinstance(info.value, KeyError) and isinstance(info.value, ValueError)
    assert info.value.valid == SHIPPED


@pytest.mark.parametrize("name", ["../robots/paper-3r", "", "paper-3r.urdf"])
def test_names_that_are_not_registry_names(name):
    with pytest.raises(UnknownName):
        robots.path(name)
