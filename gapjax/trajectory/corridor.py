"""Safe corridors: axis-aligned boxes of free cells grown around each path segment.

Boxes live in *continuous cell coordinates* ``uv`` = (row, col) floats in which cell (i, j) has
its centre at (i, j) and covers the square ``[i - 1/2, i + 1/2] x [j - 1/2, j + 1/2]``. A box is
four inclusive integer bounds ``(r0, r1, c0, c1)`` of cells that are all free in the
robot-inflated grid (centre farther than the robot radius from every obstacle centre); its
region is the union of their squares, ``[r0 - 1/2, r1 + 1/2] x [c0 - 1/2, c1 + 1/2]``, shrunk by
a hair so that its boundary never rounds into a blocked neighbour. A point in a box therefore
lies in a free cell of the configuration-space grid (`clearance_cells` reads that cell's
distance field); it can still come within half a cell of an obstacle's square, which the
trajectory's `gapjax.maps.clearance` measure reports. ``uv`` coordinates are those of
`gapjax.maps.world_to_cell_float` / `gapjax.maps.cell_to_world`.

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


def box_bounds_world(grid: Grid, boxes):
    """Cell boxes (K, 4) -> world corners ``lo`` (K, 2) and ``hi`` (K, 2) = (x, y) metres of
    the union of the boxes' cell squares (shrunk by `BOX_SHRINK` cells); numpy in, numpy
    out."""
    xp = np if isinstance(boxes, np.ndarray) else jnp
    boxes = xp.asarray(boxes, dtype=float if xp is np else jnp.result_type(float))
    half = 0.5 - BOX_SHRINK
    corner_a = cell_to_world(grid, xp.stack([boxes[:, 1] + half, boxes[:, 2] - half], axis=-1))
    corner_b = cell_to_world(grid, xp.stack([boxes[:, 0] - half, boxes[:, 3] + half], axis=-1))
    return xp.minimum(corner_a, corner_b), xp.maximum(corner_a, corner_b)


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
    """`grow_boxes_jit` with the box count padded to a power of two (fewer compilations)."""
    boxes = np.asarray(boxes, dtype=np.int32)
    count = boxes.shape[0]
    bucket = 1 << max(count - 1, 0).bit_length()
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
