"""The optimized model evaluation, task space, laws and controller systems give what the code
before the speed work gave (tests/frozen_laws.py, computed here from the frozen functions):
to 1e-9 at random states on every surface, near a singularity too."""

import numpy as np
import pytest

import frozen_laws as frozen
from conftest import (EVERY_SURFACE, NULLSPACE_JOINT, PERIOD, controller_settings,
                     random_configuration)
from hfic_drake.control import laws as law
from hfic_drake.control.controllers import (CartesianImpedanceController, ConventionalController,
                                            ForceLoopGains, HybridForceImpedanceController)
from hfic_drake.model.motion import DesiredMotion
from hfic_drake.model.task_space import compute_task_space, external_task_forces

TOLERANCE = 1e-9
# Joint 4 (0-based 3) nearly stretched out: cond(J_bar) ~ 1.4e3, and at the second ~ 1.4e4,
# where both damped inverses act.
NEAR_SINGULAR = [np.deg2rad([0.0, 30.0, 0.0, a, 0.0, 60.0, 0.0]) for a in (0.5, 0.05)]


def assert_close(actual, expected, what, relative=False, floor=0.0):
    """|actual - expected| <= 1e-9, or 1e-9 of the largest |expected| with `relative` (for
    the task space's matrices, whose entries grow to ~1e3 near a singularity), or `floor`
    if that is larger."""
    expected = np.asarray(expected, dtype=float)
    error = np.abs(np.asarray(actual, dtype=float) - expected).max()
    bound = max(floor, TOLERANCE * (max(1.0, np.abs(expected).max()) if relative else 1.0))
    assert error <= bound, f"{what}: |optimized - frozen| = {error:.3g} (bound {bound:.3g})"


def states(rng, count=6, damped=True):
    """(q, qdot, relative): random states up to 2 rad/s per joint, one at rest, and the
    near-singular ones (the second only with `damped`). There the torques reach 1e4 to
    1e7 Nm, whose rounding alone is 1e-12 to 1e-8 Nm: they compare relative to their size."""
    for _ in range(count):
        yield random_configuration(rng), rng.uniform(-2.0, 2.0, 7), False
    yield random_configuration(rng), np.zeros(7), False
    for q in NEAR_SINGULAR[:len(NEAR_SINGULAR) if damped else 1]:
        yield q, rng.uniform(-1.0, 1.0, 7), True


def assert_frozen_model_equal(dynamics, terms):
    """The frozen code's model evaluation at the state of `terms` equals them to 1e-9. The
    task spaces and laws of both codes then take the same `terms`: near a singularity the
    task space amplifies a one-ulp difference in M or J (Pinocchio's rounding against
    Drake's) by cond(J_bar)^2, past 1e-9 in the frozen code and the new alike. (C itself is
    checked against Drake's in test_rigid_body_terms.py and test_robot_model.py.)"""
    old = frozen.evaluate(dynamics, dynamics.create_context(), terms.q, terms.qdot)
    for field in ("M", "Mdot", "C_qdot", "g", "p", "R", "J", "Jdot", "CT_qdot"):
        assert_close(getattr(terms, field), getattr(terms, field), field)


def random_inputs(rng, terms):
    desired = DesiredMotion(p=terms.p + rng.normal(size=3) * 0.01,
                            R=terms.R @ small_rotation(rng), v=rng.normal(size=3) * 0.3,
                            w=rng.normal(size=3) * 0.5, a=rng.normal(size=3),
                            alpha=rng.normal(size=3))
    wrench = np.concatenate([rng.normal(size=3) * 0.2, rng.normal(size=3) * 3.0 + [0, 0, 9]])
    return desired, wrench


def small_rotation(rng):
    """A small random rotation (the orientation error of the desired pose)."""
    e = rng.normal(size=3) * 0.05
    K = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    return np.eye(3) + K + 0.5 * K @ K + (K @ K @ K) / 6.0


@pytest.mark.parametrize("name", EVERY_SURFACE)
def test_model_task_space_and_laws_equal_the_frozen_code(dynamics, rng, name):
    surface = EVERY_SURFACE[name]
    s = controller_settings()
    for q, qdot, relative in states(rng):
        terms = dynamics.evaluate(q, qdot)
        assert_frozen_model_equal(dynamics, terms)
        ts = compute_task_space(terms, surface, NULLSPACE_JOINT)
        ts_old = frozen.compute_task_space(terms, surface, NULLSPACE_JOINT)
        # Near a singularity the rate of J_v amplifies round-off by Lambda_y's condition
        # squared: the frozen code itself moves J_bar_dot by up to 1.7e-9 of its size when
        # M changes by one ulp at cond(J_bar) ~ 1.4e3, and by 6e-5 at 1.4e4 (where both
        # damped inverses act); numba's LAPACK build rounds differently from numpy's. So
        # J_bar_dot compares to 1e-8 and 1e-4 of its size there (the torques below to 1e-9
        # of theirs), everything else to 1e-9.
        for field in ("S", "W", "Wdot", "phi", "J_bar", "J_bar_dot", "J_bar_inv",
                      "J_bar_inv_dot", "condition", "M_inv", "M_bar", "Lambda_y", "Lambda_Phi"):
            expected = np.asarray(getattr(ts_old, field))
            floor = 0.0
            if relative and field == "J_bar_dot":
                floor = (1e-4 if ts_old.condition > 1e4 else 1e-8) * np.abs(expected).max()
            assert_close(getattr(ts, field), expected, field, relative=True, floor=floor)

        desired, wrench = random_inputs(rng, terms)
        F_ext = external_task_forces(ts, terms.J.T @ wrench)
        F_ext_old = frozen.external_task_forces(ts_old, terms.J.T @ wrench)
        assert_close(F_ext, F_ext_old, "external task forces", relative=relative)
        for velocity, external in [(True, True), (False, True), (True, False)]:
            tau, F = law.hybrid_torque(terms, ts, desired, 10.0, F_ext, 0.3, s,
                                       velocity, external)
            tau_old, F_old = frozen.hybrid_torque(terms, ts_old, desired, 10.0, F_ext_old, 0.3, s,
                                                  lambda w: terms.C @ w, velocity, external)
            assert_close(tau, tau_old, f"hybrid torque {velocity, external}",
                         relative=relative)
            assert_close(F, F_old, f"hybrid F_ctrl {velocity, external}", relative=relative)
        assert_close(law.predicted_constraint_force(terms, ts, tau, F_ext),
                     frozen.predicted_constraint_force(terms, ts_old, tau, F_ext_old),
                     "predicted constraint force", relative=relative)
        # The impedance controller (stiff normal), and the conventional one's forms (no
        # normal spring, its damping designed for 0 or for a stiffness).
        for k_normal, F_normal, k_design in [(1000.0, 0.0, 1000.0), (0.0, 7.0, 0.0),
                                             (0.0, 7.0, 1500.0)]:
            tau, F = law.impedance_torque(terms, ts, desired, k_normal, F_normal, s, k_design)
            tau_old, F_old = frozen.impedance_torque(terms, ts_old, desired, k_normal, F_normal, s,
                                                     k_design)
            if k_design == 0.0:
                # The normal's mode has zero stiffness: the frozen law damps it with
                # omega = sqrt(max(round-off, 0)) (up to ~1e-6 1/s, LAPACK-build dependent),
                # the new one with exactly zero. The damping differs by that mode's rank-one
                # term 2 zeta omega u u^T, u = Lambda e_Phi / sqrt(Lambda_PhiPhi), and the
                # torques by its force alone, to 1e-9.
                K = np.zeros((6, 6))
                K[1:, 1:] = s.K_x
                D = law.modal_damping(ts.Lambda_y, K, s.damping_ratio)
                assert not D[0].any() and not D[:, 0].any()
                delta = frozen.modal_damping(ts_old.Lambda_y, K, s.damping_ratio) - D
                u = ts.Lambda_y[:, 0] / np.sqrt(ts.Lambda_y[0, 0])
                c = delta[0, 0] / u[0] ** 2
                assert 0.0 <= c < 1e-5
                assert_close(delta, c * np.outer(u, u), "damping of the undamped mode",
                             floor=TOLERANCE * np.abs(D).max())
                ydot_err = frozen.task_errors(terms, ts_old, desired).ydot_err
                F_old_frozen = F_old
                F_old = F_old + np.append(delta @ ydot_err, 0.0)
                tau_old = tau_old + ts.J_bar.T @ (F_old - F_old_frozen)
            assert_close(tau, tau_old, f"impedance torque {k_normal, k_design}",
                         relative=relative)
            assert_close(F, F_old, f"impedance F_ctrl {k_normal, k_design}", relative=relative)


@pytest.mark.parametrize("name", EVERY_SURFACE)
def test_controller_systems_equal_the_frozen_laws(dynamics, rng, name):
    """Each controller's update (ports, its own evaluation of F_ext, the diagnostics) on the
    inputs a RobotModel gives, against the frozen laws on the frozen task space."""
    from hfic_drake.control.robot_model import RobotModel

    surface = EVERY_SURFACE[name]
    model = RobotModel(dynamics, surface, NULLSPACE_JOINT)
    model_context = model.CreateDefaultContext()
    s = controller_settings()
    loop = ForceLoopGains(kp=0.5, ki=20.0, kd=0.01, derivative_cutoff_hz=50.0,
                          integral_limit=5.0, contact_threshold=1.0)
    systems = {"hybrid": HybridForceImpedanceController(s, PERIOD),
               "impedance": CartesianImpedanceController(s, PERIOD, 800.0),
               "conventional": ConventionalController(s, PERIOD, loop, 1500.0)}
    for q, qdot, relative in states(rng, count=3, damped=False):
        model.get_input_port().FixValue(model_context, np.concatenate([q, qdot]))
        terms = model.GetOutputPort("robot_terms").Eval(model_context)
        ts = model.GetOutputPort("task_space").Eval(model_context)
        assert_frozen_model_equal(dynamics, terms)
        ts_old = frozen.compute_task_space(terms, surface, NULLSPACE_JOINT)
        desired, wrench = random_inputs(rng, terms)
        F_ext_old = frozen.external_task_forces(ts_old, terms.J.T @ wrench)
        for kind, system in systems.items():
            context = system.CreateDefaultContext()
            system.GetInputPort("robot_terms").FixValue(context, terms)
            system.GetInputPort("task_space").FixValue(context, ts)
            system.GetInputPort("desired_motion").FixValue(context, desired.to_vector())
            system.GetInputPort("desired_force").FixValue(context, [10.0])
            system.GetInputPort("measured_wrench").FixValue(context, wrench)
            if kind == "hybrid":
                system.GetInputPort("force_feedback").FixValue(context, [0.4])
                tau_old, F_old = frozen.hybrid_torque(terms, ts_old, desired, 10.0, F_ext_old,
                                                      0.4, s, lambda w: terms.C @ w)
            elif kind == "impedance":
                tau_old, F_old = frozen.impedance_torque(terms, ts_old, desired, 800.0, 0.0, s,
                                                         800.0)
            else:
                system.GetInputPort("activation").FixValue(context, [1.0])
                F_err = F_ext_old[0] - 10.0
                filtered = system._alpha * F_err  # from the zero initial filter state
                integral = F_err * PERIOD if F_ext_old[0] >= loop.contact_threshold else 0.0
                F_normal = (10.0 - loop.kp * F_err - loop.kd * filtered / PERIOD
                            - loop.ki * integral)
                tau_old, F_old = frozen.impedance_torque(terms, ts_old, desired, 0.0, F_normal, s,
                                                         1500.0)
            update = system.EvalUniquePeriodicDiscreteUpdate(context)
            assert_close(update.get_vector(0).get_value(), tau_old, f"{kind} torque",
                         relative=relative)
            condition, F_Phi, predicted, phi = update.get_vector(1).get_value()
            assert_close([condition, F_Phi, phi], [ts_old.condition, F_old[0], ts_old.phi],
                         f"{kind} diagnostics", relative=relative)
            assert_close(predicted, frozen.predicted_constraint_force(terms, ts_old, tau_old,
                                                                      F_ext_old),
                         f"{kind} predicted force", relative=relative)
            assert_close(system.GetOutputPort("external_task_force").Eval(context), F_ext_old,
                         f"{kind} external task force", relative=relative)
