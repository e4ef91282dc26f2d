"""Figures of closed-loop episodes: map, gaps, global path, reference, sub-goals, driven path,
moving discs; and an animation of one episode. World metres (x right, y up,
`gapjax.plot.grid`)."""

from __future__ import annotations

import numpy as np

from gapjax.plot.gaps import plot_gap_map
from gapjax.plot.grid import cells_xy, plot_grid


def _xy(points) -> np.ndarray:
    return np.asarray(points, dtype=float)


def plot_map(ax, grid, reference, gapmap=None):
    """The map with the reference's start and goal, and the gap regions of ``gapmap``."""
    if gapmap is not None:
        plot_gap_map(ax, grid, gapmap, annotate=False, arrows=False)
    else:
        plot_grid(ax, grid)
    start, goal = _xy(reference.start_xy), _xy(reference.goal_xy)
    ax.plot(*start, "o", color="tab:green", ms=8, label="start")
    ax.plot(*goal, "*", color="tab:red", ms=12, label="goal")


def plot_episode(ax, grid, prepared, episode, label: str, color: str, draw_map: bool = True):
    """Draws one episode on ``ax``: (with ``draw_map``) the map and gap regions, then the
    pruned waypoints, the reference, the sub-goals and the driven path in ``color``."""
    reference = prepared.reference
    if draw_map:
        plot_map(ax, grid, reference, prepared.plan.gapmap)
    waypoints = prepared.plan.waypoints_ij()
    if len(waypoints):
        way = cells_xy(grid, waypoints)
        ax.plot(way[:, 0], way[:, 1], "o", color=color, ms=3, alpha=0.6)
    path = _xy(reference.path_xy)
    ax.plot(path[:, 0], path[:, 1], ":", color=color, lw=1.2, label=f"{label}: reference")
    count = int(reference.subgoal_count)
    subgoals = _xy(reference.subgoals_xy)[:count]
    ax.plot(subgoals[:, 0], subgoals[:, 1], "x", color=color, ms=5, label=f"{label}: sub-goals")
    steps = int(episode.metrics.steps)
    driven = np.concatenate([[_xy(reference.start_xy)], _xy(episode.trace.xy)[:steps]])
    ax.plot(driven[:, 0], driven[:, 1], "-", color=color, lw=2, label=f"{label}: driven")
    plot_discs(ax, prepared.world, steps * prepared.config.robot.dt)
    return ax


def _disc_circles(world, time_s):
    """(centres (D, 2) [m], radii (D,) [m]) of the world's real discs at ``time_s``."""
    from gapjax.local.discs import disc_centers

    real = np.isfinite(np.asarray(world.discs.radius_m))
    centres = _xy(disc_centers(world.discs, time_s))[real]
    return centres, np.asarray(world.discs.radius_m)[real]


def plot_discs(ax, world, time_s: float):
    """The world's moving discs (if any): each one's segment, dashed, and the disc where it is
    at ``time_s``."""
    import matplotlib.pyplot as plt

    if world.discs is None:
        return
    real = np.isfinite(np.asarray(world.discs.radius_m))
    starts, ends = (_xy(end)[real] for end in (world.discs.start_xy, world.discs.end_xy))
    for (x0, y0), (x1, y1) in zip(starts, ends, strict=True):
        ax.plot([x0, x1], [y0, y1], "--", color="tab:red", lw=1, alpha=0.7)
    for centre, radius in zip(*_disc_circles(world, time_s), strict=True):
        ax.add_patch(plt.Circle(centre, radius, color="tab:red", alpha=0.35))


def episode_figure(grid, runs: dict, title: str | None = None):
    """A figure of one or more episodes on one map: ``runs`` maps a label to
    (`gapjax.episode.Prepared`, `gapjax.episode.Episode`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    gapmaps = [prepared.plan.gapmap for prepared, _ in runs.values()]
    first = next(iter(runs.values()))[0]
    plot_map(ax, grid, first.reference, next((g for g in gapmaps if g is not None), None))
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink")
    for k, (label, (prepared, episode)) in enumerate(runs.items()):
        plot_episode(ax, grid, prepared, episode, label, colors[k % len(colors)], draw_map=False)
    ax.legend(loc="lower left", fontsize=7)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig


def save_animation(grid, prepared, episode, path, robot_radius_m: float, frames: int = 60) -> None:
    """Writes a GIF of the episode (the robot's disc and heading, at most ``frames`` frames
    evenly spread over its steps; Pillow writer) to ``path`` through a temporary file."""
    import pathlib

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig, ax = plt.subplots(figsize=(6, 6))
    plot_episode(ax, grid, prepared, episode, "episode", "tab:blue")
    steps = max(1, int(episode.metrics.steps))
    xy = _xy(episode.trace.xy)[:steps]
    yaw = np.asarray(episode.trace.yaw)[:steps]
    disc = plt.Circle(xy[0], robot_radius_m, color="tab:red", alpha=0.6)
    ax.add_patch(disc)
    (heading,) = ax.plot([], [], "-", color="black", lw=1.5)
    moving = []
    if prepared.world.discs is not None:
        centres, radii = _disc_circles(prepared.world, 0.0)
        moving = [
            ax.add_patch(plt.Circle(c, r, color="tab:red"))
            for c, r in zip(centres, radii, strict=True)
        ]
    dt = prepared.config.robot.dt

    def draw(k):
        x, y = xy[k]
        disc.center = (x, y)
        if moving:
            centres, _ = _disc_circles(prepared.world, (k + 1) * dt)
            for patch, centre in zip(moving, centres, strict=True):
                patch.center = tuple(centre)
        reach = 2 * robot_radius_m
        heading.set_data([x, x + reach * np.cos(yaw[k])], [y, y + reach * np.sin(yaw[k])])
        return disc, heading, *moving

    shown = np.unique(np.linspace(0, steps - 1, min(frames, steps)).astype(int))
    animation = FuncAnimation(fig, draw, frames=shown, blit=True)
    path = pathlib.Path(path)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    animation.save(tmp, writer=PillowWriter(fps=10))
    plt.close(fig)
    tmp.replace(path)
