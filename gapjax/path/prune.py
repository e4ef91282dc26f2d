"""Path optimization (Sec 2.1.3): gap-point pruning and the plain line-of-sight baseline.

A grid path from `gapjax.search.plan` is reduced to a few waypoints joined by straight
segments that are free on the (robot-inflated) occupancy grid:

* `prune_path` (the paper): the candidate nodes are {start, gap points on the path, goal}; from
  each kept node the search jumps to the farthest candidate in line of sight (skipping the
  candidates in between), and where no candidate is visible it re-inserts the farthest
  original path node in sight before the next candidate.
* `simplify_line_of_sight` (baseline): the same greedy jump over all path nodes.

Segments are tested with `gapjax.path.sight.line_of_sight`, so any pruned path is
collision-free by construction (its status says COLLISION otherwise, which happens only when
the input path itself is not free on the given grid).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core import validate as check
from gapjax.core.status import Status
from gapjax.path.sight import visible_from


@dataclasses.dataclass(frozen=True)
class PruneConfig:
    """Static pruning settings.

    Attributes:
      capacity: length of the waypoint buffer; None = the input path buffer length.
      sight_chunk: path slots whose lines of sight are checked in one vmapped loop; chunks
        without a node left to check are skipped (`gapjax.path.sight.visible_from`). Results do not
        depend on it.
    """

    capacity: int | None = None
    sight_chunk: int = 64

    def __post_init__(self):
        check.integer(self, "capacity", low=2, optional=True)
        check.integer(self, "sight_chunk", low=1)


class PrunedPath(NamedTuple):
    """Waypoints of a pruned path (fixed shapes, no NaN).

    Attributes:
      status: int32 `Status`: OK, NO_PATH (empty input), PATH_OVERFLOW (more waypoints than
        the buffer holds), COLLISION (a segment is not in line of sight).
      waypoints_ij: (capacity, 2) int32 cells start -> goal, padded with the last waypoint.
      count: int32 number of valid waypoints (0 without a path).
      length: Euclidean length of the polyline [cells]; +inf without a path.
    """

    status: jax.Array
    waypoints_ij: jax.Array
    count: jax.Array
    length: jax.Array


class _Greedy(NamedTuple):
    anchor: jax.Array
    count: jax.Array
    waypoints: jax.Array
    clear: jax.Array


def _last_true(mask) -> jax.Array:
    """Largest index where ``mask`` is True (-1 if none)."""
    idx = jnp.arange(mask.shape[0])
    return jnp.max(jnp.where(mask, idx, -1))


def _next_node(occupied, path_ij, path_len, candidate, anchor, chunk: int):
    """Farthest visible candidate; else the farthest visible node before the next candidate."""
    idx = jnp.arange(path_ij.shape[0])
    after = (idx > anchor) & (idx < path_len)
    seen = visible_from(occupied, path_ij, anchor, after, chunk)
    jump = _last_true(seen & candidate)
    next_candidate = jnp.min(jnp.where(after & candidate, idx, path_len - 1))
    fill = _last_true(seen & (idx <= next_candidate))
    chosen = jnp.where(jump >= 0, jump, jnp.maximum(fill, anchor + 1))
    return chosen, seen[chosen]


def _greedy(occupied, path_ij, path_len, candidate, config: PruneConfig) -> PrunedPath:
    """Shared greedy line-of-sight walk over a grid path with a candidate mask."""
    path_ij = jnp.asarray(path_ij, jnp.int32)
    capacity = _capacity(path_ij, config)
    start = path_ij[0]
    init = _Greedy(
        jnp.int32(0), jnp.int32(1), jnp.broadcast_to(start, (capacity, 2)), jnp.asarray(True)
    )

    def going(state):
        return state.anchor < path_len - 1

    def jump(state):
        chosen, clear = _next_node(
            occupied, path_ij, path_len, candidate, state.anchor, config.sight_chunk
        )
        waypoints = state.waypoints.at[state.count].set(path_ij[chosen], mode="drop")
        return _Greedy(chosen.astype(jnp.int32), state.count + 1, waypoints, state.clear & clear)

    out = jax.lax.while_loop(going, jump, init)
    kept = jnp.minimum(out.count, capacity)
    waypoints = _pad_with_last(out.waypoints, kept)
    length = polyline_length(waypoints, kept)
    status = jnp.where(out.count > capacity, Status.PATH_OVERFLOW, Status.OK)
    status = jnp.where(out.clear, status, Status.COLLISION)
    has_path = path_len > 0
    return PrunedPath(
        status=jnp.where(has_path, status, Status.NO_PATH).astype(jnp.int32),
        waypoints_ij=waypoints,
        count=jnp.where(has_path, kept, 0).astype(jnp.int32),
        length=jnp.where(has_path, length, jnp.inf),
    )


def _pad_with_last(points, count):
    idx = jnp.minimum(jnp.arange(points.shape[0]), jnp.maximum(count - 1, 0))
    return points[idx]


def polyline_length(points_ij, count) -> jax.Array:
    """Euclidean length [cells] of the first ``count`` points of a (N, 2) polyline."""
    steps = jnp.diff(points_ij.astype(jnp.result_type(float)), axis=0)
    valid = jnp.arange(1, points_ij.shape[0]) < count
    return jnp.sum(jnp.where(valid, jnp.linalg.norm(steps, axis=-1), 0.0))


def _capacity(path_ij, config: PruneConfig) -> int:
    return config.capacity or path_ij.shape[0]


@functools.partial(jax.jit, static_argnames=("config",))
def simplify_line_of_sight(occupied, path_ij, path_len, config: PruneConfig = PruneConfig()):
    """Baseline: greedy farthest-in-sight jumps over all path nodes.

    Args:
      occupied: (H, W) bool grid to check segments on (usually robot-inflated).
      path_ij: (P, 2) int path cells start -> goal (a `PlanResult.path_ij`), traced.
      path_len: int number of valid cells, traced.
      config: `PruneConfig` (static).

    Returns:
      `PrunedPath`.
    """
    path_ij = jnp.asarray(path_ij, jnp.int32)
    candidate = jnp.arange(path_ij.shape[0]) < path_len
    return _greedy(jnp.asarray(occupied, bool), path_ij, path_len, candidate, config)


def gap_points(path_ij, path_len, gap_mask) -> jax.Array:
    """(P,) bool candidate mask of Sec 2.1.3: start, path cells on gap cells, goal."""
    idx = jnp.arange(path_ij.shape[0])
    on_gap = jnp.asarray(gap_mask, bool)[path_ij[:, 0], path_ij[:, 1]]
    return (idx < path_len) & (on_gap | (idx == 0) | (idx == path_len - 1))


@functools.partial(jax.jit, static_argnames=("config",))
def prune_path(
    occupied_inflated, path_ij, path_len, gap_mask, config: PruneConfig = PruneConfig()
) -> PrunedPath:
    """Gap-point path optimization (Sec 2.1.3).

    Args:
      occupied_inflated: (H, W) bool robot-inflated grid (segments are checked on it).
      path_ij: (P, 2) int path cells start -> goal, traced.
      path_len: int number of valid cells, traced.
      gap_mask: (H, W) bool gap cells (`GapGuide.gap_mask`), traced.
      config: `PruneConfig` (static).

    Returns:
      `PrunedPath` whose waypoints are start, some gap points, re-inserted path nodes where
      no later candidate is in sight, and the goal.
    """
    path_ij = jnp.asarray(path_ij, jnp.int32)
    candidate = gap_points(path_ij, path_len, gap_mask)
    return _greedy(jnp.asarray(occupied_inflated, bool), path_ij, path_len, candidate, config)
