"""Closed loops of the hybrid controller through the flexible-joint torque loop."""

import numpy as np

from hfic_drake.analysis.metrics import force_errors, phase_mask
from hfic_drake.scenario.resources import diagrams_dir
from hfic_drake.station.preflight import load_scenario
from hfic_drake.station.simulation import simulate

CIRCLE = diagrams_dir() / "circle_flat.yaml"


def test_flexible_joint_loop_keeps_the_fast_circle_in_contact():
    """5 s on the table (circle at 0.55 m/s for most of it) through the 3 kHz loop."""
    scenario = load_scenario(CIRCLE, "torque_loop: !FlexibleJoint {}\n"
                                     "path: !Circle {radius: 0.08, peak_speed: 0.55, "
                                     "revolutions: 4.5, ramp_time: 0.4}\nduration: 5.0")
    r = simulate(scenario, progress=False)
    moving = phase_mask(r)
    e = force_errors(r)
    speed = np.linalg.norm(r.V_tcp[moving, 3:], axis=1).max()
    print(f"flexible joints, 5 s: force RMS error {e['force_rms_error_N']:.4f} N, "
          f"min force {r.normal_force[r.t > 0.3].min():.3f} N, peak TCP speed {speed:.3f} m/s")
    assert r.path_end_time > 4.5 and speed > 0.5
    assert r.normal_force[r.t > 0.3].min() > 5.0  # in contact throughout
    assert e["force_rms_error_N"] < 0.1 * 10.0
    assert np.abs(r.v).max() < 3.0 and np.all(np.isfinite(r.tau_applied))


REALISTIC = ("torque_loop: !FlexibleJoint {}\n"
             "sensing: {force_source: !MomentumObserver {gain: 100.0}, measurement_delay: true}\n")


def test_observer_matches_the_contact_while_pressing():
    """Steady pressing (impedance approach, then hold): the observer's normal force against
    the plant's contact results."""
    r = simulate(load_scenario(diagrams_dir() / "approach_flat.yaml", REALISTIC),
                 progress=False)
    rest = r.t > 2.0
    true_force = r.contact_wrench[rest, 5]
    error = r.measured_wrench[rest, 5] - true_force
    rms = np.sqrt(np.mean(error ** 2)) / np.mean(true_force)
    print(f"observer while pressing: normal force {np.mean(true_force):.3f} N, "
          f"RMS error {100 * rms:.3f} %")
    assert np.mean(true_force) > 5.0
    assert rms < 0.05


def test_end_to_end_with_the_observer_and_flexible_joints():
    """Approach under impedance, contact, blend, then the fast circle, with the observer as
    the only force source and the flexible-joint torque loop."""
    text = REALISTIC + ("controller: !HybridForceImpedance {}\n"
                        "approach: {duration: 1.5, depth: 0.005, hold: 0.6}\nduration: 4.3\n")
    r = simulate(load_scenario(CIRCLE, text), progress=False)
    e = force_errors(r)
    true_force = r.contact_wrench[phase_mask(r), 5]
    observer_error = np.sqrt(np.mean((r.measured_wrench[phase_mask(r), 5] - true_force) ** 2))
    print(f"end to end (observer, flexible joints, delay): force RMS error "
          f"{e['force_rms_error_N']:.4f} N ({10 * e['force_rms_error_N']:.2f} % of F_des), "
          f"max {e['force_max_error_N']:.4f} N; observer RMS error {observer_error:.4f} N")
    assert np.all(r.activation[phase_mask(r)] == 1.0)
    assert e["force_rms_error_N"] < 0.1 * 10.0


def test_the_dome_keeps_contact_at_the_desired_force():
    """diagrams/sphere_dome.yaml from the surface (no approach): the circle on the sphere
    (45 to 73 deg up its side, 0.2 m/s) under the hybrid controller at 10 N."""
    scenario = load_scenario(diagrams_dir() / "sphere_dome.yaml",
                             "approach: null\nduration: 1.9")
    r = simulate(scenario, progress=False)
    moving = phase_mask(r)
    e = force_errors(r)
    elevation = r.surface_uv[moving, 1]  # of the TCP, on the sphere
    speed = np.linalg.norm(r.V_tcp[moving, 3:], axis=1).max()
    print(f"dome: force RMS error {e['force_rms_error_N']:.4f} N, force in "
          f"[{r.normal_force[moving].min():.3f}, {r.normal_force[moving].max():.3f}] N, "
          f"peak TCP speed {speed:.3f} m/s, elevation [{elevation.min():.3f}, "
          f"{elevation.max():.3f}] rad, path end {r.path_end_time:.2f} s")
    assert r.t[-1] > r.path_end_time and speed > 0.15  # the whole circle, at speed
    assert 0.75 < elevation.min() and elevation.max() < 1.31  # up the dome's side
    assert r.normal_force[moving].min() > 8.0 and r.normal_force[moving].max() < 12.0
    assert e["force_rms_error_N"] < 0.05 * 10.0
