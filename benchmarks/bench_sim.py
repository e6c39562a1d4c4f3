"""Wall time of the default scenario against the same plant under zero torque, in one run.

    python benchmarks/bench_sim.py [SCENARIO] [--duration S]

The ratio is what the controller, the sources, the sensor and the loggers (Python systems at
1 kHz) add to the plant's own cost (3 kHz steps with hydroelastic contact). Under zero torque
the arm drops onto the surface, so both runs spend most of their time in contact.
"""

import argparse
import time

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from hfic_drake.builder import add_scene, build_diagram
from hfic_drake.resources import diagrams_dir
from hfic_drake.scenario import load_scenario


def wall_time(diagram, duration, prepare=None) -> float:
    simulator = Simulator(diagram)
    if prepare is not None:
        prepare(simulator.get_mutable_context())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=str(diagrams_dir() / "approach_flat.yaml"))
    parser.add_argument("--duration", type=float, default=None)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    duration = scenario.duration if args.duration is None else args.duration

    station = build_diagram(scenario)
    full = wall_time(station.diagram, duration)

    builder = DiagramBuilder()
    scene = add_scene(builder, scenario)
    scene.plant.SetDefaultPositions(scene.arm.arm, station.q0)
    diagram = builder.Build()

    def zero_torque(context):
        plant_context = scene.plant.GetMyMutableContextFromRoot(context)
        scene.plant.get_actuation_input_port(scene.arm.arm).FixValue(plant_context, [0.0] * 7)

    bare = wall_time(diagram, duration, zero_torque)
    print(f"scenario: {args.scenario}, simulated {duration:.3f} s")
    print(f"  full diagram (controller at {scenario.controller_rate:.0f} Hz): {full:8.3f} s wall, "
          f"real-time factor {duration / full:.3f}")
    print(f"  same plant, zero torque:          {bare:8.3f} s wall, "
          f"real-time factor {duration / bare:.3f}")
    print(f"  ratio full / zero torque:         {full / bare:8.3f}")


if __name__ == "__main__":
    main()
