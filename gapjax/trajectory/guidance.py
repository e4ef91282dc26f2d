"""Segmented guidance control points for the local planner (Sec 2.2.2).

The paper sets "virtual endpoints" along the global trajectory for the DWA and switches to the
next one once the robot is within a threshold of the current one, so the robot does not
wander around a point it cannot reach exactly. Two placements:

* `guidance_subgoals` / `equal_arc_subgoals`: ``num_subgoals`` points at equal arc length
  (the last one is the goal);
* `clear_subgoals`: one point about every ``spacing_m`` metres, each moved along the reference
  to the nearest point with the required clearance (so that a sub-goal never sits on an
  obstacle corner), the goal last.

Both work on a reference polyline of fixed size (`resample_polyline`). `next_subgoal_index`
advances the index past every sub-goal within the threshold and past every sub-goal the
robot's progress along the reference (`path_progress`) has passed, so a sub-goal is never
behind the robot. `visible_subgoal` picks the sub-goal a step steers to: the furthest of the
next ones within a lookahead that the robot sees through free space (a sub-goal a metre
ahead caps the speed: the DWA's heading term scores the direction from an arc's end to the
sub-goal, and an arc that overshoots it scores badly). Everything here is jit-able and meant
for a `lax.scan` rollout.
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
    return equal_arc_subgoals(pos, arc, config.num_subgoals)[0]


def equal_arc_subgoals(path_xy, arc_m, count: int):
    """(count, 2) points at arc lengths L/count, 2L/count, ..., L of the polyline
    ``path_xy`` (S, 2) with cumulative arc lengths ``arc_m`` (S,), and those arc lengths."""
    targets = arc_m[-1] * jnp.arange(1, count + 1, dtype=arc_m.dtype) / count
    x = jnp.interp(targets, arc_m, path_xy[:, 0])
    y = jnp.interp(targets, arc_m, path_xy[:, 1])
    return jnp.stack([x, y], axis=-1), targets


def resample_polyline(points_xy, count, num_points: int):
    """The polyline through the first ``count`` of ``points_xy`` (P, 2), resampled at
    ``num_points`` (static) equal arc-length steps: ((num_points, 2) points, (num_points,)
    cumulative arc lengths [m]). A single point gives ``num_points`` copies of it."""
    order = jnp.arange(points_xy.shape[0])
    last = points_xy[jnp.clip(count - 1, 0, points_xy.shape[0] - 1)]
    points = jnp.where((order < count)[:, None], points_xy, last)
    steps = jnp.linalg.norm(jnp.diff(points, axis=0), axis=-1)
    arc = jnp.concatenate([jnp.zeros((1,), steps.dtype), jnp.cumsum(steps)])
    targets = jnp.linspace(0.0, arc[-1], num_points, dtype=arc.dtype)
    # np.interp on the cumulative lengths; a zero-length step repeats a point, harmlessly
    piece = jnp.clip(jnp.searchsorted(arc, targets, side="right") - 1, 0, len(arc) - 2)
    span = arc[piece + 1] - arc[piece]
    frac = jnp.where(span > 0, (targets - arc[piece]) / jnp.where(span > 0, span, 1.0), 0.0)
    xy = points[piece] + frac[:, None] * (points[piece + 1] - points[piece])
    return xy, targets


def clear_subgoals(path_xy, arc_m, clearance_m, spacing_m, required_m, capacity: int):
    """Sub-goals about every ``spacing_m`` along a resampled reference, moved into clearance.

    The nominal sub-goals lie at arc lengths s, 2s, ... (s = ``spacing_m``, widened to
    L / capacity when the path is too long for ``capacity`` of them); each moves to the
    reference point within s/2 of arc that is nearest to it among those whose clearance is at
    least ``required_m`` (the clearest point of that window when none is). The last one is the
    goal.

    Args:
      path_xy: (S, 2) reference points [m]; arc_m: (S,) their arc lengths (increasing).
      clearance_m: (S,) clearance of each reference point [m].
      spacing_m: scalar [m] (traced).
      required_m: scalar [m] (traced).
      capacity: static number of sub-goal slots C.

    Returns:
      ((C, 2) sub-goals, (C,) their arc lengths, int32 count); slots from ``count`` on hold
      the goal.
    """
    total = arc_m[-1]
    spacing = jnp.maximum(jnp.maximum(spacing_m, total / capacity), 1e-9)
    count = jnp.clip(jnp.ceil(total / spacing), 1, capacity).astype(jnp.int32)
    slot = jnp.arange(1, capacity + 1, dtype=arc_m.dtype)
    nominal = jnp.minimum(slot * spacing, total)
    offset = jnp.abs(arc_m[None, :] - nominal[:, None])  # (C, S)
    window = offset <= spacing / 2
    clear = window & (clearance_m >= required_m)[None, :]
    fallback = 1e9 * (1.0 + total) - clearance_m[None, :]  # ranks after every clear point
    key = jnp.where(clear, offset, jnp.where(window, fallback, jnp.inf))
    pick = jnp.argmin(key, axis=1)
    is_goal = jnp.arange(capacity) >= count - 1
    xy = jnp.where(is_goal[:, None], path_xy[-1], path_xy[pick])
    return xy, jnp.where(is_goal, total, arc_m[pick]), count


def path_progress(path_xy, arc_m, robot_xy, previous_m, window_m):
    """Arc length [m] of the reference point nearest the robot among those at most
    ``window_m`` ahead of ``previous_m``; never less than ``previous_m`` (monotone)."""
    ahead = (arc_m >= previous_m) & (arc_m <= previous_m + window_m)
    distance = jnp.linalg.norm(path_xy - robot_xy, axis=-1)
    nearest = jnp.argmin(jnp.where(ahead, distance, jnp.inf))
    return jnp.maximum(previous_m, jnp.where(jnp.any(ahead), arc_m[nearest], previous_m))


def distance_to_polyline(path_xy, xy):
    """Distance [m] from ``xy`` (2,) to the polyline ``path_xy`` (S, 2) (its segments)."""
    start, end = path_xy[:-1], path_xy[1:]
    along = end - start
    length2 = jnp.sum(along**2, axis=-1)
    safe = jnp.where(length2 > 0, length2, 1.0)
    frac = jnp.clip(jnp.sum((xy - start) * along, axis=-1) / safe, 0.0, 1.0)
    gap = xy - (start + frac[:, None] * along)
    squared = jnp.min(jnp.sum(gap**2, axis=-1))
    return jnp.sqrt(jnp.maximum(squared, 1e-30))


def next_subgoal_index(
    subgoals, index, robot_xy, threshold_m, count=None, subgoal_arc_m=None, progress_m=None
):
    """Index of the sub-goal to track after the robot reached ``robot_xy``.

    Every sub-goal at or after ``index`` that lies within ``threshold_m`` of the robot counts
    as reached, and so does every one whose arc length is at most the robot's progress along
    the reference (when ``subgoal_arc_m`` and ``progress_m`` are given: it is behind the
    robot); the result is one past the furthest reached one, capped at the goal (slot
    ``count - 1``; ``count`` defaults to M). Monotone (never goes back), so the robot cannot
    stagnate around a sub-goal.

    Args:
      subgoals: (M, 2) [m] (traced).
      index: int scalar, current sub-goal (traced).
      robot_xy: (2,) robot position [m] (traced).
      threshold_m: scalar switching distance [m] (traced).
      count: int scalar, sub-goals in use (traced); None = M.
      subgoal_arc_m: (M,) the sub-goals' arc lengths along the reference [m], or None.
      progress_m: the robot's arc length along the reference [m], or None.

    Returns:
      int32 scalar next index. Jit-able, no Python control flow on traced values.
    """
    slots = subgoals.shape[0]
    count = slots if count is None else count
    order = jnp.arange(slots)
    reached = jnp.linalg.norm(subgoals - robot_xy, axis=-1) <= threshold_m
    if subgoal_arc_m is not None:
        reached = reached | (subgoal_arc_m <= progress_m)
    reached = reached & (order >= index) & (order < count)
    furthest = jnp.max(jnp.where(reached, order, -1))
    advanced = jnp.where(furthest >= 0, furthest + 1, index)
    return jnp.minimum(advanced, count - 1).astype(jnp.int32)


def visible_subgoal(
    subgoals, count, index, robot_xy, clearance_of, lookahead_m, required_m, slots, points
):
    """Index of the sub-goal to steer to: the furthest of the ``slots`` sub-goals after
    ``index`` that lies within ``lookahead_m`` of the robot and is seen from it through
    free space, every sub-goal between them being so too; ``index`` itself when the next one
    is not.

    Seen: the straight segment from the robot to it keeps a clearance of ``required_m``,
    checked at ``points`` equally spaced points (ends included). With the points at most
    ``required_m`` apart and a clearance field that changes by at most one metre per metre,
    the whole segment then keeps half of ``required_m``.

    Args:
      subgoals: (M, 2) [m]; count: int scalar, sub-goals in use (the last is the goal);
        index: int scalar, the current sub-goal (traced).
      robot_xy: (2,) robot position [m] (traced).
      clearance_of: function of (..., 2) points [m] -> (...,) their clearance [m].
      lookahead_m: scalar [m].
      required_m: scalar [m].
      slots: static int.
      points: static int.

    Returns:
      int32 scalar, between ``index`` and ``count - 1``. Jit-able.
    """
    ahead = jnp.minimum(index + jnp.arange(1, slots + 1), count - 1)  # (slots,)
    xy = subgoals[ahead]
    frac = jnp.linspace(0.0, 1.0, points, dtype=xy.dtype)[:, None, None]
    segments = robot_xy + frac * (xy - robot_xy)  # (points, slots, 2)
    seen = jnp.all(clearance_of(segments) >= required_m, axis=0)
    near = jnp.linalg.norm(xy - robot_xy, axis=-1) <= lookahead_m
    run = jnp.sum(jnp.cumprod((seen & near).astype(jnp.int32)))  # leading slots that qualify
    return jnp.where(run > 0, ahead[jnp.maximum(run - 1, 0)], index).astype(jnp.int32)


def current_subgoal(subgoals, index) -> jax.Array:
    """The (2,) sub-goal at ``index`` (clamped to the goal)."""
    return subgoals[jnp.clip(index, 0, subgoals.shape[0] - 1)]
