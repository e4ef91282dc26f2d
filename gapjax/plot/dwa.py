"""Figure of one DWA step: the sample fan coloured by score, the chosen arc, the sub-goal, in
world metres (`gapjax.plot.grid`)."""

from __future__ import annotations

import numpy as np

MAX_ARCS = 600  # arcs drawn at most (an even subset of the samples)


def plot_dwa_step(ax, grid, report, subgoal_xy, chosen: int | None, title: str | None = None):
    """Draws the map and the step's arcs (metres, x right, y up) on ``ax``.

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
    from gapjax.plot.grid import map_extent, plot_grid

    plot_grid(ax, grid, title=title)
    state, scored, config = report.state, report.scored, report.config
    steps = (config.step_s, config.horizon_steps, config.arc)
    table = arc_table(state.yaw, scored.samples.w_table, *steps)
    v = np.asarray(scored.samples.v)
    unit = np.asarray(table.unit)[np.asarray(scored.samples.w_index)]  # (K, T, 2)
    start = np.asarray(state.xy, float)
    points = np.concatenate(
        [np.broadcast_to(start, (len(v), 1, 2)), start + v[:, None, None] * unit], 1
    )
    arcs = np.asarray(points, float)  # (K, T + 1, 2) world x, y [m]
    ok = np.asarray(scored.admissible)
    score = np.asarray(scored.score, float)
    keep = np.unique(np.linspace(0, len(v) - 1, min(len(v), MAX_ARCS)).round().astype(int))
    shown = keep[ok[keep]]
    if len(shown):
        lines = LineCollection(arcs[shown], array=score[shown], cmap="viridis", lw=0.8)
        ax.add_collection(lines)
        ax.figure.colorbar(lines, ax=ax, label="score")
    blocked = keep[~ok[keep]]
    if len(blocked):
        ax.add_collection(LineCollection(arcs[blocked], colors="0.7", lw=0.4))
    if chosen is not None:
        ax.plot(*arcs[chosen].T, "-", color="tab:red", lw=2.5, label="chosen")
    goal = np.asarray(subgoal_xy, float)
    ax.plot(goal[0], goal[1], "*", color="tab:red", ms=12, label="sub-goal")
    margin = max(8.0 * float(grid.resolution), 2.0)  # zoom on the fan: 8 cells or 2 m around
    low, high = arcs.reshape(-1, 2).min(0) - margin, arcs.reshape(-1, 2).max(0) + margin
    left, right, bottom, top = map_extent(grid)
    ax.set_xlim(max(low[0], left), min(high[0], right))
    ax.set_ylim(max(low[1], bottom), min(high[1], top))
    ax.legend(loc="lower left", fontsize=7)
    return ax
