"""The metrics on synthetic logs whose answer is known: contact-loss phases with hysteresis
and a minimum duration, visible lift-offs from the pad's gap, re-impacts, activation
fallbacks, and the envelope flag."""

import dataclasses as dc

import numpy as np
import pytest

from hfic_drake.analysis.metrics import (COMPARISON_KEYS, ENVELOPE_MARK, LOSS_ENTER_N, LOSS_EXIT_N,
                                         comparison_metrics, contact_loss_phases, hysteresis_spans)
from hfic_drake.analysis.report import format_comparison
from hfic_drake.station.results import SimulationResult

DT = 1e-3  # the default log period [s]
F_DES = 10.0


def synthetic(force, gap=None, activation=None, v=None) -> SimulationResult:
    """A result whose whole log is the path phase, pressing with `force` [N] at rest."""
    n = len(force)
    t = DT * np.arange(n)
    zeros = np.zeros((n, 3))
    eye = np.repeat(np.eye(3)[None], n, axis=0)
    gap = np.where(np.asarray(force) > 0, -1e-3, 0.5e-3) if gap is None else gap
    return SimulationResult(
        scenario_yaml="", controller="synthetic", t=t, q=np.zeros((n, 7)),
        v=np.zeros((n, 7)) if v is None else v, tau_commanded=np.zeros((n, 7)),
        tau_applied=np.zeros((n, 7)), p_tcp=zeros, R_tcp=eye, V_tcp=np.zeros((n, 6)),
        contact_wrench=np.zeros((n, 6)), measured_wrench=np.zeros((n, 6)),
        normal_force=np.asarray(force, dtype=float), phi=np.asarray(gap, dtype=float),
        pad_gap=np.asarray(gap, dtype=float), surface_uv=np.zeros((n, 2)),
        p_desired=zeros, R_desired=eye, V_desired=np.zeros((n, 6)),
        surface_uv_desired=np.zeros((n, 2)), F_desired=np.full(n, F_DES),
        diagnostics=np.zeros((n, 4)),
        activation=np.ones(n) if activation is None else activation,
        torque_limits=np.full(7, 100.0), velocity_limits=np.full(7, 1.9),
        path_start_time=0.0, path_end_time=t[-1], duration=t[-1], wall_time_s=1.0,
        realtime_factor=t[-1])


def pressing_with(dips: dict[tuple[int, int], float], n=400) -> np.ndarray:
    """F_des everywhere but in the sample ranges [a, b) given, where the force is the value."""
    force = np.full(n, F_DES)
    for (a, b), value in dips.items():
        force[a:b] = value
    return force


def test_the_metrics_keys_are_the_documented_ones_in_order():
    assert tuple(comparison_metrics(synthetic(pressing_with({})))) == COMPARISON_KEYS


def test_a_one_millisecond_dip_is_no_loss_phase():
    result = synthetic(pressing_with({(100, 101): 0.0}))
    assert contact_loss_phases(result) == []
    assert comparison_metrics(result)["contact_loss_count"] == 0


def test_a_dip_that_stays_above_the_entry_threshold_is_no_loss():
    # 53 ms at 0.37 N, the pad still compressed: no loss at a 0.1 N entry threshold.
    result = synthetic(pressing_with({(100, 153): 0.37}), gap=np.full(400, -0.36e-3))
    m = comparison_metrics(result)
    assert (m["contact_loss_count"], m["lift_off_count"], m["reimpact_count"]) == (0, 0, 0)
    assert m["min_force_N"] == pytest.approx(0.37)


def test_a_15_ms_lift_off_is_one_phase_with_one_reimpact():
    force = pressing_with({(100, 115): 0.0, (115, 120): 35.0})
    gap = np.where(force > 0, -1e-3, 0.0)
    gap[100:115] = 1e-3 * np.sin(np.linspace(0.1, np.pi - 0.1, 15)) * 2.0  # up to 2 mm
    m = comparison_metrics(synthetic(force, gap))
    assert contact_loss_phases(synthetic(force, gap)) == [(pytest.approx(0.100),
                                                           pytest.approx(0.114))]
    assert m["contact_loss_count"] == 1
    assert m["contact_loss_time_s"] == pytest.approx(0.015)
    assert m["lift_off_count"] == 1
    assert m["max_lift_off_m"] == pytest.approx(2e-3, rel=1e-2)
    assert m["reimpact_count"] == 1
    assert m["max_reimpact_force_N"] == 35.0


def test_a_lift_off_below_one_millimetre_is_not_visible():
    force = pressing_with({(100, 130): 0.0})
    gap = np.where(force > 0, -1e-3, 0.4e-3)
    m = comparison_metrics(synthetic(force, gap))
    assert (m["contact_loss_count"], m["lift_off_count"]) == (1, 0)


def test_chatter_across_the_threshold_is_one_phase():
    # 60 ms alternating between 0.05 N and 0.3 N: crosses LOSS_ENTER_N 30 times, never
    # rises above LOSS_EXIT_N; then contact again.
    chatter = np.tile([0.05, 0.05, 0.3, 0.3], 15)
    assert chatter.min() < LOSS_ENTER_N < chatter.max() < LOSS_EXIT_N
    force = pressing_with({})
    force[100:160] = chatter
    assert len(contact_loss_phases(synthetic(force))) == 1
    # Without the hysteresis band (exit at the entry level) it would be many phases.
    t = DT * np.arange(len(force))
    assert len(hysteresis_spans(t, force < LOSS_ENTER_N, force >= LOSS_ENTER_N)) == 15


def test_two_separate_losses_are_two_phases_and_a_loss_at_the_end_is_no_reimpact():
    force = pressing_with({(50, 80): 0.0, (200, 230): 0.0, (380, 400): 0.0})
    m = comparison_metrics(synthetic(force))
    assert m["contact_loss_count"] == 3
    assert m["reimpact_count"] == 2


def test_activation_fallbacks_are_counted():
    alpha = np.ones(400)
    alpha[100:150] = np.linspace(1.0, 0.0, 50)  # a fallback to the approach controller
    alpha[150:250] = 0.0
    alpha[250:300] = np.linspace(0.0, 1.0, 50)  # handed over again
    assert comparison_metrics(synthetic(pressing_with({}), activation=alpha))[
        "activation_fallback_count"] == 1
    assert comparison_metrics(synthetic(pressing_with({})))["activation_fallback_count"] == 0


def test_a_run_over_the_velocity_limit_is_flagged_in_the_metrics_and_the_table():
    v = np.zeros((400, 7))
    v[200:210, 3] = 2.0  # joint 4 over its 1.9 rad/s limit for 10 ms
    bad = comparison_metrics(synthetic(pressing_with({}), v=v))
    good = comparison_metrics(synthetic(pressing_with({})))
    assert bad["velocity_saturation_time_s"] == pytest.approx(0.010)
    assert (bad["within_envelope"], bad["envelope_violation"]) == (False, "joint velocity")
    assert (good["within_envelope"], good["envelope_violation"]) == (True, "")
    table = format_comparison({"fast": bad, "slow": good})
    header = table.splitlines()[0]
    assert f"fast {ENVELOPE_MARK}" in header and f"slow {ENVELOPE_MARK}" not in header
    assert "fast: left the robot's envelope (joint velocity)" in table


def test_torque_saturation_is_flagged():
    result = synthetic(pressing_with({}))
    result = dc.replace(result, tau_commanded=np.where(
        np.arange(400)[:, None] == 100, result.torque_limits, 0.0))
    m = comparison_metrics(result)
    assert (m["within_envelope"], m["envelope_violation"]) == (False, "torque")
