"""Metrics over a SimulationResult: pure functions of the logs.

Keys are in SI units and documented in the README (section "Summary keys").
"""

import numpy as np

from .simulation import SimulationResult

CONTACT_THRESHOLD_N = 0.5  # [N] below this normal force the tool counts as out of contact


def phase_mask(result: SimulationResult, start: float | None = None,
               end: float | None = None) -> np.ndarray:
    """Samples with start <= t <= end (default: the path phase)."""
    start = result.path_start_time if start is None else start
    end = result.path_end_time if end is None else end
    return (result.t >= start - 1e-9) & (result.t <= end + 1e-9)


def force_errors(result: SimulationResult, mask: np.ndarray | None = None) -> dict:
    """Normal-force tracking error F - F_des over `mask` (default: the path phase) [N]."""
    mask = phase_mask(result) if mask is None else mask
    error = result.normal_force[mask] - result.F_desired[mask]
    return {"force_rms_error_N": float(np.sqrt(np.mean(error ** 2))),
            "force_max_error_N": float(np.abs(error).max()),
            "force_mean_error_N": float(error.mean())}


def summary(result: SimulationResult) -> dict:
    """The run summary printed by `hfic run` and written by `--json`."""
    in_contact = result.normal_force > CONTACT_THRESHOLD_N
    return {
        "controller": result.controller,
        "duration_s": result.duration,
        "wall_time_s": result.wall_time_s,
        "realtime_factor": result.realtime_factor,
        "mean_contact_force_N": float(result.normal_force[in_contact].mean())
        if in_contact.any() else 0.0,
        "max_contact_force_N": float(result.normal_force.max()),
        "final_contact_force_N": float(result.normal_force[-1]),
        "final_desired_force_N": float(result.F_desired[-1]),
        "max_joint_speed_rad_s": float(np.abs(result.v).max()),
        "max_tcp_speed_m_s": float(np.linalg.norm(result.V_tcp[:, 3:], axis=1).max()),
        "max_jbar_condition": float(result.diagnostics[:, 0].max()),
    }
