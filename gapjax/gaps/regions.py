"""Gap regions: 8-connected components of gap cells, their middle point, width, orientation
and the two obstacles they separate.

A region's middle point is the middle of one of its narrowest cross-sections: among the
cells of minimum width, the one whose run middle lies nearest the mean of those run middles
(ties: lowest raster index). Unlike the centroid of the cells, it lies in the passage even
when the region is bent. The region's orientation and end obstacles are read at that cell.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core.gather import segment_op, take
from gapjax.gaps.cells import STEPS_IJ, Runs, end_cells


class Regions(NamedTuple):
    label: jax.Array
    center_ij: jax.Array
    width: jax.Array
    cells: jax.Array
    rep: jax.Array  # (K,) flat index of the cell whose run is the middle cross-section
    middle_ij: jax.Array  # (K, 2) middle of the narrowest cross-section [cells]
    valid: jax.Array
    count: jax.Array


def region_stats(components, gap_mask, gap_width, middle_offset, k_max: int, dtype):
    """Per-region centroid, minimum width, size, narrowest cell and middle point (`Regions`).

    ``components`` is the ``(labels, count)`` pair of `label_components` of ``gap_mask``;
    ``middle_offset`` the (H, W, 2) offsets of `gapjax.gaps.cells.gap_cells`.
    """
    labels, count = components
    seg = jnp.where((labels >= 0) & (labels < k_max), labels, k_max).ravel()  # k_max: none
    height, width = gap_mask.shape
    ii, jj = jnp.meshgrid(jnp.arange(height), jnp.arange(width), indexing="ij")
    # the narrowest type no moment sum can overflow (int16 halves the scatter traffic)
    bound = max(height, width) * gap_mask.size
    moment_type = jnp.int16 if bound < 2**15 else jnp.int32 if bound < 2**31 else dtype
    moments = jnp.stack([jnp.ones(gap_mask.size, int), ii.ravel(), jj.ravel()], axis=-1)
    sums = segment_op("sum", k_max)(moments.astype(moment_type), seg).astype(dtype)
    cells = sums[:, 0].astype(jnp.int32)
    valid = jnp.arange(k_max) < count
    center = jnp.where(valid[:, None], sums[:, 1:] / jnp.maximum(sums[:, :1], 1), 0)
    min_width = segment_op("min", k_max)(gap_width.ravel(), seg)
    at_min = gap_width.ravel() == take(jnp.append(min_width, jnp.inf), seg)
    run_middle = jnp.stack([ii.ravel(), jj.ravel()], -1).astype(dtype) + middle_offset.reshape(
        -1, 2
    )
    rep = _middle_cell(run_middle, at_min, seg, k_max, dtype)
    middle = jnp.stack([take(run_middle[:, c], rep) for c in (0, 1)], axis=-1)
    region_label = jnp.where(seg < k_max, seg, -1).reshape(gap_mask.shape).astype(jnp.int32)
    width_out = jnp.where(valid, min_width, 0).astype(dtype)
    middle = jnp.where(valid[:, None], middle, 0).astype(dtype)
    return Regions(region_label, center.astype(dtype), width_out, cells, rep, middle, valid, count)


def _middle_cell(run_middle, at_min, seg, k_max: int, dtype) -> jax.Array:
    """(K,) flat index of the narrowest cell whose run middle is nearest the mean of the
    narrowest cells' run middles (0 for empty slots).

    Distances compare ``n * 2 m - sum(2 m)`` (n narrowest cells, run middles m): integer
    values, so symmetric ties compare equal (exact below 2**24 in float32, 2**53 in
    float64); ties go to the lowest raster index."""
    seg = jnp.where(at_min, seg, k_max)
    doubled = 2 * run_middle  # run middles are half-integers
    ones = jnp.ones_like(doubled[:, :1])
    sums = segment_op("sum", k_max)(jnp.concatenate([ones, doubled], axis=1), seg)
    sums = jnp.append(sums, jnp.zeros((1, 3), dtype), axis=0)  # row k_max: no region
    n = take(sums[:, 0], seg)
    gap = [n * doubled[:, c] - take(sums[:, c + 1], seg) for c in (0, 1)]
    distance = jnp.where(seg < k_max, gap[0] * gap[0] + gap[1] * gap[1], jnp.inf)
    nearest = segment_op("min", k_max)(distance, seg)
    flat = jnp.arange(seg.shape[0], dtype=jnp.int32)
    is_nearest = distance == take(jnp.append(nearest, jnp.inf), seg)
    pick = segment_op("min", k_max)(jnp.where(is_nearest, flat, seg.shape[0]), seg)
    return jnp.where(pick < seg.shape[0], pick, 0)


def region_geometry(regions: Regions, orientation, runs: Runs, labels_flat, pad: int, dtype):
    """Orientation unit vectors (K, 2) and end obstacle labels (K, 2) at each narrowest cell."""
    height, width = orientation.shape
    rep = jnp.where(regions.valid, regions.rep, 0)
    k = jnp.maximum(take(orientation.ravel(), rep), 0)
    steps = np.asarray([(dj, di) for di, dj in STEPS_IJ], dtype=np.float64)
    unit = jnp.asarray(steps / np.linalg.norm(steps, axis=1, keepdims=True), dtype=dtype)[k]
    ij = (rep // width + pad, rep % width + pad)  # in the (bordered) grid the runs measured
    ext_width = width + 2 * pad
    ext_rep = ij[0] * ext_width + ij[1]
    ends = []
    for sign, side in ((-1, runs.back), (1, runs.fwd)):
        # K lookups per orientation, then pick k: no (4, H, W) stack of the run planes
        per_k = [take(plane.ravel(), ext_rep).astype(jnp.int32) for plane in side]
        at_rep = jnp.select([k == o for o in range(3)], per_k[:3], per_k[3])
        ends.append(take(labels_flat, end_cells(at_rep, k, sign, ij, ext_width)))
    valid = regions.valid[:, None]
    obstacles = jnp.where(valid, jnp.stack(ends, axis=-1), -1).astype(jnp.int32)
    return jnp.where(valid, unit, 0), obstacles
