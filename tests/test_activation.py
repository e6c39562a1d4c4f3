"""Smooth activation blending from impedance control to force control (seed Sec. III end)."""

import numpy as np
import pytest

from hfic_drake.activation import ActivationSettings, activation_step, activation_value
from hfic_drake.metrics import force_errors
from hfic_drake.resources import diagrams_dir
from hfic_drake.scenario import load_scenario
from hfic_drake.simulation import simulate

SETTINGS = ActivationSettings(threshold=2.0, dwell=0.05, blend_time=0.2, loss_threshold=0.5,
                              loss_timeout=0.1)
PERIOD = 1e-3


def run_logic(forces):
    state = np.array([0.0, 0.0, 0.0, -1.0, 0.0])
    alphas = []
    for k, force in enumerate(forces):
        t = k * PERIOD
        state = activation_step(state, force, t, PERIOD, SETTINGS)
        assert state[4] == activation_value(*state[:3], t, SETTINGS.blend_time)
        alphas.append(state[4])
    return np.array(alphas)


def test_switch_waits_for_the_dwell_and_is_smooth():
    forces = np.r_[np.zeros(100), np.full(600, 5.0)]
    alpha = run_logic(forces)
    start = 100 + int(round(SETTINGS.dwell / PERIOD))
    assert np.all(alpha[:start] == 0.0)
    assert alpha[start + 200] == pytest.approx(1.0)
    rate = np.diff(alpha) / PERIOD
    acceleration = np.diff(rate) / PERIOD
    # Continuous first derivative: no jump in the rate between ticks (a jump would be a
    # finite step while the rate itself is O(1/blend_time)); bounded second derivative.
    assert np.abs(np.diff(rate)).max() < 0.05 * np.abs(rate).max()
    assert np.abs(acceleration).max() < 6.0 / SETTINGS.blend_time ** 2 * 1.01
    assert rate[start - 2] == 0.0 and rate[-1] == 0.0


def test_short_spikes_do_not_switch_and_loss_falls_back():
    spike = np.r_[np.zeros(10), np.full(20, 5.0), np.zeros(100)]  # 20 ms < dwell
    assert np.all(run_logic(spike) == 0.0)
    forces = np.r_[np.full(400, 5.0), np.zeros(500)]
    alpha = run_logic(forces)
    assert alpha[399] == pytest.approx(1.0)
    lost = 400 + int(round(SETTINGS.loss_timeout / PERIOD))
    assert alpha[lost - 1] == pytest.approx(1.0)
    assert alpha[-1] == pytest.approx(0.0)


@pytest.fixture(scope="module")
def approach_and_circle():
    text = ("controller: !HybridForceImpedance {}\n"
            "approach: {duration: 1.5, depth: 0.005, hold: 0.6}\n"
            "duration: 3.2\n")
    return simulate(load_scenario(diagrams_dir() / "circle_flat.yaml", text), progress=False)


def test_blending_has_no_torque_jumps(approach_and_circle):
    r = approach_and_circle
    blending = (r.activation > 0.0) & (r.activation < 1.0)
    assert blending.sum() >= 150  # the whole 0.2 s transition is logged
    assert r.t[blending][0] < r.path_start_time
    jumps = np.abs(np.diff(r.tau_commanded, axis=0))[blending[1:]]
    print(f"largest torque change per 1 ms tick while blending: {jumps.max():.4f} Nm")
    assert jumps.max() < 0.5


def test_force_control_after_the_blend(approach_and_circle):
    r = approach_and_circle
    e = force_errors(r)
    print(f"after approach and blend, circle: force RMS error {e['force_rms_error_N']:.4f} N")
    assert np.all(r.activation[r.t >= r.path_start_time] == 1.0)
    assert e["force_rms_error_N"] < 0.02 * 10.0
