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
import json
import sys
from pathlib import Path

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

# Where our setup differs from the seed's, for every row.
DIFFERENCES = (
    "compliant hydroelastic ball pad (E = 3 MPa, ~1 mm at 10 N) instead of a rigid "
    "constraint; our LWR IV+ model from public data (CAD inertias, B_theta = B/4, joint "
    "stiffness 2e3-1e4 Nm/rad chosen); cylinder radius 0.10 m; paths of our own design")


def run_all(results: Path = RESULTS, log=print) -> None:
    results.mkdir(parents=True, exist_ok=True)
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


def _rms(t, variant):
    return f"{t[variant]['force_rms_error_N']:.3f} N"


def render(results: Path = RESULTS) -> str:
    sim1, exp1, exp2, exp3, exp4 = (_load(results, n) for n in EXPERIMENTS)
    limit = _load(results, f"{SPEED_LIMIT}_speed_limit")

    def holds(ok: bool) -> str:
        return "yes" if ok else "**no**"

    rows = [
        ("Sim. 1 (Fig. 3): the hybrid law tracks the force with (theoretically) zero error; "
         "dropping qdot in the last term of (19) degrades it",
         f"force RMS error: hybrid {_rms(sim1, 'hybrid')}, qdot = 0 ablation "
         f"{_rms(sim1, 'hybrid_no_velocity_term')}, conventional {_rms(sim1, 'conventional')} "
         f"({sim1['conventional']['contact_loss_count']} contact losses); peak TCP speed "
         f"{sim1['hybrid']['peak_tcp_speed_m_s']:.2f} m/s",
         holds(sim1["hybrid"]["force_rms_error_N"] < 0.2
               and sim1["hybrid_no_velocity_term"]["force_rms_error_N"]
               > sim1["hybrid"]["force_rms_error_N"]),
         "sim1_circle_flat"),
        ("Exp. 1 (Fig. 4): figure-eight at ~0.55 m/s on the flat surface; the hybrid force "
         "tracking is superior to the conventional one",
         f"peak TCP speed {exp1['hybrid']['peak_tcp_speed_m_s']:.2f} m/s; force RMS error "
         f"hybrid {_rms(exp1, 'hybrid')}, conventional {_rms(exp1, 'conventional')}",
         holds(exp1["hybrid"]["force_rms_error_N"] < exp1["conventional"]["force_rms_error_N"]),
         "exp1_figure_eight_flat"),
        ("Exp. 2 (Fig. 5): force-feedback gains reduce the conventional error; the hybrid "
         "error is lower than the conventional one with and without them",
         f"force RMS error: conventional {_rms(exp2, 'conventional')} -> with PI "
         f"{_rms(exp2, 'conventional_pi')}; hybrid {_rms(exp2, 'hybrid')} -> with PI "
         f"{_rms(exp2, 'hybrid_pi')}",
         holds(exp2["conventional_pi"]["force_rms_error_N"]
               < exp2["conventional"]["force_rms_error_N"]
               and exp2["hybrid_pi"]["force_rms_error_N"]
               < exp2["conventional_pi"]["force_rms_error_N"]),
         "exp2_arc_flat"),
        ("Exp. 3 (Fig. 6-8): on the cylinder the conventional controller loses contact in the "
         "fast phases, the hybrid one does not",
         f"contact-loss phases: conventional {exp3['conventional']['contact_loss_count']} "
         f"({exp3['conventional']['contact_loss_time_s']:.2f} s, lift-off up to "
         f"{1e3 * exp3['conventional']['max_lift_off_m']:.1f} mm), hybrid "
         f"{exp3['hybrid']['contact_loss_count']}; force RMS error hybrid "
         f"{_rms(exp3, 'hybrid')}, conventional {_rms(exp3, 'conventional')}; peak ||qdot|| "
         f"{exp3['hybrid']['peak_joint_speed_norm_rad_s']:.2f} rad/s. With its normal "
         f"direction damped (`conventional_damped`) the conventional controller keeps "
         f"contact here: {exp3['conventional_damped']['contact_loss_count']} losses, force "
         f"RMS {_rms(exp3, 'conventional_damped')}",
         holds(exp3["hybrid"]["contact_loss_count"] == 0
               and exp3["conventional"]["contact_loss_count"] > 0),
         "exp3_cylinder_fast"),
        ("Exp. 3 (Fig. 8): the conventional controller loses contact from ~0.8 rad/s "
         "joint-velocity norm (TCP 0.05 m/s, 0.8 rad/s); the hybrid one reaches ~2.9 rad/s "
         "near saturation",
         "speed limit: conventional at "
         f"||qdot|| {limit['conventional']['peak_joint_speed_norm_rad_s']:.2f} rad/s (TCP "
         f"{limit['conventional']['peak_tcp_speed_m_s']:.3f} m/s, "
         f"{limit['conventional']['peak_tcp_angular_speed_rad_s']:.2f} rad/s; "
         f"{limit['conventional']['limited_by']}); hybrid at ||qdot|| "
         f"{limit['hybrid']['peak_joint_speed_norm_rad_s']:.2f} rad/s (TCP "
         f"{limit['hybrid']['peak_tcp_speed_m_s']:.3f} m/s, "
         f"{limit['hybrid']['peak_tcp_angular_speed_rad_s']:.2f} rad/s; "
         f"{limit['hybrid']['limited_by']})",
         holds(limit["hybrid"]["speed_scale"] > limit["conventional"]["speed_scale"]),
         f"{SPEED_LIMIT} (speed-limit)"),
        ("Exp. 4 (Fig. 9-10): a desired force varied between 5 and 10 N is tracked on the "
         "curved surface along a complex path",
         f"force RMS error hybrid {_rms(exp4, 'hybrid')} (max "
         f"{exp4['hybrid']['force_max_error_N']:.2f} N), conventional "
         f"{_rms(exp4, 'conventional')}; observer as the only force source",
         holds(exp4["hybrid"]["force_rms_error_N"] < 0.75
               and exp4["hybrid"]["force_rms_error_N"]
               < exp4["conventional"]["force_rms_error_N"]),
         "exp4_cylinder_variable_force"),
    ]
    lines = [
        "# Reproduction of the seed's Section IV",
        "",
        "Generated by `python -m hfic_drake.reproduction` from the JSON tables in "
        "`reproduction/` (written by `python -m hfic_drake.reproduction --run`, which runs the "
        "commands listed); `tests/test_reproduction.py` checks that this file matches them. "
        "Figures: `reproduction/<scenario>.png`. All metrics are over the path phase, after "
        "the approach and the activation blending.",
        "",
        f"Where our setup differs from the seed's, in every row: {DIFFERENCES}. "
        "Sim. 1 runs the ideal setting (ideal torques, true contact wrench, no delay); the "
        "experiments run the realistic robot (flexible-joint torque loop at 3 kHz, momentum "
        "observer as the only force source, one tick of measurement delay).",
        "",
        "| claim of the seed | what we measure | holds | command |",
        "|---|---|---|---|",
    ]
    for claim, measured, ok, scenario in rows:
        name = scenario.split()[0]
        command = (f"`hfic speed-limit diagrams/{name}.yaml --low {SPEED_RANGE[0]} --high "
                   f"{SPEED_RANGE[1]} --iterations {SPEED_RANGE[2]} --variants "
                   f"{','.join(SPEED_LIMIT_VARIANTS)}`" if "speed-limit"
                   in scenario else f"`hfic compare diagrams/{name}.yaml`")
        lines.append(f"| {claim} | {measured} | {ok} | {command} |")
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
