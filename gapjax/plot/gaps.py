"""Figure helper for the gap map (Sec 2.1, Fig 1b): gap cells, region centres and widths."""

from __future__ import annotations

import numpy as np


def plot_gap_map(ax, occupied, gapmap, *, annotate: bool = True, arrows: bool = True):
    """Draws the map, its gap cells and one marker per valid gap region on ``ax``.

    Args:
      ax: a matplotlib Axes.
      occupied: (H, W) bool, True = obstacle.
      gapmap: one (unbatched) `gapjax.gaps.GapMap` of that grid.
      annotate: write each region's width [cells] next to its centre.
      arrows: draw the orientation across the gap, scaled to the region width.

    Returns:
      ``ax``. Cells are drawn at integer (x = column, y = row) positions, row 0 at the top.
    """
    from matplotlib.colors import ListedColormap

    occ = np.asarray(occupied, dtype=bool)
    gap = np.asarray(gapmap.gap_mask, dtype=bool)
    if gap.shape != occ.shape:
        raise ValueError(f"gap map shape {gap.shape} does not match the grid {occ.shape}")
    layers = np.where(occ, 1, np.where(gap, 2, 0))
    cmap = ListedColormap(["white", "0.15", "tab:orange"])
    ax.imshow(layers, cmap=cmap, vmin=0, vmax=2, interpolation="nearest")
    valid = np.asarray(gapmap.region_valid, dtype=bool)
    center = np.asarray(gapmap.region_middle_ij, dtype=float)[valid]
    width = np.asarray(gapmap.region_width, dtype=float)[valid]
    orient = np.asarray(gapmap.region_orientation, dtype=float)[valid]
    ax.plot(center[:, 1], center[:, 0], "o", color="tab:blue", markersize=3, label="gap centre")
    if arrows and len(center):
        half = 0.5 * width[:, None] * orient
        ax.quiver(
            center[:, 1] - half[:, 0],
            center[:, 0] - half[:, 1],
            2 * half[:, 0],
            2 * half[:, 1],
            angles="xy",
            scale_units="xy",
            scale=1,
            color="tab:blue",
            width=0.003,
        )
    if annotate:
        for (row, col), w in zip(center, width, strict=True):
            ax.annotate(
                f"{w:.1f}",
                (col, row),
                fontsize=6,
                color="tab:blue",
                xytext=(3, 3),
                textcoords="offset points",
            )
    ax.set_xlim(-0.5, occ.shape[1] - 0.5)
    ax.set_ylim(occ.shape[0] - 0.5, -0.5)
    return ax
