"""The 3 kHz flexible-joint torque loop: the law against its equations, the loop alone
against a blocked link, and the whole arm closed through it against the rigid-joint mode."""

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput, Saturation, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from hfic_drake.model.arm import add_arm, make_arm_model
from hfic_drake.scenario.schema import FlexibleJointParameters, Robot
from hfic_drake.systems.torque_loop import (JointDrive, coupled_step_matrix,
                                            drive_parameters_from_model, initial_motor_state,
                                            joint_mode_frequencies, link_torque_law,
                                            make_joint_drive, make_torque_loop, motor_acceleration,
                                            motor_torque_law, set_motor_state)

ARM = Robot()
H = 1.0 / 3000.0  # torque loop and plant step
Q0 = np.deg2rad(ARM.arm.q0_deg)
LIMITS = np.array([176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0])


@pytest.fixture(scope="module")
def link_model():
    """Arm + tool without rotor inertia: the link side of the flexible joints."""
    plant, _ = make_arm_model(ARM.arm, ARM.tool_model, 0.0)
    return plant


def _random_signals(rng):
    return dict(u=rng.uniform(-50, 50, 7), theta=Q0 + rng.uniform(-0.05, 0.05, 7),
                thetadot=rng.uniform(-2, 2, 7), q=Q0 + rng.uniform(-0.05, 0.05, 7),
                qdot=rng.uniform(-2, 2, 7))


# ---------------------------------------------------------------------------------------------
# Parameters and law.


def make_drive(**parameters) -> JointDrive:
    """The scenario's drive (with `parameters` changed) under the robot's shaped inertia."""
    return JointDrive(FlexibleJointParameters(**parameters), ARM.motor_inertia_scale)


def test_defaults_are_the_model_files_drive():
    parameters = FlexibleJointParameters()
    assert drive_parameters_from_model(ARM.arm.model) == parameters
    p = make_drive()
    np.testing.assert_allclose(p.B, 160.0 ** 2 * np.array(parameters.rotor_inertia))
    np.testing.assert_allclose(p.B_theta, ARM.motor_inertia_scale * p.B)
    np.testing.assert_allclose(parameters.torque_limit, LIMITS)


@pytest.mark.parametrize("field, value", [("stiffness", [1.0] * 6), ("damping", [-1.0] * 7),
                                          ("friction_compensation", 2.0)])
def test_bad_parameters_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        FlexibleJointParameters(**{field: value})


def test_bad_inertia_scale_is_refused():
    with pytest.raises(ValueError, match="inertia_scale"):
        JointDrive(FlexibleJointParameters(), 0.0)


@pytest.mark.parametrize("compensation", [0.0, 1.0])
def test_law_shapes_the_motor_inertia(rng, compensation):
    """Controller + motor = B_theta thetadd + tau_J + D_s (thetad - qdot)
    + (B_theta / B)(1 - c) F thetad = u (Albu-Schaeffer et al. 2007, with the two extras)."""
    p = make_drive(friction_compensation=compensation)
    s = _random_signals(rng)
    tau_m = motor_torque_law(p, **s)
    thetadd = motor_acceleration(p, tau_m, s["theta"], s["thetadot"], s["q"], s["qdot"])
    tau_J = p.K * (s["theta"] - s["q"]) + p.D * (s["thetadot"] - s["qdot"])
    residual_friction = p.B_theta / p.B * (1.0 - compensation) * p.F * s["thetadot"]
    np.testing.assert_allclose(
        p.B_theta * thetadd + tau_J + p.D_s * (s["thetadot"] - s["qdot"]) + residual_friction,
        s["u"], rtol=1e-12, atol=1e-9)
    # The seed's form, with tau_e = K (theta - q): B B_theta^-1 u + (I - B B_theta^-1)
    # (tau_e + D K^-1 tau_e_dot), plus the extras.
    tau_e_dot = p.K * (s["thetadot"] - s["qdot"])
    r = p.B / p.B_theta
    seed = r * s["u"] + (1 - r) * (p.K * (s["theta"] - s["q"]) + p.D / p.K * tau_e_dot)
    np.testing.assert_allclose(
        tau_m, seed - r * p.D_s / p.K * tau_e_dot + compensation * p.F * s["thetadot"],
        rtol=1e-12)


def test_diagram_evaluates_the_law(rng):
    p = make_drive(motor_torque_limit=None)
    loop = make_torque_loop(p)
    assert [loop.get_input_port(i).get_name() for i in range(loop.num_input_ports())] == \
        ["commanded_torque", "link_state"]
    context = loop.CreateDefaultContext()
    s = _random_signals(rng)
    loop.GetInputPort("commanded_torque").FixValue(context, s["u"])
    loop.GetInputPort("link_state").FixValue(context, np.concatenate([s["q"], s["qdot"]]))
    set_motor_state(loop, context, np.concatenate([s["theta"], s["thetadot"]]))
    tau_J = link_torque_law(p, s["theta"], s["thetadot"], s["q"], s["qdot"])
    np.testing.assert_allclose(loop.GetOutputPort("link_torque").Eval(context), tau_J)
    np.testing.assert_allclose(loop.GetOutputPort("measured_torque").Eval(context), tau_J)
    np.testing.assert_allclose(loop.GetOutputPort("motor_torque").Eval(context),
                               motor_torque_law(p, **s), rtol=1e-12, atol=1e-9)
    # Command saturation on (default limits): a command beyond the limit is clipped.
    saturated = make_torque_loop(make_drive(motor_torque_limit=None))
    c2 = saturated.CreateDefaultContext()
    saturated.GetInputPort("commanded_torque").FixValue(c2, 3.0 * LIMITS)
    saturated.GetInputPort("link_state").FixValue(c2, np.concatenate([s["q"], s["qdot"]]))
    set_motor_state(saturated, c2, np.concatenate([s["theta"], s["thetadot"]]))
    np.testing.assert_allclose(saturated.GetOutputPort("motor_torque").Eval(c2),
                               motor_torque_law(p, LIMITS, s["theta"], s["thetadot"], s["q"],
                                                s["qdot"]), rtol=1e-12, atol=1e-9)


def test_default_state_carries_the_initial_torque(rng):
    """make_torque_loop(p, h, q0, tau0) starts with the springs carrying tau0 at q0."""
    p = make_drive()
    tau0 = rng.uniform(-30, 30, 7)
    loop = make_torque_loop(p, H, Q0, tau0)
    context = loop.CreateDefaultContext()
    np.testing.assert_allclose(context.get_discrete_state_vector().CopyToVector(),
                               initial_motor_state(p, Q0, None, tau0))
    loop.GetInputPort("commanded_torque").FixValue(context, tau0)
    loop.GetInputPort("link_state").FixValue(context, np.concatenate([Q0, np.zeros(7)]))
    np.testing.assert_allclose(loop.GetOutputPort("link_torque").Eval(context), tau0,
                               rtol=1e-9)
    # ... and in equilibrium: the motor torque is tau0 too (no kick at t = 0).
    np.testing.assert_allclose(loop.GetOutputPort("motor_torque").Eval(context), tau0,
                               rtol=1e-9)


def test_joint_drive_steps_the_motor_exactly(rng):
    """The zero-order-hold step equals a fine RK4 integration of the motor ODE."""
    p = make_drive()
    drive = make_joint_drive(p, H)
    s = _random_signals(rng)
    tau_m = rng.uniform(-40, 40, 7)
    x = np.concatenate([s["theta"], s["thetadot"]])
    stepped = drive.A() @ x + drive.B() @ np.concatenate([tau_m, s["q"], s["qdot"]])

    def f(x):
        return np.concatenate([x[7:], motor_acceleration(p, tau_m, x[:7], x[7:], s["q"],
                                                         s["qdot"])])

    n = 200
    dt = H / n
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(stepped, x, rtol=1e-10, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# Resolution and stability of the joint modes at 3 kHz.


def test_joint_modes_are_resolved_and_damped(link_model, rng):
    """At several poses: every link-side joint mode has omega h < 1 (>= 6 samples per period;
    the worst is joint 7, the tool's spin), and the coupled discrete map of torque loop and
    plant step has every vibration mode strictly inside the unit circle."""
    p = make_drive()
    context = link_model.CreateDefaultContext()
    for k in range(5):
        q = Q0 + (0.0 if k == 0 else rng.uniform(-0.8, 0.8, 7))
        link_model.SetPositions(context, q)
        M = link_model.CalcMassMatrix(context)
        modes = joint_mode_frequencies(p, np.diag(M))
        assert np.all(modes["blocked"] * H < 0.05)
        assert np.all(modes["open_loop"] * H < 1.0) and np.all(modes["shaped"] * H < 1.0)
        z = np.linalg.eigvals(coupled_step_matrix(p, M, H))
        assert np.max(np.abs(z)) < 1.0 + 1e-9  # (free rigid-body motion: z = 1)
        vibration = z[np.abs(z - 1.0) > 1e-3]
        assert len(vibration) >= 14 and np.max(np.abs(vibration)) < 0.99
        s = np.log(vibration.astype(complex)) / H
        assert np.min(-s.real / np.abs(s)) > 0.05  # every mode keeps >= 5 % damping


# ---------------------------------------------------------------------------------------------
# The loop alone, link blocked.


def _blocked_step(p, command, duration):
    """The loop with the link clamped at Q0 (link_state fixed: a perfectly rigid block, the
    limit of a link against a stiff spring), starting at rest with zero torque, and a step
    in the commanded torque at t = 0. Returns t, measured torque, motor torque."""
    builder = DiagramBuilder()
    loop = builder.AddNamedSystem("torque_loop", make_torque_loop(p, H, Q0))
    measured = LogVectorOutput(loop.GetOutputPort("measured_torque"), builder, H)
    motor = LogVectorOutput(loop.GetOutputPort("motor_torque"), builder, H)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = loop.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    loop.GetInputPort("link_state").FixValue(context, np.concatenate([Q0, np.zeros(7)]))
    loop.GetInputPort("commanded_torque").FixValue(context, command)
    simulator.AdvanceTo(duration)
    root = simulator.get_context()
    return (measured.FindLog(root).sample_times(), measured.FindLog(root).data(),
            motor.FindLog(root).data())


RISE_TIME_MS = np.array([22.0, 22.0, 24.0, 24.0, 24.0, 32.0, 32.0])  # as documented


def test_blocked_link_torque_step_tracks():
    """A step of 20 % of the rated torque on all joints: rise times as documented, ~5 %
    overshoot, < 0.5 % steady-state error after 1 s, motor torque unsaturated (4x step)."""
    p = make_drive()
    step = 0.2 * LIMITS
    t, tau, tau_m = _blocked_step(p, step, 1.0)
    y = tau / step[:, None]
    for i in range(7):
        rise = t[np.argmax(y[i] >= 0.9)] - t[np.argmax(y[i] >= 0.1)]
        assert rise * 1e3 == pytest.approx(RISE_TIME_MS[i], rel=0.1), f"joint {i + 1}"
    assert np.all(y.max(axis=1) < 1.08)
    np.testing.assert_allclose(y[:, -1], 1.0, atol=0.005)
    assert np.all(np.abs(tau_m).max(axis=1) < LIMITS)
    assert np.all(np.abs(y[:, t > 0.5] - 1.0) < 0.01)  # settled and staying settled


def test_blocked_link_saturated_step_settles_at_the_limit():
    """A command of 1.5x the rated torque: the command is clipped to the limit, the motor
    torque never exceeds it, and the joint torque settles on the limit (stable under both
    saturations)."""
    p = make_drive()
    t, tau, tau_m = _blocked_step(p, 1.5 * LIMITS, 1.0)
    assert np.all(np.abs(tau_m) <= LIMITS[:, None] + 1e-9)
    np.testing.assert_allclose(tau[:, -1], LIMITS, rtol=0.005)
    assert np.all(np.abs(tau[:, t > 0.6] / LIMITS[:, None] - 1.0) < 0.01)


# ---------------------------------------------------------------------------------------------
# The whole arm, closed through the loop, against the rigid-joint mode.


class _JointPD(LeafSystem):
    """1 kHz joint PD + gravity compensation, held between ticks (discrete state)."""

    def __init__(self, kp, kd, period, initial_torque):
        super().__init__()
        self._kp, self._kd = kp, kd
        self._state = self.DeclareVectorInputPort("estimated_state", 14)
        self._desired = self.DeclareVectorInputPort("desired_state", 14)
        self._gravity = self.DeclareVectorInputPort("gravity_compensation", 7)
        torque = self.DeclareDiscreteState(initial_torque)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("actuation", torque)

    def _update(self, context, discrete_state):
        x, xd = self._state.Eval(context), self._desired.Eval(context)
        discrete_state.set_value(self._gravity.Eval(context) + self._kp * (xd[:7] - x[:7])
                                 + self._kd * (xd[7:] - x[7:]))


AMPLITUDE = 0.2  # [rad] on every joint
FREQUENCY = 0.25  # [Hz]


def _simulate_arm(torque_loop: str, duration: float, amplitude: float):
    """The arm tracking q0 + amplitude sin(2 pi f t) under the PD; `torque_loop` is 'ideal'
    (rigid joints, plant with B_theta, torque applied as commanded) or 'flexible_joint'."""
    p = make_drive()
    flexible = torque_loop == "flexible_joint"
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=H, discrete_contact_approximation="lagged"), builder)
    handles = add_arm(plant, ARM.arm, ARM.tool_model,
                      0.0 if flexible else ARM.motor_inertia_scale, scene_graph)
    plant.Finalize()
    plant.SetDefaultPositions(handles.arm, Q0)

    model, _ = make_arm_model(ARM.arm, ARM.tool_model, ARM.motor_inertia_scale)
    model_context = model.CreateDefaultContext()
    model.SetPositions(model_context, Q0)
    g0 = -model.CalcGravityGeneralizedForces(model_context)
    gravity = builder.AddSystem(InverseDynamics(
        model, InverseDynamics.InverseDynamicsMode.kGravityCompensation))

    # PD: 2 Hz, damping ratio 0.8 on the rigid joint inertia (link diagonal + B_theta) at q0.
    inertia = np.diag(model.CalcMassMatrix(model_context))
    wn = 2.0 * np.pi * 2.0
    pd = builder.AddSystem(_JointPD(inertia * wn ** 2, 2 * 0.8 * inertia * wn, 1e-3, g0))
    times = np.arange(0.0, duration + 1e-9, 0.01)
    w = 2.0 * np.pi * FREQUENCY
    desired = PiecewisePolynomial.CubicHermite(
        times, Q0[:, None] + amplitude * np.sin(w * times)[None, :] * np.ones((7, 1)),
        amplitude * w * np.cos(w * times)[None, :] * np.ones((7, 1)))
    source = builder.AddSystem(TrajectorySource(desired, output_derivative_order=1))

    state = plant.get_state_output_port(handles.arm)
    builder.Connect(state, pd.GetInputPort("estimated_state"))
    builder.Connect(state, gravity.get_input_port_estimated_state())
    builder.Connect(gravity.get_output_port_generalized_force(),
                    pd.GetInputPort("gravity_compensation"))
    builder.Connect(source.get_output_port(), pd.GetInputPort("desired_state"))
    if flexible:
        loop = builder.AddNamedSystem("torque_loop", make_torque_loop(p, H, Q0, g0))
        builder.Connect(pd.get_output_port(), loop.GetInputPort("commanded_torque"))
        builder.Connect(state, loop.GetInputPort("link_state"))
        builder.Connect(loop.GetOutputPort("link_torque"),
                        plant.get_actuation_input_port(handles.arm))
    else:
        limits = builder.AddSystem(Saturation(-LIMITS, LIMITS))
        builder.Connect(pd.get_output_port(), limits.get_input_port())
        builder.Connect(limits.get_output_port(), plant.get_actuation_input_port(handles.arm))
    logger = LogVectorOutput(state, builder, 1e-3)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    log = logger.FindLog(simulator.get_context())
    t = log.sample_times()
    q_desired = np.array([desired.value(ti).reshape(-1) for ti in t]).T
    return t, log.data(), q_desired


def test_flexible_arm_holds_its_pose():
    """Started in equilibrium (theta0 = q0 + K^-1 g(q0)), the held arm does not move."""
    t, x, _ = _simulate_arm("flexible_joint", 0.5, 0.0)
    assert np.max(np.abs(x[:7] - Q0[:, None])) < 1e-5
    assert np.max(np.abs(x[7:])) < 1e-4


@pytest.fixture(scope="module")
def tracking_runs():
    duration = 1.0 / FREQUENCY  # one period
    return {mode: _simulate_arm(mode, duration, AMPLITUDE)
            for mode in ("ideal", "flexible_joint")}


def test_flexible_arm_tracks_a_slow_sinusoid(tracking_runs):
    t, x, q_desired = tracking_runs["flexible_joint"]
    assert np.all(np.isfinite(x))
    assert np.max(np.abs(x[:7] - q_desired)) < 0.2 * AMPLITUDE
    # No joint vibration: what a 20 ms moving average removes is tiny.
    kernel = np.ones(21) / 21
    smooth = np.array([np.convolve(qi, kernel, "same") for qi in x[:7]])
    assert np.max(np.abs(x[:7] - smooth)[:, 30:-30]) < 0.005 * AMPLITUDE


def test_flexible_agrees_with_rigid_at_low_frequency(tracking_runs):
    """The rigid-joint mode (plant with B_theta, ideal torque) and the flexible mode give
    the same joint trajectories within a few percent of the motion's amplitude."""
    t_r, x_r, _ = tracking_runs["ideal"]
    t_f, x_f, _ = tracking_runs["flexible_joint"]
    assert len(t_r) == len(t_f)
    difference = np.max(np.abs(x_f[:7] - x_r[:7]), axis=1)
    assert np.all(difference < 0.04 * AMPLITUDE), difference / AMPLITUDE
