"""The plan: what the controllers know before the run (their model of the arm, the desired
motion and force on the believed surface, the initial joints), every path point checked
reachable."""

import dataclasses as dc

import numpy as np

from ..model.arm import ArmDynamics, make_arm_model
from ..model.kinematics import UnreachableError, solve_tcp_pose
from ..model.model_error import model_inertias
from ..model.paths import DesiredTrajectory, ForceProfile, make_path
from ..model.surfaces import SurfaceGeometry
from ..scenario import schema as sc

_REACHABILITY_SAMPLES = 24


def _plan_trajectory(scenario, dynamics, surface):
    """The desired trajectory and the initial joint angles; checks reachability first."""
    context = dynamics.plant.CreateDefaultContext()
    q_seed = np.deg2rad(scenario.robot.arm.q0_deg)
    try:
        path = make_path(scenario.path, surface, scenario.speed_scale)
    except ValueError as e:
        raise sc.UserError(str(e)) from None
    approach = scenario.approach
    if approach is None:
        trajectory = DesiredTrajectory(surface, path,
                                       path_start_time=sc.path_start_time(scenario))
    else:
        dynamics.plant.SetPositions(context, q_seed)
        X = dynamics.tcp_pose(context)
        trajectory = DesiredTrajectory(
            surface, path, path_start_time=sc.path_start_time(scenario),
            depth=approach.depth, X_start=(X.translation(), X.rotation().matrix()),
            approach_duration=approach.duration)
    # Every sampled point of the path must be reachable: a clear error before simulating.
    q = q_seed
    times = np.linspace(trajectory.path_start_time, trajectory.end_time, _REACHABILITY_SAMPLES)
    for i, t in enumerate(times):
        p, R = trajectory.pose(t)
        try:
            q = solve_tcp_pose(dynamics, context, p, R, q)
        except (UnreachableError, FloatingPointError) as e:  # (an orientation error of pi)
            seed = "robot.arm.q0_deg" if i == 0 else "the previous path point's"
            raise sc.UserError(
                f"'path' at t = {t:.3f} s: {e}, seeded from {seed} configuration; move "
                "'surface.X_WS' or the path, or change 'robot.arm.q0_deg'") from None
        if i == 0:
            q_start = q
    q0 = q_start if approach is None else q_seed
    # F_des rises from t = 0: with an approach the force controller's torque only counts
    # once the activation hands over, and then it already asks for F_des.
    force = ForceProfile(scenario.desired_force, 0.0, trajectory.path_start_time)
    return trajectory, force, q0


@dc.dataclass
class Plan:
    """What the controllers know before the run: their model of the arm, the desired motion
    and force, and the initial joint angles (with the gravity torque that holds them)."""

    dynamics: ArmDynamics
    trajectory: DesiredTrajectory
    force_profile: ForceProfile
    q0: np.ndarray
    g0: np.ndarray  # [Nm] the true gravity torque at q0


def make_plan(scenario: sc.Scenario, surface: SurfaceGeometry) -> Plan:
    """The controllers' model of the arm and the plan on `surface` (the believed one;
    reachability checked)."""
    robot = scenario.robot
    model_plant, handles = make_arm_model(robot.arm, robot.tool_model,
                                          robot.motor_inertia_scale)
    dynamics = ArmDynamics(model_plant, model_inertias(model_plant, handles,
                                                       scenario.controller_model))
    trajectory, force_profile, q0 = _plan_trajectory(scenario, dynamics, surface)
    # The true gravity torque at q0: the model plant's default context has the true links
    # and tool (only the controllers' contexts carry controller_model's inertias).
    context = model_plant.CreateDefaultContext()
    model_plant.SetPositions(context, q0)
    g0 = -model_plant.CalcGravityGeneralizedForces(context)
    return Plan(dynamics=dynamics, trajectory=trajectory, force_profile=force_profile, q0=q0,
                g0=g0)


