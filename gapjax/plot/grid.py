"""Figures of occupancy grids with start and goal, in cell coordinates (x = col, y = row)."""

from __future__ import annotations

import numpy as np


def plot_grid(ax, occupied, start_ij=None, goal_ij=None, title: str | None = None):
    """Draws an occupancy grid (obstacles dark) with optional start/goal markers.

    Cell (row, col) is drawn centred at (x = col, y = row), row 0 at the top, so paths given
    as (row, col) arrays plot with ``ax.plot(path[:, 1], path[:, 0])``.
    """
    occupied = np.asarray(occupied, dtype=bool)
    height, width = occupied.shape
    ax.imshow(
        occupied,
        cmap="Greys",
        vmin=0,
        vmax=1.4,
        origin="upper",
        extent=(-0.5, width - 0.5, height - 0.5, -0.5),
        interpolation="nearest",
    )
    if start_ij is not None:
        ax.plot(start_ij[1], start_ij[0], "o", color="tab:green", ms=8, label="start")
    if goal_ij is not None:
        ax.plot(goal_ij[1], goal_ij[0], "*", color="tab:red", ms=12, label="goal")
    ax.set_xlim(-0.5, width - 0.5)
    ax.set_ylim(height - 0.5, -0.5)
    ax.set_aspect("equal")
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
