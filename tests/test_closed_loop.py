"""Closed loop on the table, ideal torques, ground-truth wrench: the seed's claim that the
hybrid law keeps the contact force where the conventional controller cannot."""

import numpy as np
import pytest

from hfic_drake.analysis.metrics import force_errors, phase_mask
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.simulation import simulate

CIRCLE = diagrams_dir() / "circle_flat.yaml"
VARIANTS = {
    "hybrid": "",
    "conventional": "controller: !Conventional {}",
    "hybrid_no_velocity_term": "controller: !HybridForceImpedance {velocity_coupling: false}",
}


@pytest.fixture(scope="module")
def runs():
    return {name: simulate(load_scenario(CIRCLE, text), progress=False)
            for name, text in VARIANTS.items()}


def test_the_circle_is_fast(runs):
    r = runs["hybrid"]
    speed = np.linalg.norm(r.V_tcp[phase_mask(r), 3:], axis=1).max()
    print(f"peak TCP speed {speed:.3f} m/s")
    assert speed >= 0.5
    assert r.F_desired[phase_mask(r)].min() == pytest.approx(10.0)


def test_hybrid_beats_conventional(runs):
    errors = {name: force_errors(r) for name, r in runs.items()}
    for name, e in errors.items():
        print(f"{name:>24}: force RMS error {e['force_rms_error_N']:.4f} N, "
              f"max {e['force_max_error_N']:.4f} N")
    hybrid = errors["hybrid"]["force_rms_error_N"]
    assert hybrid < 0.02 * 10.0
    assert errors["conventional"]["force_rms_error_N"] > 5 * hybrid


def test_velocity_term_matters(runs):
    full = force_errors(runs["hybrid"])["force_rms_error_N"]
    ablated = force_errors(runs["hybrid_no_velocity_term"])["force_rms_error_N"]
    assert ablated > 3 * full


def test_hybrid_tracks_the_circle(runs):
    r = runs["hybrid"]
    mask = phase_mask(r)
    error = np.linalg.norm((r.p_tcp - r.p_desired)[mask, :2], axis=1)
    print(f"hybrid in-plane tracking error: max {error.max() * 1e3:.2f} mm")
    assert error.max() < 5e-3
