"""Running the studies on Dask and storing their results in `reproduction/`: the
experiments and speed curves, the PI tuning sweeps, the force error budget and the
robustness study; the sweeps resume from the runs already stored."""

import dataclasses as dc
import json
import shutil
from pathlib import Path

import numpy as np

from ..analysis.figures import scenario_figure
from ..analysis.report import format_comparison, save_speed_curves
from ..analysis.speed_study import SpeedCurve, format_speed_curves
from ..runs.compare import compare, metrics_of_text, speed_curves, variant_scenario
from ..runs.executor import dask_client, gather
from ..runs.sweep import run_sweep, runs_belong
from ..scenario.loader import dump_scenario
from ..scenario.resources import diagrams_dir
from ..station.preflight import load_scenario
from . import figures, robustness
from .budget import budget_scenarios, budget_steps, format_budget
from .catalog import (ARMS, BUDGET, BUDGET_EXPERIMENTS, BUDGET_METRICS, EXPERIMENTS,
                      FACTORS_TABLE, MONTE_CARLO_TABLE, REFERENCE_LOGS, REFERENCE_RUN, RESULTS,
                      SENSITIVITY, SENSITIVITY_HYBRID, SENSITIVITY_HYBRID_SCALES,
                      SENSITIVITY_SCALES, SPEED, SPEED_SCALES, SPEED_VARIANTS, TUNING,
                      speed_table)
from .tuning import start_grid, tuned_gains, tuning_grid, tuning_sweep, widened_grid


def start_anew_if_stale(folder: Path, sweep, log) -> bool:
    """Removes `folder` if its stored runs are of another version of the scenarios (a
    schema or model change) or of the sweep: the sweep then runs anew. Whether it did."""
    if runs_belong(folder, sweep):
        return False
    log(f"{folder}: its runs are of another version of the scenarios (or of the sweep); "
        "running it anew")
    shutil.rmtree(folder)
    return True


def store_reference_run(results: Path = RESULTS) -> Path:
    """A short run kept bit for bit, so that the tests can tell whether the code still
    simulates what the stored tables were made with."""
    name, variant, duration = REFERENCE_RUN
    scenario = load_scenario(diagrams_dir() / f"{name}.yaml", f"duration: {duration}")
    (result, _), = compare(scenario, [variant], progress=False, log=lambda *_: None).values()
    path = results / f"{name}_{variant}_{duration}s.npz"
    np.savez_compressed(path, **{k: getattr(result, k) for k in REFERENCE_LOGS})
    return path


def _write_curves(curves: dict[str, SpeedCurve], name: str, results: Path, log) -> None:
    save_speed_curves(curves, f"{name}: speed curves", results / f"{name}_speed_curves.png",
                      results / f"{name}_speed_curves.json")
    log(format_speed_curves(curves))


def sensitivity_scenario(name: str):
    """The sensitivity study's scenario: as its file holds it (the conventional controller),
    or, for SENSITIVITY_HYBRID, with the controller of Exp. 3's `hybrid` variant (the same
    settings; the study's variants change the setup, never the controller)."""
    scenario = load_scenario(diagrams_dir() / f"{SENSITIVITY}.yaml")
    if name == SENSITIVITY:
        return scenario
    hybrid = variant_scenario(load_scenario(diagrams_dir() / f"{SPEED}.yaml"), "hybrid")
    return dc.replace(scenario, controller=hybrid.controller)


def run_all(results: Path = RESULTS, log=print, workers: int | None = None,
            only: list[str] | None = None) -> None:
    """Every stored run (or those of the scenario files `only` names), on a LocalCluster of
    `workers` processes (default: the cores)."""
    results.mkdir(parents=True, exist_ok=True)
    if only is None or REFERENCE_RUN[0] in only:
        store_reference_run(results)
    experiments = [*EXPERIMENTS.values(), *(s for arm in ARMS for s in arm.scenarios)]
    speeds = [SPEED, *(arm.speed for arm in ARMS if arm.speed is not None)]
    with dask_client(workers) as client:
        for name in [n for n in experiments if only is None or n in only]:
            scenario = load_scenario(diagrams_dir() / f"{name}.yaml")
            runs = compare(scenario, log=log, client=client)
            table = {variant: metrics for variant, (_, metrics) in runs.items()}
            (results / name).parent.mkdir(parents=True, exist_ok=True)
            (results / f"{name}.json").write_text(json.dumps(table, indent=2) + "\n")
            scenario_figure({v: r for v, (r, _) in runs.items()}, scenario, name,
                            results / f"{name}.png")
            log(format_comparison(table))
        for name in [n for n in speeds if only is None or n in only]:
            scenario = load_scenario(diagrams_dir() / f"{name}.yaml")
            _write_curves(speed_curves(scenario, list(SPEED_VARIANTS), list(SPEED_SCALES),
                                       log=log, client=client), name, results, log)
        for name, scales in ((SENSITIVITY, SENSITIVITY_SCALES),
                             (SENSITIVITY_HYBRID, SENSITIVITY_HYBRID_SCALES)):
            if only is None or name in only:
                scenario = sensitivity_scenario(name)
                _write_curves(speed_curves(scenario, list(scenario.variants), list(scales),
                                           log=log, client=client), name, results, log)
    if (results / f"{SENSITIVITY}_speed_curves.json").is_file() and \
            (results / f"{SENSITIVITY_HYBRID}_speed_curves.json").is_file():
        figures.sensitivity_figure(results)


def tune_all(results: Path = RESULTS, workers: int | None = None, log=print,
             only: list[str] | None = None) -> None:
    """The PI tuning sweeps (of the scenario files `only` names) into
    `results/tuning/<sweep>/`, each grid widened by the edge rule (`widened_grid`) until the
    choice is interior or at the validator's range limit; prints each one's choice."""
    with dask_client(workers) as client:
        for name in [n for n, (scenario, _) in TUNING.items()
                     if only is None or scenario in only]:
            folder = results / "tuning" / name
            grid = start = start_grid(name)
            if (folder / "sweep.json").is_file():
                # Resumes from the widest grid already run (the rule only ever adds values).
                stored = tuning_grid(results, name)
                grid = {p: sorted(set(v) | set(stored.get(p, ()))) for p, v in start.items()}
                if start_anew_if_stale(folder, tuning_sweep(name, grid), log):
                    grid = start
            while True:
                run_sweep(tuning_sweep(name, grid), folder, client)
                gains, valid = tuned_gains(results, name)
                wider = widened_grid(name, grid, gains)
                log(f"{name}: {gains}" + ("" if valid else " (no valid run)")
                    + ("" if wider == grid else f"; on the grid's edge: widened to {wider}"))
                if wider == grid:
                    break
                grid = wider


def run_budget(results: Path = RESULTS, log=print, workers: int | None = None) -> None:
    """Every step of the budget on every experiment, on a LocalCluster; stores
    `results/force_error_budget.json`: experiment -> step -> BUDGET_METRICS."""
    texts = [(name, label, dump_scenario(s)) for name in BUDGET_EXPERIMENTS
             for (label, _), s in zip(budget_steps(), budget_scenarios(name))]
    with dask_client(workers) as client:
        log(f"running {len(texts)} runs of the force error budget ...")
        metrics = gather(client, client.map(metrics_of_text, [t for *_, t in texts],
                                            pure=False))
    table = {}
    for (name, label, _), m in zip(texts, metrics):
        table.setdefault(name, {})[label] = {k: m[k] for k in BUDGET_METRICS}
    results.mkdir(parents=True, exist_ok=True)
    (results / f"{BUDGET}.json").write_text(json.dumps(table, indent=2) + "\n")
    log(format_budget(table))


def run_study(results: Path, client, log=print, progress: bool = True) -> None:
    """Runs every part of the robustness study's missing runs on `client` (resuming), then
    writes its tables."""
    folder = results / "robustness"
    all_parts = robustness.parts()
    total = sum(len(p.sweep.points) for p in all_parts)
    log(f"the robustness study: {total} runs in {len(all_parts)} parts, in {folder}")
    for part in all_parts:
        start_anew_if_stale(folder / part.name, part.sweep, log)
        status = run_sweep(part.sweep, folder / part.name, client, progress=progress)
        log(f"{part.name}: {status.ran} run now, {status.skipped} stored before, "
            f"{status.failed} failed")
    write_tables(results, all_parts)


def write_tables(results: Path, all_parts: list | None = None) -> None:
    """The robustness study's tables and figures from its stored runs."""
    all_parts = all_parts or robustness.parts()
    folder = results / "robustness"
    by_name = {p.name: p for p in all_parts}
    factors = robustness.factors_table({a: by_name[f"factors_{a}"]
                                        for a in robustness.FACTOR_EXPERIMENTS}, folder)
    (results / f"{FACTORS_TABLE}.json").write_text(json.dumps(factors, indent=2) + "\n")
    mc = robustness.monte_carlo_table(by_name["monte_carlo_exp3"], folder)
    (results / f"{MONTE_CARLO_TABLE}.json").write_text(json.dumps(mc, indent=2) + "\n")
    for name in robustness.SPEED_STUDIES:
        part = by_name[robustness.speed_part_name(name)]
        save_speed_curves(robustness.speed_curves_of(part, folder), f"{name} on the "
                          "realistic robot: speed curves", results / f"{speed_table(name)}.png",
                          results / f"{speed_table(name)}.json")
    figures.factors_figure(factors, mc, results / f"{FACTORS_TABLE}.png")
    figures.loss_figure(mc, results / f"{MONTE_CARLO_TABLE}.png")
