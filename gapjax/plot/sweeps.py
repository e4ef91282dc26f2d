"""The summary figure of a sweep (`gapjax.sweep.summary.summarize`'s groups)."""

from __future__ import annotations

import pathlib

import numpy as np


def _label(group: dict) -> str:
    point = " ".join(
        f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in group["point"].items()
    )
    return f"{group['pipeline']} {point}".strip()


def summary_figure(summary: dict, path) -> pathlib.Path:
    """Two panels per group: success with its 95% interval, and the median motion time of
    the arrivals; written as PNG to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gapjax.plot.grid import save_figure

    groups = summary["groups"]
    labels = [_label(g) for g in groups]
    rate = [g["success_rate"] for g in groups]
    time = [g["median_motion_time_s"] or 0.0 for g in groups]
    height = 1.5 + 0.3 * len(groups)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, height), sharey=True)
    intervals = [g["success_ci95"] for g in groups]
    plot_intervals(left, labels, rate, intervals, "success (95% bootstrap interval)")
    left.set_xlim(0, 1.05)
    right.barh(range(len(groups)), time, color="tab:gray")
    right.set_xlabel("median motion time of the arrivals [s]")
    fig.suptitle(f"{summary['episodes']} episodes")
    fig.tight_layout()
    path = pathlib.Path(path)
    save_figure(fig, path, dpi=120)
    return path


def plot_intervals(ax, labels, values, intervals, xlabel: str = "", color: str = "tab:blue"):
    """One horizontal bar a label: ``values`` (N,) with their ``intervals`` (N, 2) [low,
    high] as error bars (a metric with its 95% interval, per pipeline or setting).

    Returns:
      the Axes.
    """
    values = np.asarray(values, dtype=float)
    low, high = np.asarray(intervals, dtype=float).T
    rows = np.arange(len(values))
    ax.barh(rows, values, xerr=[values - low, high - values], color=color, capsize=3)
    ax.set_yticks(list(rows), list(labels), fontsize=8)
    ax.set_xlabel(xlabel)
    return ax


def plot_heatmap(ax, values, row_labels, column_labels, title: str = "", fmt: str = "{:.2f}"):
    """``values`` (R, C) as a coloured table on ``ax``, each cell written with ``fmt`` (NaN:
    blank); rows and columns named by ``row_labels`` and ``column_labels``. Returns the
    image (for a colour bar)."""
    values = np.asarray(values, float)
    image = ax.imshow(np.ma.masked_invalid(values), cmap="viridis", aspect="auto")
    low, high = image.get_clim()
    bright = low + 0.6 * (high - low)  # viridis turns yellow above this: dark text there
    ax.set_xticks(range(len(column_labels)), column_labels)
    ax.set_yticks(range(len(row_labels)), row_labels)
    for (r, c), value in np.ndenumerate(values):
        if np.isfinite(value):
            color = "k" if value > bright else "w"
            ax.text(c, r, fmt.format(value), ha="center", va="center", color=color, fontsize=8)
    if title:
        ax.set_title(title)
    return image
