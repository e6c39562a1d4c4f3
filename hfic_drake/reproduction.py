"""REPRODUCTION.md: the seed's Section IV claims against our measurements.

    python -m hfic_drake.reproduction --run     # simulate (about 20 min, serially), then write
    python -m hfic_drake.reproduction           # rewrite REPRODUCTION.md from stored results
    python -m hfic_drake.reproduction --check   # fail if REPRODUCTION.md is not what they give

`--run` executes `hfic compare` on every experiment scenario and `hfic speed-limit` on
Experiment 3, storing JSON tables and figures in `reproduction/`. The document is rendered
only from those files, and the test suite checks that it matches them, so the numbers in it
cannot drift from what the commands printed.
"""

import argparse
import dataclasses as dc
import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .cli import format_comparison
from .compare import compare, speed_limit
from .figures import scenario_figure
from .resources import diagrams_dir
from .scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "reproduction"
DOCUMENT = ROOT / "REPRODUCTION.md"
EXPERIMENTS = ["sim1_circle_flat", "exp1_figure_eight_flat", "exp2_arc_flat",
               "exp3_cylinder_fast", "exp4_cylinder_variable_force"]
SPEED_LIMIT = "exp3_cylinder_fast"
SPEED_RANGE = (0.25, 3.0, 4)  # low, high, bisection steps
SPEED_LIMIT_VARIANTS = ("hybrid", "conventional")
REFERENCE_RUN = ("sim1_circle_flat", "hybrid", 0.5)  # scenario, variant, duration [s]
REFERENCE_LOGS = ("t", "q", "v", "tau_applied", "normal_force")
# The names the criteria use for the stored tables.
TABLES = {"sim1": "sim1_circle_flat", "exp1": "exp1_figure_eight_flat", "exp2": "exp2_arc_flat",
          "exp3": "exp3_cylinder_fast", "exp4": "exp4_cylinder_variable_force",
          "exp3_speed": f"{SPEED_LIMIT}_speed_limit"}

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


def run_all(results: Path = RESULTS, log=print) -> None:
    results.mkdir(parents=True, exist_ok=True)
    store_reference_run(results)
    for name in EXPERIMENTS:
        path = diagrams_dir() / f"{name}.yaml"
        scenario = load_scenario(path)
        runs = compare(scenario, log=log)
        table = {variant: metrics for variant, (_, metrics) in runs.items()}
        (results / f"{name}.json").write_text(json.dumps(table, indent=2) + "\n")
        scenario_figure({v: r for v, (r, _) in runs.items()}, scenario, name,
                        results / f"{name}.png")
        log(format_comparison(table))
    scenario = load_scenario(diagrams_dir() / f"{SPEED_LIMIT}.yaml")
    limits = {}
    for variant in SPEED_LIMIT_VARIANTS:
        limits[variant] = speed_limit(scenario, variant, *SPEED_RANGE, log=log).as_dict()
    (results / f"{SPEED_LIMIT}_speed_limit.json").write_text(json.dumps(limits, indent=2) + "\n")


def _load(results: Path, name: str) -> dict:
    return json.loads((results / f"{name}.json").read_text())


def _namespace(value):
    """Nested JSON objects as attribute namespaces, for the criteria's expressions."""
    if isinstance(value, dict):
        return SimpleNamespace(**{k: _namespace(v) for k, v in value.items()})
    return value


def stored_tables(results: Path = RESULTS) -> dict[str, SimpleNamespace]:
    """The names the criteria use: one per stored table."""
    return {alias: _namespace(_load(results, name)) for alias, name in TABLES.items()}


def evaluate(criterion: str, tables: dict) -> bool:
    """One written criterion (a Python comparison over the stored tables) evaluated."""
    return bool(eval(criterion, {"__builtins__": {}, "abs": abs}, tables))  # noqa: S307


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


def _rms(t, variant):
    return f"{getattr(t, variant).force_rms_error_N:.3f} N"


def claims(t: dict) -> list[Claim]:
    """The seed's Section IV claims with criteria from the seed's own numbers."""
    sim1, exp1, exp2, exp3, exp4, limit = (t["sim1"], t["exp1"], t["exp2"], t["exp3"],
                                           t["exp4"], t["exp3_speed"])
    compare_cmd = "`hfic compare diagrams/{}.yaml`".format
    c3, h3 = exp3.conventional, exp3.hybrid
    cl, hl = limit.conventional, limit.hybrid
    return [
        Claim("Sim. 1 (Fig. 3): the hybrid law tracks the force with (theoretically) zero "
              "error; dropping qdot in the last term of (19) degrades it",
              ["sim1.hybrid.force_rms_error_N <= 0.005 * 10.0",  # 0.5 % of F_des = 10 N
               "sim1.hybrid_no_velocity_term.force_rms_error_N "
               ">= 10 * sim1.hybrid.force_rms_error_N"],
              f"force RMS error: hybrid {_rms(sim1, 'hybrid')}, qdot = 0 ablation "
              f"{_rms(sim1, 'hybrid_no_velocity_term')}, conventional "
              f"{_rms(sim1, 'conventional')}; peak TCP speed "
              f"{sim1.hybrid.peak_tcp_speed_m_s:.2f} m/s",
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
               "exp1.hybrid.force_rms_error_N <= 0.5 * exp1.conventional.force_rms_error_N",
               "exp1.hybrid.within_envelope", "exp1.conventional.within_envelope"],
              f"peak TCP speed {exp1.hybrid.peak_tcp_speed_m_s:.2f} m/s; force RMS error "
              f"hybrid {_rms(exp1, 'hybrid')}, conventional {_rms(exp1, 'conventional')}",
              compare_cmd("exp1_figure_eight_flat")),
        Claim("Exp. 2 (Fig. 5): force-feedback gains reduce the conventional error; the "
              "hybrid error is lower than the conventional one with and without them",
              ["exp2.conventional_pi.force_rms_error_N < exp2.conventional.force_rms_error_N",
               "exp2.hybrid.force_rms_error_N < exp2.conventional_pi.force_rms_error_N",
               "exp2.hybrid_pi.force_rms_error_N < exp2.conventional_pi.force_rms_error_N",
               "abs(exp2.hybrid_pi.force_rms_error_N - exp2.hybrid.force_rms_error_N) "
               "<= 0.2 * exp2.hybrid.force_rms_error_N"],
              f"force RMS error: conventional {_rms(exp2, 'conventional')} -> with PI "
              f"{_rms(exp2, 'conventional_pi')}; hybrid {_rms(exp2, 'hybrid')} -> with PI "
              f"{_rms(exp2, 'hybrid_pi')}. The PI gains of both are the scenario file's, "
              f"not yet tuned by a recorded sweep",
              compare_cmd("exp2_arc_flat")),
        Claim("Exp. 3 (Fig. 6-8): on the cylinder the conventional controller loses contact "
              "repeatedly in the fast phases (lift-off and impacts), the hybrid one does not",
              ["exp3.conventional.lift_off_count >= 2", "exp3.hybrid.contact_loss_count == 0",
               "exp3.hybrid.lift_off_count == 0"],
              f"conventional: {c3.contact_loss_count} contact-loss phases, "
              f"{c3.lift_off_count} visible lift-offs, min force {c3.min_force_N:.2f} N, max "
              f"pad gap {1e3 * c3.max_lift_off_m:.2f} mm; hybrid: {h3.contact_loss_count} "
              f"phases, min force {h3.min_force_N:.2f} N; force RMS error hybrid "
              f"{_rms(exp3, 'hybrid')}, conventional {_rms(exp3, 'conventional')}, "
              f"conventional with its normal direction damped "
              f"{_rms(exp3, 'conventional_damped')}; peak ||qdot|| "
              f"{h3.peak_joint_speed_norm_rad_s:.2f} rad/s",
              compare_cmd("exp3_cylinder_fast"),
              why_not=f"the conventional controller's force falls to {c3.min_force_N:.2f} N "
              f"at worst and its pad rises at most {1e3 * c3.max_lift_off_m:.2f} mm off the "
              f"surface ({c3.lift_off_count} visible lift-offs): at these joint speeds the "
              f"coupling that the conventional law neglects does not overcome F_des on "
              f"this setup"),
        Claim("Exp. 3 (Fig. 8): the conventional controller loses contact from ~0.8 rad/s "
              "joint-velocity norm (TCP 0.05 m/s, 0.8 rad/s); the hybrid one reaches "
              "~2.9 rad/s near saturation",
              ["exp3_speed.conventional.limited_by == 'contact loss'",
               "exp3_speed.conventional.peak_joint_speed_norm_rad_s <= 1.5",
               "exp3_speed.hybrid.limited_by == 'actuator limit'",
               "abs(exp3_speed.hybrid.peak_joint_speed_norm_rad_s - 2.9) <= 0.25 * 2.9",
               "exp3_speed.hybrid.peak_joint_speed_norm_rad_s "
               ">= 2 * exp3_speed.conventional.peak_joint_speed_norm_rad_s"],
              f"speed-limit search: conventional up to ||qdot|| "
              f"{cl.peak_joint_speed_norm_rad_s:.2f} rad/s (TCP {cl.peak_tcp_speed_m_s:.3f} "
              f"m/s, {cl.peak_tcp_angular_speed_rad_s:.2f} rad/s; {cl.limited_by}); hybrid "
              f"up to ||qdot|| {hl.peak_joint_speed_norm_rad_s:.2f} rad/s (TCP "
              f"{hl.peak_tcp_speed_m_s:.3f} m/s, {hl.peak_tcp_angular_speed_rad_s:.2f} "
              f"rad/s; {hl.limited_by})",
              f"`hfic speed-limit diagrams/{SPEED_LIMIT}.yaml --low {SPEED_RANGE[0]} --high "
              f"{SPEED_RANGE[1]} --iterations {SPEED_RANGE[2]} --variants "
              f"{','.join(SPEED_LIMIT_VARIANTS)}`",
              why_not=(f"the conventional controller loses contact only at ||qdot|| "
                       f"{cl.peak_joint_speed_norm_rad_s:.2f} rad/s"
                       if cl.limited_by == "contact loss" else
                       f"the conventional controller keeps contact up to ||qdot|| "
                       f"{cl.peak_joint_speed_norm_rad_s:.2f} rad/s, where the search ended "
                       f"({cl.limited_by})")
              + f"; the ratio of the joint speeds reached is "
              f"{hl.peak_joint_speed_norm_rad_s / cl.peak_joint_speed_norm_rad_s:.2f}, not "
              f"the seed's ~3.6"),
        Claim("Exp. 4 (Fig. 9-10): a desired force varied between 5 and 10 N is tracked on "
              "the curved surface along a complex path",
              ["exp4.hybrid.desired_force_min_N <= 5.0",
               "exp4.hybrid.desired_force_max_N >= 10.0",
               "exp4.hybrid.force_rms_error_N <= 0.05 * exp4.hybrid.desired_force_mean_N",
               "exp4.hybrid.force_rms_error_N <= 0.5 * exp4.conventional.force_rms_error_N"],
              f"F_des {exp4.hybrid.desired_force_min_N:.1f} ... "
              f"{exp4.hybrid.desired_force_max_N:.1f} N (mean "
              f"{exp4.hybrid.desired_force_mean_N:.2f} N); force RMS error hybrid "
              f"{_rms(exp4, 'hybrid')} (max {exp4.hybrid.force_max_error_N:.2f} N), "
              f"conventional {_rms(exp4, 'conventional')}; observer as the only force source",
              compare_cmd("exp4_cylinder_variable_force")),
    ]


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
        "observer as the only force source, one tick of measurement delay).",
        "",
        "A criterion is a comparison over the stored tables: `<table>.<variant>.<metric>`, "
        "the tables being " + ", ".join(f"`{a}` = `reproduction/{n}.json`"
                                        for a, n in TABLES.items())
        + ". A claim holds when all its criteria do. Definitions of the metrics (contact "
        "loss, lift-off, envelope): README, section \"Summary keys\".",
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
            failed = [c for c in claim.criteria if not evaluate(c, tables)]
            reasons.append(f"- {claim.claim.split(':')[0]}: fails "
                           + ", ".join(f"`{c}`" for c in failed)
                           + (f"; {claim.why_not}." if claim.why_not else "."))
    if reasons:
        lines += ["", "## Where a claim does not hold", ""] + reasons
    lines += ["", "## Tables", ""]
    for name in EXPERIMENTS:
        lines += [f"### {name}", "", "```", format_comparison(_load(results, name)), "```", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", action="store_true", help="simulate first (slow)")
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if REPRODUCTION.md differs from the stored results")
    args = parser.parse_args(argv)
    if args.run:
        run_all()
    text = render()
    if args.check:
        if DOCUMENT.read_text() != text + "\n":
            print(f"{DOCUMENT} is out of date: run python -m hfic_drake.reproduction",
                  file=sys.stderr)
            return 1
        return 0
    DOCUMENT.write_text(text + "\n")
    print(f"wrote {DOCUMENT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
