"""What the local planner sees of a map: a clearance field in metres and the gap regions.

`LocalWorld` is a pytree of arrays (batch it with a leading axis under `jax.vmap`); build it
eagerly with `local_world`. Positions are world metres (x right, y up, as `gapjax.maps.Grid`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.maps.grid import Grid, cell_to_world, distance_field


class LocalWorld(NamedTuple):
    """The local planner's view of one map.

    Attributes:
      clearance_m: (H, W) float, a lower bound on the distance [m] from each cell centre to the
        nearest obstacle cell's square: (centre-to-centre distance - sqrt(2) / 2 cells) x
        resolution (a square's points lie within sqrt(2) / 2 cells of its centre); negative
        on obstacles.
      resolution: () float, metres per cell.
      origin_xy: (2,) float, world position [m] of the map's bottom-left corner.
      gap_center_xy: (K, 2) float, world position [m] of each gap region's middle point.
      gap_width_m: (K,) float, each region's width [m].
      gap_valid: (K,) bool, which of the K region slots are real.
    """

    clearance_m: jax.Array
    resolution: jax.Array
    origin_xy: jax.Array
    gap_center_xy: jax.Array
    gap_width_m: jax.Array
    gap_valid: jax.Array


def local_world(grid: Grid, gapmap=None, dtype=None) -> LocalWorld:
    """The `LocalWorld` of ``grid`` with the gap regions of ``gapmap`` (a `gapjax.gaps.GapMap`
    of that grid), or with no gap regions when ``gapmap`` is None."""
    dtype = dtype or jnp.result_type(float)
    res = jnp.asarray(grid.resolution, dtype)
    centres = distance_field(grid.occupied).astype(dtype)
    clearance = jnp.where(grid.occupied, -res, (centres - math.sqrt(0.5)) * res)
    if gapmap is None:
        gap_xy, width, valid = jnp.zeros((1, 2), dtype), jnp.zeros(1, dtype), jnp.zeros(1, bool)
    else:
        gap_xy = cell_to_world(grid, jnp.asarray(gapmap.region_center_ij, dtype)).astype(dtype)
        width = jnp.asarray(gapmap.region_width, dtype) * res
        valid = jnp.asarray(gapmap.region_valid, bool)
    origin = jnp.asarray(grid.origin_xy, dtype)
    return LocalWorld(clearance, res, origin, gap_xy, width, valid)


def clearance_at(world: LocalWorld, xy: jax.Array) -> jax.Array:
    """Bilinear interpolation of ``world.clearance_m`` at world points ``xy`` (..., 2) [m].

    The field's samples sit at cell centres; points off the map read -resolution (outside
    the map counts as an obstacle). Differentiable in ``xy`` (piecewise bilinear).
    """
    height, width = world.clearance_m.shape
    col = (xy[..., 0] - world.origin_xy[0]) / world.resolution - 0.5
    row = (height - 0.5) - (xy[..., 1] - world.origin_xy[1]) / world.resolution
    inside = (row >= -0.5) & (row <= height - 0.5) & (col >= -0.5) & (col <= width - 0.5)
    row = jnp.clip(row, 0.0, height - 1.0)
    col = jnp.clip(col, 0.0, width - 1.0)
    r0 = jnp.clip(jnp.floor(row), 0, max(height - 2, 0)).astype(jnp.int32)
    c0 = jnp.clip(jnp.floor(col), 0, max(width - 2, 0)).astype(jnp.int32)
    fr, fc = row - r0, col - c0  # in [0, 1]
    r1 = jnp.minimum(r0 + 1, height - 1)
    c1 = jnp.minimum(c0 + 1, width - 1)
    field = jnp.asarray(world.clearance_m)
    top = (1 - fc) * field[r0, c0] + fc * field[r0, c1]
    bottom = (1 - fc) * field[r1, c0] + fc * field[r1, c1]
    value = (1 - fr) * top + fr * bottom
    return jnp.where(inside, value, -world.resolution)
