"""The studies' figures from their stored tables: both controllers' onsets in the
sensitivity study's setups, and the robustness study's factors and contact-loss
probabilities."""

from pathlib import Path

import numpy as np
from matplotlib.patches import Patch

from ..analysis.figures import plt
from .catalog import RESULTS, SEED_HYBRID_TOP, SEED_LOSS_ONSET, SENSITIVITY
from .preset import IMPERFECTIONS
from .robustness import CONTROLLERS, FACTOR_EXPERIMENTS, scale_key
from .tables import like_for_like


def sensitivity_figure(results: Path = RESULTS) -> Path:
    """`<SENSITIVITY>_onsets.png`: per setup, both controllers' onsets and contact-kept
    joint speeds (the seed's values as lines), and the ratio."""
    rows = like_for_like(results)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(11, 8), constrained_layout=True,
                                      sharex=True)
    x = np.arange(len(rows))
    labelled = set()
    for controller, color, dx in (("conventional", "tab:red", -0.12),
                                   ("hybrid", "tab:blue", 0.12)):
        for i, row in enumerate(rows):
            curve = getattr(row, controller)
            bound = controller == "conventional" and row.conventional_bound()
            for onset, marker, label in (
                    (curve.loss_onset(), "v" if bound else "o",
                     f"{controller}: contact-loss onset" + (" (v: at or below)" if bound
                                                            else "")),
                    (curve.actuator_onset(), "x", f"{controller}: actuator-limit onset"),
                    (curve.kept_up_to(), "s", f"{controller}: contact kept up to")):
                if onset is not None:
                    top.plot(i + dx, onset.joint_speed_norm_rad_s, marker, color=color,
                             mfc="none" if marker == "s" else color, ms=8,
                             label=None if label in labelled else label)
                    labelled.add(label)
    top.axhline(SEED_LOSS_ONSET, color="tab:red", ls="--", lw=1,
                label=f"seed: conventional loses contact ({SEED_LOSS_ONSET} rad/s)")
    top.axhline(SEED_HYBRID_TOP, color="tab:blue", ls="--", lw=1,
                label=f"seed: hybrid near saturation ({SEED_HYBRID_TOP} rad/s)")
    top.set_ylabel("peak ||qdot|| [rad/s]")
    top.set_ylim(bottom=0.0)
    top.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    values = [r.ratio() for r in rows]
    heights = [v.value if v.value is not None else 0.0 for v in values]
    bars = bottom.bar(x, heights, color="tab:purple", alpha=0.7)
    for bar, ratio in zip(bars, values):
        if ratio.lower_bound:
            bar.set_hatch("//")
        note = ("no conventional\nloss" if ratio.value is None else
                "hybrid lost at\nits slowest scale" if ratio.value == 0.0 else "")
        bottom.text(bar.get_x() + bar.get_width() / 2, 0.05, note, ha="center", fontsize=6)
    seed_line = bottom.axhline(SEED_HYBRID_TOP / SEED_LOSS_ONSET, color="k", ls="--", lw=1)
    bottom.axhline(1.0, color="k", lw=0.8)
    bottom.legend([seed_line, Patch(color="tab:purple", alpha=0.7, hatch="//")],
                  [f"seed: {SEED_HYBRID_TOP / SEED_LOSS_ONSET:.1f}", "lower bound (hatched)"],
                  fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    bottom.set_ylabel("ratio of ||qdot|| [-]\n(hybrid kept / conventional lost)")
    bottom.set_xticks(x, [r.setup for r in rows], rotation=20)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{SENSITIVITY}: both controllers in the same setups")
    path = results / f"{SENSITIVITY}_onsets.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def factors_figure(factors: dict, mc: dict, path: Path) -> Path:
    """A box plot per factor and controller: the force RMS error of its runs (three levels
    on three experiments, each run a dot), and of the Monte-Carlo draws at scale 1."""
    names = [f.name for f in IMPERFECTIONS]
    panels = names + ["all at the preset (Monte Carlo, scale 1)"]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.0 * len(panels), 4.2), sharey=True,
                             constrained_layout=True)
    colors = {"hybrid": "tab:blue", "hybrid_pi": "tab:cyan", "conventional_pi": "tab:red"}
    for ax, panel in zip(axes, panels):
        data = []
        for variant in CONTROLLERS:
            if panel in names:
                values = [m.get("force_rms_error_N") for alias in FACTOR_EXPERIMENTS
                          for m in factors[alias][variant][panel].values()]
            else:
                values = mc[variant][scale_key(1.0)]["force_rms_error_N"]
            data.append([v for v in values if v is not None])
        box = ax.boxplot(data, patch_artist=True, widths=0.6)
        for patch, variant in zip(box["boxes"], CONTROLLERS):
            patch.set_facecolor(colors[variant])
            patch.set_alpha(0.35)
        for i, values in enumerate(data):
            ax.plot(np.full(len(values), i + 1.0) + np.linspace(-0.15, 0.15, len(values)),
                    values, ".", color=colors[CONTROLLERS[i]], ms=4)
        ax.set_xticks(range(1, len(CONTROLLERS) + 1), CONTROLLERS, rotation=30, fontsize=8)
        ax.set_title(panel, fontsize=9)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("force RMS error over the path [N]")
    fig.suptitle("Robustness: one imperfection at a time (Exp. 1, 3, 4; half, preset, top)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def loss_figure(mc: dict, path: Path) -> Path:
    """The contact-loss probability of the Monte-Carlo draws against the speed scale, with
    95 % Wilson intervals, and the envelope exits."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True,
                                      constrained_layout=True)
    for dx, variant in zip((-0.01, 0.0, 0.01), CONTROLLERS):
        scales = [s + dx for s in mc["scales"]]
        for ax, key, interval in ((top, "loss_probability", "loss_interval"),
                                  (bottom, "exit_probability", "exit_interval")):
            cells = [mc[variant][scale_key(s)] for s in mc["scales"]]
            p = np.array([c[key] for c in cells], dtype=float)
            # (clipped: at k = 0 or k = n an interval's end equals p up to rounding)
            lo = np.maximum(0.0, p - np.array([c[interval][0] for c in cells]))
            hi = np.maximum(0.0, np.array([c[interval][1] for c in cells]) - p)
            ax.errorbar(scales, p, yerr=[lo, hi], marker="o", capsize=4, label=variant)
    top.set_ylabel("contact-loss probability")
    bottom.set_ylabel("envelope-exit probability")
    bottom.set_xlabel("speed scale of Exp. 3")
    for ax in (top, bottom):
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Exp. 3 on the realistic robot: {mc['draws']} draws per point, 95 % Wilson "
                 "intervals")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
