"""The gap route: a lower bound on the cost to go that knows which gaps a path must pass.

The free cells outside the gap regions fall into "rooms" (8-connected components). A path
leaving a room enters a gap region next to it, so from a cell whose room is not the goal's
the cost is at least the cheapest route over the small graph of gap regions (`RoomGraph`).
`gap_route_bound` is admissible for any gap map; the gap mode stretches Eq 1-3's heuristic
by its ratio to the grid metric (`AStarWeights.gap_route`).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core.components import label_components
from gapjax.core.grid_ops import DIRECTIONS, cell_coordinates, dilate, grid_metric, shift
from gapjax.search.config import AStarConfig, GapGuide
from gapjax.search.landmarks import landmark_cells, landmark_keys

# (cell, region) pairs the route bound computes at once (`_best_route`): rows of the grid
# times all region slots; 2**20 was the fastest or within 5% of it among 2**18-2**22
ROUTE_BLOCK_CELLS = 2**20
# up to this many used region slots the route bound's plane and `gap_rooms`' graph go one
# region at a time, above it all slots at once
ROUTE_LOOP_MAX_REGIONS = 8
# the rooms next to a gap region that `gap_rooms` pairs up by one small matmul; a map with
# more takes the matmul over every room row (exact, slower)
ROOM_ROWS = 1024


def used_slots(valid: jax.Array) -> jax.Array:
    """Number of leading region slots to visit: one past the last valid slot (traced).

    Loops over regions stop there instead of running all K slots (`gapjax.gaps` fills the
    valid slots first, so on a map with 3 regions and K = 64 the loops run 3 times).
    """
    return jnp.max(jnp.where(valid, jnp.arange(1, valid.shape[0] + 1), 0)).astype(jnp.int32)


class RoomGraph(NamedTuple):
    """The goal-independent part of `gap_route_bound` for one grid and guide (`gap_rooms`).

    Compute it once per map and pass it to `plan` (``rooms=``) for every query on that map.

    Attributes:
      room: (H, W) int32 room (8-connected component of the free cells outside the gap
        regions), H*W where none (obstacles, gap cells).
      region: (H, W) int32 valid gap region, K where none.
      touches: (H*W + 1, K) bool, room r lies next to gap region k (last row: no room).
      links: (K, K) bool, regions k and j touch or share a room.
      box: (K, 4) float bounding box of each region's cells: first and last row, first and
        last column (an empty slot: an inverted box, never used).
      landmark_keys: (L, H, W) int32 grid distance keys from each landmark
        (`gapjax.search.landmarks`), or None when ``AStarConfig.landmarks`` is 0.
      landmark_valid: (L,) bool, or None.
    """

    room: jax.Array
    region: jax.Array
    touches: jax.Array
    links: jax.Array
    box: jax.Array
    landmark_keys: jax.Array | None = None
    landmark_valid: jax.Array | None = None


def _grid_metric_of(config: AStarConfig):
    def metric(delta):
        return grid_metric(delta[..., 0], delta[..., 1], config.connectivity)

    return metric


def _region_boxes(region, n_slots: int, dtype) -> jax.Array:
    """(K, 4) first row, last row, first column, last column of each region's cells."""
    rows, cols = jnp.indices(region.shape)
    ids = region.ravel()
    big = region.shape[0] + region.shape[1]

    def low(x):
        return jax.ops.segment_min(x.ravel(), ids, n_slots + 1)[:n_slots]

    first_row, first_col = low(rows), low(cols)
    last_row, last_col = -low(-rows), -low(-cols)
    box = jnp.stack([first_row, last_row, first_col, last_col], axis=-1)
    return jnp.clip(box, -big, big).astype(dtype)


def _box_gaps(a, b) -> jax.Array:
    """(..., 2) per-axis distance between boxes ``a`` and ``b`` (..., 4: first and last row,
    first and last column; broadcast), 0 along an axis where they overlap."""
    d_row = jnp.maximum(jnp.maximum(b[..., 0] - a[..., 1], a[..., 0] - b[..., 1]), 0)
    d_col = jnp.maximum(jnp.maximum(b[..., 2] - a[..., 3], a[..., 2] - b[..., 3]), 0)
    return jnp.stack([d_row, d_col], axis=-1)


def _point_box(cells) -> jax.Array:
    """(..., 4) the box of single (row, col) points ``cells`` (..., 2)."""
    return jnp.stack([cells[..., 0], cells[..., 0], cells[..., 1], cells[..., 1]], axis=-1)


@functools.partial(jax.jit, static_argnames=("config", "dtype"))
def gap_rooms(occupied, guide: GapGuide, config: AStarConfig, dtype) -> RoomGraph:
    """Rooms, their gap regions and the region graph of one grid (`RoomGraph`).

    Args:
      occupied: (H, W) bool, True = obstacle (traced): the grid the search runs on.
      guide: `GapGuide` (traced); region_label and region_valid are used.
      config: `AStarConfig` (static): connectivity picks octile or Manhattan distances.
      dtype: float dtype of ``box``.

    Returns:
      `RoomGraph` (``box`` in ``dtype``). Cost: O(K H W) with K region slots (a loop over
      the used slots), plus one distance plane per landmark when ``config.landmarks > 0``.
    """
    occupied = jnp.asarray(occupied, bool)
    guide = GapGuide(*(None if x is None else jnp.asarray(x) for x in guide))
    n_slots = guide.region_valid.shape[0]
    size = occupied.size
    label = guide.region_label
    in_gap = (label >= 0) & guide.region_valid[jnp.clip(label, 0, n_slots - 1)] & ~occupied
    region = jnp.where(in_gap, label, n_slots).astype(jnp.int32)
    room, _ = label_components(~occupied & ~in_gap, 8)
    room = jnp.where(room >= 0, room, size).astype(jnp.int32)
    valid = guide.region_valid
    graph = (room, region, valid)
    touches, links = jax.lax.cond(
        used_slots(valid) <= ROUTE_LOOP_MAX_REGIONS,
        lambda: _graph_by_region(*graph),
        lambda: _graph_by_scatter(*graph),
    )
    landmarks = (None, None)
    if config.landmarks > 0:
        cells, landmark_valid = landmark_cells(occupied, guide, min(config.landmarks, n_slots))
        landmarks = (landmark_keys(occupied, cells, config), landmark_valid)
    return RoomGraph(
        room, region, touches, links, _region_boxes(region, n_slots, dtype), *landmarks
    )


def _graph_by_region(room, region, valid):
    """(`RoomGraph.touches`, `RoomGraph.links`) by a loop over the used region slots: the
    rooms in each region's 3 x 3 neighbourhood, and the regions next to those rooms or to
    the region itself."""
    n_slots, size = valid.shape[0], room.size

    def visit(k, carry):
        touches, links = carry
        members = region == k
        near = jnp.where(dilate(members), room, size)
        rooms_near = jnp.zeros(size + 1, bool).at[near.ravel()].set(True).at[size].set(False)
        touch = (rooms_near[room] | members) & valid[k]
        hits = jax.ops.segment_max(
            dilate(touch).ravel().astype(jnp.int32), region.ravel(), n_slots + 1
        )
        touches = touches.at[:, k].set(rooms_near & valid[k])
        return touches, links.at[k].set((hits[:n_slots] > 0) & valid)

    init = (jnp.zeros((size + 1, n_slots), bool), jnp.zeros((n_slots, n_slots), bool))
    return jax.lax.fori_loop(0, used_slots(valid), visit, init)


def _graph_by_scatter(room, region, valid):
    """`_graph_by_region` for all slots at once: (room, region) and (region, region) pairs
    of neighbouring cells scattered into tables, and the regions sharing a room by a matmul
    of the rooms' rows (`_links`)."""
    n_slots, size = valid.shape[0], room.size
    touches = _neighbours(room, region, size + 1, n_slots + 1)[:, :n_slots].at[size].set(False)
    touches = touches & valid
    return touches, _links(touches, region, valid)


def _neighbours(label_a, label_b, rows: int, cols: int) -> jax.Array:
    """(rows, cols) bool: label a sits in the 3 x 3 neighbourhood of a cell labelled b (the
    pairs of each cell's label b and its 8 neighbours' labels a, one scatter per offset;
    off-grid neighbours count as label ``rows - 1``)."""
    table = jnp.zeros((rows, cols), bool)
    for d_row, d_col in DIRECTIONS:
        near = shift(label_a, d_row, d_col, rows - 1)
        table = table.at[near.ravel(), label_b.ravel()].set(True)
    return table


def _links(touches, region, valid) -> jax.Array:
    """(K, K) bool `RoomGraph.links`: regions k and j (both valid) share a room, or a cell of
    one lies in the 3 x 3 neighbourhood of a cell of the other (or k = j)."""
    n_slots = valid.shape[0]
    adjacent = _neighbours(region, region, n_slots + 1, n_slots + 1)[:n_slots, :n_slots]
    has_cells = jnp.zeros(n_slots + 1, bool).at[region.ravel()].set(True)[:n_slots]
    adjacent = adjacent | jnp.diag(has_cells)
    in_a_room = jnp.any(touches, axis=1)
    rows = jnp.nonzero(in_a_room, size=ROOM_ROWS, fill_value=touches.shape[0] - 1)[0]
    shared = jax.lax.cond(
        jnp.sum(in_a_room) <= ROOM_ROWS,
        lambda: _share_a_room(touches[rows]),
        lambda: _share_a_room(touches),
    )
    return (adjacent | shared) & valid[:, None] & valid[None, :]


def _share_a_room(touches) -> jax.Array:
    """(K, K) bool: some row (room) of ``touches`` holds both regions (a count by matmul)."""
    counts = touches.astype(jnp.float32)
    return (counts.T @ counts) > 0


def _route_costs(rooms: RoomGraph, goal_ij, valid, metric) -> jax.Array:
    """(K,) lower bound on the cost from any cell of each gap region to the goal.

    Graph: gap regions, linked when they touch or share a room; a link costs at least the
    grid metric between the two regions' bounding boxes, the last leg the metric from the
    box to the goal (shortest paths by K Bellman-Ford rounds).
    """
    goal_room = rooms.room[goal_ij[0], goal_ij[1]]
    goal_region = rooms.region[goal_ij[0], goal_ij[1]]
    reaches = (rooms.touches[goal_room] | (jnp.arange(valid.shape[0]) == goal_region)) & valid
    link_cost = jnp.where(
        rooms.links, metric(_box_gaps(rooms.box[:, None], rooms.box[None])), jnp.inf
    )
    last = metric(_box_gaps(_point_box(goal_ij.astype(rooms.box.dtype)), rooms.box))
    cost = jnp.where(reaches, last, jnp.inf)

    def relax(_, cost):
        return jnp.minimum(cost, jnp.min(link_cost + cost[None], axis=-1))

    return jax.lax.fori_loop(0, used_slots(valid), relax, cost)


@functools.partial(jax.jit, static_argnames=("config", "dtype"))
def gap_route_bound(
    occupied,
    goal_ij,
    guide: GapGuide,
    config: AStarConfig,
    dtype,
    rooms: RoomGraph | None = None,
) -> jax.Array:
    """(H, W) lower bound on the cost to the goal that knows which gaps must be passed.

    Rooms are the 8-connected components of the free cells outside the gap regions; a path
    leaving a room enters a gap region touching it. So from a cell whose room is not the
    goal's, the cost is at least ``min_k d(n, region k) + D(k)`` over the regions k touching
    the room (``d``: grid metric to the region's bounding box; ``D``: the same bound from
    region k on, over the graph of gap regions). The relevant gap of a cell is the
    minimizing k. Elsewhere (the goal's room, no route) the bound is the grid metric. Always
    <= the true cost (admissible) for any guide. Cost: O(K H W) with K region slots.

    Args:
      occupied: (H, W) bool, True = obstacle (traced).
      goal_ij: (2,) int goal cell (row, col) (traced).
      guide: `GapGuide` (traced); only region_label and region_valid are used.
      config: `AStarConfig` (static): connectivity picks octile or Manhattan distances.
      dtype: float dtype of the result.
      rooms: `gap_rooms` of (occupied, guide), to share between queries; None computes it.

    Returns:
      (H, W) float bound [cells] (>= the grid metric to the goal). Not differentiable.
    """
    occupied = jnp.asarray(occupied, bool)
    goal_ij = jnp.asarray(goal_ij, jnp.int32)
    guide = GapGuide(*(None if x is None else jnp.asarray(x) for x in guide))
    rooms = gap_rooms(occupied, guide, config, dtype) if rooms is None else rooms
    metric = _grid_metric_of(config)
    cells = cell_coordinates(occupied.shape, dtype)
    valid = guide.region_valid
    cost = _route_costs(rooms, goal_ij, valid, metric)
    best = _best_route(rooms, cost, occupied.shape, config.connectivity, dtype, valid)
    base = metric(cells - goal_ij.astype(dtype))
    goal_room = rooms.room[goal_ij[0], goal_ij[1]]
    same_room = (rooms.room == goal_room) & (goal_room < occupied.size)
    return jnp.where(same_room | ~jnp.isfinite(best), base, jnp.maximum(best, base))


def _best_route(rooms: RoomGraph, cost, shape, connectivity: int, dtype, valid) -> jax.Array:
    """(H, W) ``min_k d(n, box k) + cost[k]`` over the regions k that cell n's room touches
    (or that hold n), +inf where none: one region at a time when at most
    `ROUTE_LOOP_MAX_REGIONS` slots are used, else all K slots of a block of rows at once."""
    used = used_slots(valid)
    by_region = functools.partial(_route_by_region, rooms, cost, shape, connectivity, dtype)
    by_rows = functools.partial(_route_by_rows, rooms, cost, shape, connectivity, dtype)
    return jax.lax.cond(used <= ROUTE_LOOP_MAX_REGIONS, by_region, by_rows, used)


def _route_by_region(rooms: RoomGraph, cost, shape, connectivity: int, dtype, used):
    """`_best_route` by a loop over the ``used`` region slots, one (H, W) plane each."""
    rows = jnp.arange(shape[0], dtype=dtype)[:, None]
    cols = jnp.arange(shape[1], dtype=dtype)[None, :]

    def visit(k, best):
        box = rooms.box[k].astype(dtype)
        d_row = jnp.maximum(jnp.maximum(box[0] - rows, rows - box[1]), 0)
        d_col = jnp.maximum(jnp.maximum(box[2] - cols, cols - box[3]), 0)
        touch = rooms.touches[rooms.room, k] | (rooms.region == k)
        via = grid_metric(d_row, d_col, connectivity) + cost[k]
        return jnp.where(touch, jnp.minimum(best, via), best)

    return jax.lax.fori_loop(0, used, visit, jnp.full(shape, jnp.inf, dtype))


def _route_by_rows(rooms: RoomGraph, cost, shape, connectivity: int, dtype, used):
    """`_best_route` over all K region slots of a block of rows at once (a fused (rows, W,
    K) computation; the row and column distances to the boxes are separable),
    `ROUTE_BLOCK_CELLS` (cell, region) pairs a block."""
    del used  # every slot: an unused one touches no room
    height, width = shape
    n_slots = rooms.box.shape[0]
    rows_per_block = min(height, max(1, ROUTE_BLOCK_CELLS // (width * n_slots)))
    blocks = -(-height // rows_per_block)
    pad = blocks * rows_per_block - height
    no_room = rooms.touches.shape[0] - 1  # the row of `touches` that touches nothing
    box = rooms.box.astype(dtype)
    cols = jnp.arange(width, dtype=dtype)[:, None]
    d_col = jnp.maximum(jnp.maximum(box[:, 2] - cols, cols - box[:, 3]), 0)  # (W, K)
    slots = jnp.arange(n_slots)

    def block(part):
        rows, room, region = part  # (B,), (B, W), (B, W)
        d_row = jnp.maximum(jnp.maximum(box[:, 0] - rows[:, None], rows[:, None] - box[:, 1]), 0)
        via = grid_metric(d_row[:, None], d_col[None], connectivity) + cost  # (B, W, K)
        touch = rooms.touches[room] | (region[..., None] == slots)
        return jnp.min(jnp.where(touch, via, jnp.inf), axis=-1)

    parts = (
        jnp.arange(blocks * rows_per_block, dtype=dtype).reshape(blocks, rows_per_block),
        jnp.pad(rooms.room, ((0, pad), (0, 0)), constant_values=no_room),
        jnp.pad(rooms.region, ((0, pad), (0, 0)), constant_values=n_slots),
    )
    parts = (parts[0], *(x.reshape(blocks, rows_per_block, width) for x in parts[1:]))
    best = jax.lax.map(block, parts).reshape(blocks * rows_per_block, width)
    return best[:height]
