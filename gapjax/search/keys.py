"""Exact integer path costs ("keys") for the relaxation engines, and their shared final pass.

A cardinal move costs `CARDINAL_KEY` = 13860 and a diagonal move `DIAGONAL_KEY` = 19601.
19601 / 13860 is a convergent of sqrt 2, so two paths with (cardinal, diagonal) counts
(a, b) and (a', b') compare by key exactly as by length whenever |b - b'| < 13860: no float
drift, in int32 arithmetic. Keys stay below ``AStarConfig.key_limit`` (at most 2**29, which
marks a cell without a path), so a sum of two never overflows; that caps a path at about
``key_limit / 19601`` moves (27,000 by default).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.core.grid_ops import moves, shift
from gapjax.search.base import SearchOutcome, heuristic, move_masks
from gapjax.search.config import AStarConfig
from gapjax.search.costs import surcharge_keys

CARDINAL_KEY = 13860
DIAGONAL_KEY = 19601


def step_keys(occupied: jax.Array, config: AStarConfig, cost=None) -> jax.Array:
    """(D, H, W) int32 key cost of the move DIRECTIONS[d] *into* each cell, ``key_limit``
    where the move is invalid (`gapjax.search.base.move_masks`); with ``cost`` (H, W) the
    surcharge of each target cell (`gapjax.search.costs`) is added, never past
    ``key_limit - 1``."""
    masks = move_masks(occupied, config)
    steps = moves(config.connectivity)
    keys = [DIAGONAL_KEY if d_row and d_col else CARDINAL_KEY for d_row, d_col in steps]
    costs = jnp.asarray(keys, jnp.int32)[:, None, None]
    if cost is not None:
        extra = jnp.stack([surcharge_keys(key, cost) for key in keys])
        costs = jnp.minimum(costs + extra, config.key_limit - 1)
    return jnp.where(masks, costs, config.key_limit).astype(jnp.int32)


def heuristic_keys(h: jax.Array, config: AStarConfig) -> jax.Array:
    """A float heuristic plane [cells] as keys, rounded down.

    ``CARDINAL_KEY * length`` never exceeds a path's key (19601 / 13860 > sqrt 2), so an
    admissible (consistent) h stays admissible (consistent) in keys.
    """
    keys = jnp.floor(jnp.clip(h, 0.0, config.key_limit / CARDINAL_KEY) * CARDINAL_KEY)
    return keys.astype(jnp.int32)


def octile_keys(shape, goal_ij, config: AStarConfig) -> jax.Array:
    """(H, W) int32 exact grid metric to the goal in keys (octile, or Manhattan if 4-connected)."""
    rows = jnp.abs(jnp.arange(shape[0], dtype=jnp.int32)[:, None] - goal_ij[0])
    cols = jnp.abs(jnp.arange(shape[1], dtype=jnp.int32)[None, :] - goal_ij[1])
    if config.connectivity == 4:
        return CARDINAL_KEY * (rows + cols)
    low, high = jnp.minimum(rows, cols), jnp.maximum(rows, cols)
    return CARDINAL_KEY * high + (DIAGONAL_KEY - CARDINAL_KEY) * low


def query_heuristic_keys(shape, goal_ij, config: AStarConfig, weights) -> jax.Array:
    """Keys of the weights' heuristic (`gapjax.search.base.heuristic`): exact for the
    classical preset (grid metric, weight 1), else rounded down from the float plane
    (admissible where that is). A `lax.cond`: only the branch the weights select runs (both
    where the weights themselves are batched)."""
    exact = (weights.h_grid == 1) & (weights.h_euclid == 0) & (weights.h_cheb == 0)

    def rounded():
        dtype = jnp.result_type(float)
        return heuristic_keys(heuristic(shape, goal_ij, config, weights, dtype), config)

    return jax.lax.cond(exact, lambda: octile_keys(shape, goal_ij, config), rounded)


def best_moves(g: jax.Array, steps: jax.Array, config: AStarConfig):
    """Each cell's best predecessor move, from final cost keys.

    Returns:
      (parent (H, W) int8 index of the move from each cell's best predecessor (first of
      equals), -1 where no neighbour reaches the cell's cost (the start, unreached cells);
      beyond bool: some cell is left unreached only because its cost key would reach
      ``key_limit``.)
    """
    unreached = config.key_limit
    best = jnp.full(g.shape, unreached, jnp.int32)
    move = jnp.full(g.shape, -1, jnp.int8)
    beyond = jnp.zeros(g.shape, bool)
    for d, (d_row, d_col) in enumerate(moves(config.connectivity)):
        source = shift(g, d_row, d_col, unreached)
        cand = source + steps[d]
        better = cand < best
        best = jnp.where(better, cand, best)
        move = jnp.where(better, jnp.int8(d), move)
        beyond |= (source < unreached) & (steps[d] < unreached) & (cand >= unreached)
    parent = jnp.where((best <= g) & (g < unreached), move, jnp.int8(-1))
    return parent, jnp.any(beyond & (g >= unreached))


def finish(g, settled, iterations, steps, h_keys, start_ij, goal_ij, config) -> SearchOutcome:
    """The pass after a relaxation search: parents, found, ``closed``.

    ``closed`` counts the cells every best-first A* with this heuristic closes: the start,
    the goal and every cell with ``g + h`` below the goal's cost (an A* also closes some of
    the cells with ``g + h`` equal to it, depending on its tie-breaking).

    Args:
      g: (H, W) int32 cost keys, exact on the cells with ``g + h_keys`` below the goal's.
      settled: bool, the search's goal test passed; iterations: int32 iterations run.
      steps: (D, H, W) `step_keys`; h_keys: (H, W) int32 heuristic keys.
      start_ij, goal_ij: (2,) int32 cells; config: `AStarConfig` (static).

    Returns:
      `SearchOutcome`. A goal whose cost key would reach ``key_limit`` is not settled (the
      search reports BUDGET_EXHAUSTED, never a false NO_PATH).
    """
    unreached = config.key_limit
    shape = g.shape
    goal_flat = (goal_ij[0] * shape[1] + goal_ij[1]).astype(jnp.int32)
    g_goal = g[goal_ij[0], goal_ij[1]]
    parent, beyond = best_moves(g, steps, config)
    settled = settled & ((g_goal < unreached) | ~beyond)  # else: out of key range
    found = settled & (g_goal < unreached)
    cells = jnp.arange(shape[0] * shape[1], dtype=jnp.int32).reshape(shape)
    is_start = cells == start_ij[0] * shape[1] + start_ij[1]
    closed = ((g + h_keys < g_goal) | is_start) & (g < unreached) & (cells != goal_flat)
    expanded = jnp.sum(closed, dtype=jnp.int32) + found.astype(jnp.int32)
    return SearchOutcome(parent, expanded, iterations, settled, found, g)
