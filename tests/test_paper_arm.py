"""The generated paper arm against the corrected closed form of docs/errata.md (the test oracle).

The closed form is written out here from docs/errata.md, independently of the toolkit; Pinocchio's M(q)
(CRBA) and h(q, v) (RNEA with zero acceleration) of the generated URDF must equal it to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from errata import bias as bias_closed_form
from errata import coefficients
from errata import mass_matrix as mass_matrix_closed_form

from underactuated import Arm, ArmSpec, robots


def crba(arm: Arm, q: np.ndarray) -> np.ndarray:
    M = pin.crba(arm.model, arm.data, q)
    return np.triu(M) + np.triu(M, 1).T


def test_oracle_reproduces_errata_numbers():
    # docs/errata.md: with Tab. 1 and I = m l²/12, a = (0.063, 0.036, 0.009), b = (0.0135, 0.027, 0.0135, 0.0135)
    a, b = coefficients((0.3,) * 3, (0.3,) * 3, (0.15,) * 3, (0.00225,) * 3)
    np.testing.assert_allclose(a, (0.063, 0.036, 0.009), rtol=1e-13)
    np.testing.assert_allclose(b, (0.0135, 0.027, 0.0135, 0.0135), rtol=1e-13)


@pytest.fixture(scope="module")
def paper_arm() -> Arm:
    return Arm.from_spec(ArmSpec.uniform(3, passive=["joint3"], length=0.3, mass=0.3, com=0.15))


def test_paper_arm_mass_matrix_matches_closed_form(paper_arm):
    a, b = coefficients((0.3,) * 3, (0.3,) * 3, (0.15,) * 3, (0.3 * 0.3**2 / 12,) * 3)
    rng = np.random.default_rng(20240601)
    qs = rng.uniform(-2 * np.pi, 2 * np.pi, (200, 3))
    for q in qs:
        np.testing.assert_allclose(crba(paper_arm, q), mass_matrix_closed_form(q, a, b), rtol=0, atol=1e-12)
    # the same through the toolkit's batched accessor
    np.testing.assert_allclose(
        paper_arm.mass_matrix(qs),
        np.array([mass_matrix_closed_form(q, a, b) for q in qs]),
        rtol=0,
        atol=1e-12,
    )


def test_the_printed_typo_would_be_caught(paper_arm):
    """The oracle is sharp: the paper's printed m22 (b3 cos q3) differs from Pinocchio by b3 cos q3."""
    a, b = coefficients((0.3,) * 3, (0.3,) * 3, (0.15,) * 3, (0.00225,) * 3)
    q = np.array([0.3, -0.7, 0.4])
    printed_m22 = a[1] + a[2] + b[2] * np.cos(q[2])
    assert abs(crba(paper_arm, q)[1, 1] - printed_m22) == pytest.approx(b[2] * np.cos(q[2]), rel=1e-12)


def test_shipped_paper_arm_matches_closed_form():
    arm = robots.load("paper-3r")
    a, b = coefficients((0.3,) * 3, (0.3,) * 3, (0.15,) * 3, (0.00225,) * 3)
    for q in np.random.default_rng(5).uniform(-np.pi, np.pi, (50, 3)):
        np.testing.assert_allclose(crba(arm, q), mass_matrix_closed_form(q, a, b), rtol=0, atol=1e-12)


def test_arbitrary_parameters_mass_matrix_and_bias():
    """Not only the symmetric paper values: unequal links, off-centre COMs, explicit inertias."""
    m, lk, r, inertia = (1.3, 0.7, 0.45), (0.55, 0.4, 0.35), (0.2, 0.3, 0.05), (0.04, 0.012, 0.003)
    spec = ArmSpec(lengths=lk, masses=m, coms=r, inertias=list(inertia), passive=[2])
    arm = Arm.from_spec(spec)
    a, b = coefficients(m, lk, r, inertia)
    rng = np.random.default_rng(11)
    for _ in range(100):
        q = rng.uniform(-np.pi, np.pi, 3)
        v = rng.uniform(-3, 3, 3)
        np.testing.assert_allclose(crba(arm, q), mass_matrix_closed_form(q, a, b), rtol=0, atol=1e-12)
        h = pin.rnea(arm.model, arm.data, q, v, np.zeros(3))  # horizontal plane: no gravity term
        np.testing.assert_allclose(h, bias_closed_form(q, v, b), rtol=0, atol=1e-12)
