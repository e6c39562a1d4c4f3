"""The control laws against the seed's equations, on the rigid-constraint model (1), (13);
the claims of the hybrid law on every arm entry."""

import numpy as np
import pytest

from conftest import (ARMS, NULLSPACE_JOINT, SURFACES, arm_dynamics,
                      random_configuration)
from hfic_drake.control import laws as law
from hfic_drake.control.laws import ImpedanceSettings
from hfic_drake.model.motion import DesiredMotion
from hfic_drake.model.motion import exp_so3
from hfic_drake.model.task_space import compute_task_space, coriolis_x


def constrained_dynamics(terms, ts, tau, F_ext):
    """qdd and the constraint force of (1) with the rigid constraint (13), solved as one KKT
    system, independently of eq. (14): M qdd + C qdot + g = tau - J_bar^T F^ext,
    J_Phi qdd + Jdot_Phi qdot = 0; F_ext[0] is replaced by the constraint force."""
    J_Phi = ts.J_Phi
    free = ts.J_bar[1:].T @ F_ext[1:]
    K = np.block([[terms.M, J_Phi.T], [J_Phi, np.zeros((1, 1))]])
    rhs = np.concatenate([tau - terms.C_qdot - terms.g - free,
                          -ts.Jdot_Phi @ terms.qdot])
    solution = np.linalg.solve(K, rhs)
    return solution[:7], solution[7]


def constrained_state(dynamics, surface, rng, nullspace_velocity=True, arm=ARMS["lwr4plus"]):
    """A random state of `arm` (its model `dynamics`) near its q0 that satisfies the
    constraint velocity Phi_dot = 0 (8)."""
    q = random_configuration(rng, arm=arm)
    joint = arm.nullspace_joint - 1
    terms = dynamics.evaluate(q, np.zeros(7))
    ts = compute_task_space(terms, surface, joint)
    xi = rng.normal(size=6) * 0.5
    if not nullspace_velocity:
        xi[5] = 0.0
    qdot = ts.A @ xi  # (10)
    terms = dynamics.evaluate(q, qdot)
    return terms, compute_task_space(terms, surface, joint)


def random_desired(terms, rng):
    R = exp_so3(rng.normal(size=3) * 0.05) @ terms.R
    return DesiredMotion(p=terms.p + rng.normal(size=3) * 0.01, R=R, v=rng.normal(size=3) * 0.3,
                         w=rng.normal(size=3) * 0.5, a=rng.normal(size=3), alpha=rng.normal(size=3))


def settings(q, joint=NULLSPACE_JOINT):
    return ImpedanceSettings(K_x=law.stiffness_matrix(1500.0, 300.0), damping_ratio=0.7,
                             nullspace_joint=joint, q_v_des=q[joint] + 0.1,
                             nullspace_stiffness=20.0, nullspace_damping=5.0)


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("name", SURFACES)
def test_hybrid_law_decouples_the_constraint_force(arm, rng, name):
    """Seed's central claim: with tau of (15) and F_Phi^ctrl of (19), the constraint force
    equals F^des for any F_x^ctrl, F_v^ctrl and external forces, at any velocity."""
    for _ in range(10):
        terms, ts = constrained_state(arm_dynamics(arm), SURFACES[name], rng, arm=ARMS[arm])
        F_des = rng.uniform(2.0, 20.0)
        F_x, F_v = rng.normal(size=5) * 20.0, rng.normal() * 5.0
        F_ext = np.concatenate([[0.0], rng.normal(size=6) * 5.0])
        F_Phi = law.hybrid_constraint_force(terms, ts, F_des, F_x, F_v, F_ext)
        tau = law.task_torque(terms.g, ts.J_bar, np.concatenate([[F_Phi], F_x, [F_v]]))
        _, constraint_force = constrained_dynamics(terms, ts, tau, F_ext)
        assert constraint_force == pytest.approx(F_des, abs=1e-8)
        assert law.predicted_constraint_force(terms, ts, tau, F_ext) == pytest.approx(
            F_des, abs=1e-8)


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("switch", ["velocity_coupling", "external_force_coupling"])
def test_ablations_break_the_decoupling(arm, rng, switch):
    terms, ts = constrained_state(arm_dynamics(arm), SURFACES["cylinder"], rng, arm=ARMS[arm])
    F_ext = np.concatenate([[0.0], rng.normal(size=6) * 5.0])
    F_x = rng.normal(size=5) * 20.0
    F_Phi = law.hybrid_constraint_force(terms, ts, 10.0, F_x, 0.0, F_ext, **{switch: False})
    tau = law.task_torque(terms.g, ts.J_bar, np.concatenate([[F_Phi], F_x, [0.0]]))
    _, constraint_force = constrained_dynamics(terms, ts, tau, F_ext)
    assert abs(constraint_force - 10.0) > 1e-3


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("name", SURFACES)
def test_motion_block_is_the_impedance(arm, rng, name):
    """With v = 0 and no external force, (11) with (15)-(16) gives
    M_x xdd_err + (C_x + D_x) xd_err + K_x x_err = 0."""
    dynamics = arm_dynamics(arm)
    for _ in range(10):
        terms, ts = constrained_state(dynamics, SURFACES[name], rng, nullspace_velocity=False,
                                      arm=ARMS[arm])
        assert abs((ts.J_v @ terms.qdot).item()) < 1e-12
        desired = random_desired(terms, rng)
        s = settings(terms.q, ARMS[arm].nullspace_joint - 1)
        F_ext = np.zeros(7)
        tau, _ = law.hybrid_torque(terms, ts, desired, 10.0, F_ext, 0.0, s)
        qdd, _ = constrained_dynamics(terms, ts, tau, F_ext)
        xdd = ts.J_x @ qdd + ts.J_bar_dot[1:6] @ terms.qdot
        e = law.task_errors(terms, ts, desired)
        D_x = law.modal_damping(ts.M_x, s.K_x, s.damping_ratio)
        residual = (ts.M_x @ (xdd - e.yddot_des[1:])
                    + coriolis_x(ts, terms.M, terms.C, e.ydot_err[1:])
                    + D_x @ e.ydot_err[1:] + s.K_x @ e.y_err[1:])
        assert np.abs(residual).max() < 1e-8


def test_modal_damping():
    rng = np.random.default_rng(3)
    B = rng.normal(size=(5, 5))
    Lambda = B @ B.T + 5 * np.eye(5)
    K = law.stiffness_matrix(1500.0, 300.0)
    D = law.modal_damping(Lambda, K, 0.7)
    np.testing.assert_allclose(D, D.T, atol=1e-9)
    assert np.all(np.linalg.eigvalsh(D) > 0)
    # Each mode of Lambda s^2 + D s + K has damping ratio 0.7.
    A = np.block([[np.zeros((5, 5)), np.eye(5)],
                  [-np.linalg.solve(Lambda, K), -np.linalg.solve(Lambda, D)]])
    poles = np.linalg.eigvals(A)
    np.testing.assert_allclose(-poles.real / np.abs(poles), 0.7, rtol=1e-6)
    # One degree of freedom: D = 2 zeta sqrt(k m).
    assert law.modal_damping(np.array([[3.0]]), np.array([[1200.0]]), 0.7)[0, 0] == \
        pytest.approx(2 * 0.7 * np.sqrt(1200.0 * 3.0))
    # A zero stiffness gets zero damping (the conventional controller's normal direction).
    D0 = law.modal_damping(np.eye(2), np.diag([0.0, 100.0]), 0.7)
    assert D0[0, 0] == pytest.approx(0.0, abs=1e-12)


def test_orientation_error_inverts_the_exponential():
    rng = np.random.default_rng(5)
    for _ in range(20):
        R_des = exp_so3(rng.normal(size=3))
        e = rng.normal(size=3)
        e *= rng.uniform(0.0, 3.0) / np.linalg.norm(e)
        np.testing.assert_allclose(law.orientation_error(exp_so3(e) @ R_des, R_des), e,
                                   atol=1e-9)


def test_force_pi_and_conventional_force():
    assert law.force_pi(12.0, 10.0, 0.5, 0.0, 0.0) == 0.0
    assert law.force_pi(12.0, 10.0, 0.5, 0.3, 4.0) == pytest.approx(-0.3 * 2.0 - 4.0 * 0.5)
    assert law.conventional_force(10.0, 2.0, 1.0, 0.5, kp=0.3, kd=0.01, ki=4.0) == \
        pytest.approx(10.0 - 0.6 - 0.01 - 2.0)
    # The integral: reset out of contact, conditional on alpha, clamped.
    assert law.advance_integral(0.3, -5.0, 1e-3, 1.0, 0.2, 1.0, 10.0, 2.0) == 0.0
    assert law.advance_integral(0.0, -5.0, 1e-3, 0.5, 5.0, 1.0, 10.0, 2.0) == \
        pytest.approx(-2.5e-3)
    assert law.advance_integral(0.199, 5.0, 1e-3, 1.0, 5.0, 1.0, 10.0, 2.0) == \
        pytest.approx(0.2)
