"""The shared model evaluation (RobotModel, ArmDynamics.evaluate: Pinocchio's terms) against
Drake's exact terms: the Christoffel matrix C from 14 bias terms, Jdot by autodiff, each
system evaluating its own model."""

import copy

import numpy as np
import pytest

from conftest import (ARM, EVERY_SURFACE, ExactModel, NULLSPACE_JOINT, controller_settings,
                     random_configuration)
from hfic_drake.control import laws as law
from hfic_drake.control.controllers import HybridForceImpedanceController
from hfic_drake.control.robot_model import RobotModel
from hfic_drake.model.arm import ArmDynamics, make_arm_model
from hfic_drake.model.motion import DesiredMotion
from hfic_drake.model.rigid_body_terms import reflected_inertia
from hfic_drake.model.task_space import compute_task_space, coriolis_x, external_task_forces
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.simulation import run_station
from hfic_drake.systems.observer import MomentumObserverSystem

TOLERANCE = 1e-9


def assert_close(actual, expected, what):
    error = np.abs(np.asarray(actual) - np.asarray(expected)).max()
    assert error <= TOLERANCE, f"{what}: |shared - exact| = {error:.3g}"


@pytest.mark.parametrize("name", EVERY_SURFACE)
def test_shared_terms_equal_the_exact_evaluation(dynamics, rng, name):
    """Every term the laws read, the task space built on it, and the torques of the
    controllers, at random states up to 2 rad/s per joint."""
    surface = EVERY_SURFACE[name]
    model = RobotModel(dynamics, surface, NULLSPACE_JOINT)
    context = model.CreateDefaultContext()
    exact = ExactModel(dynamics)
    for _ in range(8):
        q, qdot = random_configuration(rng), rng.uniform(-2.0, 2.0, 7)
        model.get_input_port().FixValue(context, np.concatenate([q, qdot]))
        terms = model.GetOutputPort("robot_terms").Eval(context)
        ts = model.GetOutputPort("task_space").Eval(context)
        reference, C = exact.terms(q, qdot)
        for field in ("M", "Mdot", "C", "C_qdot", "g", "p", "R", "J", "Jdot", "CT_qdot"):
            assert_close(getattr(terms, field), getattr(reference, field), field)
        assert_close(terms.CT_qdot, C.T @ qdot, "C^T qdot")

        ts_exact = compute_task_space(reference, surface, NULLSPACE_JOINT)
        for field in ("J_bar", "J_bar_dot", "J_bar_inv", "J_bar_inv_dot", "M_bar",
                      "Lambda_y", "Wdot"):
            assert_close(getattr(ts, field), getattr(ts_exact, field), field)
        # C_bar of eq. (11) as a matrix, applied to a velocity.
        A, A_dot = ts_exact.A, ts_exact.A_dot
        C_bar = A.T @ reference.M @ A_dot + A.T @ C @ A
        xd = rng.normal(size=5)
        assert_close(coriolis_x(ts, terms.M, terms.C, xd), C_bar[:5, :5] @ xd, "C_x xd")

        desired = DesiredMotion(p=terms.p + rng.normal(size=3) * 0.01, R=terms.R,
                                v=rng.normal(size=3) * 0.3, w=rng.normal(size=3) * 0.5,
                                a=rng.normal(size=3), alpha=rng.normal(size=3))
        F_ext = rng.normal(size=7)
        s = controller_settings()
        tau, _ = law.hybrid_torque(terms, ts, desired, 10.0, F_ext, 0.3, s)
        tau_exact, _ = law.hybrid_torque(reference, ts_exact, desired, 10.0, F_ext, 0.3, s)
        assert_close(tau, tau_exact, "hybrid torque")
        tau, _ = law.impedance_torque(terms, ts, desired, 1000.0, 2.0, s, 1000.0)
        tau_exact, _ = law.impedance_torque(reference, ts_exact, desired, 1000.0, 2.0, s,
                                            1000.0)
        assert_close(tau, tau_exact, "impedance torque")
        assert_close(law.predicted_constraint_force(terms, ts, tau, F_ext),
                     law.predicted_constraint_force(reference, ts_exact, tau, F_ext),
                     "predicted constraint force")


def test_observer_on_the_shared_model_equals_its_own_model(dynamics, rng):
    """With flexible joints the observer's links carry no rotor inertia: p and h from the
    shared (controller's) terms with `rotor_inertia` removed equal those of the observer's
    own model, as it evaluated them before."""
    links, _ = make_arm_model(ARM.arm, ARM.tool_model, 0.0)
    exact = ExactModel(ArmDynamics(links))
    observer = MomentumObserverSystem(1e-3, 100.0, rotor_inertia=reflected_inertia(dynamics.plant))
    context = observer.CreateDefaultContext()
    assert reflected_inertia(dynamics.plant).min() > 0.0
    for _ in range(5):
        q, qdot = random_configuration(rng), rng.uniform(-2.0, 2.0, 7)
        observer.GetInputPort("robot_terms").FixValue(
            context, dynamics.evaluate(q, qdot))
        observer.GetInputPort("measured_torque").FixValue(context, np.zeros(7))
        memory = observer.EvalUniquePeriodicDiscreteUpdate(context).get_vector(2).get_value()
        reference, C = exact.terms(q, qdot)
        assert_close(memory[:7], reference.M @ qdot, "p")
        assert_close(memory[7:14], C.T @ qdot - reference.g, "h")


def test_exp3_torque_equals_the_per_system_evaluation(monkeypatch):
    """One second of Exp. 3 (realistic robot, on the path): every tick's hybrid torque,
    computed on the shared evaluation, equals the torque of the exact per-system
    evaluation on the same inputs."""
    records = []
    control = HybridForceImpedanceController._control

    def recording(self, context, discrete_state, terms, ts, desired, F_des, F_ext):
        tau, F_ctrl = control(self, context, discrete_state, terms, ts, desired, F_des, F_ext)
        # (A copy: the port's value is refilled in place at the next tick.)
        records.append((copy.deepcopy(terms), desired, F_des,
                        self._wrench_port.Eval(context).copy(),
                        float(self._feedback_port.Eval(context)[0]), tau.copy()))
        return tau, F_ctrl

    monkeypatch.setattr(HybridForceImpedanceController, "_control", recording)
    scenario = load_scenario(diagrams_dir() / "exp3_cylinder_fast.yaml",
                             "controller: !HybridForceImpedance {}\napproach: null")
    station = build_diagram(scenario)
    result = run_station(station, 1.0, progress=False)
    assert len(records) == 1001  # initialization and the ticks at 0, 1, ..., 999 ms
    assert result.normal_force[result.t > 0.5].min() > 5.0  # pressing while moving
    assert np.abs(np.array([r[0].qdot for r in records])).max() > 0.5
    exact = ExactModel(station.dynamics)
    s = station.controller._settings
    errors = []
    for terms, desired, F_des, wrench, F_pi, tau in records:
        reference, _ = exact.terms(terms.q, terms.qdot)
        ts = compute_task_space(reference, station.surface, s.nullspace_joint,
                                scenario.max_jbar_condition)
        F_ext = external_task_forces(ts, reference.J.T @ wrench)
        tau_exact, _ = law.hybrid_torque(reference, ts, desired, F_des, F_ext, F_pi, s)
        errors.append(np.abs(tau - tau_exact).max())
    print(f"Exp. 3, 1 s: largest |tau_shared - tau_per_system| {max(errors):.3g} Nm")
    assert max(errors) <= TOLERANCE
