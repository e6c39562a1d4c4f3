"""The seed's Section IV as system-level checks on the shipped scenario files (paths
shortened where the claim allows, so the suite stays fast)."""

import json

import numpy as np
import pytest

from hfic_drake.cli import main
from hfic_drake.runs.compare import compare
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.preflight import load_scenario


def run(name, text="", variants=None):
    scenario = load_scenario(diagrams_dir() / f"{name}.yaml", text)
    runs = compare(scenario, variants, progress=False, log=lambda *_: None)
    for variant, (_, m) in runs.items():
        print(f"{name} {variant:>24}: force RMS {m['force_rms_error_N']:.4f} N, max "
              f"{m['force_max_error_N']:.3f} N, contact losses {m['contact_loss_count']}, "
              f"peak TCP {m['peak_tcp_speed_m_s']:.3f} m/s, ||qdot|| "
              f"{m['peak_joint_speed_norm_rad_s']:.3f} rad/s")
    return {variant: m for variant, (_, m) in runs.items()}


def test_simulation_1():
    """Ideal setting: the hybrid error is below 2 % of F_des and 10x below the conventional
    one; qdot = 0 in the last term of (19) is measurably worse."""
    m = run("sim1_circle_flat", "path: !Circle {radius: 0.08, peak_speed: 0.55, "
                                "revolutions: 1.0, ramp_time: 0.4}\nduration: 3.6",
            ["hybrid", "conventional", "hybrid_no_velocity_term"])
    hybrid = m["hybrid"]["force_rms_error_N"]
    assert m["hybrid"]["peak_tcp_speed_m_s"] > 0.5
    assert hybrid < 0.02 * 10.0
    assert m["conventional"]["force_rms_error_N"] > 10 * hybrid
    assert m["hybrid_no_velocity_term"]["force_rms_error_N"] > 3 * hybrid


def test_experiment_1():
    """Figure-eight at >= 0.5 m/s peak TCP speed, realistic robot: hybrid beats conventional."""
    m = run("exp1_figure_eight_flat", "duration: 4.2",  # the first half of the eight
            ["hybrid", "conventional"])
    assert m["hybrid"]["peak_tcp_speed_m_s"] >= 0.5
    assert m["hybrid"]["force_rms_error_N"] < m["conventional"]["force_rms_error_N"]
    assert m["hybrid"]["contact_loss_count"] == 0


def test_experiment_2():
    """Force-feedback gains (eq. (6), tuned) reduce the conventional error, and the hybrid
    controller without them beats the conventional one without them. (Whether it also beats
    the tuned baseline is the reproduction's verdict, not asserted here.)"""
    m = run("exp2_arc_flat", variants=["hybrid", "conventional", "conventional_pi"])
    assert m["hybrid"]["peak_tcp_speed_m_s"] >= 0.45
    assert m["conventional_pi"]["force_rms_error_N"] < m["conventional"]["force_rms_error_N"]
    assert m["hybrid"]["force_rms_error_N"] < m["conventional"]["force_rms_error_N"]


def test_experiment_3():
    """On the cylinder at the path's speed the hybrid controller keeps contact throughout,
    well pressed, with a force error several times below the conventional one's. (Whether the
    conventional one loses contact is the reproduction's verdict, not asserted here.)"""
    m = run("exp3_cylinder_fast", variants=["hybrid", "conventional"])
    assert m["hybrid"]["contact_loss_count"] == m["hybrid"]["lift_off_count"] == 0
    assert m["hybrid"]["min_force_N"] > 0.5 * 10.0
    assert m["conventional"]["force_rms_error_N"] > 5 * m["hybrid"]["force_rms_error_N"]


def test_experiment_4():
    """The 5-10 N profile is tracked with RMS error below 10 % of the mean F_des, with the
    momentum observer as the only force source."""
    scenario = load_scenario(diagrams_dir() / "exp4_cylinder_variable_force.yaml")
    assert type(scenario.sensing.force_source).__name__ == "MomentumObserver"
    m = run("exp4_cylinder_variable_force", variants=["hybrid"])["hybrid"]
    mean_F_des = np.mean(scenario.desired_force.values[1:])
    assert m["force_rms_error_N"] < 0.1 * mean_F_des
    assert m["contact_loss_count"] == 0


@pytest.mark.parametrize("path", sorted(diagrams_dir().glob("*.yaml")), ids=lambda p: p.stem)
def test_compare_writes_figure_and_table(path, tmp_path):
    """Smoke run of `hfic compare` on every scenario file (0.3 s)."""
    table = tmp_path / "table.json"
    assert main(["compare", str(path), "--duration", "0.3", "--out", str(tmp_path),
                 "--json", str(table)]) == 0
    values = json.loads(table.read_text())
    scenario = load_scenario(path)
    assert set(values) == set(scenario.variants)
    for metrics in values.values():
        for key in ("force_rms_error_N", "force_max_error_N", "contact_loss_count",
                    "contact_loss_time_s", "peak_joint_speed_norm_rad_s", "peak_tcp_speed_m_s",
                    "peak_tcp_angular_speed_rad_s"):
            assert key in metrics
    figure, = tmp_path.glob(f"{path.stem}_compare_*.png")
    assert figure.stat().st_size > 10_000


def test_speed_limit_reads_both_onsets_off_the_speed_curves(tmp_path):
    """A short idealized circle: the conventional controller keeps contact at half speed and
    loses it at 1.5x while still inside the robot's envelope; the hybrid one keeps it at
    both, so the joint-speed ratio is a lower bound. Through the CLI, in process."""
    out = tmp_path / "curves.json"
    assert main(["speed-limit", str(diagrams_dir() / "circle_flat.yaml"), "--scenario-text",
                 "path: !Circle {radius: 0.08, peak_speed: 0.3, revolutions: 1.0, "
                 "ramp_time: 0.3}\nduration: 1.5", "--scales", "0.5,1.5",
                 "--workers", "0", "--out", str(tmp_path), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    conventional, hybrid = data["curves"]["conventional"], data["curves"]["hybrid"]
    assert conventional["loss_onset"]["speed_scale"] == 1.5
    assert conventional["kept_up_to"]["speed_scale"] == 0.5
    assert all(m["within_envelope"] for m in conventional["metrics"])
    assert hybrid["loss_onset"] is None
    assert [m["contact_loss_count"] for m in hybrid["metrics"]] == [0, 0]
    assert data["ratio"]["lower_bound"]
    assert data["ratio"]["value"] == pytest.approx(
        hybrid["kept_up_to"]["joint_speed_norm_rad_s"]
        / conventional["loss_onset"]["joint_speed_norm_rad_s"])
    figure, = tmp_path.glob("circle_flat_speed_curves_*.png")
    assert figure.stat().st_size > 20_000
