"""The controller LeafSystems alone (CreateDefaultContext, FixValue, Eval) and the PI loop."""

import numpy as np
import pytest

from conftest import (ARM, NULLSPACE_JOINT, SURFACES, controller_settings,
                      random_configuration)
from hfic_drake.analysis.metrics import force_errors, phase_mask
from hfic_drake.control import laws as law
from hfic_drake.control.controllers import (CartesianImpedanceController, ConventionalController,
                                            DIAGNOSTICS, ForceLoopGains,
                                            HybridForceImpedanceController)
from hfic_drake.control.force_pi import ForcePIController
from hfic_drake.control.robot_model import RobotModel, SingularityError
from hfic_drake.model.motion import DesiredMotion
from hfic_drake.model.task_space import compute_task_space, external_task_forces
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.simulation import simulate

PERIOD = 1e-3


def fixed_inputs(system, context, terms, surface, desired, F_des, wrench):
    """The model ports as a RobotModel on `surface` would give them at `terms`."""
    system.GetInputPort("robot_terms").FixValue(context, terms)
    system.GetInputPort("task_space").FixValue(
        context, compute_task_space(terms, surface, NULLSPACE_JOINT))
    system.GetInputPort("desired_motion").FixValue(context, desired.to_vector())
    system.GetInputPort("desired_force").FixValue(context, [F_des])
    system.GetInputPort("measured_wrench").FixValue(context, wrench)


def some_state(dynamics, rng):
    q, qdot = random_configuration(rng), rng.normal(size=7) * 0.5
    terms = dynamics.evaluate(q, qdot)
    desired = DesiredMotion(p=terms.p + 0.01, R=terms.R, v=np.ones(3) * 0.1, w=np.zeros(3),
                            a=np.zeros(3), alpha=np.zeros(3))
    wrench = np.concatenate([rng.normal(size=3) * 0.1, [0.5, -0.3, 9.0]])
    return terms, desired, wrench


def test_ports_use_drakes_names(dynamics):
    c = HybridForceImpedanceController(controller_settings(), PERIOD)
    inputs = {c.get_input_port(i).get_name() for i in range(c.num_input_ports())}
    outputs = {c.get_output_port(i).get_name() for i in range(c.num_output_ports())}
    assert inputs == {"robot_terms", "task_space", "desired_motion", "desired_force",
                      "measured_wrench", "enabled", "force_feedback"}
    assert outputs == {"actuation", "diagnostics", "external_task_force"}
    model = RobotModel(dynamics, SURFACES["plane"], NULLSPACE_JOINT)
    assert model.get_input_port().get_name() == "estimated_state"
    assert {model.get_output_port(i).get_name() for i in range(2)} == {"robot_terms",
                                                                       "task_space"}


def test_hybrid_system_computes_the_law(dynamics, rng):
    """The LeafSystem's update is exactly the numpy law on the same inputs."""
    terms, desired, wrench = some_state(dynamics, rng)
    surface = SURFACES["plane"]
    c = HybridForceImpedanceController(controller_settings(), PERIOD)
    context = c.CreateDefaultContext()
    fixed_inputs(c, context, terms, surface, desired, 10.0, wrench)
    c.GetInputPort("force_feedback").FixValue(context, [0.7])
    tau = c.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()
    ts = compute_task_space(terms, surface, NULLSPACE_JOINT)
    F_ext = external_task_forces(ts, terms.J.T @ wrench)
    expected, _ = law.hybrid_torque(terms, ts, desired, 10.0, F_ext, 0.7, controller_settings())
    np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-12)
    # The measured constraint force: the wrench's normal force (pressing down, +z on the
    # tool) in the constraint coordinate.
    F_task = c.GetOutputPort("external_task_force").Eval(context)
    assert F_task[0] == pytest.approx(9.0, rel=1e-9)


def test_disabled_controller_holds_its_torque(dynamics, rng):
    """`enabled` = 0 skips the tick: the torque and diagnostics stay as they were."""
    terms, desired, wrench = some_state(dynamics, rng)
    c = CartesianImpedanceController(controller_settings(), PERIOD, normal_stiffness=1000.0)
    context = c.CreateDefaultContext()
    fixed_inputs(c, context, terms, SURFACES["plane"], desired, 10.0, wrench)
    c.GetInputPort("enabled").FixValue(context, [1.0])
    computed = c.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value().copy()
    assert np.abs(computed).max() > 1.0
    c.GetInputPort("enabled").FixValue(context, [0.0])
    held = c.EvalUniquePeriodicDiscreteUpdate(context)
    assert np.all(held.get_vector(0).get_value() == 0.0)  # the (default) state, unchanged
    assert np.all(held.get_vector(1).get_value() == 0.0)


def model_context_at(model, q, qdot):
    context = model.CreateDefaultContext()
    model.get_input_port().FixValue(context, np.concatenate([q, qdot]))
    return context


def test_near_singular_configuration(dynamics):
    """Arm stretched: finite torques, the condition number is reported; with
    stop_on_singularity the run stops with a message."""
    q = np.zeros(7)
    q[1] = 1e-4
    terms = dynamics.evaluate(q, np.zeros(7))
    desired = DesiredMotion(p=terms.p, R=terms.R, v=np.zeros(3), w=np.zeros(3),
                            a=np.zeros(3), alpha=np.zeros(3))
    for c in [HybridForceImpedanceController(controller_settings(), PERIOD),
              ConventionalController(controller_settings(), PERIOD, force_loop=ForceLoopGains(
                  kp=0.2, ki=5.0, kd=0.0, derivative_cutoff_hz=20.0, integral_limit=20.0,
                  contact_threshold=1.0))]:
        context = c.CreateDefaultContext()
        fixed_inputs(c, context, terms, SURFACES["plane"], desired, 10.0, np.zeros(6))
        if isinstance(c, HybridForceImpedanceController):
            c.GetInputPort("force_feedback").FixValue(context, [0.0])
        else:
            c.GetInputPort("activation").FixValue(context, [1.0])
        values = c.EvalUniquePeriodicDiscreteUpdate(context)
        tau = values.get_vector(0).get_value()
        diagnostics = values.get_vector(1).get_value()
        assert np.all(np.isfinite(tau)) and np.abs(tau).max() < 1e4
        assert diagnostics[DIAGNOSTICS.index("jbar_condition")] > 1e4
    strict = RobotModel(dynamics, SURFACES["plane"], NULLSPACE_JOINT, max_condition=1e4,
                        stop_on_singularity=True)
    context = model_context_at(strict, q, np.zeros(7))
    strict.GetOutputPort("robot_terms").Eval(context)  # the terms alone are fine
    with pytest.raises(SingularityError, match="max_jbar_condition"):
        strict.GetOutputPort("task_space").Eval(context)


def test_non_finite_state_is_reported(dynamics):
    model = RobotModel(dynamics, SURFACES["plane"], NULLSPACE_JOINT)
    q = np.deg2rad(ARM.arm.q0_deg)
    q[2] = np.nan
    with pytest.raises(FloatingPointError, match="estimated_state is not finite"):
        model.GetOutputPort("robot_terms").Eval(model_context_at(model, q, np.zeros(7)))


def test_zero_pi_gains_are_bit_identical(dynamics, rng):
    """A ForcePIController with zero gains feeds exactly 0.0: the hybrid torque is
    bit-identical to the one without a PI term."""
    pi = ForcePIController(kp=0.0, ki=0.0, period=PERIOD, integral_limit=20.0,
                           contact_threshold=1.0)
    pi_context = pi.CreateDefaultContext()
    pi.GetInputPort("measured_force").FixValue(pi_context, [13.0])
    pi.GetInputPort("desired_force").FixValue(pi_context, [10.0])
    pi.GetInputPort("activation").FixValue(pi_context, [1.0])
    for _ in range(3):  # with an integral that has run
        pi_context.SetDiscreteState(pi.EvalUniquePeriodicDiscreteUpdate(pi_context))
    feedback = pi.GetOutputPort("force_feedback").Eval(pi_context)
    assert feedback[0] == 0.0
    terms, desired, wrench = some_state(dynamics, rng)
    taus = []
    for value in (feedback, [0.0]):
        c = HybridForceImpedanceController(controller_settings(), PERIOD)
        context = c.CreateDefaultContext()
        fixed_inputs(c, context, terms, SURFACES["plane"], desired, 10.0, wrench)
        c.GetInputPort("force_feedback").FixValue(context, value)
        taus.append(c.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value())
    assert np.array_equal(taus[0], taus[1])


def test_pi_integrator_resets_and_saturates():
    pi = ForcePIController(kp=0.5, ki=10.0, period=PERIOD, integral_limit=2.0,
                           contact_threshold=1.0)
    context = pi.CreateDefaultContext()
    pi.GetInputPort("desired_force").FixValue(context, [10.0])
    pi.GetInputPort("measured_force").FixValue(context, [5.0])  # in contact, 5 N short
    pi.GetInputPort("activation").FixValue(context, [0.0])  # impedance still in charge
    for _ in range(100):
        context.SetDiscreteState(pi.EvalUniquePeriodicDiscreteUpdate(context))
    assert context.get_discrete_state(0).get_value()[0] == 0.0  # no wind-up
    pi.GetInputPort("activation").FixValue(context, [1.0])
    for _ in range(1000):
        context.SetDiscreteState(pi.EvalUniquePeriodicDiscreteUpdate(context))
    out = pi.GetOutputPort("force_feedback").Eval(context)[0]
    assert out == pytest.approx(0.5 * 5.0 + 2.0)  # k_I * integral clamped at 2 N
    pi.GetInputPort("measured_force").FixValue(context, [0.2])  # contact lost
    context.SetDiscreteState(pi.EvalUniquePeriodicDiscreteUpdate(context))
    assert context.get_discrete_state(0).get_value()[0] == 0.0


def test_pi_removes_the_steady_state_error_of_a_wrong_model():
    """The controller's model believes the tool 1.5x heavier: the gravity compensation is
    wrong, and the gain-free law (19) has a steady force error that (20) integrates away,
    also across a step of F_des."""
    base = ("controller_model: {tool_mass_scale: 1.5}\n"
            "path: !Hold {uv: [0.0, 0.0]}\nduration: 3.0\n"
            "desired_force: !ForceSteps {values: [10.0, 6.0], times: [1.0], ramp_time: 0.1}\n")
    errors = {}
    for name, pi_text in [("no PI", "kp: 0.0, ki: 0.0"), ("PI", "kp: 0.2, ki: 20.0")]:
        scenario = load_scenario(diagrams_dir() / "circle_flat.yaml",
                                 base + f"controller: !HybridForceImpedance "
                                        f"{{force_pi: {{{pi_text}}}}}")
        r = simulate(scenario, progress=False)
        before = phase_mask(r, r.path_start_time + 0.6, r.path_start_time + 1.0)
        after = phase_mask(r, r.t[-1] - 0.4, r.t[-1])
        errors[name] = (force_errors(r, before)["force_mean_error_N"],
                        force_errors(r, after)["force_mean_error_N"])
        assert r.F_desired[after].mean() == pytest.approx(6.0)
        print(f"{name}: mean force error before/after the step "
              f"{errors[name][0]:+.4f} / {errors[name][1]:+.4f} N")
    assert min(abs(e) for e in errors["no PI"]) > 0.3
    assert max(abs(e) for e in errors["PI"]) < 0.03


def test_controllers_tick_with_the_plant(monkeypatch):
    """The controllers' ticks fall on the instants k T of the plant's steps and of the other
    1 kHz systems, bit for bit, and every tick sees the state after the plant's step of its
    instant. Sim. 1 steps its plant at 1 kHz, and the safety monitor (an unrestricted update,
    handled before the plant's step of the same instant) sees the state before it: the state
    of tick k is the monitor's of k + 1."""
    from hfic_drake.control.controllers import TaskSpaceController
    from hfic_drake.systems.safety import SafetyMonitor

    ticks, checks = {}, {}
    update, check = TaskSpaceController._update, SafetyMonitor._update

    def recording_update(self, context, discrete_state):
        if self.get_name() == "controller":
            ticks[context.get_time()] = self._terms_port.Eval(context).q.copy()
        return update(self, context, discrete_state)

    def recording_check(self, context, state):
        checks[context.get_time()] = self._state.Eval(context)[:7].copy()
        return check(self, context, state)

    monkeypatch.setattr(TaskSpaceController, "_update", recording_update)
    monkeypatch.setattr(SafetyMonitor, "_update", recording_check)
    scenario = load_scenario(diagrams_dir() / "sim1_circle_flat.yaml",
                             "controller: !HybridForceImpedance {}\nduration: 0.3")
    simulate(scenario, progress=False)
    times = sorted(ticks)
    assert len(times) == 300  # the initialization's t = 0 and k T for k = 1, ..., 299
    assert times == sorted(checks)
    stale = [t for t, t_next in zip(times, times[1:])
             if not np.array_equal(ticks[t], checks[t_next])]
    assert not stale, f"{len(stale)} ticks saw the state before the plant's step: {stale[:5]}"
