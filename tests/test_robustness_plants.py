"""Perturbed plants and the reference closed loop (``underactuated.robustness``).

Each change is checked against independent facts: the changed acrobot's M(q) and gravity torque
against double_pendulum's closed-form acrobot plant (``model/plant.py``, "UnderactuatedLecture"
formulas, inertias about the pivots) with the same numbers changed the benchmark's way; the rotor
matrix against that plant's motor-inertia terms; the friction terms against their laws. The
reference loop is checked step by step with a recording controller (what it measures, what it
applies). The compiled runs (``kernel.perturbed``) equal the reference (slow: they compile).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from answers import random_result

from underactuated import robots
from underactuated.exceptions import SimulationError
from underactuated.robustness import Disturbance, PlantChange, plant, run_reference, simulate
from underactuated.robustness.plants import ATAN_SLOPE, GEAR_RATIO

G = 9.81


def _acrobot_numbers(arm):
    """(m, r, I about the pivot, l1) of the acrobot as double_pendulum's plant takes them."""
    m = [float(arm.model.inertias[j].mass) for j in (1, 2)]
    r = [float(np.linalg.norm(arm.model.inertias[j].lever)) for j in (1, 2)]
    inert = [float(arm.model.inertias[j].toDynamicParameters()[9]) for j in (1, 2)]
    l1 = float(np.linalg.norm(arm.model.jointPlacements[2].translation))
    return m, r, inert, l1


def _closed_form(m, r, inert, l1, q, Ir=0.0, gr=GEAR_RATIO):
    """double_pendulum's acrobot M(q) and gravity vector (angles from hanging down)."""
    c2 = math.cos(q[1])
    M = np.array(
        [
            [
                inert[0] + inert[1] + m[1] * l1**2 + 2 * m[1] * l1 * r[1] * c2 + gr**2 * Ir + Ir,
                inert[1] + m[1] * l1 * r[1] * c2 - gr * Ir,
            ],
            [inert[1] + m[1] * l1 * r[1] * c2 - gr * Ir, inert[1] + gr**2 * Ir],
        ]
    )
    s1, s12 = math.sin(q[0]), math.sin(q[0] + q[1])
    g = np.array([-m[0] * G * r[0] * s1 - m[1] * G * (l1 * s1 + r[1] * s12), -m[1] * G * r[1] * s12])
    return M, g


@pytest.mark.parametrize(
    "change, edit",
    [
        (PlantChange(), lambda m, r, inert: None),
        (PlantChange(mass=[1.0, 1.2]), lambda m, r, i: (m.__setitem__(1, 1.2 * m[1]), r.__setitem__(1, r[1] / 1.2))),
        (PlantChange(lever=[0.8, 1.0]), lambda m, r, inert: r.__setitem__(0, 0.8 * r[0])),
        (PlantChange(lever=[1.0, 1.25]), lambda m, r, inert: r.__setitem__(1, 1.25 * r[1])),
        (PlantChange(inertia=[1.0, 0.75]), lambda m, r, inert: inert.__setitem__(1, 0.75 * inert[1])),
        (PlantChange(inertia=[1.1, 1.0]), lambda m, r, inert: inert.__setitem__(0, 1.1 * inert[0])),
    ],
)
def test_a_changed_acrobot_has_the_benchmarks_closed_form_dynamics(change, edit):
    arm = robots.load("acrobot-dfki")
    m, r, inert, l1 = _acrobot_numbers(arm)
    edit(m, r, inert)
    p = plant(arm, change)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q_dp = rng.uniform(-math.pi, math.pi, 2)
        q = q_dp - np.array([math.pi / 2, 0.0])  # the toolkit's q1 is from the horizontal
        M = pin.crba(p.arm.model, p.arm.data, q)
        M = np.triu(M) + np.triu(M, 1).T
        g = pin.computeGeneralizedGravity(p.arm.model, p.arm.data, q)
        M_ref, g_ref = _closed_form(m, r, inert, l1, q_dp)
        assert np.abs(M - M_ref).max() < 1e-12
        assert np.abs(g + g_ref).max() < 1e-10  # theirs is on the right-hand side


def test_the_rotor_matrix_is_the_benchmarks_motor_inertia():
    arm = robots.load("acrobot-dfki")
    Ir, g = 1e-4, GEAR_RATIO
    p = plant(arm, PlantChange(rotor=Ir))
    theirs = np.array([[g**2 * Ir + Ir, -g * Ir], [-g * Ir, g**2 * Ir]])  # their M's Ir terms
    assert np.abs(p.rotor - theirs).max() < 1e-18
    spatial = robots.load("spatial-4r")
    assert not spatial.planar
    ps = plant(spatial, PlantChange(rotor=2e-4))
    assert np.abs(ps.rotor - np.diag(np.full(spatial.n, g**2 * 2e-4))).max() < 1e-18


def test_damping_and_coulomb_changes_add_their_laws_to_the_bias():
    arm = robots.load("acrobot-dfki")
    p0 = plant(arm)
    p = plant(arm, PlantChange(damping=[0.05, -0.1], coulomb=[0.2, -0.15]))
    q, v, tau = np.array([0.2, -0.4]), np.array([0.7, -0.02]), np.array([0.0, 1.5])
    extra = np.array([0.05, -0.1]) * v + np.array([0.2, -0.15]) * np.arctan(ATAN_SLOPE * v)
    # the same acceleration as the nominal plant with the extra torque taken off
    assert np.abs(p.forward(q, v, tau) - p0.forward(q, v, tau - extra)).max() < 1e-12


def test_bad_changes_are_refused_with_the_value():
    arm = robots.load("acrobot-dfki")
    with pytest.raises(SimulationError, match="every factor must be > 0"):
        plant(arm, PlantChange(mass=[1.0, 0.0]))
    with pytest.raises(SimulationError, match="one per joint"):
        plant(arm, PlantChange(damping=[0.1]))
    with pytest.raises(SimulationError, match="rotor"):
        plant(arm, PlantChange(rotor=-1.0))


class _Recorder:
    """A controller that returns fixed torques and keeps every state it is given."""

    def __init__(self, n: int, u: np.ndarray):
        self.n, self.u, self.seen = n, np.asarray(u, dtype=float), []

    def reset(self) -> None:
        self.seen = []

    def batch(self, t, X):
        self.seen.append(np.array(X[0]))
        return self.u[None].copy()


def test_the_reference_measures_and_actuates_as_stated():
    arm = robots.load("acrobot-dfki")
    N, dt, n = 40, 0.002, 2
    rng = np.random.default_rng(5)
    vnoise = 0.3 * rng.standard_normal((N, n))
    tnoise = 0.5 * rng.standard_normal((N, n))
    pulses = rng.standard_normal((N, n))
    limit = np.array([0.0, 6.0])
    u = np.array([2.0, 5.0])
    x0 = np.array([-1.2, 0.3, 0.0, 0.0])
    ctrl = _Recorder(n, u)
    d = Disturbance(delay=3, velocity_noise=vnoise, response=0.4, torque_noise=tnoise, pulses=pulses)
    run = run_reference(ctrl, plant(arm), x0, N, dt, limit, d)
    x = np.concatenate([run.q, run.v], axis=1)
    a = np.zeros(n)
    for k in range(N):
        y = x[max(k - 3, 0)].copy()
        y[n:] += vnoise[k]
        assert np.array_equal(ctrl.seen[k], y)  # delayed by 3 steps, noise on the velocities only
        a = np.clip(a + 0.4 * (u - a) + tnoise[k], -limit, limit) + pulses[k]
        assert np.abs(run.tau[k] - a).max() < 1e-12  # response, noise, clip (passive 0), then the pulse
    assert run.tau[:, 0].tolist() == pulses[:, 0].tolist()  # the passive joint gets the pushes alone


def test_the_reference_plant_conserves_energy_without_torque():
    """The changed plant is still a mechanical system: with no torque, no friction and no
    damping its energy (Pinocchio's, with the rotor's kinetic energy) stays put under RK4."""
    arm = robots.load("acrobot-dfki")
    p = plant(arm, PlantChange(mass=[1.0, 1.2], lever=[0.9, 1.1], inertia=[1.2, 0.9], rotor=1e-4))
    assert not np.any(arm.damping) and not np.any(arm.friction)
    ctrl = _Recorder(2, np.zeros(2))
    run = run_reference(ctrl, p, np.array([0.4, 1.0, 0.0, 0.0]), 2000, 0.001, np.zeros(2))

    def energy(q, v):
        pin.computeAllTerms(p.arm.model, p.arm.data, q, v)
        return (
            pin.computeKineticEnergy(p.arm.model, p.arm.data, q, v)
            + pin.computePotentialEnergy(p.arm.model, p.arm.data, q)
            + 0.5 * v @ p.rotor @ v
        )

    E = [energy(run.q[k], run.v[k]) for k in range(0, 2001, 100)]
    assert np.ptp(E) < 1e-6 * max(1.0, abs(E[0]))
    assert np.abs(run.q[-1] - run.q[0]).max() > 0.1  # it did swing


def _disturbances(N: int, n: int, active, rng) -> list[Disturbance]:
    tn = 0.2 * rng.standard_normal((N, n))
    tn[:, [j for j in range(n) if j not in active]] = 0.0
    return [
        Disturbance(),
        Disturbance(delay=4, velocity_noise=0.05 * rng.standard_normal((N, n))),
        Disturbance(response=0.6, torque_noise=tn, pulses=0.3 * rng.standard_normal((N, n))),
    ]


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, over, hold",
    [
        ("paper-4.1-obstacle", {"T": 2.0, "segments": 10}, True),
        ("paper-4.2-tracking", {"T": 2.0, "segments": 10}, True),
        ("spatial-4r-obstacle", {"T": 0.5, "segments": 5}, False),
    ],
)
def test_the_kernel_runs_equal_the_reference(name, over, hold):
    """Switching controllers on changed plants under every disturbance at once: the compiled
    runs' final states, clearances (coal) and deviations equal the reference's."""
    r = random_result(name, **over)
    sc, task = r.scenario, r.scenario.runtime.task
    arm = task.arm
    ctrl = r.controller(hold=hold)
    rng = np.random.default_rng(11)
    n, N = arm.n, sc.n_steps
    changes = [
        PlantChange(),
        PlantChange(mass=np.full(n, 1.1), damping=np.full(n, 0.02)),
        PlantChange(rotor=5e-5, coulomb=np.full(n, 0.05), inertia=np.full(n, 0.9)),
    ]
    plants = [plant(arm, c) for c in changes]
    dists = _disturbances(N, n, arm.active, rng)
    limit = np.where(np.isin(np.arange(n), arm.passive), 0.0, 50.0)
    out = {
        e: simulate(ctrl, plants, dists, task.x0, N, sc.dt, limit, scene=sc.scene, task=task, engine=e)
        for e in ("kernel", "pinocchio")
    }
    k, p = out["kernel"], out["pinocchio"]
    assert np.array_equal(k.diverged, p.diverged)
    assert p.diverged.sum() <= 1  # (a delayed PSC may throw the spatial arm out of range)
    ok = ~p.diverged
    assert np.abs(k.final[ok] - p.final[ok]).max() < 1e-9
    assert np.abs(k.deviation[ok] - p.deviation[ok]).max() < 1e-9
    finite = np.isfinite(p.clearance) & ok
    assert np.array_equal(finite, np.isfinite(k.clearance) & ok)
    assert np.array_equal(finite, ok & bool(task.has_obstacles))
    if finite.any():
        assert np.abs(k.clearance[finite] - p.clearance[finite]).max() < 1e-9
    if task.path_points is not None:
        assert np.all(p.deviation > 0)
    assert np.abs(p.final[1:][ok[1:]] - p.final[0]).max() > 1e-3  # the changes and disturbances did something


@pytest.mark.slow
def test_the_kernel_runs_a_polished_style_feedback_controller_as_the_reference():
    from underactuated.control import FeedbackController, lqr_hold
    from underactuated.kernel.perturbed_runs import perturbed_trajectory

    arm = robots.load("acrobot-dfki")
    N, n, dt = 300, 2, 0.002
    rng = np.random.default_rng(2)
    xs = np.cumsum(0.01 * rng.standard_normal((N + 1, 2 * n)), axis=0) + [-1.5, 0.0, 0.0, 0.0]
    K = 0.5 * rng.standard_normal((N, 1, 2 * n))
    u = rng.uniform(-1, 1, (N, 1))
    hold = lqr_hold(arm, [math.pi / 2, 0.0], dt, limit=np.array([0.0, 6.0]), region=5.0)
    ctrl = FeedbackController(u, K, xs, (1,), dt, limit=np.array([0.0, 6.0]), hold=hold)
    limit = np.array([0.0, 6.0])
    for change, dist in zip(
        [PlantChange(), PlantChange(lever=[1.1, 0.9], coulomb=[0.1, -0.1])],
        _disturbances(N, n, (1,), rng)[1:],
        strict=True,
    ):
        p = plant(arm, change)
        vn = None if dist.velocity_noise is None else np.vstack([dist.velocity_noise, np.zeros((100, n))])
        longer = Disturbance(delay=dist.delay, velocity_noise=vn)  # on into the hold
        ref = run_reference(ctrl, p, xs[0], N + 100, dt, limit, longer)
        q, v, tau = perturbed_trajectory(ctrl, p, longer, xs[0], N + 100, dt, limit)
        assert np.abs(q - ref.q).max() < 1e-9 and np.abs(v - ref.v).max() < 1e-9
        assert np.abs(tau - ref.tau).max() < 1e-9


@pytest.mark.slow
def test_the_kernel_runs_an_observed_controller_as_the_reference():
    """A switching controller behind ``control.Observer`` (velocity noise, delay): the compiled
    run equals the reference, which calls the Python observer."""
    from underactuated.control import Observed, Observer
    from underactuated.kernel.perturbed_runs import perturbed_trajectory

    r = random_result("paper-4.1-obstacle", T=2.0, segments=10)
    sc, task = r.scenario, r.scenario.runtime.task
    n, N = task.arm.n, sc.n_steps
    rng = np.random.default_rng(8)
    for gains in ((1.0, 1.0, 0.0), (0.8, 0.5, 0.2)):
        ctrl = Observed(r.controller(hold=True), Observer(sc.dt, *gains))
        d = Disturbance(delay=2, velocity_noise=0.05 * rng.standard_normal((N, n)))
        p = plant(task.arm, PlantChange(lever=np.full(n, 1.05)))
        limit = np.where(np.isin(np.arange(n), task.arm.passive), 0.0, 50.0)
        ref = run_reference(ctrl, p, task.x0, N, sc.dt, limit, d)
        q, v, tau = perturbed_trajectory(ctrl, p, d, task.x0, N, sc.dt, limit)
        assert np.abs(q - ref.q).max() < 1e-9 and np.abs(v - ref.v).max() < 1e-9
        assert np.abs(tau - ref.tau).max() < 1e-9
