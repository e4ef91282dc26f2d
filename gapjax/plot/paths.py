"""Figure of global plans: occupancy, gap cells, closed cells, grid path, pruned waypoints,
in world metres (`gapjax.plot.grid`).

matplotlib is imported inside the function only; nothing in the numerical core imports this.
"""

from __future__ import annotations

import numpy as np

from gapjax.plot.grid import cells_xy, draw_layer, plot_grid


def plot_global_plan(
    grid,
    path_ij=None,
    path_len=None,
    waypoints_ij=None,
    count=None,
    gap_mask=None,
    closed=None,
    ax=None,
    title=None,
):
    """Draws one global plan on ``grid``.

    Args:
      grid: the `gapjax.Grid` that was planned on.
      path_ij: (P, 2) int grid path (`PlanResult.path_ij`) and ``path_len`` valid cells.
      waypoints_ij: (C, 2) int pruned waypoints (`PrunedPath.waypoints_ij`), ``count`` valid.
      gap_mask: (H, W) bool gap cells, shaded.
      closed: (H, W) bool cells closed by the search, shaded.
      ax: a matplotlib Axes (a new figure if None).
      title: axes title.

    Returns:
      The Axes (x right, y up, metres).
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    plot_grid(ax, grid, title=title)
    shape = np.asarray(grid.occupied).shape
    for mask, color in ((closed, (0.2, 0.5, 1.0, 0.25)), (gap_mask, (1.0, 0.6, 0.0, 0.5))):
        if mask is not None:
            overlay = np.zeros(shape + (4,))
            overlay[np.asarray(mask, bool)] = color
            draw_layer(ax, grid, overlay)
    if path_ij is not None:
        n = len(path_ij) if path_len is None else int(path_len)
        path = cells_xy(grid, np.asarray(path_ij)[:n])
        ax.plot(path[:, 0], path[:, 1], "-", color="tab:green", lw=1.5, label="grid path")
    if waypoints_ij is not None:
        k = len(waypoints_ij) if count is None else int(count)
        way = cells_xy(grid, np.asarray(waypoints_ij)[:k])
        ax.plot(way[:, 0], way[:, 1], "o-", color="tab:red", lw=1.2, ms=4, label="pruned")
    if path_ij is not None or waypoints_ij is not None:
        ax.legend(loc="lower right", fontsize="small")
    return ax
