"""Path optimization (Sec 2.1.3): gap-point pruning and the plain line-of-sight baseline.

A grid path from `gapjax.search.plan` is reduced to a few waypoints joined by straight
segments that are free on the (robot-inflated) occupancy grid:

* `prune_path` (the paper): the candidate nodes are {start, gap points on the path, goal}.
  The gap points are either every path node on a gap cell (``gap_points="cells"``) or one
  node per gap crossing, moved to the middle of the crossing's narrowest run
  (``gap_points="middle"``: the paper's "middle point" of a gap). From each kept node the
  walk goes to the farthest candidate in line of sight (``walk="farthest"``, skipping the
  candidates between) or to the next candidate (``walk="neighbours"``, the paper's check of
  neighbouring nodes); where that candidate is not in sight it re-inserts the farthest
  original path node in sight before it.
* `simplify_line_of_sight` (baseline): the farthest-in-sight walk over all path nodes.

Segments are tested with `gapjax.path.sight.line_of_sight` on the inflated grid and, with
``keep_clearance``, also by their exact distance to the obstacle squares, so any pruned path
is collision-free by construction (its status says COLLISION otherwise, which happens only
when the input path itself is not free on the given grid).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import validate as check
from gapjax.core.gather import segment_op
from gapjax.core.grid_ops import SQRT2
from gapjax.core.status import Status
from gapjax.maps.clearance import segment_keeps
from gapjax.path.sight import line_of_sight, visible_from

GAP_POINTS = ("cells", "middle")
# slack [cells] of the reach test on shortest paths (`_along`): the relaxation engines' int32
# cost keys leave a path up to about 1e-4 cells longer than the optimum
ALONG_TOLERANCE = 1e-2
WALKS = ("farthest", "neighbours")


@dataclasses.dataclass(frozen=True)
class PruneConfig:
    """Static pruning settings.

    Attributes:
      capacity: length of the waypoint buffer; None = the input path buffer length.
      sight_chunk: path slots whose lines of sight are checked in one vmapped loop; chunks
        without a node left to check are skipped (`gapjax.path.sight.visible_from`). Results do not
        depend on it.
      gap_points: the gap points of `prune_path`: ``"cells"`` (every path node on a gap cell)
        or ``"middle"`` (one per gap crossing, moved to the middle of the crossing's narrowest
        run; `crossing_points`; the moved nodes can make the polyline longer than the grid
        path).
      walk: how `prune_path` goes from candidate to candidate: ``"farthest"`` (jump to the
        farthest candidate in sight, skipping the ones between) or ``"neighbours"`` (the
        paper's check of neighbouring nodes: keep every candidate, join consecutive ones
        straight where in sight).
      smooth: after the walk, one more farthest-in-sight walk over the kept waypoints
        themselves (a waypoint goes when its neighbours see each other), as
        `simplify_line_of_sight` does over the grid path.
      keep_clearance: robot radius [cells]: a segment counts as in sight only if every point
        of it also lies at least this plus ``sight_slack`` from every obstacle cell's square
        of the un-inflated grid (`gapjax.maps.clearance.segment_keeps`; needs
        ``obstacles``); None: the inflated grid's cells alone decide. Static; `shared_radius`
        splits it into a static bound and the exact radius, traced (one program for the
        radii of one measuring window, ``ceil(keep_clearance + sight_slack)`` cells).
      sight_window: each jump looks at the next ``sight_window`` path nodes only (their
        lines of sight, one window of the buffer), so a walk over a path of P nodes costs
        O(P * sight_window) rays, not O(P^2); a node farther along the path, even in
        sight, is reached by more jumps. None (the default): every node after the anchor.
        The whole-path replans of overflowing queries set it to the default path buffer
        (`gapjax.episode.global_half.replan_overflows`).
      sight_slack: with ``keep_clearance``, the clearance beyond it [cells] that a slanted
        segment longer than one grid step needs: the trajectory's axis-aligned corridor boxes
        around a slanted segment that keeps the radius by nothing cannot keep it
        (docs/decisions.md, "Exact disc inflation"). A step between neighbours free on the
        exactly inflated grid (`gapjax.maps.inflate`) and a segment along a row or column
        need none.
    """

    capacity: int | None = None
    sight_chunk: int = 64
    gap_points: str = "cells"
    walk: str = "farthest"
    smooth: bool = True
    keep_clearance: float | None = None
    sight_slack: float = 0.25
    sight_window: int | None = None

    def __post_init__(self):
        check.integer(self, "capacity", low=2, optional=True)
        check.integer(self, "sight_chunk", low=1)
        check.integer(self, "sight_window", low=2, optional=True)
        check.one_of(self, "gap_points", GAP_POINTS)
        check.one_of(self, "walk", WALKS)
        if self.keep_clearance is not None:
            check.number(self, "keep_clearance", low=0)
        check.number(self, "sight_slack", low=0)


def with_clearance(config: PruneConfig, radius_cells: float) -> PruneConfig:
    """``config`` with ``keep_clearance = radius_cells`` unless it sets one already (and
    unchanged for a point robot, ``radius_cells`` 0: cell sight then keeps a clearance > 0)."""
    if config.keep_clearance is not None or not radius_cells > 0:
        return config
    return dataclasses.replace(config, keep_clearance=float(radius_cells))


class GapCrossings(NamedTuple):
    """The gap-map fields that gap-middle pruning reads (names as `gapjax.gaps.GapMap`).

    Attributes:
      region_label: (H, W) int32 gap region of each cell, -1 off-region.
      gap_width: (H, W) float width of each gap cell's narrowest run [cells].
      gap_middle_offset: (H, W, 2) float (d_row, d_col) from each gap cell to that run's
        middle [cells].
    """

    region_label: jax.Array
    gap_width: jax.Array
    gap_middle_offset: jax.Array

    @classmethod
    def from_gapmap(cls, gap_map) -> GapCrossings:
        """Takes the fields of a `gapjax.gaps.GapMap` (or any object with them)."""
        return cls(*(getattr(gap_map, name) for name in cls._fields))


def shared_radius(config: PruneConfig) -> tuple[PruneConfig, np.ndarray | None]:
    """(``config`` with ``keep_clearance`` raised to the largest radius its measuring window
    holds, the exact ``keep_clearance`` as an array, or None without one): pass the first
    as the static config and the second as ``keep_radius`` (traced), and every radius with
    the same window, ``ceil(keep_clearance + sight_slack)`` cells, runs one program (robots
    of other radii, maps of other resolutions). The same waypoints as ``config`` alone."""
    if config.keep_clearance is None:
        return config, None
    bound = _reach(config) - config.sight_slack
    return dataclasses.replace(config, keep_clearance=bound), np.asarray(config.keep_clearance)


def _reach(config: PruneConfig) -> int:
    """The window [cells] of the clearance tests: every square within the radius plus the
    slack of a segment piece."""
    return math.ceil(config.keep_clearance + config.sight_slack)


class _Sight(NamedTuple):
    """What decides whether a segment is free: the inflated grid's cells, and optionally the
    continuous clearance (radius [cells], traced) to the un-inflated grid's squares within
    ``reach`` cells (static)."""

    inflated: jax.Array
    obstacles: jax.Array | None
    radius: jax.Array | float | None
    slack: float = 0.0
    reach: int = 0

    def keeps(self, a_ij, b_ij) -> jax.Array:
        """Whether the segment a -> b keeps the radius, plus the slack unless it is one grid
        step or runs along a row or column (True without a radius)."""
        if self.radius is None:
            return jnp.asarray(True)
        delta = jnp.abs(jnp.asarray(b_ij) - jnp.asarray(a_ij))
        exempt = (jnp.max(delta) <= 1) | (jnp.min(delta) == 0)  # one step, or along an axis
        return jax.lax.cond(
            exempt,
            lambda: segment_keeps(self.obstacles, a_ij, b_ij, self.radius, self.reach),
            lambda: segment_keeps(self.obstacles, a_ij, b_ij, self.radius + self.slack, self.reach),
        )


def _sight(occupied, obstacles, config: PruneConfig, keep_radius=None) -> _Sight:
    """The segment test of ``config``; ``keep_radius`` (traced, at most
    ``config.keep_clearance``) replaces the radius, as `shared_radius` splits it."""
    occupied = jnp.asarray(occupied, bool)
    if config.keep_clearance is None:
        return _Sight(occupied, None, None)
    if obstacles is None:
        raise ValueError("PruneConfig.keep_clearance needs the un-inflated grid (obstacles=...)")
    radius = config.keep_clearance if keep_radius is None else keep_radius
    obstacles = jnp.asarray(obstacles, bool)
    return _Sight(occupied, obstacles, radius, float(config.sight_slack), _reach(config))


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


def _last_keeping(sight: _Sight, path_ij, anchor, mask) -> jax.Array:
    """Largest index where ``mask`` is True and whose segment from ``anchor`` keeps the
    clearance (-1 if none): the nodes are tried farthest first, one exact test each."""
    if sight.radius is None:
        return _last_true(mask)
    origin = path_ij[anchor]
    idx = jnp.arange(path_ij.shape[0])

    def too_close(j):
        return (j >= 0) & ~sight.keeps(origin, path_ij[jnp.maximum(j, 0)])

    def back_off(j):
        return _last_true(mask & (idx < j))

    return jax.lax.while_loop(too_close, back_off, _last_true(mask))


def _next_node(sight: _Sight, path_ij, path_len, candidate, along, anchor, config: PruneConfig):
    """The next waypoint after ``anchor`` and whether the segment to it is free.

    "farthest": the farthest candidate in sight; "neighbours": the next candidate if in
    sight. Otherwise the farthest node in sight before the next candidate. With
    ``config.sight_window`` the nodes looked at are the window of that many slots from the
    anchor on (the buffer's last slots when it runs past them). ``along``: `_along` of the
    path."""
    slots = path_ij.shape[0]
    if config.sight_window is None or config.sight_window >= slots:
        return _next_node_in(sight, path_ij, path_len, candidate, along, anchor, config)
    start = jnp.clip(anchor, 0, slots - config.sight_window).astype(jnp.int32)
    size = (config.sight_window,)
    window_ij = jax.lax.dynamic_slice(path_ij, (start, jnp.int32(0)), (config.sight_window, 2))
    window_candidate = jax.lax.dynamic_slice(candidate, (start,), size)
    window_along = jax.lax.dynamic_slice(along, (start, jnp.int32(0)), (config.sight_window, 2))
    chosen, clear = _next_node_in(
        sight, window_ij, path_len - start, window_candidate, window_along, anchor - start, config
    )
    return chosen + start, clear


def _next_node_in(sight, path_ij, path_len, candidate, along, anchor, config: PruneConfig):
    """`_next_node` over ``path_ij``: the whole buffer, or a window of it (``anchor`` and
    ``path_len`` then count from the window's first slot, and so does the chosen slot).

    Rays go only to the nodes the walk can choose: the candidates (the farthest walk) and
    the nodes up to the next candidate, and of them only those within reach (`_along`)."""
    idx = jnp.arange(path_ij.shape[0])
    after = (idx > anchor) & (idx < path_len)
    next_candidate = jnp.min(jnp.where(after & candidate, idx, path_len - 1))
    choosable = idx <= next_candidate
    if config.walk == "farthest":
        choosable = choosable | candidate
    manhattan = jnp.sum(jnp.abs(path_ij - path_ij[anchor]), axis=-1)
    moves = (along - along[anchor]).astype(jnp.result_type(float))
    within_reach = moves[:, 0] + SQRT2 * moves[:, 1] <= manhattan + ALONG_TOLERANCE
    rays = after & choosable & within_reach
    seen = visible_from(sight.inflated, path_ij, anchor, rays, config.sight_chunk)
    if config.walk == "farthest":
        jump = _last_keeping(sight, path_ij, anchor, seen & candidate)
    else:
        jump = _last_keeping(sight, path_ij, anchor, seen & (idx == next_candidate))
    fill = _last_keeping(sight, path_ij, anchor, seen & (idx <= next_candidate))
    chosen = jnp.where(jump >= 0, jump, jnp.maximum(fill, anchor + 1))
    clear = seen[chosen] & sight.keeps(path_ij[anchor], path_ij[chosen])
    return chosen, clear


def _along(path_ij, shortest) -> jax.Array:
    """(P, 2) int32 each node's (cardinal, diagonal) moves along the grid path from its first
    node where ``shortest`` (traced bool: the path is a shortest grid path), else zeros.

    A segment that `line_of_sight` passes has a grid path within the cells it touches no
    longer than the Manhattan distance of its ends (a cardinal move per row or column
    boundary crossed, or a diagonal at a free corner), so on a shortest path a node farther
    along than that from the anchor is out of sight (`_next_node_in` casts no ray to it).
    Zeros leave every node within reach. Integer counts keep the test exact on long paths."""
    steps = jnp.sum(jnp.abs(jnp.diff(path_ij, axis=0)), axis=-1)  # 1 cardinal, 2 diagonal
    moves = jnp.stack([steps == 1, steps == 2], axis=-1).astype(jnp.int32)
    along = jnp.concatenate([jnp.zeros((1, 2), jnp.int32), jnp.cumsum(moves, axis=0)])
    return jnp.where(shortest, along, 0)


def _greedy(
    sight: _Sight, path_ij, path_len, candidate, config: PruneConfig, shortest=False
) -> PrunedPath:
    """Shared greedy line-of-sight walk over a grid path with a candidate mask; ``shortest``
    as in `_along`."""
    path_ij = jnp.asarray(path_ij, jnp.int32)
    along = _along(path_ij, shortest)
    capacity = _capacity(path_ij, config)
    start = path_ij[0]
    init = _Greedy(
        jnp.int32(0), jnp.int32(1), jnp.broadcast_to(start, (capacity, 2)), jnp.asarray(True)
    )

    def going(state):
        return state.anchor < path_len - 1

    def jump(state):
        chosen, clear = _next_node(sight, path_ij, path_len, candidate, along, state.anchor, config)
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
def simplify_line_of_sight(
    occupied,
    path_ij,
    path_len,
    config: PruneConfig = PruneConfig(),
    obstacles=None,
    shortest=False,
    keep_radius=None,
):
    """Baseline: greedy farthest-in-sight jumps over all path nodes.

    Args:
      occupied: (H, W) bool grid to check segments on (usually robot-inflated).
      path_ij: (P, 2) int path cells start -> goal (a `PlanResult.path_ij`), traced.
      path_len: int number of valid cells, traced.
      config: `PruneConfig` (static; its gap settings do not apply).
      obstacles: (H, W) bool un-inflated grid, for ``config.keep_clearance``.
      shortest: bool (traced): the path is a shortest grid path on ``occupied``
        (the exact classical search's). Then no ray is cast to a node farther along the path
        from the anchor than their Manhattan distance (it cannot be in sight): the same
        waypoints for far fewer rays on winding paths (`_along`). False checks every node.
      keep_radius: the radius [cells] the segments keep in place of
        ``config.keep_clearance`` (traced, at most it; `shared_radius`), or None.

    Returns:
      `PrunedPath`.
    """
    path_ij = jnp.asarray(path_ij, jnp.int32)
    candidate = jnp.arange(path_ij.shape[0]) < path_len
    sight = _sight(occupied, obstacles, config, keep_radius)
    walk = dataclasses.replace(config, walk="farthest")
    return _greedy(sight, path_ij, path_len, candidate, walk, shortest)


def gap_points(path_ij, path_len, gap_mask) -> jax.Array:
    """(P,) bool candidate mask of Sec 2.1.3: start, path cells on gap cells, goal."""
    idx = jnp.arange(path_ij.shape[0])
    on_gap = jnp.asarray(gap_mask, bool)[path_ij[:, 0], path_ij[:, 1]]
    return (idx < path_len) & (on_gap | (idx == 0) | (idx == path_len - 1))


def _crossing_picks(path_ij, path_len, crossings: GapCrossings) -> jax.Array:
    """(P,) bool: per crossing (a maximal run of path nodes in one gap region), the node on
    its narrowest cell nearest the crossing's middle (ties: the earlier node)."""
    slots = path_ij.shape[0]
    idx = jnp.arange(slots, dtype=jnp.int32)
    rows, cols = path_ij[:, 0], path_ij[:, 1]
    label = jnp.where(idx < path_len, jnp.asarray(crossings.region_label)[rows, cols], -1)
    begins = (label >= 0) & (label != jnp.concatenate([jnp.full(1, -1), label[:-1]]))
    crossing = jnp.where(label >= 0, jnp.cumsum(begins) - 1, slots)  # slots: no crossing
    first = segment_op("min", slots)(idx, crossing)
    last = -segment_op("min", slots)(-idx, crossing)
    width = jnp.asarray(crossings.gap_width)[rows, cols]
    narrowest = segment_op("min", slots)(jnp.where(label >= 0, width, jnp.inf), crossing)
    safe = jnp.minimum(crossing, slots - 1)
    at_narrowest = (label >= 0) & (width == narrowest[safe])
    off_middle = jnp.where(at_narrowest, jnp.abs(2 * idx - first[safe] - last[safe]), 2 * slots)
    central = at_narrowest & (off_middle == segment_op("min", slots)(off_middle, crossing)[safe])
    earliest = segment_op("min", slots)(jnp.where(central, idx, slots), crossing)
    return central & (idx == earliest[safe])


def crossing_points(sight: _Sight, path_ij, path_len, crossings: GapCrossings):
    """Gap-middle candidates: (path (P, 2) with each crossing's node moved to the middle of
    its narrowest run, (P,) bool candidate mask: start, one node per crossing, goal).

    A node moves only when the middle cell (rounded half up) is inside the grid, free, and
    in sight of the path nodes before and after it, so consecutive path nodes stay in sight
    of each other; the start and goal never move."""
    path_ij = jnp.asarray(path_ij, jnp.int32)
    slots = path_ij.shape[0]
    idx = jnp.arange(slots)
    picks = _crossing_picks(path_ij, path_len, crossings)
    offset = jnp.asarray(crossings.gap_middle_offset)[path_ij[:, 0], path_ij[:, 1]]
    moved = path_ij + jnp.floor(offset + 0.5).astype(jnp.int32)
    height, width = sight.inflated.shape
    inside = jnp.all((moved >= 0) & (moved < jnp.array([height, width])), axis=-1)
    moved = jnp.where(inside[:, None], moved, path_ij)
    before = path_ij[jnp.maximum(idx - 1, 0)]
    after = path_ij[jnp.minimum(idx + 1, jnp.maximum(path_len - 1, 0))]

    def joins(node, prev, nxt):
        free = ~sight.inflated[node[0], node[1]]
        seen = line_of_sight(sight.inflated, prev, node) & line_of_sight(sight.inflated, node, nxt)
        return free & seen & sight.keeps(prev, node) & sight.keeps(node, nxt)

    interior = (idx > 0) & (idx < path_len - 1)
    move = picks & interior & inside & jax.vmap(joins)(moved, before, after)
    path_ij = jnp.where(move[:, None], moved, path_ij)
    ends = (idx == 0) | (idx == path_len - 1)
    return path_ij, (idx < path_len) & (picks | ends)


@functools.partial(jax.jit, static_argnames=("config",))
def prune_path(
    occupied_inflated,
    path_ij,
    path_len,
    gap_mask,
    config: PruneConfig = PruneConfig(),
    crossings: GapCrossings | None = None,
    obstacles=None,
    keep_radius=None,
) -> PrunedPath:
    """Gap-point path optimization (Sec 2.1.3).

    Args:
      occupied_inflated: (H, W) bool robot-inflated grid (segments are checked on it).
      path_ij: (P, 2) int path cells start -> goal, traced.
      path_len: int number of valid cells, traced.
      gap_mask: (H, W) bool gap cells (`GapGuide.gap_mask`), traced.
      config: `PruneConfig` (static): which gap points, which walk, which clearance.
      crossings: `GapCrossings` of the grid, needed for ``gap_points="middle"``.
      obstacles: (H, W) bool un-inflated grid, needed for ``config.keep_clearance``.
      keep_radius: the radius [cells] the segments keep in place of
        ``config.keep_clearance`` (traced, at most it; `shared_radius`), or None.

    Returns:
      `PrunedPath` whose waypoints are start, some gap points, re-inserted path nodes where
      no later candidate is in sight, and the goal; with ``config.smooth``, only those of
      them whose neighbours do not see each other.
    """
    path_ij = jnp.asarray(path_ij, jnp.int32)
    sight = _sight(occupied_inflated, obstacles, config, keep_radius)
    if config.gap_points == "middle":
        if crossings is None:
            raise ValueError('PruneConfig(gap_points="middle") needs crossings=GapCrossings(...)')
        path_ij, candidate = crossing_points(sight, path_ij, path_len, crossings)
    else:
        candidate = gap_points(path_ij, path_len, gap_mask)
    pruned = _greedy(sight, path_ij, path_len, candidate, config)
    if not config.smooth:
        return pruned
    waypoints = _pad_to(pruned.waypoints_ij, path_ij.shape[0])
    every = jnp.arange(waypoints.shape[0]) < pruned.count
    smooth = _greedy(
        sight, waypoints, pruned.count, every, dataclasses.replace(config, walk="farthest")
    )
    return smooth._replace(
        status=jnp.where(pruned.status == Status.OK, smooth.status, pruned.status)
    )


def _pad_to(points, length: int):
    """(length, 2) ``points`` cut or padded with the last row."""
    if points.shape[0] >= length:
        return points[:length]
    return jnp.concatenate([points, jnp.broadcast_to(points[-1], (length - points.shape[0], 2))])
