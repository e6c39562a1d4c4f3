"""The robustness study: the hybrid controller, its PI (20) and the conventional baseline
with its PI (6) on the realistic robot of the published-figures preset.

    hfic reproduce --robustness --workers 2

Four parts, each a resumable sweep folder `reproduction/robustness/<part>/` (a finished run
is stored at once and never run again, `sweep.run_sweep`):
- `factors_<exp>`: one imperfection of the preset at a time (preset.IMPERFECTIONS) at three
  magnitudes up to and past the
  preset's value, on Exp. 1, 3 and 4, with the ideal setting and the experiment itself as
  references;
- `monte_carlo_exp3`: every imperfection at the preset together, MONTE_CARLO.samples seeded
  draws of the unknown errors, at the speed scales MONTE_CARLO_SCALES of Exp. 3;
- `speed_exp2`, `speed_exp3`: speed curves of Exp. 2 and Exp. 3 with the preset.
Their summaries are the tables REPRODUCTION.md renders and its criteria read:
`robustness_factors.json`, `robustness_monte_carlo.json` and
`<experiment>_realistic_speed_curves.json` (written by runner.write_tables). Every compared
controller keeps the gains of its recorded tuning sweep: nothing is tuned for this study.
"""

import dataclasses as dc
import math
from pathlib import Path

import numpy as np

from ..analysis.speed_study import SpeedCurve
from ..runs.compare import covering_duration, variant_scenario
from ..runs.sweep import (Normal, RandomSamples, Range, Sweep, SweepResult, SweepSpec,
                          draw_samples, make_point, metric_names)
from ..scenario.loader import dump_scenario
from ..scenario.overrides import get_field, with_overrides
from ..scenario.resources import diagrams_dir
from ..station.preflight import load_scenario
from . import preset
from .catalog import EXPERIMENTS, ROBUSTNESS_SPEED
from .preset import ideal_setting, realistic

CONTROLLERS = ("hybrid", "hybrid_pi", "conventional_pi")
# The experiments of the one-factor study, by the names the criteria use.
FACTOR_EXPERIMENTS = {a: EXPERIMENTS[a] for a in ("exp1", "exp3", "exp4")}
# The two reference settings of every experiment and controller.
IDEAL, NOMINAL = "ideal", "nominal"
# The Monte-Carlo draws: every imperfection at the preset, with the errors that differ from
# one robot and workpiece to the next drawn. The signed ones are zero-mean normals whose
# standard deviation is the preset's value (the fields `drawn` of preset.IMPERFECTIONS); the
# link errors and the sensor noise are new realisations (seeds). Friction and the command
# delay stay the preset's.
MONTE_CARLO = RandomSamples(samples=30, seed=20, ranges={
    "controller_model.link_error_seed": Range(0, 2 ** 31 - 1, integer=True),
    "sensing.seed": Range(0, 2 ** 31 - 1, integer=True)})
MONTE_CARLO_EXPERIMENT = EXPERIMENTS["exp3"]
MONTE_CARLO_SCALES = (0.5, 1.0, 1.25)
# The speed curves on the realistic robot (catalog.ROBUSTNESS_SPEED), by scenario file.
SPEED_STUDIES = {EXPERIMENTS[a]: design for a, design in ROBUSTNESS_SPEED.items()}
# What the stored tables keep of a run's comparison metrics.
KEPT = ("force_rms_error_N", "force_mean_error_N", "force_max_error_N", "min_force_N",
        "contact_loss_count", "within_envelope", "envelope_violation",
        "peak_joint_speed_norm_rad_s")
Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


def check_factors(experiment) -> None:
    """Every factor's level "preset" is the preset file's value, and the factors together
    at it make the whole preset (no imperfection of the preset is left out)."""
    real = realistic(experiment, CONTROLLERS[0])
    s = variant_scenario(experiment, CONTROLLERS[0])
    for factor in preset.IMPERFECTIONS:
        for path, value in factor.levels["preset"].items():
            if get_field(real, path) != value:
                raise AssertionError(f"factor {factor.name}: {path} = {value} at its level "
                                     f"'preset', the preset has {get_field(real, path)}")
        s = factor.scenario(s, real, "preset")
    if dump_scenario(s) != dump_scenario(real):
        raise AssertionError("the factors at their preset levels are not the whole preset")


@dc.dataclass
class Part:
    """One resumable folder of the study: its sweep, and each point's label."""

    name: str
    sweep: Sweep
    labels: dict  # point key -> tuple naming the run in the summary


def _sweep(name: str, scenario_file: str, points: list, parameters: list, spec=None) -> Sweep:
    return Sweep(f"robustness:{name}", spec or SweepSpec(scenario=scenario_file),
                 parameters, [], metric_names(), points)


def factor_part(alias: str) -> Part:
    """Exp. `alias`: every controller in the ideal setting, as the experiment, and with each
    factor at each level."""
    name = FACTOR_EXPERIMENTS[alias]
    experiment = load_scenario(diagrams_dir() / f"{name}.yaml")
    check_factors(experiment)
    points, labels, parameters = [], {}, []
    for variant in CONTROLLERS:
        s = variant_scenario(experiment, variant)
        real = realistic(experiment, variant)
        runs = [((variant, IDEAL), {}, ideal_setting(s)), ((variant, NOMINAL), {}, s)]
        runs += [((variant, f.name, level), values, f.scenario(s, real, level))
                 for f in preset.IMPERFECTIONS for level, values in f.levels.items()]
        for label, values, scenario in runs:
            parameters += [p for p in values if p not in parameters]
            point = make_point(len(points), variant, values, scenario)
            points.append(point)
            labels[point.key] = label
    return Part(f"factors_{alias}", _sweep(f"factors_{alias}", name, points, parameters), labels)


def monte_carlo_draws() -> list[dict]:
    """The draws (seeded): the integer seeds of MONTE_CARLO, and a zero-mean normal per
    drawn field of the preset's imperfections with the preset's value as its standard
    deviation."""
    experiment = load_scenario(diagrams_dir() / f"{MONTE_CARLO_EXPERIMENT}.yaml")
    real = realistic(experiment, CONTROLLERS[0])
    spread = dc.replace(MONTE_CARLO, normal={
        p: Normal(0.0, abs(float(get_field(real, p)))) for p in preset.drawn_fields()})
    return draw_samples(SweepSpec(random=spread), "robustness: MONTE_CARLO")


def monte_carlo_part() -> Part:
    experiment = load_scenario(diagrams_dir() / f"{MONTE_CARLO_EXPERIMENT}.yaml")
    draws = monte_carlo_draws()
    points, labels = [], {}
    for variant in CONTROLLERS:
        real = realistic(experiment, variant)
        for scale in MONTE_CARLO_SCALES:
            for i, draw in enumerate(draws):
                values = {"speed_scale": scale, **draw}
                scenario = with_overrides(real, {**values, "duration": covering_duration(
                    real, scale)}, f"robustness draw {i} at speed_scale {scale}")
                point = make_point(len(points), variant, values, scenario)
                points.append(point)
                labels[point.key] = (variant, scale, i)
    parameters = ["speed_scale", *draws[0]]
    return Part("monte_carlo_exp3", _sweep("monte_carlo_exp3", MONTE_CARLO_EXPERIMENT, points,
                                           parameters), labels)


def speed_part(name: str) -> Part:
    """The speed curves of experiment `name` on the realistic robot (each run long enough
    for its whole path, as `hfic speed-limit` runs them)."""
    variants, scales = SPEED_STUDIES[name]
    experiment = load_scenario(diagrams_dir() / f"{name}.yaml")
    points, labels = [], {}
    for variant in variants:
        real = realistic(experiment, variant)
        for scale in scales:
            scenario = with_overrides(real, {"speed_scale": scale, "duration": covering_duration(
                real, scale)}, f"robustness speed curve {variant} at speed_scale {scale}")
            point = make_point(len(points), variant, {"speed_scale": scale}, scenario)
            points.append(point)
            labels[point.key] = (variant, scale)
    part = speed_part_name(name)
    return Part(part, _sweep(part, name, points, ["speed_scale"]), labels)


def speed_part_name(name: str) -> str:
    """`speed_exp2` for exp2_arc_flat."""
    return f"speed_{name.split('_')[0]}"


def parts() -> list[Part]:
    """In the order they run: the claims' runs first (the speed curves, Exp. 1's factors),
    then the Monte-Carlo draws, then the other experiments' factors."""
    return [*(speed_part(name) for name in SPEED_STUDIES), factor_part("exp1"),
            monte_carlo_part(), factor_part("exp3"), factor_part("exp4")]


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a proportion of k in n (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


def _kept(row: dict) -> dict:
    """A stored run's metrics as the tables keep them; a run that failed (an error or a
    timeout) is outside every comparison: not within the envelope, and says why."""
    if row["status"] != "ok":
        return {"status": row["status"], "within_envelope": False,
                "envelope_violation": f"the run failed: {row['error']}"}
    return {"status": "ok", **{k: row[k] for k in KEPT}}


def _rows(part: Part, folder: Path) -> dict:
    """The stored runs of `part`, by label; raises if some have not run yet."""
    rows = SweepResult(folder, part.sweep).rows
    missing = [k for k in part.labels if k not in rows]
    if missing:
        raise RuntimeError(f"{folder}: {len(missing)} of {len(part.labels)} runs have not run "
                           "yet (run the study again to finish them)")
    return {part.labels[k]: rows[k] for k in part.labels}


def factors_table(factor_parts: dict, folder: Path) -> dict:
    """alias -> variant -> {ideal, nominal, <factor> -> <level> -> metrics}, and the
    factors' definitions."""
    out = {"factors": {f.name: {"meaning": f.meaning, "levels": f.levels}
                       for f in preset.IMPERFECTIONS}}
    for alias, part in factor_parts.items():
        table = out.setdefault(alias, {})
        for label, row in _rows(part, folder / part.name).items():
            node = table.setdefault(label[0], {})
            for key in label[1:-1]:
                node = node.setdefault(key, {})
            node[label[-1]] = _kept(row)
    return out


def scale_key(scale: float) -> str:
    """`scale_100` for 1.0: a name the criteria can write."""
    return f"scale_{round(100 * scale):03d}"


def monte_carlo_table(part: Part, folder: Path) -> dict:
    """variant -> scale_key -> the draws' statistics: force RMS error (every draw's, median,
    90th percentile) of the runs that finished, contact-loss and envelope-exit counts with
    their 95 % Wilson intervals."""
    rows = _rows(part, folder / part.name)
    out = {"draws": MONTE_CARLO.samples, "seed": MONTE_CARLO.seed,
           "normal_std_from_preset": list(preset.drawn_fields()),
           "seeds_drawn": list(MONTE_CARLO.ranges), "scales": list(MONTE_CARLO_SCALES)}
    for variant in CONTROLLERS:
        for scale in MONTE_CARLO_SCALES:
            runs = [rows[(variant, scale, i)] for i in range(MONTE_CARLO.samples)]
            ok = [r for r in runs if r["status"] == "ok"]
            rms = [float(r["force_rms_error_N"]) for r in ok]
            losses = sum(1 for r in ok if r["contact_loss_count"] > 0)
            exits = sum(1 for r in ok if not r["within_envelope"])
            n = len(ok)
            out.setdefault(variant, {})[scale_key(scale)] = {
                "speed_scale": scale, "runs": len(runs), "failed": len(runs) - n,
                "force_rms_error_N": rms,
                "force_rms_median_N": float(np.median(rms)) if rms else None,
                "force_rms_p90_N": float(np.percentile(rms, 90)) if rms else None,
                "peak_joint_speed_median_rad_s": float(np.median(
                    [r["peak_joint_speed_norm_rad_s"] for r in ok])) if ok else None,
                "contact_losses": losses, "loss_probability": losses / n if n else None,
                "loss_interval": list(wilson_interval(losses, n)),
                "losses_outside_envelope": sum(1 for r in ok if r["contact_loss_count"] > 0
                                               and not r["within_envelope"]),
                "envelope_exits": exits, "exit_probability": exits / n if n else None,
                "exit_interval": list(wilson_interval(exits, n))}
    return out


def speed_curves_of(part: Part, folder: Path) -> dict[str, SpeedCurve]:
    rows = _rows(part, folder / part.name)
    variants, scales = SPEED_STUDIES[part.sweep.spec.scenario]
    failed = [f"{v} at {s}: {r['error']}" for (v, s), r in rows.items() if r["status"] != "ok"]
    if failed:
        raise RuntimeError(f"{part.name}: runs failed, so no curve: " + "; ".join(failed))
    metric_keys = metric_names()
    return {v: SpeedCurve(v, list(scales), [{k: rows[(v, s)][k] for k in metric_keys}
                                            for s in scales]) for v in variants}
