"""Issue-4 closed loops: the hybrid controller through the flexible-joint torque loop."""

import numpy as np
import pytest

from hfic_drake.metrics import force_errors, phase_mask
from hfic_drake.resources import diagrams_dir
from hfic_drake.scenario import load_scenario
from hfic_drake.simulation import simulate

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
