"""Where a tick's time goes: each Python system's callbacks over one second of the path, and
the shared model's two ports against their arithmetic alone, each measured in one run.

    python benchmarks/bench_systems.py

1. For Sim. 1 and Exp. 3 (hybrid): the CPU time per tick (time.process_time over 1 s of the
   path, 1000 ticks) and, per callback of our LeafSystems, its wall time per tick
   (perf_counter around the method; a callee evaluated inside its caller's callback counts
   in both, so the rows overlap and do not add up to the total).
2. At the first state of the Exp. 3 path: the medians of `robot_terms` and `task_space`
   evaluated through RobotModel's ports (a fresh state fixed before each), and of the same
   arithmetic called directly (ArmDynamics.evaluate, task_space.compute_task_space).
"""

import collections
import time

import numpy as np
from pydrake.systems.analysis import Simulator

from bench_floor import median_us
from hfic_drake.control import activation, controllers, force_pi, robot_model
from hfic_drake.model.arm import NUM_JOINTS
from hfic_drake.model.task_space import compute_task_space
from hfic_drake.runs.compare import variant_scenario
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.builder import build_diagram
from hfic_drake.station.preflight import load_scenario
from hfic_drake.systems import observer, safety, sensors, sources

SCENARIOS = ("sim1_circle_flat", "exp3_cylinder_fast")
WINDOW = 1.0  # [s] of the path
CALLBACKS = (  # every Python callback Drake makes into our systems on the path
    (controllers.TaskSpaceController, ("_update", "_calc_external_task_force")),
    (robot_model.RobotModel, ("_calc_terms", "_calc_task_space")),
    (sources.DesiredMotionSource, ("_calc",)),
    (sources.DesiredForceSource, ("_calc",)),
    (sensors.ContactWrenchSensor, ("_calc",)),
    (sensors.SampledSensor, ("_sample",)),
    (safety.SafetyMonitor, ("_update",)),
    (observer.MomentumObserverSystem, ("_update",)),
    (activation.ActivationBlender, ("_update", "_calc_actuation")),
    (force_pi.ForcePIController, ("_update", "_calc_feedback")),
)


def timed(totals: collections.Counter, name: str, method):
    def wrapper(self, *args):
        start = time.perf_counter()
        try:
            return method(self, *args)
        finally:
            totals[name] += time.perf_counter() - start
    return wrapper


def per_system(scenario) -> tuple[float, collections.Counter]:
    """(CPU s per tick, wall s per tick per callback) over WINDOW of the path."""
    totals = collections.Counter()
    originals = [(cls, name, getattr(cls, name)) for cls, names in CALLBACKS for name in names]
    for cls, name, method in originals:
        setattr(cls, name, timed(totals, f"{cls.__name__}.{name}", method))
    try:
        station = build_diagram(scenario)
        simulator = Simulator(station.diagram)
        simulator.Initialize()
        start = station.trajectory.path_start_time
        simulator.AdvanceTo(start)
        totals.clear()
        cpu = time.process_time()
        simulator.AdvanceTo(start + WINDOW)
        cpu = time.process_time() - cpu
    finally:
        for cls, name, method in originals:
            setattr(cls, name, method)
    ticks = WINDOW * scenario.controller_rate
    return cpu / ticks, collections.Counter({k: v / ticks for k, v in totals.items()})


def model_ports(scenario) -> dict[str, float]:
    """Medians [us] of the RobotModel ports and of their arithmetic called directly."""
    station = build_diagram(scenario)
    simulator = Simulator(station.diagram)
    simulator.AdvanceTo(station.trajectory.path_start_time)
    state = station.loggers["state"].FindLog(simulator.get_context()).data()[:, -1]
    model = station.controller_half.GetSubsystemByName("robot_model")
    context = model.CreateDefaultContext()
    port = model.get_input_port()
    # A new state before each evaluation, so that no port is a cache hit.
    port.FixValue(context, state)  # (for median_us's warm-up call)
    states = [state + 1e-9 * i for i in range(2000)]
    fix = lambda i: port.FixValue(context, states[i])  # noqa: E731
    terms_port, task_port = model.GetOutputPort("robot_terms"), model.GetOutputPort("task_space")
    q, qdot = state[:NUM_JOINTS], state[NUM_JOINTS:]
    terms = station.dynamics.evaluate(q, qdot)
    nullspace = scenario.robot.arm.nullspace_joint - 1
    return {
        "robot_terms port": median_us(lambda: terms_port.Eval(context), before=fix),
        "both ports": median_us(lambda: (terms_port.Eval(context), task_port.Eval(context)),
                                before=fix),
        "ArmDynamics.evaluate": median_us(lambda: station.dynamics.evaluate(q, qdot)),
        "compute_task_space": median_us(
            lambda: compute_task_space(terms, station.surface, nullspace,
                                       scenario.max_jbar_condition)),
    }


def main():
    for name in SCENARIOS:
        scenario = variant_scenario(load_scenario(diagrams_dir() / f"{name}.yaml"), "hybrid")
        cpu, callbacks = per_system(scenario)
        print(f"{name} (hybrid), {WINDOW:g} s of the path: CPU {1e6 * cpu:7.1f} us per tick; "
              "wall per tick of each Python callback (a callee counts inside its caller too):")
        for callback, seconds in callbacks.most_common():
            print(f"  {1e6 * seconds:7.1f} us  {callback}")
    scenario = variant_scenario(load_scenario(diagrams_dir() / "exp3_cylinder_fast.yaml"),
                                "hybrid")
    print("Exp. 3 path state, medians: " + "; ".join(
        f"{k} {v:6.1f} us" for k, v in model_ports(scenario).items()))


if __name__ == "__main__":
    main()
