"""What the closed loop tracks: the global half's path as a fixed-size reference with
guidance sub-goals (Sec 2.2.2).

A `Reference` is a pytree of fixed-size arrays (a leading axis for a batch): the reference
polyline resampled at equal arc length, the sub-goals with their count, the start pose, the
goal, and the global half's status (an episode whose global half failed does not move).
`make_reference` builds it under `jit` from a padded polyline: the quintic trajectory's dense
samples, or the pruned waypoints.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core import programs
from gapjax.episode.config import EpisodeConfig
from gapjax.local.world import LocalWorld, clearance_at
from gapjax.trajectory.guidance import clear_subgoals, equal_arc_subgoals, resample_polyline

NO_BUDGET = 2**31 - 1  # `Reference.max_steps` of an episode without its own budget


class Reference(NamedTuple):
    """One episode's reference (world metres, x right, y up).

    Attributes:
      start_xy: (2,) start position [m]; start_yaw: () start heading [rad].
      goal_xy: (2,) the goal [m].
      path_xy: (R, 2) the reference polyline at equal arc-length steps [m].
      arc_m: (R,) cumulative arc length of ``path_xy`` [m].
      subgoals_xy: (C, 2) guidance sub-goals [m]; slots from ``subgoal_count`` on hold the
        goal.
      subgoal_arc_m: (C,) each sub-goal's arc length along the reference [m].
      subgoal_count: int32 sub-goals in use (the last is the goal).
      status: int32 `gapjax.core.Status` of the global half (OK, or why there is no
        reference: the episode then ends at step 0 with this status).
      max_steps: int32, the episode's own step budget (`EpisodeConfig.auto_budget`), or
        `NO_BUDGET`: it ends as TIMEOUT after this many steps or `EpisodeConfig.max_steps`
        (the loop's length), whichever is fewer.
    """

    start_xy: jax.Array
    start_yaw: jax.Array
    goal_xy: jax.Array
    path_xy: jax.Array
    arc_m: jax.Array
    subgoals_xy: jax.Array
    subgoal_arc_m: jax.Array
    subgoal_count: jax.Array
    status: jax.Array
    max_steps: jax.Array


def _vertex_subgoals(points_xy, count, capacity: int):
    """The polyline's vertices after the first as sub-goals (spread over ``capacity`` slots
    when there are more), their arc lengths, and their count."""
    order = jnp.arange(points_xy.shape[0])
    steps = jnp.linalg.norm(jnp.diff(points_xy, axis=0), axis=-1)
    steps = jnp.where(order[1:] < count, steps, 0.0)
    arc = jnp.concatenate([jnp.zeros((1,), steps.dtype), jnp.cumsum(steps)])
    used = jnp.clip(count - 1, 1, capacity)
    slot = jnp.arange(1, capacity + 1)
    vertex = jnp.round(jnp.minimum(slot, used) * (jnp.maximum(count - 1, 1) / used))
    vertex = jnp.clip(vertex.astype(jnp.int32), 0, points_xy.shape[0] - 1)
    return points_xy[vertex], arc[vertex], used.astype(jnp.int32)


@programs.jit(static_argnames=("config",))
def make_reference(
    points_xy, count, start_yaw, status, world: LocalWorld, config: EpisodeConfig
) -> Reference:
    """The `Reference` of the polyline through the first ``count`` of ``points_xy``.

    Args:
      points_xy: (P, 2) polyline [m] from the start to the goal, padded (traced).
      count: int, points in use (>= 1; traced).
      start_yaw: the robot's start heading [rad] (traced).
      status: int `Status` of the global half (traced).
      world: the `LocalWorld` ("clear" sub-goals read its clearance).
      config: static `EpisodeConfig` (sizes, sub-goal settings, guidance).

    Returns:
      `Reference`. Jit-able; one compile per (P, config).
    """
    guidance = config.guidance
    path, arc = resample_polyline(points_xy, count, config.reference_points)
    capacity = config.max_subgoals
    dtype = path.dtype
    if guidance == "waypoints":
        subgoals, subgoal_arc, used = _vertex_subgoals(points_xy, count, capacity)
        subgoal_arc = jnp.minimum(subgoal_arc, arc[-1])
    elif guidance == "equal_arc":
        chosen, chosen_arc = equal_arc_subgoals(path, arc, config.num_subgoals)
        pad = capacity - config.num_subgoals
        subgoals = jnp.concatenate([chosen, jnp.broadcast_to(path[-1], (pad, 2))])
        subgoal_arc = jnp.concatenate([chosen_arc, jnp.full((pad,), arc[-1], dtype)])
        used = jnp.int32(config.num_subgoals)
    else:
        clear = clearance_at(world, path) - config.robot.radius_m
        subgoals, subgoal_arc, used = clear_subgoals(
            path, arc, clear, config.subgoal_spacing_m, config.subgoal_margin_m, capacity
        )
    return Reference(
        start_xy=path[0],
        start_yaw=jnp.asarray(start_yaw, dtype),
        goal_xy=path[-1],
        path_xy=path,
        arc_m=arc,
        subgoals_xy=subgoals.astype(dtype),
        subgoal_arc_m=subgoal_arc.astype(dtype),
        subgoal_count=jnp.asarray(used, jnp.int32),
        status=jnp.asarray(status, jnp.int32),
        max_steps=jnp.int32(NO_BUDGET),
    )
