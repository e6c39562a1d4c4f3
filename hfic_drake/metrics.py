"""Metrics over a SimulationResult: pure functions of the logs.

Keys are in SI units and documented in the README (section "Summary keys").
"""

import numpy as np

from .simulation import SimulationResult

CONTACT_THRESHOLD_N = 0.5  # [N] below this normal force the tool counts as out of contact


def phase_mask(result: SimulationResult, start: float | None = None,
               end: float | None = None) -> np.ndarray:
    """Samples with start <= t <= end. By default the path phase (the fast phase, after the
    approach and the blending), or the whole run if it ended before the path began (short
    smoke runs)."""
    if start is None and end is None and result.t[-1] < result.path_start_time:
        return np.ones(len(result.t), dtype=bool)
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


def contact_loss_phases(result: SimulationResult, mask: np.ndarray | None = None,
                        threshold: float = CONTACT_THRESHOLD_N) -> list[tuple[float, float]]:
    """Intervals [t0, t1] within `mask` (default: the path phase) where the true normal
    force from the plant's contact results is below `threshold`. (The TCP's distance phi is
    not used: with the ball pad tilted, its tip lifts while the ball still touches.)"""
    mask = phase_mask(result) if mask is None else mask
    lost = mask & (result.normal_force < threshold)
    edges = np.diff(np.concatenate([[0], lost.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(result.t[a]), float(result.t[b])) for a, b in zip(starts, ends)]


def comparison_metrics(result: SimulationResult, mask: np.ndarray | None = None) -> dict:
    """The metrics of `hfic compare` over `mask` (default: the path phase, after blending);
    keys documented in the README."""
    mask = phase_mask(result) if mask is None else mask
    period = float(np.median(np.diff(result.t)))
    phases = contact_loss_phases(result, mask)
    # Position error in the desired tool frame, whose x and y axes are the surface tangents.
    tangential = np.einsum("nji,nj->ni", result.R_desired, result.p_tcp - result.p_desired)
    torque_saturated = np.any(np.abs(result.tau_commanded) >= result.torque_limits - 1e-9,
                              axis=1)
    velocity_saturated = np.any(np.abs(result.v) >= result.velocity_limits, axis=1)
    return {
        **force_errors(result, mask),
        "contact_loss_count": len(phases),
        "contact_loss_time_s": float(sum(t1 - t0 + period for t0, t1 in phases)),
        "max_penetration_m": float(max(0.0, -result.phi[mask].min())),
        "max_lift_off_m": float(max(0.0, result.phi[mask].max())),
        "tracking_rms_error_m": float(np.sqrt(np.mean(
            np.sum(tangential[mask, :2] ** 2, axis=1)))),
        "tracking_max_error_m": float(np.linalg.norm(tangential[mask, :2], axis=1).max()),
        "peak_tcp_speed_m_s": float(np.linalg.norm(result.V_tcp[mask, 3:], axis=1).max()),
        "peak_tcp_angular_speed_rad_s": float(
            np.linalg.norm(result.V_tcp[mask, :3], axis=1).max()),
        "peak_joint_speed_norm_rad_s": float(np.linalg.norm(result.v[mask], axis=1).max()),
        "torque_saturation_time_s": float(torque_saturated[mask].sum() * period),
        "velocity_saturation_time_s": float(velocity_saturated[mask].sum() * period),
    }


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
        "safety_violations": result.violations,
        "partial": result.partial,
        "stop_reason": result.stop_reason,
    }
