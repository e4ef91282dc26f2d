"""Figure of one DWA step: the sample fan coloured by score, the chosen arc, the sub-goal."""

from __future__ import annotations

import numpy as np

MAX_ARCS = 600  # arcs drawn at most (an even subset of the samples)


def plot_dwa_step(ax, grid, report, subgoal_xy, chosen: int | None, title: str | None = None):
    """Draws the map (cells, x = column, y = row) and the step's arcs on ``ax``.

    Args:
      ax: a matplotlib Axes.
      grid: the `gapjax.maps.Grid`.
      report: a `gapjax.app.local_step.StepReport`.
      subgoal_xy: (2,) sub-goal [m].
      chosen: index of the chosen sample (None: none admissible).
      title: optional axes title.

    Returns:
      the Axes.
    """
    from matplotlib.collections import LineCollection

    from gapjax.local import arc_table
    from gapjax.maps.grid import world_to_cell_float
    from gapjax.plot.grid import plot_grid

    plot_grid(ax, np.asarray(grid.occupied), title=title)
    state, scored, config = report.state, report.scored, report.config
    steps = (config.step_s, config.horizon_steps, config.arc)
    table = arc_table(state.yaw, scored.samples.w_table, *steps)
    v = np.asarray(scored.samples.v)
    unit = np.asarray(table.unit)[np.asarray(scored.samples.w_index)]  # (K, T, 2)
    start = np.asarray(state.xy, float)
    points = np.concatenate(
        [np.broadcast_to(start, (len(v), 1, 2)), start + v[:, None, None] * unit], 1
    )
    cells = world_to_cell_float(grid, points)[..., ::-1]  # (K, T + 1, 2) as (x = col, y = row)
    ok = np.asarray(scored.admissible)
    score = np.asarray(scored.score, float)
    keep = np.unique(np.linspace(0, len(v) - 1, min(len(v), MAX_ARCS)).round().astype(int))
    shown = keep[ok[keep]]
    if len(shown):
        lines = LineCollection(cells[shown], array=score[shown], cmap="viridis", lw=0.8)
        ax.add_collection(lines)
        ax.figure.colorbar(lines, ax=ax, label="score")
    blocked = keep[~ok[keep]]
    if len(blocked):
        ax.add_collection(LineCollection(cells[blocked], colors="0.7", lw=0.4))
    if chosen is not None:
        ax.plot(*cells[chosen].T, "-", color="tab:red", lw=2.5, label="chosen")
    goal = world_to_cell_float(grid, np.asarray(subgoal_xy, float))
    ax.plot(goal[1], goal[0], "*", color="tab:red", ms=12, label="sub-goal")
    margin = max(8.0, 2.0 / float(grid.resolution))  # zoom on the fan: 8 cells or 2 m around
    low, high = cells.reshape(-1, 2).min(0) - margin, cells.reshape(-1, 2).max(0) + margin
    height, width = np.asarray(grid.occupied).shape
    ax.set_xlim(max(low[0], -0.5), min(high[0], width - 0.5))
    ax.set_ylim(min(high[1], height - 0.5), max(low[1], -0.5))
    ax.legend(loc="lower left", fontsize=7)
    return ax
