"""Continuous clearance: the distance from points and polylines to the obstacle cells' squares.

Positions are continuous cells (row, col), cell centres at integers, so cell (i, j) is the
square [i - 1/2, i + 1/2] x [j - 1/2, j + 1/2]. Both functions are exact up to a cap: they
return min(distance, ``cap``) in cells, looking at the squares within a fixed window around
each point or piece (a square outside the window is at least ``cap`` away, so the window
holds the nearest square whenever it is nearer than ``cap``). The outside of the map is free
space, as it is for the search's inflation (`gapjax.maps.grid.inflate`).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from gapjax.core import programs

DEFAULT_CAP_CELLS = 3
PIECE_CELLS = 4  # longest polyline piece: fewer pieces, larger windows (4: fastest, ad hoc)


def _window(cap: int, reach: float) -> jax.Array:
    """(M, 2) int32 offsets of the cells whose squares may lie within ``cap`` of a point that
    lies within 1/2 + ``reach`` (per axis) of the window's centre cell: a cell h + 1 away
    (per axis) is then at least h - ``reach`` from the point."""
    half = math.ceil(cap + reach)
    span = jnp.arange(-half, half + 1, dtype=jnp.int32)
    return jnp.stack(jnp.meshgrid(span, span, indexing="ij"), axis=-1).reshape(-1, 2)


def _blocked(occupied: jax.Array, cells: jax.Array) -> jax.Array:
    """Whether each integer cell (..., 2) is an obstacle (off the map: free)."""
    height, width = occupied.shape
    inside = (cells[..., 0] >= 0) & (cells[..., 0] < height)
    inside &= (cells[..., 1] >= 0) & (cells[..., 1] < width)
    clipped = jnp.clip(cells, 0, jnp.array([height - 1, width - 1]))
    return inside & occupied[clipped[..., 0], clipped[..., 1]]


def _point_box(points: jax.Array, centres: jax.Array) -> jax.Array:
    """Distance from points to unit squares centred at ``centres`` (broadcast; ..., 2)."""
    gap = jnp.maximum(jnp.abs(points - centres) - 0.5, 0.0)
    return jnp.sqrt(jnp.sum(gap * gap, axis=-1))


def _point_segment(points: jax.Array, a: jax.Array, b: jax.Array) -> jax.Array:
    """Distance from points to segments a -> b (broadcast; ..., 2)."""
    ab = b - a
    length_sq = jnp.sum(ab * ab, axis=-1)
    t = jnp.sum((points - a) * ab, axis=-1) / jnp.where(length_sq > 0, length_sq, 1.0)
    t = jnp.clip(jnp.where(length_sq > 0, t, 0.0), 0.0, 1.0)
    nearest = a + t[..., None] * ab
    return jnp.sqrt(jnp.sum((points - nearest) ** 2, axis=-1))


def _segment_hits_box(a: jax.Array, b: jax.Array, centres: jax.Array) -> jax.Array:
    """Whether segments a -> b meet the unit squares at ``centres`` (slab test; ..., 2)."""
    d = b - a
    lo, hi = centres - 0.5 - a, centres + 0.5 - a
    flat = jnp.abs(d) < 1e-12
    safe = jnp.where(flat, 1.0, d)
    t1, t2 = lo / safe, hi / safe
    enter = jnp.where(flat, -jnp.inf, jnp.minimum(t1, t2))
    leave = jnp.where(flat, jnp.inf, jnp.maximum(t1, t2))
    inside_flat = ~flat | ((lo <= 0) & (hi >= 0))
    t_in = jnp.maximum(jnp.max(enter, axis=-1), 0.0)
    t_out = jnp.minimum(jnp.min(leave, axis=-1), 1.0)
    return jnp.all(inside_flat, axis=-1) & (t_in <= t_out)


_CORNERS = ((-0.5, -0.5), (-0.5, 0.5), (0.5, -0.5), (0.5, 0.5))


def _segment_box(a: jax.Array, b: jax.Array, centres: jax.Array) -> jax.Array:
    """Distance from segments a -> b to unit squares at ``centres`` (broadcast; ..., 2): 0 when
    they meet, else the smallest of the ends' distances to the square and the square's
    corners' distances to the segment (two disjoint convex polygons are nearest at a vertex)."""
    ends = jnp.minimum(_point_box(a, centres), _point_box(b, centres))
    corners = [_point_segment(centres + jnp.asarray(c, centres.dtype), a, b) for c in _CORNERS]
    apart = jnp.minimum(ends, jnp.min(jnp.stack(corners), axis=0))
    return jnp.where(_segment_hits_box(a, b, centres), 0.0, apart)


@programs.jit(static_argnames="cap")
def point_clearance(occupied, points_ij, cap: int = DEFAULT_CAP_CELLS) -> jax.Array:
    """min(distance from each point (..., 2) to the nearest obstacle cell's square, ``cap``)
    [cells]; 0 inside an obstacle cell."""
    occupied = jnp.asarray(occupied, bool)
    points = jnp.asarray(points_ij, jnp.result_type(float))
    offsets = _window(cap, 0.0)  # a point lies within 1/2 of its cell's centre
    cells = jnp.round(points).astype(jnp.int32)[..., None, :] + offsets  # (..., M, 2)
    distance = _point_box(points[..., None, :], cells.astype(points.dtype))
    distance = jnp.where(_blocked(occupied, cells), distance, jnp.inf)
    return jnp.minimum(jnp.min(distance, axis=-1), cap)


def polyline_pieces(points_ij, count, max_pieces: int, piece_cells: float = PIECE_CELLS):
    """The first ``count`` points of a (K, 2) polyline cut into at most ``max_pieces`` pieces
    of at most ``piece_cells`` cells each: (starts (P, 2), ends (P, 2), valid (P,) bool)."""
    points = jnp.asarray(points_ij, jnp.result_type(float))
    a, b = points[:-1], points[1:]
    real = jnp.arange(1, points.shape[0]) < count
    length = jnp.sqrt(jnp.sum((b - a) ** 2, axis=-1))
    pieces = jnp.maximum(jnp.ceil(length / piece_cells), 1.0)
    per_segment = jnp.where(real, pieces, 0.0).astype(jnp.int32)
    first = jnp.cumsum(per_segment) - per_segment  # first piece of each segment
    piece = jnp.arange(max_pieces)
    segment = jnp.clip(
        jnp.searchsorted(first + per_segment, piece, side="right"), 0, a.shape[0] - 1
    )
    local = (piece - first[segment]).astype(points.dtype)
    n = jnp.maximum(per_segment[segment], 1).astype(points.dtype)
    step = (b[segment] - a[segment]) / n[:, None]
    starts = a[segment] + local[:, None] * step
    valid = piece < jnp.sum(per_segment)
    return starts, starts + step, valid


@programs.jit(static_argnames=("max_pieces", "cap"))
def polyline_clearance(
    occupied, points_ij, count, max_pieces: int, cap: int = DEFAULT_CAP_CELLS
) -> jax.Array:
    """min(distance from the polyline of the first ``count`` points of ``points_ij`` (K, 2)
    to the nearest obstacle cell's square, ``cap``) [cells], over its whole length (not just
    its vertices). ``max_pieces`` (static) must be at least the polyline's length in cells
    / `PIECE_CELLS` plus K (`pieces_bound`); a single point is measured as a point;
    ``count`` 0 gives ``cap``."""
    occupied = jnp.asarray(occupied, bool)
    starts, ends, valid = polyline_pieces(points_ij, jnp.maximum(count, 1), max_pieces)
    single = count == 1
    first = jnp.asarray(points_ij, starts.dtype)[0]
    starts = jnp.where(single, first, starts)
    ends = jnp.where(single, first, ends)
    valid = jnp.where(single, jnp.arange(max_pieces) == 0, valid) & (count > 0)
    offsets = _window(cap, PIECE_CELLS / 2)  # a piece's points: within half its length
    middle = jnp.round((starts + ends) / 2).astype(jnp.int32)
    cells = middle[:, None, :] + offsets  # (P, M, 2)
    centres = cells.astype(starts.dtype)
    distance = _segment_box(starts[:, None, :], ends[:, None, :], centres)
    distance = jnp.where(_blocked(occupied, cells) & valid[:, None], distance, jnp.inf)
    return jnp.minimum(jnp.min(distance), cap)


@programs.jit(static_argnames=("max_pieces", "cap"))
def polylines_clearance(
    occupied, points_ij, counts, max_pieces: int, cap: int = DEFAULT_CAP_CELLS
) -> jax.Array:
    """`polyline_clearance` of N polylines (N, K, 2) with counts (N,), one after another
    (`jax.lax.map`: the memory of one polyline's pieces at a time)."""

    def one(polyline):
        points, count = polyline
        return polyline_clearance.__wrapped__(occupied, points, count, max_pieces, cap)

    return jax.lax.map(one, (jnp.asarray(points_ij), jnp.asarray(counts)))


def pieces_bound(lengths, counts) -> int:
    """A ``max_pieces`` for polylines of these lengths [cells] and point counts, rounded up to
    a power of two (few distinct programs)."""
    lengths = [float(x) for x in lengths if math.isfinite(float(x))]
    longest = max([math.ceil(x / PIECE_CELLS) for x in lengths] + [1])
    need = longest + max([int(c) for c in counts] + [1])
    return 1 << (need - 1).bit_length()


def segment_keeps(occupied, a_ij, b_ij, radius_cells, reach_cells: int | None = None) -> jax.Array:
    """Whether every point of the segment a -> b (cell centres, (2,)) lies at least
    ``radius_cells`` from every obstacle cell's square, and outside every square (off the
    map: free): the rule of `gapjax.maps.inflate`'s exact reach, along a segment.

    Exact: the segment is walked in pieces of at most one cell, each measured against the
    squares of a window that holds every square within ``reach_cells`` (static, an int >=
    ``radius_cells``; None: ``ceil(radius_cells)``, which then must be a number) of it, in a
    `lax.while_loop` that stops at the first piece that comes too close. With ``reach_cells``
    given, ``radius_cells`` may be traced (one program for every radius up to the reach).
    `jit`/`vmap`-able.
    """
    occupied = jnp.asarray(occupied, bool)
    dtype = jnp.result_type(float)
    a = jnp.asarray(a_ij, dtype)
    b = jnp.asarray(b_ij, dtype)
    pieces = jnp.maximum(jnp.ceil(jnp.max(jnp.abs(b - a))), 1.0)
    reach = math.ceil(radius_cells) if reach_cells is None else int(reach_cells)
    offsets = _window(reach, 0.5)  # a piece's points: within 1/2 of its middle
    step = (b - a) / pieces

    def going(state):
        k, clear = state
        return clear & (k < pieces)

    def measure(state):
        k, _ = state
        start = a + k * step
        end = start + step
        cells = jnp.round((start + end) / 2).astype(jnp.int32) + offsets
        distance = _segment_box(start, end, cells.astype(dtype))
        near = _blocked(occupied, cells) & ((distance < radius_cells) | (distance <= 0.0))
        return k + 1.0, ~jnp.any(near)

    return jax.lax.while_loop(going, measure, (jnp.asarray(0.0, dtype), jnp.asarray(True)))[1]
