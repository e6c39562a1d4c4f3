"""The `hfic` command line.

    hfic run [SCENARIO] [--scenario-text YAML] [--duration S] [--out DIR]
             [--graphviz FILE] [--json FILE] [--meshcat [--meshcat-port P]] [--html FILE]
    hfic compare SCENARIO [--scenario-text YAML] [--duration S] [--variants A,B]
             [--out DIR] [--json FILE] [--html DIR] [--workers N | --scheduler ADDRESS]
    hfic speed-limit SCENARIO [--scenario-text YAML] [--variants A,B] [--scales S1,S2,...]
             [--ratio FASTER,SLOWER] [--out DIR] [--json FILE] [--workers N | --scheduler ADDRESS]
    hfic sweep SWEEP_FILE [--out DIR] [--duration S] [--run-timeout S] [--resume]
             [--best METRIC [--maximize] [--valid-only]] [--workers N | --scheduler ADDRESS]
    hfic sweep plot DIR [--x PATH [--y PATH] --metric NAME] [--pareto METRIC METRIC]
             [--maximize]
"""

import argparse
import contextlib
import json
import signal
import sys
import threading
from pathlib import Path

from .metrics import ENVELOPE_MARK, summary
from .resources import diagrams_dir
from .executor import Interrupted
from .robot_model import SingularityError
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


COMPARISON_ROWS = [
    ("force_rms_error_N", "force RMS error [N]", "{:.4f}"),
    ("force_max_error_N", "force max error [N]", "{:.4f}"),
    ("force_mean_error_N", "force mean error [N]", "{:+.4f}"),
    ("min_force_N", "min force [N]", "{:.3f}"),
    ("contact_loss_count", "contact-loss phases", "{:d}"),
    ("contact_loss_time_s", "contact-loss time [s]", "{:.3f}"),
    ("lift_off_count", "lift-offs (gap > 1 mm)", "{:d}"),
    ("max_lift_off_m", "max pad gap [m]", "{:.4f}"),
    ("reimpact_count", "re-impacts", "{:d}"),
    ("max_reimpact_force_N", "max re-impact force [N]", "{:.3f}"),
    ("activation_fallback_count", "activation fallbacks", "{:d}"),
    ("max_penetration_m", "max pad compression [m]", "{:.4f}"),
    ("tracking_rms_error_m", "tracking RMS error [m]", "{:.4f}"),
    ("tracking_max_error_m", "tracking max error [m]", "{:.4f}"),
    ("peak_tcp_speed_m_s", "peak TCP speed [m/s]", "{:.3f}"),
    ("peak_tcp_angular_speed_rad_s", "peak TCP angular speed [rad/s]", "{:.3f}"),
    ("peak_joint_speed_norm_rad_s", "peak ||qdot|| [rad/s]", "{:.3f}"),
    ("torque_saturation_time_s", "torque saturation [s]", "{:.3f}"),
    ("velocity_saturation_time_s", "velocity saturation [s]", "{:.3f}"),
]


def format_comparison(table: dict[str, dict]) -> str:
    """Rows: metrics; columns: variants. A run that left the robot's envelope (joint speed
    or torque at its limit) is marked in its column header and named below the table."""
    flagged = {n: m["envelope_violation"] for n, m in table.items() if m["envelope_violation"]}
    names = [f"{n} {ENVELOPE_MARK}" if n in flagged else n for n in table]
    width = max(len(label) for _, label, _ in COMPARISON_ROWS)
    col = max(12, *(len(n) for n in names))
    lines = [f"  {'':<{width}}  " + "  ".join(f"{n:>{col}}" for n in names)]
    for key, label, fmt in COMPARISON_ROWS:
        lines.append(f"  {label:<{width}}  " + "  ".join(
            f"{fmt.format(m[key]):>{col}}" for m in table.values()))
    lines += [f"  {ENVELOPE_MARK} {n}: left the robot's envelope ({why}); not a valid run"
              for n, why in flagged.items()]
    return "\n".join(lines)


def _load(args):
    scenario = load_scenario(args.scenario, args.scenario_text)
    if getattr(args, "duration", None) is not None:
        if not args.duration > 0:
            raise ScenarioError(f"--duration must be positive, got {args.duration}")
        scenario.duration = args.duration
    return scenario


def _variants(args, scenario):
    if not args.variants:
        return list(scenario.variants)
    names = [n.strip() for n in args.variants.split(",") if n.strip()]
    unknown = [n for n in names if n not in scenario.variants]
    if unknown:
        raise ScenarioError(f"--variants: unknown {unknown}; the scenario has: "
                            + ", ".join(scenario.variants))
    return names


def _compare(args) -> int:
    from .compare import compare
    from .figures import scenario_figure

    scenario = _load(args)
    names = _variants(args, scenario)
    with _parallel(args, in_process=bool(args.html)) as (client, stop):  # Meshcat: here
        runs = compare(scenario, names, html_dir=args.html, client=client, stop=stop)
    table = {name: metrics for name, (_, metrics) in runs.items()}
    stem = Path(args.scenario).stem
    print(f"{stem}: path phase {runs[names[0]][0].path_start_time:.3f} ... "
          f"{runs[names[0]][0].path_end_time:.3f} s")
    print(format_comparison(table))
    figure = scenario_figure({n: r for n, (r, _) in runs.items()}, scenario, stem,
                             Path(args.out) / f"{stem}_compare.png")
    print(f"wrote the figure to {figure}")
    if args.json:
        Path(args.json).write_text(json.dumps(table, indent=2) + "\n")
        print(f"wrote the table to {args.json}")
    return 0


def _scales(text: str) -> list[float]:
    try:
        scales = sorted({float(x) for x in text.split(",") if x.strip()})
    except ValueError:
        raise ScenarioError(f"--scales: comma-separated numbers expected, got {text!r}") \
            from None
    if not scales or not all(0.0 < x <= 10.0 for x in scales):
        raise ScenarioError(f"--scales: one or more speed scales in (0, 10], got {text!r}")
    return scales


def _speed_limit(args) -> int:
    from .compare import speed_curves
    from .figures import speed_curves_figure
    from .speed_study import curves_as_dict, format_speed_curves

    scenario = _load(args)
    names = _variants(args, scenario)
    scales = _scales(args.scales)
    faster, _, slower = args.ratio.partition(",")
    with _parallel(args) as (client, stop):
        curves = speed_curves(scenario, names, scales, client=client, stop=stop)
    print(format_speed_curves(curves))
    out = curves_as_dict(curves, faster, slower)
    if "ratio" in out:
        print(f"joint-speed ratio {faster} / {slower}: {out['ratio']['text']}")
    stem = Path(args.scenario).stem
    figure = speed_curves_figure(curves, f"{stem}: speed curves",
                                 Path(args.out) / f"{stem}_speed_curves.png")
    print(f"wrote the figure to {figure}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote the curves to {args.json}")
    return 0


@contextlib.contextmanager
def _parallel(args, in_process: bool = False):
    """(Dask client, stop event), or (None, None) with `--workers 0` or `in_process`: then
    the runs are made in this process, and Ctrl-C is Python's KeyboardInterrupt. On Dask,
    SIGINT and SIGTERM end the runs in flight (Interrupted, exit code 130)."""
    from .executor import dask_client, stop_on_signals

    if args.workers is not None and args.workers < 0:
        raise ScenarioError(f"--workers must be 0 (this process) or more, got {args.workers}")
    if in_process or (args.workers == 0 and not args.scheduler):
        yield None, None
        return
    with stop_on_signals() as stop, dask_client(args.workers, args.scheduler) as client:
        yield client, stop


def _add_executor_arguments(parser, in_process: bool = True):
    parser.add_argument(
        "--workers", type=int, default=None,
        help="Dask LocalCluster of N single-threaded worker processes (default: the number "
        "of cores)" + ("; 0: run in this process, one run at a time" if in_process else ""))
    parser.add_argument("--scheduler", default=None,
                        help="address of a running Dask scheduler (e.g. tcp://host:8786) to "
                        "run on instead of a LocalCluster")


def _sweep(args) -> int:
    if args.paths[0] == "plot":
        return _sweep_plot(args)
    from .sweep import VALIDITY_METRICS, SweepResult, best_points, load_sweep, run_sweep

    if len(args.paths) != 1:
        raise ScenarioError("hfic sweep takes one sweep file (or: hfic sweep plot DIR)")
    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers must be at least 1, got {args.workers}")
    if args.run_timeout is not None and not args.run_timeout > 0:
        raise ScenarioError(f"--run-timeout must be positive, got {args.run_timeout}")
    if args.duration is not None and not args.duration > 0:
        raise ScenarioError(f"--duration must be positive, got {args.duration}")
    sweep = load_sweep(args.paths[0], args.duration)  # every point checked before any run
    if args.best not in sweep.metrics:
        raise ScenarioError(f"--best: '{args.best}' is not among the sweep's metrics: "
                            + ", ".join(sweep.metrics))
    missing = [m for m in VALIDITY_METRICS if m not in sweep.metrics]
    if args.valid_only and missing:
        raise ScenarioError(f"--valid-only needs the sweep's metrics to include {missing}")
    out = Path(args.out) if args.out else Path("out") / "sweeps" / Path(args.paths[0]).stem
    if args.resume and not (out / "runs").is_dir():
        raise ScenarioError(f"--resume: {out} holds no runs to resume")
    variants = list(dict.fromkeys(p.variant for p in sweep.points))
    print(f"{args.paths[0]}: {len(sweep.points)} runs ({len(variants)} variants x "
          f"{len(sweep.points) // len(variants)} points) into {out}", flush=True)
    try:
        with _parallel(args) as (client, stop):
            status = run_sweep(sweep, out, client, args.run_timeout, stop)
            if status.interrupted:
                raise Interrupted()
    except Interrupted:
        done = len(SweepResult.load(out)) if (out / "sweep.json").is_file() else 0
        print(f"interrupted: {done} of {len(sweep.points)} runs are saved in {out}; run the "
              "same command again to resume", file=sys.stderr)
        return 130
    frame = SweepResult.load(out)
    counts = frame["status"].value_counts()
    print(f"{len(frame)} runs in {out}/results.csv ({status.ran} run now, {status.skipped} "
          "already done): " + ", ".join(f"{counts.get(s, 0)} {s}" for s in
                                        ("ok", "error", "timeout")))
    for _, row in frame[frame["status"] != "ok"].iterrows():
        print(f"  {row['status']} {row['variant']} "
              + ", ".join(f"{p}={row[p]:g}" for p in sweep.parameters) + f": {row['error']}")
    best = best_points(frame, args.best, args.maximize, args.valid_only)
    among = " among the valid runs" if args.valid_only else ""
    if best.empty:
        print(f"no ok run{among} to rank by {args.best}")
        return 0
    print(f"best point per variant by {args.best} ({'highest' if args.maximize else 'lowest'})"
          f"{among}:")
    shown = ["variant", *sweep.parameters,
             *dict.fromkeys([args.best, "force_rms_error_N", "contact_loss_count",
                             "peak_joint_speed_norm_rad_s"]).keys()]
    shown = [c for c in shown if c in frame.columns]
    print(best[shown].to_string(index=False))
    return 0


def _sweep_plot(args) -> int:
    from . import sweep_figures
    from .sweep import SweepResult

    if len(args.paths) != 2:
        raise ScenarioError("usage: hfic sweep plot DIR [--x PATH [--y PATH] --metric NAME] "
                            "[--pareto METRIC METRIC]")
    folder = Path(args.paths[1])
    frame = SweepResult.load(folder)
    parameters, metrics = frame.attrs["parameters"], frame.attrs["metrics"]
    if args.x is None and args.pareto is None:
        raise ScenarioError("hfic sweep plot: give --x (and --y) with --metric, or "
                            "--pareto METRIC METRIC")
    for option, value, allowed in (("--x", args.x, parameters), ("--y", args.y, parameters),
                                   ("--metric", args.metric, metrics),
                                   *(("--pareto", m, metrics) for m in args.pareto or ())):
        if value is not None and value not in allowed:
            raise ScenarioError(f"{option}: '{value}' is not in {folder}'s table; allowed: "
                                + ", ".join(allowed))
    written = []
    if args.x is not None:
        stem = folder / f"plot_{args.metric}_{args.x}"
        if args.y is not None:
            written.append(sweep_figures.heatmap(frame, args.x, args.y, args.metric,
                                                 f"{stem}_{args.y}.png"))
        else:
            others = [p for p in parameters if p != args.x and frame[p].nunique() > 1]
            written.append(sweep_figures.lines(frame, args.x, args.metric, f"{stem}.png",
                                               others))
    if args.pareto is not None:
        a, b = args.pareto
        written.append(sweep_figures.pareto(frame, a, b, folder / f"pareto_{a}_{b}.png",
                                            maximize=(a, b) if args.maximize else ()))
    for path in written:
        print(f"wrote {path}")
    return 0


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

    from . import visualization

    scenario = _load(args)
    meshcat = (visualization.start_meshcat(port=args.meshcat_port)
               if args.meshcat or args.html else None)
    station = build_diagram(scenario, meshcat=meshcat)
    if args.graphviz:
        Path(args.graphviz).write_text(station.diagram.GetGraphvizString(max_depth=2))
        print(f"wrote the diagram's Graphviz to {args.graphviz}")
    print(f"simulating {args.scenario} for {scenario.duration:.3f} s ...", flush=True)
    hook = None if meshcat is None else visualization.recording_hook(
        meshcat, set_visualizations_while_recording=args.meshcat)
    result = run_station(station, scenario.duration, before_run=hook)
    if args.html:
        size = visualization.record_to_html(meshcat, args.html)
        print(f"wrote the playback page to {args.html} ({size / 1e6:.2f} MB)")
    elif meshcat is not None:
        visualization.publish_recording(meshcat)
    values = summary(result)
    print(format_summary(values))
    out = Path(args.out)
    log = result.save(out / (Path(args.scenario).stem + ".npz"))
    print(f"wrote the log to {log}")
    if args.json:
        Path(args.json).write_text(json.dumps(values, indent=2) + "\n")
        print(f"wrote the summary to {args.json}")
    if args.meshcat:
        stop = threading.Event()
        # An explicit handler: the default one may have been replaced by a native library.
        signal.signal(signal.SIGINT, lambda *_: stop.set())
        print(f"Meshcat keeps serving the run at {meshcat.web_url()} (Ctrl-C to stop)",
              flush=True)
        while not stop.wait(0.2):
            pass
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
    run.add_argument("--meshcat", action="store_true",
                     help="serve the live view in Meshcat (localhost); keeps serving after the "
                     "run until Ctrl-C")
    run.add_argument("--meshcat-port", type=int, default=None,
                     help="Meshcat port (default: the first free one from 7000)")
    run.add_argument("--html", default=None,
                     help="record the run and write it as a standalone page")
    run.set_defaults(func=_run)
    comp = commands.add_parser("compare", help="run the scenario's controller variants side by "
                               "side: table and figure")
    _add_scenario_arguments(comp)
    comp.add_argument("--variants", default="", help="comma-separated subset of the variants")
    comp.add_argument("--out", default="out", help="folder of the figure (default: out)")
    comp.add_argument("--json", default=None, help="write the table as JSON")
    comp.add_argument("--html", default=None,
                      help="record each variant and write DIR/<variant>.html pages")
    _add_executor_arguments(comp)
    comp.set_defaults(func=_compare)
    speed = commands.add_parser(
        "speed-limit", help="run the variants on a grid of speed scales: speed curves with "
        "the contact-loss and the actuator-limit onset of each")
    _add_scenario_arguments(speed)
    speed.add_argument("--variants", default="", help="comma-separated subset of the variants")
    speed.add_argument("--scales", default="0.5,0.75,1.0,1.25,1.5",
                       help="comma-separated speed scales (default: 0.5,0.75,1.0,1.25,1.5)")
    speed.add_argument("--ratio", default="hybrid,conventional",
                       help="FASTER,SLOWER: the variants whose joint-speed ratio is reported "
                       "(default: hybrid,conventional)")
    speed.add_argument("--out", default="out", help="folder of the figure (default: out)")
    speed.add_argument("--json", default=None, help="write the curves as JSON")
    _add_executor_arguments(speed)
    speed.set_defaults(func=_speed_limit)
    sweep = commands.add_parser(
        "sweep", help="run a sweep file's parameter grid on Dask (resumable), or plot its "
        "table: hfic sweep plot DIR ...")
    sweep.add_argument("paths", nargs="+", metavar="SWEEP_FILE | plot DIR",
                       help="a sweep file (diagrams/sweeps/*.yaml), or 'plot' and a result "
                       "folder")
    sweep.add_argument("--out", default=None,
                       help="result folder (default: out/sweeps/<sweep file name>)")
    sweep.add_argument("--duration", type=float, default=None,
                       help="simulated time [s] of every run (overrides the sweep file)")
    sweep.add_argument("--run-timeout", type=float, default=None,
                       help="wall time [s] after which a run becomes a 'timeout' row")
    sweep.add_argument("--resume", action="store_true",
                       help="require the folder's earlier runs (rerunning always skips them)")
    sweep.add_argument("--best", default="force_rms_error_N",
                       help="metric ranking the best point per variant")
    sweep.add_argument("--valid-only", action="store_true",
                       help="rank only runs with no contact-loss phase inside the robot's "
                       "envelope")
    sweep.add_argument("--maximize", action="store_true",
                       help="higher --best is better (plot: the Pareto front maximizes)")
    _add_executor_arguments(sweep, in_process=False)
    sweep.add_argument("--x", default=None, help="plot: parameter (dotted path) on the x axis")
    sweep.add_argument("--y", default=None, help="plot: second parameter: a heatmap")
    sweep.add_argument("--metric", default="force_rms_error_N",
                       help="plot: the metric drawn against --x (and --y)")
    sweep.add_argument("--pareto", nargs=2, default=None, metavar="METRIC",
                       help="plot: scatter of two metrics with the Pareto front (lower is "
                       "better, or higher with --maximize)")
    sweep.set_defaults(func=_sweep)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as e:
        print(f"hfic: error: {e}", file=sys.stderr)
        return 2
    except (SingularityError, FloatingPointError) as e:  # numerical faults of a run
        print(f"hfic: the simulation stopped: {e}", file=sys.stderr)
        return 1
    except ConnectionError as e:  # --scheduler unreachable
        print(f"hfic: error: {e}", file=sys.stderr)
        return 2
    except Interrupted:  # SIGINT / SIGTERM during parallel runs of compare, speed-limit
        print("hfic: interrupted; the runs in flight were stopped", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
