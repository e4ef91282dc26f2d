"""The gap map of a grid (Sec 2.1, Fig 1b): gap cells, obstacle labels and gap regions.

`gap_map` is one array program: gap cells (`gapjax.gaps.cells`), obstacle components and gap
regions labelled together (`gapjax.core.components`), then per-region statistics
(`gapjax.gaps.regions`). Under the default "passage" reading the obstacles and the gap cells
are disjoint, so one labelling loop serves both.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import programs
from gapjax.core.components import label_components, label_disjoint
from gapjax.core.status import Status
from gapjax.gaps.cells import doubling_rounds, gap_cells, measure_runs
from gapjax.gaps.config import GapConfig
from gapjax.gaps.regions import region_geometry, region_stats

BORDER_LABEL = -2  # obstacle label of the virtual map border (``border="obstacle"``)


def obstacle_labels(occupied: jax.Array) -> jax.Array:
    """8-connected obstacle components: (H, W) int32, 0..n-1 on obstacles, -1 on free cells."""
    return label_components(occupied, 8)[0]


class GapMap(NamedTuple):
    """The gap map of one grid (a pytree; a leading batch axis under `jax.vmap`).

    Attributes:
      gap_mask: (H, W) bool, gap cells.
      gap_width: (H, W) float, narrowest qualifying width [cells]; 0 off-gap.
      gap_orientation: (H, W) int32, orientation 0..3 of that width; -1 off-gap.
      gap_middle_offset: (H, W, 2) float, (d_row, d_col) [cells] from the cell to the middle
        of its narrowest run (a half-integer multiple of the orientation's step); 0 off-gap.
      obstacle_label: (H, W) int32, 8-connected obstacle components 0..n-1 in raster order of
        their first cell (as `scipy.ndimage.label` minus 1); -1 on free cells.
      region_label: (H, W) int32, gap region 0..K-1 (raster order); -1 off-region (and for
        regions beyond the capacity K, see ``overflow``).
      region_center_ij: (K, 2) float, centroid (row, col) of the region's cells [cells]
        (may lie off the passage in a bent region).
      region_middle_ij: (K, 2) float, the region's middle point (row, col) [cells]: the middle
        of a narrowest cross-section (`gapjax.gaps.regions`); Eq 4's r and the DWA's gap
        centres use it.
      region_width: (K,) float, minimum cell width in the region [cells].
      region_orientation: (K, 2) float, unit vector (dx, dy) = (col, row) across the gap at the
        region's narrowest cell, from ``region_obstacles[:, 0]`` to ``region_obstacles[:, 1]``.
      region_cells: (K,) int32, number of cells.
      region_obstacles: (K, 2) int32, obstacle labels at the two ends of that narrowest run
        (equal for a door in one wall under "passage"; `BORDER_LABEL` for the virtual border;
        -1 for invalid slots).
      region_valid: (K,) bool, slot k holds a region.
      region_count: () int32, true number of regions (may exceed K).
      overflow: () bool, ``region_count > K``.
      status: () int32 `Status`: OK, or REGION_OVERFLOW (the regions beyond K unlabelled).
    """

    gap_mask: jax.Array
    gap_width: jax.Array
    gap_orientation: jax.Array
    gap_middle_offset: jax.Array
    obstacle_label: jax.Array
    region_label: jax.Array
    region_center_ij: jax.Array
    region_middle_ij: jax.Array
    region_width: jax.Array
    region_orientation: jax.Array
    region_cells: jax.Array
    region_obstacles: jax.Array
    region_valid: jax.Array
    region_count: jax.Array
    overflow: jax.Array
    status: jax.Array


def _check_grid(occupied) -> jax.Array:
    occupied = jnp.asarray(occupied)
    if occupied.ndim != 2 or occupied.size == 0:
        raise ValueError(
            f"gap_map expects one non-empty (H, W) grid, got shape {occupied.shape}; "
            "use jax.vmap for batches"
        )
    return occupied.astype(bool)


def _extended_grid(occupied: jax.Array, border: str) -> jax.Array:
    """The grid the runs are measured on (with a virtual border ring)."""
    return occupied if border == "open" else jnp.pad(occupied, 1, constant_values=True)


def _extended_labels(labels: jax.Array, border: str) -> jax.Array:
    """Flat obstacle label table of `_extended_grid` (the ring has `BORDER_LABEL`)."""
    if border == "open":
        return labels.ravel()
    return jnp.pad(labels, 1, constant_values=BORDER_LABEL).ravel()


def _crop(x: jax.Array, border: str) -> jax.Array:
    return x if border == "open" else x[..., 1:-1, 1:-1]


@programs.jit(static_argnames="config")
def gap_map(occupied: jax.Array, config: GapConfig) -> GapMap:
    """Gap cells, obstacle labels and gap regions of one grid (Sec 2.1, Fig 1b).

    Args:
      occupied: (H, W) bool, True = obstacle (traced; batch with `jax.vmap`).
      config: `GapConfig` (static).

    Returns:
      `GapMap`. Not differentiable (a geometric query on a boolean map).
    """
    occupied = _check_grid(occupied)
    dtype = jnp.result_type(float)
    grid = _extended_grid(occupied, config.border)
    rounds = doubling_rounds(config, grid.shape)
    big = 2**rounds  # step counts saturate here: ">= big" means far or no obstacle
    runs = measure_runs(grid, rounds, big)
    if config.reading == "literal":  # gap cells need the obstacle labels first
        labels = obstacle_labels(occupied)
        labels_flat = _extended_labels(labels, config.border)
        orientation, gap_width, offset = gap_cells(runs, grid, labels_flat, config, big, dtype)
        orientation, gap_width = _crop(orientation, config.border), _crop(gap_width, config.border)
        gap_mask = orientation >= 0
        components = label_components(gap_mask, 8)
    else:  # obstacles and gap cells are disjoint: label both in one loop
        orientation, gap_width, offset = gap_cells(runs, grid, None, config, big, dtype)
        orientation, gap_width = _crop(orientation, config.border), _crop(gap_width, config.border)
        gap_mask = orientation >= 0
        (labels, _), components = label_disjoint((occupied, gap_mask), 8)
        labels_flat = _extended_labels(labels, config.border)
    offset = offset if config.border == "open" else offset[1:-1, 1:-1]
    regions = region_stats(components, gap_mask, gap_width, offset, config.max_regions, dtype)
    pad = 0 if config.border == "open" else 1
    unit, obstacles = region_geometry(regions, orientation, runs, labels_flat, pad, dtype)
    overflow = regions.count > config.max_regions
    return GapMap(
        gap_mask=gap_mask,
        gap_width=gap_width,
        gap_orientation=orientation,
        gap_middle_offset=offset,
        obstacle_label=labels,
        region_label=regions.label,
        region_center_ij=regions.center_ij,
        region_middle_ij=regions.middle_ij,
        region_width=regions.width,
        region_orientation=unit,
        region_cells=regions.cells,
        region_obstacles=obstacles,
        region_valid=regions.valid,
        region_count=regions.count,
        overflow=overflow,
        status=jnp.where(overflow, Status.REGION_OVERFLOW, Status.OK).astype(jnp.int32),
    )


def regions_to_records(result: GapMap) -> list[dict]:
    """Valid regions of one (unbatched) `GapMap` as JSON-ready dicts (eager Python).

    Each dict: ``center`` [x, y] (cells, x = column; the region's middle point
    ``region_middle_ij``), ``centroid`` [x, y] (the mean of its cells), ``width`` (cells),
    ``cells`` (count), ``orientation`` [dx, dy] (unit, across the gap), ``obstacles``
    [a, b] (labels) and ``label`` (the region's index in ``region_label``).
    """
    valid = np.asarray(result.region_valid)
    if valid.ndim != 1:
        raise ValueError(f"regions_to_records expects one GapMap, got region_valid {valid.shape}")
    center = np.asarray(result.region_middle_ij, dtype=float)
    centroid = np.asarray(result.region_center_ij, dtype=float)
    width = np.asarray(result.region_width, dtype=float)
    orient = np.asarray(result.region_orientation, dtype=float)
    cells = np.asarray(result.region_cells)
    obstacles = np.asarray(result.region_obstacles)
    return [
        {
            "label": int(k),
            "center": [float(center[k, 1]), float(center[k, 0])],
            "centroid": [float(centroid[k, 1]), float(centroid[k, 0])],
            "width": float(width[k]),
            "cells": int(cells[k]),
            "orientation": [float(orient[k, 0]), float(orient[k, 1])],
            "obstacles": [int(obstacles[k, 0]), int(obstacles[k, 1])],
        }
        for k in np.flatnonzero(valid)
    ]
