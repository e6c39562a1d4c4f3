"""Smooth activation blending from impedance control to force control (seed Sec. III end)."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (ConstantValueSource, ConstantVectorSource,
                                        LogVectorOutput, TrajectorySource)
from pydrake.trajectories import PiecewisePolynomial

from conftest import ARM, NULLSPACE_JOINT, SURFACES, controller_settings
from hfic_drake.analysis.metrics import force_errors
from hfic_drake.control.activation import (ActivationBlender, ActivationSettings, activation_step,
                                           activation_value)
from hfic_drake.control.controllers import CartesianImpedanceController
from hfic_drake.model.motion import DesiredMotion
from hfic_drake.model.task_space import compute_task_space
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.simulation import simulate

SETTINGS = ActivationSettings(threshold=2.0, dwell=0.05, blend_time=0.2, loss_threshold=0.5,
                              loss_timeout=0.1)
PERIOD = 1e-3


def run_logic(forces):
    state = np.array([0.0, 0.0, 0.0, -1.0, 0.0])
    alphas = []
    for k, force in enumerate(forces):
        t = k * PERIOD
        state = activation_step(state, force, t, PERIOD, SETTINGS)
        assert state[4] == activation_value(*state[:3], t, SETTINGS.blend_time)
        alphas.append(state[4])
    return np.array(alphas)


def test_switch_waits_for_the_dwell_and_is_smooth():
    forces = np.r_[np.zeros(100), np.full(600, 5.0)]
    alpha = run_logic(forces)
    start = 100 + int(round(SETTINGS.dwell / PERIOD))
    assert np.all(alpha[:start] == 0.0)
    assert alpha[start + 200] == pytest.approx(1.0)
    rate = np.diff(alpha) / PERIOD
    acceleration = np.diff(rate) / PERIOD
    # Continuous first derivative: no jump in the rate between ticks (a jump would be a
    # finite step while the rate itself is O(1/blend_time)); bounded second derivative.
    assert np.abs(np.diff(rate)).max() < 0.05 * np.abs(rate).max()
    assert np.abs(acceleration).max() < 6.0 / SETTINGS.blend_time ** 2 * 1.01
    assert rate[start - 2] == 0.0 and rate[-1] == 0.0


def test_short_spikes_do_not_switch_and_loss_falls_back():
    spike = np.r_[np.zeros(10), np.full(20, 5.0), np.zeros(100)]  # 20 ms < dwell
    assert np.all(run_logic(spike) == 0.0)
    forces = np.r_[np.full(400, 5.0), np.zeros(500)]
    alpha = run_logic(forces)
    assert alpha[399] == pytest.approx(1.0)
    lost = 400 + int(round(SETTINGS.loss_timeout / PERIOD))
    assert alpha[lost - 1] == pytest.approx(1.0)
    assert alpha[-1] == pytest.approx(0.0)


@pytest.fixture(scope="module")
def approach_and_circle():
    text = ("controller: !HybridForceImpedance {}\n"
            "approach: {duration: 1.5, depth: 0.005, hold: 0.6}\n"
            "duration: 3.2\n")
    return simulate(load_scenario(diagrams_dir() / "circle_flat.yaml", text), progress=False)


def test_blending_has_no_torque_jumps(approach_and_circle):
    r = approach_and_circle
    blending = (r.activation > 0.0) & (r.activation < 1.0)
    assert blending.sum() >= 150  # the whole 0.2 s transition is logged
    assert r.t[blending][0] < r.path_start_time
    jumps = np.abs(np.diff(r.tau_commanded, axis=0))[blending[1:]]
    print(f"largest torque change per 1 ms tick while blending: {jumps.max():.4f} Nm")
    assert jumps.max() < 0.5


def test_force_control_after_the_blend(approach_and_circle):
    r = approach_and_circle
    e = force_errors(r)
    print(f"after approach and blend, circle: force RMS error {e['force_rms_error_N']:.4f} N")
    assert np.all(r.activation[r.t >= r.path_start_time] == 1.0)
    assert e["force_rms_error_N"] < 0.02 * 10.0


def blend_with_impedance(dynamics, gated: bool):
    """The blender and a Cartesian impedance controller on a fixed model state with a moving
    set-point; the measured force makes contact at 0.1 s and loses it at 0.5 s (hand-over,
    then fallback). Returns (t, blended torque, impedance torque, alpha) at 1 kHz."""
    terms = dynamics.evaluate(np.deg2rad(ARM.arm.q0_deg), np.zeros(7))
    ts = compute_task_space(terms, SURFACES["plane"], NULLSPACE_JOINT)
    builder = DiagramBuilder()
    times = np.linspace(0.0, 1.0, 101)
    motion = np.array([DesiredMotion(p=terms.p + 0.02 * np.array([np.sin(4 * t), 0, 0]),
                                     R=terms.R, v=np.zeros(3), w=np.zeros(3), a=np.zeros(3),
                                     alpha=np.zeros(3)).to_vector() for t in times]).T
    sources = {
        "desired_motion": TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, motion)),
        "measured_force": TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
            [0.0, 0.1, 0.5, 1.0], [[0.0, 5.0, 0.0, 0.0]])),
        "force_actuation": ConstantVectorSource(np.full(7, 3.0)),
        "desired_force": ConstantVectorSource([10.0]),
        "measured_wrench": ConstantVectorSource(np.zeros(6)),
        "robot_terms": ConstantValueSource(AbstractValue.Make(terms)),
        "task_space": ConstantValueSource(AbstractValue.Make(ts)),
    }
    ports = {name: builder.AddSystem(s).get_output_port() for name, s in sources.items()}
    impedance = builder.AddSystem(CartesianImpedanceController(
        controller_settings(), PERIOD, normal_stiffness=1000.0))
    blender = builder.AddSystem(ActivationBlender(SETTINGS, PERIOD))
    for name in ("desired_motion", "desired_force", "measured_wrench", "robot_terms",
                 "task_space"):
        builder.Connect(ports[name], impedance.GetInputPort(name))
    builder.Connect(ports["measured_force"], blender.GetInputPort("measured_force"))
    builder.Connect(ports["force_actuation"], blender.GetInputPort("force_actuation"))
    builder.Connect(impedance.GetOutputPort("actuation"),
                    blender.GetInputPort("impedance_actuation"))
    if gated:
        builder.Connect(blender.GetOutputPort("impedance_enabled"),
                        impedance.GetInputPort("enabled"))
    logs = [LogVectorOutput(port, builder, PERIOD) for port in (
        blender.GetOutputPort("actuation"), impedance.GetOutputPort("actuation"),
        blender.GetOutputPort("activation"))]
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    context = simulator.get_context()
    return (logs[0].FindLog(context).sample_times(),
            *[log.FindLog(context).data().T for log in logs])


def test_idle_approach_controller_resumes_without_a_jump(dynamics):
    """After the hand-over the impedance controller idles (its torque is held); on the
    fallback it resumes, and the blended torque is the one of an always-running
    controller, tick for tick."""
    t, blended, impedance, alpha = blend_with_impedance(dynamics, gated=True)
    t_ref, blended_ref, impedance_ref, alpha_ref = blend_with_impedance(dynamics, gated=False)
    handed_over = alpha[:, 0] == 1.0
    assert handed_over.sum() > 200 and alpha[-1, 0] == 0.0  # hand-over, then fallback
    idle = np.all(np.diff(impedance, axis=0) == 0.0, axis=1)[handed_over[:-1]]
    moving = np.abs(np.diff(impedance_ref, axis=0)).max(axis=1)[handed_over[:-1]]
    assert idle.mean() > 0.95 and moving.min() > 0.0  # held while the reference moves
    np.testing.assert_array_equal(alpha, alpha_ref)
    np.testing.assert_array_equal(blended, blended_ref)
    blending = (alpha[:, 0] > 0.0) & (alpha[:, 0] < 1.0)
    jumps = np.abs(np.diff(blended, axis=0))[blending[1:]]
    print(f"largest blended torque change per tick while blending: {jumps.max():.4f} Nm")
    assert jumps.max() < 0.5
