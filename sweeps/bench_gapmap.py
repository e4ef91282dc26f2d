"""Benchmark of `gapjax.gapmap.gap_map` against a numpy loop oracle and a scipy.ndimage peer.

Inputs: one 256 x 256 MovingAI map (Berlin_1_256) and a batch of 30 x 30 maps (crops of the MPD
"walls with gaps" maps). gapjax runs jitted (one map) and jitted + vmapped (the batch); the
peers run map by map on the same inputs. Compile time is reported separately; the table gives
medians and ratios; JSON goes to ``<out>/bench_gapmap.json``.

This file also holds the two reference implementations the tests check gapjax against:
`oracle_gap_map` (explicit Python loops, the definition) and `scipy_gap_map` (vectorized numpy
plus `scipy.ndimage.label`), and `reading_report` (the measurements behind the default
``GapConfig.reading``; ``--readings``).

Run: ``flock /tmp/gapjax-bench.lock python sweeps/bench_gapmap.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import collections
import functools
import json
import math
import pathlib
import time

import numpy as np
from scipy import ndimage

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
BIG_MAP = DATA / "movingai" / "mapf" / "Berlin_1_256.map"
MPD_FILES = ("alternating_gaps_032_moore_c8.npz", "shifting_gaps_032_moore_c8.npz")
STEPS_IJ = ((0, 1), (1, 1), (1, 0), (1, -1))
STEP_LENGTHS = (1.0, math.sqrt(2.0), 1.0, math.sqrt(2.0))
NEIGHBORS_8 = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]
BORDER_LABEL = -2


# --------------------------------------------------------------------------- loop oracle


def _bfs_labels(mask: np.ndarray) -> np.ndarray:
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
                for di, dj in NEIGHBORS_8:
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
    labels = _bfs_labels(occ)
    pad = 0 if config.border == "open" else 1
    grid = np.pad(occ, pad, constant_values=True)
    labels_ext = np.pad(labels, pad, constant_values=BORDER_LABEL)
    out = {
        "gap_mask": np.zeros(occ.shape, bool),
        "gap_width": np.zeros(occ.shape),
        "gap_orientation": np.full(occ.shape, -1),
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
                ends[i, j] = (labels_ext[best[2]], labels_ext[best[3]])
    out["obstacle_label"] = labels
    out.update(_oracle_regions(out, ends, config.max_regions))
    return out


def _empty_regions(labels: np.ndarray, count: int, k_max: int) -> dict:
    """Region fields of a reference implementation, zero-filled for its loops to fill in."""
    return {
        "region_label": np.where(labels < k_max, labels, -1),
        "region_center_ij": np.zeros((k_max, 2)),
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
    labels = _bfs_labels(cells["gap_mask"])
    count = int(labels.max()) + 1 if labels.size else 0
    members = collections.defaultdict(list)
    for i, j in zip(*np.nonzero(labels >= 0), strict=True):  # raster order
        members[labels[i, j]].append((i, j))
    out = _empty_regions(labels, count, k_max)
    for r in range(min(count, k_max)):
        cell_list = members[r]
        rep = min(cell_list, key=lambda c: cells["gap_width"][c])  # first minimum in raster
        di, dj = STEPS_IJ[cells["gap_orientation"][rep]]
        norm = math.hypot(di, dj)
        out["region_center_ij"][r] = np.mean(np.asarray(cell_list, dtype=float), axis=0)
        out["region_width"][r] = cells["gap_width"][rep]
        out["region_orientation"][r] = (dj / norm, di / norm)
        out["region_cells"][r] = len(cell_list)
        out["region_obstacles"][r] = ends[rep]
    return out


# --------------------------------------------------------------------------- scipy peer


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
    widths, ends, ok = [], [], []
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
    crop = (slice(pad, grid.shape[0] - pad), slice(pad, grid.shape[1] - pad))
    ok = np.stack(ok)[(slice(None), *crop)]
    masked = np.where(ok, np.stack(widths)[(slice(None), *crop)], np.inf)
    orientation = np.where(ok.any(0), np.argmin(masked, axis=0), -1)
    gap_mask = orientation >= 0
    out = {
        "gap_mask": gap_mask,
        "gap_width": np.where(gap_mask, masked.min(axis=0), 0.0),
        "gap_orientation": orientation,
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
    flat_labels = labels.ravel()
    order = np.lexsort((np.arange(labels.size), width.ravel(), flat_labels))
    order = order[flat_labels[order] >= 0]
    first = order[np.searchsorted(flat_labels[order], index)]  # narrowest, lowest flat index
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
    return out


# --------------------------------------------------------------------------- inputs, timing


def load_inputs(n_small: int):
    """The 256 x 256 map and ``n_small`` 30 x 30 crops of MPD maps (bool arrays)."""
    from gapjax.io import load_map

    big = np.asarray(load_map(BIG_MAP).occupied, dtype=bool)
    maps = []
    for name in MPD_FILES:
        with np.load(DATA / "mpd" / name) as data:
            maps.extend(data[f"arr_{i}"] for i in (0, 4, 8))
    small = np.concatenate(maps)[:n_small, 1:31, 1:31] < 0.5
    return big, small


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def _time_jax(fn, arg, repeats: int) -> tuple[float, float]:
    """(compile + first call, median steady call) seconds of a jitted function."""
    import jax

    start = time.perf_counter()
    jax.block_until_ready(fn(arg))
    first = time.perf_counter() - start
    return first, _median_time(lambda: jax.block_until_ready(fn(arg)), repeats)


def run_benchmark(quick: bool) -> dict:
    """Times gapjax and the peers on the same inputs; returns the JSON-ready result."""
    import jax

    from gapjax.gapmap import GapConfig, gap_map

    n_small = 64 if quick else 1024
    big, small = load_inputs(n_small)
    cfg_big = GapConfig.from_robot(big.shape, 1.0)
    cfg_small = GapConfig.from_robot(small.shape[1:], 1.0)
    single = jax.jit(functools.partial(gap_map, config=cfg_big))
    batched = jax.jit(jax.vmap(functools.partial(gap_map, config=cfg_small)))
    repeats = 3 if quick else 15
    compile_big, t_big = _time_jax(single, big, repeats)
    compile_small, t_small = _time_jax(batched, small, repeats)
    n_peer = 4 if quick else 64
    peers = {
        "scipy_big_s": _median_time(lambda: scipy_gap_map(big, cfg_big), 1 if quick else 5),
        "scipy_small_s_per_map": _median_time(
            lambda: [scipy_gap_map(m, cfg_small) for m in small[:n_peer]], 3
        )
        / n_peer,
        "oracle_small_s_per_map": _median_time(
            lambda: [oracle_gap_map(m, cfg_small) for m in small[:n_peer]], 1
        )
        / n_peer,
    }
    peers["oracle_big_s"] = 0.0 if quick else _median_time(lambda: oracle_gap_map(big, cfg_big), 1)
    gap_small = t_small / n_small
    return {
        "device": str(jax.devices()[0]),
        "quick": quick,
        "big_shape": list(big.shape),
        "small_batch": n_small,
        "gapjax": {
            "big_s": t_big,
            "big_compile_s": compile_big,
            "small_batch_s": t_small,
            "small_s_per_map": gap_small,
            "small_maps_per_s": n_small / t_small,
            "small_compile_s": compile_small,
        },
        "peers": peers,
        "ratios": {
            "scipy_over_gapjax_big": peers["scipy_big_s"] / t_big,
            "scipy_over_gapjax_small": peers["scipy_small_s_per_map"] / gap_small,
            "oracle_over_gapjax_small": peers["oracle_small_s_per_map"] / gap_small,
            "oracle_over_gapjax_big": peers["oracle_big_s"] / t_big,
        },
        "goals": {
            "small_maps_per_s_goal": 20000.0,
            "big_ms_goal": 5.0,
            "small_goal_met": n_small / t_small >= 20000.0,
            "big_goal_met": t_big <= 5e-3,
        },
    }


def format_table(result: dict) -> str:
    """Plain-text table of medians and ratios."""
    g, p, r = result["gapjax"], result["peers"], result["ratios"]
    lines = [
        f"{'case':34s} {'gapjax':>12s} {'scipy':>12s} {'oracle':>12s} "
        f"{'scipy/g':>9s} {'orc/g':>9s}",
        f"{'256x256 map [ms]':34s} {g['big_s'] * 1e3:12.2f} {p['scipy_big_s'] * 1e3:12.2f} "
        f"{p['oracle_big_s'] * 1e3:12.1f} {r['scipy_over_gapjax_big']:9.1f} "
        f"{r['oracle_over_gapjax_big']:9.1f}",
        f"{'30x30, per map [us]':34s} {g['small_s_per_map'] * 1e6:12.2f} "
        f"{p['scipy_small_s_per_map'] * 1e6:12.1f} {p['oracle_small_s_per_map'] * 1e6:12.1f} "
        f"{r['scipy_over_gapjax_small']:9.1f} {r['oracle_over_gapjax_small']:9.1f}",
        f"gapjax batch of {result['small_batch']}: {g['small_maps_per_s']:.0f} maps/s "
        f"(goal 20000); compile {g['big_compile_s']:.2f} s (256) / {g['small_compile_s']:.2f} s "
        "(batch)",
    ]
    return "\n".join(lines)


def main(argv=None) -> dict:
    """Command line entry point; returns the result dict (also written as JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke size (< 30 s)")
    parser.add_argument("--out", default=str(ROOT / "sweeps" / "results"), help="output folder")
    parser.add_argument("--readings", action="store_true", help="also measure the readings")
    args = parser.parse_args(argv)
    result = run_benchmark(args.quick)
    print(format_table(result))
    if args.readings:
        result["readings"] = reading_report()
        print(json.dumps(result["readings"], indent=1))
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_gapmap.json").write_text(json.dumps(result, indent=2))
    return result


ROS_PASSAGES = {  # (row, col) a person sees as a passage: between shelves / between pillars
    "depot": [(219, 305), (197, 337), (219, 370), (240, 338)],
    "tb3_sandbox": [(161, 190), (172, 200), (183, 190), (205, 190)],
}
MOVINGAI_SAMPLE = ("room-32-32-4", "maze-32-32-2", "den312d", "random-64-64-10")


def _mpd_recall(config_for, reading: str) -> list[int]:
    """[found, total] MPD wall openings (width in range, closed on both sides) found exactly."""
    found = total = 0
    for name in MPD_FILES:
        with np.load(DATA / "mpd" / name) as data:
            maps = data["arr_8"] < 0.5
        for occ in maps[::4]:
            config = config_for(occ.shape, reading)
            labels = np.asarray(_gap(occ, config).region_label)
            wall = np.flatnonzero(occ.mean(axis=0) > 0.5)
            runs, n = ndimage.label(~occ[:, wall].any(axis=1))
            for r in range(1, n + 1):
                rows = np.flatnonzero(runs == r)
                closed = 0 < rows[0] and rows[-1] < occ.shape[0] - 1
                if closed and config.min_passable_cells <= len(rows) <= config.max_gap_cells:
                    total += 1
                    inside = labels[np.ix_(rows, wall)]
                    found += int((inside >= 0).all() and len(np.unique(inside)) == 1)
    return [found, total]


def _gap(occ, config):
    from gapjax.gapmap import gap_map

    return gap_map(occ, config)


def reading_report() -> dict:
    """Measurements behind the default ``GapConfig.reading`` (see gapjax/gapmap.py)."""
    from gapjax.gapmap import GapConfig
    from gapjax.io import load_map

    def config_for(shape, reading, width=1.0, **kw):
        return GapConfig.from_robot(shape, width, reading=reading, max_regions=256, **kw)

    report = {}
    for reading in ("literal", "passage"):
        row = {"mpd_openings_found_total": _mpd_recall(config_for, reading)}
        for name, cells in ROS_PASSAGES.items():
            grid = load_map(DATA / "ros" / f"{name}.yaml")
            occ = np.asarray(grid.occupied)
            res = float(grid.resolution)
            config = GapConfig.from_metres(occ.shape, res, 0.3, reading=reading, max_regions=256)
            g = _gap(occ, config)
            row[f"{name}_passages_found"] = sum(bool(g.gap_mask[c]) for c in cells)
            row[f"{name}_gap_fraction_of_free"] = float(np.asarray(g.gap_mask).sum() / (~occ).sum())
            row[f"{name}_regions"] = int(g.region_count)
        for name in MOVINGAI_SAMPLE:
            occ = np.asarray(load_map(DATA / "movingai" / "mapf" / f"{name}.map").occupied)
            g = _gap(occ, config_for(occ.shape, reading))
            row[f"{name}_gap_fraction_of_free"] = float(np.asarray(g.gap_mask).sum() / (~occ).sum())
            row[f"{name}_regions"] = int(g.region_count)
        report[reading] = row
    return report


if __name__ == "__main__":
    main()
