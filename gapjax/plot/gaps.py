"""Figure helper for the gap map (Sec 2.1, Fig 1b): gap cells, region middles and widths,
in world metres (`gapjax.plot.grid`)."""

from __future__ import annotations

import numpy as np

from gapjax.plot.grid import cells_xy, draw_layer, frame


def plot_gap_map(ax, grid, gapmap, *, annotate: bool = True, arrows: bool = True):
    """Draws the map, its gap cells and one marker per valid gap region on ``ax``.

    Args:
      ax: a matplotlib Axes.
      grid: the `gapjax.Grid` the gap map was extracted from.
      gapmap: one (unbatched) `gapjax.GapMap` of that grid.
      annotate: write each region's width [m] next to its middle point.
      arrows: draw the orientation across the gap, as long as the region's width.

    Returns:
      ``ax`` (x right, y up, metres).
    """
    from matplotlib.colors import ListedColormap

    occ = np.asarray(grid.occupied, dtype=bool)
    gap = np.asarray(gapmap.gap_mask, dtype=bool)
    if gap.shape != occ.shape:
        raise ValueError(f"gap map shape {gap.shape} does not match the grid {occ.shape}")
    layers = np.where(occ, 1, np.where(gap, 2, 0))
    cmap = ListedColormap(["white", "0.15", "tab:orange"])
    draw_layer(ax, grid, layers, cmap=cmap, vmin=0, vmax=2)
    frame(ax, grid)
    res = float(grid.resolution)
    valid = np.asarray(gapmap.region_valid, dtype=bool)
    middle = cells_xy(grid, np.asarray(gapmap.region_middle_ij, dtype=float)[valid])
    width_m = np.asarray(gapmap.region_width, dtype=float)[valid] * res
    d_col, d_row = np.asarray(gapmap.region_orientation, dtype=float)[valid].T
    across = np.stack([d_col, -d_row], axis=-1)  # rows grow downward, y grows upward
    ax.plot(middle[:, 0], middle[:, 1], "o", color="tab:blue", markersize=3, label="gap middle")
    if arrows and len(middle):
        half = 0.5 * width_m[:, None] * across
        tail = middle - half
        ax.quiver(
            tail[:, 0],
            tail[:, 1],
            2 * half[:, 0],
            2 * half[:, 1],
            angles="xy",
            scale_units="xy",
            scale=1,
            color="tab:blue",
            width=0.003,
        )
    if annotate:
        for (x, y), w in zip(middle, width_m, strict=True):
            ax.annotate(
                f"{w:.2g} m",
                (x, y),
                fontsize=6,
                color="tab:blue",
                xytext=(3, 3),
                textcoords="offset points",
            )
    return ax
