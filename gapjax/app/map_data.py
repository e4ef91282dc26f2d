"""The per-map part of `gapjax.app.solve_queries`: done once per map, kept for later calls.

The search grid (the robot-inflated grid, padded to `bucket_shape` when asked), the gap map
and the gap route's room graph (with its landmark planes) depend on the map and the settings
only, not on the queries. `map_data` computes them in one compiled program, times that run
(compilation excluded: it is the per-map part of each query's ``time_s``) and keeps the
result for later calls on a grid of the same content and settings (the last `CACHED_MAPS`
maps): such a call pays nothing for it.
"""

from __future__ import annotations

import collections
import hashlib
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import programs
from gapjax.gaps import GapConfig, gap_map
from gapjax.maps.grid import inflate
from gapjax.search import AStarConfig, GapGuide, RoomGraph, gap_rooms

CACHED_MAPS = 8
_CACHE: collections.OrderedDict = collections.OrderedDict()


class MapData(NamedTuple):
    """What every query on one map shares.

    Attributes:
      occupied: (H', W') bool search grid: the map inflated by the robot radius, padded with
        obstacle cells at the bottom and right to the bucket shape (H' = H, W' = W without).
      guide: the gap map's `GapGuide` on that grid (no gap in the padding), or None
        (classical planner).
      rooms: the gap route's `RoomGraph` of (occupied, guide), or None (no gap mode).
    """

    occupied: jax.Array
    guide: GapGuide | None
    rooms: RoomGraph | None


def map_data(
    occupied: np.ndarray,
    inflate_cells: float,
    guide: GapGuide | None,
    robot_width_cells: float | None,
    config: AStarConfig,
    shape: tuple[int, int],
) -> tuple[MapData, float]:
    """The shared per-map data of a call and the seconds it took (0 when kept from before).

    Args:
      occupied: (H, W) bool map (not inflated).
      inflate_cells: robot radius [cells], >= 0.
      guide: a gap map given by the caller (used as it is, never kept), or None.
      robot_width_cells: compute the gap map for this robot width (`GapConfig.from_robot`)
        when ``guide`` is None; None = no gap map (classical planner).
      config: the search settings (the room graph is computed in gap mode, with
        ``config.landmarks`` landmark planes).
      shape: the padded (H', W') search shape, >= (H, W).
    """
    occupied = np.asarray(occupied, bool)
    static, key = _static_and_key(occupied, inflate_cells, guide, robot_width_cells, config, shape)
    if key is not None and key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key], 0.0
    args = (jax.device_put(occupied), np.float64(inflate_cells), guide)
    compiled = _map_program.precompile(*args, **static)
    start = time.perf_counter()
    data = jax.block_until_ready(compiled(*args))
    seconds = time.perf_counter() - start
    if key is not None:
        _CACHE[key] = data
        while len(_CACHE) > CACHED_MAPS:
            _CACHE.popitem(last=False)
    return data, seconds


def kept(occupied, inflate_cells, guide, robot_width_cells, config, shape) -> bool:
    """Whether `map_data` of these arguments would return kept data (no work)."""
    occupied = np.asarray(occupied, bool)
    key = _static_and_key(occupied, inflate_cells, guide, robot_width_cells, config, shape)[1]
    return key is not None and key in _CACHE


def _static_and_key(occupied, inflate_cells, guide, robot_width_cells, config, shape):
    """(the map program's static arguments, the cache key or None for a given guide)."""
    gap_config = None
    if guide is None and robot_width_cells is not None:
        gap_config = GapConfig.from_robot(occupied.shape, robot_width_cells)
    rooms = config.mode == "gap" and (guide is not None or gap_config is not None)
    rooms_config = AStarConfig(  # the fields the room graph reads
        connectivity=config.connectivity,
        corner_cutting=config.corner_cutting,
        landmarks=config.landmarks,
        key_limit=config.key_limit,
    )
    static = {
        "gap_config": gap_config,
        "rooms_config": rooms_config if rooms else None,
        "shape": tuple(shape),
        "inflated": inflate_cells > 0,
    }
    if guide is not None:
        return static, None
    digest = hashlib.blake2b(np.packbits(occupied).tobytes(), digest_size=16).hexdigest()
    return static, (digest, occupied.shape, float(inflate_cells), tuple(sorted(static.items())))


def clear_cache() -> None:
    """Forgets the kept per-map data (benchmarks timing the first call on a map)."""
    _CACHE.clear()


@programs.jit(static_argnames=("gap_config", "rooms_config", "shape", "inflated"))
def _map_program(occupied, radius_cells, guide, gap_config, rooms_config, shape, inflated):
    search = inflate(occupied, radius_cells) if inflated else occupied
    if gap_config is not None:
        guide = GapGuide.from_gapmap(gap_map(occupied, gap_config))
    search, guide = pad_search_grid(search, guide, shape)
    rooms = None
    if rooms_config is not None:
        rooms = gap_rooms(search, guide, rooms_config, jnp.result_type(float))
    return MapData(search, guide, rooms)


def pad_search_grid(occupied, guide: GapGuide | None, shape: tuple[int, int]):
    """(grid, guide) padded to ``shape`` at the bottom and right: obstacle cells, no gap."""
    padding = ((0, shape[0] - occupied.shape[0]), (0, shape[1] - occupied.shape[1]))
    occupied = jnp.pad(occupied, padding, constant_values=True)
    if guide is None:
        return occupied, None
    guide = guide._replace(
        gap_mask=jnp.pad(guide.gap_mask, padding, constant_values=False),
        region_label=jnp.pad(guide.region_label, padding, constant_values=-1),
    )
    if guide.gap_width is not None:
        guide = guide._replace(
            gap_width=jnp.pad(guide.gap_width, padding),
            gap_middle_offset=jnp.pad(guide.gap_middle_offset, (*padding, (0, 0))),
        )
    return occupied, guide
