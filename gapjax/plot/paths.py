"""Figure of global plans: occupancy, gap cells, closed cells, grid path, pruned waypoints.

matplotlib is imported inside the function only; nothing in the numerical core imports this.
"""

from __future__ import annotations

import numpy as np


def plot_global_plan(
    occupied,
    path_ij=None,
    path_len=None,
    waypoints_ij=None,
    count=None,
    gap_mask=None,
    closed=None,
    ax=None,
    title=None,
):
    """Draws one global plan in cell coordinates (x = column, y = row, row 0 at the top).

    Args:
      occupied: (H, W) bool grid.
      path_ij: (P, 2) int grid path (`PlanResult.path_ij`) and ``path_len`` valid cells.
      waypoints_ij: (C, 2) int pruned waypoints (`PrunedPath.waypoints_ij`), ``count`` valid.
      gap_mask: (H, W) bool gap cells, shaded.
      closed: (H, W) bool cells closed by the search, shaded.
      ax: a matplotlib Axes (a new figure if None).
      title: axes title.

    Returns:
      The Axes.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    occ = np.asarray(occupied, bool)
    ax.imshow(occ, cmap="Greys", vmin=0, vmax=1.5, interpolation="nearest")
    for mask, color in ((closed, (0.2, 0.5, 1.0, 0.25)), (gap_mask, (1.0, 0.6, 0.0, 0.5))):
        if mask is not None:
            overlay = np.zeros(occ.shape + (4,))
            overlay[np.asarray(mask, bool)] = color
            ax.imshow(overlay, interpolation="nearest")
    if path_ij is not None:
        n = len(path_ij) if path_len is None else int(path_len)
        path = np.asarray(path_ij)[:n]
        ax.plot(path[:, 1], path[:, 0], "-", color="tab:green", lw=1.5, label="grid path")
    if waypoints_ij is not None:
        k = len(waypoints_ij) if count is None else int(count)
        way = np.asarray(waypoints_ij)[:k]
        ax.plot(way[:, 1], way[:, 0], "o-", color="tab:red", lw=1.2, ms=4, label="pruned")
    if path_ij is not None or waypoints_ij is not None:
        ax.legend(loc="lower right", fontsize="small")
    ax.set_xlabel("x (column)")
    ax.set_ylabel("y (row)")
    if title:
        ax.set_title(title)
    return ax
