"""Occupancy grids: the `Grid` pytree, cell <-> world transforms, distance field, inflation.

Frames used throughout gapjax:

* **cell** ``*_ij``: integer (row, col) indices, row 0 at the top of the map (MovingAI and
  image convention). The command line speaks ``x,y`` = (col, row) and calls that ``cell_xy``.
* **world** ``*_world`` / ``*_m``: metres, x to the right, y up (ROS convention). The world
  pose of the *bottom-left* cell's corner is ``origin_xy``; cell (i, j) has its centre at
  ``origin_xy + ((j + 0.5) * res, (H - 1 - i + 0.5) * res)``.

All functions here are written for one grid and are `jit`/`vmap` friendly.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import programs


class Grid(NamedTuple):
    """An occupancy grid (a pytree).

    Attributes:
      occupied: (H, W) bool, True = obstacle (or unknown when loaded as blocked).
      resolution: scalar float, metres per cell.
      origin_xy: (2,) float, world position [m] of the bottom-left corner of the map.
    """

    occupied: jax.Array
    resolution: jax.Array
    origin_xy: jax.Array

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.occupied.shape)  # type: ignore[return-value]


def make_grid(occupied, resolution: float = 1.0, origin_xy=(0.0, 0.0)) -> Grid:
    """Builds a `Grid` from any (H, W) array-like (nonzero = obstacle).

    Raises:
      ValueError: if ``occupied`` is not 2-D or empty, or ``resolution`` is not positive.
    """
    occ = np.asarray(occupied)
    if occ.ndim != 2 or occ.size == 0:
        raise ValueError(f"occupancy must be a non-empty 2-D array, got shape {occ.shape}")
    if not np.isfinite(resolution) or resolution <= 0:
        raise ValueError(f"resolution must be a positive number of metres, got {resolution}")
    origin = np.asarray(origin_xy, dtype=float)
    if origin.shape != (2,) or not np.all(np.isfinite(origin)):
        raise ValueError(f"origin_xy must be two finite numbers, got {origin_xy}")
    return Grid(  # device_put: jnp.asarray compiles a small program per shape and dtype
        occupied=jax.device_put(occ != 0),
        resolution=jax.device_put(np.float32(resolution)),
        origin_xy=jax.device_put(origin.astype(np.float32)),
    )


def _array_module(grid: Grid, points):
    """(array module, height, resolution, origin): numpy for a numpy ``points`` (eager, no
    compilation per shape, float64), else jax.numpy (traceable)."""
    if isinstance(points, np.ndarray):
        return np, grid.occupied.shape[0], float(grid.resolution), np.asarray(grid.origin_xy)
    return jnp, grid.occupied.shape[0], grid.resolution, grid.origin_xy


def cell_to_world(grid: Grid, cell_ij):
    """Centre of cell(s) ``cell_ij`` (..., 2) = (row, col) as world metres (..., 2) = (x, y).

    Float cells are continuous cell coordinates (cell centres at integers), so this is the
    inverse of `world_to_cell_float`. A numpy input gives a numpy float64 output.
    """
    xp, height, res, origin = _array_module(grid, cell_ij)
    cell_ij = xp.asarray(cell_ij)
    row, col = cell_ij[..., 0], cell_ij[..., 1]
    x = origin[0] + (col + 0.5) * res
    y = origin[1] + (height - 1 - row + 0.5) * res
    return xp.stack([x, y], axis=-1)


def world_to_cell(grid: Grid, point_world: jax.Array) -> jax.Array:
    """Cell (row, col) int32 (..., 2) containing world point(s) ``point_world`` (..., 2).

    Points outside the map give indices outside [0, H) x [0, W); check with `in_bounds`.
    """
    point_world = jnp.asarray(point_world)
    height = grid.occupied.shape[0]
    col = jnp.floor((point_world[..., 0] - grid.origin_xy[0]) / grid.resolution)
    row_from_bottom = jnp.floor((point_world[..., 1] - grid.origin_xy[1]) / grid.resolution)
    return jnp.stack([height - 1 - row_from_bottom, col], axis=-1).astype(jnp.int32)


def world_to_cell_float(grid: Grid, point_world):
    """Continuous (row, col) (..., 2) of world point(s): cell centres sit at integers.

    The inverse of `cell_to_world`; `world_to_cell` is its rounding to the containing cell.
    A numpy input gives a numpy float64 output.
    """
    xp, height, res, origin = _array_module(grid, point_world)
    point_world = xp.asarray(point_world)
    col = (point_world[..., 0] - origin[0]) / res - 0.5
    row = height - 1 - ((point_world[..., 1] - origin[1]) / res - 0.5)
    return xp.stack([row, col], axis=-1)


def in_bounds(shape: tuple[int, int], cell_ij) -> bool:
    """True when integer cell ``cell_ij`` = (row, col) lies inside a grid of ``shape``."""
    row, col = int(cell_ij[0]), int(cell_ij[1])
    return 0 <= row < shape[0] and 0 <= col < shape[1]


def _column_distance(occupied: jax.Array) -> jax.Array:
    """Distance in cells along each column to the nearest obstacle cell (large if none)."""
    height = occupied.shape[0]
    big = 2 * (occupied.shape[0] + occupied.shape[1])
    rows = jnp.arange(height)[:, None]
    above = jnp.where(occupied, rows, -big)
    below = jnp.where(occupied, rows, 2 * big)
    last_above = jax.lax.cummax(above, axis=0)
    next_below = jax.lax.cummin(below, axis=0, reverse=True)
    return jnp.minimum(rows - last_above, next_below - rows)


def _separable_distance(occupied: jax.Array, reach) -> jax.Array:
    """min over obstacle cells of sqrt(reach(|di|)^2 + reach(|dj|)^2) for each cell, where
    ``reach`` maps a whole-cell offset to a distance [cells] (the separable exact transform:
    a column pass, then per row a minimum over columns)."""
    occupied = jnp.asarray(occupied, dtype=bool)
    width = occupied.shape[1]
    dtype = jnp.result_type(float)
    col_dist = reach(_column_distance(occupied).astype(dtype))
    cols = jnp.arange(width, dtype=dtype)
    offset_sq = reach(jnp.abs(cols[:, None] - cols[None, :])) ** 2  # (j, j')

    def row_min(g_row):
        return jnp.min(g_row[None, :] ** 2 + offset_sq, axis=1)

    return jnp.sqrt(jax.lax.map(row_min, col_dist))


@programs.jit
def distance_field(occupied: jax.Array) -> jax.Array:
    """Exact Euclidean distance [cells] from each cell centre to the nearest obstacle centre.

    Separable exact transform: a column pass (running max/min of obstacle indices) then, per
    row, a minimum over columns of ``g(j')^2 + (j - j')^2``; O(H W^2) work, O(W^2) memory per
    row. Equals ``scipy.ndimage.distance_transform_edt(~occupied)`` where the map has an
    obstacle; a map without obstacles gives ``hypot(2 (H + W), W)``-bounded finite values.

    Args:
      occupied: (H, W) bool, True = obstacle.

    Returns:
      (H, W) float32 (float64 under x64), 0 on obstacle cells. Not differentiable (a geometric
      query on a boolean map).
    """
    return _separable_distance(occupied, lambda offset: offset)


@programs.jit
def square_distance_field(occupied: jax.Array) -> jax.Array:
    """Exact Euclidean distance [cells] from each cell centre to the nearest point of an
    obstacle cell's square (the squares are closed: 0 on obstacle cells, 0.5 next to one).

    The same separable transform as `distance_field`, with each whole-cell offset d along an
    axis counted as the gap max(d - 1/2, 0) between the centre and the square's side: the
    nearest square of a column is the one nearest vertically, as for centres.
    """
    return _separable_distance(occupied, lambda offset: jnp.maximum(offset - 0.5, 0.0))


@programs.jit
def proximity_field(occupied: jax.Array, keep_cells, decay_cells) -> jax.Array:
    """How near each cell is to an obstacle, for the global search's clearance cost
    (`gapjax.search.costs`): ``exp(-(d - keep) / decay)`` with d the exact distance from the
    cell's centre to the nearest obstacle square (`square_distance_field`), clipped to [0, 1]
    (1 within ``keep`` of an obstacle, where a robot of that radius is blocked anyway).

    nav2's inflation cost with its exponential decay: ``decay`` = 1 / cost_scaling_factor.

    Args:
      occupied: (H, W) bool, the un-inflated grid.
      keep_cells: clearance the robot keeps [cells] (radius plus margin; traced).
      decay_cells: decay length [cells], > 0 (traced).

    Returns:
      (H, W) float in [0, 1].
    """
    excess = jnp.maximum(square_distance_field(occupied) - keep_cells, 0.0)
    return jnp.exp(-excess / decay_cells)


SQUARE_REACH = math.sqrt(0.5)  # a cell square's farthest point from its centre [cells]
REACHES = ("exact", "squares", "centres")


def inflate(occupied: jax.Array, radius_cells, reach: str = "exact") -> jax.Array:
    """Occupancy grown by a robot radius (configuration-space obstacles for a disc robot).

    ``reach="exact"`` (the default): a cell stays free iff a disc of ``radius_cells`` at its
    centre does not overlap any obstacle cell's square: the exact distance from the centre to
    every square (`square_distance_field`, the field `gapjax.local.LocalWorld` holds) is
    >= the radius. Every point of the unit square spanned by four free centres (and so every
    move between free neighbours without corner cutting, and every box of free cells) then
    keeps the radius too: the distance to an axis-aligned square is, per axis, monotone
    between two lattice lines, so its minimum over such a square lies at a corner.
    ``reach="squares"``: blocked when the centre-to-centre distance is <= radius +
    sqrt(2) / 2 (conservative by up to 0.21 cells: it blocks passages the robot fits).
    ``reach="centres"``: centre-to-centre distance <= radius (obstacles as points; a radius
    below one cell inflates nothing).

    Args:
      occupied: (H, W) bool.
      radius_cells: scalar (may be traced), radius in cells; 0 returns ``occupied`` with
        "exact" and "centres".
      reach: one of `REACHES` (static).
    """
    if reach not in REACHES:
        raise ValueError(f"reach must be one of {REACHES}, got {reach!r}")
    return _inflate(occupied, radius_cells, reach)


@programs.jit(static_argnames="reach")
def _inflate(occupied, radius_cells, reach: str):
    occupied = jnp.asarray(occupied, dtype=bool)
    if reach == "exact":
        return occupied | (square_distance_field(occupied) < radius_cells)
    reach_cells = radius_cells + (SQUARE_REACH if reach == "squares" else 0.0)
    return occupied | (distance_field(occupied) <= reach_cells)


def reachable(free: jax.Array, seed_ij: jax.Array) -> jax.Array:
    """Cells reachable from ``seed_ij`` through 4-connected moves on ``free`` cells.

    4-connected reachability implies reachability for 8-connected moves without corner
    cutting (and with it), so a start/goal pair drawn from this set is connected for every
    planner mode. A flood fill by repeated dilation inside ``lax.while_loop`` (not
    differentiated). Returns (H, W) bool; all False when the seed cell is blocked.
    """
    free = jnp.asarray(free, dtype=bool)
    seed = jnp.zeros_like(free).at[seed_ij[0], seed_ij[1]].set(True) & free

    def grow(state):
        region, _ = state
        padded = jnp.pad(region, 1)
        neighbours = padded[:-2, 1:-1] | padded[2:, 1:-1] | padded[1:-1, :-2] | padded[1:-1, 2:]
        grown = (region | neighbours) & free
        return grown, jnp.any(grown != region)

    region, _ = jax.lax.while_loop(lambda s: s[1], grow, (seed, jnp.array(True)))
    return region
