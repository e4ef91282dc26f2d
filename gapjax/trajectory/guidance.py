"""Segmented guidance control points for the local planner (Sec 2.2.2).

The paper sets "virtual endpoints" along the global trajectory for the DWA and switches to the
next one once the robot is within a threshold of the current one, so the robot does not
wander around a point it cannot reach exactly. Here the sub-goals are ``num_subgoals`` points
at equal arc length along the quintic (the last one is the goal), and `next_subgoal_index`
advances the index past every sub-goal (at or after the current one) within the threshold.
Both are jit-able; `next_subgoal_index` is meant for the body of a `lax.scan` rollout.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from gapjax.core import validate as check
from gapjax.trajectory.config import Trajectory
from gapjax.trajectory.evaluate import evaluate, sample_times


@dataclasses.dataclass(frozen=True)
class GuidanceConfig:
    """Static sub-goal settings.

    Attributes:
      num_subgoals: number of sub-goals M (>= 1); the last is the trajectory's end.
      samples_per_segment: dense samples per segment for the arc-length table.
    """

    num_subgoals: int = 10
    samples_per_segment: int = 32

    def __post_init__(self):
        check.integer(self, "num_subgoals", low=1)
        check.integer(self, "samples_per_segment", low=2)


def arc_length_table(traj: Trajectory, samples_per_segment: int):
    """Dense positions (S, 2) [m] along ``traj`` and their cumulative chord length (S,)."""
    pos, _, _ = evaluate(traj, sample_times(traj, samples_per_segment))
    steps = jnp.linalg.norm(jnp.diff(pos, axis=0), axis=-1)
    return pos, jnp.concatenate([jnp.zeros((1,), steps.dtype), jnp.cumsum(steps)])


def guidance_subgoals(traj: Trajectory, config: GuidanceConfig = GuidanceConfig()):
    """Sub-goals at equal arc length along the trajectory (Sec 2.2.2).

    Args:
      traj: `Trajectory` (traced).
      config: static `GuidanceConfig`.

    Returns:
      (M, 2) sub-goal positions [m]; entry M-1 is the goal. Jit-able; differentiable in the
      trajectory (through the linear interpolation of the arc-length table).
    """
    pos, arc = arc_length_table(traj, config.samples_per_segment)
    targets = arc[-1] * jnp.arange(1, config.num_subgoals + 1, dtype=arc.dtype)
    targets = targets / config.num_subgoals
    x = jnp.interp(targets, arc, pos[:, 0])
    y = jnp.interp(targets, arc, pos[:, 1])
    return jnp.stack([x, y], axis=-1)


def next_subgoal_index(subgoals, index, robot_xy, threshold_m):
    """Index of the sub-goal to track after the robot reached ``robot_xy``.

    Every sub-goal at or after ``index`` that lies within ``threshold_m`` of the robot counts
    as reached; the result is one past the furthest reached one, capped at the goal (M-1).
    Monotone (never goes back), so the robot cannot stagnate around a sub-goal.

    Args:
      subgoals: (M, 2) [m] (traced).
      index: int scalar, current sub-goal (traced).
      robot_xy: (2,) robot position [m] (traced).
      threshold_m: scalar switching distance [m] (traced).

    Returns:
      int32 scalar next index. Jit-able, no Python control flow on traced values.
    """
    count = subgoals.shape[0]
    order = jnp.arange(count)
    near = jnp.linalg.norm(subgoals - robot_xy, axis=-1) <= threshold_m
    reached = near & (order >= index)
    furthest = jnp.max(jnp.where(reached, order, -1))
    advanced = jnp.where(furthest >= 0, furthest + 1, index)
    return jnp.minimum(advanced, count - 1).astype(jnp.int32)


def current_subgoal(subgoals, index) -> jax.Array:
    """The (2,) sub-goal at ``index`` (clamped to the goal)."""
    return subgoals[jnp.clip(index, 0, subgoals.shape[0] - 1)]
