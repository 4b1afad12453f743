"""ArmSpec: every bad input is a clear, typed error that names the bad value; dict/JSON round trip."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from underactuated import ArmSpec, SpecError
from underactuated.exceptions import UnderactuatedError


def three(**overrides):
    """Keyword arguments of a valid 3-link arm, with overrides."""
    kwargs = dict(lengths=(0.3, 0.3, 0.3), masses=(0.3, 0.3, 0.3), coms=(0.15, 0.15, 0.15), passive=(2,))
    kwargs.update(overrides)
    return kwargs


def raises_spec_error(match: str, **overrides) -> SpecError:
    with pytest.raises(SpecError, match=match) as info:
        ArmSpec(**three(**overrides))
    return info.value


def test_errors_are_value_errors():
    assert issubclass(SpecError, UnderactuatedError)
    assert issubclass(SpecError, ValueError)


def test_valid_spec_has_documented_defaults():
    spec = ArmSpec(**three())
    assert spec.n == 3
    assert spec.passive == (2,)
    assert spec.active == (0, 1)
    assert spec.joint_names == ("joint1", "joint2", "joint3")
    # Uniform rod: m l^2 / 12 = 0.3 * 0.09 / 12 = 0.00225 kg m² about the COM (docs/errata.md, Tab. 1).
    for ixx, ixy, ixz, iyy, iyz, izz in spec.inertias:
        assert izz == pytest.approx(0.00225, rel=1e-15)
        assert iyy == pytest.approx(0.00225, rel=1e-15)
        assert (ixy, ixz, iyz) == (0.0, 0.0, 0.0)
        assert ixx == pytest.approx(0.3 * 0.01**2 / 2)  # solid cylinder of the default radius 0.01 m
    assert spec.damping == (0.0, 0.0, 0.0) and spec.friction == (0.0, 0.0, 0.0)
    assert spec.plane == "horizontal"


def test_scalars_broadcast_and_names_resolve():
    spec = ArmSpec(lengths=[0.2, 0.3, 0.4, 0.5], masses=1.0, coms=0.1, passive=["joint4", "joint2"])
    assert spec.masses == (1.0, 1.0, 1.0, 1.0)
    assert spec.coms == (0.1, 0.1, 0.1, 0.1)
    assert spec.passive == (1, 3)  # names -> 0-based indices, sorted
    assert ArmSpec.uniform(4, passive="joint1").passive == (0,)
    assert ArmSpec.uniform(4, passive=np.array([3, 1])).passive == (1, 3)


# ---------------------------------------------------------------- number of links
@pytest.mark.parametrize("value, count", [((0.3,), 1), (0.3, 1), ((), 0)])
def test_fewer_than_two_links(value, count):
    with pytest.raises(SpecError, match=rf"n >= 2 links, got n = {count}$"):
        ArmSpec(lengths=value, masses=value, coms=value, passive=[0])


@pytest.mark.parametrize("n", [1, 0, -3, 2.5, math.nan, math.inf, "3", True])
def test_uniform_needs_integer_n_at_least_2(n):
    with pytest.raises(SpecError, match="n >= 2") as info:
        ArmSpec.uniform(n, passive=[0])
    assert repr(n) in str(info.value)


def test_inconsistent_counts_name_the_field():
    err = raises_spec_error("masses", masses=(0.3, 0.3))
    assert "3 values" in str(err) and "0.3" in str(err)


# ---------------------------------------------------------------- passive joints
def test_all_joints_passive():
    raises_spec_error("all 3 joints are passive", passive=(0, 1, 2))
    raises_spec_error("all 3 joints are passive", passive=("joint1", "joint2", "joint3"))


@pytest.mark.parametrize("passive", [(), []])
def test_no_passive_joint(passive):
    raises_spec_error("at least one passive joint", passive=passive)


@pytest.mark.parametrize("name", ["joint4", "joint0", "elbow", "Joint1"])
def test_unknown_joint_name_lists_valid_names(name):
    err = raises_spec_error(f"unknown passive joint '{name}'", passive=(name,))
    assert "joint1, joint2, joint3" in str(err)


@pytest.mark.parametrize("passive, shown", [((1, 1), "1"), ((1, "joint2"), "'joint2'"), (("joint3", 2), "2")])
def test_duplicate_passive_joint(passive, shown):
    raises_spec_error(f"passive joint {shown} is listed twice", passive=passive)


@pytest.mark.parametrize("index", [3, -1, 99])
def test_out_of_range_index(index):
    raises_spec_error(rf"index {index} out of range; allowed 0\.\.2", passive=(index,))


@pytest.mark.parametrize("item", [True, 1.0, math.nan, None])
def test_passive_item_of_wrong_type(item):
    raises_spec_error(rf"passive joint {re.escape(repr(item))} must be", passive=(item,))


# ---------------------------------------------------------------- lengths, masses, COM
@pytest.mark.parametrize("value", [0.0, -0.1, 1e-5, 1e16])
def test_length_out_of_bounds(value):
    raises_spec_error(
        rf"lengths\[1\] = {re.escape(str(value))} m: link lengths must be in 0.0001..1000 m",
        lengths=(0.3, value, 0.3),
        coms=(0.15, 0.0, 0.15),
    )


@pytest.mark.parametrize("value", [0.0, -0.2, 1e-300, 1e7])
def test_mass_out_of_bounds(value):
    raises_spec_error(
        rf"masses\[2\] = {re.escape(str(value))} kg: link masses must be in 1e-06..1e\+06 kg", masses=(0.3, 0.3, value)
    )


@pytest.mark.parametrize("com", [0.31, -0.01, 1.0])
def test_com_outside_link(com):
    err = raises_spec_error(rf"coms\[1\] = {com} m lies outside link 2", coms=(0.15, com, 0.15))
    assert "0 to 0.3 m" in str(err)


def test_com_at_link_ends_is_allowed():
    spec = ArmSpec(**three(coms=(0.0, 0.3, 0.15)))
    assert spec.coms == (0.0, 0.3, 0.15)


# ---------------------------------------------------------------- inertia
@pytest.mark.parametrize(
    "inertia",
    [
        -1e-3,  # izz < 0
        0.0,  # izz = 0: singular
        (1e-3, 0.0, 0.0, 1e-3, 0.0, -1e-3),  # izz < 0 in the full tensor
        (1.0, 2.0, 0.0, 1.0, 0.0, 1.0),  # positive diagonal, indefinite: eigenvalues -1, 1, 3
        (1.0, 0.0, 0.0, 1.0, 0.0, 0.0),  # positive semi-definite only
    ],
)
def test_inertia_not_positive_definite(inertia):
    err = raises_spec_error(r"inertias\[1\] = .* not positive definite", inertias=[None, inertia, None])
    assert repr(inertia) in str(err)


def test_indefinite_tensor_reports_its_eigenvalues():
    err = raises_spec_error("not positive definite", inertias=[None, (1.0, 2.0, 0.0, 1.0, 0.0, 1.0), None])
    assert "-1.0" in str(err) and "3.0" in str(err)


def test_inertia_wrong_shape_and_count():
    raises_spec_error(r"inertias\[0\] must be izz or", inertias=[(1e-3, 1e-3), None, None])
    raises_spec_error("inertias must have 3 entries", inertias=[1e-3, 1e-3])


def test_inertia_accepted_forms():
    spec = ArmSpec(**three(inertias=[2e-3, (1e-3, 0.0, 0.0, 2e-3, 0.0, 3e-3), None]))
    assert spec.inertias[0][5] == 2e-3 and spec.inertias[0][3] == 2e-3
    assert spec.inertias[1] == (1e-3, 0.0, 0.0, 2e-3, 0.0, 3e-3)
    assert spec.inertias[2][5] == pytest.approx(0.3 * 0.3**2 / 12)


# ---------------------------------------------------------------- NaN / inf anywhere
PER_LINK = [
    "lengths",
    "masses",
    "coms",
    "damping",
    "friction",
    "lower",
    "upper",
    "effort",
    "velocity",
    "radius",
]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("field", PER_LINK)
def test_non_finite_per_link_value(field, bad):
    values = list(three().get(field, (0.1, 0.1, 0.1)))
    if field == "upper":
        values = [1.0, 1.0, 1.0]
    values[1] = bad
    err = raises_spec_error(rf"{field} must be finite", **{field: values})
    assert repr(bad) in str(err)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_inertia(bad):
    raises_spec_error(r"inertias\[1\] must be finite", inertias=[None, bad, None])
    raises_spec_error(r"inertias\[0\] must be finite", inertias=[(1e-3, 0, 0, 1e-3, 0, bad), None, None])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1.0, "strong", (9.81, 1.0)])
def test_bad_gravity(bad):
    err = raises_spec_error("gravity", gravity=bad)
    assert repr(bad) in str(err)


@pytest.mark.parametrize("field", ["lengths", "masses", "damping"])
def test_non_numeric_value(field):
    err = raises_spec_error(f"{field} must be a number or a list of numbers", **{field: "abc"})
    assert "'abc'" in str(err)


# ---------------------------------------------------------------- other ranges
def test_negative_damping_and_friction():
    raises_spec_error(r"damping\[0\] = -0.1: must be >= 0", damping=(-0.1, 0.0, 0.0))
    raises_spec_error(r"friction\[2\] = -1.0: must be >= 0", friction=(0.0, 0.0, -1.0))


def test_limits_must_be_ordered():
    raises_spec_error("joint 2: lower limit 1.0 must be < upper limit 1.0", lower=(-1, 1, -1), upper=(1, 1, 1))


def test_effort_needed_on_active_joints_only():
    raises_spec_error(r"effort\[0\] = 0.0 N m for active joint1", effort=(0.0, 5.0, 5.0))
    assert ArmSpec(**three(effort=(5.0, 5.0, 0.0))).effort[2] == 0.0  # passive: any value


def test_bad_plane_velocity_radius_name():
    raises_spec_error("plane = 'diagonal'; allowed: horizontal, vertical", plane="diagonal")
    raises_spec_error(r"velocity\[1\] = 0.0: must be > 0", velocity=(1.0, 0.0, 1.0))
    raises_spec_error(r"radius\[0\] = -0.01: must be > 0", radius=(-0.01, 0.01, 0.01))
    raises_spec_error("name = 'my arm'", name="my arm")
    raises_spec_error("name = ''", name="")


# ---------------------------------------------------------------- dict / JSON round trip
def rich_spec() -> ArmSpec:
    return ArmSpec(
        lengths=(0.5, 0.4, 0.3, 0.2),
        masses=(2.0, 1.5, 1.0, 0.5),
        coms=(0.2, 0.25, 0.1, 0.2),
        passive=("joint2", 3),
        inertias=[0.05, (0.01, 0.001, 0.0, 0.02, 0.0, 0.03), None, 0.002],
        damping=(0.1, 0.0, 0.05, 0.0),
        friction=(0.0, 0.2, 0.0, 0.01),
        lower=(-1.0, -2.0, -3.0, -1.5),
        upper=(1.0, 2.0, 3.0, 1.5),
        effort=(7.0, 0.0, 3.0, 0.0),
        velocity=(4.0, 5.0, 6.0, 7.0),
        plane="vertical",
        gravity=9.80665,
        radius=(0.03, 0.02, 0.02, 0.01),
        name="rich-arm_4",
    )


@pytest.mark.parametrize("make", [rich_spec, lambda: ArmSpec(**three())])
def test_dict_json_round_trip(make, tmp_path):
    spec = make()
    data = spec.to_dict()
    text = json.dumps(data, allow_nan=False)  # plain JSON: no tuples, numpy types or NaN
    again = ArmSpec.from_dict(json.loads(text))
    assert again == spec
    assert again.to_dict() == data
    spec.save(tmp_path / "arm.json")
    assert ArmSpec.load(tmp_path / "arm.json") == spec
    assert json.loads((tmp_path / "arm.json").read_text()) == data


def test_to_dict_holds_the_resolved_values():
    data = rich_spec().to_dict()
    assert data["passive"] == [1, 3]
    assert data["inertias"][0] == [2.0 * 0.03**2 / 2, 0.0, 0.0, 0.05, 0.0, 0.05]
    assert data["inertias"][2][5] == pytest.approx(1.0 * 0.3**2 / 12)
    assert data["plane"] == "vertical" and data["name"] == "rich-arm_4"


def test_from_dict_rejects_unknown_and_missing_keys():
    data = ArmSpec(**three()).to_dict()
    with pytest.raises(SpecError, match=r"unknown spec keys \['colour'\]"):
        ArmSpec.from_dict({**data, "colour": "red"})
    del data["coms"]
    with pytest.raises(SpecError, match=r"missing required keys \['coms'\]"):
        ArmSpec.from_dict(data)


def test_from_dict_validates_values():
    data = ArmSpec(**three()).to_dict()
    data["masses"] = [0.3, float("nan"), 0.3]
    with pytest.raises(SpecError, match="masses must be finite"):
        ArmSpec.from_dict(data)


def test_load_rejects_bad_json(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(SpecError, match="bad.json.*not valid JSON"):
        ArmSpec.load(bad)
    bad.write_text("[1, 2, 3]")
    with pytest.raises(SpecError, match="must hold a JSON object"):
        ArmSpec.load(bad)


def test_spec_is_frozen():
    spec = ArmSpec(**three())
    with pytest.raises(AttributeError):
        spec.lengths = (1.0, 1.0, 1.0)  # type: ignore[misc]


# ---------------------------------------------------------------- spatial arms: axes and directions
def test_axes_and_directions_default_to_the_planar_arm():
    spec = ArmSpec(**three())
    assert spec.axes == ((0.0, 0.0, 1.0),) * 3
    assert spec.directions == ((1.0, 0.0, 0.0),) * 3
    assert ArmSpec(**three(axes="z", directions=[1, 0, 0])) == spec
    assert ArmSpec(**three(axes=[(0, 0, 5)], directions=["x", "x", "x"])) == spec
    # a default spec's dict (and so its JSON file) has no axes or directions keys, as before
    assert "axes" not in spec.to_dict() and "directions" not in spec.to_dict()
    assert list(spec.to_dict())[-1] == "name"


def test_old_spec_dicts_load_unchanged():
    data = ArmSpec(**three()).to_dict()
    assert ArmSpec.from_dict(data).axes == ((0.0, 0.0, 1.0),) * 3  # no axes key: the planar arm


def test_axes_letters_vectors_broadcast_and_normalise():
    spec = ArmSpec(**three(axes=["z", "-y", (3.0, 0.0, 4.0)], directions=(0, 2, 0)))
    assert spec.axes == ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (0.6, 0.0, 0.8))
    assert spec.directions == ((0.0, 1.0, 0.0),) * 3
    assert ArmSpec(**three(axes="-x")).axes == ((-1.0, 0.0, 0.0),) * 3
    assert ArmSpec(**three(axes=np.array([[0, 0, 1], [0, 1, 0], [1, 0, 0]]))).axes[1] == (0.0, 1.0, 0.0)
    # no -0.0 is stored (it would show in files as "-0.0")
    assert all(math.copysign(1.0, c) == 1.0 for a in ArmSpec(**three(axes="-z")).axes for c in a[:2])
    rng = np.random.default_rng(0)
    for v in rng.normal(size=(20, 3)) * 10.0 ** rng.uniform(-6, 6, (20, 1)):
        a = ArmSpec(**three(axes=tuple(v))).axes[0]
        assert abs(np.linalg.norm(a) - 1.0) < 1e-15
        np.testing.assert_allclose(a, v / np.linalg.norm(v), rtol=1e-15, atol=1e-16)


def test_spatial_dict_json_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    spec = ArmSpec(
        **three(
            axes=[tuple(rng.normal(size=3)), "y", "-x"],
            directions=rng.normal(size=(3, 3)),
            inertias=[None, 0.01, (0.01, 0.001, 0.0, 0.02, 0.0, 0.03)],
        )
    )
    data = spec.to_dict()
    assert data["axes"][1:] == [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
    again = ArmSpec.from_dict(json.loads(json.dumps(data, allow_nan=False)))
    assert again == spec and again.to_dict() == data
    spec.save(tmp_path / "arm.json")
    assert ArmSpec.load(tmp_path / "arm.json") == spec
    only_axes = ArmSpec(**three(axes="y")).to_dict()
    assert "axes" in only_axes and "directions" not in only_axes


@pytest.mark.parametrize("direction", ["y", "-z", (1.0, -2.0, 0.5)])
def test_rod_inertia_turns_with_the_link(direction):
    spec = ArmSpec(**three(directions=direction, inertias=[None, 0.004, (0.01, 0.001, 0.0, 0.02, 0.0, 0.03)]))
    d = np.array(spec.directions[0])
    normal = np.cross(d, [0.3, 0.5, 0.7])
    normal /= np.linalg.norm(normal)
    for i, (transverse, axial) in enumerate([(0.00225, 0.3 * 0.01**2 / 2), (0.004, 0.3 * 0.01**2 / 2)]):
        ixx, ixy, ixz, iyy, iyz, izz = spec.inertias[i]
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        np.testing.assert_allclose(tensor @ d, axial * d, rtol=0, atol=1e-17)  # m r²/2 about the link
        np.testing.assert_allclose(tensor @ normal, transverse * normal, rtol=0, atol=1e-17)  # m l²/12 across
    assert spec.inertias[2] == (0.01, 0.001, 0.0, 0.02, 0.0, 0.03)  # a full tensor stays in the link frame


BAD_VECTORS = [
    ((0, 0, 0), "is the zero vector"),
    ([0.0, 0.0, 0.0], "is the zero vector"),
    ((math.nan, 0, 1), "non-zero finite 3-vector"),
    ((0, math.inf, 1), "non-zero finite 3-vector"),
    ((1, 0), "non-zero finite 3-vector"),
    ((1, 0, 0, 0), "non-zero finite 3-vector"),
    ("w", "one of x, y, z, -x, -y, -z"),
    ("+x", "one of x, y, z, -x, -y, -z"),
    ("xy", "one of x, y, z, -x, -y, -z"),
    (5, "one of x, y, z, -x, -y, -z"),
    ((True, False, False), "non-zero finite 3-vector"),
    (("a", "b", "c"), "non-zero finite 3-vector"),
]


@pytest.mark.parametrize("key, what", [("axes", "a joint axis"), ("directions", "a link direction")])
@pytest.mark.parametrize("bad, match", BAD_VECTORS)
def test_bad_axes_and_directions_name_index_value_and_what_is_allowed(key, what, bad, match):
    err = raises_spec_error(rf"{key}\[1\] = {re.escape(repr(bad))}", **{key: ["z" if key == "axes" else "x", bad, "y"]})
    assert match in str(err) and what in str(err)
    # one bad value for all joints is named without an index (a tuple of non-numbers is a list
    # of per-joint values: its first one is named)
    if bad in (("a", "b", "c"), (True, False, False)):
        raises_spec_error(rf"{key}\[0\] = {re.escape(repr(bad[0]))}: {what} must be", **{key: bad})
    else:
        raises_spec_error(rf"{key} = {re.escape(repr(bad))}.*: {what} must be one of x, y, z, -x, -y, -z", **{key: bad})


@pytest.mark.parametrize("key, per", [("axes", "joint"), ("directions", "link")])
def test_wrong_number_of_axes_or_directions(key, per):
    raises_spec_error(rf"{key} must be one value or 3 values \(one per {per}\), got 2", **{key: ["z", "y"]})
    raises_spec_error(rf"{key} must be one value or 3 values \(one per {per}\), got 0", **{key: []})
    raises_spec_error(rf"{key} must be one value or 3 values \(one per {per}\), got 4", **{key: ["x"] * 4})
