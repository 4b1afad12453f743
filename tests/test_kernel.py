"""The compiled kernel (``underactuated.kernel``) on planar chains against Pinocchio and coal
(spatial chains: tests/test_spatial_kernel.py).

Tolerances (measured, then set with a margin; see the package doc):
- M(q), h(q, v): 1e-10 relative to max(1, |·|) (measured ~1e-16 for n = 2..10);
- circle/sphere/capsule distances: 1e-9 m (measured ~5e-16 m, inside and outside);
- box distances: ``kernel.BOX_TOLERANCE`` = 1e-6 m (coal's GJK; measured ≤ 4e-7 m apart, ~1e-16 m
  overlapping);
- whole rollouts (q, v, τ vs ``simulate`` / ``simulate_batch``): 1e-9 (measured ~1e-14 for
  non-diverging sequences).

Scores against the Pinocchio engine on every built-in scenario are the conformance suite's
(tests/test_engines.py).
"""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import fields

import numpy as np
import pytest

from underactuated import Arm, ArmSpec, kernel, partly_stable_controllers, robots
from underactuated.exceptions import FastPathUnavailable, SimulationError
from underactuated.kernel import CompiledEngine
from underactuated.kernel import engine as kernel_engine
from underactuated.robot.collision import Obstacle, Scene
from underactuated.scenario import load_scenario
from underactuated.sim.objectives import RawScores
from underactuated.sim.task import Task


def task_of(sc) -> Task:
    """The ``Task`` of a loaded scenario, from its pieces."""
    return Task(
        sc.arm,
        sc.controllers,
        sc.x0,
        sc.goal,
        sc.weights,
        sc.T,
        sc.dt,
        sc.scene if sc.obstacles else None,
        sc.path_points,
    )


def random_arm(rng: np.random.Generator, n: int, plane: str) -> Arm:
    lengths = rng.uniform(0.1, 1.5, n)
    passive = sorted(rng.choice(n, size=int(rng.integers(1, max(2, n // 2 + 1))), replace=False).tolist())
    spec = ArmSpec(
        lengths=tuple(lengths),
        masses=tuple(rng.uniform(0.1, 3.0, n)),
        coms=tuple(lengths * rng.uniform(0.05, 0.95, n)),
        inertias=tuple((float(x),) for x in rng.uniform(1e-4, 0.2, n)),
        passive=tuple(passive),
        damping=tuple(rng.uniform(0.0, 0.5, n)),
        friction=tuple(rng.uniform(0.0, 0.3, n)),
        plane=plane,
    )
    return Arm.from_spec(spec)


def twisted_arm_urdf() -> str:
    """The paper arm with a yawed joint placement, a flipped axis and axial offsets."""
    text = robots.load("paper-3r").urdf
    text = text.replace(
        '<origin xyz="0.3 0.0 0.0" rpy="0.0 -0.0 0.0"/>\n    <axis xyz="0.0 0.0 1.0"/>',
        '<origin xyz="0.3 0.05 0.02" rpy="0.0 0.0 0.4"/>\n    <axis xyz="0.0 0.0 -1.0"/>',
        1,
    )
    return text


@pytest.fixture(scope="module")
def paper():
    return load_scenario("paper-4.1-obstacle")


# ------------------------------------------------------------------------------------ dynamics
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_mass_matrix_and_bias_equal_pinocchio(plane):
    rng = np.random.default_rng(1 if plane == "horizontal" else 2)
    worst = 0.0
    for n in range(2, 11):
        arm = random_arm(rng, n, plane)
        chain = kernel.planar_chain(arm)
        q = rng.uniform(-math.pi, math.pi, (20, n))
        v = rng.normal(0.0, 3.0, (20, n))
        M, h = kernel.chain_dynamics(chain, q, v)
        for ours, ref in ((M, arm.mass_matrix(q)), (h, arm.bias(q, v))):
            err = np.abs(ours - ref).max() / max(1.0, np.abs(ref).max())
            worst = max(worst, err)
            assert err <= 1e-10, (n, plane, err)
    assert worst < 1e-13  # what is actually achieved


def test_chain_parameters_come_from_the_model():
    arm = Arm.from_urdf(twisted_arm_urdf())
    chain = kernel.planar_chain(arm)
    assert chain.sign.tolist() == [1.0, -1.0, 1.0]
    assert chain.axial[1] == pytest.approx(0.02)
    rng = np.random.default_rng(3)
    q, v = rng.uniform(-3, 3, (10, 3)), rng.normal(0, 2, (10, 3))
    M, h = kernel.chain_dynamics(chain, q, v)
    np.testing.assert_allclose(M, arm.mass_matrix(q), atol=1e-13)
    np.testing.assert_allclose(h, arm.bias(q, v), atol=1e-13)
    _, tip = kernel.chain_geometry(chain, kernel.geometry_params(arm, None), q)
    np.testing.assert_allclose(tip, arm.tip_position(q), atol=1e-13)


def test_engine_pieces_equal_pinocchio_and_coal(paper):
    eng = CompiledEngine(task_of(paper))
    rng = np.random.default_rng(14)
    q, v = rng.uniform(-3, 3, (16, 3)), rng.normal(0, 2, (16, 3))
    M, h = eng.dynamics(q, v)
    np.testing.assert_allclose(M, paper.arm.mass_matrix(q), rtol=0, atol=1e-13)
    np.testing.assert_allclose(h, paper.arm.bias(q, v), rtol=0, atol=1e-13)
    np.testing.assert_allclose(eng.tip_position(q), paper.arm.tip_position(q), rtol=0, atol=1e-13)
    np.testing.assert_allclose(eng.clearance(q), paper.scene.distances(q).min(axis=(1, 2)), rtol=0, atol=1e-9)


def test_bad_kernel_is_refused(paper, monkeypatch):
    """The construction check compares with Pinocchio and refuses beyond 1e-10."""
    real = kernel.chain_params

    def wrong(arm):
        c = real(arm)
        return kernel.ChainParams(
            c.sign,
            c.offset,
            c.mass * (1 + 1e-8),
            c.com,
            c.izz,
            c.gravity,
            c.damping,
            c.friction,
            c.tip_link,
            c.tip,
            c.axial,
        )

    monkeypatch.setattr(kernel_engine, "chain_params", wrong)
    with pytest.raises(FastPathUnavailable, match="differs from Pinocchio"):
        CompiledEngine(task_of(paper))


def test_a_path_off_the_plane_is_refused():
    arm = robots.load("paper-3r")
    with pytest.raises(SimulationError, match=r"shape \(2, 3\).*a plane point .* must be \(P >= 2, 2\)"):
        Task(arm, partly_stable_controllers(arm), np.zeros(6), np.zeros(6), np.ones(6), path_points=np.zeros((2, 3)))


# ------------------------------------------------------------------------------------ distances
def _compare(arm, obstacles, q):
    scene = Scene.build(arm, obstacles)
    ours, _ = kernel.chain_geometry(kernel.planar_chain(arm), kernel.geometry_params(arm, scene), q)
    ref = scene.distances(q).min(axis=(1, 2))
    return ours, ref


def test_circle_clearance_equals_coal_inside_and_outside():
    arm = robots.load("paper-3r")
    rng = np.random.default_rng(4)
    q = rng.uniform(-math.pi, math.pi, (300, 3))
    obstacles = [
        Obstacle("circle", tuple(rng.uniform(-0.7, 0.7, 2)), radius=float(rng.uniform(0.02, 0.3))) for _ in range(6)
    ]
    ours, ref = _compare(arm, obstacles, q)
    assert (ref < 0).any() and (ref > 0).any()
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
    # a circle centred on link 2 at q = 0: deep inside, d = -(r_circle + r_link)
    ours, ref = _compare(arm, [Obstacle("circle", (0.45, 0.0), radius=0.06)], np.zeros((1, 3)))
    assert ours[0] == pytest.approx(-0.07, abs=1e-12) and ref[0] == pytest.approx(-0.07, abs=1e-9)
    # the paper's check: the straight joint-space motion to [1, 1, 1] passes through the obstacle
    s = np.linspace(0, 1, 101)[:, None] * np.ones(3)
    ours, ref = _compare(arm, [Obstacle("circle", (0.5, 0.5), radius=0.06)], s)
    np.testing.assert_allclose(ours, ref, atol=1e-9)
    assert ours.min() < -0.05


@pytest.mark.parametrize("shape", ["sphere", "capsule", "box"])
def test_other_obstacles_equal_coal(shape):
    arm = Arm.from_urdf(twisted_arm_urdf())  # axial offsets: the 3-D distances matter
    rng = np.random.default_rng({"sphere": 5, "capsule": 6, "box": 7}[shape])
    q = rng.uniform(-math.pi, math.pi, (150, 3))
    obstacles = []
    for _ in range(5):
        c = tuple(rng.uniform(-0.6, 0.6, 2))
        if shape == "sphere":
            centre = (*c, float(rng.uniform(-0.05, 0.05)))
            obstacles.append(Obstacle("sphere", centre, radius=float(rng.uniform(0.02, 0.2))))
        elif shape == "capsule":
            obstacles.append(
                Obstacle(
                    "capsule",
                    c,
                    radius=float(rng.uniform(0.02, 0.1)),
                    length=float(rng.uniform(0.05, 0.4)),
                    angle=float(rng.uniform(-3, 3)),
                )
            )
        else:
            size = tuple(rng.uniform(0.05, 0.4, 2 if len(obstacles) % 2 else 3))
            obstacles.append(Obstacle("box", c, size=size, angle=float(rng.uniform(-3, 3))))
    tol = kernel.BOX_TOLERANCE if shape == "box" else 1e-9
    signs = set()
    for ob in obstacles:  # one at a time: every obstacle is both hit and missed
        ours, ref = _compare(arm, [ob], q)
        signs |= set(np.sign(ref).tolist())
        np.testing.assert_allclose(ours, ref, rtol=0, atol=tol)
    assert signs == {-1.0, 1.0}
    ours, ref = _compare(arm, obstacles, q)  # several obstacles: the minimum over them
    np.testing.assert_allclose(ours, ref, rtol=0, atol=tol)


def test_non_capsule_links_are_refused():
    arm = robots.load("paper-3r")
    text = arm.urdf.replace('<sphere radius="0.01"/>', '<box size="0.02 0.02 0.02"/>', 1)
    boxy = Arm.from_urdf(text)
    scene = Scene.build(boxy, [Obstacle("circle", (0.5, 0.5), radius=0.06)])
    ok, reason = kernel.compiled_available(boxy, scene)
    assert not ok and "capsule" in reason
    assert kernel.compiled_available(boxy, Scene.build(boxy, []))[0]  # no obstacles: fine
    task = Task(boxy, partly_stable_controllers(boxy), np.zeros(6), np.zeros(6), np.ones(6), scene=scene)
    with pytest.raises(FastPathUnavailable, match="capsule"):
        CompiledEngine(task)


# ------------------------------------------------------------------------------------ rollouts
# Whole rollouts (scores, flags, stop steps, trajectories) against the Pinocchio engines, over
# the built-in scenarios, the shipped arms, a random arm, the singular policy and torque limits:
# tests/test_engines.py, the conformance suite every engine runs.


# ------------------------------------------------------------------------------------ the contract
def test_score_returns_raw_scores_and_checks_genes(paper):
    eng = CompiledEngine(task_of(paper.replace(T=1.0)))
    assert eng.name == "compiled"
    raw = eng.score(np.zeros((2, paper.segments), dtype=int))
    assert isinstance(raw, RawScores) and len(raw) == 2
    assert raw.final_q.shape == raw.final_v.shape == (2, 3)
    assert raw.stop.dtype == raw.singular_events.dtype == np.int64 and raw.failed.dtype == bool
    assert len(eng.score(np.zeros(paper.segments, dtype=int))) == 1  # one sequence (K,)
    with pytest.raises(SimulationError, match="not a PSC index"):
        eng.score(np.full((2, paper.segments), 7))
    with pytest.raises(SimulationError):
        eng.score(np.zeros((2, 2, 2), dtype=int))
    with pytest.raises(SimulationError):
        eng.trajectory(np.zeros((2, paper.segments), dtype=int))
    assert eng.score(np.zeros((0, paper.segments), dtype=int)).E.shape == (0,)


def test_warmup_leaves_caches_and_stats_alone(paper):
    sc = paper.replace(T=1.0, segments=10)
    eng = CompiledEngine(task_of(sc))
    genes = np.random.default_rng(15).integers(0, sc.n_psc, (20, sc.segments))
    first = eng.score(genes)
    before = dict(eng.stats)
    assert eng.warmup() >= 0.0
    assert eng.stats == before
    again = eng.score(genes)  # every row still comes from the cache
    assert eng.stats["cached"] - before["cached"] == len({r.tobytes() for r in genes})
    for f in fields(RawScores):
        np.testing.assert_array_equal(getattr(first, f.name), getattr(again, f.name))


# ------------------------------------------------------------------------------------ reuse
def test_reuse_is_bit_identical(paper):
    sc = paper.replace(T=2.0, segments=10)
    task = task_of(sc)
    with_reuse = CompiledEngine(task, reuse=True, cache_records=64, cache_results=50)
    without = CompiledEngine(task, reuse=False)
    rng = np.random.default_rng(12)
    parents = rng.integers(0, sc.n_psc, (30, sc.segments))
    for _ in range(6):  # overlapping populations: duplicates, old sequences, shared prefixes
        children = parents.copy()
        cut = rng.integers(1, sc.segments, children.shape[0])
        for c, k in zip(children, cut):
            c[k:] = rng.integers(0, sc.n_psc, sc.segments - k)
        pop = np.concatenate([children, parents[:5], children[:3]])
        a, b = with_reuse.score(pop), without.score(pop)
        for f in fields(RawScores):
            np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)
        parents = children
    st = with_reuse.stats
    assert st["cached"] > 0 and st["resumed"] > 0 and st["steps_saved"] > 0
    assert st["unique"] < st["rows"]
    with_reuse.clear_cache()
    a = with_reuse.score(parents)
    assert with_reuse.stats["cached"] == st["cached"]  # nothing left to serve
    np.testing.assert_array_equal(a.E, without.score(parents).E)


# ------------------------------------------------------------------------------------ numba cache
def test_numba_cache_is_used_across_processes():
    code = (
        "import numpy as np\n"
        "from underactuated import partly_stable_controllers, robots\n"
        "from underactuated.robot.collision import Obstacle, Scene\n"
        "from underactuated.kernel import CompiledEngine, rollout\n"
        "from underactuated.sim.task import Task\n"
        "arm = robots.load('paper-3r')\n"
        "scene = Scene.build(arm, [Obstacle('circle', (0.5, 0.5), radius=0.06)])\n"
        "task = Task(arm, partly_stable_controllers(arm), np.zeros(6), np.r_[1.0, 1, 1, 0, 0, 0], np.ones(6),\n"
        "            0.1, 0.01, scene, np.array([[0.3, 0.0], [0.0, 0.3]]))\n"
        "CompiledEngine(task).warmup()\n"
        "ds = (rollout.score_batch, rollout.record_trajectory, rollout.probe)\n"
        "print(sum(len(d.stats.cache_hits) for d in ds), sum(len(d.stats.cache_misses) for d in ds))\n"
    )
    for _ in range(2):  # the first run may compile and write the cache; the second must load it
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=True)
    hits, misses = (int(x) for x in out.stdout.split())
    assert hits == 3 and misses == 0, out.stdout + out.stderr


# ------------------------------------------------------------------------------------ unrolled pieces
def test_the_unrolled_pieces_are_the_generators_and_equal_the_loops_bit_for_bit():
    """kernel/unrolled.py is what kernel/unroll.py writes, and its n = 3 copies of mass_matrix, bias
    and torque_and_forward (and kinematics) give the loops' results bit for bit (the rollout uses
    them for n = 3)."""
    from underactuated.kernel import dynamics, unroll, unrolled
    from underactuated.kernel.params import J_LIM, NS, S_H, S_QDD, S_TAU, joint_table

    assert unroll.main(["--check"]) == 0, "run python underactuated/kernel/unroll.py"
    rng = np.random.default_rng(21)
    for trial in range(20):
        arm = random_arm(rng, 3, "vertical" if trial % 2 else "horizontal")
        chain = kernel.planar_chain(arm)
        J = joint_table(chain)
        J[:, J_LIM] = rng.uniform(0.1, 2.0, 3)  # torque limits for the saturation branch
        passive = np.array(arm.passive, dtype=np.int64)
        for _ in range(20):
            q, v = rng.uniform(-3, 3, 3), rng.normal(0, 3, 3)
            S1, S2 = np.zeros((NS, 3)), np.zeros((NS, 3))
            dynamics.kinematics(q, J, S1)
            unrolled.kinematics_3(q, J, S2)
            assert np.array_equal(S1, S2)
            M1, M2 = np.empty((3, 3)), np.empty((3, 3))
            dynamics.mass_matrix(J, S1, M1)
            unrolled.mass_matrix_3(J, S2, M2)
            assert np.array_equal(M1, M2)
            dynamics.bias(J, chain.gravity[0], chain.gravity[1], v, S1)
            unrolled.bias_3(J, chain.gravity[0], chain.gravity[1], v, S2)
            assert np.array_equal(S1[S_H], S2[S_H])
            S1[S_QDD] = S2[S_QDD] = rng.normal(0, 5, 3)
            limit = bool(rng.integers(2))
            sat1 = dynamics.torque_and_forward(J, M1, np.empty((3, 3)), passive, limit, S1)
            sat2 = unrolled.torque_and_forward_3(J, M2, passive, limit, S2)
            assert sat1 == sat2
            assert np.array_equal(S1[S_TAU], S2[S_TAU]) and np.array_equal(S1[S_QDD], S2[S_QDD])


def test_the_generated_stage_equals_the_loops_bit_for_bit():
    """unrolled.stage_3p1 (a whole stage for n = 3, one passive joint, in locals) gives the loops'
    τ, physics q̈, PSC fallback and saturation bit for bit: every PSC, singular states, limits."""
    from underactuated.kernel import dynamics, unrolled
    from underactuated.kernel.params import J_LIM, NS, S_QDD, S_TAU, controller_table, joint_table

    rng = np.random.default_rng(22)
    seen = {"fallback": 0, "saturated": 0}
    for trial in range(24):
        arm = random_arm(rng, 3, "vertical" if trial % 2 else "horizontal")
        if len(arm.passive) != 1:
            continue
        family = partly_stable_controllers(arm, kp=rng.uniform(1, 20, 3), kv=rng.uniform(0.5, 8, 3))
        chain = kernel.planar_chain(arm)
        J = joint_table(chain, family, np.r_[rng.uniform(-2, 2, 3), np.zeros(3)], np.ones(6))
        J[:, J_LIM] = rng.uniform(0.05, 3.0, 3)
        ctrl, passive = controller_table(family), np.array(arm.passive, dtype=np.int64)
        KP = np.ascontiguousarray(np.broadcast_to(family.kp, (len(family), 3)))
        KV = np.ascontiguousarray(np.broadcast_to(family.kv, (len(family), 3)))
        gx, gy = float(chain.gravity[0]), float(chain.gravity[1])
        for _ in range(40):
            q, v = rng.uniform(-np.pi, np.pi, 3), rng.normal(0, 3, 3)
            gene, limit = int(rng.integers(len(family))), bool(rng.integers(2))
            tol = float(rng.choice([1e-2, 0.3, 1.0]))
            S1, S2, M = np.zeros((NS, 3)), np.zeros((NS, 3)), np.empty((3, 3))
            A, G = np.empty((1, 1)), np.empty((1, 1))
            dynamics.kinematics(q, J, S1)
            dynamics.kinematics(q, J, S2)
            dynamics.mass_matrix(J, S1, M)
            dynamics.bias(J, gx, gy, v, S1)
            c1, fell1 = gene, False
            if ctrl[c1, 0] == 0 and dynamics.is_singular(c1, M, passive, ctrl, tol, A, G):
                c1, fell1 = 0, True
            dynamics.psc_accelerations(c1, q, v, J, KP, KV, M, passive, ctrl, A, S1)
            x1 = S1[S_QDD].copy()  # the PSC's q̈, before the physics' q̈ replaces it
            sat1 = dynamics.torque_and_forward(J, M, np.empty((3, 3)), passive, limit, S1)
            c2, fell2, sat2, *x2 = unrolled.stage_3p1(
                bool(rng.integers(2)), gene, q, v, J, gx, gy, KP, KV, ctrl, passive, tol, limit, S2
            )
            assert (c1, fell1, sat1) == (c2, fell2, sat2) and np.array_equal(x1, x2)
            assert np.array_equal(S1[S_TAU], S2[S_TAU]) and np.array_equal(S1[S_QDD], S2[S_QDD])
            seen["fallback"] += fell1
            seen["saturated"] += sat1
    assert seen["fallback"] > 10 and seen["saturated"] > 10  # both branches were met
