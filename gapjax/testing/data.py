"""Inputs shared by the tests and the benchmarks, cut from the copied map files."""

from __future__ import annotations

import pathlib

import numpy as np

# planning-datasets "walls with gaps" files copied under tests/data/mpd (see SOURCES.md)
MPD_FILES = ("alternating_gaps_032_moore_c8.npz", "shifting_gaps_032_moore_c8.npz")


def mpd_crops(mpd_dir, count: int) -> np.ndarray:
    """(count, 30, 30) bool obstacle grids: the interiors of the train, validation and test
    maps of `MPD_FILES`, in that order (True = obstacle)."""
    maps = []
    for name in MPD_FILES:
        with np.load(pathlib.Path(mpd_dir) / name) as data:
            maps.extend(data[f"arr_{i}"] for i in (0, 4, 8))
    return np.concatenate(maps)[:count, 1:31, 1:31] < 0.5
