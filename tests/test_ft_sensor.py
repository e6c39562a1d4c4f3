"""The wrist force/torque sensor (hfic_drake/ft_sensor.py): the compensation math against a
continuous plant, its noise and low-pass, and in closed loop on the discrete plant pressing
the table (against the contact results) and moving in free space."""

import numpy as np
import pytest
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource

from conftest import (ARM, PERIOD, Q0, TABLE_URL, WRENCH, add_driver, add_plant,
                      applied_tcp_wrench, sinusoid)
from hfic_drake.model.arm import ArmDynamics, TCP_FRAME, TOOL_BODY, make_arm_model
from hfic_drake.model.kinematics import solve_tcp_pose
from hfic_drake.scenario.resources import make_parser
from hfic_drake.systems.ft_sensor import WristForceTorqueSensor
from hfic_drake.systems.sensors import ContactWrenchSensor

P_TABLE = np.array([0.55, 0.0, 0.25])  # the table top (the scenarios' default plane)
PRESS_DEPTH = 0.009  # the PD's set-point below the surface [m]: ~10 N through the pad
PLANT_INPUTS = {
    "reaction_forces": MultibodyPlant.get_reaction_forces_output_port,
    "body_poses": MultibodyPlant.get_body_poses_output_port,
    "body_spatial_velocities": MultibodyPlant.get_body_spatial_velocities_output_port,
    "body_spatial_accelerations": MultibodyPlant.get_body_spatial_accelerations_output_port,
}


def tool_inertial_load(plant, context) -> float:
    """|m (a_Bcm - g)| of the tool: what an uncompensated sensor would read in free space."""
    tool = plant.GetBodyByName(TOOL_BODY)
    X = plant.EvalBodyPoseInWorld(context, tool)
    V = plant.EvalBodySpatialVelocityInWorld(context, tool)
    A = plant.get_body_spatial_accelerations_output_port().Eval(context)[int(tool.index())]
    r = X.rotation().matrix() @ tool.default_com()
    a = (A.translational() + np.cross(A.rotational(), r)
         + np.cross(V.rotational(), np.cross(V.rotational(), r)))
    return tool.default_mass() * np.linalg.norm(a - plant.gravity_field().gravity_vector())


# --- The sensor alone, on a continuous plant. -------------------------------------------------

@pytest.fixture(scope="module")
def continuous():
    """A continuous plant of arm + tool and a context with the arm moving and accelerating
    under an arbitrary torque and WRENCH applied at the TCP."""
    plant, _ = make_arm_model(ARM.arm, ARM.tool_model, ARM.motor_inertia_scale)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, Q0 + 0.1)
    plant.SetVelocities(context, np.array([0.8, -0.6, 0.5, 0.9, -0.7, 1.0, 1.2]))
    g = -plant.CalcGravityGeneralizedForces(context)
    plant.get_actuation_input_port().FixValue(context, g + np.array([3, -2, 1, 2, 1, -1, .5]))
    return plant, context


def fixed_sensor(plant, plant_context, applied, **options):
    """A sensor whose inputs are the plant's outputs at `plant_context` with the applied
    spatial forces `applied` (list), fixed."""
    plant.get_applied_spatial_force_input_port().FixValue(plant_context, applied)
    sensor = WristForceTorqueSensor(plant, PERIOD, **options)
    context = sensor.CreateDefaultContext()
    for name, port in PLANT_INPUTS.items():
        sensor.GetInputPort(name).FixValue(context, port(plant).Eval(plant_context))
    return sensor, context


def test_compensation_recovers_the_applied_wrench(continuous):
    """Moving, accelerating arm (all terms of Newton-Euler active): the compensated reading
    is the applied TCP wrench; without it the reaction alone is far off."""
    plant, plant_context = continuous
    sensor, context = fixed_sensor(plant, plant_context, [applied_tcp_wrench(plant, WRENCH)])
    np.testing.assert_allclose(sensor.compensated_wrench(context), WRENCH, atol=1e-9)
    # The tool's own load is large here, so the compensation is really exercised.
    assert tool_inertial_load(plant, plant_context) > 3.0
    # And nothing applied reads zero.
    sensor, context = fixed_sensor(plant, plant_context, [])
    np.testing.assert_allclose(sensor.compensated_wrench(context), np.zeros(6), atol=1e-9)


def test_reaction_force_convention(continuous):
    """Drake's F_CJc_Jc at the weld is the flange's force on the tool, in the tool frame:
    held still under gravity it is +m |g| upward in world."""
    plant, _ = continuous
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, Q0)
    plant.get_actuation_input_port().FixValue(
        context, -plant.CalcGravityGeneralizedForces(context))
    plant.get_applied_spatial_force_input_port().FixValue(context, [])
    tool = plant.GetBodyByName(TOOL_BODY)
    (weld,) = [j for j in plant.GetJointIndices()
               if plant.get_joint(j).child_body().index() == tool.index()]
    F = plant.get_reaction_forces_output_port().Eval(context)[int(weld)]
    R_WB = plant.EvalBodyPoseInWorld(context, tool).rotation().matrix()
    np.testing.assert_allclose(R_WB @ F.translational(),
                               [0, 0, tool.default_mass() * 9.81], atol=1e-9)


def test_noise_is_seeded_white_and_of_the_requested_size(continuous):
    plant, plant_context = continuous
    std = np.array([0.02, 0.02, 0.02, 0.2, 0.2, 0.2])

    def record(seed, clone=False):
        sensor, context = fixed_sensor(plant, plant_context, [], noise_std=std, seed=seed)
        if clone:
            context = context.Clone()
        simulator = Simulator(sensor, context)
        samples = []
        for k in range(1, 2001):
            simulator.AdvanceTo(k * PERIOD)
            samples.append(sensor.GetOutputPort("wrench").Eval(context).copy())
        return np.array(samples)

    a = record(7)
    np.testing.assert_array_equal(a, record(7, clone=True))  # deterministic, clone-safe
    assert not np.allclose(a, record(8))
    print(f"noise std {np.std(a, axis=0).round(4)} (asked {std})")
    np.testing.assert_allclose(np.std(a, axis=0), std, rtol=0.1)
    assert np.all(np.abs(np.mean(a, axis=0)) < 4 * std / np.sqrt(len(a)))
    lag1 = [np.corrcoef(a[1:, i], a[:-1, i])[0, 1] for i in range(6)]
    assert np.all(np.abs(lag1) < 0.1)  # white


def test_low_pass_step_response(continuous):
    """A wrench step through the first-order filter: 1 - exp(-2 pi f_c t) at the samples."""
    plant, plant_context = continuous
    cutoff = 20.0
    sensor, context = fixed_sensor(plant, plant_context, [], cutoff_hz=cutoff)
    simulator = Simulator(sensor, context)
    simulator.AdvanceTo(0.01)  # initialized on the zero reading
    np.testing.assert_allclose(sensor.GetOutputPort("wrench").Eval(context), 0.0, atol=1e-9)
    plant.get_applied_spatial_force_input_port().FixValue(
        plant_context, [applied_tcp_wrench(plant, WRENCH)])
    for name, port in PLANT_INPUTS.items():
        sensor.GetInputPort(name).FixValue(context, port(plant).Eval(plant_context))
    # AdvanceTo(t) leaves the update at t for the next step: the n samples at 0.01, ...,
    # 0.01 + (n - 1) T see the step.
    n = 8
    simulator.AdvanceTo(0.01 + (n - 0.5) * PERIOD)
    expected = (1.0 - np.exp(-2 * np.pi * cutoff * PERIOD * n)) * WRENCH
    np.testing.assert_allclose(sensor.GetOutputPort("wrench").Eval(context), expected,
                               rtol=1e-9)


# --- Closed loop on the discrete plant. -------------------------------------------------------

def test_matches_the_contact_wrench_pressing_the_table_at_rest():
    """The PD holds the TCP 9 mm below the table top: ~10 N through the pad, at rest after
    0.4 s. The F/T reading equals the plant's contact wrench (ContactWrenchSensor)."""
    model, _ = make_arm_model(ARM.arm, ARM.tool_model, ARM.motor_inertia_scale)
    dynamics = ArmDynamics(model)
    model_context = model.CreateDefaultContext()
    model.SetPositions(model_context, Q0)
    R = dynamics.tcp_pose(model_context).rotation().matrix()
    q_touch = solve_tcp_pose(dynamics, model_context, P_TABLE + [0, 0, 0.001], R, Q0)
    q_press = solve_tcp_pose(dynamics, model_context, P_TABLE - [0, 0, PRESS_DEPTH], R, q_touch)

    builder = DiagramBuilder()
    plant, scene_graph, handles = add_plant(builder)
    (table,) = make_parser(plant, scene_graph).AddModels(url=TABLE_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("table_top", table),
                     RigidTransform(P_TABLE))
    plant.Finalize()

    def geometries(instance):
        return [g for b in plant.GetBodyIndices(instance)
                for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))]

    scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeBetween(
        GeometrySet(geometries(handles.arm)),
        GeometrySet(geometries(table) + geometries(handles.tool))))
    desired = builder.AddSystem(ConstantVectorSource(np.concatenate([q_press, np.zeros(7)])))
    add_driver(builder, plant, handles, desired)
    sensor = WristForceTorqueSensor.AddToBuilder(builder, plant, PERIOD)
    tool = plant.GetBodyByName(TOOL_BODY)
    truth = builder.AddNamedSystem("contact_wrench", ContactWrenchSensor(
        tool.index(), plant.GetCollisionGeometriesForBody(tool),
        plant.GetFrameByName(TCP_FRAME).GetFixedPoseInBodyFrame()))
    builder.Connect(plant.get_contact_results_output_port(),
                    truth.GetInputPort("contact_results"))
    builder.Connect(plant.get_body_poses_output_port(), truth.GetInputPort("body_poses"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, handles.arm, q_touch)
    Simulator(diagram, context).AdvanceTo(0.4)

    measured = sensor.GetOutputPort("wrench").Eval(sensor.GetMyContextFromRoot(context))
    true = truth.GetOutputPort("wrench").Eval(truth.GetMyContextFromRoot(context))
    speed = np.abs(plant.GetVelocities(plant_context, handles.arm)).max()
    error = np.linalg.norm(measured - true) / np.linalg.norm(true)
    print(f"pressing at rest (|qdot_i| <= {speed:.1e} rad/s): true f = {true[3:].round(4)} N, "
          f"m = {true[:3].round(4)} Nm; F/T relative error {error:.2e}")
    assert speed < 1e-2  # (quasi-static: the regularized friction lets the pad creep)
    assert 8.0 < true[5] < 12.0  # the table pushes the tool up
    assert error < 0.03


def test_reads_zero_in_free_space_at_rest_and_while_accelerating():
    """Held still for 0.3 s, then a ~1 rad/s sinusoid: the tool's weight and inertia
    (|m (a - g)| ~ 4.4 N, varying while moving) are compensated."""
    builder = DiagramBuilder()
    plant, _, handles = add_plant(builder)
    plant.Finalize()
    hold, duration = 0.3, 0.8
    desired = builder.AddSystem(TrajectorySource(
        sinusoid(Q0, 0.25, 4.0, duration, hold=hold), 1))
    add_driver(builder, plant, handles, desired)
    sensor = WristForceTorqueSensor.AddToBuilder(builder, plant, PERIOD)
    log = LogVectorOutput(sensor.get_output_port(), builder, PERIOD)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, handles.arm, Q0)
    simulator = Simulator(diagram, context)
    loads = []
    for t in np.arange(hold, duration, 0.01):  # the tool's own load while it moves
        simulator.AdvanceTo(t)
        loads.append(tool_inertial_load(plant, plant_context))
    simulator.AdvanceTo(duration)

    data, t = log.FindLog(context).data().T, log.FindLog(context).sample_times()
    force = np.linalg.norm(data[:, 3:], axis=1)
    moment = np.linalg.norm(data[:, :3], axis=1)
    at_rest = (t > 0.1) & (t < hold)
    moving = t > hold
    print(f"free space: |f| at rest max {force[at_rest].max():.2e} N; moving max "
          f"{force[moving].max():.2e} N, |m| max {moment[moving].max():.2e} Nm; tool load "
          f"|m (a - g)| {min(loads):.2f} .. {max(loads):.2f} N")
    assert max(loads) - min(loads) > 0.5  # really accelerating
    assert force[at_rest].max() < 0.05
    assert force[moving].max() < 0.05
    assert moment[moving].max() < 0.005
