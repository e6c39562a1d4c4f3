"""The robustness study's plan and tables (hfic_drake/studies/robustness.py, on the preset's
imperfections of studies/preset.py), and the sweeps' random draws it uses: the same seed gives
the same draws and the same runs, each factor changes only its own fields, the preset levels
are the preset, the budget, the factors and the draws read the one list of imperfections, a
stored run is never run again, and the statistics are what their definitions give."""

import dataclasses as dc
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hfic_drake.runs.compare import variant_scenario
from hfic_drake.runs.sweep import RandomSamples, Range, SweepSpec, draw_samples, load_sweep
from hfic_drake.scenario.loader import dump_scenario
from hfic_drake.scenario.overrides import copy_field, get_field
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.scenario.schema import UserError
from hfic_drake.station.preflight import load_scenario
from hfic_drake.studies import budget, preset, robustness, runner


def _write_sweep(tmp_path, random_text: str):
    path = tmp_path / "s.yaml"
    path.write_text(f"scenario: {diagrams_dir() / 'circle_flat.yaml'}\nvariants: [hybrid]\n"
                    f"random:\n{random_text}")
    return path


def test_normal_draws_have_the_mean_and_spread_they_are_given(tmp_path):
    path = _write_sweep(tmp_path, "  samples: 200\n  seed: 3\n  normal:\n"
                        "    controller_model.surface_offset: {mean: 0.001, std: 0.002}\n")
    x = np.array([p.params["controller_model.surface_offset"] for p in load_sweep(path).points])
    assert len(x) == 200
    assert abs(x.mean() - 0.001) < 4 * 0.002 / math.sqrt(200)
    assert 0.8 * 0.002 < x.std() < 1.2 * 0.002
    again = [p.params for p in load_sweep(path).points]
    assert again == [p.params for p in load_sweep(path).points]


def test_integer_ranges_draw_whole_numbers_inside_the_range():
    spec = SweepSpec(random=RandomSamples(samples=50, seed=1, ranges={
        "sensing.seed": Range(3, 7, integer=True)}))
    seeds = [d["sensing.seed"] for d in draw_samples(spec, "test")]
    assert all(isinstance(s, int) and 3 <= s <= 7 for s in seeds)
    assert set(seeds) == {3, 4, 5, 6, 7}


@pytest.mark.parametrize("text, words", [
    ("  samples: 2\n  normal:\n    speed_scale: {mean: 1.0, std: -0.1}\n",
     ["random.normal.speed_scale", "std >= 0"]),
    ("  samples: 2\n  ranges:\n    sensing.seed: {low: 0.5, high: 3, integer: true}\n",
     ["random.ranges.sensing.seed", "whole"]),
    ("  samples: 2\n  ranges:\n    speed_scale: {low: 0.5, high: 1.0}\n  normal:\n"
     "    speed_scale: {mean: 1.0, std: 0.1}\n", ["speed_scale", "both"]),
    ("  samples: 2\n", ["neither 'ranges' nor 'normal'"]),
])
def test_malformed_draws_are_refused_naming_the_key(tmp_path, text, words):
    with pytest.raises(UserError) as error:
        load_sweep(_write_sweep(tmp_path, text))
    assert all(w in str(error.value) for w in words), str(error.value)


def test_the_same_seed_gives_the_same_draws_and_runs_in_another_interpreter():
    part = robustness.monte_carlo_part()
    assert len(part.sweep.points) == len(robustness.CONTROLLERS) * len(
        robustness.MONTE_CARLO_SCALES) * robustness.MONTE_CARLO.samples
    assert len(set(part.labels)) == len(part.sweep.points)
    code = ("from hfic_drake.studies import robustness; "
            "print('\\n'.join(p.key for p in robustness.monte_carlo_part().sweep.points))")
    keys = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.split()
    assert keys == [p.key for p in part.sweep.points]


def test_another_seed_gives_other_draws(monkeypatch):
    draws = robustness.monte_carlo_draws()
    monkeypatch.setattr(robustness, "MONTE_CARLO", dc.replace(robustness.MONTE_CARLO, seed=21))
    assert robustness.monte_carlo_draws() != draws


def test_the_draws_spread_the_signed_errors_by_the_presets_values():
    draws = robustness.monte_carlo_draws()
    for path, preset in (("controller_model.surface_offset", 0.001),
                         ("sensing.force_bias", 0.5)):
        x = np.array([d[path] for d in draws])
        assert (x > 0).any() and (x < 0).any()  # zero mean: both signs occur
        assert 0.5 * preset < x.std() < 1.6 * preset


def test_the_factors_at_their_preset_level_are_the_whole_preset(monkeypatch):
    experiment = load_scenario(diagrams_dir() / "exp1_figure_eight_flat.yaml")
    robustness.check_factors(experiment)
    imperfections = preset.IMPERFECTIONS
    assert imperfections[4].name == "force_bias"
    wrong = [dc.replace(imperfections[4], levels={
        **imperfections[4].levels, "preset": {"sensing.force_bias": 0.4}})]
    monkeypatch.setattr(preset, "IMPERFECTIONS", imperfections[:4] + wrong + imperfections[5:])
    with pytest.raises(AssertionError, match="force_bias"):
        robustness.check_factors(experiment)
    monkeypatch.setattr(preset, "IMPERFECTIONS", imperfections[:4] + imperfections[5:])
    with pytest.raises(AssertionError, match="not the whole preset"):
        robustness.check_factors(load_scenario(diagrams_dir() / "exp1_figure_eight_flat.yaml"))


def test_each_factor_changes_only_its_own_fields():
    experiment = load_scenario(diagrams_dir() / "exp3_cylinder_fast.yaml")
    nominal = variant_scenario(experiment, "hybrid")
    real = preset.realistic(experiment, "hybrid")
    for factor in preset.IMPERFECTIONS:
        for level, values in factor.levels.items():
            s = factor.scenario(nominal, real, level)
            assert all(get_field(s, p) == v for p, v in values.items())
            for path in [*factor.copied, *(p.split("[")[0] for p in values)]:
                copy_field(s, nominal, path)
            assert dump_scenario(s) == dump_scenario(nominal), (factor.name, level)


def test_a_factor_part_has_both_references_and_every_level():
    part = robustness.factor_part("exp4")
    levels = sum(len(f.levels) for f in preset.IMPERFECTIONS)
    assert len(part.sweep.points) == len(robustness.CONTROLLERS) * (2 + levels)
    assert {label for label in part.labels.values() if len(label) == 2} == {
        (v, r) for v in robustness.CONTROLLERS for r in (robustness.IDEAL, robustness.NOMINAL)}


def test_wilson_intervals_match_their_closed_forms():
    z2 = robustness.Z95 ** 2
    assert robustness.wilson_interval(0, 30) == pytest.approx((0.0, z2 / (30 + z2)))
    assert robustness.wilson_interval(30, 30) == pytest.approx((30 / (30 + z2), 1.0))
    lo, hi = robustness.wilson_interval(15, 30)
    assert lo == pytest.approx(1 - hi) and 0.33 < lo < 0.34
    lo, hi = robustness.wilson_interval(3, 30)
    assert lo < 0.1 < hi and lo > 0.0


def _fake_rows(part, rms_of_label, loss_of_label=lambda label: 0):
    """Stored-run records for every point of `part`, as run_sweep writes them."""
    rows = {}
    for point in part.sweep.points:
        label = part.labels[point.key]
        rows[point.key] = {"key": point.key, "index": point.index, "variant": point.variant,
                           "status": "ok", "error": "", "wall_time_s": 1.0,
                           "realtime_factor": 1.0, "force_rms_error_N": rms_of_label(label),
                           "force_mean_error_N": 0.0, "force_max_error_N": 1.0,
                           "min_force_N": 9.0, "contact_loss_count": loss_of_label(label),
                           "within_envelope": True, "envelope_violation": "",
                           "peak_joint_speed_norm_rad_s": 2.0}
    return rows


def _store(folder, rows):
    (folder / "runs").mkdir(parents=True)
    for key, row in rows.items():
        (folder / "runs" / f"{key}.json").write_text(json.dumps(row))
    (folder / "sweep.json").write_text("{}")


def test_the_monte_carlo_table_is_the_draws_statistics(tmp_path):
    part = robustness.monte_carlo_part()
    # hybrid: error 0.01 * draw index; conventional_pi loses contact in draws 0, 1, 2.
    rows = _fake_rows(part, lambda label: 0.01 * label[2],
                      lambda label: int(label[0] == "conventional_pi" and label[2] < 3))
    _store(tmp_path / part.name, rows)
    table = robustness.monte_carlo_table(part, tmp_path)
    cell = table["hybrid"]["scale_100"]
    assert cell["force_rms_median_N"] == pytest.approx(np.median(0.01 * np.arange(30)))
    assert cell["force_rms_p90_N"] == pytest.approx(np.percentile(0.01 * np.arange(30), 90))
    assert cell["contact_losses"] == 0 and cell["loss_interval"][0] == 0.0
    lost = table["conventional_pi"]["scale_125"]
    assert (lost["contact_losses"], lost["loss_probability"]) == (3, 0.1)
    assert lost["loss_interval"] == pytest.approx(list(robustness.wilson_interval(3, 30)))


def test_a_stored_run_is_not_run_again_and_a_missing_one_is_reported(tmp_path, monkeypatch):
    part = robustness.speed_part("exp2_arc_flat")
    rows = _fake_rows(part, lambda label: 0.1)
    submitted = []

    class Client:
        def submit(self, *args, **kwargs):
            submitted.append(kwargs["key"])
            raise RuntimeError("nothing should run")

    monkeypatch.setattr(robustness, "parts", lambda: [part])
    monkeypatch.setattr(runner, "write_tables", lambda *a: None)
    _store(tmp_path / "robustness" / part.name, rows)
    runner.run_study(tmp_path, Client(), log=lambda *_: None, progress=False)
    assert submitted == []
    first = next(iter(rows))
    (tmp_path / "robustness" / part.name / "runs" / f"{first}.json").unlink()
    with pytest.raises(RuntimeError, match="1 of 24 runs have not run yet"):
        robustness.speed_curves_of(part, tmp_path / "robustness")
    with pytest.raises(RuntimeError, match="nothing should run"):
        runner.run_study(tmp_path, Client(), log=lambda *_: None, progress=False)
    assert submitted == [f"hfic-run-{first}"]


def test_a_folder_of_another_version_is_run_anew(tmp_path, monkeypatch):
    """A run stored in a part's folder that is no point of the part (another version of the
    scenarios) empties the folder before the part runs; a folder of its own runs is kept."""
    part = robustness.speed_part("exp2_arc_flat")
    folder = tmp_path / "robustness" / part.name
    _store(folder, _fake_rows(part, lambda label: 0.1))
    logged = []
    assert not runner.start_anew_if_stale(folder, part.sweep, logged.append)
    stale = folder / "runs" / "stale.json"
    stale.write_text(json.dumps({"key": "of-another-version"}))
    assert runner.start_anew_if_stale(folder, part.sweep, logged.append)
    assert not folder.exists() and len(logged) == 1 and str(folder) in logged[0]


def test_the_budget_the_factors_and_the_draws_read_one_list_of_imperfections(monkeypatch):
    """The budget adds each imperfection of the preset once (its fields), the one-factor
    study's factors are the imperfections, and the Monte Carlo draws the fields they mark as
    of unknown sign: one more field marked there is one more normal in the draws."""
    names = [i.name for i in preset.IMPERFECTIONS]
    steps = budget.budget_steps()
    assert sorted(budget.ORDER) == sorted(names)
    assert [label for label, _ in steps[len(budget.OWN_SETTING):]] == [
        next(i.budget for i in preset.IMPERFECTIONS if i.name == n) for n in budget.ORDER]
    model_error = next(fields for label, fields in steps if "model error" in label)
    assert set(model_error) == {"controller_model.link_mass_scale",
                                "controller_model.link_inertia_scale",
                                "controller_model.link_error_seed",
                                "controller_model.link_error_std",
                                "controller_model.tool_com_offset"}
    assert list(robustness.factor_part("exp1").labels.values())[2][1] == names[0]
    assert set(robustness.monte_carlo_draws()[0]) == {*preset.drawn_fields(),
                                                      *robustness.MONTE_CARLO.ranges}
    friction = next(i for i in preset.IMPERFECTIONS if i.name == "friction")
    more = [dc.replace(friction, drawn=("robot.joint_friction.scale",)) if i is friction else i
            for i in preset.IMPERFECTIONS]
    monkeypatch.setattr(preset, "IMPERFECTIONS", more)
    draws = robustness.monte_carlo_draws()
    assert "robot.joint_friction.scale" in draws[0]
    assert np.std([d["robot.joint_friction.scale"] for d in draws]) > 0.5  # std: the preset's 1


def test_every_run_of_the_study_is_stored_under_its_key():
    """`--robustness` finds every run of the study in reproduction/ and runs none again (a
    change of the schema or of run_key that moves the keys fails here)."""
    from hfic_drake.studies.catalog import RESULTS

    for part in robustness.parts():
        stored = {p.stem for p in (RESULTS / "robustness" / part.name / "runs").glob("*.json")}
        assert stored == {p.key for p in part.sweep.points}, part.name
