"""Figures of quintic trajectories, corridor boxes and guidance sub-goals, in world metres
(over the grid drawn by `gapjax.plot.grid.plot_grid` when one is given)."""

from __future__ import annotations

import numpy as np


def _draw_boxes(ax, lo, hi):
    from matplotlib.patches import Rectangle

    for box_lo, box_hi in zip(np.asarray(lo, float), np.asarray(hi, float), strict=True):
        size = box_hi - box_lo
        box = Rectangle(box_lo, size[0], size[1], fill=False, lw=0.8, ec="tab:blue", alpha=0.6)
        ax.add_patch(box)


def plot_trajectory(
    ax,
    result,
    grid=None,
    waypoints_world=None,
    subgoals_world=None,
    samples_per_segment: int = 40,
    title: str | None = None,
):
    """Draws a trajectory coloured by speed, with boxes, waypoints and sub-goals.

    Args:
      ax: a matplotlib Axes.
      result: a `gapjax.trajectory.TrajectoryResult` (boxes drawn) or a `Trajectory`.
      grid: optional `gapjax.maps.Grid`, drawn underneath.
      waypoints_world: optional (N+1, 2) waypoints [m].
      subgoals_world: optional (M, 2) guidance sub-goals [m].
      samples_per_segment: dense samples per segment for the curve.
      title: optional axes title.

    Returns:
      the Axes.
    """
    from matplotlib.collections import LineCollection

    from gapjax.trajectory import evaluate, sample_times

    traj = getattr(result, "trajectory", result)
    if grid is not None:
        from gapjax.plot.grid import plot_grid

        plot_grid(ax, grid)
    if getattr(result, "box_lo_world", None) is not None and len(result.box_lo_world):
        _draw_boxes(ax, result.box_lo_world, result.box_hi_world)
    pos, vel, _ = evaluate(traj, sample_times(traj, samples_per_segment))
    xy = np.asarray(pos)
    speed = np.linalg.norm(np.asarray(vel), axis=-1)
    segments = np.stack([xy[:-1], xy[1:]], axis=1)
    lines = LineCollection(segments, array=0.5 * (speed[:-1] + speed[1:]), cmap="viridis", lw=2)
    ax.add_collection(lines)
    ax.figure.colorbar(lines, ax=ax, label="speed [m/s]", shrink=0.8)
    if waypoints_world is not None:
        w = np.asarray(waypoints_world, float)
        ax.plot(w[:, 0], w[:, 1], "o--", color="tab:orange", ms=4, lw=0.8, label="waypoints")
    if subgoals_world is not None:
        g = np.asarray(subgoals_world, float)
        ax.plot(g[:, 0], g[:, 1], "x", color="tab:red", ms=7, label="sub-goals")
    if grid is None:
        ax.autoscale()
        ax.set_aspect("equal")
    if waypoints_world is not None or subgoals_world is not None:
        ax.legend(loc="best", fontsize="small")
    if title:
        ax.set_title(title)
    return ax
