"""Reference gap maps: the definition as explicit Python loops, and a scipy.ndimage version.

`oracle_gap_map` walks each run cell by cell (slow; the definition of Sec 2.1 as
`gapjax.gaps` reads it); `scipy_gap_map` computes the same fields with vectorized numpy and
`scipy.ndimage` (labels, sums, minima), independent of the JAX implementation. Both return
dicts with the `gapjax.gaps.GapMap` field names. ``config`` is a `gapjax.gaps.GapConfig`.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from scipy import ndimage

from gapjax.core.grid_ops import DIRECTIONS
from gapjax.gaps.cells import STEP_LENGTHS, STEPS_IJ  # the orientation convention
from gapjax.gaps.gapmap import BORDER_LABEL


def bfs_labels(mask: np.ndarray) -> np.ndarray:
    """8-connected components by breadth-first search, raster order of first cell; -1 off."""
    height, width = mask.shape
    labels = np.full(mask.shape, -1, dtype=np.int64)
    count = 0
    for i in range(height):
        for j in range(width):
            if not mask[i, j] or labels[i, j] >= 0:
                continue
            labels[i, j] = count
            queue = collections.deque([(i, j)])
            while queue:
                a, b = queue.popleft()
                for di, dj in DIRECTIONS:
                    p, q = a + di, b + dj
                    if 0 <= p < height and 0 <= q < width and mask[p, q] and labels[p, q] < 0:
                        labels[p, q] = count
                        queue.append((p, q))
            count += 1
    return labels


def _walk(grid: np.ndarray, i: int, j: int, di: int, dj: int):
    """Steps from (i, j) along (di, dj) to the first obstacle cell, and that cell; None if off."""
    height, width = grid.shape
    steps = 0
    while True:
        steps += 1
        i, j = i + di, j + dj
        if not (0 <= i < height and 0 <= j < width):
            return None
        if grid[i, j]:
            return steps, (i, j)


def _oracle_cell(grid, labels_ext, i, j, config):
    """(width, orientation, back end, forward end) of the narrowest qualifying run, or None."""
    best = None
    for k, (di, dj) in enumerate(STEPS_IJ):
        back, fwd = _walk(grid, i, j, -di, -dj), _walk(grid, i, j, di, dj)
        if back is None or fwd is None:
            continue
        width = (back[0] + fwd[0] - 1) * STEP_LENGTHS[k]
        if not config.min_passable_cells <= width <= config.max_gap_cells:
            continue
        if config.reading == "literal":
            if labels_ext[back[1]] == labels_ext[fwd[1]]:
                continue
        else:
            pdi, pdj = STEPS_IJ[(k + 2) % 4]
            sides = [_walk(grid, i, j, -pdi, -pdj), _walk(grid, i, j, pdi, pdj)]
            finite = [s[0] for s in sides if s is not None]
            if finite:
                depth = (min(finite) - 1) * STEP_LENGTHS[(k + 2) % 4]
                if not depth >= config.depth_factor * width:
                    continue
        if best is None or width < best[0]:
            best = (width, k, back[1], fwd[1])
    return best


def oracle_gap_map(occupied: np.ndarray, config) -> dict:
    """The gap-map definition as explicit loops (slow; the test oracle). Fields as `GapMap`."""
    occ = np.asarray(occupied, dtype=bool)
    height, width = occ.shape
    labels = bfs_labels(occ)
    pad = 0 if config.border == "open" else 1
    grid = np.pad(occ, pad, constant_values=True)
    labels_ext = np.pad(labels, pad, constant_values=BORDER_LABEL)
    out = {
        "gap_mask": np.zeros(occ.shape, bool),
        "gap_width": np.zeros(occ.shape),
        "gap_orientation": np.full(occ.shape, -1),
        "gap_middle_offset": np.zeros((*occ.shape, 2)),
    }
    ends = {}
    for i in range(height):
        for j in range(width):
            if occ[i, j]:
                continue
            best = _oracle_cell(grid, labels_ext, i + pad, j + pad, config)
            if best is not None:
                out["gap_mask"][i, j] = True
                out["gap_width"][i, j], out["gap_orientation"][i, j] = best[0], best[1]
                run_middle = (np.asarray(best[2]) + np.asarray(best[3])) / 2 - pad
                out["gap_middle_offset"][i, j] = run_middle - (i, j)
                ends[i, j] = (labels_ext[best[2]], labels_ext[best[3]])
    out["obstacle_label"] = labels
    out.update(_oracle_regions(out, ends, config.max_regions))
    return out


def _empty_regions(labels: np.ndarray, count: int, k_max: int) -> dict:
    """Region fields of a reference implementation, zero-filled for its loops to fill in."""
    return {
        "region_label": np.where(labels < k_max, labels, -1),
        "region_center_ij": np.zeros((k_max, 2)),
        "region_middle_ij": np.zeros((k_max, 2)),
        "region_width": np.zeros(k_max),
        "region_orientation": np.zeros((k_max, 2)),
        "region_cells": np.zeros(k_max, dtype=np.int64),
        "region_obstacles": np.full((k_max, 2), -1),
        "region_valid": np.arange(k_max) < count,
        "region_count": count,
        "overflow": count > k_max,
    }


def _oracle_regions(cells: dict, ends: dict, k_max: int) -> dict:
    """Per-region statistics by loops over the region labelling."""
    labels = bfs_labels(cells["gap_mask"])
    count = int(labels.max()) + 1 if labels.size else 0
    members = collections.defaultdict(list)
    for i, j in zip(*np.nonzero(labels >= 0), strict=True):  # raster order
        members[labels[i, j]].append((i, j))
    out = _empty_regions(labels, count, k_max)
    for r in range(min(count, k_max)):
        cell_list = members[r]
        rep = middle_cell(cells, cell_list)
        di, dj = STEPS_IJ[cells["gap_orientation"][rep]]
        norm = math.hypot(di, dj)
        out["region_center_ij"][r] = np.mean(np.asarray(cell_list, dtype=float), axis=0)
        out["region_width"][r] = cells["gap_width"][rep]
        out["region_orientation"][r] = (dj / norm, di / norm)
        out["region_cells"][r] = len(cell_list)
        out["region_obstacles"][r] = ends[rep]
        out["region_middle_ij"][r] = np.asarray(rep, float) + cells["gap_middle_offset"][rep]
    return out


def middle_cell(cells: dict, cell_list) -> tuple[int, int]:
    """The cell of a region's middle cross-section: of its narrowest cells, the one whose run
    middle is nearest their mean (ties: first in raster order), by a loop over the cells."""
    narrowest = min(cells["gap_width"][c] for c in cell_list)
    candidates = [c for c in cell_list if cells["gap_width"][c] == narrowest]
    doubled = {c: 2 * (np.asarray(c, float) + cells["gap_middle_offset"][c]) for c in candidates}
    total = np.sum(list(doubled.values()), axis=0)
    return min(candidates, key=lambda c: float(np.sum((len(candidates) * doubled[c] - total) ** 2)))


def _scipy_middles(cells: dict, labels: np.ndarray, n: int) -> np.ndarray:
    """(middle points, flat middle cells) of regions 0..n-1 as `middle_cell`, vectorized."""
    width = cells["gap_width"]
    flat_labels = labels.ravel()
    inside = (flat_labels >= 0) & (flat_labels < n)
    narrowest = ndimage.minimum(width, labels, np.arange(n)) if n else np.zeros(0)
    at_min = inside & (width.ravel() == np.asarray(narrowest)[np.where(inside, flat_labels, 0)])
    ids = np.flatnonzero(at_min)
    region = flat_labels[ids]
    rows, cols = np.divmod(ids, labels.shape[1])
    doubled = 2 * (np.stack([rows, cols], -1) + cells["gap_middle_offset"].reshape(-1, 2)[ids])
    count = np.bincount(region, minlength=n)
    sums = np.stack([np.bincount(region, doubled[:, c], minlength=n) for c in (0, 1)], -1)
    distance = np.sum((count[region, None] * doubled - sums[region]) ** 2, axis=-1)
    order = np.lexsort((ids, distance, region))
    first = order[np.searchsorted(region[order], np.arange(n))]
    return doubled[first] / 2, ids[first]


def _np_steps(obstacle: np.ndarray, axis_len: int) -> tuple[np.ndarray, np.ndarray]:
    """Steps along axis 0 to the nearest obstacle behind / ahead; inf if none."""
    pos = np.arange(axis_len, dtype=float)[:, None]
    last = np.maximum.accumulate(np.where(obstacle, pos, -np.inf), axis=0)
    nxt = np.minimum.accumulate(np.where(obstacle, pos, np.inf)[::-1], axis=0)[::-1]
    return pos - last, nxt - pos


def _np_orientation(occ: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(back, fwd) steps along orientation k via transposes and a skew (diagonals -> columns)."""
    height, width = occ.shape
    if k == 2:
        return _np_steps(occ, height)
    if k == 0:
        back, fwd = _np_steps(occ.T, width)
        return back.T, fwd.T
    view = occ if k == 3 else occ[:, ::-1]
    rows, cols = np.indices(view.shape)
    skew = np.zeros((height, width + height - 1), dtype=bool)
    skew[rows, rows + cols] = view
    back, fwd = (a[rows, rows + cols] for a in _np_steps(skew, height))
    return (back, fwd) if k == 3 else (back[:, ::-1], fwd[:, ::-1])


def scipy_gap_map(occupied: np.ndarray, config) -> dict:
    """Vectorized numpy runs + `scipy.ndimage` labelling and region statistics (the peer)."""
    occ = np.asarray(occupied, dtype=bool)
    structure = np.ones((3, 3), dtype=bool)
    labels = ndimage.label(occ, structure)[0] - 1
    pad = 0 if config.border == "open" else 1
    grid = np.pad(occ, pad, constant_values=True)
    labels_ext = np.pad(labels, pad, constant_values=BORDER_LABEL)
    runs = [_np_orientation(grid, k) for k in range(4)]
    widths, ends, ok, offsets = [], [], [], []
    rows, cols = np.indices(grid.shape)
    for k, (back, fwd) in enumerate(runs):
        width = (back + fwd - 1) * STEP_LENGTHS[k]
        di, dj = STEPS_IJ[k]
        closed = np.isfinite(width)
        b = np.where(closed, back, 0).astype(int)
        f = np.where(closed, fwd, 0).astype(int)
        end = (labels_ext[rows - b * di, cols - b * dj], labels_ext[rows + f * di, cols + f * dj])
        if config.reading == "literal":
            adjacent = end[0] != end[1]
        else:
            pb, pf = runs[(k + 2) % 4]
            depth = (np.minimum(pb, pf) - 1) * STEP_LENGTHS[(k + 2) % 4]
            with np.errstate(invalid="ignore"):
                adjacent = depth >= config.depth_factor * width
        in_range = (width >= config.min_passable_cells) & (width <= config.max_gap_cells)
        ok.append(closed & in_range & adjacent & ~grid)
        widths.append(np.where(closed, width, np.inf))
        ends.append(end)
        offsets.append((f - b)[..., None] / 2 * np.asarray((di, dj), float))
    crop = (slice(pad, grid.shape[0] - pad), slice(pad, grid.shape[1] - pad))
    ok = np.stack(ok)[(slice(None), *crop)]
    masked = np.where(ok, np.stack(widths)[(slice(None), *crop)], np.inf)
    orientation = np.where(ok.any(0), np.argmin(masked, axis=0), -1)
    gap_mask = orientation >= 0
    out = {
        "gap_mask": gap_mask,
        "gap_width": np.where(gap_mask, masked.min(axis=0), 0.0),
        "gap_orientation": orientation,
        "gap_middle_offset": np.where(
            gap_mask[..., None],
            np.take_along_axis(
                np.stack(offsets)[(slice(None), *crop)],
                np.maximum(orientation, 0)[None, ..., None],
                0,
            )[0],
            0.0,
        ),
        "obstacle_label": labels,
    }
    end_maps = [np.stack([e[s][crop] for e in ends]) for s in (0, 1)]
    out.update(_scipy_regions(out, end_maps, config.max_regions))
    return out


def _scipy_regions(cells: dict, end_maps, k_max: int) -> dict:
    """Region statistics with `scipy.ndimage` (label, sum, minimum) on the gap mask."""
    labels, count = ndimage.label(cells["gap_mask"], np.ones((3, 3), dtype=bool))
    labels = labels - 1
    n = min(count, k_max)
    index = np.arange(n)
    width = cells["gap_width"]
    middles, first = _scipy_middles(cells, labels, n)
    k = cells["gap_orientation"].ravel()[first]
    steps = np.asarray(STEPS_IJ, dtype=float)[k][:, ::-1]
    out = _empty_regions(labels, count, k_max)
    if n:
        out["region_center_ij"][:n] = ndimage.center_of_mass(labels >= 0, labels, index)
        out["region_width"][:n] = ndimage.minimum(width, labels, index)
        out["region_orientation"][:n] = steps / np.linalg.norm(steps, axis=1, keepdims=True)
        out["region_cells"][:n] = ndimage.sum_labels(labels >= 0, labels, index)
        for s in (0, 1):
            out["region_obstacles"][:n, s] = end_maps[s].reshape(4, -1)[k, first]
        out["region_middle_ij"][:n] = middles
    return out
