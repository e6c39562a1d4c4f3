"""The 3 kHz joint torque loop of a torque-controlled LWR: flexible joints and the DLR torque
controller, as a Drake Diagram placed between the 1 kHz controller and a discrete plant.

    commanded_torque --> command_limits --+
       (1 kHz ZOH)                        v
    link_state ----------------------> torque_controller --> motor_limits --> joint_drive --+
       ([q; qdot], plant)   |                ^                  (tau_m)     ([theta; thdot])|
                            |                +--------------------------------------------+
                            +----------------> torque_sensor --> link_torque (plant actuation)
                                                     ^       +-> measured_torque
                                                     +--------- joint_drive state

Each joint i is a flexible joint (Spong 1987): a motor of reflected inertia B = N^2 J_m
behind a spring K and a damper D,

    B thetadd + tau_J + tau_f = tau_m,    tau_J = K (theta - q) + D (thetad - qdot),
    tau_f = F thetad (viscous motor friction),

and the link side receives tau_J as its actuation: M(q) qdd + C qdot + g = tau_J + tau_ext.
The plant therefore carries NO rotor inertia in this mode (`add_arm(..., 0.0, ...)`): the
motor inertia lives here.

The DLR joint torque controller (Albu-Schaeffer, Ott, Hirzinger, IJRR 2007; Ott et al.,
T-RO 2008), run at the loop rate on the sampled signals:

    tau_m = B B_theta^-1 u + (I - B B_theta^-1)(tau_e + D K^-1 tau_e_dot)
            - B B_theta^-1 D_s K^-1 tau_e_dot + c F thetad,

with u the commanded torque (the controller's output, held between its ticks) and
tau_e = K (theta - q) the spring's torque, so tau_e + D K^-1 tau_e_dot = tau_J, the whole
transmitted torque. The first line is the inertia shaping of the seed: with it the motor
obeys B_theta thetadd + tau_J = u, i.e. the link feels a motor of inertia B_theta (chosen
B / 4 = the rigid-joint plant's `motor_inertia_scale` 0.25, so the two modes agree below the
joint resonances). The second line holds two optional terms, both read from the motor side:
- torque-derivative feedback D_s (the torque-derivative gain of DLR's full-state torque
  controllers): damping of the deflection rate, which makes the closed torque loop
  B_theta thetadd + (D + D_s) deflection_dot + K deflection = u well damped
  (`torque_damping_ratio`) instead of ringing at the few-% structural damping of a gear;
- friction compensation c F thetad from the motor velocity (`friction_compensation` c in
  [0, 1]). Without it the torque loop already divides the motor friction felt at the link by
  B / B_theta = 4 (the residual is (B_theta / B)(1 - c) F thetad).

The closed motor dynamics with every term:

    B_theta thetadd + tau_J + D_s (thetad - qdot) + (B_theta / B)(1 - c) F thetad = u.

Below the joint resonances theta ~ q + K^-1 tau_J, so the link feels (M + B_theta) qdd ~ u:
the rigid-joint plant with reflected inertia B_theta. What remains at low frequency is the
loop's lag, about (D + D_s) / K = 15-21 ms on the torque; in the tests a joint PD tracking a
0.25 Hz sinusoid gives joint trajectories within 2.5 % (of the amplitude) of the rigid mode.

Discretization. The loop is a digital controller: at each tick it samples (theta, thetad)
(motor encoders), [q; qdot] (the link state, which also gives the sensor's tau_J) and u,
computes tau_m, saturates it and holds it for one period (ideal signals: no noise, and
tau_e_dot = K (thetad - qdot) exactly, with no differentiation filter). Given (tau_m, q,
qdot) held, the motor's ODE is linear and is stepped exactly (zero-order-hold matrix
exponential, Drake's `DiscreteTimeApproximation`), so the motor side is unconditionally
stable. The link side is stepped by the plant with tau_J held (Drake's discrete solvers:
semi-implicit Euler without contact); that coupling is explicit and needs the link-side
joint mode sqrt(K (1/B_theta + 1/M_link)) to be resolved (omega h well below 2). With the
default parameters the worst case is joint 7, whose link is the tool spinning about its
axis (M_77 = 2.6e-4 kg m^2): about 440 Hz, omega h ~ 0.92, 7 samples per period; every
other joint has omega h < 0.23 (`joint_mode_frequencies`). `coupled_step_matrix` is the
coupled discrete map of loop and plant step: at q0 its modes are at 15.5, 15.5, 24, 60, 75,
119 and 481 Hz with damping ratios >= 0.078 (continuous-time: 15.3 ... 115 and 439 Hz, so
the discretization shifts the tool-spin mode by +9 % and the others by <= 3 %).

Saturation. Two places, both at the LWR limits by default:
- the command u (`torque_limit`): it is the joint torque the controller asks for, which the
  loop reproduces at steady state, so the limit on the demand is the joint's rated torque
  (as the rigid-joint mode saturates its applied torque);
- the motor torque tau_m (`motor_torque_limit`, link-side units N tau_motor): the actuator's
  own limit. It matters in transients, where the inertia shaping asks for B / B_theta = 4
  times a torque step (tau_m = 4 u - 3 tau_J): a small step is unaffected, a large one is
  slewed by the motor limit (and still settles, see the tests).

.. pydrake_system::

    name: torque_loop
    input_ports:
    - commanded_torque
    - link_state
    output_ports:
    - link_torque
    - measured_torque
    - motor_state
    - motor_torque

- `commanded_torque` (7): u, the desired joint torque [Nm] from the 1 kHz controller.
- `link_state` (14): [q; qdot] of the arm, from the plant's state output.
- `link_torque` (7): tau_J [Nm], to the plant's actuation input (direct feedthrough from
  `link_state`: it depends on q and qdot at the same instant).
- `measured_torque` (7): the joint torque sensors' reading, tau_J (for an observer).
- `motor_state` (14): [theta; thetad], motor positions and velocities in link-side units.
- `motor_torque` (7): tau_m after saturation, link-side units [Nm].
"""

import dataclasses as dc

import numpy as np
from pydrake.systems.analysis import DiscreteTimeApproximation
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LinearSystem, MatrixGain, Multiplexer, Saturation

from ..scenario.resources import make_parser
from ..scenario.schema import FlexibleJointParameters, NUM_JOINTS

TORQUE_LOOP_RATE = 3000.0  # [Hz] the seed's torque loop (Sec. IV)


@dc.dataclass(frozen=True)
class JointDrive:
    """The joint drives of the LWR IV+ and their torque controller, per joint A1 ... A7: the
    scenario's `FlexibleJointParameters` and the shaped motor inertia B_theta / B.

    Units are link-side throughout (motor angles and torques through the gear: theta =
    angle_motor / N, tau_m = N tau_motor), so every quantity compares directly with q, tau.

    Drive, from the arm's model file (`drive_parameters_from_model` reads it; the defaults
    are its values, and a test keeps them equal): gear ratio N = 160, rotor inertia J_m
    (1.7e-4 ... 7.2e-5 kg m^2, MODEL_FACTS), reflected motor inertia B = N^2 J_m = (4.35,
    4.35, 3.07, 3.07, 3.07, 1.84, 1.84) kg m^2.

    `inertia_scale` = B_theta / B = 0.25 (`robot.motor_inertia_scale`, which the rigid-joint
    mode uses too, so the modes agree at low frequency): the torque controller's shaped
    motor inertia B_theta = (1.09, 1.09, 0.77, 0.77, 0.77, 0.46, 0.46) kg m^2.

    `stiffness` K [Nm/rad] = (1.0e4, 1.0e4, 6.0e3, 6.0e3, 6.0e3, 2.0e3, 2.0e3). No public
    LWR IV+ number exists. The choice: about 1 degree of deflection at the rated torque on
    every joint (176 / 1e4 = 1.0 deg, 100 / 6e3 = 0.95 deg, 38 / 2e3 = 1.1 deg), the order
    usually assumed for the harmonic drive + torque sensor of DLR-type joints (~1e4 Nm/rad
    on the big joints; an estimate, not a measurement); it puts the arm's lowest joint
    resonances near 15-25 Hz, plausible for a lightweight arm. Mode frequencies (default
    pose q0 = (0, -30, 0, 90, 0, -60, 0) deg, 3 kHz loop, h = 1/3000 s):
    - torque loop, link blocked, sqrt(K / B_theta) = (95.9, 95.9, 88.4, 88.4, 88.4, 65.9,
      65.9) rad/s = (15.3, 15.3, 14.1, 14.1, 14.1, 10.5, 10.5) Hz, omega h <= 0.032;
    - link-side joint mode, open-loop motor, sqrt(K (1/B + 1/M_ii)) = (104, 91, 117, 118,
      677, 436, 2760) rad/s = (16.6, 14.5, 18.7, 18.7, 108, 69, 439) Hz, omega h = (0.035,
      0.030, 0.039, 0.039, 0.23, 0.15, 0.92);
    - the same with the shaped motor, sqrt(K (1/B_theta + 1/M_ii)) = (133, 123, 140, 141,
      682, 439, 2761) rad/s = (21, 20, 22, 22, 108, 70, 439) Hz; omega h <= 0.92 (joint 7,
      the tool's spin: see the module docstring; the explicit link coupling is stable up to
      omega h ~ 2, and `coupled_step_matrix` checks the real, coupled case).

    `damping` D [Nm s/rad] = (10, 10, 5, 5, 1, 0.5, 0.1): structural damping of gear and
    sensor, about 6 % of critical for each joint's link-side mode at the default pose
    (D / (2 sqrt(K m)), m = (1/B_theta + 1/M_ii)^-1). The wrist values are small because the
    wrist links are light; they also keep the explicit damper across the plant step mild
    (h D / M_ii <= 0.13 on joint 7).

    `motor_friction` F [Nm s/rad] = 0.5 on every joint: viscous, mid-range of the 0.2 ... 0.8
    of LWR identification results (MODEL_FACTS). `friction_compensation` c = 0: none (the
    inertia shaping alone leaves 0.125 Nm s/rad at the link); c = 1 cancels it exactly.

    `torque_damping_ratio` = 0.7: sets the torque-derivative gain D_s so that the torque
    loop against a blocked link has this damping ratio, D + D_s = 2 zeta sqrt(K B_theta)
    (D_s = (136, 136, 90, 90, 94, 42, 42) Nm s/rad). Then the blocked-link step response in
    link torque rises (10-90 %) in (22, 22, 24, 24, 24, 32, 32) ms with 4.5 % overshoot and
    no steady-state error. 0 keeps the bare inertia shaping of the seed (5 % damping:
    ringing at 10-15 Hz for ~1 s, which the whole-arm test shows as joint vibration).

    `torque_limit`, `motor_torque_limit` [Nm]: LWR IV+ limits (176, 176, 100, 100, 100, 38,
    38), on the command u and on tau_m (module docstring: why both). None disables one.
    """

    parameters: FlexibleJointParameters
    inertia_scale: float  # B_theta / B

    def __post_init__(self):
        self.parameters.check()
        if not 0.0 < self.inertia_scale <= 1.0:
            raise ValueError("JointDrive.inertia_scale (B_theta / B) must be in (0, 1]")

    # Per-joint vectors (link-side units).
    @property
    def B(self) -> np.ndarray:
        """Reflected motor inertia N^2 J_m [kg m^2]."""
        p = self.parameters
        return p.vector("gear_ratio") ** 2 * p.vector("rotor_inertia")

    @property
    def B_theta(self) -> np.ndarray:
        """The torque controller's shaped motor inertia [kg m^2]."""
        return self.inertia_scale * self.B

    @property
    def K(self) -> np.ndarray:
        return self.parameters.vector("stiffness")

    @property
    def D(self) -> np.ndarray:
        return self.parameters.vector("damping")

    @property
    def F(self) -> np.ndarray:
        return self.parameters.vector("motor_friction")

    @property
    def friction_compensation(self) -> float:
        return self.parameters.friction_compensation

    @property
    def D_s(self) -> np.ndarray:
        """Torque-derivative gain [Nm s/rad of deflection rate], from torque_damping_ratio."""
        return np.maximum(0.0, 2.0 * self.parameters.torque_damping_ratio
                          * np.sqrt(self.K * self.B_theta) - self.D)


def drive_parameters_from_model(arm_model: str, **overrides) -> FlexibleJointParameters:
    """Gear ratios, rotor inertias and effort limits read from the arm's model file (its
    `drake:gear_ratio`, `drake:rotor_inertia`, `effort`); the rest from the defaults or
    `overrides`."""
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step=0.0)
    (arm,) = make_parser(plant).AddModels(url=arm_model)
    plant.Finalize()  # (per-instance actuator lists need it)
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(arm)]
    if len(actuators) != NUM_JOINTS:
        raise ValueError(f"{arm_model}: expected {NUM_JOINTS} actuators, got {len(actuators)}")
    limits = [a.effort_limit() for a in actuators]
    values = dict(gear_ratio=[a.default_gear_ratio() for a in actuators],
                  rotor_inertia=[a.default_rotor_inertia() for a in actuators],
                  torque_limit=limits, motor_torque_limit=list(limits))
    values.update(overrides)
    return FlexibleJointParameters(**values)


# ---------------------------------------------------------------------------------------------
# The law, on numpy arrays (link-side units; every argument a 7-vector).


def link_torque_law(p: JointDrive, theta, thetadot, q, qdot) -> np.ndarray:
    """tau_J = K (theta - q) + D (thetad - qdot): the link's actuation and sensor reading."""
    return p.K * (np.asarray(theta) - q) + p.D * (np.asarray(thetadot) - qdot)


def motor_torque_law(p: JointDrive, u, theta, thetadot, q, qdot) -> np.ndarray:
    """The DLR torque controller (before saturation), from the sampled signals:
    tau_m = B B_theta^-1 (u - D_s (thetad - qdot)) + (1 - B B_theta^-1) tau_J + c F thetad."""
    ratio = p.B / p.B_theta
    tau_J = link_torque_law(p, theta, thetadot, q, qdot)
    return (ratio * (np.asarray(u) - p.D_s * (np.asarray(thetadot) - qdot))
            + (1.0 - ratio) * tau_J + p.friction_compensation * p.F * np.asarray(thetadot))


def motor_acceleration(p: JointDrive, tau_m, theta, thetadot, q, qdot):
    """The motor's ODE: thetadd = B^-1 (tau_m - tau_J - F thetad)."""
    return (np.asarray(tau_m) - link_torque_law(p, theta, thetadot, q, qdot)
            - p.F * np.asarray(thetadot)) / p.B


def initial_motor_state(p: JointDrive, q, qdot=None, link_torque=None):
    """[theta; thetad] at rest relative to the link (thetad = qdot) with the spring carrying
    `link_torque` (e.g. the gravity torque of the arm held still): theta = q + K^-1 tau_J."""
    q = np.asarray(q, dtype=float)
    qdot = np.zeros(NUM_JOINTS) if qdot is None else np.asarray(qdot, dtype=float)
    tau = np.zeros(NUM_JOINTS) if link_torque is None else np.asarray(link_torque, float)
    return np.concatenate([q + tau / p.K, qdot])


def joint_mode_frequencies(p: JointDrive, link_inertia) -> dict:
    """Per-joint mode frequencies [rad/s] for diagonal link inertias `link_inertia` (M_ii):
    `blocked` sqrt(K / B_theta) (torque loop, link clamped), `open_loop` sqrt(K (1/B + 1/M))
    (the bare mechanics) and `shaped` sqrt(K (1/B_theta + 1/M)) (link free, torque loop on)."""
    M = np.asarray(link_inertia, dtype=float)
    return dict(blocked=np.sqrt(p.K / p.B_theta),
                open_loop=np.sqrt(p.K * (1.0 / p.B + 1.0 / M)),
                shaped=np.sqrt(p.K * (1.0 / p.B_theta + 1.0 / M)))


def _linear_map(function, sizes):
    """The matrix of a function linear in its vector arguments (evaluated on unit vectors)."""
    columns = []
    for k, n in enumerate(sizes):
        for j in range(n):
            args = [np.zeros(m) for m in sizes]
            args[k][j] = 1.0
            columns.append(function(*args))
    return np.column_stack(columns)


_N = NUM_JOINTS
# Signal layouts: x = [theta; thetad] (motor state), s = [q; qdot] (link state).


def torque_sensor_gain(p: JointDrive) -> np.ndarray:
    """(7, 28): tau_J = G [x; s]."""
    return _linear_map(lambda th, thd, q, qd: link_torque_law(p, th, thd, q, qd), [_N] * 4)


def torque_controller_gain(p: JointDrive) -> np.ndarray:
    """(7, 35): tau_m = G [u; x; s]."""
    return _linear_map(lambda u, th, thd, q, qd: motor_torque_law(p, u, th, thd, q, qd),
                       [_N] * 5)


def motor_dynamics(p: JointDrive) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A (14, 14), B (14, 21)) of xdot = A x + B [tau_m; q; qdot]."""
    thetadd = _linear_map(lambda th, thd, tm, q, qd: motor_acceleration(p, tm, th, thd, q, qd),
                          [_N] * 5)
    A = np.zeros((2 * _N, 2 * _N))
    A[:_N, _N:] = np.eye(_N)
    A[_N:] = thetadd[:, :2 * _N]
    B = np.zeros((2 * _N, 3 * _N))
    B[_N:] = thetadd[:, 2 * _N:]
    return A, B


def make_joint_drive(p: JointDrive, time_step: float) -> LinearSystem:
    """The motors stepped exactly over `time_step` with [tau_m; q; qdot] held (zero-order
    hold): a discrete LinearSystem, input [tau_m; q; qdot] (21), state = output [theta;
    thetad] (14), no direct feedthrough."""
    A, B = motor_dynamics(p)
    continuous = LinearSystem(A, B, np.eye(2 * _N), np.zeros((2 * _N, 3 * _N)))
    return DiscreteTimeApproximation(continuous, time_step)


def coupled_step_matrix(p: JointDrive, mass_matrix,
                        time_step: float = 1.0 / TORQUE_LOOP_RATE) -> np.ndarray:
    """The one-step map z+ = Phi z of the torque loop closed with a link of inertia
    `mass_matrix` (7, 7) stepped as Drake's discrete plant steps it without contact
    (semi-implicit Euler: v+ = v + h M^-1 tau_J, q+ = q + h v+), for u = 0, no saturation
    and without gravity and Coriolis terms (slow next to the joint modes); z = [theta;
    thetad; q; qdot]. Its eigenvalues are the joint modes as the simulation resolves them."""
    h = time_step
    drive = make_joint_drive(p, h)
    Ad, Bd = drive.A(), drive.B()
    tau_m = torque_controller_gain(p)[:, _N:]  # (7, 28) on z (u = 0)
    tau_J = torque_sensor_gain(p)  # (7, 28) on z
    Phi = np.zeros((4 * _N, 4 * _N))
    Phi[:2 * _N, :2 * _N] = Ad
    Phi[:2 * _N] += Bd[:, :_N] @ tau_m
    Phi[:2 * _N, 2 * _N:] += Bd[:, _N:]
    velocity = np.zeros((_N, 4 * _N))
    velocity[:, 3 * _N:] = np.eye(_N)
    velocity += h * np.linalg.solve(np.asarray(mass_matrix, dtype=float), tau_J)
    Phi[3 * _N:] = velocity
    Phi[2 * _N:3 * _N, 2 * _N:3 * _N] = np.eye(_N)
    Phi[2 * _N:3 * _N] += h * velocity
    return Phi


# ---------------------------------------------------------------------------------------------
# The diagram.


def make_torque_loop(p: JointDrive, time_step: float = 1.0 / TORQUE_LOOP_RATE,
                     initial_positions=None, initial_link_torque=None) -> Diagram:
    """The torque loop (ports in the module docstring), discrete at `time_step` (the plant's
    step). Its default motor state is `initial_motor_state(p, initial_positions, 0,
    initial_link_torque)` (zero positions if None): pass the arm's initial q and its gravity
    torque g(q0) so that a still arm starts in equilibrium (see also `set_motor_state`)."""
    if time_step <= 0.0:
        raise ValueError(f"make_torque_loop: time_step must be positive, got {time_step}")
    builder = DiagramBuilder()
    drive = builder.AddNamedSystem("joint_drive", make_joint_drive(p, time_step))
    q0 = np.zeros(_N) if initial_positions is None else initial_positions
    drive.configure_default_state(initial_motor_state(p, q0, None, initial_link_torque))

    sensor_in = builder.AddNamedSystem("sensor_inputs", Multiplexer([2 * _N, 2 * _N]))
    sensor = builder.AddNamedSystem("torque_sensor", MatrixGain(torque_sensor_gain(p)))
    controller_in = builder.AddNamedSystem("controller_inputs",
                                           Multiplexer([_N, 2 * _N, 2 * _N]))
    controller = builder.AddNamedSystem("torque_controller",
                                        MatrixGain(torque_controller_gain(p)))
    drive_in = builder.AddNamedSystem("drive_inputs", Multiplexer([_N, 2 * _N]))

    if p.parameters.torque_limit is not None:
        limit = p.parameters.vector("torque_limit")
        command = builder.AddNamedSystem("command_limits", Saturation(-limit, limit))
        builder.ExportInput(command.get_input_port(), "commanded_torque")
        builder.Connect(command.get_output_port(), controller_in.get_input_port(0))
    else:
        builder.ExportInput(controller_in.get_input_port(0), "commanded_torque")

    # Fan out link_state through one exported input (connected to three consumers).
    builder.ExportInput(sensor_in.get_input_port(1), "link_state")
    builder.ConnectInput("link_state", controller_in.get_input_port(2))
    builder.ConnectInput("link_state", drive_in.get_input_port(1))

    builder.Connect(drive.get_output_port(), sensor_in.get_input_port(0))
    builder.Connect(drive.get_output_port(), controller_in.get_input_port(1))
    builder.Connect(sensor_in.get_output_port(), sensor.get_input_port())
    builder.Connect(controller_in.get_output_port(), controller.get_input_port())
    if p.parameters.motor_torque_limit is not None:
        limit = p.parameters.vector("motor_torque_limit")
        motor = builder.AddNamedSystem("motor_limits", Saturation(-limit, limit))
        builder.Connect(controller.get_output_port(), motor.get_input_port())
        motor_torque = motor.get_output_port()
    else:
        motor_torque = controller.get_output_port()
    builder.Connect(motor_torque, drive_in.get_input_port(0))
    builder.Connect(drive_in.get_output_port(), drive.get_input_port())

    builder.ExportOutput(sensor.get_output_port(), "link_torque")
    builder.ExportOutput(sensor.get_output_port(), "measured_torque")
    builder.ExportOutput(drive.get_output_port(), "motor_state")
    builder.ExportOutput(motor_torque, "motor_torque")
    diagram = builder.Build()
    diagram.set_name("torque_loop")
    return diagram


def set_motor_state(torque_loop: Diagram, root_context, motor_state) -> None:
    """Writes [theta; thetad] (e.g. `initial_motor_state(...)`) into the torque loop's part of
    `root_context` (the context of the diagram that contains `torque_loop`, or its own)."""
    drive = torque_loop.GetSubsystemByName("joint_drive")
    context = drive.GetMyMutableContextFromRoot(root_context)
    context.SetDiscreteState(np.asarray(motor_state, dtype=float))
