"""Figures of a sweep's table (`SweepResult.load`), with matplotlib.

- `heatmap`: a metric over two parameters, one panel per variant (the mean where other
  parameters also vary; failed runs are blank cells);
- `lines`: a metric against one parameter, a line per variant (and per value of the other
  parameters, if any);
- `pareto`: two metrics against each other, every ok run a dot, the Pareto front (the runs
  no other run beats in both) joined and circled.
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


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def heatmap(frame, x: str, y: str, metric: str, path) -> Path:
    ok = _ok(frame, x, y, metric)
    variants = list(dict.fromkeys(frame["variant"]))
    xs, ys = sorted(frame[x].unique()), sorted(frame[y].unique())
    fig, axes = plt.subplots(1, len(variants), figsize=(5.2 * len(variants), 4.4),
                             squeeze=False, constrained_layout=True)
    values = ok[metric].to_numpy()
    low, high = (values.min(), values.max()) if len(values) else (0.0, 1.0)
    for ax, variant in zip(axes[0], variants):
        table = ok[ok["variant"] == variant].pivot_table(index=y, columns=x, values=metric,
                                                         aggfunc="mean")
        grid = table.reindex(index=ys, columns=xs).to_numpy(dtype=float)
        image = ax.imshow(grid, origin="lower", aspect="auto", vmin=low, vmax=high,
                          cmap="viridis")
        for (i, j), value in np.ndenumerate(grid):
            if np.isfinite(value):
                ax.text(j, i, f"{value:.3g}", ha="center", va="center", fontsize=8,
                        color="w" if value < 0.5 * (low + high) else "k")
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.set(xlabel=x, ylabel=y, title=variant)
    fig.colorbar(image, ax=axes[0].tolist(), label=metric)
    return _save(fig, path)


def lines(frame, x: str, metric: str, path, others: list[str] = ()) -> Path:
    ok = _ok(frame, x, metric)
    fig, ax = plt.subplots(figsize=(7, 4.4), constrained_layout=True)
    groups = ["variant", *others]
    for labels, part in ok.groupby(groups, sort=False):
        labels = labels if isinstance(labels, tuple) else (labels,)
        text = ", ".join([str(labels[0])] + [f"{k}={v:g}" for k, v in
                                             zip(others, labels[1:])])
        part = part.sort_values(x)
        ax.plot(part[x], part[metric], "o-", label=text)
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


def pareto(frame, metric_x: str, metric_y: str, path, maximize=()) -> Path:
    """Scatter of two metrics; the front is taken with `maximize` metrics negated."""
    ok = _ok(frame, metric_x, metric_y)
    sign = {m: -1.0 if m in maximize else 1.0 for m in (metric_x, metric_y)}
    front = pareto_front(sign[metric_x] * ok[metric_x].to_numpy(),
                         sign[metric_y] * ok[metric_y].to_numpy())
    fig, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    for variant, part in ok.groupby("variant", sort=False):
        ax.plot(part[metric_x], part[metric_y], "o", alpha=0.7, label=variant)
    best = ok[front].sort_values(metric_x)
    ax.plot(best[metric_x], best[metric_y], "k--", lw=1)
    ax.plot(best[metric_x], best[metric_y], "o", mfc="none", mec="k", ms=11,
            label=f"Pareto front ({len(best)})")
    ax.set(xlabel=metric_x + (" (max)" if metric_x in maximize else ""),
           ylabel=metric_y + (" (max)" if metric_y in maximize else ""))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)
