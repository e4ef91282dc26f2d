"""Eager front door of the global planner: a batch of queries -> table rows (for the CLI).

`plan_queries` validates its input, plans every query with compiled calls of
`gapjax.episode.plan_paths` (search, pruning, turning points) and returns one plain dict per
query (JSON-ready: non-finite numbers become None).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor

import jax
import numpy as np

from gapjax.app.map_data import kept as map_data_kept
from gapjax.app.map_data import map_data
from gapjax.app.rows import finite_or_none, path_row
from gapjax.core import programs
from gapjax.core.status import Status
from gapjax.core.validate import validate_weights
from gapjax.episode import GlobalPath, plan_paths
from gapjax.episode.global_half import replan_overflows
from gapjax.maps.clearance import DEFAULT_CAP_CELLS, pieces_bound, polylines_clearance
from gapjax.maps.grid import proximity_field
from gapjax.path import PruneConfig, shared_radius, with_clearance
from gapjax.search import PLANNERS, AStarConfig, AStarWeights, GapGuide, registry
from gapjax.search.defaults import default_config, default_weights

CLEARANCE_DECAY_CELLS = 2.0  # `solve_queries`' decay of the clearance cost (with a weight)


def _cells_ij(name: str, cells_xy, shape) -> np.ndarray:
    """(N, 2) x,y cells -> (N, 2) int32 (row, col), with eager checks."""
    arr = np.asarray(cells_xy)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise ValueError(f"{name} must be (N, 2) cells x,y, got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
            raise ValueError(f"{name} must hold integer cells x,y")
    arr = arr.astype(np.int64)
    bad = (arr[:, 0] < 0) | (arr[:, 0] >= shape[1]) | (arr[:, 1] < 0) | (arr[:, 1] >= shape[0])
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(f"{name} x,y = {tuple(arr[i])} is outside the {shape[1]}x{shape[0]} map")
    return arr[:, ::-1].astype(np.int32)


def _interleaved_parts(n_queries: int, parts: int) -> list[np.ndarray]:
    """``parts`` (<= ``n_queries``) interleaved index sets of equal length, a short one padded
    by repeating its own indices, so that every part runs through one compiled function."""
    size = -(-n_queries // parts)
    return [np.resize(np.arange(k, n_queries, parts), size) for k in range(parts)]


@functools.cache
def _pool(threads: int, pid: int) -> ThreadPoolExecutor:
    """Process ``pid``'s pool of ``threads`` worker threads (started once, not per call; a
    forked child, whose copy has no threads, starts its own)."""
    return ThreadPoolExecutor(threads, thread_name_prefix="gapjax-queries")


def _run_in_threads(run_share, n_queries: int, threads: int):
    """Calls ``run_share(indices)`` on interleaved shares of the queries side by side on
    ``threads`` Python threads (XLA:CPU runs one call of a small map on one core) and puts
    the results back in query order."""
    parts = _interleaved_parts(n_queries, threads)
    if len(parts) == 1:
        outs = [run_share(parts[0])]
    else:
        outs = list(_pool(len(parts), os.getpid()).map(run_share, parts))
    _, first = np.unique(np.concatenate(parts), return_index=True)  # one row per query
    return jax.tree.map(lambda *xs: np.concatenate(xs)[first], *outs)


BUCKET_STEPS = 4  # bucket sides per doubling: 16, 20, 24, 28, 32, 40, ...
# ``gapjax plan`` pads to a bucket for at most this many queries: a padded search took up to
# about 2x the time per query (sweeps/results/bench_cli.json), which a batch this small repays
# by sharing compiled programs (a compile is 2-5 s).
BUCKET_MAX_QUERIES = 64


def bucket_shape(shape: tuple[int, int]) -> tuple[int, int]:
    """The padded (H, W) `solve_queries` searches on with ``bucket=True``: each side rounded
    up to the next of 16, 20, 24, 28, 32, 40, 48, 56, 64, 80, ... (four sizes per
    doubling: at most 25% more per side)."""
    return tuple(_bucket_side(side) for side in shape)


def _bucket_side(side: int) -> int:
    if side <= 16:
        return 16
    octave = 2 ** (int(side - 1).bit_length() - 1)  # the largest power of 2 below side
    step = octave // BUCKET_STEPS
    return -(-side // step) * step


def _proximity(occ, weights: AStarWeights, keep_cells, decay_cells, bucket: bool):
    """The clearance cost's proximity plane when ``weights.clearance`` is nonzero (padded
    with zeros to `bucket_shape` when ``bucket``), else None; eager checks."""
    weight = float(weights.clearance)
    if weight == 0.0:
        return None
    if weight < 0.0:
        raise ValueError(f"AStarWeights.clearance must be >= 0, got {weight}")
    if not (np.isfinite(decay_cells) and decay_cells > 0):
        raise ValueError(f"clearance_decay_cells must be a finite number > 0, got {decay_cells}")
    proximity = np.asarray(proximity_field(occ, keep_cells, decay_cells))
    if bucket:
        shape = bucket_shape(occ.shape)
        padding = ((0, shape[0] - occ.shape[0]), (0, shape[1] - occ.shape[1]))
        proximity = np.pad(proximity, padding)
    return jax.device_put(proximity)


def _pad_free(occupied, shape: tuple[int, int]):
    """``occupied`` padded at the bottom and right to ``shape`` with free cells (what the
    clearance measures see off the map anyway)."""
    occupied = np.asarray(occupied)
    padding = ((0, shape[0] - occupied.shape[0]), (0, shape[1] - occupied.shape[1]))
    return jax.device_put(np.pad(occupied, padding, constant_values=False))


def _landmarks_kept(occupied, inflate_cells, guide, width, search_shape) -> bool:
    """Whether the gap planner's default landmark planes for this map are kept from an
    earlier call (`gapjax.app.map_data.kept`): they then cost this call nothing."""
    landmarked = default_config("gap", occupied.shape, queries=None)
    if width is None or landmarked.landmarks == 0:
        return False
    return map_data_kept(occupied, inflate_cells, guide, width, landmarked, search_shape)


def pruned_clearances(
    occupied, paths: GlobalPath, radius_cells: float, bucket: bool = False
) -> np.ndarray:
    """(N,) each pruned polyline's smallest distance to an obstacle cell's square over its
    whole length, minus the robot radius [cells] (`gapjax.maps.clearance`, exact up to the
    radius + 3 cells); NaN without a path. ``bucket``: measured on the grid padded with free
    cells to `bucket_shape` (the same values: off the map is free; shared programs)."""
    if bucket:
        occupied = _pad_free(occupied, bucket_shape(np.shape(occupied)))
    pruned = paths.pruned
    counts = np.asarray(pruned.count)
    lengths = np.asarray(pruned.length)
    pieces = pieces_bound(lengths, counts)
    cap = math.ceil(radius_cells) + DEFAULT_CAP_CELLS
    clearance = polylines_clearance(occupied, pruned.waypoints_ij, counts, pieces, cap)
    found = np.asarray(paths.search.status) == Status.OK
    return np.where(found, np.asarray(clearance) - radius_cells, np.nan)


def plan_queries(occupied, starts_xy, goals_xy, planner: str = "classical", **options):
    """Plans N queries on one map (eager; validates its input): one row per query.

    Arguments as `solve_queries`.

    Returns:
      One dict per query (`gapjax.app.rows.path_row`): status, length, expanded (None
      unless counted), iterations, pruned_length, pruned_status, turning_points (of the
      pruned path), time_s (`solve_queries`' seconds per query), pruned_xy (waypoints as
      [x, y] cells) and pruned_min_clearance (`pruned_clearances`). Lengths and clearances
      are None without a path.
    """
    paths, per_query = solve_queries(occupied, starts_xy, goals_xy, planner, **options)
    clearance = pruned_clearances(occupied, paths, options.get("inflate_cells", 0.0))
    rows = []
    for k in range(len(paths.turning_points)):
        row = path_row(jax.tree.map(lambda x, k=k: x[k], paths), per_query)
        row["pruned_min_clearance"] = finite_or_none(clearance[k])
        rows.append(row)
    return rows


def solve_queries(
    occupied,
    starts_xy,
    goals_xy,
    planner: str = "classical",
    *,
    config: AStarConfig | None = None,
    weights: AStarWeights | None = None,
    guide: GapGuide | None = None,
    inflate_cells: float = 0.0,
    prune_config: PruneConfig | None = None,
    threads: int | None = None,
    bucket: bool = False,
    clearance_decay_cells: float = CLEARANCE_DECAY_CELLS,
    count_expanded: bool = False,
) -> tuple[GlobalPath, float]:
    """Plans N queries on one map with one compiled function (eager; validates its input).

    The queries run one after another inside a compiled call (`jax.lax.map`, faster per
    query than a `vmap` batch of while-loop searches, where every query waits for the
    slowest). Two such calls, each on half of the queries, run side by side on two threads.

    Args:
      occupied: (H, W) bool-like grid, nonzero = obstacle.
      starts_xy: (N, 2) int cells x = column, y = row.
      goals_xy: (N, 2) int cells x = column, y = row.
      planner: "classical" (exact octile A*, plain line-of-sight pruning) or "gap" (the
        paper's gap-guided search, Eq 1-6 as read in `gapjax.search`, and gap-point pruning;
        computes the gap map unless ``guide`` is given).
      config: search settings; default `default_config`.
      weights: default `gapjax.search.default_weights`: `AStarWeights.classical()`; for the
        gap planner `AStarWeights.landmarked()` (the octile distance raised to the landmark
        bound) up to 64 x 64 cells when the call has at least
        `gapjax.search.defaults.LANDMARK_MIN_QUERIES` queries or the map's landmark planes
        are kept from an earlier call, and `AStarWeights.routed()` otherwise
        (``docs/decisions.md`` says why).
      guide: gap map for ``planner="gap"``; default `default_guide`.
      inflate_cells: robot radius [cells]; > 0 plans and prunes on the inflated grid.
      prune_config: `PruneConfig`; default `PruneConfig()`. Unless it sets
        ``keep_clearance``, the pruned segments keep ``inflate_cells`` from every obstacle
        square (`gapjax.path.with_clearance`).
      threads: the queries are split into this many interleaved shares that run side by
        side on Python threads, one compiled call each; default min(2, CPU count). Results
        do not depend on it.
      bucket: search on the grid padded with obstacle cells (bottom and right) to
        `bucket_shape`, so that maps of similar sizes share one compiled program (what
        ``gapjax plan`` does). The settings, the gap map and the results are those of the
        unpadded grid (``iterations`` of the tiled engines aside).
      clearance_decay_cells: decay length [cells] of the clearance cost's proximity plane
        (`gapjax.maps.proximity_field`, measured from ``inflate_cells``), used when
        ``weights.clearance`` is nonzero (`gapjax.search.costs`).
      count_expanded: report ``expanded`` (`gapjax.search.PlanResult.expanded`: the same
        rule for every engine), at the cost of a best-first run after the relaxation
        engines; otherwise it is -1 (unless ``config`` counts it).

    Returns:
      (`gapjax.episode.GlobalPath` of numpy arrays with a leading query axis, seconds per
      query: the call's wall time, input checks, per-map work (`gapjax.app.map_data`:
      inflation, gap map, room graph; kept from an earlier call on the same map) and
      replans included, less the compile time of its precompiled programs during the call
      (`gapjax.core.programs.compile_seconds`), over N). A query whose path is
      longer than the path buffer is planned again with a buffer that holds its path
      (`gapjax.episode.global_half.replan_overflows`), so it is never PATH_OVERFLOW.

    Raises:
      ValueError: on a bad planner name, grid, cell or a non-finite weight.
    """
    started, compiling = time.perf_counter(), programs.compile_seconds()
    if planner not in PLANNERS:
        raise ValueError(f"planner must be one of {PLANNERS}, got {planner!r}")
    occ = np.asarray(occupied)
    if occ.ndim != 2 or occ.size == 0:
        raise ValueError(f"occupancy must be a non-empty 2-D array, got shape {occ.shape}")
    if not np.isfinite(inflate_cells) or inflate_cells < 0:
        raise ValueError(f"inflate_cells must be a finite number >= 0, got {inflate_cells}")
    occ_host = occ != 0  # the per-map data hashes it on the host
    occ = jax.device_put(occ_host)  # (jnp.asarray would compile a copy program)
    starts = _cells_ij("start", starts_xy, occ.shape)
    goals = _cells_ij("goal", goals_xy, occ.shape)
    if starts.shape != goals.shape:
        raise ValueError(f"got {len(starts)} starts but {len(goals)} goals")
    width = max(1.0, 2.0 * inflate_cells) if planner == "gap" else None
    search_shape = bucket_shape(occ.shape) if bucket else occ.shape
    load = (len(starts), False)  # the call's size for the gap planner's defaults
    if planner == "gap" and (weights is None or config is None):
        load = (len(starts), _landmarks_kept(occ_host, inflate_cells, guide, width, search_shape))
    if weights is None:
        weights = default_weights(planner, occ.shape, *load)
    validate_weights(weights)
    proximity = _proximity(occ, weights, inflate_cells, clearance_decay_cells, bucket)
    uses_eq6 = float(weights.dynamic) != 0.0
    if float(weights.landmark) != 0.0:
        load = (None, False)  # weights that read landmark planes: the settings that make them
    config = config or default_config(planner, occ.shape, uses_eq6, *load)
    if count_expanded:
        config = dataclasses.replace(config, count_expanded=True)
    if config.mode == "gap" and uses_eq6 and not registry.get(config.engine).eq6:
        raise ValueError(
            f"engine={config.engine!r} does not apply Eq 6: use weights with dynamic=0 or "
            "engine='full'"
        )
    threads = min(2, os.cpu_count() or 1) if threads is None else threads
    if not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive int, got {threads!r}")
    threads = min(threads, len(starts))
    shared, _ = map_data(occ_host, inflate_cells, guide, width, config, search_shape)
    occ_inflated, guide, rooms = shared
    prune_config = with_clearance(prune_config or PruneConfig(), inflate_cells)
    prune_config, keep_radius = shared_radius(prune_config)  # radii of one window: one program
    obstacles = None
    if prune_config.keep_clearance is not None:
        obstacles = _pad_free(occ, bucket_shape(occ.shape)) if bucket else occ
    static = (config, prune_config, planner)
    share = _interleaved_parts(len(starts), threads)[0]
    shares = (starts[share], goals[share])
    costs = {"obstacles": obstacles, "proximity": proximity, "rooms": rooms}
    costs["keep_radius"] = keep_radius
    compiled = plan_paths.precompile(occ_inflated, *shares, weights, guide, *static, **costs)

    def run_share(index):
        ends = (starts[index], goals[index])
        out = compiled(occ_inflated, *ends, weights, guide, *costs.values())
        return jax.block_until_ready(out)

    paths = _run_in_threads(run_share, len(starts), threads)
    paths, _ = replan_overflows(
        paths,
        occ_inflated,
        starts,
        goals,
        weights,
        guide,
        *static,
        **costs,
    )
    seconds = time.perf_counter() - started - (programs.compile_seconds() - compiling)
    return paths, seconds / len(starts)
