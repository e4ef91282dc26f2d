"""Inputs shared by the tests, the benchmarks and the studies: cut from the copied map files,
or drawn on the host (the gap search study's walls with gaps)."""

from __future__ import annotations

import os
import pathlib

import numpy as np
import scipy.ndimage

# planning-datasets "walls with gaps" files copied under tests/data/mpd (see SOURCES.md)
MPD_FILES = ("alternating_gaps_032_moore_c8.npz", "shifting_gaps_032_moore_c8.npz")


def checkout_root() -> pathlib.Path:
    """The gapjax checkout the notebooks and scripts read their data and committed results
    from: ``GAPJAX_ROOT``, else the first folder at or above the working directory that holds
    both tests/data/ and sweeps/results/."""
    if "GAPJAX_ROOT" in os.environ:
        return pathlib.Path(os.environ["GAPJAX_ROOT"])
    here = pathlib.Path.cwd().resolve()
    for folder in (here, *here.parents):
        if (folder / "tests" / "data").is_dir() and (folder / "sweeps" / "results").is_dir():
            return folder
    raise FileNotFoundError("run inside a gapjax checkout (no tests/data/ and sweeps/results/)")


def mpd_crops(mpd_dir, count: int) -> np.ndarray:
    """(count, 30, 30) bool obstacle grids: the interiors of the train, validation and test
    maps of `MPD_FILES`, in that order (True = obstacle)."""
    maps = []
    for name in MPD_FILES:
        with np.load(pathlib.Path(mpd_dir) / name) as data:
            maps.extend(data[f"arr_{i}"] for i in (0, 4, 8))
    return np.concatenate(maps)[:count, 1:31, 1:31] < 0.5


def wall_map(rng, size, walls, gaps, gap_cells, clutter, thickness=2):
    """A bordered ``size`` x ``size`` grid with vertical walls pierced by gaps, clutter
    squares, start left of the first wall and goal right of the last (4-connected).

    Args:
      rng: numpy Generator; walls, gaps, gap_cells, clutter: inclusive (low, high) ranges of
      the wall count, gaps per wall, gap width [cells] and clutter squares (side 2-3).

    Returns:
      (occupied (size, size) bool, start (row, col), goal (row, col)), or None when this
      draw leaves start and goal unconnected.
    """
    occ = np.zeros((size, size), bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    n_walls = int(rng.integers(walls[0], walls[1] + 1))
    spacing = (size - 2) / (n_walls + 1)
    cols = [
        int(1 + spacing * (k + 1) + rng.integers(-spacing // 5, spacing // 5 + 1))
        for k in range(n_walls)
    ]
    for col in cols:
        occ[:, col : col + thickness] = True
        for _ in range(int(rng.integers(gaps[0], gaps[1] + 1))):
            width = int(rng.integers(gap_cells[0], gap_cells[1] + 1))
            row = int(rng.integers(1, size - 1 - width))
            occ[row : row + width, col : col + thickness] = False
    for _ in range(int(rng.integers(clutter[0], clutter[1] + 1))):
        side = int(rng.integers(2, 4))
        row, col = rng.integers(1, size - 1 - side, 2)
        occ[row : row + side, col : col + side] = True
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    left = np.argwhere(~occ[:, : cols[0]])
    right = np.argwhere(~occ[:, cols[-1] + thickness :]) + [0, cols[-1] + thickness]
    if len(left) == 0 or len(right) == 0:
        return None
    start, goal = tuple(left[rng.integers(len(left))]), tuple(right[rng.integers(len(right))])
    labels, _ = scipy.ndimage.label(~occ)
    return (occ, start, goal) if labels[start] == labels[goal] else None


def wall_maps(seed, count, size, **ranges):
    """``count`` connected `wall_map` draws from ``numpy.random.default_rng(seed)``; the
    ``ranges`` as `wall_map`'s (`WALL_FAMILY`: the gap search study's choice and report
    maps, `WALL_MIXES`: its mixed report set)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        drawn = wall_map(rng, size, **ranges)
        if drawn is not None:
            out.append(drawn)
    return out


WALL_FAMILY = {"walls": (2, 3), "gaps": (1, 2), "gap_cells": (2, 8), "clutter": (0, 4)}
WALL_MIXES = {"walls": (1, 4), "gaps": (1, 1), "gap_cells": (2, 8), "clutter": (6, 12)}
