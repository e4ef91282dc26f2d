"""What the local planner sees of a map: a clearance field in metres, the gap regions and,
optionally, scripted moving discs at a time.

`LocalWorld` is a pytree of arrays (batch it with a leading axis under `jax.vmap`); build it
eagerly with `local_world`. Positions are world metres (x right, y up, as `gapjax.maps.Grid`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import programs
from gapjax.core.gather import take
from gapjax.local.discs import Discs, disc_clearance
from gapjax.maps.grid import (
    SQUARE_REACH,
    Grid,
    cell_to_world,
    distance_field,
    square_distance_field,
)


class LocalWorld(NamedTuple):
    """The local planner's view of one map.

    Attributes:
      clearance_m: (H, W) float, the distance [m] from each free cell centre to the nearest
        obstacle cell's square (`local_world`'s ``field="squares"``, exact; or
        ``field="bound"``: (centre-to-centre distance - sqrt(2) / 2 cells) x resolution, a
        lower bound on it); -resolution on obstacles.
      corners: ((H + 1) * (W + 1), 4) float: the field with a ring of -resolution around it
        (the outside of the map counts as an obstacle), and for each cell (i, j) of that
        ring-padded field the values at (i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1): one
        gather per bilinear lookup instead of four.
      resolution: () float, metres per cell.
      origin_xy: (2,) float, world position [m] of the map's bottom-left corner.
      gap_center_xy: (K, 2) float, world position [m] of each gap region's middle point.
      gap_width_m: (K,) float, each region's width [m].
      gap_valid: (K,) bool, which of the K region slots are real.
      discs: `gapjax.local.discs.Discs` (moving obstacles), or None for a static world.
      time_s: () float, the time [s] the discs are seen at (None without discs;
        `at_time` sets it).
      cell_floor: `CellFloor`, a static lower bound on ``resolution`` that lets the DWA read
        its arcs' clearance from small blocks (`gapjax.local.blocks`); None: unknown (the
        DWA looks every point up on its own).
    """

    clearance_m: jax.Array
    corners: jax.Array
    resolution: jax.Array
    origin_xy: jax.Array
    gap_center_xy: jax.Array
    gap_width_m: jax.Array
    gap_valid: jax.Array
    discs: Discs | None = None
    time_s: jax.Array | None = None
    cell_floor: CellFloor | None = None


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class CellFloor:
    """A lower bound [m] on a world's cell size, known when a program is traced (a static
    pytree node: worlds with different floors compile apart, and stack only when equal).

    `cell_floor_of` rounds resolutions down to a ladder of quarter powers of two, so that maps
    of nearby resolutions share programs."""

    metres: float


def cell_floor_of(resolution: float) -> CellFloor:
    """The `CellFloor` of a resolution [m]: the largest 2^(k/4) (k an integer) not above it."""
    if not resolution > 0:
        raise ValueError(f"resolution must be positive, got {resolution}")
    metres = 2.0 ** (math.floor(4 * math.log2(resolution) + 1e-9) / 4)
    return CellFloor(min(metres, float(resolution)))


FIELDS = ("squares", "bound")


def local_world(
    grid: Grid, gapmap=None, dtype=None, discs: Discs | None = None, field: str = "squares"
) -> LocalWorld:
    """The `LocalWorld` of ``grid`` with the gap regions of ``gapmap`` (a `gapjax.gaps.GapMap`
    of that grid), or with no gap regions when ``gapmap`` is None, and the moving ``discs``
    (seen at time 0) or none. ``field``: the clearance at each free cell centre, "squares"
    (the exact distance to the nearest obstacle cell's square) or "bound" (the distance to
    the nearest obstacle centre minus sqrt(2) / 2 cells, a lower bound on it)."""
    if field not in FIELDS:
        raise ValueError(f"field must be one of {FIELDS}, got {field!r}")
    dtype = dtype or jnp.result_type(float)
    res = np.asarray(grid.resolution).astype(dtype)  # numpy: eager jnp ops compile each
    clearance, corners = _fields(jnp.asarray(grid.occupied, bool), jnp.asarray(res), field)
    if gapmap is None:
        gap_xy, width, valid = np.zeros((1, 2), dtype), np.zeros(1, dtype), np.zeros(1, bool)
    else:
        center_ij = np.asarray(gapmap.region_middle_ij, float)
        gap_xy = cell_to_world(grid, center_ij).astype(dtype)
        width = (np.asarray(gapmap.region_width, float) * res).astype(dtype)
        valid = np.asarray(gapmap.region_valid, bool)
    origin = np.asarray(grid.origin_xy).astype(dtype)
    arrays = (res, origin, gap_xy, width, valid)
    floor = cell_floor_of(float(res))
    world = LocalWorld(clearance, corners, *(jax.device_put(a) for a in arrays), cell_floor=floor)
    if discs is None:
        return world
    discs = Discs(*(jnp.asarray(leaf, dtype) for leaf in discs))
    return world._replace(discs=discs, time_s=jnp.zeros((), dtype))


def at_time(world: LocalWorld, time_s) -> LocalWorld:
    """``world`` with its discs seen at ``time_s`` [s] (``world`` itself without discs)."""
    if world.discs is None:
        return world
    return world._replace(time_s=jnp.asarray(time_s, world.clearance_m.dtype))


@programs.jit(static_argnames="field")
def _fields(occupied, res, field: str):
    """(`LocalWorld.clearance_m`, `LocalWorld.corners`) of a grid."""
    if field == "squares":
        cells = square_distance_field(occupied).astype(res.dtype)
    else:
        cells = distance_field(occupied).astype(res.dtype) - SQUARE_REACH
    clearance = jnp.where(occupied, -res, cells * res)
    return clearance, corners_table(clearance, -res)


def corners_table(field: jax.Array, outside) -> jax.Array:
    """`LocalWorld.corners` of an (H, W) field: ((H + 1) * (W + 1), 4)."""
    ring = jnp.pad(field, 1, constant_values=outside)  # (H + 2, W + 2)
    quads = (ring[:-1, :-1], ring[:-1, 1:], ring[1:, :-1], ring[1:, 1:])
    height, width = field.shape
    return jnp.stack(quads, axis=-1).reshape((height + 1) * (width + 1), 4)


def grid_coordinates(world: LocalWorld, xy: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(row, col): world points ``xy`` (..., 2) [m] as continuous coordinates of the
    ring-padded field of `LocalWorld.corners`, where cell centres sit at integers and the
    map's cell (0, 0) at (1, 1). Rows grow downward (y up is row down)."""
    height = world.clearance_m.shape[0]
    per_m = 1.0 / world.resolution  # cells per metre
    col = (xy[..., 0] - world.origin_xy[0]) * per_m + 0.5
    row = (height + 0.5) - (xy[..., 1] - world.origin_xy[1]) * per_m
    return row, col


def clearance_at_grid(world: LocalWorld, row: jax.Array, col: jax.Array) -> jax.Array:
    """Bilinear interpolation of the ring-padded field at continuous `grid_coordinates`
    (row, col), clipped to the ring (a NaN coordinate reads the ring's corner): one gather of
    `LocalWorld.corners` per point."""
    height, width = world.clearance_m.shape
    (row, r0), (col, c0) = on_ring(row, height), on_ring(col, width)
    fr, fc = row - r0, col - c0  # in [0, 1]
    cells = (height + 1) * (width + 1)
    if cells <= 2 ** (jnp.finfo(row.dtype).nmant + 1):  # every index exact in the float type
        index = (r0 * (width + 1) + c0).astype(jnp.uint32)
    else:
        index = r0.astype(jnp.uint32) * (width + 1) + c0.astype(jnp.uint32)
    quad = take(jnp.asarray(world.corners), index)
    return bilinear(fr, fc, *(quad[..., k] for k in range(4)))


def on_ring(x: jax.Array, cells: int) -> tuple[jax.Array, jax.Array]:
    """(x clipped to the ring-padded field's [0, cells + 1], its quad index floor(x) capped at
    ``cells``) for a row (``cells`` = height) or column (width) coordinate; NaN reads 0."""
    # selects rather than jnp.clip / jnp.minimum, and the cell index formed in floats: XLA
    # emits NaN-propagating min / max and saturating float-to-int conversions otherwise,
    # about 7% of the DWA step (docs/decisions.md)
    x = _below(_above(x, 0.0), cells + 1.0)
    return x, _below(jnp.floor(x), cells)


def bilinear(fr, fc, top_left, top_right, bottom_left, bottom_right):
    """The bilinear blend of a quad's corner values at fractions (fr down, fc right)."""
    top = (1 - fc) * top_left + fc * top_right
    bottom = (1 - fc) * bottom_left + fc * bottom_right
    return (1 - fr) * top + fr * bottom


def _above(x, low):
    """``x`` where it is above ``low``, else ``low`` (NaN too)."""
    return jnp.where(x > low, x, low)


def _below(x, high):
    """``x`` where it is below ``high``, else ``high``."""
    return jnp.where(x < high, x, high)


def clearance_at(world: LocalWorld, xy: jax.Array) -> jax.Array:
    """Bilinear interpolation of ``world.clearance_m`` at world points ``xy`` (..., 2) [m].

    The field's samples sit at cell centres, and a ring of -resolution surrounds them one cell
    outside the map: points off the map read -resolution, and across the map's outer half
    cell the value falls toward it. Differentiable in ``xy`` (piecewise bilinear).
    """
    return clearance_at_grid(world, *grid_coordinates(world, xy))


def clearance_now(world: LocalWorld, xy: jax.Array) -> jax.Array:
    """`clearance_at` of the map, or less where a disc (at ``world.time_s``) is nearer."""
    clear = clearance_at(world, xy)
    if world.discs is None:
        return clear
    return jnp.minimum(clear, disc_clearance(world.discs, xy, world.time_s))
