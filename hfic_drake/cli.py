"""The `hfic` command line.

    hfic run [SCENARIO] [--scenario-text YAML] [--duration S] [--out DIR] [--strict]
             [--graphviz FILE] [--json FILE] [--meshcat [--meshcat-port P]] [--html FILE]
    hfic compare [SCENARIO] [--scenario-text YAML] [--duration S] [--variants A,B]
             [--out DIR] [--json FILE] [--html DIR] [--save-logs] [--strict]
             [--workers N | --scheduler ADDRESS]
    hfic speed-limit [SCENARIO] [--scenario-text YAML] [--variants A,B] [--scales S1,S2,...]
             [--ratio FASTER,SLOWER] [--out DIR] [--json FILE]
             [--workers N | --scheduler ADDRESS]
    hfic check [SCENARIO] [--scenario-text YAML] [--duration S] [--variant NAME] [--print]
    hfic plot LOG... [--labels A,B] [--out DIR] [--html DIR]
    hfic sweep SWEEP_FILE [--out DIR] [--duration S] [--run-timeout S] [--resume]
             [--best METRIC [--maximize]] [--all-runs] [--workers N | --scheduler ADDRESS]
    hfic sweep plot DIR [--x PATH [--y PATH] --metric NAME] [--pareto METRIC METRIC]
             [--maximize] [--all-runs]
    hfic list
    hfic schema [--arm lwr4plus|panda] [--markdown]
    hfic reproduce [--tune] [--run [--only NAMES]] [--budget] [--robustness] [--workers N]
             [--check]
    hfic robot SCENARIO [--lcm URL] [--lockstep] [--out DIR] [--json FILE] ...  (drivers/)
    hfic control SCENARIO [--lcm URL] [--lockstep] [--out DIR] [--json FILE] ...
    hfic --version

SCENARIO (and SWEEP_FILE) is a file, or a shipped one's name from any folder (`hfic list`).

Outputs (docs/cli.md, "Where results go"): the names hfic chooses carry a short hash of the
effective scenario (`out/<scenario>_<controller>_<hash>.npz`), so different runs never share
a file; no command replaces an existing file unless given --overwrite (checked before any
simulation); a sweep's folder is the sweep's own, and the identical sweep resumes in it.

Exit codes: 0 done; 1 a numerical fault stopped the simulation; 2 a user error (scenario,
flags, output paths), found before any simulation; 3 a safety limit (safety.on_limit: stop,
or any violation with --strict); 130 interrupted (SIGINT, SIGTERM), the partial log kept;
`hfic robot` and `hfic control` add 4 (the other process is gone) and 5 (a protocol fault),
drivers/__init__.py.
"""

import argparse
import contextlib
import json
import os
import re
import sys
import threading
import time
from pathlib import Path

from .analysis.metrics import summary
from .analysis.report import format_comparison, format_summary
from .control.robot_model import SingularityError
from .runs.executor import TasksInterrupted
from .scenario.loader import dump_scenario
from .scenario.resources import diagrams_dir, resolve_file
from .scenario.schema import (DURATION_RANGE, NAMED_ARMS, SPEED_SCALE_RANGE, ArmFromFile,
                              UserError, range_error)
from .station import interrupts
from .station.preflight import load_scenario
from .station.results import StopKind, scenario_hash
from .station.simulation import Interrupted

EXIT_NUMERICAL_FAULT, EXIT_USER_ERROR, EXIT_SAFETY, EXIT_INTERRUPTED = 1, 2, 3, 130
_SHOWN_VIOLATIONS = 20  # lines of the warning block; --json has them all

DEFAULT_SCENARIO = diagrams_dir() / "approach_flat.yaml"

@contextlib.contextmanager
def _noted(message: str, after: float = 1.0):
    """Prints `message` on stderr if the block is still running after `after` seconds (or
    has not yet called the cancel function it is given)."""
    timer = threading.Timer(after, lambda: print(f"{message} ...", file=sys.stderr,
                                                 flush=True))
    timer.daemon = True
    timer.start()
    try:
        yield timer.cancel
    finally:
        timer.cancel()


def _compile_note(where: str = "") -> float | None:
    """Says on stderr, before the first build after an install or an update, that the
    control laws are compiled now, once (numba; station/kernels.py); returns when that
    began, or None when they are cached and nothing was said."""
    from .station.kernels import kernels_cached

    if kernels_cached():
        return None
    print(f"compiling the control laws{where} (numba, once after an install or an update: "
          "later runs load them from its cache; about a minute on a free core) ...",
          file=sys.stderr, flush=True)
    return time.perf_counter()


def _compiled(since: float | None) -> None:
    if since is not None:
        print(f"compiled the control laws in {time.perf_counter() - since:.0f} s",
              file=sys.stderr, flush=True)


def _check_flag(flag: str, value, low, high, low_open=False) -> None:
    error = range_error(flag, value, low, high, low_open)
    if error:
        raise UserError(error.replace(f"'{flag}'", flag, 1))


def _check_output(flag: str, value, folder: bool = False, overwrite: bool = False) -> None:
    """An output path given by `flag` can be written: a folder (created if missing) or a
    file whose missing parent folders are created, and that does not exist unless
    `overwrite`; checked before any simulation."""
    if value is None:
        return
    path = Path(value)
    if not folder and path.exists() and not overwrite:
        raise UserError(f"{flag} {value}: the file exists (hfic replaces no result); "
                            "give another name, or --overwrite")
    if folder and path.exists() and not path.is_dir():
        raise UserError(f"{flag} {value}: exists and is not a folder; give a folder")
    if not folder and path.is_dir():
        raise UserError(f"{flag} {value}: is a folder; give a file name")
    if not folder and path.exists() and not os.access(path, os.W_OK):
        raise UserError(f"{flag} {value}: the file exists and is not writable")
    ancestor = path if folder else path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise UserError(f"{flag} {value}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise UserError(f"{flag} {value}: cannot write in {ancestor}")


def _write(path, text: str) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def _load(args):
    outputs = [("--out", args.out, True), ("--json", args.json, False),
               ("--graphviz", getattr(args, "graphviz", None), False),
               ("--html", getattr(args, "html", None),
                args.command == "compare")]
    for flag, value, folder in outputs:
        _check_output(flag, value, folder, args.overwrite)
    if getattr(args, "meshcat_port", None) is not None:
        _check_flag("--meshcat-port", args.meshcat_port, 0, 65535)
    if getattr(args, "duration", None) is not None:
        _check_flag("--duration", args.duration, *DURATION_RANGE, True)
    path = _scenario_file(args.scenario)
    with _noted(f"loading and checking {args.scenario}"):
        scenario = load_scenario(path, args.scenario_text)
    if getattr(args, "duration", None) is not None:
        scenario.duration = args.duration
    return scenario


def _scenario_file(name: str, kind: str = "scenario") -> Path:
    """The file a SCENARIO (or SWEEP_FILE) argument means: a file of that name, else the
    shipped one it names (`hfic list`)."""
    path = resolve_file(name, kind)
    if not path.exists():
        raise UserError(f"{name}: no such {kind} file, nor a shipped {kind} of that name "
                            "(hfic list names them)")
    return path


def _arm_label(scenario) -> str:
    arm = scenario.robot.arm
    return f"the arm of {arm.model}" if isinstance(arm, ArmFromFile) else \
        f"the {type(arm).__name__}"


def _source(args) -> str:
    return args.scenario + (" with --scenario-text" if args.scenario_text else "")


def _variants(args, scenario):
    if not scenario.variants:  # (nothing to run: a clear error before any simulation)
        raise UserError(f"{_source(args)}: 'variants' is empty; hfic {args.command} runs "
                            "the scenario's variants: give at least one (a name and the "
                            "YAML applied on top), or run the scenario itself with hfic run")
    if not args.variants:
        return list(scenario.variants)
    names = [n.strip() for n in args.variants.split(",") if n.strip()]
    if not names:
        raise UserError(f"--variants {args.variants!r} names no variant; the scenario "
                            "has: " + ", ".join(scenario.variants))
    unknown = [n for n in names if n not in scenario.variants]
    if unknown:
        raise UserError(f"--variants: unknown {unknown}; the scenario has: "
                            + ", ".join(scenario.variants))
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise UserError(f"--variants names {repeated} more than once")
    return names


def _report_violations(name: str, result) -> None:
    """The warning block of a run's safety violations, on stderr."""
    violations = result.violations
    if not violations:
        return
    from .systems.safety import Violation

    print(f"hfic: warning: {name}: {len(violations)} safety limit violation(s) "
          f"(safety.on_limit: {'stop' if result.partial else 'warn'}):", file=sys.stderr)
    for v in violations[:_SHOWN_VIOLATIONS]:
        print("  " + Violation(**v).describe(), file=sys.stderr)
    if len(violations) > _SHOWN_VIOLATIONS:
        print(f"  ... and {len(violations) - _SHOWN_VIOLATIONS} more (all in --json)",
              file=sys.stderr)


def _safety_exit(args, results: dict) -> int:
    """3 if a run was stopped by a safety limit, or had a violation under --strict."""
    stopped = {n: r for n, r in results.items() if r.stop_kind == StopKind.SAFETY}
    for name, result in stopped.items():
        print(f"hfic: {name}: the run stopped at t = {result.duration:.4f} s: "
              f"{result.stop_reason}", file=sys.stderr)
    if stopped:
        return EXIT_SAFETY
    if args.strict and any(r.violations for r in results.values()):
        print("hfic: --strict: safety limits were exceeded", file=sys.stderr)
        return EXIT_SAFETY
    return 0


def _compare(args) -> int:
    from .runs.compare import compare
    from .analysis.figures import scenario_figure

    from .runs.compare import variant_scenario

    scenario = _load(args)
    names = _variants(args, scenario)
    stem = Path(args.scenario).stem
    texts = [dump_scenario(variant_scenario(scenario, name)) for name in names]
    figure = Path(args.out) / f"{stem}_compare_{scenario_hash(*names, *texts)}.png"
    _check_output("--out", figure, overwrite=args.overwrite)
    for name in names if args.html else ():
        _check_output("--html", Path(args.html) / f"{name}.html", overwrite=args.overwrite)
    logs = {name: _log_path(args, text, name) for name, text in zip(names, texts)} \
        if args.save_logs else {}
    for log in logs.values():
        _check_output("--out", log, overwrite=args.overwrite)
    try:
        with _parallel(args, in_process=bool(args.html)) as (client, stop):  # Meshcat: here
            _compile_note("" if client is None else " in each worker")
            runs = compare(scenario, names, html_dir=args.html, client=client, stop=stop,
                           title=stem)
    except UserError as e:  # from the builder: blame the source
        raise UserError(f"{_source(args)}: {e}") from None
    results = {name: result for name, (result, _) in runs.items()}
    table = {name: {**metrics, "safety_violations": results[name].violations,
                    "stop_reason": results[name].stop_reason}
             for name, (_, metrics) in runs.items()}
    first = results[names[0]]
    print(f"{stem} on {_arm_label(scenario)}: path phase "
          f"{first.path_start_time:.3f} ... {first.path_end_time:.3f} s")
    if first.t[-1] < first.path_start_time:
        print(f"note: the runs end at {first.t[-1]:.3f} s, before the path begins: the "
              "metrics cover the approach only")
    print(format_comparison(table))
    figure = scenario_figure(results, scenario, stem, figure)
    print(f"wrote the figure to {figure}")
    if args.json:
        _write(args.json, json.dumps(table, indent=2) + "\n")
        print(f"wrote the table to {args.json}")
    for name, log in logs.items():
        print(f"wrote the log of '{name}' to {results[name].save(log)}")
    for name, result in results.items():
        _report_violations(f"variant '{name}'", result)
    return _safety_exit(args, results)


def _log_labels(paths: list[Path]) -> tuple[str, list[str]]:
    """The name the logs share (the scenario's) and a name per log: the file names without
    hfic's hash and without what they share: tilt_hybrid_7734473a.npz,
    tilt_conventional_54979505.npz -> tilt; hybrid, conventional."""
    stems = [re.sub(r"_[0-9a-f]{8}$", "", p.stem) for p in paths]
    common = os.path.commonprefix(stems) if len(stems) > 1 else ""
    common = common[:common.rfind("_") + 1]
    return common.rstrip("_") or stems[0], [stem[len(common):] or stem for stem in stems]


def _plot(args) -> int:
    """The comparison figure and (--html) the playback pages of saved logs, without
    simulating again."""
    import zipfile

    from .analysis.figures import scenario_figure
    from .scenario.loader import scenario_from_text
    from .station.results import SimulationResult

    paths = [Path(p) for p in args.logs]
    stem, labels = _log_labels(paths)
    labels = [n.strip() for n in args.labels.split(",")] if args.labels else labels
    if len(labels) != len(paths) or len(set(labels)) != len(labels) or not all(labels):
        raise UserError(f"--labels {args.labels!r}: one distinct name per log "
                            f"({len(paths)} logs)" if args.labels else
                            "two logs have the same name; give --labels A,B,...")
    results = {}
    for label, path in zip(labels, paths):
        try:
            results[label] = SimulationResult.load(path)
        except FileNotFoundError:
            raise UserError(f"{path}: no such log") from None
        except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile) as e:
            raise UserError(f"{path}: not a log of hfic run or compare --save-logs "
                                f"({type(e).__name__}: {e})") from None
    scenario = scenario_from_text(next(iter(results.values())).scenario_yaml, dumped=True)
    drawn = scenario_hash(*labels, *(r.scenario_yaml for r in results.values()))
    figure = Path(args.out) / f"{stem}_plot_{drawn}.png"
    _check_output("--out", figure, overwrite=args.overwrite)
    pages = {label: Path(args.html) / f"{label}.html" for label in labels} if args.html else {}
    for page in pages.values():
        _check_output("--html", page, overwrite=args.overwrite)
    for label, result in results.items():
        print(f"{label}: {paths[labels.index(label)]} ({result.produced_by()})")
    print(f"wrote the figure to {scenario_figure(results, scenario, stem, figure)}")
    if pages:
        from .station.builder import build_diagram
        from .station.simulation import replay_to_html
        from .systems import visualization

        for label, page in pages.items():
            result = results[label]
            meshcat = visualization.start_meshcat(port=0)
            station = build_diagram(scenario_from_text(result.scenario_yaml, dumped=True),
                                    meshcat=meshcat)
            size = replay_to_html(station, result, meshcat, page, f"{stem}: {label}")
            print(f"wrote the playback page {page} ({size / 1e6:.2f} MB)")
    return 0


def _scales(text: str) -> list[float]:
    try:
        scales = sorted({float(x) for x in text.split(",") if x.strip()})
    except ValueError:
        raise UserError(f"--scales: comma-separated numbers expected, got {text!r}") \
            from None
    if not scales:
        raise UserError(f"--scales {text!r} names no speed scale")
    for scale in scales:
        _check_flag("--scales", scale, *SPEED_SCALE_RANGE, True)
    return scales


def _ratio(text: str | None, names: list[str]) -> tuple[str, str]:
    """The FASTER, SLOWER variants of --ratio (default: hybrid, conventional if both run)."""
    faster, comma, slower = (text or "hybrid,conventional").partition(",")
    if text is not None and not (comma and faster in names and slower in names):
        raise UserError(f"--ratio {text!r}: two of the variants run, FASTER,SLOWER; "
                            "they are: " + ", ".join(names))
    return faster, slower


def _speed_limit(args) -> int:
    from .runs.compare import speed_curves, variant_scenario
    from .station.preflight import check_models
    from .analysis.report import save_speed_curves
    from .analysis.speed_study import format_speed_curves

    scales = _scales(args.scales)
    scenario = _load(args)
    names = _variants(args, scenario)
    faster, slower = _ratio(args.ratio, names)
    for name in names:  # the fastest run of each curve must be possible too
        source = f"--scales {scales[-1]:g} (variant '{name}')"
        check_models(variant_scenario(scenario, name, {"speed_scale": scales[-1]}, source),
                     source)
    stem = Path(args.scenario).stem
    run_hash = scenario_hash(dump_scenario(scenario), *names, *map(repr, scales))
    figure = Path(args.out) / f"{stem}_speed_curves_{run_hash}.png"
    _check_output("--out", figure, overwrite=args.overwrite)
    with _parallel(args) as (client, stop):
        _compile_note("" if client is None else " in each worker")
        curves = speed_curves(scenario, names, scales, client=client, stop=stop)
    print(format_speed_curves(curves))
    out = save_speed_curves(curves, f"{stem}: speed curves", figure, args.json, faster, slower)
    if "ratio" in out:
        print(f"joint-speed ratio {faster} / {slower}: {out['ratio']['text']}")
    print(f"wrote the figure to {figure}")
    if args.json:
        print(f"wrote the curves to {args.json}")
    return 0


@contextlib.contextmanager
def _parallel(args, in_process: bool = False):
    """(Dask client, stop event), or (None, None) with `--workers 0` or `in_process`: then
    the runs are made in this process, and Ctrl-C is Python's KeyboardInterrupt. On Dask,
    SIGINT and SIGTERM end the runs in flight (TasksInterrupted, exit code 130)."""
    from .runs.executor import dask_client, stop_on_signals

    if args.workers is not None and args.workers < 0:
        raise UserError(f"--workers must be 0 (this process) or more, got {args.workers}")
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


def _add_overwrite_argument(parser):
    parser.add_argument("--overwrite", action="store_true",
                        help="replace output files that exist (by default an existing file "
                        "is an error, before any simulation)")


def _sweep(args) -> int:
    from .runs.sweep import SweepResult, VALIDITY_METRICS, best_points, load_sweep, run_sweep
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers must be at least 1, got {args.workers}")
    if args.run_timeout is not None and not args.run_timeout > 0:
        raise UserError(f"--run-timeout must be positive, got {args.run_timeout}")
    if args.duration is not None and not args.duration > 0:
        raise UserError(f"--duration must be positive, got {args.duration}")
    # Every point is checked before any run.
    sweep = load_sweep(_scenario_file(args.sweep_file, "sweep"), args.duration)
    if args.best not in sweep.metrics:
        raise UserError(f"--best: '{args.best}' is not among the sweep's metrics: "
                            + ", ".join(sweep.metrics))
    missing = [m for m in VALIDITY_METRICS if m not in sweep.metrics]
    if missing and not args.all_runs:
        raise UserError(f"{args.sweep_file}: 'metrics' must include {missing}, which judge "
                            "a run valid (or rank every finished run: --all-runs)")
    # The default folder is named by the sweep's runs: the identical sweep resumes there.
    out = Path(args.out) if args.out else Path("out") / "sweeps" / (
        f"{Path(args.sweep_file).stem}_{scenario_hash(*(p.key for p in sweep.points))}")
    if args.resume and not (out / "runs").is_dir():
        raise UserError(f"--resume: {out} holds no runs to resume")
    variants = list(dict.fromkeys(p.variant for p in sweep.points))
    print(f"{args.sweep_file}: {len(sweep.points)} runs ({len(variants)} variants x "
          f"{len(sweep.points) // len(variants)} points) into {out}", flush=True)
    try:
        with _parallel(args) as (client, stop):
            _compile_note(" in each worker")
            status = run_sweep(sweep, out, client, args.run_timeout, stop)
            if status.interrupted:
                raise TasksInterrupted()
    except TasksInterrupted:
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
    ok = frame[frame["status"] == "ok"]
    invalid = ok[ok["valid"] != True]  # noqa: E712
    print(f"{len(ok) - len(invalid)} of the {len(ok)} ok runs are valid (no contact-loss phase, "
          "inside the robot's envelope)" + (":" if len(invalid) else ""))
    for _, row in invalid.iterrows():
        why = [f"{row['contact_loss_count']:g} contact-loss phases"] \
            if row.get("contact_loss_count", 0) else []
        why += [f"outside the envelope ({row.get('envelope_violation')})"] \
            if not row.get("within_envelope", True) else []
        print(f"  not valid {row['variant']} "
              + ", ".join(f"{p}={row[p]:g}" for p in sweep.parameters) + ": " + "; ".join(why))
    best = best_points(frame, args.best, args.maximize, valid_only=not args.all_runs)
    among = "" if args.all_runs else " among the valid runs"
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
    from .analysis import sweep_figures
    from .runs.sweep import SweepResult

    folder = Path(args.folder)
    frame = SweepResult.load(folder)
    parameters, metrics = frame.attrs["parameters"], frame.attrs["metrics"]
    if args.x is None and args.pareto is None:
        raise UserError("hfic sweep plot: give --x (and --y) with --metric, or "
                            "--pareto METRIC METRIC")
    for option, value, allowed in (("--x", args.x, parameters), ("--y", args.y, parameters),
                                   ("--metric", args.metric, metrics),
                                   *(("--pareto", m, metrics) for m in args.pareto or ())):
        if value is not None and value not in allowed:
            raise UserError(f"{option}: '{value}' is not in {folder}'s table; allowed: "
                                + ", ".join(allowed))
    # A figure is named by what it shows and by the table's rows it was drawn from.
    rows = scenario_hash(*frame["key"].astype(str))
    stem = folder / f"plot_{args.metric}_{args.x}"
    line = Path(f"{stem}_{args.y}_{rows}.png" if args.y is not None else f"{stem}_{rows}.png")
    pareto = None if args.pareto is None else \
        folder / f"pareto_{args.pareto[0]}_{args.pareto[1]}_{rows}.png"
    for path in ([line] if args.x is not None else []) + ([pareto] if pareto else []):
        _check_output("plot", path, overwrite=args.overwrite)
    written = []
    if args.x is not None:
        if args.y is not None:
            written.append(sweep_figures.heatmap(frame, args.x, args.y, args.metric, line,
                                                 args.all_runs))
        else:
            others = [p for p in parameters if p != args.x and frame[p].nunique() > 1]
            written.append(sweep_figures.lines(frame, args.x, args.metric, line, others,
                                               args.all_runs))
    if pareto is not None:
        a, b = args.pareto
        written.append(sweep_figures.pareto(frame, a, b, pareto,
                                            maximize=(a, b) if args.maximize else (),
                                            all_runs=args.all_runs))
    for path in written:
        print(f"wrote {path}")
    return 0


def _schema(args) -> int:
    if args.markdown:
        from .scenario.reference import markdown

        print(markdown(), end="")
    else:
        from .scenario.reference import default_yaml

        print(default_yaml(_STARTING_ARMS[args.arm]), end="")
    return 0


# `hfic schema --arm NAME`: the shipped arms (an !ArmFromFile needs a model to start from).
_STARTING_ARMS = {cls.__name__.lower(): cls for cls in NAMED_ARMS}


def _list(args) -> int:
    from .scenario.resources import description, shipped

    for kind, how in (("scenario", "hfic run NAME, hfic compare NAME"),
                      ("sweep", "hfic sweep NAME")):
        files = shipped(kind)
        width = max(map(len, files))
        print(f"shipped {kind}s ({how}; from any folder):")
        for name, path in files.items():
            print(f"  {name:<{width}}  {description(path)}")
    return 0


def _check(args) -> int:
    """Every check a run makes before it simulates, for the scenario and each variant (or
    the one of --variant): the loader's, the model files', the builder's (the inverse
    kinematics along the path); `--print` writes the effective scenario."""
    from .runs.compare import variant_scenario
    from .scenario.reference import scenario_yaml
    from .station.builder import build_diagram

    scenario = _load(args)
    if args.variant is not None and args.variant not in scenario.variants:
        raise UserError(f"--variant: unknown '{args.variant}'; the scenario has: "
                            + ", ".join(scenario.variants))
    runs = {args.variant: variant_scenario(scenario, args.variant)} if args.variant else \
        {"": scenario, **{n: variant_scenario(scenario, n) for n in scenario.variants}}
    report = sys.stderr if args.print else sys.stdout  # (--print: stdout is the YAML)
    compiling = _compile_note()
    for name, run in runs.items():
        what = f"variant '{name}'" if name else "the scenario"
        with _noted(f"building the diagram of {what}"):
            try:
                build_diagram(run)
            except UserError as e:
                raise UserError(f"{_source(args)}" + (f": variants.{name}" if name else "")
                                    + f": {e}") from None
        _compiled(compiling)
        compiling = None
        print(f"ok: {what} ({type(run.controller).__name__} on {_arm_label(run)}, "
              f"{type(run.surface).__name__}, {type(run.path).__name__} path, "
              f"{run.duration:g} s): every pre-run check passed, the path is reachable",
              file=report)
    if args.print:
        print(scenario_yaml(runs[args.variant or ""]), end="")
    return 0


def _version() -> str:
    import importlib.metadata

    return (f"hfic {importlib.metadata.version('hfic_drake')} (Drake "
            f"{importlib.metadata.version('drake')}, Python {sys.version.split()[0]})")


def _add_scenario_arguments(parser):
    parser.add_argument("scenario", nargs="?", default=str(DEFAULT_SCENARIO),
                        help="a scenario file, or a shipped scenario's name from any folder "
                        "(hfic list; default: approach_flat)")
    parser.add_argument("--scenario-text", default="",
                        help="YAML applied on top of the file, e.g. 'duration: 1.0'")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time [s] (overrides the scenario)")


def _run(args) -> int:
    # Imported here so that `hfic --help` answers without loading Drake's systems.
    from .station.simulation import simulate

    from .systems import visualization

    scenario = _load(args)
    log_path = _log_path(args, dump_scenario(scenario))
    _check_output("--out", log_path, overwrite=args.overwrite)
    meshcat = None
    if args.meshcat or args.html:
        try:
            meshcat = visualization.start_meshcat(port=args.meshcat_port)
        except RuntimeError as e:
            raise UserError(f"--meshcat-port {args.meshcat_port}: {e}") from None

    def built(station):
        built_note()
        _compiled(compiling)
        if args.graphviz:
            _write(args.graphviz, station.diagram.GetGraphvizString(max_depth=2))
            print(f"wrote the diagram's Graphviz to {args.graphviz}")
        print(f"simulating {args.scenario} on {_arm_label(scenario)} for "
              f"{scenario.duration:.3f} s ...", flush=True)

    try:
        compiling = _compile_note()
        with _noted("building the diagram") as built_note:
            if compiling is not None:
                built_note()  # (said already)
            result = simulate(scenario, meshcat=meshcat, html=args.html, live=args.meshcat,
                              on_built=built, title=f"{Path(args.scenario).stem}: "
                              f"{_controller_label(scenario)}")
    except UserError as e:  # from the builder (e.g. an unreachable path)
        raise UserError(f"{_source(args)}: {e}") from None
    if args.html:
        print(f"wrote the playback page to {args.html} "
              f"({Path(args.html).stat().st_size / 1e6:.2f} MB)")
    values = summary(result)
    print(format_summary(values))
    log = result.save(log_path)
    print(f"wrote the log to {log}")
    if args.json:
        _write(args.json, json.dumps(values, indent=2) + "\n")
        print(f"wrote the summary to {args.json}")
    _report_violations(args.scenario, result)
    code = _safety_exit(args, {args.scenario: result})
    if args.meshcat:
        try:  # (the handlers of interrupts.handled() raise KeyboardInterrupt)
            print(f"Meshcat keeps serving the run at {meshcat.web_url()} (Ctrl-C to stop)",
                  flush=True)
            while True:
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
    return code


def _driver_process(args) -> int:
    """`hfic robot` and `hfic control` (drivers.commands)."""
    from .drivers import commands

    commands.check_options(args)
    scenario = _load(args)
    label = f"{args.command}_{_controller_label(scenario)}"
    log_path = _log_path(args, dump_scenario(scenario), label)
    _check_output("--out", log_path, overwrite=args.overwrite)
    run = commands.robot_command if args.command == "robot" else commands.control_command
    try:
        return run(args, scenario, log_path)
    except UserError as e:  # from the builder (e.g. an unreachable path) or the bus
        raise UserError(f"{_source(args)}: {e}") from None


def _controller_label(scenario) -> str:
    """The scenario's controller as a name (HybridForceImpedance: hybrid_force_impedance)."""
    return re.sub(r"(?<!^)(?=[A-Z])", "_", type(scenario.controller).__name__).lower()


def _log_path(args, scenario_yaml: str, variant: str = "") -> Path:
    """OUT/<scenario file>_<label>_<hash>.npz: the label is the variant, or else the
    scenario's controller; the hash is of the effective scenario."""
    from .scenario.loader import scenario_from_text

    label = variant or _controller_label(scenario_from_text(scenario_yaml, dumped=True))
    stem = Path(args.scenario).stem
    return Path(args.out) / f"{stem}_{label}_{scenario_hash(scenario_yaml)}.npz"


def _interrupted(args, e: Interrupted) -> int:
    """Keeps the partial log of an interrupted run and says where it stopped (in a numbered
    file if its name is taken: the run in hand is never lost, nor is the file)."""
    where = f" ({e.where})" if e.where else ""
    print(f"hfic: {e.result.stop_reason}{where}", file=sys.stderr, flush=True)
    path = _log_path(args, e.result.scenario_yaml, e.variant)
    numbered, n = path, 1
    while numbered.exists() and not (args.command == "run" and args.overwrite):
        n += 1
        numbered = path.with_name(f"{path.stem}_{n}.npz")
    log = e.result.save(numbered)
    print(f"hfic: wrote the partial log to {log}", file=sys.stderr)
    return EXIT_INTERRUPTED


class _Parser(argparse.ArgumentParser):
    """A command-line error is one line, `hfic: error: ...`, exit code 2, like every other
    user error (argparse's own prints the usage first)."""

    def error(self, message):
        hint = " (a negative number takes '=': --scales=-1)" if "expected one argument" in \
            message else ""
        print(f"hfic: error: {message}{hint}; see {self.prog} --help", file=sys.stderr)
        sys.exit(EXIT_USER_ERROR)


def _add_all_runs_argument(parser, what: str) -> None:
    parser.add_argument("--all-runs", action="store_true",
                        help=f"{what} every finished run, also those that are not valid (a "
                        "contact-loss phase, outside the robot's envelope); by default only "
                        "the valid ones")


def _sweep_plot_parser() -> argparse.ArgumentParser:
    """`hfic sweep plot DIR ...`: a command of its own under `sweep` (its own --help)."""
    plot = _Parser(prog="hfic sweep plot", description="Figures of a sweep's table "
                   "(docs/sweeps.md, Plots): valid runs drawn filled, the others marked.")
    plot.add_argument("folder", metavar="DIR", help="a sweep's result folder")
    plot.add_argument("--x", default=None, help="parameter (dotted path) on the x axis (log "
                      "when its values are log-spaced)")
    plot.add_argument("--y", default=None, help="second parameter: a heatmap")
    plot.add_argument("--metric", default="force_rms_error_N",
                      help="the metric drawn against --x (and --y)")
    plot.add_argument("--pareto", nargs=2, default=None, metavar="METRIC",
                      help="scatter of two metrics with the Pareto front of the valid runs "
                      "(lower is better, or higher with --maximize)")
    plot.add_argument("--maximize", action="store_true", help="the Pareto front maximizes")
    _add_all_runs_argument(plot, "draw the front and the lines through")
    _add_overwrite_argument(plot)
    plot.set_defaults(func=_sweep_plot, command="sweep plot")
    return plot


def main(argv=None) -> int:
    parser = _Parser(
        prog="hfic", description="Hybrid force-impedance control (Iskandar et al. 2023) "
        "in Drake: simulate scenarios of an LWR IV+ or a Panda polishing flat and curved "
        "surfaces.")
    parser.add_argument("--version", action="version", version=_version())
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
    run.add_argument("--strict", action="store_true",
                     help="exit 3 if any safety limit was exceeded (safety.on_limit: warn)")
    _add_overwrite_argument(run)
    run.set_defaults(func=_run)
    comp = commands.add_parser("compare", help="run the scenario's controller variants side by "
                               "side: table and figure")
    _add_scenario_arguments(comp)
    comp.add_argument("--variants", default="", help="comma-separated subset of the variants")
    comp.add_argument("--out", default="out", help="folder of the figure (default: out)")
    comp.add_argument("--json", default=None, help="write the table as JSON")
    comp.add_argument("--html", default=None,
                      help="record each variant and write DIR/<variant>.html pages")
    comp.add_argument("--strict", action="store_true",
                      help="exit 3 if any safety limit was exceeded (safety.on_limit: warn)")
    comp.add_argument("--save-logs", action="store_true",
                      help="also write each variant's log, OUT/<scenario>_<variant>_<hash>.npz "
                      "(hfic plot redraws the figure and the pages from them)")
    _add_executor_arguments(comp)
    _add_overwrite_argument(comp)
    comp.set_defaults(func=_compare)
    plot = commands.add_parser(
        "plot", help="redraw the comparison figure (and --html the playback pages) from "
        "saved logs, without simulating again")
    plot.add_argument("logs", nargs="+", metavar="LOG",
                      help=".npz logs of hfic run (or compare --save-logs)")
    plot.add_argument("--labels", default="",
                      help="comma-separated names of the logs (default: from the file names)")
    plot.add_argument("--out", default="out", help="folder of the figure (default: out)")
    plot.add_argument("--html", default=None,
                      help="also write DIR/<label>.html, each log's playback page")
    _add_overwrite_argument(plot)
    plot.set_defaults(func=_plot)
    speed = commands.add_parser(
        "speed-limit", help="run the variants on a grid of speed scales: speed curves with "
        "the contact-loss and the actuator-limit onset of each")
    _add_scenario_arguments(speed)
    speed.add_argument("--variants", default="", help="comma-separated subset of the variants")
    speed.add_argument("--scales", default="0.5,0.75,1.0,1.25,1.5",
                       help="comma-separated speed scales (default: 0.5,0.75,1.0,1.25,1.5)")
    speed.add_argument("--ratio", default=None,
                       help="FASTER,SLOWER: the variants whose joint-speed ratio is reported "
                       "(default: hybrid,conventional when both run)")
    speed.add_argument("--json", default=None, help="write the curves as JSON")
    speed.add_argument("--out", default="out",
                       help="folder of the figure, and of the partial log if interrupted "
                       "(default: out)")
    _add_executor_arguments(speed)
    _add_overwrite_argument(speed)
    speed.set_defaults(func=_speed_limit)
    sweep = commands.add_parser(
        "sweep", help="run a sweep file's parameter grid on Dask (resumable); its table's "
        "figures: hfic sweep plot DIR (hfic sweep plot --help)")
    sweep.add_argument("sweep_file", metavar="SWEEP_FILE",
                       help="a sweep file, or a shipped sweep's name (hfic list)")
    sweep.add_argument("--out", default=None,
                       help="result folder (default: out/sweeps/<sweep file name>_<hash>, "
                       "the hash of its runs: the identical sweep resumes there)")
    sweep.add_argument("--duration", type=float, default=None,
                       help="simulated time [s] of every run (overrides the sweep file)")
    sweep.add_argument("--run-timeout", type=float, default=None,
                       help="wall time [s] after which a run becomes a 'timeout' row")
    sweep.add_argument("--resume", action="store_true",
                       help="require the folder's earlier runs (rerunning always skips them)")
    sweep.add_argument("--best", default="force_rms_error_N",
                       help="metric ranking the best point per variant")
    _add_all_runs_argument(sweep, "rank")
    sweep.add_argument("--maximize", action="store_true", help="higher --best is better")
    _add_executor_arguments(sweep, in_process=False)
    _add_overwrite_argument(sweep)
    sweep.set_defaults(func=_sweep)
    for name, text in [("robot", "the simulated robot as a driver on LCM (drake-franka-driver's "
                          "or drake-iiwa-driver's messages), for hfic control"),
                       ("control", "the controller as its own process on the robot driver's "
                        "LCM messages (against hfic robot or a real driver)")]:
        process = commands.add_parser(name, help=text)
        _add_scenario_arguments(process)
        process.add_argument("--out", default="out",
                             help="folder for the .npz log (default: out)")
        from .drivers.commands import add_arguments

        add_arguments(process, name)
        _add_overwrite_argument(process)
        process.set_defaults(func=_driver_process)
    schema = commands.add_parser(
        "schema", help="print the default scenario as YAML, or (--markdown) the reference of "
        "every field: docs/scenario-reference.md")
    schema.add_argument("--markdown", action="store_true",
                        help="the field reference (type, default, unit, range, meaning)")
    schema.add_argument("--arm", default="lwr4plus", choices=list(_STARTING_ARMS),
                        help="the arm of the starting file (default: lwr4plus)")
    schema.set_defaults(func=_schema)
    check = commands.add_parser(
        "check", help="every check a run makes before simulating (the path's reachability "
        "included), for the scenario and each variant; exit 0 or the one-line error")
    _add_scenario_arguments(check)
    check.add_argument("--variant", default=None,
                       help="check (and --print) this variant only")
    check.add_argument("--print", action="store_true",
                       help="write the effective scenario (file, --scenario-text, --duration, "
                       "--variant) as YAML that loads back")
    check.set_defaults(func=_check, out=None, json=None, overwrite=False)
    listing = commands.add_parser("list", help="the shipped scenarios and sweeps, a line each "
                                  "(run them by name from any folder)")
    listing.set_defaults(func=_list)
    from .studies import command as studies  # (argparse only: the studies load on use)

    reproduce = commands.add_parser("reproduce", help=studies.HELP, description=studies.HELP)
    studies.add_arguments(reproduce)
    reproduce.set_defaults(func=studies.run)
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _sweep_plot_parser().parse_args(argv[2:]) if argv[:2] == ["sweep", "plot"] else \
        parser.parse_args(argv)
    try:
        with interrupts.handled():
            try:
                return args.func(args)
            except BrokenPipeError:  # the reader of the output left (`hfic list | head`)
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # (exit's flush)
                return 0
            except (UserError, ConnectionError) as e:  # ConnectionError: --scheduler
                print(f"hfic: error: {e}", file=sys.stderr)
                return EXIT_USER_ERROR
            except (SingularityError, FloatingPointError) as e:  # numerical faults of a run
                print(f"hfic: the simulation stopped: {e}", file=sys.stderr)
                return EXIT_NUMERICAL_FAULT
            except Interrupted as e:
                return _interrupted(args, e)
            except TasksInterrupted:  # SIGINT / SIGTERM during parallel runs on Dask
                print("hfic: interrupted; the runs in flight were stopped", file=sys.stderr)
                return EXIT_INTERRUPTED
    except KeyboardInterrupt as e:  # a signal outside a simulation: nothing to keep
        print(f"hfic: interrupted ({e or 'SIGINT'}) outside a simulation; no log to keep",
              file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
