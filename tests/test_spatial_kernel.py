"""The compiled kernel on spatial revolute chains against Pinocchio and coal.

Arms: example-robot-data's ur5 (meshes, one passive joint) and random spatial chains n = 2..8
(generated arms whose joint axes and joint-frame rotations are made random in the URDF, so the
links stay the generator's capsules). Tolerances as for planar chains (tests/test_kernel.py):
M, h, tip 1e-10 relative to max(1, |·|); sphere and capsule distances 1e-9 m, boxes
``kernel.BOX_TOLERANCE``. Whole rollouts against the Pinocchio engines: tests/test_engines.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from arms import spatial_urdf

from underactuated import Arm, Obstacle, Task, kernel, make_engine, partly_stable_controllers
from underactuated.exceptions import FastPathUnavailable, SimulationError, UnderactuatedError
from underactuated.kernel import CompiledEngine
from underactuated.robot.collision import Scene


def spatial_arm(seed: int, n: int, turn_frames: bool = True) -> Arm:
    arm = Arm.from_urdf(spatial_urdf(np.random.default_rng(seed), n, turn_frames=turn_frames))
    assert not arm.planar
    return arm


@pytest.fixture(scope="module")
def ur5():
    return Arm.from_example_robot_data("ur5", passive=["elbow_joint"])


def _dynamics_error(arm: Arm, rng: np.random.Generator, states: int = 20) -> float:
    chain = kernel.spatial_chain(arm)
    q = rng.uniform(-math.pi, math.pi, (states, arm.n))
    v = rng.normal(0.0, 3.0, (states, arm.n))
    M, h = kernel.chain_dynamics(chain, q, v)
    _, tip = kernel.chain_geometry(chain, None, q)
    worst = 0.0
    for ours, ref in ((M, arm.mass_matrix(q)), (h, arm.bias(q, v)), (tip, arm.tip_position(q))):
        assert ours.shape == ref.shape
        worst = max(worst, float(np.abs(ours - ref).max() / max(1.0, np.abs(ref).max())))
    return worst


def test_ur5_dynamics_and_tip_equal_pinocchio(ur5):
    assert not ur5.planar
    ok, reason = kernel.compiled_available(ur5, None)
    assert ok, reason
    assert _dynamics_error(ur5, np.random.default_rng(0)) < 1e-13  # measured ~1e-15


@pytest.mark.parametrize("turn_frames", [False, True], ids=["generated", "turned-frames"])
@pytest.mark.parametrize("n", range(2, 9))
def test_random_spatial_chains_equal_pinocchio(n, turn_frames):
    arm = spatial_arm(100 + n, n, turn_frames)
    assert _dynamics_error(arm, np.random.default_rng(n)) < 1e-12


def test_the_comparison_sees_a_wrong_parameter(ur5):
    """The agreement above is not vacuous: a 1 % heavier link or a turned axis is seen."""
    chain = kernel.spatial_chain(ur5)
    rng = np.random.default_rng(1)
    q, v = rng.uniform(-3, 3, (6, 6)), rng.normal(0, 2, (6, 6))
    M_ref, h_ref = ur5.mass_matrix(q), ur5.bias(q, v)
    mass = chain.mass.copy()
    mass[3] *= 1.01
    heavy = kernel.SpatialParams(**{**chain.__dict__, "mass": mass})
    assert np.abs(kernel.chain_dynamics(heavy, q, v)[1] - h_ref).max() > 1e-4
    axis = chain.axis.copy()
    axis[1] = axis[1] @ np.array([[1, 0, 0], [0, math.cos(0.01), -math.sin(0.01)], [0, math.sin(0.01), math.cos(0.01)]])
    turned = kernel.SpatialParams(**{**chain.__dict__, "axis": axis})
    assert np.abs(kernel.chain_dynamics(turned, q, v)[0] - M_ref).max() > 1e-5


def test_a_wrong_spatial_kernel_is_refused(ur5, monkeypatch):
    """The construction check compares with Pinocchio and refuses beyond 1e-10."""
    from underactuated.kernel import engine as kernel_engine

    real = kernel.chain_params
    monkeypatch.setattr(
        kernel_engine,
        "chain_params",
        lambda arm: kernel.SpatialParams(**{**real(arm).__dict__, "mass": real(arm).mass * (1 + 1e-8)}),
    )
    task = Task(ur5, partly_stable_controllers(ur5), np.zeros(12), np.zeros(12), np.ones(12))
    with pytest.raises(FastPathUnavailable, match="spatial kernel's .* differs from Pinocchio"):
        CompiledEngine(task)


@pytest.mark.parametrize("shape", ["sphere", "capsule", "box"])
def test_spatial_distances_equal_coal(shape):
    arm = spatial_arm(7, 4)
    rng = np.random.default_rng(8)
    frames = arm.frame_positions(rng.uniform(-math.pi, math.pi, (2, arm.n)))  # (2, n + 1, 3): points the arm reaches
    c1, c2 = (tuple(float(x) for x in 0.5 * (f[1] + f[2])) for f in frames)
    obstacles = {
        "sphere": [Obstacle("sphere", c1, radius=0.15), Obstacle("sphere", c2, radius=0.05)],
        "capsule": [Obstacle("capsule", c1, radius=0.1, length=0.6, angle=0.7)],
        "box": [Obstacle("box", c1, size=(0.3, 0.2, 0.4), angle=-0.4)],
    }[shape]
    scene = Scene.build(arm, obstacles)
    ok, reason = kernel.compiled_available(arm, scene)
    assert ok, reason
    chain, geo = kernel.spatial_chain(arm), kernel.geometry_params(arm, scene)
    q = rng.uniform(-math.pi, math.pi, (200, arm.n))
    ours, _ = kernel.chain_geometry(chain, geo, q)
    ref = scene.clearance(q)
    assert (ref < 0).any() and (ref > 0).any()  # inside and outside both met
    tol = kernel.BOX_TOLERANCE if shape == "box" else 1e-9
    assert np.abs(ours - ref).max() <= tol


def test_mesh_links_near_obstacles_are_refused_with_a_reason(ur5):
    scene = Scene.build(ur5, [Obstacle("sphere", (0.4, 0.0, 0.3), radius=0.1)])
    ok, reason = kernel.compiled_available(ur5, scene)
    assert not ok and "capsule" in reason
    task = Task(ur5, partly_stable_controllers(ur5), np.zeros(12), np.zeros(12), np.ones(12), scene=scene)
    with pytest.raises(FastPathUnavailable, match="capsule") as info:
        CompiledEngine(task)
    assert isinstance(info.value, UnderactuatedError) and info.value.reason
    assert make_engine(task, "auto")[0].name == "pinocchio"


def test_auto_picks_the_kernel_for_a_spatial_arm(ur5):
    task = Task(ur5, partly_stable_controllers(ur5), np.zeros(12), np.zeros(12), np.ones(12))
    assert make_engine(task, "auto")[0].name == "compiled"
    with pytest.raises(SimulationError, match=r"a world point \(x, y, z\), so the path must be \(P >= 2, 3\)"):
        Task(ur5, partly_stable_controllers(ur5), np.zeros(12), np.zeros(12), np.ones(12), path_points=np.zeros((2, 2)))


def test_the_builtin_spatial_scenario_plans_with_the_kernel(tmp_path):
    """``spatial-4r-obstacle``: a spatial arm with a passive joint and a sphere; a short search on
    the kernel, re-measured through Pinocchio and coal, agrees with the kernel's own scores."""
    from underactuated import Result, load_scenario, optimize

    sc = load_scenario("spatial-4r-obstacle", population=16, generations=3)
    assert not sc.arm.planar and sc.arm.passive == (1,) and sc.backend_used == "compiled"
    assert [o.shape for o in sc.obstacles] == ["sphere"]
    res = optimize(sc, seed=0, progress=False)
    raw = sc.engine.score(np.asarray(res.genes)[None, :])
    m = res.metrics
    assert m["backend"] == "compiled" and m["metrics_engine"] == "pinocchio"
    assert m["min_clearance"] == pytest.approx(float(raw.clearance[0]), abs=1e-9)
    assert m["final_error"] == pytest.approx(float(raw.final_error[0]), abs=1e-9)
    res.save(tmp_path / "run")
    assert Result.load(tmp_path / "run").metrics["min_clearance"] == m["min_clearance"]


def test_planar_and_spatial_tables_do_not_mix():
    """A planar arm's geometry (plane frame) with its spatial chain (world frames), or a path of the
    other width, is refused before the compiled code reads the wrong frames or columns."""
    from underactuated import robots
    from underactuated.kernel.params import kernel_scene

    arm = robots.load("paper-3r")
    scene = Scene.build(arm, [Obstacle("circle", (0.5, 0.5), radius=0.06)])
    planar_geo = kernel.geometry_params(arm, scene)
    assert not planar_geo.spatial
    q = np.zeros((2, 3))
    # the spatial chain of a planar arm is a valid chain: its dynamics equal the planar chain's
    M_s, _ = kernel.chain_dynamics(kernel.spatial_chain(arm), q, q)
    np.testing.assert_allclose(M_s, kernel.chain_dynamics(kernel.planar_chain(arm), q, q)[0], atol=1e-14)
    with pytest.raises(ValueError, match="the geometry is a planar chain's; the chain is spatial"):
        kernel.chain_geometry(kernel.spatial_chain(arm), planar_geo, q)
    with pytest.raises(ValueError, match=r"a spatial chain's path is \(P, 3\), got shape \(2, 2\)"):
        kernel_scene(None, 3, np.zeros((2, 2)), spatial=True)
