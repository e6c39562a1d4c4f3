"""Metrics over a SimulationResult: pure functions of the logs.

Keys are in SI units and documented in docs/cli.md (section "Summary keys").
"""

import numpy as np

from ..station.results import SimulationResult, StopKind

CONTACT_THRESHOLD_N = 0.5  # [N] above this normal force the tool counts as in contact
# A contact-loss phase: the true normal force falls below LOSS_ENTER_N and stays below
# LOSS_EXIT_N (hysteresis) for at least LOSS_MIN_DURATION_S; a shorter dip is no loss.
LOSS_ENTER_N = 0.1  # [N]
LOSS_EXIT_N = 0.5  # [N]
LOSS_MIN_DURATION_S = 0.010  # [s]
VISIBLE_LIFT_OFF_M = 1e-3  # [m] a lift-off counts when the pad's gap exceeds this
REIMPACT_WINDOW_S = 0.05  # [s] after a loss phase, where the re-impact's peak force is sought
ENVELOPE_MARK = "(!)"  # marks, in tables and figures, a run that left the robot's envelope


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
    desired = result.F_desired[mask]
    return {"force_rms_error_N": float(np.sqrt(np.mean(error ** 2))),
            "force_max_error_N": float(np.abs(error).max()),
            "force_mean_error_N": float(error.mean()),
            "desired_force_min_N": float(desired.min()),
            "desired_force_max_N": float(desired.max()),
            "desired_force_mean_N": float(desired.mean())}


def hysteresis_spans(t: np.ndarray, low: np.ndarray, high: np.ndarray,
                     min_duration: float = 0.0) -> list[tuple[int, int]]:
    """Index spans [i0, i1] that start at a sample where `low` holds and last until the
    sample before `high` holds again (a Schmitt trigger: a signal chattering between the two
    levels stays in one span); spans shorter than `min_duration` (counted as t[i1] - t[i0]
    plus one sample period) are dropped."""
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    spans, start = [], None
    for i in range(len(t)):
        if start is None and low[i]:
            start = i
        elif start is not None and high[i]:
            spans.append((start, i - 1))
            start = None
    if start is not None:
        spans.append((start, len(t) - 1))
    return [(a, b) for a, b in spans if t[b] - t[a] + period >= min_duration - 1e-12]


def contact_loss_spans(result: SimulationResult, mask: np.ndarray | None = None
                       ) -> list[tuple[int, int]]:
    """Index spans of the contact-loss phases within `mask` (default: the path phase): the
    true normal force from the plant's contact results falls below LOSS_ENTER_N and stays
    below LOSS_EXIT_N for at least LOSS_MIN_DURATION_S. (The TCP's distance phi is not used:
    with the ball pad tilted, its tip lifts while the ball still touches.)"""
    mask = phase_mask(result) if mask is None else mask
    index = np.flatnonzero(mask)
    if len(index) == 0:
        return []
    force = result.normal_force[index]
    spans = hysteresis_spans(result.t[index], force < LOSS_ENTER_N, force > LOSS_EXIT_N,
                             LOSS_MIN_DURATION_S)
    return [(int(index[a]), int(index[b])) for a, b in spans]


def contact_loss_phases(result: SimulationResult, mask: np.ndarray | None = None
                        ) -> list[tuple[float, float]]:
    """The contact-loss phases of `contact_loss_spans` as time intervals [t0, t1] [s]."""
    return [(float(result.t[a]), float(result.t[b]))
            for a, b in contact_loss_spans(result, mask)]


def lift_off_spans(result: SimulationResult, mask: np.ndarray | None = None
                   ) -> list[tuple[int, int]]:
    """Index spans within `mask` where the pad is off the surface (pad_gap > 0) and its gap
    exceeds VISIBLE_LIFT_OFF_M at some sample: a lift-off one could see."""
    mask = phase_mask(result) if mask is None else mask
    off = mask & (result.pad_gap > 0.0)
    edges = np.diff(np.concatenate([[0], off.astype(int), [0]]))
    spans = zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1)
    return [(int(a), int(b)) for a, b in spans
            if result.pad_gap[a:b + 1].max() > VISIBLE_LIFT_OFF_M]


def reimpact_forces(result: SimulationResult, mask: np.ndarray | None = None) -> list[float]:
    """The peak normal force within REIMPACT_WINDOW_S after each contact-loss phase that ends
    inside `mask` (contact regained) [N]."""
    mask = phase_mask(result) if mask is None else mask
    end = result.t[mask][-1] if mask.any() else -np.inf
    peaks = []
    for _, b in contact_loss_spans(result, mask):
        if result.t[b] >= end - 1e-9:
            continue  # still lost at the end of the phase: no re-impact
        window = (result.t > result.t[b]) & (result.t <= result.t[b] + REIMPACT_WINDOW_S)
        peaks.append(float(result.normal_force[window].max()))
    return peaks


def activation_fallbacks(result: SimulationResult, mask: np.ndarray | None = None) -> int:
    """How often the activation blending handed back to the approach's impedance controller
    within `mask`: the starts of the spans where alpha decreases."""
    mask = phase_mask(result) if mask is None else mask
    falling = mask[1:] & (np.diff(result.activation) < -1e-12)
    return int(np.sum(np.diff(np.concatenate([[0], falling.astype(int)])) == 1))


def envelope_violation(torque_saturation_time: float, velocity_saturation_time: float) -> str:
    """Which limits of the robot's envelope a run left ("" if none): such a run is flagged and
    not compared as valid."""
    return " + ".join(name for name, time in (("joint velocity", velocity_saturation_time),
                                               ("torque", torque_saturation_time)) if time > 0.0)


# The keys of comparison_metrics, in its order (the columns of a sweep's table).
COMPARISON_KEYS = (
    "force_rms_error_N", "force_max_error_N", "force_mean_error_N", "desired_force_min_N",
    "desired_force_max_N", "desired_force_mean_N", "min_force_N", "contact_loss_count",
    "contact_loss_time_s", "lift_off_count", "reimpact_count", "max_reimpact_force_N",
    "activation_fallback_count", "max_penetration_m", "max_lift_off_m", "tracking_rms_error_m",
    "tracking_max_error_m", "peak_tcp_speed_m_s", "peak_tcp_angular_speed_rad_s",
    "peak_joint_speed_norm_rad_s", "torque_saturation_time_s", "velocity_saturation_time_s",
    "within_envelope", "envelope_violation")


def comparison_metrics(result: SimulationResult, mask: np.ndarray | None = None) -> dict:
    """The metrics of `hfic compare` over `mask` (default: the path phase, after blending);
    keys documented in the README. A run that the safety reflex stopped left the robot's
    envelope, whatever its log shows."""
    mask = phase_mask(result) if mask is None else mask
    period = float(np.median(np.diff(result.t)))
    phases = contact_loss_phases(result, mask)
    reimpacts = reimpact_forces(result, mask)
    # Position error in the desired tool frame, whose x and y axes are the surface tangents.
    tangential = np.einsum("nji,nj->ni", result.R_desired, result.p_tcp - result.p_desired)
    torque_saturated = np.any(np.abs(result.tau_commanded) >= result.torque_limits - 1e-9,
                              axis=1)
    velocity_saturated = np.any(np.abs(result.v) >= result.velocity_limits, axis=1)
    torque_time = float(torque_saturated[mask].sum() * period)
    velocity_time = float(velocity_saturated[mask].sum() * period)
    violation = envelope_violation(torque_time, velocity_time)
    if result.stop_kind == StopKind.SAFETY:
        violation = " + ".join(filter(None, [violation, result.stop_reason]))
    return {
        **force_errors(result, mask),
        "min_force_N": float(result.normal_force[mask].min()),
        "contact_loss_count": len(phases),
        "contact_loss_time_s": float(sum(t1 - t0 + period for t0, t1 in phases)),
        "lift_off_count": len(lift_off_spans(result, mask)),
        "reimpact_count": len(reimpacts),
        "max_reimpact_force_N": max(reimpacts, default=0.0),
        "activation_fallback_count": activation_fallbacks(result, mask),
        "max_penetration_m": float(max(0.0, -result.pad_gap[mask].min())),
        "max_lift_off_m": float(max(0.0, result.pad_gap[mask].max())),
        "tracking_rms_error_m": float(np.sqrt(np.mean(
            np.sum(tangential[mask, :2] ** 2, axis=1)))),
        "tracking_max_error_m": float(np.linalg.norm(tangential[mask, :2], axis=1).max()),
        "peak_tcp_speed_m_s": float(np.linalg.norm(result.V_tcp[mask, 3:], axis=1).max()),
        "peak_tcp_angular_speed_rad_s": float(
            np.linalg.norm(result.V_tcp[mask, :3], axis=1).max()),
        "peak_joint_speed_norm_rad_s": float(np.linalg.norm(result.v[mask], axis=1).max()),
        "torque_saturation_time_s": torque_time,
        "velocity_saturation_time_s": velocity_time,
        "within_envelope": not violation,
        "envelope_violation": violation,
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
