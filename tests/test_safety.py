"""Safety reflexes at run time (safety.py): the pure checks, and the monitor in a run that
drives the arm past its joint-speed limits (the circle of circle_flat at 5 times its speed)."""

import json
import re

import numpy as np
import pytest

from hfic_drake.analysis.metrics import ENVELOPE_MARK, comparison_metrics
from hfic_drake.analysis.report import format_comparison
from hfic_drake.cli import main
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.results import SimulationResult, StopKind
from hfic_drake.systems.safety import Limits, Violation, exceedances, merge

LIMITS = Limits(velocity=np.full(7, 2.0), torque=np.full(7, 100.0), contact_force=50.0)
PERIOD = 1e-3
REST = (np.zeros(14), np.zeros(7), np.zeros(6))


def test_no_exceedance_at_or_below_the_limits():
    state = np.concatenate([np.zeros(7), np.full(7, 2.0)])  # every joint exactly at its limit
    wrench = np.array([0, 0, 0, 0, 0, 50.0])
    assert exceedances(state, np.full(7, -100.0), wrench, LIMITS) == []


def test_exceedances_name_the_joint_and_value():
    state, torque, wrench = (x.copy() for x in REST)
    state[7 + 1] = -2.5  # joint 2 backwards at 2.5 rad/s
    torque[6] = 120.0
    wrench[3:] = [30.0, 0.0, 40.0]  # |f| = 50 N: at the bound, not over
    assert exceedances(state, torque, wrench, LIMITS) == [
        ("speed", 2, 2.5, 2.0, "rad/s"), ("commanded torque", 7, 120.0, 100.0, "Nm")]
    wrench[5] = 41.0
    assert exceedances(state, torque, wrench, LIMITS)[-1][:3] == \
        ("contact force", 0, pytest.approx(np.hypot(30.0, 41.0)))


def test_a_non_finite_value_is_reported_alone():
    state, torque, wrench = (x.copy() for x in REST)
    state[7 + 3] = 10.0
    torque[4] = np.nan
    (only,) = exceedances(state, torque, wrench, LIMITS)
    assert only[:2] == ("non-finite commanded torque", 5)


def test_merge_extends_consecutive_ticks_and_splits_after_a_gap():
    over = [("speed", 3, 2.2, 2.0, "rad/s")]
    episodes, started = merge((), over, 0.100, PERIOD)
    assert len(started) == 1
    episodes, started = merge(episodes, [("speed", 3, 2.6, 2.0, "rad/s")], 0.101, PERIOD)
    episodes, started = merge(episodes, [("speed", 3, 2.4, 2.0, "rad/s")], 0.102, PERIOD)
    assert started == [] and len(episodes) == 1
    (e,) = episodes
    assert (e.start, e.end, e.peak, e.peak_time) == (0.100, 0.102, 2.6, 0.101)
    episodes, started = merge(episodes, over, 0.110, PERIOD)  # below the limit in between
    assert len(episodes) == 2 and started == [episodes[1]] and episodes[1].start == 0.110


# The fast circle: the joints pass their velocity limits about 0.2 s into the path.
OVERSPEED = ("speed_scale: 5.0\n"
             "path: !Circle {radius: 0.08, peak_speed: 0.55, revolutions: 5.0, ramp_time: 0.4}\n")
SCENARIO = str(diagrams_dir() / "circle_flat.yaml")


def test_on_limit_stop_ends_the_run_at_the_first_overspeed(tmp_path, capsys):
    code = main(["run", SCENARIO, "--scenario-text", OVERSPEED + "safety: {on_limit: stop}",
                 "--duration", "1.0", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    print(err)
    assert code == 3
    assert "Traceback" not in err
    joint = int(re.search(r"stopped at t = [\d.]+ s: safety stop: joint (\d) speed", err)[1])
    log, = map(SimulationResult.load, tmp_path.glob("circle_flat_*.npz"))
    print(f"stopped at t = {log.t[-1]:.4f} s: |qdot_{joint}| = {abs(log.v[-1, joint - 1]):.4f} "
          f"rad/s, limit {log.velocity_limits[joint - 1]:.4f} rad/s")
    assert log.partial and f"joint {joint} speed" in log.stop_reason
    assert 0.0 < log.t[-1] < 1.0 and log.duration == pytest.approx(log.t[-1])
    # The log ends at the first violation: over the limit there, within it before.
    assert abs(log.v[-1, joint - 1]) > log.velocity_limits[joint - 1]
    assert np.all(np.abs(log.v[:-1]) <= log.velocity_limits)
    # Not a valid run, in the metrics and in the comparison table.
    assert log.stop_kind == StopKind.SAFETY
    metrics = comparison_metrics(log)
    assert not metrics["within_envelope"] and "safety stop" in metrics["envelope_violation"]
    table = format_comparison({"stopped": metrics})
    assert f"stopped {ENVELOPE_MARK}" in table and "not a valid run" in table


def test_on_limit_warn_lists_the_overspeed_and_strict_fails(tmp_path, capsys):
    summary = tmp_path / "summary.json"
    argv = ["run", SCENARIO, "--scenario-text", OVERSPEED, "--duration", "0.5", "--out",
            str(tmp_path), "--json", str(summary)]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "hfic: warning:" in err and "safety limit violation" in err
    values = json.loads(summary.read_text())
    log, = map(SimulationResult.load, tmp_path.glob("circle_flat_*.npz"))
    assert not log.partial and values["partial"] is False
    speeds = [v for v in values["safety_violations"] if v["kind"] == "speed"]
    assert speeds, values["safety_violations"]
    for v in speeds:
        print(Violation(**v).describe())
        assert v["peak"] > v["limit"] and 0.0 <= v["start"] <= v["peak_time"] <= v["end"]
        window = (log.t >= v["start"] - PERIOD) & (log.t <= v["end"] + PERIOD)
        assert np.abs(log.v[window, v["joint"] - 1]).max() > log.velocity_limits[v["joint"] - 1]
    assert main(argv + ["--strict", "--overwrite"]) == 3
    assert "--strict" in capsys.readouterr().err
