"""Gap cells (Sec 2.1, Fig 1b): free runs between obstacles along four line orientations.

A free cell is a *gap cell* when, along one of four orientations, the free run through it ends
on obstacle cells on both sides, its width lies in ``[min_passable, max_gap]`` and the two ends
are "adjacent obstacles" (`GapConfig.reading`).

Orientation ``k`` in 0..3 is the line at ``45 k`` degrees in the cell frame (x = column to the
right, y = row downwards): unit steps ``(d_row, d_col)`` = `STEPS_IJ`. Widths are in cells:
the number of free cells of the run times the step length (1 or sqrt 2), so a 3-cell gap
between two blocks has width 3. Runs to the nearest obstacle along the 8 directions come
from min-plus doubling of shifted arrays, only as far as ``max_gap`` and the depth test of
the "passage" reading need.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core.gather import take
from gapjax.core.grid_ops import shift
from gapjax.gaps.config import GapConfig

# Unit steps (d_row, d_col) of orientations k = 0..3 (0, 45, 90, 135 degrees).
STEPS_IJ = ((0, 1), (1, 1), (1, 0), (1, -1))
STEP_LENGTHS = (1.0, math.sqrt(2.0), 1.0, math.sqrt(2.0))


class Runs(NamedTuple):
    """Per-orientation run data: tuples over k = 0..3 of (H, W) step counts (uint8/int32)."""

    back: tuple  # steps to the obstacle behind (-step k); saturated at ``big`` if far / none
    fwd: tuple  # steps to the obstacle ahead (+step k)


def _ray_steps(obstacle: jax.Array, di: int, dj: int, rounds: int, big: int) -> jax.Array:
    """Steps from each cell along (di, dj) to the first obstacle cell (0 on obstacles).

    Min-plus doubling: after ``rounds`` rounds the count is exact below ``2**rounds`` and
    ``big`` beyond (or when the ray leaves the grid first).
    """
    dtype = jnp.uint8 if 2 * big <= 255 else jnp.int32  # less memory traffic when small
    steps = jnp.where(obstacle, 0, big).astype(dtype)
    for r in range(rounds):
        s = 2**r
        steps = jnp.minimum(steps, shift(steps, -s * di, -s * dj, big) + s)
    return jnp.minimum(steps, big)


def measure_runs(occupied: jax.Array, rounds: int, big: int) -> Runs:
    """Steps to the obstacles on both sides of every cell, for the four orientations."""
    back = tuple(_ray_steps(occupied, -di, -dj, rounds, big) for di, dj in STEPS_IJ)
    fwd = tuple(_ray_steps(occupied, di, dj, rounds, big) for di, dj in STEPS_IJ)
    return Runs(back, fwd)


def doubling_rounds(config: GapConfig, shape: tuple[int, int]) -> int:
    """Rounds after which every run that can matter is measured exactly.

    A side >= cap makes the width exceed ``max_gap`` (so the run is no gap whatever its exact
    length) and a perpendicular depth >= cap passes the depth test for any width <= max_gap.
    """
    cap = max(
        math.floor(config.max_gap_cells), math.ceil(config.depth_factor * config.max_gap_cells)
    )
    needed = max(1, math.ceil(math.log2(cap + 2)))
    return min(needed, max(1, math.ceil(math.log2(max(shape) + 2))))


def end_cells(steps: jax.Array, k, sign: int, ij: tuple[jax.Array, jax.Array], width: int):
    """Flat index of the end obstacle ``steps`` cells from ``ij`` along ``sign`` x step k."""
    step_i = jnp.asarray([d[0] for d in STEPS_IJ], dtype=jnp.int32)[k]
    step_j = jnp.asarray([d[1] for d in STEPS_IJ], dtype=jnp.int32)[k]
    steps = steps.astype(jnp.int32)
    return (ij[0] + sign * steps * step_i) * width + ij[1] + sign * steps * step_j


def _orientation_ok(runs: Runs, k: int, grid, labels_flat, config: GapConfig, big: int, dtype):
    """Width [cells] along orientation k and whether it makes each cell a gap cell."""
    back, fwd = runs.back[k], runs.fwd[k]
    closed = (back < big) & (fwd < big)
    width = (back.astype(jnp.int32) + fwd - 1).astype(dtype) * STEP_LENGTHS[k]
    ok = closed & ~grid & (width >= config.min_passable_cells) & (width <= config.max_gap_cells)
    if config.reading == "literal":  # the two end obstacles are different components
        height, grid_width = grid.shape
        ij = jnp.meshgrid(jnp.arange(height), jnp.arange(grid_width), indexing="ij")
        back_end = end_cells(jnp.where(closed, back, 0), k, -1, ij, grid_width)
        fwd_end = end_cells(jnp.where(closed, fwd, 0), k, 1, ij, grid_width)
        ends = (back_end, fwd_end)
        return width, ok & (take(labels_flat, ends[0]) != take(labels_flat, ends[1]))
    perp = (k + 2) % 4  # "passage": free depth >= depth_factor x width on both sides
    depth_steps = jnp.minimum(runs.back[perp], runs.fwd[perp])
    depth = (depth_steps.astype(jnp.int32) - 1).astype(dtype) * STEP_LENGTHS[perp]
    deep = (depth_steps >= big) | (depth >= jnp.asarray(config.depth_factor, dtype) * width)
    return width, ok & deep


def gap_cells(runs: Runs, grid, labels_flat, config: GapConfig, big: int, dtype):
    """Narrowest qualifying orientation (ties: lowest k; -1 where none), its width, and the
    offset (d_row, d_col) [cells] from each cell to the middle of that run ((H, W, 2); 0
    off-gap): the run ends ``back`` and ``fwd`` steps away, so its middle lies
    ``(fwd - back) / 2`` steps along the orientation."""
    best_width = jnp.full(grid.shape, jnp.inf, dtype)
    best_k = jnp.full(grid.shape, -1, jnp.int32)
    small = jnp.int16 if big < 2**14 else jnp.int32  # less memory traffic
    best_rows = jnp.zeros(grid.shape, small)  # 2 x offset to the run middle, rows
    best_cols = jnp.zeros(grid.shape, small)  # and columns
    for k in range(4):
        width, ok = _orientation_ok(runs, k, grid, labels_flat, config, big, dtype)
        better = ok & (width < best_width)
        best_width = jnp.where(better, width, best_width)
        best_k = jnp.where(better, k, best_k)
        diff = runs.fwd[k].astype(small) - runs.back[k].astype(small)
        d_row, d_col = STEPS_IJ[k]
        best_rows = jnp.where(better, diff * d_row, best_rows) if d_row else best_rows
        best_cols = jnp.where(better, diff * d_col, best_cols)
    offset = jnp.stack([best_rows, best_cols], axis=-1).astype(dtype) / 2
    return best_k, jnp.where(best_k >= 0, best_width, 0).astype(dtype), offset
