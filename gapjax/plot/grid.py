"""Occupancy grids drawn in world metres: x right, y up, placed by the grid's origin and
resolution, so that every helper of `gapjax.plot` overlays the others and world points
(paths, trajectories, discs) plot as they are. Cells convert with `cells_xy`."""

from __future__ import annotations

import numpy as np


def map_extent(grid) -> tuple[float, float, float, float]:
    """(left, right, bottom, top) [m] of the grid's cells, for ``imshow(extent=...)``."""
    height, width = np.asarray(grid.occupied).shape
    res = float(grid.resolution)
    x0, y0 = (float(v) for v in np.asarray(grid.origin_xy))
    return x0, x0 + width * res, y0, y0 + height * res


def cells_xy(grid, cells_ij) -> np.ndarray:
    """World (x, y) [m] of cell coordinates (..., 2) = (row, col) (`gapjax.cell_to_world`)."""
    from gapjax.maps.grid import cell_to_world

    return cell_to_world(grid, np.asarray(cells_ij, dtype=float))


def draw_layer(ax, grid, image, **options) -> None:
    """``image`` (H, W[, 4]) drawn over the grid's cells (row 0 at the top of the map)."""
    ax.imshow(image, origin="upper", extent=map_extent(grid), interpolation="nearest", **options)


def plot_grid(ax, grid, start_ij=None, goal_ij=None, title: str | None = None):
    """Draws ``grid`` (obstacles dark) in metres, with optional start and goal cells.

    Args:
      ax: a matplotlib Axes.
      grid: a `gapjax.Grid`.
      start_ij, goal_ij: optional (row, col) cells, marked.
      title: optional axes title.

    Returns:
      the Axes, limits set to the map, equal aspect, axes labelled in metres.
    """
    occupied = np.asarray(grid.occupied, dtype=bool)
    draw_layer(ax, grid, occupied, cmap="Greys", vmin=0, vmax=1.4)
    if start_ij is not None:
        x, y = cells_xy(grid, start_ij)
        ax.plot(x, y, "o", color="tab:green", ms=8, label="start")
    if goal_ij is not None:
        x, y = cells_xy(grid, goal_ij)
        ax.plot(x, y, "*", color="tab:red", ms=12, label="goal")
    return frame(ax, grid, title)


def frame(ax, grid, title: str | None = None):
    """Limits ``ax`` to the map, with equal aspect and axes labelled in metres."""
    left, right, bottom, top = map_extent(grid)
    ax.set_xlim(left, right)
    ax.set_ylim(bottom, top)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    return ax


def save_figure(fig, path, dpi: int = 120) -> None:
    """Writes ``fig`` to ``path`` through a temporary file (no partial file on failure)."""
    import pathlib

    import matplotlib.pyplot as plt

    path = pathlib.Path(path)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    tmp.replace(path)
