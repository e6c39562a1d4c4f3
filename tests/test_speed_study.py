"""Onsets and the speed ratio read off speed curves whose answer is known."""

import pytest

from hfic_drake.analysis.speed_study import (SpeedCurve, curves_as_dict, curves_from_dict,
                                             format_speed_curves, speed_ratio)


def run(qdot, losses=0, violation=""):
    """The metrics of one run whose speeds scale with its peak joint-velocity norm."""
    return {"peak_joint_speed_norm_rad_s": qdot, "peak_tcp_speed_m_s": 0.1 * qdot,
            "peak_tcp_angular_speed_rad_s": 0.6 * qdot, "contact_loss_count": losses,
            "within_envelope": not violation, "envelope_violation": violation,
            "force_rms_error_N": 0.1 * qdot, "min_force_N": 10.0 - qdot, "lift_off_count": 0}


SCALES = [0.5, 1.0, 1.5, 2.0]


def test_the_loss_onset_is_the_first_losing_run_inside_the_envelope():
    curve = SpeedCurve("conventional", SCALES, [run(0.4), run(0.8, 2), run(1.2, 3),
                                                 run(1.6, 0, "joint velocity")])
    assert curve.loss_onset().speed_scale == 1.0
    assert curve.loss_onset().joint_speed_norm_rad_s == 0.8
    assert curve.loss_onset().tcp_angular_speed_rad_s == pytest.approx(0.48)
    assert curve.actuator_onset().speed_scale == 2.0
    assert curve.actuator_onset().what == "joint velocity"
    assert curve.kept_up_to().speed_scale == 0.5


def test_a_loss_beyond_the_envelope_does_not_count():
    curve = SpeedCurve("conventional", SCALES, [run(0.4), run(0.8), run(1.2, 1, "torque"),
                                                 run(1.6, 4, "torque")])
    assert curve.loss_onset() is None
    assert curve.actuator_onset().speed_scale == 1.5
    assert curve.kept_up_to().joint_speed_norm_rad_s == 0.8


def test_the_ratio_is_a_lower_bound_when_the_faster_controller_never_loses_contact():
    conventional = SpeedCurve("conventional", SCALES, [run(0.4), run(0.8, 1), run(1.2, 1),
                                                        run(1.6, 2)])
    hybrid = SpeedCurve("hybrid", SCALES, [run(0.7), run(1.5), run(2.9),
                                            run(3.5, 0, "joint velocity")])
    ratio = speed_ratio(hybrid, conventional)
    assert ratio.value == pytest.approx(2.9 / 0.8)
    assert ratio.lower_bound
    assert ratio.text.startswith(">= 3.62")


def test_the_ratio_is_exact_when_both_lose_contact_and_absent_when_the_slower_never_does():
    conventional = SpeedCurve("conventional", SCALES, [run(0.4), run(0.8, 1), run(1.2, 1),
                                                        run(1.6, 2)])
    hybrid = SpeedCurve("hybrid", SCALES, [run(0.7), run(1.5), run(2.9, 1), run(3.5, 1)])
    ratio = speed_ratio(hybrid, conventional)
    assert (ratio.value, ratio.lower_bound) == (pytest.approx(1.5 / 0.8), False)
    never = speed_ratio(hybrid, SpeedCurve("conventional", SCALES, [run(q) for q in
                                                                      (1, 2, 3, 4)]))
    assert never.value is None and "never lost contact" in never.text


def test_bad_curves_are_rejected_and_the_table_names_both_onsets():
    with pytest.raises(ValueError, match="ascend"):
        SpeedCurve("x", [1.0, 0.5], [run(1), run(2)])
    with pytest.raises(ValueError, match="one metrics dict per scale"):
        SpeedCurve("x", [1.0], [])
    text = format_speed_curves({"conventional": SpeedCurve(
        "conventional", SCALES, [run(0.4), run(0.8, 2), run(1.2, 3),
                                 run(1.6, 0, "joint velocity")])})
    assert "contact-loss onset    scale 1.000: ||qdot|| 0.80 rad/s" in text
    assert "actuator-limit onset  scale 2.000: ||qdot|| 1.60 rad/s" in text
    assert "(joint velocity)" in text


def test_the_speed_curves_figure_is_drawn(tmp_path, monkeypatch):
    from hfic_drake.analysis import figures

    saved = []
    save = figures._save
    monkeypatch.setattr(figures, "_save", lambda fig, *a: saved.append(fig) or save(fig, *a))

    curves = {"conventional": SpeedCurve("conventional", SCALES, [
        run(0.4), run(0.8, 2), run(1.2, 3), run(1.6, 0, "joint velocity")]),
        "hybrid": SpeedCurve("hybrid", SCALES, [run(0.7), run(1.5), run(2.9), run(3.5)])}
    for c in curves.values():
        for m in c.metrics:
            m["max_lift_off_m"] = 0.0
    path = figures.speed_curves_figure(curves, "test", tmp_path / "curves.png")
    assert path.stat().st_size > 20_000
    # One legend, below the panels: it covers none of them.
    (fig,) = saved
    (legend,) = fig.legends
    box = legend.get_window_extent()
    assert all(ax.get_legend() is None for ax in fig.axes)
    assert all(box.y1 <= ax.get_window_extent().y0 for ax in fig.axes)


def test_stored_curves_read_back_with_their_onsets():
    curves = {"conventional": SpeedCurve("conventional", SCALES, [
        run(0.4), run(0.8, 2), run(1.2, 3), run(1.6, 0, "joint velocity")])}
    stored = curves_as_dict(curves)
    again = curves_from_dict(stored)
    assert again["conventional"] == curves["conventional"]
    assert curves_as_dict(again) == stored


@pytest.mark.parametrize("scale", [0.4, 0.75, 1.0, 1.5])
def test_each_run_of_a_speed_curve_holds_its_whole_path(scale):
    from hfic_drake.station.builder import build_diagram
    from hfic_drake.runs.compare import covering_duration
    from hfic_drake.scenario.overrides import with_overrides
    from hfic_drake.scenario.resources import diagrams_dir
    from hfic_drake.station.preflight import load_scenario

    base = load_scenario(diagrams_dir() / "exp3_cylinder_fast.yaml")
    duration = covering_duration(base, scale)
    end = build_diagram(with_overrides(base, {"speed_scale": scale})).trajectory.end_time
    assert end <= duration <= 2.1 + (base.duration - 2.1) * max(1.0, 1.0 / scale)
