"""Paper-style comparison figures (in the spirit of the seed's Fig. 3-10), with matplotlib.

One figure per scenario, every variant overlaid:
(a) normal force and F_des, contact-loss phases shaded; (b) surface coordinates u, v of the
TCP, desired dashed; (c) TCP translational and rotational speed norms; (d) joint-velocity
norm; (e) tool-surface distance along the normal (phi < 0: the pad is compressed);
(f) the path in surface coordinates (top view on the table, (x, beta) on the cylinder).
Only the path phase and one second before it are drawn (the approach is left out).
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .metrics import contact_loss_phases, phase_mask  # noqa: E402
from .scenario import Cylinder  # noqa: E402
from .simulation import SimulationResult  # noqa: E402


def scenario_figure(runs: dict[str, SimulationResult], scenario, title: str, path) -> Path:
    """`comparison_figure` with the surface coordinates of `scenario`'s surface: (x, y) in
    metres on the table, (x [m], beta [rad]) on the cylinder."""
    cylinder = isinstance(scenario.surface, Cylinder)
    return comparison_figure(runs, title, path,
                             ("x [m]", "beta [rad]") if cylinder else ("x [m]", "y [m]"),
                             metric_coordinates=not cylinder)


def comparison_figure(runs: dict[str, SimulationResult], title: str, path,
                      surface_labels=("u [m]", "v [m]"), metric_coordinates: bool = True) -> Path:
    """Writes the figure of `runs` (variant name -> result) to `path` (PNG);
    `metric_coordinates`: both surface coordinates in metres (equal axes in the path view)."""
    fig, axes = plt.subplots(3, 2, figsize=(13, 11), constrained_layout=True)
    (a_force, a_coords), (a_speed, a_joint), (a_phi, a_path) = axes
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    first = next(iter(runs.values()))
    start = max(0.0, first.path_start_time - 1.0)
    for i, (name, r) in enumerate(runs.items()):
        c = colors[i % len(colors)]
        m = r.t >= start
        t = r.t[m]
        a_force.plot(t, r.normal_force[m], color=c, label=name)
        for t0, t1 in contact_loss_phases(r):
            a_force.axvspan(t0, t1, color=c, alpha=0.15, lw=0)
        a_coords.plot(t, r.surface_uv[m, 0], color=c, label=f"{name} {surface_labels[0]}")
        a_coords.plot(t, r.surface_uv[m, 1], color=c, ls="-.", label=f"{name} "
                      f"{surface_labels[1]}")
        a_speed.plot(t, np.linalg.norm(r.V_tcp[m, 3:], axis=1), color=c,
                     label=f"{name} |v| [m/s]")
        a_speed.plot(t, np.linalg.norm(r.V_tcp[m, :3], axis=1), color=c, ls=":",
                     label=f"{name} |omega| [rad/s]")
        a_joint.plot(t, np.linalg.norm(r.v[m], axis=1), color=c, label=name)
        a_phi.plot(t, 1e3 * r.phi[m], color=c, label=name)
        p = phase_mask(r)
        a_path.plot(r.surface_uv[p, 0], r.surface_uv[p, 1], color=c, label=name)
    m = first.t >= start
    a_force.plot(first.t[m], first.F_desired[m], "k--", label="F_des")
    a_coords.plot(first.t[m], first.surface_uv_desired[m, 0], "k--", lw=1, label="desired")
    a_coords.plot(first.t[m], first.surface_uv_desired[m, 1], "k-.", lw=1)
    p = phase_mask(first)
    a_path.plot(first.surface_uv_desired[p, 0], first.surface_uv_desired[p, 1], "k--",
                lw=1, label="desired")
    for ax in (a_force, a_coords, a_speed, a_joint, a_phi):
        ax.axvline(first.path_start_time, color="0.6", lw=0.8)
        ax.set_xlabel("t [s]")
    a_force.set_ylabel("normal force [N]")
    a_force.set_title("(a) contact force (shaded: contact lost)")
    a_coords.set_title("(b) TCP surface coordinates")
    a_speed.set_title("(c) TCP speed norms")
    a_joint.set_ylabel("||qdot|| [rad/s]")
    a_joint.set_title("(d) joint-velocity norm")
    a_phi.set_ylabel("phi [mm]")
    a_phi.set_title("(e) tool-surface distance along the normal")
    a_path.set_xlabel(surface_labels[0])
    a_path.set_ylabel(surface_labels[1])
    a_path.set_title("(f) path on the surface")
    if metric_coordinates:
        a_path.set_aspect("equal", adjustable="datalim")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
