"""Figures of a sweep's table (`SweepResult.load`), with matplotlib.

- `heatmap`: a metric over two parameters, one panel per variant (the mean where other
  parameters also vary; failed runs are blank cells);
- `lines`: a metric against one parameter, a line per variant (and per value of the other
  parameters, if any);
- `pareto`: two metrics against each other, every ok run a dot, the Pareto front (the runs
  no other run beats in both) joined and circled.

Each judges by the table's `valid` column (runs.sweep.run_is_valid: no contact-loss phase,
inside the robot's envelope): a run that is not valid is drawn as a grey cross (a heatmap
cell: "(!)" and hatched) and takes no part in the lines, the colour scale or the front,
unless `all_runs`. A parameter whose values are log-spaced is drawn on a log axis.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _ok(frame, *columns):
    for c in columns:
        if c not in frame.columns:
            raise KeyError(f"no column '{c}' in the sweep table; it has: "
                           + ", ".join(frame.columns))
    return frame[frame["status"] == "ok"].dropna(subset=list(columns))


_INVALID = dict(marker="x", color="0.45", ms=8, mew=1.5, ls="none")
INVALID_LABEL = "not valid (contact lost or outside the envelope)"


def _valid(ok):
    """Mask of the rows of `ok` that are valid (every row, in a table without the column)."""
    return ok["valid"] == True if "valid" in ok.columns else ok["status"] == "ok"  # noqa: E712


def log_spaced(values) -> bool:
    """Whether a parameter's values (0 aside) are spaced evenly in log rather than
    linearly, over at least a decade: 10, 30, 100, 300 yes; 0, 0.3, 1 (too few) and 1, 2,
    3, 4 no."""
    v = np.unique(np.asarray(values, dtype=float))
    v = v[v > 0]
    if len(v) < 3 or v[-1] / v[0] < 10:
        return False
    log_steps, steps = np.diff(np.log(v)), np.diff(v)
    return np.std(log_steps) / np.mean(log_steps) < np.std(steps) / np.mean(steps)


def _axis_scale(ax, values) -> None:
    if log_spaced(values):
        values = np.asarray(values, dtype=float)
        if (values <= 0).any():  # (a gain of 0: linear up to the smallest positive value)
            ax.set_xscale("symlog", linthresh=values[values > 0].min())
        else:
            ax.set_xscale("log")


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def heatmap(frame, x: str, y: str, metric: str, path, all_runs: bool = False) -> Path:
    ok = _ok(frame, x, y, metric).assign(invalid=lambda f: ~_valid(f))
    variants = list(dict.fromkeys(frame["variant"]))
    xs, ys = sorted(frame[x].unique()), sorted(frame[y].unique())
    fig, axes = plt.subplots(1, len(variants), figsize=(5.2 * len(variants), 4.4),
                             squeeze=False, constrained_layout=True)
    coloured = ok if all_runs else ok[~ok["invalid"]]
    values = coloured[metric].to_numpy()
    low, high = (values.min(), values.max()) if len(values) else (0.0, 1.0)
    for ax, variant in zip(axes[0], variants):
        runs = ok[ok["variant"] == variant]
        cells = [runs.pivot_table(index=y, columns=x, values=column, aggfunc="mean")
                 .reindex(index=ys, columns=xs).to_numpy(dtype=float)
                 for column in (metric, "invalid")]
        grid, invalid = cells[0], cells[1] > 0  # (a cell with any run that is not valid)
        image = ax.imshow(np.where(invalid & (not all_runs), np.nan, grid), origin="lower",
                          aspect="auto", vmin=low, vmax=high, cmap="viridis")
        for (i, j), value in np.ndenumerate(grid):
            if invalid[i, j]:
                ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="//",
                                           color="0.45", lw=0))
            if np.isfinite(value):
                ax.text(j, i, f"{value:.3g}" + (" (!)" if invalid[i, j] else ""),
                        ha="center", va="center", fontsize=8,
                        color="w" if value < 0.5 * (low + high) and not invalid[i, j] else "k")
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.set(xlabel=x, ylabel=y, title=variant)
    fig.colorbar(image, ax=axes[0].tolist(), label=metric)
    if ok["invalid"].any():
        fig.text(0.01, 0.01, f"(!) hatched: {INVALID_LABEL}", fontsize=7)
    return _save(fig, path)


def lines(frame, x: str, metric: str, path, others: list[str] = (),
          all_runs: bool = False) -> Path:
    ok = _ok(frame, x, metric)
    fig, ax = plt.subplots(figsize=(7, 4.4), constrained_layout=True)
    groups = ["variant", *others]
    for labels, part in ok.groupby(groups, sort=False):
        labels = labels if isinstance(labels, tuple) else (labels,)
        text = ", ".join([str(labels[0])] + [f"{k}={v:g}" for k, v in
                                             zip(others, labels[1:])])
        part = part.sort_values(x)
        drawn = part if all_runs else part[_valid(part)]
        ax.plot(drawn[x], drawn[metric], "o-", label=text)
    invalid = ok[~_valid(ok)]
    if len(invalid):
        ax.plot(invalid[x], invalid[metric], label=INVALID_LABEL, **_INVALID)
    _axis_scale(ax, frame[x])
    ax.set(xlabel=x, ylabel=metric)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def pareto_front(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mask of the points that no other point is at least as good as in both a and b (lower
    is better) and better in one."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    dominated = ((a[None, :] <= a[:, None]) & (b[None, :] <= b[:, None]) &
                 ((a[None, :] < a[:, None]) | (b[None, :] < b[:, None]))).any(axis=1)
    return ~dominated


def pareto_points(frame, metric_x: str, metric_y: str, maximize=(), all_runs: bool = False):
    """The rows on the Pareto front of two metrics (`maximize` ones negated), sorted by
    `metric_x`: among the valid runs, unless `all_runs`."""
    ok = _ok(frame, metric_x, metric_y)
    candidates = ok if all_runs else ok[_valid(ok)]
    sign = {m: -1.0 if m in maximize else 1.0 for m in (metric_x, metric_y)}
    front = pareto_front(sign[metric_x] * candidates[metric_x].to_numpy(),
                         sign[metric_y] * candidates[metric_y].to_numpy())
    return candidates[front].sort_values(metric_x)


def pareto(frame, metric_x: str, metric_y: str, path, maximize=(),
           all_runs: bool = False) -> Path:
    """Scatter of two metrics; the front (of the valid runs, unless `all_runs`) is taken
    with `maximize` metrics negated."""
    ok = _ok(frame, metric_x, metric_y)
    fig, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    for variant, part in ok[_valid(ok)].groupby("variant", sort=False):
        ax.plot(part[metric_x], part[metric_y], "o", alpha=0.7, label=variant)
    invalid = ok[~_valid(ok)]
    if len(invalid):
        ax.plot(invalid[metric_x], invalid[metric_y], label=f"{INVALID_LABEL} "
                f"({len(invalid)})", **_INVALID)
    best = pareto_points(frame, metric_x, metric_y, maximize, all_runs)
    ax.plot(best[metric_x], best[metric_y], "k--", lw=1)
    ax.plot(best[metric_x], best[metric_y], "o", mfc="none", mec="k", ms=11,
            label=f"Pareto front ({len(best)})")
    ax.set(xlabel=metric_x + (" (max)" if metric_x in maximize else ""),
           ylabel=metric_y + (" (max)" if metric_y in maximize else ""))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)
