"""The one builder: a scenario in, a named Drake diagram out, made of two halves.

    robot_half:      actuation --> safety_monitor, [command_delay] --> torque_limits -->
                     [torque_loop] --> plant (3 kHz, compliant contact) --> joint_state_sensor,
                     contact_wrench_sensor, the force source's sensor (measured_torque, or a
                     wrist or true wrench: sensor_wrench)
    controller_half: estimated_state --> robot_model --> controller(s) --> actuation;
                     desired_motion_source, desired_force_source; measured_torque -->
                     momentum_observer (or sensor_wrench as it is) [+ force_bias] -->
                     measured_wrench of every controller
    (robot_model evaluates the controllers' model once per tick: robot_terms and task_space
     feed every controller and the momentum observer)
    (FlexibleJoint: torque_limits -> torque_loop (3 kHz flexible joints) -> plant;
     a force controller's own loop, wired by its class: HybridForceImpedance's
     controller.external_task_force -> force_pi -> force_feedback;
     a force controller with an approach: approach_controller and controller both feed
     activation_blender, whose blended torque goes to torque_limits;
     the imperfections of docs/realistic-robot.md, each only when set: command_delay before
     torque_limits, motor_actuation and friction_desired_state for the joints' Coulomb
     actuators, force_bias on the measured wrench; the controllers' model of the arm and
     their believed surface are built once, in make_plan and add_scene)

`build_halves` builds the two halves apart, each a Diagram with named ports
(`build_robot_half`, `build_controller_half`); `build_diagram` wires them directly (the
`hfic run` diagram), and drivers/ puts Drake's robot-driver messages between them (`hfic
robot`, `hfic control`). The safety monitor is the robot's: it reads the true state and the
true contact wrench, which only the robot has, as a real arm's own reflexes do.

The plant is discrete at the torque-loop period; the controller is discrete at its own rate;
every subsystem is named; visualization is added only when a Meshcat is passed.
"""

import dataclasses as dc

import numpy as np
from pydrake.geometry import MeshcatVisualizer
from pydrake.multibody.meshcat import ContactVisualizer
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import (Adder, ConstantVectorSource, DiscreteTimeDelay,
                                        LogVectorOutput, MatrixGain, PassThrough,
                                        Saturation)

from ..control.activation import ActivationBlender, ActivationSettings
from ..control.controllers import make_controller
from ..control.laws import ImpedanceSettings, stiffness_matrix
from ..control.robot_model import RobotModel
from ..model.arm import ArmDynamics, NUM_JOINTS, joint_limits
from ..model.paths import DesiredTrajectory, ForceProfile
from ..model.rigid_body_terms import reflected_inertia
from ..model.surfaces import SurfaceGeometry
from ..scenario import schema as sc
from ..systems.friction import motor_selection
from ..systems.ft_sensor import WristForceTorqueSensor
from ..systems.observer import MomentumObserverSystem
from ..systems.safety import add_safety_monitor
from ..systems.sensors import ContactWrenchSensor, SampledSensor
from ..systems.sources import DesiredForceSource, DesiredMotionSource
from ..systems.torque_loop import JointDrive, make_torque_loop
from ..systems.visualization import add_desired_visuals, contact_visualizer_params
from .kernels import load_kernels
from .plan import Plan, make_plan
from .scene import PadGeometry, Scene, add_scene


@dc.dataclass
class Station:
    """A built diagram and the handles a simulation and its analysis need."""

    scenario: sc.Scenario
    diagram: Diagram
    plant: MultibodyPlant
    controller: object
    dynamics: ArmDynamics  # the controller's model of the arm
    surface: SurfaceGeometry  # the real surface (the plant's), for the analysis
    believed_surface: SurfaceGeometry  # the constraint geometry the controllers use
    trajectory: DesiredTrajectory
    force_profile: ForceProfile
    q0: np.ndarray
    loggers: dict  # name -> VectorLogSink
    limits: dict
    pad: PadGeometry  # the tool's contact sphere, for the pad-to-surface gap
    robot_half: Diagram  # the two halves (build_halves), subsystems of `diagram`
    controller_half: Diagram

    def release(self) -> None:
        """Empties the diagram's own (hfic_drake) systems once the run is over and its logs
        are collected; the station cannot run again.

        With pydrake 1.51.1 on Python 3.11 a reference cycle through a Python LeafSystem is
        never collected (its instance dict is traversed twice, so it always looks referenced
        from outside), and DiagramBuilder.AddSystem makes one with every system: each
        diagram built, with the controllers' MultibodyPlant and Pinocchio model its systems
        hold, would stay until the process ends (docs/performance.md, "Memory"). Without
        their attributes the systems no longer reach their builder, and the next garbage
        collection frees the whole diagram."""
        _empty_systems(self.diagram)


def _empty_systems(diagram: Diagram) -> None:
    for system in diagram.GetSystems():
        if isinstance(system, Diagram):
            _empty_systems(system)
        elif type(system).__module__.startswith("hfic_drake."):
            vars(system).clear()


def _impedance_settings(gains: sc.ImpedanceGains, nullspace_joint: int,
                        q0: np.ndarray) -> ImpedanceSettings:
    joint = nullspace_joint - 1
    return ImpedanceSettings(
        K_x=stiffness_matrix(gains.translational_stiffness, gains.rotational_stiffness),
        damping_ratio=gains.damping_ratio, nullspace_joint=joint, q_v_des=float(q0[joint]),
        nullspace_stiffness=gains.nullspace_stiffness,
        nullspace_damping=gains.nullspace_damping)


@dc.dataclass
class SourcePorts:
    motion: OutputPort  # desired_motion (24)
    force: OutputPort  # desired_force (1)


def add_sources(builder: DiagramBuilder, plan: Plan) -> SourcePorts:
    """The desired TCP motion and the desired contact force, as functions of time."""
    motion = builder.AddNamedSystem("desired_motion_source",
                                    DesiredMotionSource(plan.trajectory))
    force = builder.AddNamedSystem("desired_force_source",
                                   DesiredForceSource(plan.force_profile))
    return SourcePorts(motion=motion.get_output_port(), force=force.get_output_port())


@dc.dataclass
class SensingPorts:
    state: OutputPort  # the plant's true arm state [q; qdot]
    measured_state: OutputPort  # the joint state the controllers read (sampled, noisy)
    contact_wrench: OutputPort  # the true wrench on the tool at the TCP (6)


def add_sensing(builder: DiagramBuilder, scenario: sc.Scenario, scene: Scene,
                plan: Plan) -> SensingPorts:
    """The robot's sensors: the true contact wrench and the joint state sensor."""
    plant, handles = scene.plant, scene.arm
    contact = builder.AddNamedSystem("contact_wrench_sensor", ContactWrenchSensor(
        scene.tool.index(), plant.GetCollisionGeometriesForBody(scene.tool), scene.X_BT))
    builder.Connect(plant.get_contact_results_output_port(),
                    contact.GetInputPort("contact_results"))
    builder.Connect(plant.get_body_poses_output_port(), contact.GetInputPort("body_poses"))
    state = plant.get_state_output_port(handles.arm)
    measured_state = state
    sensing = scenario.sensing
    if sensing.measurement_delay:
        sampler = builder.AddNamedSystem("joint_state_sensor", SampledSensor(
            2 * NUM_JOINTS, 1.0 / scenario.controller_rate,
            [sensing.position_noise_std] * NUM_JOINTS
            + [sensing.velocity_noise_std] * NUM_JOINTS, sensing.seed,
            initial=np.concatenate([plan.q0, np.zeros(NUM_JOINTS)])))
        builder.Connect(state, sampler.get_input_port())
        measured_state = sampler.get_output_port()
    return SensingPorts(state=state, measured_state=measured_state,
                        contact_wrench=contact.get_output_port())


def add_robot_model(builder: DiagramBuilder, scenario: sc.Scenario, scene: Scene, plan: Plan,
                    settings: ImpedanceSettings) -> RobotModel:
    """One evaluation of the controllers' model per tick, read by every controller and the
    observer (its input `estimated_state` is left to the caller)."""
    load_kernels(plan.dynamics, scene.believed, settings.nullspace_joint, plan.q0)
    return builder.AddNamedSystem("robot_model", RobotModel(
        plan.dynamics, scene.believed, settings.nullspace_joint,
        max_condition=scenario.max_jbar_condition,
        stop_on_singularity=scenario.stop_on_singularity))


@dc.dataclass
class ControlPorts:
    controller: object  # the scenario's controller system
    controllers: list  # every controller system (they all read the measured wrench)
    command: OutputPort  # the commanded torque, before the torque limits
    activation: OutputPort | None  # alpha of the activation blending (force controllers)


def add_controllers(builder: DiagramBuilder, scenario: sc.Scenario, plan: Plan,
                    settings: ImpedanceSettings, sources: SourcePorts,
                    robot_model: RobotModel) -> ControlPorts:
    """The scenario's controller; a force controller gets its force loop, and with an
    approach the approach's impedance controller and the activation blending."""
    period = 1.0 / scenario.controller_rate
    controllers = []

    def add_controller(name, spec):
        system = builder.AddNamedSystem(name, make_controller(spec, settings, period))
        for port in ("robot_terms", "task_space"):
            builder.Connect(robot_model.GetOutputPort(port), system.GetInputPort(port))
        builder.Connect(sources.motion, system.GetInputPort("desired_motion"))
        builder.Connect(sources.force, system.GetInputPort("desired_force"))
        controllers.append(system)
        return system

    c = scenario.controller
    controller = add_controller("controller", c)
    command = controller.GetOutputPort("actuation")
    if not isinstance(c, sc.FORCE_CONTROLLERS):
        return ControlPorts(controller=controller, controllers=controllers, command=command,
                       activation=None)
    select = np.zeros((1, NUM_JOINTS))
    select[0, 0] = 1.0  # F_Phi^ext, the first of (F_Phi, F_x, F_v)^ext
    measured_force = builder.AddNamedSystem("constraint_force_selector", MatrixGain(select))
    builder.Connect(controller.GetOutputPort("external_task_force"),
                    measured_force.get_input_port())
    # The controller's own force loop (the hybrid's PI of eq. (20)); its integral takes the
    # activation (conditional integration).
    integrator = controller.wire_force_loop(builder, measured_force.get_output_port(),
                                            sources.force)
    if scenario.approach is None:
        activation = builder.AddNamedSystem("full_activation",
                                            ConstantVectorSource([1.0])).get_output_port()
    else:
        # The approach's impedance controller closes contact; the blender hands over.
        approach = add_controller("approach_controller", scenario.approach.controller)
        a = scenario.approach.activation
        blender = builder.AddNamedSystem("activation_blender", ActivationBlender(
            ActivationSettings(threshold=a.threshold, dwell=a.dwell, blend_time=a.blend_time,
                               loss_threshold=a.loss_threshold, loss_timeout=a.loss_timeout),
            period=period))
        builder.Connect(measured_force.get_output_port(),
                        blender.GetInputPort("measured_force"))
        builder.Connect(approach.GetOutputPort("actuation"),
                        blender.GetInputPort("impedance_actuation"))
        builder.Connect(command, blender.GetInputPort("force_actuation"))
        # After the hand-over the approach's controller idles (and resumes on a fallback).
        builder.Connect(blender.GetOutputPort("impedance_enabled"),
                        approach.GetInputPort("enabled"))
        command = blender.GetOutputPort("actuation")
        activation = blender.GetOutputPort("activation")
    builder.Connect(activation, integrator)
    return ControlPorts(controller=controller, controllers=controllers, command=command,
                   activation=activation)


@dc.dataclass
class ActuationPorts:
    limited: OutputPort  # the commanded torque after the torque limits
    applied: OutputPort  # the plant's joint torque (the torque loop's link torque)


def add_actuation(builder: DiagramBuilder, scenario: sc.Scenario, scene: Scene, plan: Plan,
                  command: OutputPort, limits: dict) -> ActuationPorts:
    """The command delay, torque limits, then the torque loop (ideal, or the 3 kHz flexible
    joints), into the plant (with the Coulomb friction actuators fed zero)."""
    saturation = builder.AddNamedSystem("torque_limits",
                                        Saturation(-limits["torque"], limits["torque"]))
    builder.Connect(add_command_delay(builder, scenario, command, plan.g0),
                    saturation.get_input_port())
    applied = saturation.get_output_port()
    torque_loop = sc.torque_loop_of(scenario)
    if isinstance(torque_loop, sc.FlexibleJoint):
        drive = JointDrive(torque_loop.drive, scenario.robot.motor_inertia_scale)
        loop = builder.AddNamedSystem("torque_loop", make_torque_loop(
            drive, 1.0 / scenario.torque_loop_rate, plan.q0, plan.g0))
        builder.Connect(applied, loop.GetInputPort("commanded_torque"))
        builder.Connect(scene.plant.get_state_output_port(scene.arm.arm),
                        loop.GetInputPort("link_state"))
        applied = loop.GetOutputPort("link_torque")
    plant, arm = scene.plant, scene.arm.arm
    actuation = applied
    if scene.joint_friction:
        # The Coulomb actuators (friction.py): zero feed-forward, PD toward zero velocity.
        place = builder.AddNamedSystem("motor_actuation", MatrixGain(motor_selection(plant,
                                                                                     arm)))
        builder.Connect(applied, place.get_input_port())
        actuation = place.get_output_port()
        desired = plant.get_desired_state_input_port(arm)
        builder.Connect(builder.AddNamedSystem(
            "friction_desired_state", ConstantVectorSource(np.zeros(desired.size())))
            .get_output_port(), desired)
    builder.Connect(actuation, plant.get_actuation_input_port(arm))
    return ActuationPorts(limited=saturation.get_output_port(), applied=applied)


def add_command_delay(builder: DiagramBuilder, scenario: sc.Scenario, command: OutputPort,
                      g0) -> OutputPort:
    """`sensing.command_delay_ticks` controller ticks of delay on the command (Drake's
    DiscreteTimeDelay, sampled with the controller); before the first commands arrive the
    robot holds its gravity torque g0 (the delay carries command - g0, from zero)."""
    ticks = scenario.sensing.command_delay_ticks
    if ticks == 0:
        return command
    offset = builder.AddNamedSystem("command_gravity_offset", ConstantVectorSource(-g0))
    deviation = builder.AddNamedSystem("command_deviation", Adder(2, NUM_JOINTS))
    builder.Connect(command, deviation.get_input_port(0))
    builder.Connect(offset.get_output_port(), deviation.get_input_port(1))
    # Sampled at the controller's own instants, it reads the command of the tick before (a
    # first tick of delay), then holds it ticks - 1 samples more.
    delay = builder.AddNamedSystem("command_delay", DiscreteTimeDelay(
        1.0 / scenario.controller_rate, ticks - 1, NUM_JOINTS))
    builder.Connect(deviation.get_output_port(), delay.get_input_port())
    hold = builder.AddNamedSystem("command_gravity_hold", ConstantVectorSource(g0))
    delayed = builder.AddNamedSystem("delayed_command", Adder(2, NUM_JOINTS))
    builder.Connect(delay.get_output_port(), delayed.get_input_port(0))
    builder.Connect(hold.get_output_port(), delayed.get_input_port(1))
    return delayed.get_output_port()


def add_force_bias(builder: DiagramBuilder, scenario: sc.Scenario, scene: Scene, plan: Plan,
                   wrench: OutputPort) -> OutputPort:
    """`sensing.force_bias` added to the measured force along the believed surface's normal
    at the path start (a constant offset in the world frame: on a curved path the normal
    turns away from it)."""
    bias = scenario.sensing.force_bias
    if bias == 0.0:
        return wrench
    p, _ = plan.trajectory.pose(plan.trajectory.path_start_time)
    offset = builder.AddNamedSystem("force_bias", ConstantVectorSource(
        np.concatenate([np.zeros(3), bias * scene.believed.gradient(p)])))
    biased = builder.AddNamedSystem("biased_wrench", Adder(2, 6))
    builder.Connect(wrench, biased.get_input_port(0))
    builder.Connect(offset.get_output_port(), biased.get_input_port(1))
    return biased.get_output_port()


def uses_observer(scenario: sc.Scenario) -> bool:
    """Whether the controllers estimate the contact wrench from joint torques (the momentum
    observer) rather than read a wrench (the wrist sensor, or the true one)."""
    return isinstance(scenario.sensing.force_source, sc.MomentumObserver)


def add_force_sensing(builder: DiagramBuilder, scenario: sc.Scenario, scene: Scene,
                      sensing: SensingPorts, actuation: ActuationPorts, g0) -> OutputPort:
    """The robot's side of `sensing.force_source`: the joint torque the momentum observer
    reads (7), or the wrench of the wrist force-torque sensor or the true one (6)."""
    source = scenario.sensing.force_source
    config = scenario.sensing
    period = 1.0 / scenario.controller_rate
    plant, arm = scene.plant, scene.arm.arm
    if isinstance(source, sc.GroundTruth):
        return sensing.contact_wrench
    if isinstance(source, sc.WristFTSensor):
        return WristForceTorqueSensor.AddToBuilder(
            builder, plant, period, noise_std=[source.torque_noise_std] * 3
            + [source.force_noise_std] * 3, cutoff_hz=source.cutoff_hz or None,
            seed=config.seed).GetOutputPort("wrench")
    # With flexible joints the measured link torque is the plant's net actuation, averaged
    # over the step.
    flexible = isinstance(sc.torque_loop_of(scenario), sc.FlexibleJoint)
    torque = plant.get_net_actuation_output_port(arm) if flexible else actuation.limited
    if flexible and scene.joint_friction:  # the motors' entries, not the Coulomb actuators'
        motors = builder.AddNamedSystem("motor_net_actuation",
                                        MatrixGain(motor_selection(plant, arm).T))
        builder.Connect(torque, motors.get_input_port())
        torque = motors.get_output_port()
    if config.measurement_delay:
        torque_sensor = builder.AddNamedSystem("joint_torque_sensor", SampledSensor(
            NUM_JOINTS, period, [config.torque_noise_std] * NUM_JOINTS, config.seed + 1,
            initial=g0))
        builder.Connect(torque, torque_sensor.get_input_port())
        torque = torque_sensor.get_output_port()
    return torque


def add_force_estimate(builder: DiagramBuilder, scenario: sc.Scenario,
                       robot_model: RobotModel, measured: OutputPort) -> OutputPort:
    """The controllers' side of `sensing.force_source`: the momentum observer on the
    measured joint torque, or the measured wrench as it is."""
    source = scenario.sensing.force_source
    if not uses_observer(scenario):
        return measured
    # The observer is the controller's software: it reads the controller's (possibly wrong)
    # model of the links; with flexible joints the links carry no motor inertia.
    flexible = isinstance(sc.torque_loop_of(scenario), sc.FlexibleJoint)
    observer = builder.AddNamedSystem("momentum_observer", MomentumObserverSystem(
        1.0 / scenario.controller_rate, source.gain, include_coriolis=source.include_coriolis,
        torque_sampling="trapezoid" if flexible else "zoh",
        rotor_inertia=(reflected_inertia(robot_model.dynamics.plant) if flexible
                       else None)))
    builder.Connect(robot_model.GetOutputPort("robot_terms"),
                    observer.GetInputPort("robot_terms"))
    builder.Connect(measured, observer.GetInputPort("measured_torque"))
    return observer.GetOutputPort("external_wrench")


def add_loggers(builder: DiagramBuilder, log_rate: float, ports: dict) -> dict:
    """A VectorLogSink at the log rate for each named output port (None: not logged)."""
    loggers = {}
    for name, port in ports.items():
        if port is not None:
            loggers[name] = LogVectorOutput(port, builder, 1.0 / log_rate)
            loggers[name].set_name(f"log_{name}")
    return loggers


# The names of the halves' ports (docs/architecture.md, "Two halves"): the robot half's
# input is the controller's command; what it measures feeds the controller half.
MEASURED_FORCE_PORT = {True: "measured_torque", False: "sensor_wrench"}  # by uses_observer


@dc.dataclass
class Halves:
    """The robot half and the controller half of a scenario, built apart (the two processes
    of drivers/ use one each; build_diagram wires both)."""

    scenario: sc.Scenario
    robot: Diagram
    controller: Diagram
    scene: Scene
    plan: Plan
    limits: dict
    controller_system: object  # the scenario's controller LeafSystem (in `controller`)


def build_robot_half(scenario: sc.Scenario, builder: DiagramBuilder, scene: Scene, plan: Plan,
                     limits: dict, meshcat=None) -> Diagram:
    """The simulated robot: the plant with the surface, the robot's sensors and their noise
    and delays, the command delay, the torque limits and the torque loop, the friction
    actuators and the safety reflexes (`builder` already holds the scene).

    .. pydrake_system::

        name: robot_half
        input_ports:
        - actuation
        output_ports:
        - state
        - measured_state
        - measured_torque (or sensor_wrench)
        - contact_wrench
        - commanded_torque
        - applied_torque

    `actuation` is the controller's joint torque command (before the torque limits);
    `state` the true [q; qdot], `measured_state` what the joint sensors report,
    `measured_torque` the joint torque the momentum observer reads (`sensor_wrench`, the
    wrist sensor's or the true wrench, for the other force sources), `commanded_torque` the
    command after the torque limits, `applied_torque` the joints' torque into the links."""
    command = builder.AddNamedSystem("actuation_input", PassThrough(NUM_JOINTS))
    # The true contact wrench and the joint state sensor.
    sensing = add_sensing(builder, scenario, scene, plan)
    # Safety reflexes every controller tick (safety.py): the true state, the command before
    # the torque limits, the true contact wrench.
    add_safety_monitor(builder, scenario.safety, limits, 1.0 / scenario.controller_rate,
                       sensing.state, command.get_output_port(), sensing.contact_wrench)
    # Torque limits and the torque loop into the plant.
    actuation = add_actuation(builder, scenario, scene, plan, command.get_output_port(),
                              limits)
    force = add_force_sensing(builder, scenario, scene, sensing, actuation, plan.g0)
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene.scene_graph, meshcat)
        ContactVisualizer.AddToBuilder(builder, scene.plant, meshcat,
                                       contact_visualizer_params())
    builder.ExportInput(command.get_input_port(), "actuation")
    for name, port in [("state", sensing.state), ("measured_state", sensing.measured_state),
                       (MEASURED_FORCE_PORT[uses_observer(scenario)], force),
                       ("contact_wrench", sensing.contact_wrench),
                       ("commanded_torque", actuation.limited),
                       ("applied_torque", actuation.applied)]:
        builder.ExportOutput(port, name)
    diagram = builder.Build()
    diagram.set_name("robot_half")
    return diagram


def build_controller_half(scenario: sc.Scenario, scene: Scene, plan: Plan):
    """The controller: the desired motion and force, the controllers' model of the arm, the
    force estimate (the momentum observer, or the measured wrench with its bias), the
    controller with its force loop and the activation blending. Returns (diagram, the
    scenario's controller system).

    .. pydrake_system::

        name: controller_half
        input_ports:
        - estimated_state
        - measured_torque (or sensor_wrench)
        output_ports:
        - actuation
        - measured_wrench
        - desired_motion
        - desired_force
        - diagnostics
        - activation (force controllers only)

    The inputs are the robot half's `measured_state` and its force port of the same name;
    `actuation` is the joint torque command, `measured_wrench` the wrench the controllers
    see."""
    builder = DiagramBuilder()
    settings = _impedance_settings(scenario.impedance, scenario.robot.arm.nullspace_joint,
                                   plan.q0)
    sources = add_sources(builder, plan)
    robot_model = add_robot_model(builder, scenario, scene, plan, settings)
    # The controller, its force loop and the activation blending.
    control = add_controllers(builder, scenario, plan, settings, sources, robot_model)
    # The wrench the controllers see (with the force sensor's bias).
    force_input = builder.AddNamedSystem(
        "measured_force_input", PassThrough(NUM_JOINTS if uses_observer(scenario) else 6))
    wrench = add_force_bias(builder, scenario, scene, plan, add_force_estimate(
        builder, scenario, robot_model, force_input.get_output_port()))
    for system in control.controllers:
        builder.Connect(wrench, system.GetInputPort("measured_wrench"))
    builder.ExportInput(robot_model.GetInputPort("estimated_state"), "estimated_state")
    builder.ExportInput(force_input.get_input_port(),
                        MEASURED_FORCE_PORT[uses_observer(scenario)])
    for name, port in [("actuation", control.command), ("measured_wrench", wrench),
                       ("desired_motion", sources.motion), ("desired_force", sources.force),
                       ("diagnostics", control.controller.GetOutputPort("diagnostics")),
                       ("activation", control.activation)]:
        if port is not None:
            builder.ExportOutput(port, name)
    diagram = builder.Build()
    diagram.set_name("controller_half")
    return diagram, control.controller


def build_halves(scenario: sc.Scenario, meshcat=None) -> Halves:
    """The robot half and the controller half of `scenario` (with Meshcat's scene and
    contact visualizers in the robot half if given)."""
    builder = DiagramBuilder()
    # The plant with the arm, the tool and the surface, at the torque-loop period.
    scene = add_scene(builder, scenario)
    # The controllers' model of the arm and the desired motion and force (checked reachable).
    plan = make_plan(scenario, scene.believed)
    scene.plant.SetDefaultPositions(scene.arm.arm, plan.q0)
    limits = joint_limits(scene.plant)
    robot = build_robot_half(scenario, builder, scene, plan, limits, meshcat)
    controller, controller_system = build_controller_half(scenario, scene, plan)
    return Halves(scenario=scenario, robot=robot, controller=controller, scene=scene,
                  plan=plan, limits=limits, controller_system=controller_system)


def build_diagram(scenario: sc.Scenario, meshcat=None) -> Station:
    """Builds the whole diagram of `scenario`: its robot half and controller half wired
    directly; adds Meshcat visualization if given.

    The diagram is named for its controller and exports `state` (the arm's [q; qdot]),
    `actuation` (the joint torque applied to the plant), `commanded_torque`,
    `contact_wrench` (the true one) and `measured_wrench` (what the controllers see)."""
    halves = build_halves(scenario, meshcat)
    builder = DiagramBuilder()
    robot = builder.AddSystem(halves.robot)
    controller = builder.AddSystem(halves.controller)
    force = MEASURED_FORCE_PORT[uses_observer(scenario)]
    builder.Connect(controller.GetOutputPort("actuation"), robot.GetInputPort("actuation"))
    builder.Connect(robot.GetOutputPort("measured_state"),
                    controller.GetInputPort("estimated_state"))
    builder.Connect(robot.GetOutputPort(force), controller.GetInputPort(force))
    has_activation = controller.HasOutputPort("activation")
    loggers = add_loggers(builder, scenario.log_rate, {
        "state": robot.GetOutputPort("state"),
        "commanded_torque": controller.GetOutputPort("actuation"),
        "applied_torque": robot.GetOutputPort("applied_torque"),
        "contact_wrench": robot.GetOutputPort("contact_wrench"),
        "measured_wrench": controller.GetOutputPort("measured_wrench"),
        "desired_motion": controller.GetOutputPort("desired_motion"),
        "desired_force": controller.GetOutputPort("desired_force"),
        "diagnostics": controller.GetOutputPort("diagnostics"),
        "activation": controller.GetOutputPort("activation") if has_activation else None})
    if meshcat is not None:
        add_desired_visuals(builder, meshcat, halves.plan.trajectory,
                            controller.GetOutputPort("desired_motion"),
                            controller.GetOutputPort("desired_force"))
    for name, port in [("state", robot.GetOutputPort("state")),
                       ("actuation", robot.GetOutputPort("applied_torque")),
                       ("commanded_torque", controller.GetOutputPort("actuation")),
                       ("contact_wrench", robot.GetOutputPort("contact_wrench")),
                       ("measured_wrench", controller.GetOutputPort("measured_wrench"))]:
        builder.ExportOutput(port, name)
    diagram = builder.Build()
    diagram.set_name("hfic_" + type(scenario.controller).__name__)
    plan, scene = halves.plan, halves.scene
    return Station(scenario=scenario, diagram=diagram, plant=scene.plant,
                   controller=halves.controller_system, dynamics=plan.dynamics,
                   surface=scene.surface, believed_surface=scene.believed,
                   trajectory=plan.trajectory,
                   force_profile=plan.force_profile, q0=plan.q0, loggers=loggers,
                   limits=halves.limits, pad=scene.pad, robot_half=halves.robot,
                   controller_half=halves.controller)
