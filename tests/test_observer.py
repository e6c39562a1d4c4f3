"""The momentum observer (hfic_drake/observer.py): its discretization against the exact
first-order response, the system alone, and in closed loop on the moving arm (discrete plant
at 3 kHz, observer and test controller at 1 kHz) with a known wrench applied at the TCP."""

import dataclasses as dc
import functools

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (AddMultibodyPlant, ExternallyAppliedSpatialForce,
                                     MultibodyPlantConfig)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.primitives import ConstantValueSource, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from conftest import ARM
from hfic_drake.arm import TCP_FRAME, TOOL_BODY, ArmDynamics, add_arm, make_arm_model
from hfic_drake.robot_model import RobotModel
from hfic_drake.surfaces import PlaneGeometry
from hfic_drake.observer import (MomentumObserverSystem, external_torque_over_step, filter_pole,
                                 observer_step, torque_over_step, wrench_from_joint_torque)

PLANT_STEP = 1.0 / 3000.0
PERIOD = 1e-3
Q0 = np.deg2rad(ARM.q0_deg)
# [m; f] on the tool at the TCP, world frame [Nm, N].
WRENCH = np.array([0.3, -0.2, 0.5, 5.0, -3.0, 10.0])
KP = np.array([600.0, 600.0, 300.0, 300.0, 100.0, 50.0, 30.0])
KD = np.array([40.0, 40.0, 20.0, 20.0, 5.0, 3.0, 2.0])


# --- Test rig: a joint-space PD with gravity compensation tracking a sinusoid. -----------------

@dc.dataclass
class _GravityScratch:
    context: object
    g: np.ndarray = None


class JointPDGravity(LeafSystem):
    """tau = g(q) + K_p (q_d - q) + K_d (qdot_d - qdot), discrete at `period` (test driver).

    Inputs `estimated_state` (14) and `desired_state` (14); output `actuation` (7)."""

    def __init__(self, model_plant, kp, kd, period):
        super().__init__()
        self._plant, self._kp, self._kd = model_plant, kp, kd
        self._state = self.DeclareVectorInputPort("estimated_state", 14)
        self._desired = self.DeclareVectorInputPort("desired_state", 14)
        self._model = self.DeclareCacheEntry(
            description="gravity torque at the estimated state",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    _GravityScratch(model_plant.CreateDefaultContext())),
                calc=self._calc_gravity),
            prerequisites_of_calc={self.input_port_ticket(self._state.get_index())})
        self._tau = self.DeclareDiscreteState(7)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("actuation", self._tau)

    def _calc_gravity(self, context, abstract_value):
        scratch = abstract_value.get_mutable_value()
        self._plant.SetPositions(scratch.context, self._state.Eval(context)[:7])
        scratch.g = -self._plant.CalcGravityGeneralizedForces(scratch.context)

    def _update(self, context, discrete_state):
        x, x_d = self._state.Eval(context), self._desired.Eval(context)
        g = self._model.Eval(context).g
        discrete_state.set_value(
            self._tau, g + self._kp * (x_d[:7] - x[:7]) + self._kd * (x_d[7:] - x[7:]))


def sinusoid(q0, amplitude, omega, duration, hold=0.0) -> PiecewisePolynomial:
    """q_d = q0 + A (sin(w s + phi_i) - sin(phi_i)), s = t - hold (q0 before), per joint
    phases phi_i, as a cubic Hermite trajectory of [q; qdot]; peak rate A w."""
    phases = 0.7 * np.arange(7)
    times = np.arange(0.0, duration + 0.01, 0.002)
    s = np.maximum(times - hold, 0.0)[None, :]
    moving = (times >= hold)[None, :]
    q = q0[:, None] + amplitude * (np.sin(omega * s + phases[:, None])
                                   - np.sin(phases[:, None]))
    qdot = moving * amplitude * omega * np.cos(omega * s + phases[:, None])
    return PiecewisePolynomial.CubicHermite(times, q, qdot)


def add_plant(builder):
    """The simulated arm + tool (not finalized): discrete, 3 kHz, lagged contact."""
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=PLANT_STEP, discrete_contact_approximation="lagged"),
        builder)
    handles = add_arm(plant, ARM.arm_model, ARM.tool_model, ARM.motor_inertia_scale,
                      scene_graph)
    return plant, scene_graph, handles


def add_driver(builder, plant, handles, desired_source):
    model, _ = make_arm_model(ARM.arm_model, ARM.tool_model, ARM.motor_inertia_scale)
    pd = builder.AddNamedSystem("pd", JointPDGravity(model, KP, KD, PERIOD))
    builder.Connect(desired_source.get_output_port(), pd.GetInputPort("desired_state"))
    builder.Connect(plant.get_state_output_port(handles.arm),
                    pd.GetInputPort("estimated_state"))
    builder.Connect(pd.GetOutputPort("actuation"), plant.get_actuation_input_port(handles.arm))
    return pd


def applied_tcp_wrench(plant, wrench) -> ExternallyAppliedSpatialForce:
    F = ExternallyAppliedSpatialForce()
    F.body_index = plant.GetBodyByName(TOOL_BODY).index()
    F.p_BoBq_B = plant.GetFrameByName(TCP_FRAME).GetFixedPoseInBodyFrame().translation()
    F.F_Bq_W = SpatialForce(wrench[:3], wrench[3:])
    return F


@functools.cache
def closed_loop(gain: float, include_coriolis: bool = True, torque_sampling: str = "zoh",
                duration: float = 1.0) -> dict:
    """The arm tracking a ~1 rad/s sinusoid with WRENCH applied at the TCP from t = 0."""
    builder = DiagramBuilder()
    plant, _, handles = add_plant(builder)
    plant.Finalize()
    model, _ = make_arm_model(ARM.arm_model, ARM.tool_model, ARM.motor_inertia_scale)
    desired = builder.AddSystem(TrajectorySource(sinusoid(Q0, 0.25, 4.0, duration), 1))
    pd = add_driver(builder, plant, handles, desired)
    robot_model = builder.AddNamedSystem("robot_model", RobotModel(
        ArmDynamics(model), PlaneGeometry([0.0, 0.0, 0.0], np.eye(3)), nullspace_joint=2))
    observer = builder.AddNamedSystem("observer", MomentumObserverSystem(
        PERIOD, gain, include_coriolis=include_coriolis, torque_sampling=torque_sampling))
    builder.Connect(plant.get_state_output_port(handles.arm),
                    robot_model.GetInputPort("estimated_state"))
    builder.Connect(robot_model.GetOutputPort("robot_terms"),
                    observer.GetInputPort("robot_terms"))
    builder.Connect(pd.GetOutputPort("actuation"), observer.GetInputPort("measured_torque"))
    source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(
        [applied_tcp_wrench(plant, WRENCH)])))
    builder.Connect(source.get_output_port(), plant.get_applied_spatial_force_input_port())
    logs = {name: LogVectorOutput(port, builder, PERIOD) for name, port in [
        ("wrench", observer.GetOutputPort("external_wrench")),
        ("torque", observer.GetOutputPort("external_torque")),
        ("state", plant.get_state_output_port(handles.arm))]}
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyContextFromRoot(context), handles.arm, Q0)
    Simulator(diagram, context).AdvanceTo(duration)
    out = {name: log.FindLog(context).data().T for name, log in logs.items()}
    out["t"] = logs["wrench"].FindLog(context).sample_times()
    return out


def wrench_errors(run, gain):
    """Per sample |W_hat - W| / |W| and |f_hat - f| / |f| after five time constants of
    filtering: the first estimate is formed at t = T (the update at t = 0 stores p(0)), and
    the log at t holds the estimate of the update before t, hence 5 / K_O + T."""
    settled = run["t"] >= 5.0 / gain + PERIOD - 1e-9
    error = run["wrench"][settled] - WRENCH
    return (np.linalg.norm(error, axis=1) / np.linalg.norm(WRENCH),
            np.linalg.norm(error[:, 3:], axis=1) / np.linalg.norm(WRENCH[3:]))


# --- The discretization alone. ----------------------------------------------------------------

@pytest.mark.parametrize("gain", [10.0, 100.0, 1000.0, 5000.0, 1e6])
@pytest.mark.parametrize("sampling", ["zoh", "trapezoid"])
def test_update_is_the_exact_first_order_response(rng, gain, sampling):
    """Momentum generated by a held (zoh) or linear (trapezoid) torque, a linear state term
    h(t) and a constant tau_ext: r_k = (1 - exp(-K_O t_k)) tau_ext at every sample, for any
    gain (forward Euler would diverge beyond K_O T = 2)."""
    T, n = PERIOD, 7
    tau_ext = rng.normal(size=n)
    h0, h1 = rng.normal(size=n), rng.normal(size=n)
    h = lambda t: h0 + h1 * t  # noqa: E731
    torques = rng.normal(size=(60, n))
    pole = filter_pole(gain, T)
    p, r = rng.normal(size=n), np.zeros(n)
    for k in range(1, 60):
        t0, t1 = (k - 1) * T, k * T
        if sampling == "zoh":  # the torque sampled at t1 acted over [t0, t1]
            tau_integral = T * torques[k]
        else:  # linear between the samples
            tau_integral = 0.5 * T * (torques[k - 1] + torques[k])
        h_integral = T * h0 + 0.5 * h1 * (t1 ** 2 - t0 ** 2)
        p_next = p + tau_integral + h_integral + T * tau_ext
        step = torque_over_step(torques[k - 1], torques[k], sampling)
        r = observer_step(r, external_torque_over_step(p, p_next, h(t0), h(t1), step, T),
                          pole)
        p = p_next
        np.testing.assert_allclose(r, (1.0 - np.exp(-gain * t1)) * tau_ext, rtol=1e-9,
                                   atol=1e-9)
    assert np.all(np.abs(r) <= np.abs(tau_ext) * (1 + 1e-9))  # no overshoot


def test_wrench_from_joint_torque_inverts_the_jacobian_transpose(dynamics, rng):
    context = dynamics.create_context()
    dynamics.plant.SetPositions(context, Q0)
    J = dynamics.tcp_jacobian(context)
    W = rng.normal(size=6)
    np.testing.assert_allclose(wrench_from_joint_torque(J, J.T @ W), W, rtol=1e-4)
    # A torque in the null space of J (self-motion) maps to no wrench.
    null = np.linalg.svd(J)[2][-1]
    assert np.linalg.norm(wrench_from_joint_torque(J, null)) < 1e-12


def test_observer_alone_recovers_a_static_wrench(dynamics):
    """At rest with tau = g - J^T W the external torque is J^T W: the estimate reaches it as
    1 - exp(-K_O t)."""
    observer = MomentumObserverSystem(PERIOD, gain=100.0)
    context = observer.CreateDefaultContext()
    terms = dynamics.evaluate(dynamics.create_context(), Q0, np.zeros(7))
    J, g = terms.J, terms.g
    observer.GetInputPort("robot_terms").FixValue(context, terms)
    observer.GetInputPort("measured_torque").FixValue(context, g - J.T @ WRENCH)
    simulator = Simulator(observer, context)
    # Updates at t = 0 (stores p(0)), T, ..., 49 T: AdvanceTo(t) leaves the one at t for
    # the next step, so 49 estimates after 5 time constants.
    simulator.AdvanceTo(0.05)
    torque = observer.GetOutputPort("external_torque").Eval(context)
    np.testing.assert_allclose(torque, (1 - np.exp(-100.0 * 49 * PERIOD)) * (J.T @ WRENCH),
                               rtol=1e-9, atol=1e-12)
    simulator.AdvanceTo(0.2)
    wrench = observer.GetOutputPort("external_wrench").Eval(context)
    # (The damped pseudo-inverse costs (damping / s_min(J))^2 ~ 1e-5 relative.)
    assert np.linalg.norm(wrench - WRENCH) < 1e-4 * np.linalg.norm(WRENCH)


# --- Closed loop on the moving arm. -----------------------------------------------------------

def test_wrench_converges_while_moving():
    run = closed_loop(100.0)
    qdot = run["state"][:, 7:]
    total, force = wrench_errors(run, 100.0)
    print(f"K_O = 100: peak |qdot_i| {np.abs(qdot).max():.2f} rad/s; after 5 / K_O "
          f"|W err|/|W| max {total.max():.4f}, rms {np.sqrt(np.mean(total ** 2)):.4f}; "
          f"|f err|/|f| max {force.max():.4f}")
    assert np.abs(qdot).max() > 0.8  # the arm really moves at ~1 rad/s
    assert total.max() < 0.02
    assert force.max() < 0.02
    # Before convergence the estimate is still rising (the test does see the transient).
    early = run["t"] <= 0.01
    assert np.linalg.norm(run["wrench"][early][-1] - WRENCH) > 0.3 * np.linalg.norm(WRENCH)


@pytest.mark.parametrize("gain", [500.0, 1000.0])
def test_high_gains_are_stable_and_converge(gain):
    run = closed_loop(gain)
    assert np.all(np.isfinite(run["wrench"]))
    # Bounded throughout, including the start-up transient.
    assert np.linalg.norm(run["wrench"] - WRENCH, axis=1).max() <= np.linalg.norm(WRENCH)
    total, force = wrench_errors(run, gain)
    print(f"K_O = {gain:.0f}: after 5 / K_O |W err|/|W| max {total.max():.4f}, "
          f"|f err|/|f| max {force.max():.4f}")
    assert total.max() < 0.02
    assert force.max() < 0.02


def test_coriolis_term_matters():
    errors = {}
    for include in (True, False):
        run = closed_loop(100.0, include_coriolis=include)
        settled = run["t"] >= 0.05 + PERIOD
        errors[include] = np.sqrt(np.mean(np.sum(
            (run["wrench"][settled] - WRENCH)[:, 3:] ** 2, axis=1)))
    print(f"force RMS error: with C^T qdot {errors[True]:.4f} N, "
          f"without {errors[False]:.4f} N ({errors[False] / errors[True]:.1f}x)")
    assert errors[False] > 3.0 * errors[True]


def test_trapezoid_torque_sampling_is_skewed_by_half_a_sample():
    """With the controller's held torque, "trapezoid" mixes in the previous sample: it stays
    bounded and close, but worse than "zoh" (an error T/2 dtau/dt)."""
    zoh, _ = wrench_errors(closed_loop(500.0), 500.0)
    trapezoid, _ = wrench_errors(closed_loop(500.0, torque_sampling="trapezoid"), 500.0)
    print(f"K_O = 500: |W err|/|W| max: zoh {zoh.max():.4f}, trapezoid {trapezoid.max():.4f}")
    assert trapezoid.max() < 0.06
    assert trapezoid.max() > zoh.max()
