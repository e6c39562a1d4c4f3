"""REPRODUCTION.md: the seed's Section IV claims against our measurements.

    python -m hfic_drake.reproduction --tune    # the baselines' PI tuning sweeps (recorded)
    python -m hfic_drake.reproduction --run     # simulate everything, then write the document
    python -m hfic_drake.reproduction --run --only exp2_arc_flat   # one scenario file
    python -m hfic_drake.reproduction           # rewrite REPRODUCTION.md from stored results
    python -m hfic_drake.reproduction --check   # fail if REPRODUCTION.md is not what they give

`--tune` runs the PI tuning sweeps of `TUNING` into `reproduction/tuning/`; their chosen
gains are then written by hand into the scenario files (each variant's comment names its
sweep), and the document shows whether the files carry them. `--run` executes `hfic compare`
on every experiment scenario, the speed curves of Experiment 3 (`hfic speed-limit`) and those
of its sensitivity study, storing JSON tables and figures in `reproduction/`. The document is
rendered only from those files, and the test suite checks that it matches them, so the
numbers in it cannot drift from what the commands printed.
"""

import argparse
import dataclasses as dc
import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .report import format_comparison
from .compare import compare, speed_curves, variant_scenario
from .executor import dask_client
from .figures import scenario_figure, speed_curves_figure
from .resources import diagrams_dir
from .scenario_loader import load_scenario
from .speed_study import SpeedCurve, curves_as_dict, format_speed_curves

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "reproduction"
DOCUMENT = ROOT / "REPRODUCTION.md"
EXPERIMENTS = ["sim1_circle_flat", "exp1_figure_eight_flat", "exp2_arc_flat",
               "exp3_cylinder_fast", "exp4_cylinder_variable_force"]
# Exp. 3's speed curves: every form of the baseline against the hybrid controller.
SPEED = "exp3_cylinder_fast"
SPEED_VARIANTS = ("hybrid", "conventional", "conventional_damped", "conventional_pi")
SPEED_SCALES = (0.5, 0.75, 1.0, 1.1, 1.25)
# What it takes to lose contact: every variant (one factor changed) of the sensitivity study.
SENSITIVITY = "exp3_sensitivity"
SENSITIVITY_SCALES = (0.6, 0.8, 1.0, 1.1)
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
TUNING_METRIC = "force_rms_error_N"
REFERENCE_RUN = ("sim1_circle_flat", "hybrid", 0.5)  # scenario, variant, duration [s]
REFERENCE_LOGS = ("t", "q", "v", "tau_applied", "normal_force")
# The names the criteria use for the stored tables.
TABLES = {"sim1": "sim1_circle_flat", "exp1": "exp1_figure_eight_flat", "exp2": "exp2_arc_flat",
          "exp3": "exp3_cylinder_fast", "exp4": "exp4_cylinder_variable_force",
          "exp3_speed": f"{SPEED}_speed_curves", "sensitivity": f"{SENSITIVITY}_speed_curves"}
SEED_LOSS_ONSET = 0.8  # [rad/s] the seed's conventional contact-loss ||qdot|| in Exp. 3
SEED_HYBRID_TOP = 2.9  # [rad/s] the seed's hybrid ||qdot|| near saturation in Exp. 3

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
    (results / f"{name}_speed_curves.json").write_text(
        json.dumps(curves_as_dict(curves), indent=2) + "\n")
    speed_curves_figure(curves, f"{name}: speed curves", results / f"{name}_speed_curves.png")
    log(format_speed_curves(curves))


def run_all(results: Path = RESULTS, log=print, workers: int | None = None,
            only: list[str] | None = None) -> None:
    """Every stored run (or those of the scenario files `only` names), on a LocalCluster of
    `workers` processes (default: the cores)."""
    results.mkdir(parents=True, exist_ok=True)
    if only is None or REFERENCE_RUN[0] in only:
        store_reference_run(results)
    with dask_client(workers) as client:
        for name in [n for n in EXPERIMENTS if only is None or n in only]:
            scenario = load_scenario(diagrams_dir() / f"{name}.yaml")
            runs = compare(scenario, log=log, client=client)
            table = {variant: metrics for variant, (_, metrics) in runs.items()}
            (results / f"{name}.json").write_text(json.dumps(table, indent=2) + "\n")
            scenario_figure({v: r for v, (r, _) in runs.items()}, scenario, name,
                            results / f"{name}.png")
            log(format_comparison(table))
        if only is None or SPEED in only:
            scenario = load_scenario(diagrams_dir() / f"{SPEED}.yaml")
            _write_curves(speed_curves(scenario, list(SPEED_VARIANTS), list(SPEED_SCALES),
                                       log=log, client=client), SPEED, results, log)
        if only is None or SENSITIVITY in only:
            scenario = load_scenario(diagrams_dir() / f"{SENSITIVITY}.yaml")
            _write_curves(speed_curves(scenario, list(scenario.variants),
                                       list(SENSITIVITY_SCALES), log=log, client=client),
                          SENSITIVITY, results, log)


def tune_all(results: Path = RESULTS, workers: int | None = None, log=print,
             only: list[str] | None = None) -> None:
    """The PI tuning sweeps (of the scenario files `only` names) into
    `results/tuning/<sweep>/`; prints each one's choice."""
    from .sweep import load_sweep, run_sweep

    with dask_client(workers) as client:
        for name in [n for n, (scenario, _) in TUNING.items()
                     if only is None or scenario in only]:
            run_sweep(load_sweep(diagrams_dir() / "sweeps" / f"{name}.yaml"),
                      results / "tuning" / name, client)
            gains, valid = tuned_gains(results, name)
            log(f"{name}: {gains}" + ("" if valid else " (no valid run)"))


def tuned_gains(results: Path, name: str) -> tuple[dict, bool]:
    """The tuning sweep's choice and whether it is valid: the parameters of its valid run
    (no contact-loss phase, inside the envelope) with the lowest force RMS error; if no run
    is valid, of the run without contact loss (else of any run) with the lowest force RMS
    error: the same rule for every controller (the variant is then flagged in the tables)."""
    from .sweep import SweepResult, best_points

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
    from .overrides import get_field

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
    """The names the criteria use: one per stored table."""
    return {alias: _namespace(_load(results, name)) for alias, name in TABLES.items()}


CRITERION_BUILTINS = {"__builtins__": {}, "abs": abs, "min": min}


def evaluate(criterion: str, tables: dict) -> bool:
    """One written criterion (a Python comparison over the stored tables) evaluated."""
    return bool(eval(criterion, CRITERION_BUILTINS, tables))  # noqa: S307


@dc.dataclass
class Claim:
    """A row of the document: the seed's claim, the criteria that decide it (each a
    comparison over the stored tables; all must hold), what we measure, and, where it does
    not hold, why."""

    claim: str
    criteria: list[str]
    measured: str
    command: str
    why_not: str = ""

    def holds(self, tables: dict) -> bool:
        return all(evaluate(c, tables) for c in self.criteria)

    def reason(self, tables: dict) -> str:
        """The criteria that fail, and why."""
        failed = [c for c in self.criteria if not evaluate(c, tables)]
        return ("fails " + ", ".join(f"`{c}`" for c in failed)
                + (f"; {self.why_not}." if self.why_not else "."))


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


def claims(t: dict) -> list[Claim]:
    """The seed's Section IV claims with criteria from the seed's own numbers."""
    sim1, exp1, exp2, exp3, exp4, speed = (t["sim1"], t["exp1"], t["exp2"], t["exp3"],
                                           t["exp4"], t["exp3_speed"])
    compare_cmd = "`hfic compare diagrams/{}.yaml`".format
    c3, h3 = exp3.conventional, exp3.hybrid
    cs, hs = speed.curves.conventional, speed.curves.hybrid
    ratio = getattr(speed, "ratio", None)
    return [
        Claim("Sim. 1 (Fig. 3): the hybrid law tracks the force with (theoretically) zero "
              "error; dropping qdot in the last term of (19) degrades it",
              ["sim1.hybrid.force_rms_error_N <= 0.005 * 10.0",  # 0.5 % of F_des = 10 N
               "sim1.hybrid_no_velocity_term.force_rms_error_N "
               ">= 10 * sim1.hybrid.force_rms_error_N"],
              f"force RMS error: hybrid {_rms(sim1, 'hybrid')}, qdot = 0 ablation "
              f"{_rms(sim1, 'hybrid_no_velocity_term')}; baseline {_forms_text(sim1)}; peak "
              f"TCP speed {sim1.hybrid.peak_tcp_speed_m_s:.2f} m/s",
              compare_cmd("sim1_circle_flat")),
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
              compare_cmd("sim1_circle_flat")),
        Claim("Exp. 1 (Fig. 4): figure-eight at ~0.55 m/s on the flat surface; the hybrid "
              "force tracking is superior to the conventional one",
              ["abs(exp1.hybrid.peak_tcp_speed_m_s - 0.55) <= 0.1 * 0.55",
               f"exp1.hybrid.force_rms_error_N <= 0.5 * {_best_conventional('exp1', exp1)}",
               "exp1.hybrid.within_envelope"]
              + [f"exp1.{n}.within_envelope" for n in _conventional_forms(exp1)],
              f"peak TCP speed {exp1.hybrid.peak_tcp_speed_m_s:.2f} m/s; force RMS error "
              f"hybrid {_rms(exp1, 'hybrid')}; baseline {_forms_text(exp1)}",
              compare_cmd("exp1_figure_eight_flat"), why_not=_baseline_reason(exp1)),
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
              f"has {_rms(exp2, 'hybrid_pi')}"),
        Claim("Exp. 3 (Fig. 6-8): on the cylinder the conventional controller loses contact "
              "repeatedly in the fast phases (lift-off and impacts), the hybrid one does not",
              ["exp3.conventional.lift_off_count >= 2", "exp3.hybrid.contact_loss_count == 0",
               "exp3.hybrid.lift_off_count == 0"],
              f"conventional (literal eq. (5)): {c3.contact_loss_count} contact-loss phases, "
              f"{c3.lift_off_count} visible lift-offs, min force {c3.min_force_N:.2f} N, max "
              f"pad gap {1e3 * c3.max_lift_off_m:.2f} mm; hybrid: {h3.contact_loss_count} "
              f"phases, min force {h3.min_force_N:.2f} N; force RMS error hybrid "
              f"{_rms(exp3, 'hybrid')}, baseline {_forms_text(exp3)}; peak ||qdot|| "
              f"{h3.peak_joint_speed_norm_rad_s:.2f} rad/s",
              compare_cmd("exp3_cylinder_fast"),
              why_not=f"the conventional controller's force falls to {c3.min_force_N:.2f} N "
              f"at worst and its pad rises at most {1e3 * c3.max_lift_off_m:.2f} mm off the "
              f"surface ({c3.lift_off_count} visible lift-offs): at these joint speeds the "
              f"coupling that the conventional law neglects does not overcome F_des on "
              f"this setup (section What it takes to lose contact)"),
        Claim("Exp. 3 (Fig. 8): the conventional controller loses contact from ~0.8 rad/s "
              "joint-velocity norm (TCP 0.05 m/s, 0.8 rad/s); the hybrid one reaches "
              "~2.9 rad/s near saturation",
              ["exp3_speed.curves.conventional.loss_onset is not None and "
               "exp3_speed.curves.conventional.loss_onset.joint_speed_norm_rad_s <= 1.5",
               "exp3_speed.curves.hybrid.loss_onset is None",
               "exp3_speed.curves.hybrid.kept_up_to is not None and "
               "abs(exp3_speed.curves.hybrid.kept_up_to.joint_speed_norm_rad_s - 2.9) "
               "<= 0.25 * 2.9",
               "exp3_speed.ratio.value is not None and exp3_speed.ratio.value >= 2"],
              f"speed curves: conventional contact-loss onset {_onset_text(cs.loss_onset)}, "
              f"actuator-limit onset {_onset_text(cs.actuator_onset)}; hybrid contact-loss "
              f"onset {_onset_text(hs.loss_onset)}, contact kept up to "
              f"{_onset_text(hs.kept_up_to)}; joint-speed ratio: "
              + (ratio.text if ratio else "n/a"),
              f"`hfic speed-limit diagrams/{SPEED}.yaml --variants {','.join(SPEED_VARIANTS)} "
              f"--scales {','.join(f'{x:g}' for x in SPEED_SCALES)}`",
              why_not=("the conventional controller " + (
                  f"loses contact first at ||qdot|| "
                  f"{cs.loss_onset.joint_speed_norm_rad_s:.2f} rad/s"
                  if cs.loss_onset else
                  "never loses contact inside the robot's envelope on the grid (its "
                  "actuator-limit onset: " + _onset_text(cs.actuator_onset) + ")")
                  + f", against the seed's {SEED_LOSS_ONSET} rad/s")),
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
              compare_cmd("exp4_cylinder_variable_force"), why_not=_baseline_reason(exp4)),
    ]


def _sensitivity_section(tables: dict) -> list[str]:
    """The conventional onsets per factor, and what of the seed's ratio they reproduce."""
    sens, speed = tables["sensitivity"], tables["exp3_speed"]
    rows = ["| factor (variant of `diagrams/exp3_sensitivity.yaml`) | contact-loss onset | "
            "actuator-limit onset | contact kept up to |", "|---|---|---|---|"]
    onsets, below = {}, set()
    for name, curve in vars(sens.curves).items():
        # Lost already at the grid's slowest scale: the onset may lie below it.
        first = curve.loss_onset is not None and curve.kept_up_to is None
        if first:
            below.add(name)
        rows.append(f"| {name} | {'at or below ' if first else ''}"
                    f"{_onset_text(curve.loss_onset)} | "
                    f"{_onset_text(curve.actuator_onset)} | {_onset_text(curve.kept_up_to)} |"
                    .replace("||qdot||", "\\|\\|qdot\\|\\|"))
        if curve.loss_onset is not None:
            onsets[name] = curve.loss_onset.joint_speed_norm_rad_s
    hybrid_top = speed.curves.hybrid.kept_up_to
    if onsets:
        lowest = min(onsets, key=onsets.get)
        found = (f"Inside the robot's envelope the conventional controller loses contact in "
                 f"{len(onsets)} of {len(vars(sens.curves))} setups; the lowest onset is "
                 + (f"at or below {onsets[lowest]:.2f} rad/s ({lowest}): it lost contact "
                    f"already at the grid's slowest scale, so where between 0 and that its "
                    f"onset lies is not measured here (setups lost at the slowest scale: "
                    f"{', '.join(sorted(below))})" if lowest in below else
                    f"{onsets[lowest]:.2f} rad/s ({lowest})")
                 + f"; the seed's onset is {SEED_LOSS_ONSET} rad/s.")
        if hybrid_top is not None:
            found += (f" If the hybrid controller kept contact up to its Exp. 3 value "
                      f"({hybrid_top.joint_speed_norm_rad_s:.2f} rad/s) in that setup too (not "
                      f"run here), the ratio would be at least "
                      f"{hybrid_top.joint_speed_norm_rad_s / onsets[lowest]:.2f} (seed: "
                      f"{SEED_HYBRID_TOP / SEED_LOSS_ONSET:.1f}).")
    else:
        found = (f"In none of the {len(vars(sens.curves))} setups does the conventional "
                 f"controller lose contact inside the robot's envelope: each factor alone "
                 f"leaves the onset above the joint speeds the arm can reach on this path, "
                 f"so the seed's onset at {SEED_LOSS_ONSET} rad/s (and its "
                 f"{SEED_HYBRID_TOP / SEED_LOSS_ONSET:.1f}x ratio) is not reproduced.")
    return ["## What it takes to lose contact at 0.8 rad/s", "",
            "Exp. 3's conventional controller (literal eq. (5)) with one factor of the setup "
            "changed per row, each on the speed scales "
            + ", ".join(f"{x:g}" for x in SENSITIVITY_SCALES)
            + f" (`hfic speed-limit diagrams/{SENSITIVITY}.yaml --scales "
            + ",".join(f"{x:g}" for x in SENSITIVITY_SCALES) + "`; figure "
            f"`reproduction/{SENSITIVITY}_speed_curves.png`). An onset is the first scale "
            "where it happens; a loss outside the robot's envelope does not count.", "",
            *rows, "", found, ""]


def _tuning_section(results: Path) -> list[str]:
    lines = ["## Tuning of the force loops", "",
             "Each PI is tuned by a recorded sweep over the same grid for both controllers "
             "(the same tuning budget); the choice is the valid run (no contact-loss phase, "
             "inside the envelope) with the lowest force RMS error, or, where no run is "
             "valid, the run without contact loss (else any run) with the lowest error "
             "(`python -m hfic_drake.reproduction --tune`, tables in `reproduction/tuning/`).",
             "", "| sweep | tunes | chosen | in the scenario file |", "|---|---|---|---|"]
    for name, (scenario, variant) in TUNING.items():
        if not (results / "tuning" / name / "sweep.json").is_file():
            lines.append(f"| `diagrams/sweeps/{name}.yaml` | {scenario}: {variant} | not run "
                         "yet | - |")
            continue
        chosen, valid = tuned_gains(results, name)
        held = scenario_gains(name, results)
        text = (", ".join(f"{p} = {v:g}" for p, v in chosen.items())
                + ("" if valid else " (no valid run; see the rule above)"))
        lines.append(f"| `diagrams/sweeps/{name}.yaml` | {scenario}: {variant} | {text} | "
                     f"{'yes' if chosen == held else '**no**: ' + str(held)} |")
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
        + ". A claim holds when all its criteria do. Definitions of the metrics (contact "
        "loss, lift-off, envelope): README, section \"Comparison keys\".",
        "",
        "| claim of the seed | criterion (all must hold) | what we measure | holds | command |",
        "|---|---|---|---|---|",
    ]
    reasons = []
    for claim in claims(tables):
        ok = claim.holds(tables)
        criteria = " and ".join(f"`{c}`" for c in claim.criteria)
        measured = claim.measured.replace("|", "\\|")  # a bare "|" (||qdot||) ends a cell
        lines.append(f"| {claim.claim} | {criteria} | {measured} | "
                     f"{'yes' if ok else '**no**'} | {claim.command} |")
        if not ok:
            reasons.append(f"- {claim.claim.split(':')[0]}: {claim.reason(tables)}")
    if reasons:
        lines += ["", "## Where a claim does not hold", ""] + reasons
    curves = {n: SpeedCurve(n, c["scales"], c["metrics"]) for n, c in
              _load(results, f"{SPEED}_speed_curves")["curves"].items()}
    lines += ["", f"## Speed curves of {SPEED}", "",
              f"Figure: `reproduction/{SPEED}_speed_curves.png`.", "", "```",
              format_speed_curves(curves), "```", ""]
    lines += _sensitivity_section(tables)
    lines += _tuning_section(results)
    lines += ["## Tables", ""]
    for name in EXPERIMENTS:
        lines += [f"### {name}", "", "```", format_comparison(_load(results, name)), "```", ""]
    return "\n".join(lines)


README = ROOT / "README.md"
_RESULTS_BLOCK = ("<!-- results:start -->\n", "<!-- results:end -->\n")


def render_summary(results: Path = RESULTS) -> str:
    """The README's results block: every claim with its verdict and what we measure."""
    tables = stored_tables(results)
    lines = ["| claim of the seed | holds | what we measure |", "|---|---|---|"]
    for claim in claims(tables):
        lines.append(f"| {claim.claim} | {'yes' if claim.holds(tables) else '**no**'} | "
                     f"{claim.measured.replace('|', chr(92) + '|')} |")
    failing = [c for c in claims(tables) if not c.holds(tables)]
    lines += ["", f"{len(failing)} of {len(lines) - 2} claims do not hold in our simulation"
              + (":" if failing else ".")]
    lines += [f"- {c.claim.split(':')[0]}: {c.why_not or c.reason(tables)}" for c in failing]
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
                        "(e.g. exp2_arc_flat,exp3_sensitivity); default: all")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if REPRODUCTION.md differs from the stored results")
    args = parser.parse_args(argv)
    only = None if args.only is None else [n.strip() for n in args.only.split(",")]
    known = set(EXPERIMENTS) | {SPEED, SENSITIVITY}
    if only is not None and not set(only) <= known:
        parser.error(f"--only: unknown {sorted(set(only) - known)}; known: {sorted(known)}")
    if args.tune:
        tune_all(workers=args.workers, only=only)
    if args.run:
        run_all(workers=args.workers, only=only)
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
