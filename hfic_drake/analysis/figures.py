"""Paper-style comparison figures (in the spirit of the seed's Fig. 3-10), with matplotlib.

One figure per scenario, every variant overlaid:
(a) normal force and F_des, contact-loss phases shaded; (b) the pad-to-surface gap (< 0: the
pad is compressed); (c), (d) the TCP's two surface coordinates, desired dashed; (e), (f) TCP
translational and rotational speed norms; (g) joint-velocity norm; (h) the path in surface
coordinates (top view on the table, (x, beta) on the cylinder).
Only the path phase and one second before it are drawn (the approach is left out).
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..model.surfaces import geometry_of  # noqa: E402
from ..station.results import SimulationResult  # noqa: E402
from .metrics import (ENVELOPE_MARK, VISIBLE_LIFT_OFF_M, comparison_metrics, contact_loss_phases,
                      phase_mask)

_LINE_STYLES = ["-", "--", "-.", ":"]


def _save(fig, title: str, path) -> Path:
    fig.suptitle(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def scenario_figure(runs: dict[str, SimulationResult], scenario, title: str, path) -> Path:
    """`comparison_figure` with the surface coordinates of `scenario`'s surface, as its
    geometry names them (`SurfaceGeometry.axis_labels`): (x, y) in metres on the table,
    (x [m], beta [rad]) on the cylinder, (azimuth, elevation) [rad] on the sphere."""
    geometry = geometry_of(type(scenario.surface))
    return comparison_figure(runs, title, path, geometry.axis_labels,
                             metric_coordinates=geometry.metric_coordinates)


def comparison_figure(runs: dict[str, SimulationResult], title: str, path,
                      surface_labels=("u [m]", "v [m]"), metric_coordinates: bool = True) -> Path:
    """Writes the figure of `runs` (variant name -> result) to `path` (PNG);
    `metric_coordinates`: both surface coordinates in metres (equal axes in the path view).
    Each variant has its own colour, line style and width, so overlapping curves stay
    visible; a variant whose run left the robot's envelope is marked in the legend."""
    fig, axes = plt.subplots(4, 2, figsize=(13, 14), constrained_layout=True)
    (a_force, a_gap), (a_u, a_v), (a_speed, a_omega), (a_joint, a_path) = axes
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    first = next(iter(runs.values()))
    start = max(0.0, first.path_start_time - 1.0)
    for i, (name, r) in enumerate(runs.items()):
        violation = comparison_metrics(r)["envelope_violation"]
        label = f"{name} {ENVELOPE_MARK} {violation}" if violation else name
        style = dict(color=colors[i % len(colors)], ls=_LINE_STYLES[i % len(_LINE_STYLES)],
                     lw=max(0.8, 2.2 - 0.45 * i))
        m = r.t >= start
        t = r.t[m]
        a_force.plot(t, r.normal_force[m], label=label, **style)
        for k, (t0, t1) in enumerate(contact_loss_phases(r)):
            a_force.axvspan(t0, t1, color=style["color"], alpha=0.15, lw=0,
                            label=f"contact lost: {name}" if k == 0 else None)
        a_gap.plot(t, 1e3 * r.pad_gap[m], label=label, **style)
        a_u.plot(t, r.surface_uv[m, 0], label=label, **style)
        a_v.plot(t, r.surface_uv[m, 1], label=label, **style)
        a_speed.plot(t, np.linalg.norm(r.V_tcp[m, 3:], axis=1), label=label, **style)
        a_omega.plot(t, np.linalg.norm(r.V_tcp[m, :3], axis=1), label=label, **style)
        a_joint.plot(t, np.linalg.norm(r.v[m], axis=1), label=label, **style)
        p = phase_mask(r)
        a_path.plot(r.surface_uv[p, 0], r.surface_uv[p, 1], label=label, **style)
    m = first.t >= start
    desired = dict(color="k", ls=(0, (2, 2)), lw=1.0, label="desired")
    a_force.plot(first.t[m], first.F_desired[m], **{**desired, "label": "F_des"})
    a_u.plot(first.t[m], first.surface_uv_desired[m, 0], **desired)
    a_v.plot(first.t[m], first.surface_uv_desired[m, 1], **desired)
    p = phase_mask(first)
    a_path.plot(first.surface_uv_desired[p, 0], first.surface_uv_desired[p, 1], **desired)
    a_gap.axhline(1e3 * VISIBLE_LIFT_OFF_M, color="0.4", lw=0.8, ls=":",
                  label="visible lift-off")
    for ax in (a_force, a_gap, a_u, a_v, a_speed, a_omega, a_joint):
        ax.axvline(first.path_start_time, color="0.6", lw=0.8, label="path start")
        ax.set_xlabel("t [s]")
    for ax, ylabel, heading in [
            (a_force, "normal force [N]", "(a) contact force"),
            (a_gap, "pad gap [mm]", "(b) pad-to-surface gap (< 0: pad compressed)"),
            (a_u, surface_labels[0], "(c) TCP surface coordinate 1"),
            (a_v, surface_labels[1], "(d) TCP surface coordinate 2"),
            (a_speed, "|v| [m/s]", "(e) TCP translational speed"),
            (a_omega, "|omega| [rad/s]", "(f) TCP rotational speed"),
            (a_joint, "||qdot|| [rad/s]", "(g) joint-velocity norm")]:
        ax.set_ylabel(ylabel)
        ax.set_title(heading)
    a_path.set_xlabel(surface_labels[0])
    a_path.set_ylabel(surface_labels[1])
    a_path.set_title("(h) path on the surface")
    if metric_coordinates:
        a_path.set_aspect("equal", adjustable="datalim")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    return _save(fig, title, path)


def speed_curves_figure(curves: dict, title: str, path) -> Path:
    """Writes the speed curves (variant -> speed_study.SpeedCurve) to `path` (PNG): against
    the speed scale, the force errors, the smallest force, the contact losses and lift-offs,
    and the peak speeds. A run outside the robot's envelope is drawn hollow; each variant's
    contact-loss onset is a dashed vertical line, its actuator-limit onset a dotted one."""
    fig, axes = plt.subplots(3, 2, figsize=(13, 10), constrained_layout=True)
    panels = [("force_rms_error_N", "force RMS error [N]", 1.0),
              ("min_force_N", "min normal force [N]", 1.0),
              ("contact_loss_count", "contact-loss phases", 1.0),
              ("max_lift_off_m", "max pad gap [mm]", 1e3),
              ("peak_joint_speed_norm_rad_s", "peak ||qdot|| [rad/s]", 1.0),
              ("peak_tcp_angular_speed_rad_s", "peak |omega| [rad/s]", 1.0)]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, curve) in enumerate(curves.items()):
        color = colors[i % len(colors)]
        ls = _LINE_STYLES[i % len(_LINE_STYLES)]
        inside = np.array([m["within_envelope"] for m in curve.metrics])
        scales = np.array(curve.scales)
        loss, limit = curve.loss_onset(), curve.actuator_onset()
        for ax, (key, label, unit) in zip(axes.flat, panels):
            values = unit * np.array([m[key] for m in curve.metrics], dtype=float)
            ax.plot(scales, values, color=color, ls=ls, lw=1.5, label=name)
            ax.plot(scales[inside], values[inside], "o", color=color)
            ax.plot(scales[~inside], values[~inside], "o", mfc="none", color=color,
                    label=f"{name} {ENVELOPE_MARK} outside the envelope"
                    if (~inside).any() else None)
            if loss is not None:
                ax.axvline(loss.speed_scale, color=color, ls="--", lw=1,
                           label=f"{name}: contact-loss onset")
            if limit is not None:
                ax.axvline(limit.speed_scale, color=color, ls=":", lw=1,
                           label=f"{name}: actuator-limit onset")
            ax.set_ylabel(label)
    for ax in axes.flat:
        ax.set_xlabel("speed scale")
        ax.grid(alpha=0.3)
    # One legend for all panels, below them: with many variants it would cover a panel.
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", fontsize=7,
               ncol=min(4, max(1, len(curves))))
    return _save(fig, title, path)
