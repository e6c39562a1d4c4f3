"""`hfic reproduce`: REPRODUCTION.md, the seed's Section IV claims against our measurements.

    hfic reproduce --tune    # the baselines' PI tuning sweeps (recorded)
    hfic reproduce --run     # simulate everything, then write the document
    hfic reproduce --run --only exp2_arc_flat   # one scenario file
    hfic reproduce --run --only exp3_sensitivity_hybrid --workers 1
    hfic reproduce           # rewrite REPRODUCTION.md from stored results
    hfic reproduce --check   # fail if REPRODUCTION.md is not what they give
    hfic reproduce --budget --workers 2   # the hybrid's force error budget
    hfic reproduce --robustness --workers 2   # the realistic robot's study

(`python -m hfic_drake.reproduction` is the same command.) `--tune` runs the PI tuning sweeps
of `catalog.TUNING` into `reproduction/tuning/`, widening a grid past any edge its choice lies
on (`tuning.widened_grid`); their chosen gains are then written by hand into the scenario
files (each variant's comment names its sweep), and the document shows whether the files
carry them. `--run` executes `hfic compare` on every experiment scenario, the speed curves of
Experiment 3 (`hfic speed-limit`) and those of its sensitivity study, for the conventional
controller and for the hybrid one in the same setups, storing JSON tables and figures in
`reproduction/`. The document is rendered only from those files, and the test suite checks
that it matches them, so the numbers in it cannot drift from what the commands printed.
"""

import argparse
import sys

from ..scenario.schema import UserError
from .catalog import COMMAND, DOCUMENT, README, RESULTS, RUNNABLE

EXIT_INTERRUPTED = 130  # as every hfic command (cli.EXIT_INTERRUPTED)
HELP = "run the studies of Section IV and write REPRODUCTION.md and the README's results"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tune", action="store_true", help="run the PI tuning sweeps (slow)")
    parser.add_argument("--run", action="store_true", help="simulate first (slow)")
    parser.add_argument("--workers", type=int, default=None,
                        help="Dask worker processes (default: the number of cores)")
    parser.add_argument("--only", default=None,
                        help="with --tune / --run: comma-separated scenario file stems "
                        "(e.g. exp2_arc_flat,exp3_sensitivity), or exp3_sensitivity_hybrid "
                        "(the hybrid controller in the sensitivity study's setups); "
                        "default: all")
    parser.add_argument("--budget", action="store_true",
                        help="run the force error budget of the hybrid controller (slow)")
    parser.add_argument("--robustness", action="store_true",
                        help="run the robustness study on the realistic robot (slow; "
                        "resumes), then write its tables and figures")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if REPRODUCTION.md differs from the stored results")


def run(args: argparse.Namespace) -> int:
    from ..runs.executor import dask_client
    from ..station.simulation import Interrupted
    from . import runner
    from .render import readme_with_summary, render, render_summary

    only = None if args.only is None else [n.strip() for n in args.only.split(",")]
    if only is not None and not set(only) <= set(RUNNABLE):
        raise UserError(f"--only: unknown {sorted(set(only) - set(RUNNABLE))}; known: "
                            f"{sorted(set(RUNNABLE))}")
    try:
        if args.tune:
            runner.tune_all(workers=args.workers, only=only)
        if args.run:
            runner.run_all(workers=args.workers, only=only)
        if args.budget:
            runner.run_budget(workers=args.workers)
        if args.robustness:
            with dask_client(args.workers) as client:
                runner.run_study(RESULTS, client)
    except Interrupted as e:  # a run in this process (the reference run): no log to keep
        print(f"hfic: {e.result.stop_reason}; the sweeps' finished runs are kept (run again "
              "to resume)", file=sys.stderr)
        return EXIT_INTERRUPTED
    text = render()
    readme = readme_with_summary(README.read_text(), render_summary())
    if args.check:
        stale = [p for p, t in ((DOCUMENT, text + "\n"), (README, readme))
                 if p.read_text() != t]
        for path in stale:
            print(f"{path} is out of date: run {COMMAND}", file=sys.stderr)
        return 1 if stale else 0
    DOCUMENT.write_text(text + "\n")
    README.write_text(readme)
    print(f"wrote {DOCUMENT} and the results of {README}")
    return 0
