"""REPRODUCTION.md and the README's results block, rendered only from the stored tables:
the claims with their verdicts, the speed curves, the sensitivity study, the tuning, the
force error budget, the robustness study, each further arm's section, and the tables."""

from pathlib import Path

from ..analysis.report import format_comparison
from ..analysis.speed_study import Onset, curves_from_dict, format_speed_curves, onset_text
from . import robustness
from .budget import format_budget
from .catalog import (ARMS, BUDGET, COMMAND, DIFFERENCES, EXPERIMENTS, FACTORS_TABLE,
                      MONTE_CARLO_TABLE, RESULTS, SEED_HYBRID_TOP, SEED_LOSS_ONSET, SENSITIVITY,
                      SENSITIVITY_HYBRID, SENSITIVITY_HYBRID_SCALES, SENSITIVITY_SCALES, SPEED,
                      TITLES, Arm, all_tables, speed_table, tuning_sweeps)
from .criteria import (DEGRADES, NO, RECOVERS, ROBUSTNESS_COMMAND, UNDECIDED, UNDECIDED_RULE,
                       YES, claims, robustness_criteria)
from .preset import IMPERFECTIONS, PRESET, drawn_fields
from .tables import LikeForLike, has, like_for_like, load, stored_curves, stored_tables
from .tuning import scenario_gains, tuned_gains, tuning_grid


def _budget_section(results: Path) -> list[str]:
    path = results / f"{BUDGET}.json"
    if not path.is_file():
        return []
    table = load(results, BUDGET)
    return ["## Error budget of the hybrid controller's force error", "",
            "The `hybrid` variant of each experiment, from the ideal setting to the realistic "
            "robot, one element added at a time and kept (cumulative): the torque loop, the "
            "force source and the measurement delay of the experiments' own setting (the "
            f"fourth row is the experiment as in its table), then each imperfection of the "
            f"published-figures preset `diagrams/{PRESET}` (its values and their sources: "
            "`docs/realistic-robot.md`). Force RMS error [N] over the path phase, and in "
            f"brackets what the step adds (`{COMMAND} --budget "
            f"--workers 2`; table `reproduction/{BUDGET}.json`).", "",
            format_budget(table), ""]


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
                    f"{onset_text(curve.loss_onset)} | "
                    f"{onset_text(curve.actuator_onset)} | {onset_text(curve.kept_up_to)} |")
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
            f"(`{COMMAND} --run --only {SENSITIVITY_HYBRID}`; its "
            f"curves `reproduction/{SENSITIVITY_HYBRID}_speed_curves.png`, both controllers' "
            f"onsets `reproduction/{SENSITIVITY}_onsets.png`). Joint speeds are the peak "
            "||qdot|| of the path phase. The ratio is the joint speed the hybrid controller "
            "keeps contact up to over the conventional contact-loss onset; it is a lower bound "
            "(>=) where the hybrid controller never loses contact inside the envelope or the "
            "conventional onset is only an upper bound.", "",
            *[r.replace("||qdot||", "\\|\\|qdot\\|\\|")
              for r in _like_for_like_rows(both)], "",
            _ratio_statement(both), ""]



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
        for f in IMPERFECTIONS)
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
        + ", ".join(f"`{p}`" for p in drawn_fields())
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
    if not has(tables, "robustness"):
        return lines + ["Not run yet.", ""]
    factors_table = load(results, FACTORS_TABLE)
    mc_table = load(results, MONTE_CARLO_TABLE)
    lines += ["### One factor at a time", "",
              f"Force RMS error [N] over the path phase (table "
              f"`reproduction/{FACTORS_TABLE}.json`, figure "
              f"`reproduction/{FACTORS_TABLE}.png`).", ""]
    for alias, name in robustness.FACTOR_EXPERIMENTS.items():
        lines += [f"#### {name}", "", *_factor_rows(factors_table, alias), ""]
    lines += ["### All imperfections together: Monte Carlo on Exp. 3", "",
              f"Table `reproduction/{MONTE_CARLO_TABLE}.json`, figure "
              f"`reproduction/{MONTE_CARLO_TABLE}.png`.", "",
              *_monte_carlo_rows(mc_table), "", _pays_off(mc_table), ""]
    for name in robustness.SPEED_STUDIES:
        table = speed_table(name)
        lines += [f"### Speed curves of {name} on the realistic robot", "",
                  f"Figure: `reproduction/{table}.png`.", "", "```",
                  format_speed_curves(curves_from_dict(load(results, table))), "```", ""]
    return lines


def _and(items: list[str]) -> str:
    """`a`, `b` and `c`."""
    return ", ".join(items[:-1]) + " and " + items[-1] if len(items) > 1 else items[0]


def arm_command(arm: Arm) -> str:
    return f"`{COMMAND} --tune --run --only " + ",".join(arm.scenarios) + "`"


def arm_section(arm: Arm, tables: dict, results: Path) -> list[str]:
    """A further arm's experiments: its tables, speed curves, and the LWR's."""
    lines = [f"## {arm.heading}", "",
             f"{arm.description} Both PIs are tuned on the {arm.name} by the same sweeps, "
             "grids and edge rule as on the LWR (section Tuning of the force loops, the "
             f"`{arm.key}_` rows). Command: {arm_command(arm)}. The claims are judged by the "
             "same criteria as the LWR's, on the tables "
             + _and([f"`{alias}`" for alias in arm.tables()])
             + f" (the `{arm.name}, ` rows of the claims table).", ""]
    if not has(tables, arm.key, (arm,)):
        return lines + ["Not run yet.", ""]
    own = [f"{arm.key}_{a}" for a in arm.experiments]
    lines += ["Force RMS error [N] per variant, the LWR's experiment against the "
              f"{arm.name}'s (a `(!)` marks a run that left the arm's envelope):", "",
              "| variant | " + " | ".join(f"{TITLES[a]} LWR | {TITLES[a]} {arm.name}"
                                         for a in arm.experiments) + " |",
              "|---|" + "---|" * (2 * len(own))]

    def cell(table, variant):
        run = getattr(table, variant, None)
        if run is None:
            return "-"
        return f"{run.force_rms_error_N:.3f}" + ("" if run.within_envelope else " (!)")
    variants = [v for v in vars(tables[own[0]])
                if all(hasattr(tables[alias], v) for alias in own[1:])]
    for v in variants:
        lines.append(f"| {v} | " + " | ".join(f"{cell(tables[a], v)} | {cell(tables[o], v)}"
                                              for a, o in zip(arm.experiments, own)) + " |")
    for name in arm.scenarios:
        lines += ["", f"### {name}", "", f"Figure: `reproduction/{name}.png`.", "", "```",
                  format_comparison(load(results, name), pad_in_metres=True),
                  "```"]
    if arm.speed is not None:
        lines += ["", f"### Speed curves of {arm.speed}", "",
                  f"Figure: `reproduction/{arm.speed}_speed_curves.png`.", "", "```",
                  format_speed_curves(stored_curves(arm.speed, results)), "```"]
    return lines + [""]


def _tuning_section(results: Path, arms) -> list[str]:
    lines = ["## Tuning of the force loops", "",
             "Each PI is tuned by a recorded sweep, by the same procedure for both controllers "
             "(the same tuning budget); the choice is the valid run (no contact-loss phase, "
             "inside the envelope) with the lowest force RMS error, or, where no run is "
             "valid, the run without contact loss (else any run) with the lowest error "
             f"(`{COMMAND} --tune`, tables in `reproduction/tuning/`). "
             "The edge rule, the same for every sweep: where a chosen gain is the largest "
             "(smallest) value of its grid, the grid is widened by the next value of the "
             "sequence 0, 0.1, 0.3, 1, 3, 10, 30, ... past that edge and the choice is made "
             "again, until it is interior or the next value is outside the range the "
             "scenario validator allows for that gain (a gain of 0 is such a limit: gains "
             "are not negative). Both controllers start from the same grid.", "",
             "| sweep | tunes | grid run (after the edge rule) | chosen | in the scenario "
             "file |", "|---|---|---|---|---|"]
    for name, (scenario, variant) in tuning_sweeps(arms).items():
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


def render(results: Path = RESULTS, arms=ARMS) -> str:
    """REPRODUCTION.md: the claims of the seed, the LWR's studies and each arm's."""
    tables = stored_tables(results, arms)
    lines = [
        "# Reproduction of the seed's Section IV",
        "",
        f"Generated by `{COMMAND}` from the JSON tables in "
        f"`reproduction/` (written by `{COMMAND} --run`, which runs the "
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
                                        for a, n in all_tables(arms).items())
        + ". A claim holds when all its criteria do. " + UNDECIDED_RULE + " Definitions of "
        "the metrics (contact loss, lift-off, envelope): docs/cli.md, section \"Comparison "
        "keys\".",
        "",
        "| claim of the seed | judged when (else undecided) | criterion (all must hold) | "
        "what we measure | verdict | command |",
        "|---|---|---|---|---|---|",
    ]
    reasons = []
    for claim in claims(tables, arms):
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
    lines += _tuning_section(results, arms)
    lines += _budget_section(results)
    lines += _robustness_section(tables, results)
    for arm in arms:
        lines += arm_section(arm, tables, results)
    lines += ["## Tables", ""]
    for name in EXPERIMENTS.values():
        lines += [f"### {name}", "", "```",
                  format_comparison(load(results, name), pad_in_metres=True), "```", ""]
    return "\n".join(lines)


_RESULTS_BLOCK = ("<!-- results:start -->\n", "<!-- results:end -->\n")


def render_summary(results: Path = RESULTS, arms=ARMS) -> str:
    """The README's results block: every claim with its verdict and what we measure."""
    tables = stored_tables(results, arms)
    lines = ["| claim of the seed | verdict | what we measure |", "|---|---|---|"]
    verdicts = [(claim, claim.verdict(tables)) for claim in claims(tables, arms)]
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
