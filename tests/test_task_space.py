"""The task decomposition of seed Sec. III (eq. (7)-(11)), checked numerically."""

import numpy as np
import pytest

from conftest import NULLSPACE_JOINT, SURFACES, random_configuration
from hfic_drake.model.task_space import I_V, X_ROWS, compute_task_space


def task_space_at(dynamics, surface, q, qdot):
    terms = dynamics.evaluate(q, qdot)
    return terms, compute_task_space(terms, surface, NULLSPACE_JOINT)


@pytest.mark.parametrize("name", SURFACES)
def test_stacked_jacobian_inverse(dynamics, rng, name):
    for _ in range(10):
        q, qdot = random_configuration(rng), rng.normal(size=7)
        _, ts = task_space_at(dynamics, SURFACES[name], q, qdot)
        assert ts.condition < 1e3
        np.testing.assert_allclose(ts.J_bar_inv @ ts.J_bar, np.eye(7), atol=1e-9)
        np.testing.assert_allclose(ts.J_bar @ ts.J_bar_inv, np.eye(7), atol=1e-9)
        # The seed's A (10): J_bar A selects the free coordinates (x, v).
        np.testing.assert_allclose(ts.J_bar @ ts.A, np.eye(7)[:, 1:], atol=1e-9)


@pytest.mark.parametrize("name", SURFACES)
def test_derivatives_match_finite_differences(dynamics, rng, name):
    """Jdot_Phi qdot (with the curvature term) and Adot against central differences along
    q(t) = q + t qdot."""
    h = 1e-6
    for _ in range(5):
        q, qdot = random_configuration(rng), rng.normal(size=7)
        _, ts = task_space_at(dynamics, SURFACES[name], q, qdot)
        _, plus = task_space_at(dynamics, SURFACES[name], q + h * qdot, qdot)
        _, minus = task_space_at(dynamics, SURFACES[name], q - h * qdot, qdot)
        fd_J_Phi = (plus.J_Phi - minus.J_Phi) / (2 * h)
        expected = (fd_J_Phi @ qdot).item()
        assert (ts.Jdot_Phi @ qdot).item() == pytest.approx(expected, rel=1e-5, abs=1e-9)
        fd_A = (plus.A - minus.A) / (2 * h)
        assert np.abs(ts.A_dot - fd_A).max() <= 1e-5 * np.abs(fd_A).max()


def test_curvature_term_is_present(dynamics, rng):
    """On the cylinder Jdot_Phi qdot contains -pdot^T Hess(phi) pdot, which the plane lacks."""
    q, qdot = random_configuration(rng), rng.normal(size=7)
    terms, ts_cyl = task_space_at(dynamics, SURFACES["cylinder"], q, qdot)
    surface = SURFACES["cylinder"]
    pdot = terms.J[3:] @ qdot
    n = surface.gradient(terms.p)
    without_curvature = -(n @ (terms.Jdot[3:] @ qdot))
    curvature = -pdot @ surface.hessian(terms.p) @ pdot
    assert abs(curvature) > 1e-3
    assert (ts_cyl.Jdot_Phi @ qdot).item() == pytest.approx(without_curvature + curvature,
                                                            rel=1e-9)


@pytest.mark.parametrize("name", SURFACES)
def test_constrained_inertia_is_block_diagonal(dynamics, rng, name):
    """Dynamic consistency of J_v (footnote 5): M_bar = A^T M A has no x-v coupling."""
    for _ in range(10):
        q = random_configuration(rng)
        _, ts = task_space_at(dynamics, SURFACES[name], q, rng.normal(size=7))
        scale = np.abs(ts.M_bar).max()
        assert np.abs(ts.M_bar[:5, 5]).max() <= 1e-9 * scale
        np.testing.assert_allclose(ts.M_bar, ts.M_bar.T, atol=1e-9 * scale)
        assert np.all(np.linalg.eigvalsh(ts.M_bar) > 0)
        # Rows of J_bar: the null-space row does not move the TCP task (J_y J_v^T in M^-1).
        assert np.abs(ts.J_y @ ts.M_inv @ ts.J_v.T).max() < 1e-10


def test_near_singular_configuration_stays_finite(dynamics):
    """Arm stretched straight up: J_bar is singular; the damped inverse stays finite and
    the condition number says so."""
    q = np.zeros(7)
    q[1] = 1e-4  # (exactly straight, the TCP is on the plane's normal through the base)
    _, ts = task_space_at(dynamics, SURFACES["plane"], q, np.zeros(7))
    assert ts.condition > 1e4
    assert np.all(np.isfinite(ts.J_bar_inv))
    assert np.abs(ts.J_bar_inv).max() < 1e4 * np.abs(ts.J_bar).max()
    assert X_ROWS.stop == I_V  # the row layout the controller relies on
