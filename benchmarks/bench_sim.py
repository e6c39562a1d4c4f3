"""CPU time of the full Sim. 1 and Exp. 3 diagrams against Drake's C++ controllers, and the
hybrid controller's tick, each measured in one run.

    python benchmarks/bench_sim.py [--duration S] [--variant NAME]

1. For each scenario (hybrid variant), the full diagram, then the anchor: the same plant
   (`add_scene`: same models, contact and time step) closed by Drake's C++
   `InverseDynamicsController` on the controllers' model plant, sampled and held at the
   controller rate (1 kHz), tracking the joint trajectory the full run recorded (so it
   presses and slides on the surface alike). Printed: CPU time (time.process_time) per
   simulated second of each and their ratio.
2. Over the recorded Exp. 3 run (every logged tick from the path start on), the median
   and 99th percentile of the shared model evaluation (RobotModel: terms and task space)
   and of the hybrid controller's update including it, on fixed inputs (perf_counter).
"""

import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource, ZeroOrderHold
from pydrake.trajectories import PiecewisePolynomial

from hfic_drake.model.arm import NUM_JOINTS, make_arm_model
from hfic_drake.runs.compare import variant_scenario
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.scenario.schema import FlexibleJoint, torque_loop_of
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.scene import add_scene

SCENARIOS = ("sim1_circle_flat", "exp3_cylinder_fast")


def cpu_per_second(simulator, duration) -> float:
    simulator.Initialize()
    start = time.process_time()
    simulator.AdvanceTo(duration)
    return (time.process_time() - start) / duration


def anchor_diagram(scenario, t, q, extra=None):
    """The scenario's plant closed by InverseDynamicsController at the controller rate,
    tracking q(t); `extra(builder, scene)` may add systems (benchmarks/bench_floor.py)."""
    builder = DiagramBuilder()
    scene = add_scene(builder, scenario)
    scene.plant.SetDefaultPositions(scene.arm.arm, q[0])
    robot = scenario.robot
    flexible = isinstance(torque_loop_of(scenario), FlexibleJoint)
    model, _ = make_arm_model(robot.arm, robot.tool_model,
                              0.0 if flexible else robot.motor_inertia_scale)
    n = NUM_JOINTS
    controller = builder.AddNamedSystem("inverse_dynamics", InverseDynamicsController(
        model, kp=np.full(n, 400.0), ki=np.zeros(n), kd=np.full(n, 40.0),
        has_reference_acceleration=False))
    period = 1.0 / scenario.controller_rate
    state_sample = builder.AddNamedSystem("state_sample", ZeroOrderHold(period, 2 * n))
    torque_hold = builder.AddNamedSystem("torque_hold", ZeroOrderHold(period, n))
    desired = builder.AddNamedSystem("desired_state", TrajectorySource(
        PiecewisePolynomial.CubicShapePreserving(t, q.T, zero_end_point_derivatives=True),
        output_derivative_order=1))
    builder.Connect(scene.plant.get_state_output_port(scene.arm.arm),
                    state_sample.get_input_port())
    builder.Connect(state_sample.get_output_port(),
                    controller.get_input_port_estimated_state())
    builder.Connect(desired.get_output_port(), controller.get_input_port_desired_state())
    builder.Connect(controller.get_output_port_control(), torque_hold.get_input_port())
    builder.Connect(torque_hold.get_output_port(),
                    scene.plant.get_actuation_input_port(scene.arm.arm))
    if extra is not None:
        extra(builder, scene)
    return builder.Build()


def tick_times(station, run_context, samples: int):
    """(model, update) per-tick wall times [s] of the station's RobotModel and controller,
    replayed alone on the logged inputs of the path phase."""
    diagram, controller = station.diagram, station.controller
    model = station.controller_half.GetSubsystemByName("robot_model")
    context = diagram.CreateDefaultContext()
    model_context = model.GetMyMutableContextFromRoot(context)
    controller_context = controller.GetMyMutableContextFromRoot(context)
    logs = {name: station.loggers[name].FindLog(run_context).data().T
            for name in ("state", "desired_motion", "desired_force", "measured_wrench")}
    t = station.loggers["state"].FindLog(run_context).sample_times()
    ticks = np.flatnonzero(t >= station.trajectory.path_start_time)[:samples]
    controller.GetInputPort("force_feedback").FixValue(controller_context, [0.0])
    controller.GetInputPort("enabled").FixValue(controller_context, [1.0])
    model_times, update_times = [], []
    for k in ticks:
        model.get_input_port().FixValue(model_context, logs["state"][k])
        controller.GetInputPort("desired_motion").FixValue(controller_context,
                                                           logs["desired_motion"][k])
        controller.GetInputPort("desired_force").FixValue(controller_context,
                                                          logs["desired_force"][k])
        controller.GetInputPort("measured_wrench").FixValue(controller_context,
                                                            logs["measured_wrench"][k])
        start = time.perf_counter()
        model.GetOutputPort("robot_terms").Eval(model_context)
        model.GetOutputPort("task_space").Eval(model_context)
        model_times.append(time.perf_counter() - start)
        model.get_input_port().FixValue(model_context, logs["state"][k])  # a fresh state
        start = time.perf_counter()
        controller.EvalUniquePeriodicDiscreteUpdate(controller_context)
        update_times.append(time.perf_counter() - start)
    return np.array(model_times), np.array(update_times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated seconds per run (default: the scenario's)")
    parser.add_argument("--variant", default="hybrid")
    parser.add_argument("--ticks", type=int, default=3000,
                        help="Exp. 3 path ticks to time (0: skip the tick timing)")
    args = parser.parse_args()
    exp3 = None
    for name in SCENARIOS:
        scenario = variant_scenario(load_scenario(diagrams_dir() / f"{name}.yaml"),
                                    args.variant)
        duration = scenario.duration if args.duration is None else args.duration
        station = build_diagram(scenario)
        simulator = Simulator(station.diagram)
        full = cpu_per_second(simulator, duration)
        context = simulator.get_context()
        log = station.loggers["state"].FindLog(context)
        t, q = log.sample_times(), log.data()[:NUM_JOINTS].T
        anchor = cpu_per_second(Simulator(anchor_diagram(scenario, t, q)), duration)
        print(f"{name} ({args.variant}), {duration:.2f} s simulated: full diagram "
              f"{full:6.3f} CPU s per simulated s (real-time factor {1 / full:.3f}); "
              f"InverseDynamicsController anchor {anchor:6.3f}; ratio {full / anchor:5.2f}")
        if name == "exp3_cylinder_fast":
            exp3 = (station, context)
    if args.ticks == 0:
        return
    station, context = exp3
    model, update = tick_times(station, context, args.ticks)
    print(f"Exp. 3 path, {len(update)} ticks: shared model evaluation median "
          f"{1e6 * np.median(model):6.1f} us, p99 {1e6 * np.percentile(model, 99):6.1f} us; "
          f"hybrid controller update (with the model) median {1e6 * np.median(update):6.1f} us,"
          f" p99 {1e6 * np.percentile(update, 99):6.1f} us")


if __name__ == "__main__":
    main()
