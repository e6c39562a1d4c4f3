"""The `hfic` command line.

    hfic run [SCENARIO] [--scenario-text YAML] [--duration S] [--out DIR]
             [--graphviz FILE] [--json FILE]
"""

import argparse
import json
import sys
from pathlib import Path

from .metrics import summary
from .resources import diagrams_dir
from .scenario import ScenarioError, load_scenario

DEFAULT_SCENARIO = diagrams_dir() / "approach_flat.yaml"

_SUMMARY_ROWS = [
    ("controller", "controller", "{}"),
    ("duration_s", "simulated time [s]", "{:.3f}"),
    ("wall_time_s", "wall time [s]", "{:.2f}"),
    ("realtime_factor", "real-time factor", "{:.3f}"),
    ("mean_contact_force_N", "mean contact force [N]", "{:.3f}"),
    ("max_contact_force_N", "max contact force [N]", "{:.3f}"),
    ("final_contact_force_N", "final contact force [N]", "{:.3f}"),
    ("max_joint_speed_rad_s", "max joint speed [rad/s]", "{:.3f}"),
    ("max_tcp_speed_m_s", "max TCP speed [m/s]", "{:.3f}"),
    ("max_jbar_condition", "max cond(J_bar)", "{:.1f}"),
]


def format_summary(values: dict) -> str:
    width = max(len(label) for _, label, _ in _SUMMARY_ROWS)
    return "\n".join(f"  {label:<{width}}  {fmt.format(values[key])}"
                     for key, label, fmt in _SUMMARY_ROWS)


def _add_scenario_arguments(parser):
    parser.add_argument("scenario", nargs="?", default=str(DEFAULT_SCENARIO),
                        help="scenario YAML file (default: diagrams/approach_flat.yaml)")
    parser.add_argument("--scenario-text", default="",
                        help="YAML applied on top of the file, e.g. 'duration: 1.0'")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time [s] (overrides the scenario)")


def _run(args) -> int:
    # Imported here so that `hfic --help` answers without loading Drake's systems.
    from .builder import build_diagram
    from .simulation import run_station

    scenario = load_scenario(args.scenario, args.scenario_text)
    if args.duration is not None:
        if not args.duration > 0:
            raise ScenarioError(f"--duration must be positive, got {args.duration}")
        scenario.duration = args.duration
    station = build_diagram(scenario)
    if args.graphviz:
        Path(args.graphviz).write_text(station.diagram.GetGraphvizString(max_depth=2))
        print(f"wrote the diagram's Graphviz to {args.graphviz}")
    print(f"simulating {args.scenario} for {scenario.duration:.3f} s ...", flush=True)
    result = run_station(station, scenario.duration)
    values = summary(result)
    print(format_summary(values))
    out = Path(args.out)
    log = result.save(out / (Path(args.scenario).stem + ".npz"))
    print(f"wrote the log to {log}")
    if args.json:
        Path(args.json).write_text(json.dumps(values, indent=2) + "\n")
        print(f"wrote the summary to {args.json}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="hfic", description="Hybrid force-impedance control (Iskandar et al. 2023) "
        "in Drake: simulate scenarios of an LWR IV+ polishing flat and curved surfaces.")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="simulate one scenario and summarize it")
    _add_scenario_arguments(run)
    run.add_argument("--out", default="out", help="folder for the .npz log (default: out)")
    run.add_argument("--graphviz", default=None, help="write the diagram as Graphviz")
    run.add_argument("--json", default=None, help="write the summary as JSON")
    run.set_defaults(func=_run)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as e:
        print(f"hfic: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
