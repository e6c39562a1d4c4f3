"""REPRODUCTION.md: the seed's Section IV claims against our measurements.

    python -m hfic_drake.reproduction --tune    # the baselines' PI tuning sweeps (recorded)
    python -m hfic_drake.reproduction --run     # simulate everything, then write the document
    python -m hfic_drake.reproduction --run --only exp2_arc_flat   # one scenario file
    python -m hfic_drake.reproduction --run --only exp3_sensitivity_hybrid --workers 1
    python -m hfic_drake.reproduction           # rewrite REPRODUCTION.md from stored results
    python -m hfic_drake.reproduction --check   # fail if REPRODUCTION.md is not what they give
    python -m hfic_drake.reproduction --budget --workers 2   # the hybrid's force error budget
    python -m hfic_drake.reproduction --robustness --workers 2   # the realistic robot's study

`--tune` runs the PI tuning sweeps of `TUNING` into `reproduction/tuning/`, widening a grid
past any edge its choice lies on (`widened_grid`); their chosen gains are then written by
hand into the scenario files (each variant's comment names its sweep), and the document shows
whether the files carry them. `--run` executes `hfic compare` on every experiment scenario,
the speed curves of Experiment 3 (`hfic speed-limit`) and those of its sensitivity study, for
the conventional controller and for the hybrid one in the same setups, storing JSON tables
and figures in `reproduction/`. The document is
rendered only from those files, and the test suite checks that it matches them, so the
numbers in it cannot drift from what the commands printed.
"""

import argparse
import copy
import dataclasses as dc
import json
import shutil
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from matplotlib.patches import Patch

from ..analysis.figures import plt, scenario_figure
from ..analysis.report import format_comparison, save_speed_curves
from ..analysis.speed_study import (Onset, SpeedCurve, SpeedRatio, curves_from_dict,
                                    format_speed_curves, speed_ratio)
from ..runs.compare import compare, metrics_of_text, speed_curves, variant_scenario
from ..runs.executor import dask_client, gather
from ..scenario.loader import apply_scenario_text, dump_scenario
from ..scenario.overrides import copy_field
from ..scenario.resources import diagrams_dir
from ..station.preflight import load_scenario
from . import robustness
from .robustness import PRESET, ideal_setting, preset_text

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "reproduction"
DOCUMENT = ROOT / "REPRODUCTION.md"
EXPERIMENTS = ["sim1_circle_flat", "exp1_figure_eight_flat", "exp2_arc_flat",
               "exp3_cylinder_fast", "exp4_cylinder_variable_force"]
# Exp. 3's speed curves: every form of the baseline against the hybrid controller.
SPEED = "exp3_cylinder_fast"
SPEED_VARIANTS = ("hybrid", "conventional", "conventional_damped", "conventional_pi")
SPEED_SCALES = (0.5, 0.75, 1.0, 1.1, 1.25)
# What it takes to lose contact: every variant (one factor changed) of the sensitivity study,
# down to scales slow enough to bracket the onsets of the setups that lose contact early.
SENSITIVITY = "exp3_sensitivity"
SENSITIVITY_SCALES = (0.3, 0.45, 0.6, 0.8, 1.0, 1.1)
# The same setups with Exp. 3's hybrid controller, on a grid that reaches its onsets (on the
# baseline setup it keeps contact up to scale 1.1 and meets the joint-velocity limit at 1.25).
SENSITIVITY_HYBRID = f"{SENSITIVITY}_hybrid"
SENSITIVITY_HYBRID_SCALES = (0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25)
# The PI tuning sweeps (diagrams/sweeps/<name>.yaml): scenario file and variant they tune.
TUNING = {"sim1_conventional_pi_tuning": ("sim1_circle_flat", "conventional_pi"),
          "sim1_hybrid_pi_tuning": ("sim1_circle_flat", "hybrid_pi"),
          "exp1_conventional_pi_tuning": ("exp1_figure_eight_flat", "conventional_pi"),
          "exp1_hybrid_pi_tuning": ("exp1_figure_eight_flat", "hybrid_pi"),
          "exp2_conventional_pi_tuning": ("exp2_arc_flat", "conventional_pi"),
          "exp2_hybrid_pi_tuning": ("exp2_arc_flat", "hybrid_pi"),
          "exp3_conventional_pi_tuning": ("exp3_cylinder_fast", "conventional_pi"),
          "exp3_hybrid_pi_tuning": ("exp3_cylinder_fast", "hybrid_pi"),
          "exp4_conventional_pi_tuning": ("exp4_cylinder_variable_force", "conventional_pi"),
          "exp4_hybrid_pi_tuning": ("exp4_cylinder_variable_force", "hybrid_pi")}
# The second arm (issue 21): Exp. 1 and 3 on the Franka Emika Panda (diagrams/panda/), its PIs
# tuned by the same sweeps (the LWR's grids) and the same edge rule.
PANDA = [f"panda/{name}" for name in ("exp1_figure_eight_flat", SPEED)]
PANDA_SPEED = PANDA[1]
PANDA_TUNING = {f"panda_{name}": (f"panda/{scenario}", variant)
                for name, (scenario, variant) in TUNING.items()
                if f"panda/{scenario}" in PANDA}
TUNING.update(PANDA_TUNING)
TUNING_METRIC = "force_rms_error_N"
REFERENCE_RUN = ("sim1_circle_flat", "hybrid", 0.5)  # scenario, variant, duration [s]
REFERENCE_LOGS = ("t", "q", "v", "tau_applied", "normal_force")
# The names the criteria use for the stored tables.
TABLES = {"sim1": "sim1_circle_flat", "exp1": "exp1_figure_eight_flat", "exp2": "exp2_arc_flat",
          "exp3": "exp3_cylinder_fast", "exp4": "exp4_cylinder_variable_force",
          "exp3_speed": f"{SPEED}_speed_curves", "sensitivity": f"{SENSITIVITY}_speed_curves",
          "sensitivity_hybrid": f"{SENSITIVITY_HYBRID}_speed_curves"}
# The robustness study's tables (robustness.py): its claims are judged once they are stored.
ROBUSTNESS_TABLES = {"robust": robustness.FACTORS_TABLE, "mc": robustness.MONTE_CARLO_TABLE,
                     "exp2_real_speed": robustness.speed_table("exp2_arc_flat"),
                     "exp3_real_speed": robustness.speed_table("exp3_cylinder_fast")}
TABLES.update(ROBUSTNESS_TABLES)
# The second arm's tables (reproduction/panda/): its claims are judged once they are stored.
PANDA_TABLES = {"panda_exp1": PANDA[0], "panda_exp3": PANDA[1],
                "panda_exp3_speed": f"{PANDA_SPEED}_speed_curves"}
TABLES.update(PANDA_TABLES)
SEED_LOSS_ONSET = 0.8  # [rad/s] the seed's conventional contact-loss ||qdot|| in Exp. 3
SEED_HYBRID_TOP = 2.9  # [rad/s] the seed's hybrid ||qdot|| near saturation in Exp. 3

# The error budget of the hybrid controller's force error: each experiment's `hybrid` variant
# from the ideal setting to the realistic robot with the published-figures preset, one element
# added at a time (cumulative). A step is a label and what it sets: a function of the
# experiment's own scenario (its realistic setting), or dotted fields copied from the preset.
BUDGET = "force_error_budget"
BUDGET_EXPERIMENTS = ["exp1_figure_eight_flat", "exp2_arc_flat", "exp3_cylinder_fast",
                      "exp4_cylinder_variable_force"]
BUDGET_VARIANT = "hybrid"
BUDGET_METRICS = ("force_rms_error_N", "force_max_error_N", "force_mean_error_N",
                  "contact_loss_count", "within_envelope")


def _ideal(s, real):
    return ideal_setting(s)


def _set(path: str):
    """A step that copies the dotted field `path` (any type) from the realistic scenario."""
    def step(s, real):
        s = copy.deepcopy(s)
        copy_field(s, real, path)
        return s
    return step


BUDGET_STEPS = [
    ("ideal: rigid joints with ideal torque, true contact force, no delay", [_ideal]),
    ("+ flexible-joint torque loop (3 kHz)", [_set("torque_loop")]),
    ("+ momentum observer as the force source", [_set("sensing.force_source")]),
    ("+ one tick of measurement delay (the experiments' setting)",
     [_set("sensing.measurement_delay")]),
    ("+ command delay", [_set("sensing.command_delay_ticks")]),
    ("+ model error of links and tool", [_set("controller_model.link_mass_scale"),
                                         _set("controller_model.link_inertia_scale"),
                                         _set("controller_model.link_error_std"),
                                         _set("controller_model.link_error_seed"),
                                         _set("controller_model.tool_com_offset")]),
    ("+ surface offset and tilt", [_set("controller_model.surface_offset"),
                                   _set("controller_model.surface_tilt_deg")]),
    ("+ link-side joint friction", [_set("robot.joint_friction")]),
    ("+ force bias", [_set("sensing.force_bias")]),
    ("+ sensor noise (joint position, velocity, torque)",
     [_set("sensing.position_noise_std"), _set("sensing.velocity_noise_std"),
      _set("sensing.torque_noise_std")]),
]
BUDGET_REALISTIC_STEP = 3  # the step that is the experiment as stored in its own table


def budget_scenarios(name: str) -> list:
    """The cumulative scenarios of BUDGET_STEPS on experiment `name`'s hybrid variant; the
    last is the realistic robot with the whole preset (checked: no preset field is left
    out), the step BUDGET_REALISTIC_STEP the experiment itself (checked)."""
    experiment = variant_scenario(load_scenario(diagrams_dir() / f"{name}.yaml"),
                                  BUDGET_VARIANT)
    real = apply_scenario_text(experiment, preset_text(), PRESET)
    scenarios, s = [], experiment
    for i, (_, steps) in enumerate(BUDGET_STEPS):
        for step in steps:
            s = step(s, real)
        scenarios.append(s)
    for i, expected in ((BUDGET_REALISTIC_STEP, experiment), (-1, real)):
        if dump_scenario(scenarios[i]) != dump_scenario(expected):
            raise AssertionError(f"{name}: budget step {BUDGET_STEPS[i][0]!r} is not the "
                                 "scenario it stands for")
    return scenarios


def run_budget(results: Path = RESULTS, log=print, workers: int | None = None) -> None:
    """Every step of the budget on every experiment, on a LocalCluster; stores
    `results/force_error_budget.json`: experiment -> step -> BUDGET_METRICS."""
    texts = [(name, label, dump_scenario(s)) for name in BUDGET_EXPERIMENTS
             for (label, _), s in zip(BUDGET_STEPS, budget_scenarios(name))]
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


def format_budget(table: dict) -> str:
    """The budget as a Markdown table: one row per step, the force RMS error per experiment
    (with the change from the row above)."""
    names = list(table)
    lines = ["| step (cumulative) | " + " | ".join(names) + " |",
             "|---|" + "---|" * len(names)]
    previous = {}
    for label in table[names[0]]:
        cells = []
        for name in names:
            m = table[name][label]
            rms = m["force_rms_error_N"]
            cell = f"{rms:.3f}"
            if name in previous:
                cell += f" ({rms - previous[name]:+.3f})"
            if m["contact_loss_count"]:
                cell += f", {m['contact_loss_count']} contact losses"
            if not m["within_envelope"]:
                cell += ", outside the envelope"
            previous[name] = rms
            cells.append(cell)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _budget_section(results: Path) -> list[str]:
    path = results / f"{BUDGET}.json"
    if not path.is_file():
        return []
    table = json.loads(path.read_text())
    return ["## Error budget of the hybrid controller's force error", "",
            "The `hybrid` variant of each experiment, from the ideal setting to the realistic "
            "robot, one element added at a time and kept (cumulative): the torque loop, the "
            "force source and the measurement delay of the experiments' own setting (the "
            f"fourth row is the experiment as in its table), then each imperfection of the "
            f"published-figures preset `diagrams/{PRESET}` (its values and their sources: "
            "`docs/realistic-robot.md`). Force RMS error [N] over the path phase, and in "
            "brackets what the step adds (`python -m hfic_drake.reproduction --budget "
            f"--workers 2`; table `reproduction/{BUDGET}.json`).", "",
            format_budget(table), ""]


# Where our setup differs from the seed's, for every row.
DIFFERENCES = (
    "compliant hydroelastic ball pad (E = 3 MPa, ~1 mm at 10 N) instead of a rigid "
    "constraint; our LWR IV+ model from public data (CAD inertias, B_theta = B/4, joint "
    "stiffness 2e3-1e4 Nm/rad chosen); cylinder radius 0.10 m; paths of our own design")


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


def run_all(results: Path = RESULTS, log=print, workers: int | None = None,
            only: list[str] | None = None) -> None:
    """Every stored run (or those of the scenario files `only` names), on a LocalCluster of
    `workers` processes (default: the cores)."""
    results.mkdir(parents=True, exist_ok=True)
    if only is None or REFERENCE_RUN[0] in only:
        store_reference_run(results)
    with dask_client(workers) as client:
        for name in [n for n in EXPERIMENTS + PANDA if only is None or n in only]:
            scenario = load_scenario(diagrams_dir() / f"{name}.yaml")
            runs = compare(scenario, log=log, client=client)
            table = {variant: metrics for variant, (_, metrics) in runs.items()}
            (results / name).parent.mkdir(parents=True, exist_ok=True)
            (results / f"{name}.json").write_text(json.dumps(table, indent=2) + "\n")
            scenario_figure({v: r for v, (r, _) in runs.items()}, scenario, name,
                            results / f"{name}.png")
            log(format_comparison(table))
        for name in [n for n in (SPEED, PANDA_SPEED) if only is None or n in only]:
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
        sensitivity_figure(results)


def sensitivity_scenario(name: str):
    """The sensitivity study's scenario: as its file holds it (the conventional controller),
    or, for SENSITIVITY_HYBRID, with the controller of Exp. 3's `hybrid` variant (the same
    settings; the study's variants change the setup, never the controller)."""
    scenario = load_scenario(diagrams_dir() / f"{SENSITIVITY}.yaml")
    if name == SENSITIVITY:
        return scenario
    hybrid = variant_scenario(load_scenario(diagrams_dir() / f"{SPEED}.yaml"), "hybrid")
    return dc.replace(scenario, controller=hybrid.controller)


def tune_all(results: Path = RESULTS, workers: int | None = None, log=print,
             only: list[str] | None = None) -> None:
    """The PI tuning sweeps (of the scenario files `only` names) into
    `results/tuning/<sweep>/`, each grid widened by the edge rule (`widened_grid`) until the
    choice is interior or at the validator's range limit; prints each one's choice."""
    from ..runs.sweep import run_sweep, runs_belong

    with dask_client(workers) as client:
        for name in [n for n, (scenario, _) in TUNING.items()
                     if only is None or scenario in only]:
            folder = results / "tuning" / name
            grid = start = {p: sorted(map(float, v))
                            for p, v in _tuning_sweep(name).spec.grid.items()}
            if (folder / "sweep.json").is_file():
                # Resumes from the widest grid already run (the rule only ever adds values),
                # unless the runs are of another version of the scenario file.
                stored = tuning_grid(results, name)
                grid = {p: sorted(set(v) | set(stored.get(p, ()))) for p, v in start.items()}
                if not runs_belong(folder, _tuning_sweep(name, grid)):
                    log(f"{folder}: its runs are of another version of the scenario (or of "
                        "the sweep file); tuning anew")
                    shutil.rmtree(folder)
                    grid = start
            while True:
                run_sweep(_tuning_sweep(name, grid), folder, client)
                gains, valid = tuned_gains(results, name)
                wider = widened_grid(name, grid, gains)
                log(f"{name}: {gains}" + ("" if valid else " (no valid run)")
                    + ("" if wider == grid else f"; on the grid's edge: widened to {wider}"))
                if wider == grid:
                    break
                grid = wider


def _tuning_sweep(name: str, grid: dict[str, list[float]] | None = None):
    """The tuning sweep file `name`, resolved by load_sweep, with its grid replaced by
    `grid` if given."""
    from ..runs.sweep import load_sweep

    return load_sweep(diagrams_dir() / "sweeps" / f"{name}.yaml", grid=grid)


def tuning_grid(results: Path, name: str) -> dict[str, list[float]]:
    """The grid a stored tuning sweep ran: each parameter's values."""
    from ..runs.sweep import SweepResult

    frame = SweepResult.load(results / "tuning" / name)
    return {p: sorted(float(v) for v in frame[p].unique())
            for p in _tuning_parameters(results, name)}


def _half_decade_step(value: float, up: bool) -> float | None:
    """The neighbour of `value` on the tuning grids' sequence 0, ..., 0.3, 1, 3, 10, 30, ...;
    0 has none (a negative gain is outside every validator range)."""
    if value <= 0.0:
        return None
    exponent = int(np.floor(np.log10(value) + 1e-9))
    mantissa = round(value / 10.0 ** exponent, 6)
    if mantissa not in (1.0, 3.0):
        raise ValueError(f"tuning grid value {value:g} is not on the sequence 1, 3, 10, 30")
    steps = {(1.0, True): 3.0, (3.0, True): 10.0, (1.0, False): 0.3, (3.0, False): 1.0}
    return float(f"{steps[mantissa, up] * 10.0 ** exponent:.6g}")


def widened_grid(name: str, grid: dict[str, list[float]], chosen: dict[str, float]) -> dict:
    """The edge rule, the same for every tuning sweep: where the chosen value of a parameter
    is its grid's smallest or largest value, the grid gains the next value past that edge
    (`_half_decade_step`) unless the scenario's validator rejects it (its range limit).
    Returns `grid` unchanged when the choice is interior (or at the limits)."""
    from ..scenario.schema import ScenarioError

    scenario_name, variant = TUNING[name]
    base = load_scenario(diagrams_dir() / f"{scenario_name}.yaml")
    wider = {p: list(v) for p, v in grid.items()}
    for path, values in grid.items():
        for edge, up in ((min(values), False), (max(values), True)):
            step = _half_decade_step(edge, up) if chosen[path] == edge else None
            if step is None:
                continue
            try:
                variant_scenario(base, variant, {path: step})
            except ScenarioError:
                continue  # the validator's range limit
            wider[path] = sorted(wider[path] + [step])
    return wider


def tuned_gains(results: Path, name: str) -> tuple[dict, bool]:
    """The tuning sweep's choice and whether it is valid: the parameters of its valid run
    (no contact-loss phase, inside the envelope) with the lowest force RMS error; if no run
    is valid, of the run without contact loss (else of any run) with the lowest force RMS
    error: the same rule for every controller (the variant is then flagged in the tables)."""
    from ..runs.sweep import SweepResult, best_points

    frame = SweepResult.load(results / "tuning" / name)
    best = best_points(frame, TUNING_METRIC, valid_only=True)
    valid = not best.empty
    if not valid:
        kept = frame[frame["contact_loss_count"] == 0]
        best = best_points(kept if not kept.empty else frame, TUNING_METRIC)
    row = best.iloc[0]
    return {p: float(row[p]) for p in _tuning_parameters(results, name)}, valid


def _tuning_parameters(results: Path, name: str) -> list[str]:
    return json.loads((results / "tuning" / name / "sweep.json").read_text())["parameters"]


def scenario_gains(name: str, results: Path = RESULTS) -> dict:
    """The tuned parameters as the scenario file's variant holds them now."""
    from ..scenario.overrides import get_field

    scenario_name, variant = TUNING[name]
    scenario = variant_scenario(load_scenario(diagrams_dir() / f"{scenario_name}.yaml"),
                                variant)
    return {p: float(get_field(scenario, p)) for p in _tuning_parameters(results, name)}


def _load(results: Path, name: str) -> dict:
    return json.loads((results / f"{name}.json").read_text())


def _namespace(value):
    """Nested JSON objects as attribute namespaces, for the criteria's expressions."""
    if isinstance(value, dict):
        return SimpleNamespace(**{k: _namespace(v) for k, v in value.items()})
    if isinstance(value, list):
        return [_namespace(v) for v in value]
    return value


def stored_tables(results: Path = RESULTS) -> dict[str, SimpleNamespace]:
    """The names the criteria use: one per stored table (the robustness study's and the
    second arm's, once they have run)."""
    optional = set(ROBUSTNESS_TABLES) | set(PANDA_TABLES)
    return {alias: _namespace(_load(results, name)) for alias, name in TABLES.items()
            if alias not in optional or (results / f"{name}.json").is_file()}


CRITERION_BUILTINS = {"__builtins__": {}, "abs": abs, "min": min}


def evaluate(criterion: str, tables: dict) -> bool:
    """One written criterion (a Python comparison over the stored tables) evaluated."""
    return bool(eval(criterion, CRITERION_BUILTINS, tables))  # noqa: S307


# The verdicts, as the document writes them.
YES, NO, UNDECIDED = "yes", "**no**", "undecided"
# When a claim can be judged: a run whose metrics a criterion compares left the robot's
# envelope (a joint-velocity or torque limit reached, or the safety reflex stopped it) ran
# under other conditions than the rest, so its force error is not comparable and the claim is
# undecided, whatever its criteria give.
UNDECIDED_RULE = (
    "A claim is **undecided** when a run that its criteria compare left the robot's envelope "
    "(a joint-velocity or torque limit reached, or the safety reflex stopped it): that run's "
    "force error was made under other conditions and is not comparable. The condition is "
    "written out as `<table>.<variant>.within_envelope` for every compared run; only when all "
    "hold do the criteria decide yes or no. The speed curves apply the same rule themselves "
    "(a run outside the envelope ends a curve), so their claim has no such condition.")


@dc.dataclass
class Claim:
    """A row of the document: the seed's claim, the criteria that decide it (each a
    comparison over the stored tables; all must hold), the runs they compare (each must stay
    inside the envelope for the claim to be judged), what we measure, and, where it does not
    hold, why."""

    claim: str
    criteria: list[str]
    measured: str
    command: str
    why_not: str = ""
    compared: list[str] = dc.field(default_factory=list)  # "<table>.<variant>"

    @property
    def conditions(self) -> list[str]:
        """What must hold for the claim to be judged at all (UNDECIDED_RULE)."""
        return [f"{run}.within_envelope" for run in self.compared]

    def verdict(self, tables: dict) -> str:
        if not all(evaluate(c, tables) for c in self.conditions):
            return UNDECIDED
        return YES if all(evaluate(c, tables) for c in self.criteria) else NO

    def reason(self, tables: dict) -> str:
        """Why the claim is not judged, or the criteria that fail, and why."""
        outside = [c for c in self.conditions if not evaluate(c, tables)]
        failed = [c for c in self.criteria if not evaluate(c, tables)]
        because = self.why_not or "fails " + ", ".join(f"`{c}`" for c in failed)
        if outside:
            return (", ".join(_envelope_text(tables, c) for c in outside) + ": not "
                    "comparable; the criteria alone would give "
                    + (f"no ({because})" if failed else "yes") + ".")
        return ("fails " + ", ".join(f"`{c}`" for c in failed)
                + (f"; {self.why_not}." if self.why_not else "."))


def _run_of(tables: dict, run: str):
    """The stored run a criterion names, `<table>.<variant>[.<factor>.<level>]`."""
    table, *path = run.split(".")
    node = tables[table]
    for name in path:
        node = getattr(node, name)
    return node


def _envelope_text(tables: dict, condition: str) -> str:
    """`exp1.conventional.within_envelope` as "exp1.conventional left the envelope (joint
    velocity)"."""
    run = condition.removesuffix(".within_envelope")
    return f"{run} left the envelope ({_run_of(tables, run).envelope_violation})"


def _rms(t, variant):
    return f"{getattr(t, variant).force_rms_error_N:.3f} N"


def _conventional_forms(table) -> list[str]:
    """The forms of the baseline that a table holds."""
    return [n for n in ("conventional", "conventional_damped", "conventional_pi")
            if hasattr(table, n)]


def _best_conventional(alias: str, table) -> str:
    """The criterion's expression of the best form of the baseline: the fair comparison."""
    forms = _conventional_forms(table)
    return "min(" + ", ".join(f"{alias}.{n}.force_rms_error_N" for n in forms) + ")"


def _runs(alias: str, table, *variants: str) -> list[str]:
    """`<alias>.<variant>` of the named variants and of every form of the baseline a table
    holds: the runs whose metrics a claim's criteria compare."""
    return [f"{alias}.{n}" for n in (*variants, *_conventional_forms(table))]


def _forms_text(table) -> str:
    return ", ".join(f"{n} {_rms(table, n)}" for n in _conventional_forms(table))


def _baseline_reason(table, hybrid: str = "hybrid") -> str:
    """Why a claim of superiority over the baseline fails: its best form, and the forms that
    left the envelope."""
    forms = _conventional_forms(table)
    best = min(forms, key=lambda n: getattr(table, n).force_rms_error_N)
    h = getattr(table, hybrid).force_rms_error_N
    b = getattr(table, best).force_rms_error_N
    outside = [n for n in forms if not getattr(table, n).within_envelope]
    return (f"the best form of the baseline, {best} ({b:.3f} N), has {b / h:.2f} times the "
            f"{hybrid} controller's force RMS error ({h:.3f} N)"
            + (f"; {', '.join(outside)} left the robot's envelope (joint velocity at its "
               f"limit)" if outside else ""))


def _onset_text(o) -> str:
    if o is None:
        return "none on the grid"
    return (f"scale {o.speed_scale:.2f}: ||qdot|| {o.joint_speed_norm_rad_s:.2f} rad/s, TCP "
            f"{o.tcp_speed_m_s:.3f} m/s, {o.tcp_angular_speed_rad_s:.2f} rad/s")


def fig8_criteria(alias: str) -> list[str]:
    """The seed's Fig. 8 numbers as criteria over the speed curves `alias`: the conventional
    contact-loss onset near 0.8 rad/s, none for the hybrid controller, which keeps contact up
    to ~2.9 rad/s, and their ratio."""
    c, h = f"{alias}.curves.conventional", f"{alias}.curves.hybrid"
    return [f"{c}.loss_onset is not None and {c}.loss_onset.joint_speed_norm_rad_s <= 1.5",
            f"{h}.loss_onset is None",
            f"{h}.kept_up_to is not None and "
            f"abs({h}.kept_up_to.joint_speed_norm_rad_s - 2.9) <= 0.25 * 2.9",
            f"{alias}.ratio.value is not None and {alias}.ratio.value >= 2"]


def fig8_measured(speed) -> str:
    cs, hs = speed.curves.conventional, speed.curves.hybrid
    ratio = getattr(speed, "ratio", None)
    return (f"speed curves: conventional contact-loss onset {_onset_text(cs.loss_onset)}, "
            f"actuator-limit onset {_onset_text(cs.actuator_onset)}; hybrid contact-loss "
            f"onset {_onset_text(hs.loss_onset)}, contact kept up to "
            f"{_onset_text(hs.kept_up_to)}; joint-speed ratio: "
            + (ratio.text if ratio else "n/a"))


def fig8_reason(speed) -> str:
    cs = speed.curves.conventional
    return ("the conventional controller " + (
        f"loses contact first at ||qdot|| {cs.loss_onset.joint_speed_norm_rad_s:.2f} rad/s"
        if cs.loss_onset else
        "never loses contact inside the robot's envelope on the grid (its actuator-limit "
        "onset: " + _onset_text(cs.actuator_onset) + ")")
        + f", against the seed's {SEED_LOSS_ONSET} rad/s")


def claims(t: dict) -> list[Claim]:
    """The seed's Section IV claims with criteria from the seed's own numbers."""
    sim1, exp1, exp2, exp3, exp4, speed = (t["sim1"], t["exp1"], t["exp2"], t["exp3"],
                                           t["exp4"], t["exp3_speed"])
    return [
        Claim("Sim. 1 (Fig. 3): the hybrid law tracks the force with (theoretically) zero "
              "error; dropping qdot in the last term of (19) degrades it",
              ["sim1.hybrid.force_rms_error_N <= 0.005 * 10.0",  # 0.5 % of F_des = 10 N
               "sim1.hybrid_no_velocity_term.force_rms_error_N "
               ">= 10 * sim1.hybrid.force_rms_error_N"],
              f"force RMS error: hybrid {_rms(sim1, 'hybrid')}, qdot = 0 ablation "
              f"{_rms(sim1, 'hybrid_no_velocity_term')}; baseline {_forms_text(sim1)}; peak "
              f"TCP speed {sim1.hybrid.peak_tcp_speed_m_s:.2f} m/s",
              compare_cmd("sim1_circle_flat"),
              compared=["sim1.hybrid", "sim1.hybrid_no_velocity_term"]),
        Claim("Sim. 1, decoupling (Section III): the force subspace is dynamically decoupled "
              "from the motion subspace, so the force tracking does not depend on the "
              "impedance or the speed of the motion",
              ["abs(sim1.hybrid_double_stiffness.force_rms_error_N "
               "- sim1.hybrid.force_rms_error_N) <= 0.02",
               "abs(sim1.hybrid.force_rms_error_N "
               "- sim1.hybrid_half_speed.force_rms_error_N) <= 0.02"],
              f"hybrid force RMS error: {_rms(sim1, 'hybrid')}; with K_x doubled "
              f"{_rms(sim1, 'hybrid_double_stiffness')}; at half the speed "
              f"{_rms(sim1, 'hybrid_half_speed')}",
              compare_cmd("sim1_circle_flat"),
              compared=["sim1.hybrid", "sim1.hybrid_double_stiffness",
                        "sim1.hybrid_half_speed"]),
        exp1_claim("exp1", exp1, "exp1_figure_eight_flat"),
        Claim("Exp. 2 (Fig. 5): force-feedback gains reduce the conventional error; the "
              "hybrid error is lower than the conventional one with and without them",
              ["exp2.conventional_pi.force_rms_error_N < exp2.conventional.force_rms_error_N",
               "exp2.hybrid.force_rms_error_N < exp2.conventional_pi.force_rms_error_N",
               "exp2.hybrid_pi.force_rms_error_N < exp2.conventional_pi.force_rms_error_N",
               "abs(exp2.hybrid_pi.force_rms_error_N - exp2.hybrid.force_rms_error_N) "
               "<= 0.2 * exp2.hybrid.force_rms_error_N"],
              f"force RMS error: hybrid {_rms(exp2, 'hybrid')}, with its PI (20) "
              f"{_rms(exp2, 'hybrid_pi')}; baseline {_forms_text(exp2)} (both PIs tuned by "
              f"the same sweep grid, section Tuning)",
              compare_cmd("exp2_arc_flat"),
              why_not=_baseline_reason(exp2) + f"; with its tuned PI the hybrid controller "
              f"has {_rms(exp2, 'hybrid_pi')}",
              compared=["exp2.hybrid", "exp2.hybrid_pi", "exp2.conventional",
                        "exp2.conventional_pi"]),
        *exp3_claims("exp3", exp3, "exp3_speed", speed, SPEED),
        Claim("Exp. 4 (Fig. 9-10): a desired force varied between 5 and 10 N is tracked on "
              "the curved surface along a complex path",
              ["exp4.hybrid.desired_force_min_N <= 5.0",
               "exp4.hybrid.desired_force_max_N >= 10.0",
               "exp4.hybrid.force_rms_error_N <= 0.05 * exp4.hybrid.desired_force_mean_N",
               f"exp4.hybrid.force_rms_error_N <= 0.5 * {_best_conventional('exp4', exp4)}"],
              f"F_des {exp4.hybrid.desired_force_min_N:.1f} ... "
              f"{exp4.hybrid.desired_force_max_N:.1f} N (mean "
              f"{exp4.hybrid.desired_force_mean_N:.2f} N); force RMS error hybrid "
              f"{_rms(exp4, 'hybrid')} (max {exp4.hybrid.force_max_error_N:.2f} N); baseline "
              f"{_forms_text(exp4)}; observer as the only force source",
              compare_cmd("exp4_cylinder_variable_force"), why_not=_baseline_reason(exp4),
              compared=_runs("exp4", exp4, "hybrid")),
    ] + (robustness_claims(t) if set(ROBUSTNESS_TABLES) <= set(t) else []) \
        + (panda_claims(t) if set(PANDA_TABLES) <= set(t) else [])


def compare_cmd(scenario: str) -> str:
    return f"`hfic compare diagrams/{scenario}.yaml`"


def exp1_claim(alias: str, exp1, scenario: str, arm: str = "") -> Claim:
    """Exp. 1's claim on the table `alias` (`exp1`, or the second arm's, `arm` naming it)."""
    return Claim(
        f"{arm}Exp. 1 (Fig. 4): figure-eight at ~0.55 m/s on the flat surface; the hybrid "
        "force tracking is superior to the conventional one",
        [f"abs({alias}.hybrid.peak_tcp_speed_m_s - 0.55) <= 0.1 * 0.55",
         f"{alias}.hybrid.force_rms_error_N <= 0.5 * {_best_conventional(alias, exp1)}"],
        f"peak TCP speed {exp1.hybrid.peak_tcp_speed_m_s:.2f} m/s; force RMS error "
        f"hybrid {_rms(exp1, 'hybrid')}; baseline {_forms_text(exp1)}",
        compare_cmd(scenario), why_not=_baseline_reason(exp1),
        compared=_runs(alias, exp1, "hybrid"))


def exp3_claims(alias: str, exp3, speed_alias: str, speed, scenario: str, arm: str = "",
                sensitivity_study: bool = True) -> list[Claim]:
    """Exp. 3's two claims, contact kept on the cylinder and Fig. 8's speeds, on the tables
    `alias` and `speed_alias` (Exp. 3's, or the second arm's, `arm` naming it; the reasons
    point to the sensitivity study where the arm has one)."""
    c3, h3 = exp3.conventional, exp3.hybrid
    section = " (section What it takes to lose contact)" if sensitivity_study else ""
    setups = (" (the setups of the sensitivity study where it does, with both controllers' "
              "onsets and their ratio: section What it takes to lose contact)"
              if sensitivity_study else "")
    return [
        Claim(f"{arm}Exp. 3 (Fig. 6-8): on the cylinder the conventional controller loses "
              "contact repeatedly in the fast phases (lift-off and impacts), the hybrid one "
              "does not",
              [f"{alias}.conventional.lift_off_count >= 2",
               f"{alias}.hybrid.contact_loss_count == 0", f"{alias}.hybrid.lift_off_count == 0"],
              f"conventional (literal eq. (5)): {c3.contact_loss_count} contact-loss phases, "
              f"{c3.lift_off_count} visible lift-offs, min force {c3.min_force_N:.2f} N, max "
              f"pad gap {1e3 * c3.max_lift_off_m:.2f} mm; hybrid: {h3.contact_loss_count} "
              f"phases, min force {h3.min_force_N:.2f} N; force RMS error hybrid "
              f"{_rms(exp3, 'hybrid')}, baseline {_forms_text(exp3)}; peak ||qdot|| "
              f"{h3.peak_joint_speed_norm_rad_s:.2f} rad/s",
              compare_cmd(scenario),
              why_not=f"the conventional controller's force falls to {c3.min_force_N:.2f} N "
              f"at worst and its pad rises at most {1e3 * c3.max_lift_off_m:.2f} mm off the "
              f"surface ({c3.lift_off_count} visible lift-offs): at these joint speeds the "
              f"coupling that the conventional law neglects does not overcome F_des on "
              f"this setup{section}",
              compared=[f"{alias}.conventional", f"{alias}.hybrid"]),
        Claim(f"{arm}Exp. 3 (Fig. 8): the conventional controller loses contact from "
              "~0.8 rad/s joint-velocity norm (TCP 0.05 m/s, 0.8 rad/s); the hybrid one "
              "reaches ~2.9 rad/s near saturation",
              fig8_criteria(speed_alias), fig8_measured(speed),
              f"`hfic speed-limit diagrams/{scenario}.yaml --variants "
              f"{','.join(SPEED_VARIANTS)} --scales {','.join(f'{x:g}' for x in SPEED_SCALES)}`",
              why_not=fig8_reason(speed) + setups),
    ]


def panda_claims(t: dict) -> list[Claim]:
    """The same criteria on the second arm's tables (section On a second arm)."""
    arm = "Panda, "
    return [exp1_claim("panda_exp1", t["panda_exp1"], PANDA[0], arm),
            *exp3_claims("panda_exp3", t["panda_exp3"], "panda_exp3_speed",
                         t["panda_exp3_speed"], PANDA_SPEED, arm, sensitivity_study=False)]


# How the robustness claims read the seed's words: a factor "degrades" the force tracking
# when it adds at least DEGRADES of the error without it; a remedy "recovers most" of a
# degradation when it removes at least RECOVERS of what was added.
DEGRADES, RECOVERS = 0.2, 0.5


ROBUSTNESS_COMMAND = "`python -m hfic_drake.reproduction --robustness`"


def robustness_criteria() -> list[tuple[str, list[str], list[str]]]:
    """The seed's claims tested on the realistic robot (robustness.py): each claim, its
    criteria and the runs they compare; written before the study ran, and not changed
    after its results (REPRODUCTION.md would say what and why)."""
    r, rms = "robust.exp1", "force_rms_error_N"
    ideal, nominal, model = (f"{r}.hybrid.ideal.{rms}", f"{r}.hybrid.nominal.{rms}",
                             f"{r}.hybrid.model_error.preset.{rms}")
    damped = "exp2_real_speed.curves.conventional_damped.kept_up_to"
    pi = "exp2_real_speed.curves.conventional_pi.kept_up_to"
    return [
        ("Exp. 1 on the realistic robot (Sec. IV): unmodelled dynamics (flexible joints, "
         "observer, delay) and model error degrade the hybrid controller's force tracking, "
         "and the additional term (20) recovers most of it",
         [f"{nominal} >= {1 + DEGRADES} * {ideal}", f"{model} >= {1 + DEGRADES} * {nominal}",
          f"{r}.hybrid_pi.nominal.{rms} - {ideal} <= {RECOVERS} * ({nominal} - {ideal})",
          f"{r}.hybrid_pi.model_error.preset.{rms} - {ideal} <= {RECOVERS} * ({model} - "
          f"{ideal})"],
         [f"{r}.hybrid.ideal", f"{r}.hybrid.nominal", f"{r}.hybrid.model_error.preset",
          f"{r}.hybrid_pi.nominal", f"{r}.hybrid_pi.model_error.preset"]),
        ("Exp. 2 on the realistic robot: force-feedback gains lower the speed up to which the "
         "conventional controller keeps contact (instabilities of the added PI)",
         [f"{damped} is not None and ({pi} is None or {pi}.speed_scale < "
          f"{damped}.speed_scale)"], []),
        ("Exp. 3 on the realistic robot (Fig. 8): the conventional controller loses contact "
         "from ~0.8 rad/s joint-velocity norm, the hybrid one keeps it up to ~2.9 rad/s",
         fig8_criteria("exp3_real_speed"), []),
    ]


def robustness_claims(t: dict) -> list[Claim]:
    """robustness_criteria as rows of the document, with what the stored study measured."""
    (c1, k1, r1), (c2, k2, _), (c3, k3, _) = robustness_criteria()
    return [Claim(c1, k1, _exp1_robust_measured(t), ROBUSTNESS_COMMAND, compared=r1,
                  why_not=_exp1_robust_reason(t)),
            Claim(c2, k2, _exp2_robust_measured(t), ROBUSTNESS_COMMAND,
                  why_not=_exp2_robust_reason(t)),
            Claim(c3, k3, fig8_measured(t["exp3_real_speed"]), ROBUSTNESS_COMMAND,
                  why_not=fig8_reason(t["exp3_real_speed"]))]


def _exp1_robust_measured(t: dict) -> str:
    settings = (("ideal setting", "ideal"), ("the experiment", "nominal"),
                ("model error at the preset", "model_error.preset"))
    return ("force RMS error on Exp. 1: " + "; ".join(
        f"{v}, {label} {_run_of(t, f'robust.exp1.{v}.{run}').force_rms_error_N:.3f} N"
        for v in ("hybrid", "hybrid_pi") for label, run in settings)
        + f"; (20) with the gains its sweep chose: {_tuned_text('exp1_hybrid_pi_tuning')}")


def _tuned_text(sweep: str) -> str:
    """The gains a tuning sweep chose, as its scenario file holds them: "kp 1, ki 0"."""
    return ", ".join(f"{p.rsplit('.', 1)[-1]} {v:g}" for p, v in scenario_gains(sweep).items())


def _exp1_robust_reason(t: dict) -> str:
    e = t["robust"].exp1
    ideal = e.hybrid.ideal.force_rms_error_N

    def removed(without, with_pi):
        return 1.0 - (with_pi.force_rms_error_N - ideal) / (without.force_rms_error_N - ideal)

    return (f"(20) with the gains its sweep chose ({_tuned_text('exp1_hybrid_pi_tuning')}) "
            f"removes {removed(e.hybrid.nominal, e.hybrid_pi.nominal):.0%} of what the "
            f"flexible joints, the observer and the delay add to the ideal setting's error and "
            f"{removed(e.hybrid.model_error.preset, e.hybrid_pi.model_error.preset):.0%} of what "
            f"the model error at the preset adds, against the {RECOVERS:.0%} the criterion asks")


def _exp2_robust_reason(t: dict) -> str:
    curves = t["exp2_real_speed"].curves
    top = curves.conventional_damped.scales[-1]
    rms = {v: c.metrics[c.scales.index(1.0)].force_rms_error_N for v, c in vars(curves).items()}
    return (f"neither form of the baseline loses contact or meets an actuator limit on the grid "
            f"(up to speed scale {top:g}), so the gains cost no speed there; at scale 1 they "
            f"lower its error from {rms['conventional_damped']:.3f} N to "
            f"{rms['conventional_pi']:.3f} N (hybrid {rms['hybrid']:.3f} N)")


def _exp2_robust_measured(t: dict) -> str:
    curves = t["exp2_real_speed"].curves
    return "contact kept up to (speed scale, ||qdot||): " + "; ".join(
        f"{v} " + ("none (fails at the slowest scale)" if c.kept_up_to is None else
                   f"{c.kept_up_to.speed_scale:g}, {c.kept_up_to.joint_speed_norm_rad_s:.2f} "
                   f"rad/s") + (f", then {c.actuator_onset.what}" if c.actuator_onset and
                                c.loss_onset is None else
                                ", then contact loss" if c.loss_onset else "")
        for v, c in vars(curves).items())


def stored_curves(name: str, results: Path = RESULTS) -> dict[str, SpeedCurve]:
    """The speed curves of a stored `<name>_speed_curves.json`, by variant."""
    return curves_from_dict(_load(results, f"{name}_speed_curves"))


@dc.dataclass
class LikeForLike:
    """One setup of the sensitivity study run by both controllers."""

    setup: str
    conventional: SpeedCurve
    hybrid: SpeedCurve

    def conventional_bound(self) -> bool:
        """Lost contact already at the slowest scale: its onset is only an upper bound."""
        return (self.conventional.loss_onset() is not None
                and self.conventional.kept_up_to() is None)

    def hybrid_onset(self) -> Onset | None:
        """The hybrid controller's first onset: contact loss or actuator limit."""
        return self.hybrid.loss_onset() or self.hybrid.actuator_onset()

    def ratio(self) -> SpeedRatio:
        """speed_ratio (hybrid over conventional), also a lower bound where the
        conventional onset is an upper bound."""
        ratio = speed_ratio(self.hybrid, self.conventional)
        return dc.replace(ratio, lower_bound=ratio.lower_bound or (
            ratio.value is not None and self.conventional_bound()))

    def scale_ratio(self) -> float | None:
        """The same ratio in path speed (speed scales): the hybrid controller's peak
        ||qdot|| is lower than the conventional one's at the same path speed, as it tracks
        the path more closely."""
        lost, kept = self.conventional.loss_onset(), self.hybrid.kept_up_to()
        return None if lost is None or kept is None else kept.speed_scale / lost.speed_scale


def like_for_like(results: Path = RESULTS) -> list[LikeForLike]:
    conventional = stored_curves(SENSITIVITY, results)
    hybrid = stored_curves(SENSITIVITY_HYBRID, results)
    return [LikeForLike(n, c, hybrid[n]) for n, c in conventional.items()]


def _qdot(o: Onset) -> str:
    return f"{o.joint_speed_norm_rad_s:.2f} rad/s (scale {o.speed_scale:.2f})"


def _ratio_text(row: LikeForLike, value: float | None = None) -> str:
    """The ||qdot|| ratio (or `value`, a ratio of the same kind) with its bound."""
    ratio = row.ratio()
    if ratio.value is None:
        return "none: the conventional controller keeps contact inside the envelope"
    if row.hybrid.kept_up_to() is None:
        return "0: the hybrid controller fails already at its slowest scale"
    return f"{'>= ' if ratio.lower_bound else ''}{ratio.value if value is None else value:.2f}"


def _like_for_like_rows(rows: list[LikeForLike]) -> list[str]:
    out = ["| setup | conventional: contact-loss onset | hybrid: first onset | hybrid: contact "
           "kept up to | ratio of ||qdot|| (hybrid kept / conventional lost) | ratio of path "
           "speeds (scales) |", "|---|---|---|---|---|---|"]
    for row in rows:
        lost, first, kept = (row.conventional.loss_onset(), row.hybrid_onset(),
                             row.hybrid.kept_up_to())
        if lost is None:
            conventional = "none inside the envelope"
        else:
            conventional = (("<= " if row.conventional_bound() else "") + _qdot(lost)
                            + (" (lost at the slowest scale)" if row.conventional_bound()
                               else ""))
        hybrid = ("none on the grid" if first is None else
                  ("contact loss" if first.what == "contact loss" else
                   f"actuator limit ({first.what})") + f" at {_qdot(first)}")
        out.append(f"| {row.setup} | {conventional} | {hybrid} | "
                   f"{'-' if kept is None else _qdot(kept)} | {_ratio_text(row)} | "
                   + ("-" if row.scale_ratio() is None else
                      _ratio_text(row, row.scale_ratio())) + " |")
    return out


def _ratio_statement(rows: list[LikeForLike]) -> str:
    """Which part of the seed's ratio the study reproduces, from its numbers."""
    seed = SEED_HYBRID_TOP / SEED_LOSS_ONSET
    lost = [r for r in rows if r.conventional.loss_onset() is not None]
    if not lost:
        return (f"In none of the {len(rows)} setups does the conventional controller lose "
                f"contact inside the robot's envelope: each factor alone leaves its onset "
                f"above the joint speeds the arm can reach on this path, so neither the "
                f"seed's onset at {SEED_LOSS_ONSET} rad/s nor its {seed:.1f}x ratio is "
                f"reproduced.")
    lowest = min(lost, key=lambda r: r.conventional.loss_onset().joint_speed_norm_rad_s)
    text = (f"Inside the robot's envelope the conventional controller loses contact in "
            f"{len(lost)} of {len(rows)} setups ({', '.join(r.setup for r in lost)}); its "
            f"lowest onset is {'at or below ' if lowest.conventional_bound() else ''}"
            f"{lowest.conventional.loss_onset().joint_speed_norm_rad_s:.2f} rad/s "
            f"({lowest.setup}), against the seed's {SEED_LOSS_ONSET} rad/s. In those setups "
            f"the ||qdot|| ratio is " + ", ".join(f"{_ratio_text(r)} ({r.setup})" for r in lost)
            + f" (the seed: {seed:.1f}); the hybrid controller's first onset there is ")
    kinds = {}
    for r in lost:
        first = r.hybrid_onset()
        kind = ("none on the grid" if first is None else "contact loss"
                if first.what == "contact loss" else "the actuator limit")
        kinds.setdefault(kind, []).append(r.setup)
    text += "; ".join(f"{k} in {', '.join(v)}" for k, v in kinds.items()) + ". "
    beyond = [r.setup for r in lost if (r.ratio().value or 0.0) > 1.0]
    # A lower bound at or below 1: the hybrid controller never lost contact, but stopped
    # (actuator limit, or the grid's end) at a lower ||qdot|| than the conventional onset.
    open_ = [r.setup for r in lost if r.setup not in beyond and r.ratio().lower_bound]
    short = [r.setup for r in lost if r.setup not in beyond and r.setup not in open_]
    ratios = [r.ratio().value for r in lost if r.ratio().value is not None]
    baseline = next((r for r in rows if r.setup == "baseline"), None)
    text += (f"Of the seed's {seed:.1f}x we reproduce "
             + (f"that the hybrid controller keeps contact at higher joint speeds than the "
                f"conventional one where the neglected coupling makes the latter lose it "
                f"({', '.join(beyond)})" if beyond else "nothing: in no setup does the "
                "hybrid controller keep contact beyond the conventional onset")
             + (f"; in {', '.join(open_)} the ||qdot|| ratio is a lower bound of at most 1 "
                f"(the hybrid controller never lost contact, but met the actuator limit or "
                f"the grid's end at a lower ||qdot||: at the same path speed its ||qdot|| is "
                f"lower, see the ratio of path speeds)" if open_ else "")
             + (f"; in {', '.join(short)} the hybrid controller loses contact first"
                if short else "")
             + "; we do not reproduce "
             + (f"a conventional onset near {SEED_LOSS_ONSET} rad/s on the Exp. 3 setup "
                f"itself (ours keeps contact there up to its actuator limit)"
                if baseline is not None and baseline.conventional.loss_onset() is None
                else f"a conventional onset as low as {SEED_LOSS_ONSET} rad/s")
             + (f", nor a ratio as large as {seed:.1f} (ours at most "
                f"{max(ratios):.2f})" if ratios and max(ratios) < seed else "")
             + ".")
    return text


def _sensitivity_section(tables: dict, results: Path) -> list[str]:
    """The conventional onsets per factor, both controllers in the same setups, and what of
    the seed's ratio they reproduce."""
    sens = tables["sensitivity"]
    rows = ["| factor (variant of `diagrams/exp3_sensitivity.yaml`) | contact-loss onset | "
            "actuator-limit onset | contact kept up to |", "|---|---|---|---|"]
    for name, curve in vars(sens.curves).items():
        # Lost already at the grid's slowest scale: the onset may lie below it.
        first = curve.loss_onset is not None and curve.kept_up_to is None
        rows.append(f"| {name} | {'at or below ' if first else ''}"
                    f"{_onset_text(curve.loss_onset)} | "
                    f"{_onset_text(curve.actuator_onset)} | {_onset_text(curve.kept_up_to)} |")
    both = like_for_like(results)
    scales = ",".join(f"{x:g}" for x in SENSITIVITY_SCALES)
    hybrid_scales = ",".join(f"{x:g}" for x in SENSITIVITY_HYBRID_SCALES)
    return ["## What it takes to lose contact at 0.8 rad/s", "",
            "Exp. 3's conventional controller (literal eq. (5)) with one factor of the setup "
            f"changed per row, each on the speed scales {scales.replace(',', ', ')} (`hfic "
            f"speed-limit diagrams/{SENSITIVITY}.yaml --scales {scales}`; figure "
            f"`reproduction/{SENSITIVITY}_speed_curves.png`). An onset is the first scale "
            "where it happens; a loss outside the robot's envelope does not count.", "",
            *[r.replace("||qdot||", "\\|\\|qdot\\|\\|") for r in rows], "",
            "### Both controllers in the same setups", "",
            "The same setups with the controller of Exp. 3's `hybrid` variant (the same "
            f"settings), on the speed scales {hybrid_scales.replace(',', ', ')} "
            f"(`python -m hfic_drake.reproduction --run --only {SENSITIVITY_HYBRID}`; its "
            f"curves `reproduction/{SENSITIVITY_HYBRID}_speed_curves.png`, both controllers' "
            f"onsets `reproduction/{SENSITIVITY}_onsets.png`). Joint speeds are the peak "
            "||qdot|| of the path phase. The ratio is the joint speed the hybrid controller "
            "keeps contact up to over the conventional contact-loss onset; it is a lower bound "
            "(>=) where the hybrid controller never loses contact inside the envelope or the "
            "conventional onset is only an upper bound.", "",
            *[r.replace("||qdot||", "\\|\\|qdot\\|\\|")
              for r in _like_for_like_rows(both)], "",
            _ratio_statement(both), ""]


def sensitivity_figure(results: Path = RESULTS) -> Path:
    """`<SENSITIVITY>_onsets.png`: per setup, both controllers' onsets and contact-kept
    joint speeds (the seed's values as lines), and the ratio."""
    rows = like_for_like(results)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(11, 8), constrained_layout=True,
                                      sharex=True)
    x = np.arange(len(rows))
    labelled = set()
    for controller, color, dx in (("conventional", "tab:red", -0.12),
                                   ("hybrid", "tab:blue", 0.12)):
        for i, row in enumerate(rows):
            curve = getattr(row, controller)
            bound = controller == "conventional" and row.conventional_bound()
            for onset, marker, label in (
                    (curve.loss_onset(), "v" if bound else "o",
                     f"{controller}: contact-loss onset" + (" (v: at or below)" if bound
                                                            else "")),
                    (curve.actuator_onset(), "x", f"{controller}: actuator-limit onset"),
                    (curve.kept_up_to(), "s", f"{controller}: contact kept up to")):
                if onset is not None:
                    top.plot(i + dx, onset.joint_speed_norm_rad_s, marker, color=color,
                             mfc="none" if marker == "s" else color, ms=8,
                             label=None if label in labelled else label)
                    labelled.add(label)
    top.axhline(SEED_LOSS_ONSET, color="tab:red", ls="--", lw=1,
                label=f"seed: conventional loses contact ({SEED_LOSS_ONSET} rad/s)")
    top.axhline(SEED_HYBRID_TOP, color="tab:blue", ls="--", lw=1,
                label=f"seed: hybrid near saturation ({SEED_HYBRID_TOP} rad/s)")
    top.set_ylabel("peak ||qdot|| [rad/s]")
    top.set_ylim(bottom=0.0)
    top.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    values = [r.ratio() for r in rows]
    heights = [v.value if v.value is not None else 0.0 for v in values]
    bars = bottom.bar(x, heights, color="tab:purple", alpha=0.7)
    for bar, ratio in zip(bars, values):
        if ratio.lower_bound:
            bar.set_hatch("//")
        note = ("no conventional\nloss" if ratio.value is None else
                "hybrid lost at\nits slowest scale" if ratio.value == 0.0 else "")
        bottom.text(bar.get_x() + bar.get_width() / 2, 0.05, note, ha="center", fontsize=6)
    seed_line = bottom.axhline(SEED_HYBRID_TOP / SEED_LOSS_ONSET, color="k", ls="--", lw=1)
    bottom.axhline(1.0, color="k", lw=0.8)
    bottom.legend([seed_line, Patch(color="tab:purple", alpha=0.7, hatch="//")],
                  [f"seed: {SEED_HYBRID_TOP / SEED_LOSS_ONSET:.1f}", "lower bound (hatched)"],
                  fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    bottom.set_ylabel("ratio of ||qdot|| [-]\n(hybrid kept / conventional lost)")
    bottom.set_xticks(x, [r.setup for r in rows], rotation=20)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{SENSITIVITY}: both controllers in the same setups")
    path = results / f"{SENSITIVITY}_onsets.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _factor_cell(m: dict) -> str:
    if m["status"] != "ok":
        return m["envelope_violation"]
    text = f"{m['force_rms_error_N']:.3f}"
    if m["contact_loss_count"]:
        text += f", {m['contact_loss_count']} contact losses"
    if not m["within_envelope"]:
        text += f" (outside: {m['envelope_violation']})"
    return text


def _level_text(values: dict) -> str:
    return ", ".join(f"{p.rsplit('.', 1)[-1]} {v:g}" for p, v in values.items())


def _factor_rows(factors: dict, alias: str) -> list[str]:
    variants = robustness.CONTROLLERS
    table = factors[alias]
    rows = ["| setting | " + " | ".join(variants) + " |", "|---|" + "---|" * len(variants),
            "| ideal (rigid joints, ideal torque, true force, no delay) | "
            + " | ".join(_factor_cell(table[v][robustness.IDEAL]) for v in variants) + " |",
            "| the experiment (no imperfection of the preset) | "
            + " | ".join(_factor_cell(table[v][robustness.NOMINAL]) for v in variants) + " |"]
    for name, factor in factors["factors"].items():
        for level, values in factor["levels"].items():
            rows.append(f"| {name}, {level} ({_level_text(values)}) | "
                        + " | ".join(_factor_cell(table[v][name][level]) for v in variants)
                        + " |")
    return rows


def _interval(p: float | None, interval: list) -> str:
    return "-" if p is None else f"{p:.2f} [{interval[0]:.2f}, {interval[1]:.2f}]"


def _monte_carlo_rows(mc: dict) -> list[str]:
    rows = ["| controller | speed scale | runs (failed) | force RMS median / 90th pct. [N] | "
            "contact losses (outside the envelope) | P(loss) [95 % Wilson] | envelope exits | "
            "P(exit) [95 % Wilson] |", "|---|---|---|---|---|---|---|---|"]
    for variant in robustness.CONTROLLERS:
        for scale in mc["scales"]:
            c = mc[variant][robustness.scale_key(scale)]
            rms = ("-" if c["force_rms_median_N"] is None else
                   f"{c['force_rms_median_N']:.3f} / {c['force_rms_p90_N']:.3f}")
            rows.append(f"| {variant} | {scale:g} | {c['runs']} ({c['failed']}) | {rms} | "
                        f"{c['contact_losses']} ({c['losses_outside_envelope']}) | "
                        f"{_interval(c['loss_probability'], c['loss_interval'])} | "
                        f"{c['envelope_exits']} | "
                        f"{_interval(c['exit_probability'], c['exit_interval'])} |")
    return rows


def _pays_off(mc: dict) -> str:
    """Whether the hybrid controller keeps its advantage on the realistic robot, from the
    Monte-Carlo table's numbers."""
    parts = []
    for scale in mc["scales"]:
        cells = {v: mc[v][robustness.scale_key(scale)] for v in robustness.CONTROLLERS}
        h, hp, c = (cells[v] for v in robustness.CONTROLLERS)
        if None in (h["force_rms_median_N"], c["force_rms_median_N"]):
            continue
        parts.append(
            f"at speed scale {scale:g} the median force RMS error is "
            f"{h['force_rms_median_N']:.3f} N for hybrid, {hp['force_rms_median_N']:.3f} N for "
            f"hybrid_pi and "
            f"{c['force_rms_median_N']:.3f} N for conventional_pi (conventional_pi / hybrid = "
            f"{c['force_rms_median_N'] / h['force_rms_median_N']:.2f}); contact lost in "
            f"{h['contact_losses']}, {hp['contact_losses']} and {c['contact_losses']} of "
            f"{mc['draws']} draws, the envelope left in {h['envelope_exits']}, "
            f"{hp['envelope_exits']} and {c['envelope_exits']}")
    return ("On the realistic robot with the preset's imperfections drawn: " + "; ".join(parts)
            + ".")


def _robustness_section(tables: dict, results: Path) -> list[str]:
    """The study's definition and the claims' criteria always; its tables once stored."""
    factors = "; ".join(
        f"`{f.name}` ({f.meaning}): " + "; ".join(f"{level} {_level_text(v)}"
                                                  for level, v in f.levels.items())
        for f in robustness.FACTORS)
    mc = robustness.MONTE_CARLO
    lines = [
        "## Robustness on the realistic robot", "",
        f"The controllers {', '.join(robustness.CONTROLLERS)} with the gains of their recorded "
        "tuning sweeps (section Tuning; nothing is re-tuned here) on the realistic robot of "
        f"`diagrams/{PRESET}` (values and sources: `docs/realistic-robot.md`). "
        f"{ROBUSTNESS_COMMAND} runs the study on Dask (resumable: each finished run is kept "
        "in `reproduction/robustness/<part>/runs/`) and writes the tables and figures; "
        "notebook 05 draws them again.", "",
        "- One factor at a time, on Exp. 1, 3 and 4, from the experiment itself (no "
        "imperfection of the preset), at three magnitudes up to and past the preset's value: "
        "half of it, it, and the top of the bracket of `docs/realistic-robot.md` (the delay "
        f"in whole ticks: 1, 2, 3). {factors}. The ideal setting (what the laws assume) is "
        "the reference the recovery is measured from.",
        f"- Every imperfection at the preset together, {mc.samples} seeded draws (seed "
        f"{mc.seed}) at the speed scales "
        f"{', '.join(f'{x:g}' for x in robustness.MONTE_CARLO_SCALES)} of Exp. 3 (each run "
        "long enough for its whole path). A draw: a zero-mean normal for each of "
        + ", ".join(f"`{p}`" for p in robustness.NORMAL_FROM_PRESET)
        + " with the preset's value as its standard deviation (an error of unknown sign), "
        "and new seeds for " + ", ".join(f"`{p}`" for p in mc.ranges)
        + "; friction and the command delay stay the preset's. A contact loss is a draw "
        "with a contact-loss phase (inside or outside the envelope); intervals are 95 % "
        "Wilson score intervals.",
        "- Speed curves of Exp. 2 and Exp. 3 with the preset, as `hfic speed-limit` runs "
        "them: " + "; ".join(f"{name}: {', '.join(v)} at scales "
                             + ", ".join(f"{x:g}" for x in sc)
                             for name, (v, sc) in robustness.SPEED_STUDIES.items()) + ".", "",
        "### The seed's claims tested there", "",
        f"Written before the study ran (a factor degrades the force tracking when it adds at "
        f"least {DEGRADES:.0%} of the error without it; a remedy recovers most of a "
        f"degradation when it removes at least {RECOVERS:.0%} of what was added); their "
        "verdicts are rows of the table of claims above.", ""]
    for claim, criteria, compared in robustness_criteria():
        lines.append(f"- {claim}: " + " and ".join(f"`{c}`" for c in criteria)
                     + ("; judged when " + " and ".join(f"`{r}.within_envelope`"
                                                        for r in compared)
                        if compared else ""))
    lines.append("")
    if not set(ROBUSTNESS_TABLES) <= set(tables):
        return lines + ["Not run yet.", ""]
    factors_table = _load(results, robustness.FACTORS_TABLE)
    mc_table = _load(results, robustness.MONTE_CARLO_TABLE)
    lines += ["### One factor at a time", "",
              f"Force RMS error [N] over the path phase (table "
              f"`reproduction/{robustness.FACTORS_TABLE}.json`, figure "
              f"`reproduction/{robustness.FACTORS_TABLE}.png`).", ""]
    for alias, name in robustness.FACTOR_EXPERIMENTS.items():
        lines += [f"#### {name}", "", *_factor_rows(factors_table, alias), ""]
    lines += ["### All imperfections together: Monte Carlo on Exp. 3", "",
              f"Table `reproduction/{robustness.MONTE_CARLO_TABLE}.json`, figure "
              f"`reproduction/{robustness.MONTE_CARLO_TABLE}.png`.", "",
              *_monte_carlo_rows(mc_table), "", _pays_off(mc_table), ""]
    for name in robustness.SPEED_STUDIES:
        table = robustness.speed_table(name)
        lines += [f"### Speed curves of {name} on the realistic robot", "",
                  f"Figure: `reproduction/{table}.png`.", "", "```",
                  format_speed_curves(curves_from_dict(_load(results, table))), "```", ""]
    return lines


PANDA_COMMAND = ("`python -m hfic_drake.reproduction --tune --run --only "
                 + ",".join(PANDA) + "`")


def _panda_section(tables: dict, results: Path) -> list[str]:
    """Exp. 1 and 3 on the Franka Emika Panda: its tables, speed curves, and the LWR's."""
    lines = ["## On a second arm", "",
             "The Franka Emika Panda (`robot.arm: !Panda`, `models/franka_panda.sdf`: "
             "Franka's modified DH table and joint limits, the link inertials identified by "
             "Gaz et al., RA-L 2019; docs/scenarios.md, section Arms) runs Exp. 1 and Exp. 3 "
             "with the LWR's paths, forces, impedance and variants (`diagrams/panda/`), the "
             "momentum observer as the only force source and one tick of measurement delay. Its "
             "torque loop is ideal: Franka publishes no drive parameters for a "
             "flexible-joint model, so the Panda runs are closer to the LWR's ideal setting "
             "than to its realistic robot. Both PIs are tuned on the Panda by the same "
             "sweeps, grids and edge rule as on the LWR (section Tuning of the force loops, "
             f"the `panda_` rows). Command: {PANDA_COMMAND}. The claims are judged by the "
             "same criteria as the LWR's, on the tables `panda_exp1`, `panda_exp3` and "
             "`panda_exp3_speed` (the `Panda, ` rows of the claims table).", ""]
    if not set(PANDA_TABLES) <= set(tables):
        return lines + ["Not run yet.", ""]
    lines += ["Force RMS error [N] per variant, the LWR's experiment against the Panda's "
              "(a `(!)` marks a run that left the arm's envelope):", "",
              "| variant | Exp. 1 LWR | Exp. 1 Panda | Exp. 3 LWR | Exp. 3 Panda |",
              "|---|---|---|---|---|"]

    def cell(table, variant):
        run = getattr(table, variant, None)
        if run is None:
            return "-"
        return f"{run.force_rms_error_N:.3f}" + ("" if run.within_envelope else " (!)")
    variants = [v for v in vars(tables["panda_exp1"]) if hasattr(tables["panda_exp3"], v)]
    for v in variants:
        lines.append(f"| {v} | {cell(tables['exp1'], v)} | {cell(tables['panda_exp1'], v)} | "
                     f"{cell(tables['exp3'], v)} | {cell(tables['panda_exp3'], v)} |")
    for name in PANDA:
        lines += ["", f"### {name}", "", f"Figure: `reproduction/{name}.png`.", "", "```",
                  format_comparison(_load(results, name), pad_in_metres=True), "```"]
    lines += ["", f"### Speed curves of {PANDA_SPEED}", "",
              f"Figure: `reproduction/{PANDA_SPEED}_speed_curves.png`.", "", "```",
              format_speed_curves(stored_curves(PANDA_SPEED, results)), "```", ""]
    return lines


def _tuning_section(results: Path) -> list[str]:
    lines = ["## Tuning of the force loops", "",
             "Each PI is tuned by a recorded sweep, by the same procedure for both controllers "
             "(the same tuning budget); the choice is the valid run (no contact-loss phase, "
             "inside the envelope) with the lowest force RMS error, or, where no run is "
             "valid, the run without contact loss (else any run) with the lowest error "
             "(`python -m hfic_drake.reproduction --tune`, tables in `reproduction/tuning/`). "
             "The edge rule, the same for every sweep: where a chosen gain is the largest "
             "(smallest) value of its grid, the grid is widened by the next value of the "
             "sequence 0, 0.1, 0.3, 1, 3, 10, 30, ... past that edge and the choice is made "
             "again, until it is interior or the next value is outside the range the "
             "scenario validator allows for that gain (a gain of 0 is such a limit: gains "
             "are not negative). Both controllers start from the same grid.", "",
             "| sweep | tunes | grid run (after the edge rule) | chosen | in the scenario "
             "file |", "|---|---|---|---|---|"]
    for name, (scenario, variant) in TUNING.items():
        if not (results / "tuning" / name / "sweep.json").is_file():
            lines.append(f"| `diagrams/sweeps/{name}.yaml` | {scenario}: {variant} | - | not "
                         "run yet | - |")
            continue
        chosen, valid = tuned_gains(results, name)
        held = scenario_gains(name, results)
        grid = "; ".join(f"{p.rsplit('.', 1)[-1]} " + ", ".join(f"{v:g}" for v in values)
                         for p, values in tuning_grid(results, name).items())
        text = (", ".join(f"{p} = {v:g}" for p, v in chosen.items())
                + ("" if valid else " (no valid run; see the rule above)"))
        lines.append(f"| `diagrams/sweeps/{name}.yaml` | {scenario}: {variant} | {grid} | "
                     f"{text} | {'yes' if chosen == held else '**no**: ' + str(held)} |")
    return lines + [""]


def render(results: Path = RESULTS) -> str:
    tables = stored_tables(results)
    lines = [
        "# Reproduction of the seed's Section IV",
        "",
        "Generated by `python -m hfic_drake.reproduction` from the JSON tables in "
        "`reproduction/` (written by `python -m hfic_drake.reproduction --run`, which runs the "
        "commands listed); `tests/test_reproduction.py` checks that this file matches them and "
        "that every verdict is what its written criterion gives. Figures: "
        "`reproduction/<scenario>.png`. All metrics are over the path phase, after the "
        "approach and the activation blending.",
        "",
        f"Where our setup differs from the seed's, in every row: {DIFFERENCES}. "
        "Sim. 1 runs the ideal setting (ideal torques, true contact wrench, no delay); the "
        "experiments run the realistic robot (flexible-joint torque loop at 3 kHz, momentum "
        "observer as the only force source, one tick of measurement delay). The baseline runs "
        "in up to three forms: `conventional` (literal eq. (5), no force feedback), "
        "`conventional_damped` (its spring-free normal direction damped like a translational "
        "one) and `conventional_pi` (eq. (6): damped, with a tuned force PI).",
        "",
        "A criterion is a comparison over the stored tables: `<table>.<variant>.<metric>`, "
        "the tables being " + ", ".join(f"`{a}` = `reproduction/{n}.json`"
                                        for a, n in TABLES.items())
        + ". A claim holds when all its criteria do. " + UNDECIDED_RULE + " Definitions of "
        "the metrics (contact loss, lift-off, envelope): docs/cli.md, section \"Comparison "
        "keys\".",
        "",
        "| claim of the seed | judged when (else undecided) | criterion (all must hold) | "
        "what we measure | verdict | command |",
        "|---|---|---|---|---|---|",
    ]
    reasons = []
    for claim in claims(tables):
        verdict = claim.verdict(tables)
        conditions = " and ".join(f"`{c}`" for c in claim.conditions) or "always"
        criteria = " and ".join(f"`{c}`" for c in claim.criteria)
        measured = claim.measured.replace("|", "\\|")  # a bare "|" (||qdot||) ends a cell
        lines.append(f"| {claim.claim} | {conditions} | {criteria} | {measured} | "
                     f"{verdict} | {claim.command} |")
        if verdict != YES:
            reasons.append(f"- {claim.claim.split(':')[0]} ({verdict.strip('*')}): "
                           f"{claim.reason(tables)}")
    if reasons:
        lines += ["", "## Where a claim does not hold or is undecided", ""] + reasons
    lines += ["", f"## Speed curves of {SPEED}", "",
              f"Figure: `reproduction/{SPEED}_speed_curves.png`.", "", "```",
              format_speed_curves(stored_curves(SPEED, results)), "```", ""]
    lines += _sensitivity_section(tables, results)
    lines += _tuning_section(results)
    lines += _budget_section(results)
    lines += _robustness_section(tables, results)
    lines += _panda_section(tables, results)
    lines += ["## Tables", ""]
    for name in EXPERIMENTS:
        lines += [f"### {name}", "", "```",
                  format_comparison(_load(results, name), pad_in_metres=True), "```", ""]
    return "\n".join(lines)


README = ROOT / "README.md"
_RESULTS_BLOCK = ("<!-- results:start -->\n", "<!-- results:end -->\n")


def render_summary(results: Path = RESULTS) -> str:
    """The README's results block: every claim with its verdict and what we measure."""
    tables = stored_tables(results)
    lines = ["| claim of the seed | verdict | what we measure |", "|---|---|---|"]
    verdicts = [(claim, claim.verdict(tables)) for claim in claims(tables)]
    for claim, verdict in verdicts:
        lines.append(f"| {claim.claim} | {verdict} | "
                     f"{claim.measured.replace('|', chr(92) + '|')} |")
    count = {v: sum(1 for _, w in verdicts if w == v) for v in (YES, NO, UNDECIDED)}
    lines += ["", f"Of {len(verdicts)} claims, {count[YES]} hold, {count[NO]} do not and "
              f"{count[UNDECIDED]} cannot be judged fairly (undecided: a compared run left the "
              "robot's envelope) in our simulation:"]
    lines += [f"- {c.claim.split(':')[0]} ({v.strip('*')}): "
              + (c.reason(tables) if v == UNDECIDED else c.why_not or c.reason(tables))
              for c, v in verdicts if v != YES]
    lines += ["", "Details (the criteria, the speed curves, the sensitivity study and the "
              "tuning of the force loops): `REPRODUCTION.md`."]
    return "\n".join(lines) + "\n"


def readme_with_summary(text: str, summary: str) -> str:
    start, end = text.index(_RESULTS_BLOCK[0]), text.index(_RESULTS_BLOCK[1])
    return text[:start + len(_RESULTS_BLOCK[0])] + summary + text[end:]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
    args = parser.parse_args(argv)
    only = None if args.only is None else [n.strip() for n in args.only.split(",")]
    known = set(EXPERIMENTS) | {SPEED, SENSITIVITY, SENSITIVITY_HYBRID} | set(PANDA)
    if only is not None and not set(only) <= known:
        parser.error(f"--only: unknown {sorted(set(only) - known)}; known: {sorted(known)}")
    if args.tune:
        tune_all(workers=args.workers, only=only)
    if args.run:
        run_all(workers=args.workers, only=only)
    if args.budget:
        run_budget(workers=args.workers)
    if args.robustness:
        with dask_client(args.workers) as client:
            robustness.run_study(RESULTS, client)
    text = render()
    readme = readme_with_summary(README.read_text(), render_summary())
    if args.check:
        stale = [p for p, t in ((DOCUMENT, text + "\n"), (README, readme))
                 if p.read_text() != t]
        for path in stale:
            print(f"{path} is out of date: run python -m hfic_drake.reproduction",
                  file=sys.stderr)
        return 1 if stale else 0
    DOCUMENT.write_text(text + "\n")
    README.write_text(readme)
    print(f"wrote {DOCUMENT} and the results of {README}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
