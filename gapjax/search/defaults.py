"""The settings `gapjax.app.plan_queries` and ``gapjax plan`` use unless told otherwise.

Chosen by measurement (``sweeps/bench_default_path.py``, ``sweeps/bench_global.py``,
``sweeps/gap_search_study.py``; the figures are in ``docs/decisions.md``): the classical
planner runs the whole-grid relaxation up to 64 x 64 cells and the active-tile one above.
The gap planner runs the best-first engine with the landmark bound up to 64 x 64 cells (exact
lengths, the fewest expansions) for calls that repay its planes (`uses_landmarks`: 64 queries
or more, or the planes kept from an earlier call; they cost 8-17 ms a 64 x 64 map) and
the classical planner's active-tile relaxation in gap mode with the routed heuristic otherwise
and above
(landmark planes cost 0.04-0.5 s per map from 81 x 65 to 128 x 128 cells, more than the
queries of a call save); the full-grid wavefront at band 2 when Eq 6 is on (the only engine
that applies it).
"""

from __future__ import annotations

import dataclasses
import functools

import jax.numpy as jnp

import gapjax.search.dispatch  # noqa: F401  (registers the engines first)
from gapjax.gaps import GapConfig, gap_map
from gapjax.search.config import AStarConfig, AStarWeights, GapGuide

PLANNERS = ("classical", "gap")
# The gap planner's landmark bound and best-first engine up to this size (one distance plane
# per landmark and map); the tiled relaxation in gap mode with the routed heuristic above:
LANDMARK_MAX_CELLS = 64 * 64
LANDMARK_SLOTS = 12  # gap-middle landmarks (besides the four corners)
# A call of fewer queries on a map whose landmark planes are not kept uses the routed
# heuristic instead: the planes (8-17 ms on 64 x 64 cells) pay for themselves at about this
# many queries (measured on the defaults' choice maps, docs/decisions.md)
LANDMARK_MIN_QUERIES = 64
RELAX_TILED_MIN_CELLS = 64 * 64 + 1  # the classical planner's tiled relaxation from here up
# Up to 8 tiles of 8 x 8 cells per iteration, 8 rounds per visit, keys within 32 cells.
RELAX_TILING = AStarConfig(engine="relax_tiled", tile=8, tile_capacity=8, local_steps=8, band=32.0)


def uses_landmarks(shape: tuple[int, int], queries: int | None = None, kept: bool = False):
    """Whether the gap planner's defaults take the landmark bound on a grid of ``shape``: up to
    `LANDMARK_MAX_CELLS` cells, and there for a call of ``queries`` queries only when its
    planes are ``kept`` from an earlier call or the call has at least `LANDMARK_MIN_QUERIES`
    queries (None: any number, the settings of one map's planner)."""
    if shape[0] * shape[1] > LANDMARK_MAX_CELLS:
        return False
    return queries is None or kept or queries >= LANDMARK_MIN_QUERIES


def default_config(
    planner: str,
    shape: tuple[int, int],
    eq6: bool = False,
    queries: int | None = None,
    kept: bool = False,
) -> AStarConfig:
    """The search settings of ``planner`` ("classical" or "gap") on a grid of ``shape``.

    Args:
      planner: "classical" (exact octile A*) or "gap" (the gap-guided search).
      shape: (H, W) of the grid.
      eq6: the weights' ``dynamic`` is nonzero: the gap planner then runs the full-grid
        engine (the only one that applies Eq 6).
      queries: the call's number of queries, or None (`uses_landmarks`).
      kept: the map's landmark planes are kept from an earlier call (`uses_landmarks`).
    """
    cells = shape[0] * shape[1]
    if planner != "gap":
        if cells < RELAX_TILED_MIN_CELLS:
            return AStarConfig(engine="relax")
        return RELAX_TILING
    if eq6:
        return AStarConfig(mode="gap", band=2.0)
    if uses_landmarks(shape, queries, kept):
        return AStarConfig(mode="gap", engine="best_first", landmarks=LANDMARK_SLOTS)
    return dataclasses.replace(RELAX_TILING, mode="gap")


def default_weights(
    planner: str, shape: tuple[int, int], queries: int | None = None, kept: bool = False
) -> AStarWeights:
    """The weights of ``planner`` on a grid of ``shape``: the octile heuristic (classical),
    the landmark bound where `uses_landmarks` (``queries``, ``kept``) says so and
    `AStarWeights.routed` elsewhere (gap). Built once per preset and float dtype (nine eager
    array conversions cost about 1 ms)."""
    if planner != "gap":
        preset = "classical"
    elif uses_landmarks(shape, queries, kept):
        preset = "landmarked"
    else:
        preset = "routed"
    return _preset(preset, jnp.dtype(jnp.result_type(float)).name)


@functools.cache
def _preset(name: str, dtype: str) -> AStarWeights:
    return getattr(AStarWeights, name)(dtype=jnp.dtype(dtype))


def default_guide(occupied, robot_width_cells: float = 1.0) -> GapGuide:
    """The gap map of `gapjax.gaps.gap_map` with the paper's defaults (`GapConfig.from_robot`)."""
    occupied = jnp.asarray(occupied, bool)
    gap_config = GapConfig.from_robot(occupied.shape, robot_width_cells)
    return GapGuide.from_gapmap(gap_map(occupied, gap_config))
