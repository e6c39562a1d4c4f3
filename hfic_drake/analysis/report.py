"""What the commands report: the summary of one run and the comparison of several (text
tables, as `hfic run`, `hfic compare` and REPRODUCTION.md print them), and the files of a
speed study (`hfic speed-limit`, `hfic reproduce`)."""

import json
from pathlib import Path

from .metrics import ENVELOPE_MARK

SUMMARY_ROWS = [
    ("controller", "controller", "{}"),
    ("duration_s", "simulated time [s]", "{:.3f}"),
    ("wall_time_s", "wall time [s]", "{:.2f}"),
    ("realtime_factor", "real-time factor", "{:.3f}"),
    ("mean_contact_force_N", "mean contact force [N]", "{:.3f}"),
    ("max_contact_force_N", "max contact force [N]", "{:.3f}"),
    ("final_contact_force_N", "final contact force [N]", "{:.3f}"),
    ("max_joint_speed_rad_s", "max joint speed [rad/s]", "{:.3f}"),
    ("max_tcp_speed_m_s", "max TCP speed [m/s]", "{:.3f}"),
    ("max_jbar_condition", "max cond(J_bar)", "{:.1f}"),
]


def format_summary(values: dict) -> str:
    """One row per entry of SUMMARY_ROWS, from `metrics.summary` of a run."""
    width = max(len(label) for _, label, _ in SUMMARY_ROWS)
    return "\n".join(f"  {label:<{width}}  {fmt.format(values[key])}"
                     for key, label, fmt in SUMMARY_ROWS)


COMPARISON_ROWS = [
    ("force_rms_error_N", "force RMS error [N]", "{:.4f}", 1.0),
    ("force_max_error_N", "force max error [N]", "{:.4f}", 1.0),
    ("force_mean_error_N", "force mean error [N]", "{:+.4f}", 1.0),
    ("min_force_N", "min force [N]", "{:.3f}", 1.0),
    ("contact_loss_count", "contact-loss phases", "{:d}", 1.0),
    ("contact_loss_time_s", "contact-loss time [s]", "{:.3f}", 1.0),
    ("lift_off_count", "lift-offs (gap > 1 mm)", "{:d}", 1.0),
    ("max_lift_off_m", "max pad gap [mm]", "{:.2f}", 1e3),
    ("reimpact_count", "re-impacts", "{:d}", 1.0),
    ("max_reimpact_force_N", "max re-impact force [N]", "{:.3f}", 1.0),
    ("activation_fallback_count", "activation fallbacks", "{:d}", 1.0),
    ("max_penetration_m", "max pad compression [mm]", "{:.2f}", 1e3),
    ("tracking_rms_error_m", "tracking RMS error [m]", "{:.4f}", 1.0),
    ("tracking_max_error_m", "tracking max error [m]", "{:.4f}", 1.0),
    ("peak_tcp_speed_m_s", "peak TCP speed [m/s]", "{:.3f}", 1.0),
    ("peak_tcp_angular_speed_rad_s", "peak TCP angular speed [rad/s]", "{:.3f}", 1.0),
    ("peak_joint_speed_norm_rad_s", "peak ||qdot|| [rad/s]", "{:.3f}", 1.0),
    ("torque_saturation_time_s", "torque saturation [s]", "{:.3f}", 1.0),
    ("velocity_saturation_time_s", "velocity saturation [s]", "{:.3f}", 1.0),
]
# REPRODUCTION.md's stored tables print the pad's gap and compression in metres, as they were
# written (`reproduction --check` compares the text).
_PAD_IN_METRES = {"max_lift_off_m": ("max pad gap [m]", "{:.4f}", 1.0),
                  "max_penetration_m": ("max pad compression [m]", "{:.4f}", 1.0)}


def format_comparison(table: dict[str, dict], pad_in_metres: bool = False) -> str:
    """Rows: metrics (`pad_in_metres`: the pad's rows as the stored tables have them);
    columns: variants. A run that left the robot's envelope (joint speed or torque at its
    limit) is marked in its column header and named below the table."""
    flagged = {n: m["envelope_violation"] for n, m in table.items() if m["envelope_violation"]}
    names = [f"{n} {ENVELOPE_MARK}" if n in flagged else n for n in table]
    rows = [(key, *_PAD_IN_METRES[key]) if pad_in_metres and key in _PAD_IN_METRES else
            (key, label, fmt, scale) for key, label, fmt, scale in COMPARISON_ROWS]
    width = max(len(label) for _, label, _, _ in rows)
    col = max(12, *(len(n) for n in names))
    lines = [f"  {'':<{width}}  " + "  ".join(f"{n:>{col}}" for n in names)]
    for key, label, fmt, scale in rows:  # (a count is not scaled: it stays an int)
        lines.append(f"  {label:<{width}}  " + "  ".join(
            f"{fmt.format(m[key] if scale == 1.0 else scale * m[key]):>{col}}"
            for m in table.values()))
    lines += [f"  {ENVELOPE_MARK} {n}: left the robot's envelope ({why}); not a valid run"
              for n, why in flagged.items()]
    return "\n".join(lines)


def save_speed_curves(curves: dict, title: str, figure: Path, json_path: Path | None,
                      faster: str = "hybrid", slower: str = "conventional") -> dict:
    """Writes the figure of speed curves (variant -> speed_study.SpeedCurve) and, if
    `json_path` is given, their JSON (`curves_as_dict`, with the joint-speed ratio of
    `faster` over `slower`); returns that dict."""
    from .figures import speed_curves_figure  # (matplotlib only when a study is written)
    from .speed_study import curves_as_dict

    out = curves_as_dict(curves, faster, slower)
    speed_curves_figure(curves, title, figure)
    if json_path is not None:
        json_path = Path(json_path)
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(out, indent=2) + "\n")
    return out
