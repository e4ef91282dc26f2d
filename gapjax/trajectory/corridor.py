"""Safe corridors: axis-aligned boxes of free cells grown around each path segment.

Boxes live in *continuous cell coordinates* ``uv`` = (row, col) floats in which cell (i, j) has
its centre at (i, j) and covers the square ``[i - 1/2, i + 1/2] x [j - 1/2, j + 1/2]``. A box is
four inclusive integer bounds ``(r0, r1, c0, c1)`` of cells that are all free in the
robot-inflated grid (`gapjax.maps.inflate`: centre at least the robot radius from every
obstacle cell's square), so every point between its cell centres keeps the radius; its
region is the union of their squares, ``[r0 - 1/2, r1 + 1/2] x [c0 - 1/2, c1 + 1/2]``, shrunk by
a hair so that its boundary never rounds into a blocked neighbour, and a point in its outer
half-cell rim can come closer than the radius. ``uv`` coordinates
are those of `gapjax.maps.world_to_cell_float` / `gapjax.maps.cell_to_world`.

With a robot radius, `keep_radius` then shrinks each region until every point of it is at
least the radius from every obstacle cell's square of the raw grid, never past the bounding
box of the box's piece; `safe_corridor` halves the pieces whose box cannot (their bounding
box comes too close), up to three times. The trajectory, inside its boxes, then keeps the
radius wherever the boxes do.

A segment whose seed box (the cells its bounding box overlaps) is not free is cut at
grid-line crossings, greedily into the longest pieces whose seed boxes are free (a piece
between consecutive crossings lies in one cell, so any segment that only touches free cells is
covered); the pieces' joints become free (non-fixed) trajectory joints. Boxes are then
grown side by side, one cell per side per round, while they stay free.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import programs
from gapjax.maps.grid import Grid, cell_to_world


class Corridor(NamedTuple):
    """Pieces and boxes for a corridor-constrained trajectory (eager numpy).

    Attributes:
      points_uv: (K+1, 2) float piece end points in continuous cell coordinates.
      fixed: (K+1,) bool, True where the joint is an original waypoint (position fixed).
      boxes: (K, 4) int32 inclusive cell bounds (r0, r1, c0, c1) per piece.
      ok: False when some segment could not be covered by free boxes.
      message: why not, naming the segment.
    """

    points_uv: np.ndarray
    fixed: np.ndarray
    boxes: np.ndarray
    ok: bool
    message: str


BOX_SHRINK = 1e-6  # cells: keeps box boundaries off the squares' shared edges


def region_bounds_world(grid: Grid, lo_uv, hi_uv):
    """Regions ``[lo_uv, hi_uv]`` (K, 2) in ``uv`` -> world corners ``lo``, ``hi`` (K, 2)."""
    xp = np if isinstance(lo_uv, np.ndarray) else jnp
    corner_a = cell_to_world(grid, xp.stack([hi_uv[:, 0], lo_uv[:, 1]], axis=-1))
    corner_b = cell_to_world(grid, xp.stack([lo_uv[:, 0], hi_uv[:, 1]], axis=-1))
    return xp.minimum(corner_a, corner_b), xp.maximum(corner_a, corner_b)


def box_regions_uv(boxes) -> tuple[np.ndarray, np.ndarray]:
    """Cell boxes (K, 4) -> their regions' corners ``lo``, ``hi`` (K, 2) in ``uv`` (the union
    of the cells' squares, shrunk by `BOX_SHRINK`); numpy."""
    boxes = np.asarray(boxes, dtype=float)
    half = 0.5 - BOX_SHRINK
    lo = np.stack([boxes[:, 0] - half, boxes[:, 2] - half], axis=-1)
    hi = np.stack([boxes[:, 1] + half, boxes[:, 3] + half], axis=-1)
    return lo, hi


def _axis_gaps(lo, hi, cells) -> np.ndarray:
    """(M, 2) per-axis gaps between the region [lo, hi] (2,) and the squares of ``cells``."""
    return np.maximum(0.0, np.maximum((cells - 0.5) - hi, lo - (cells + 0.5)))


def _moves(lo, hi, cell, gaps, radius: float) -> list:
    """The face moves (axis, side, new bound) that each put ``cell``'s square ``radius``
    away from the region: one face per axis moved past the square, the other axis' gap
    unchanged."""
    moves = []
    for axis in range(2):
        needed = np.sqrt(max(radius**2 - gaps[1 - axis] ** 2, 0.0))
        upper = cell[axis] - 0.5 - needed  # the hi face below the square
        lower = cell[axis] + 0.5 + needed  # the lo face above it
        if upper <= hi[axis]:
            moves.append((axis, "hi", upper))
        if lower >= lo[axis]:
            moves.append((axis, "lo", lower))
    return moves


def _shrink_one(lo, hi, keep_lo, keep_hi, cells, radius: float):
    """Greedy shrink of one region against nearby obstacle ``cells`` (M, 2), nearest first,
    each by the smallest face move that keeps the piece's bounding box [keep_lo, keep_hi];
    returns (lo, hi, ok)."""
    lo, hi = lo.copy(), hi.copy()
    for _ in range(len(cells)):
        gaps = _axis_gaps(lo, hi, cells)
        squared = np.sum(gaps**2, axis=1)
        if not np.any(squared < radius**2 - 1e-12):
            return lo, hi, True
        j = int(np.argmin(squared))
        fitting = [
            (hi[axis] - bound if side == "hi" else bound - lo[axis], axis, side, bound)
            for axis, side, bound in _moves(lo, hi, cells[j], gaps[j], radius)
            if (bound >= keep_hi[axis] if side == "hi" else bound <= keep_lo[axis])
        ]
        if not fitting:  # every move would cut into the piece
            return lo, hi, False
        _, axis, side, bound = min(fitting)
        (hi if side == "hi" else lo)[axis] = bound
    return lo, hi, True


def keep_radius(occupied, boxes, points_uv, radius_cells: float):
    """Box regions (``uv``) shrunk to keep ``radius_cells`` from every obstacle square.

    Args:
      occupied: (H, W) bool raw occupancy (the outside of the map is free).
      boxes: (K, 4) int cell boxes (free on the robot-inflated grid).
      points_uv: (K+1, 2) the pieces' joints: box k never shrinks past the bounding box of
        ``points_uv[k]`` and ``points_uv[k + 1]``.
      radius_cells: robot radius [cells], >= 0.

    Returns:
      (lo (K, 2), hi (K, 2), ok (K,) bool): each region is the box's region shrunk, nearest
      obstacle first, by the face move (past the obstacle's square on one axis) that moves
      least without cutting into the piece's bounding box; ``ok[k]`` False when box k still
      comes within the radius (eager numpy; a loop over boxes and their nearby obstacles).
    """
    occupied = np.asarray(occupied, dtype=bool)
    lo, hi = box_regions_uv(boxes)
    ok = np.ones(len(lo), dtype=bool)
    if radius_cells <= 0:
        return lo, hi, ok
    points_uv = np.asarray(points_uv, dtype=float)
    keep_lo = np.minimum(points_uv[:-1], points_uv[1:])
    keep_hi = np.maximum(points_uv[:-1], points_uv[1:])
    margin = int(np.ceil(radius_cells)) + 1
    shape = np.array(occupied.shape)
    for k, box in enumerate(np.asarray(boxes, dtype=int)):
        first = np.maximum([box[0] - margin, box[2] - margin], 0)
        last = np.minimum([box[1] + margin, box[3] + margin], shape - 1)
        window = occupied[first[0] : last[0] + 1, first[1] : last[1] + 1]
        cells = np.argwhere(window).astype(float) + first
        lo[k], hi[k], ok[k] = _shrink_one(lo[k], hi[k], keep_lo[k], keep_hi[k], cells, radius_cells)
    return lo, hi, ok


class SafeCorridor(NamedTuple):
    """Pieces and box regions that keep the robot radius (eager numpy; `safe_corridor`).

    Attributes:
      points_uv: (K+1, 2) piece joints in ``uv``.
      fixed: (K+1,) bool, True at the original waypoints.
      lo_uv, hi_uv: (K, 2) box regions in ``uv``.
      kept: (K,) bool, False where a box still comes within the radius.
    """

    points_uv: np.ndarray
    fixed: np.ndarray
    lo_uv: np.ndarray
    hi_uv: np.ndarray
    kept: np.ndarray


def _halve(points_uv, fixed, pieces) -> tuple[np.ndarray, np.ndarray]:
    """Inserts a free joint at the middle of each piece flagged in ``pieces`` (K,)."""
    middles = 0.5 * (points_uv[:-1] + points_uv[1:])
    at = np.flatnonzero(pieces) + 1
    return (
        np.insert(points_uv, at, middles[pieces], axis=0),
        np.insert(fixed, at, np.zeros(at.size, dtype=bool)),
    )


def safe_corridor(
    blocked, occupied, corridor: Corridor, radius_cells: float, max_growth: int, max_splits: int = 3
) -> SafeCorridor:
    """Grows the corridor's boxes (`grow_boxes`) and shrinks them to keep the radius
    (`keep_radius`); a piece whose box cannot keep it is halved (its halves' bounding boxes
    lie closer to the segment, which keeps the radius when it comes from the pruned path),
    up to ``max_splits`` times.

    Args:
      blocked: (H, W) bool robot-inflated occupancy; occupied: (H, W) bool raw occupancy.
      corridor: a `Corridor` from `split_segments` (``ok``).
      radius_cells: robot radius [cells]; max_growth: `grow_boxes` rounds.

    Returns:
      `SafeCorridor`.
    """
    blocked = np.asarray(blocked, dtype=bool)
    points, fixed = corridor.points_uv, corridor.fixed
    splits = 0
    while True:
        seeds = _seed_boxes(points[:-1], points[1:], blocked.shape).astype(np.int32)
        boxes = grow_boxes(blocked, seeds, max_growth)
        lo, hi, kept = keep_radius(occupied, boxes, points, radius_cells)
        if kept.all() or splits == max_splits:
            return SafeCorridor(points, fixed, lo, hi, kept)
        points, fixed = _halve(points, fixed, ~kept)
        splits += 1


def blocked_count_table(blocked) -> np.ndarray:
    """Summed-area table (H+1, W+1) int of blocked cells, for O(1) box queries."""
    table = np.zeros((blocked.shape[0] + 1, blocked.shape[1] + 1), dtype=np.int64)
    table[1:, 1:] = np.cumsum(np.cumsum(np.asarray(blocked, dtype=np.int64), 0), 1)
    return table


def _blocked_in(table, boxes):
    """Blocked-cell count inside each inclusive box (..., 4); works for numpy and jnp."""
    r0, r1, c0, c1 = boxes[..., 0], boxes[..., 1] + 1, boxes[..., 2], boxes[..., 3] + 1
    return table[r1, c1] - table[r0, c1] - table[r1, c0] + table[r0, c0]


def _seed_boxes(uv_a: np.ndarray, uv_b: np.ndarray, shape) -> np.ndarray:
    """Boxes (M, 4) of the cells whose squares overlap the bounding box of each piece from
    ``uv_a`` (M, 2) to ``uv_b`` (a piece on a shared square edge takes the lower cell only
    within 1e-9 of it)."""
    lo = np.floor(np.minimum(uv_a, uv_b) + 0.5 + 1e-9)
    hi = np.ceil(np.maximum(uv_a, uv_b) - 0.5 - 1e-9)
    hi = np.maximum(hi, lo)
    lo = np.clip(lo, 0, np.array(shape) - 1)
    hi = np.clip(hi, 0, np.array(shape) - 1)
    return np.stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]], axis=-1).astype(np.int64)


def _crossings(uv_a, uv_b) -> np.ndarray:
    """Fractions 0 .. 1 at which the segment crosses the cell-square edges (k + 1/2)."""
    fractions = [np.array([0.0, 1.0])]
    for axis in range(2):
        a, b = uv_a[axis], uv_b[axis]
        if abs(b - a) > 1e-12:
            edges = np.arange(np.ceil(min(a, b) - 0.5), np.floor(max(a, b) - 0.5) + 1) + 0.5
            fractions.append((edges - a) / (b - a))
    frac = np.unique(np.clip(np.concatenate(fractions), 0.0, 1.0))
    return frac[np.concatenate([[True], np.diff(frac) > 1e-9])]


def _segment_fractions(table, uv_a, uv_b, shape):
    """Piece boundaries (fractions 0 .. 1) of one segment, or None when it is not coverable.

    Greedy over the grid-line crossings: each piece runs from the current boundary to the
    furthest crossing whose seed box is still free (seed boxes only grow with the piece, so
    the free ones form a prefix). Pieces stay as long as possible, which keeps the QP well
    conditioned (a tiny piece has a tiny duration and a huge T^-5 jerk weight).
    """
    crossings = _crossings(uv_a, uv_b)
    frac, i = [0.0], 0
    while i < len(crossings) - 1:
        start = uv_a + (uv_b - uv_a) * crossings[i]
        ends = uv_a[None] + (uv_b - uv_a)[None] * crossings[i + 1 :, None]
        starts = np.broadcast_to(start, ends.shape)
        free = _blocked_in(table, _seed_boxes(starts, ends, shape)) == 0
        if not free[0]:
            return None
        i += int(np.argmin(free)) if not free.all() else len(free)
        frac.append(crossings[i])
    return np.array(frac)


def _outside(points_uv: np.ndarray, shape) -> np.ndarray:
    return np.any((points_uv < -0.5) | (points_uv > np.array(shape) - 0.5), axis=-1)


def split_segments(blocked, points_uv) -> Corridor:
    """Splits each segment into pieces whose seed boxes are free (see the module doc).

    Args:
      blocked: (H, W) bool robot-inflated occupancy (eager).
      points_uv: (N+1, 2) waypoints in continuous cell coordinates.

    Returns:
      `Corridor` with the (un-grown) seed boxes; ``ok`` False (and a message naming the first
      bad segment) when a waypoint is off the map or a segment cannot be covered.
    """
    blocked = np.asarray(blocked, dtype=bool)
    points_uv = np.asarray(points_uv, dtype=float)
    shape = blocked.shape
    table = blocked_count_table(blocked)
    off_map = _outside(points_uv, shape)
    if np.any(off_map):
        k = int(np.argmax(off_map))
        return _failed(points_uv, f"waypoint {k} lies outside the map")
    pieces = [
        _segment_fractions(table, points_uv[k], points_uv[k + 1], shape)
        for k in range(points_uv.shape[0] - 1)
    ]
    bad = [k for k, frac in enumerate(pieces) if frac is None]
    if bad:
        message = f"segment {bad[0]} touches a cell blocked in the robot-inflated grid"
        return _failed(points_uv, message)
    return _assemble(points_uv, pieces, shape)


def _failed(points_uv, message: str) -> Corridor:
    n = points_uv.shape[0] - 1
    boxes = np.zeros((n, 4), dtype=np.int32)
    return Corridor(points_uv, np.ones(n + 1, dtype=bool), boxes, False, message)


def _assemble(points_uv, pieces, shape) -> Corridor:
    """Concatenates the pieces of all segments into one corridor."""
    parts, fixed = [points_uv[:1]], [True]
    for k, frac in enumerate(pieces):
        parts.append(points_uv[k] + (points_uv[k + 1] - points_uv[k]) * frac[1:, None])
        fixed.extend([False] * (len(frac) - 2) + [True])
    refined = np.concatenate(parts)
    boxes = _seed_boxes(refined[:-1], refined[1:], shape).astype(np.int32)
    return Corridor(refined, np.array(fixed), boxes, True, "")


def _grow_side(table, box, side: int, limit):
    """Moves one side of ``box`` (4,) out by a cell when the grown box stays free."""
    step = jnp.array([-1, 1, -1, 1], dtype=box.dtype)[side]
    grown = box.at[side].add(step)
    inside = (grown[side] >= 0) & (grown[side] <= limit)
    return jnp.where(inside & (_blocked_in(table, jnp.where(inside, grown, box)) == 0), grown, box)


def _grow_one(table, box, shape, max_growth: int):
    limits = (shape[0] - 1, shape[0] - 1, shape[1] - 1, shape[1] - 1)

    def round_(_, b):
        for side in range(4):
            b = _grow_side(table, b, side, limits[side])
        return b

    return jax.lax.fori_loop(0, max_growth, round_, box)


def grow_boxes(blocked, boxes, max_growth: int):
    """`grow_boxes_jit` with the box count padded to a bucket of at least 16 (one compile for
    every count up to 16, then one per power of two)."""
    boxes = np.asarray(boxes, dtype=np.int32)
    count = boxes.shape[0]
    bucket = programs.bucket(count, 16)
    padded = np.concatenate([boxes, np.repeat(boxes[:1], bucket - count, axis=0)])
    return np.asarray(grow_boxes_jit(blocked, padded, max_growth))[:count]


@programs.jit(static_argnums=2)
def grow_boxes_jit(blocked, boxes, max_growth: int):
    """Grows each free box by up to ``max_growth`` cells per side while it stays free.

    Args:
      blocked: (H, W) bool inflated occupancy.
      boxes: (K, 4) int inclusive (r0, r1, c0, c1), each free.
      max_growth: static number of growth rounds (one cell per side per round).

    Returns:
      (K, 4) int32 grown boxes (jit-able; the summed-area table makes each test O(1)).
    """
    blocked = jnp.asarray(blocked, dtype=bool)
    table = jnp.zeros((blocked.shape[0] + 1, blocked.shape[1] + 1), jnp.int32)
    table = table.at[1:, 1:].set(jnp.cumsum(jnp.cumsum(blocked.astype(jnp.int32), 0), 1))
    grow = jax.vmap(lambda b: _grow_one(table, b, blocked.shape, max_growth))
    return grow(jnp.asarray(boxes, dtype=jnp.int32))


def clearance_cells(distance, points_uv, tol: float = 1e-6) -> jax.Array:
    """Distance field [cells] of the cell holding each continuous point (..., 2).

    The cell is the nearest centre (``round``); a point within ``tol`` of a square edge or
    corner belongs to every square it touches and reads the largest of their values (a
    trajectory joint placed exactly on a grid line is in free space when one side is free).
    Points off the map read the border cell's value minus their distance outside it.
    Jit-able; > r means the point lies in a cell that is free in the grid inflated by r.
    """
    distance = jnp.asarray(distance)
    upper = jnp.array(distance.shape, dtype=distance.dtype) - 1
    uv = jnp.asarray(points_uv, dtype=distance.dtype)
    outside = jnp.linalg.norm(uv - jnp.clip(uv, -0.5, upper + 0.5), axis=-1)
    values = []
    for offset in ((-tol, -tol), (-tol, tol), (tol, -tol), (tol, tol)):
        cell = jnp.clip(jnp.round(uv + jnp.asarray(offset, uv.dtype)), 0, upper)
        cell = cell.astype(jnp.int32)
        values.append(distance[cell[..., 0], cell[..., 1]])
    return jnp.max(jnp.stack(values), axis=0) - outside
