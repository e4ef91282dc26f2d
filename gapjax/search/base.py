"""What every search engine shares: the query, the outcome type, moves, the float heuristic,
the path walk.

An engine (`gapjax.search.registry`) turns a `SearchProblem` into a `SearchOutcome`: the
parent move of every reached cell plus counters. `gapjax.search.plan` then walks the
parents back from the goal (`extract_path`) into a `PlanResult`.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core.grid_ops import DIRECTIONS, SQRT2, grid_metric, moves, shift
from gapjax.search.config import AStarConfig, AStarWeights, GapGuide


class SearchProblem(NamedTuple):
    """One query as the engines see it (traced arrays; a pytree).

    Attributes:
      occupied: (H, W) bool, True = obstacle.
      start_ij, goal_ij: (2,) int32 cells (row, col), inside the grid.
      weights: `AStarWeights`.
      guide: `GapGuide` of the gap mode, or None.
      rooms: `gapjax.search.route.RoomGraph` shared by the queries on one map, or None.
      proximity: (H, W) float in [0, 1] of the clearance cost (`gapjax.search.costs`), or
        None: moves cost their length.
    """

    occupied: jax.Array
    start_ij: jax.Array
    goal_ij: jax.Array
    weights: AStarWeights
    guide: GapGuide | None = None
    rooms: object = None
    proximity: jax.Array | None = None


class SearchOutcome(NamedTuple):
    """What an engine returns for one query.

    Attributes:
      parent: (H, W) int8 index into `DIRECTIONS` of the move into each cell on its best
        known path, -1 where none (the start, unreached cells).
      closed: int32 the engine's own count of cells closed (its work; see each engine).
        `gapjax.search.plan` reports ``expanded`` by one rule for every engine instead.
      iterations: int32 outer iterations run.
      done: bool, the search ended: the goal was settled or shown unreachable.
      found: bool, the goal was settled with a path.
      g_keys: (H, W) int32 final cost keys of the relaxation engines (exact below the goal's
        f once done), which `gapjax.search.best_first.count_expanded` resumes from; None.
    """

    parent: jax.Array
    closed: jax.Array
    iterations: jax.Array
    done: jax.Array
    found: jax.Array
    g_keys: jax.Array | None = None


class PlanResult(NamedTuple):
    """Outcome of one search (fixed shapes; no NaN).

    Attributes:
      status: int32 `Status` code (OK, NO_PATH, BUDGET_EXHAUSTED, PATH_OVERFLOW).
      length: grid path length (cardinal 1, diagonal sqrt 2) counted from the path's steps;
        +inf unless a path was found.
      path_ij: (path_capacity, 2) int32 cells start -> goal, padded with the goal. On
        PATH_OVERFLOW it holds the last path_capacity cells (ending at the goal).
      path_len: int32 number of valid cells in path_ij (0 without a path).
      expanded: int32 cells a best-first A* with this query's heuristic closes, ties to the
        highest g, then the lowest raster index (`gapjax.search.best_first`): the same rule
        for every planner and engine; -1 when not counted (``AStarConfig.count_expanded``
        False, or Eq 6's dynamic weight on: that heuristic changes while the search runs).
      iterations: int32 outer iterations of the engine.
      closed: int32 the engine's own count (`SearchOutcome.closed`): cell closures of the
        wavefronts (ties and band included), the relaxations' lower bound (the start, the
        goal and the cells with g* + h < C*, which every best-first A* closes).
    """

    status: jax.Array
    length: jax.Array
    path_ij: jax.Array
    path_len: jax.Array
    expanded: jax.Array
    iterations: jax.Array
    closed: jax.Array


def move_masks(occupied: jax.Array, config: AStarConfig) -> jax.Array:
    """(D, H, W) bool: ``[d, i, j]`` is True when the move DIRECTIONS[d] *into* (i, j) is valid.

    A move is valid when both cells are free and in bounds; without corner cutting a
    diagonal move also needs both side cells free.
    """
    free = ~occupied
    masks = []
    for d_row, d_col in moves(config.connectivity):
        valid = free & shift(free, d_row, d_col, False)
        if d_row and d_col and not config.corner_cutting:
            valid &= shift(free, 0, d_col, False) & shift(free, d_row, 0, False)
        masks.append(valid)
    return jnp.stack(masks)


def relax_moves(g_src: jax.Array, masks: jax.Array, allowed, config: AStarConfig, cost=None):
    """Best candidate cost and move index into every cell from the costs ``g_src``.

    Args:
      g_src: (H, W) float costs of the expanding cells, inf elsewhere.
      masks: (D, H, W) `move_masks`.
      allowed: (D, H, W) bool per *source* cell (direction pruning), or None.
      config: `AStarConfig` (static).
      cost: (H, W) float surcharge of moving into each cell (`gapjax.search.costs`), or None.

    Returns:
      (best (H, W) float, move (H, W) int8 index of the best move, -1 where none).
    """
    best = jnp.full(g_src.shape, jnp.inf, g_src.dtype)
    move = jnp.full(g_src.shape, -1, jnp.int8)
    for d, (d_row, d_col) in enumerate(moves(config.connectivity)):
        src = g_src if allowed is None else jnp.where(allowed[d], g_src, jnp.inf)
        step = SQRT2 if d_row and d_col else 1.0
        if cost is not None:
            step = step * (1.0 + cost)
        cand = jnp.where(masks[d], shift(src, d_row, d_col, jnp.inf) + step, jnp.inf)
        better = cand < best
        best = jnp.where(better, cand, best)
        move = jnp.where(better, jnp.int8(d), move)
    return best, move


def goal_offsets(shape, goal_ij, dtype):
    """|d_row|, |d_col| from every cell to the goal, as (H, W) float planes."""
    rows = jnp.arange(shape[0], dtype=dtype)[:, None]
    cols = jnp.arange(shape[1], dtype=dtype)[None, :]
    goal = goal_ij.astype(dtype)
    zeros = jnp.zeros(shape, dtype)
    return jnp.abs(rows - goal[0]) + zeros, jnp.abs(cols - goal[1]) + zeros


def heuristic(shape, goal_ij, config: AStarConfig, weights: AStarWeights, dtype) -> jax.Array:
    """(H, W) base heuristic h (Eq 1-3 plus the exact grid metric), before gap terms."""
    d_row, d_col = goal_offsets(shape, goal_ij, dtype)
    # hypot is the costly term and has weight 0 in the classical preset: skip it then (a
    # `lax.cond`; both branches run only where the weights themselves are batched).
    euclid = jax.lax.cond(
        weights.h_euclid != 0, lambda: jnp.hypot(d_row, d_col), lambda: jnp.zeros(shape, dtype)
    )
    cheb = jnp.maximum(d_row, d_col)
    grid = grid_metric(d_row, d_col, config.connectivity)
    w = [x.astype(dtype) for x in (weights.h_grid, weights.h_euclid, weights.h_cheb)]
    return w[0] * grid + w[1] * euclid + w[2] * cheb


class _Walk(NamedTuple):
    cell: jax.Array
    steps: jax.Array
    diagonals: jax.Array
    buffer: jax.Array


class Path(NamedTuple):
    """A walked path: (capacity, 2) int32 cells start -> goal padded with the goal, the
    number kept, the move counts and whether it overflowed the buffer."""

    cells_ij: jax.Array
    count: jax.Array
    steps: jax.Array
    diagonals: jax.Array
    overflow: jax.Array


def extract_path(parent, start_ij, goal_ij, found, capacity: int) -> Path:
    """Follows parent moves from the goal back to the start (a bounded `while_loop`).

    Args:
      parent: (H, W) int8 `SearchOutcome.parent`.
      start_ij, goal_ij: (2,) int32 cells.
      found: bool, a path exists (else an empty path).
      capacity: static buffer length; a longer path keeps its last ``capacity`` cells.
    """
    offsets = jnp.asarray(DIRECTIONS, jnp.int32)
    goal = goal_ij.astype(jnp.int32)
    limit = parent.shape[0] * parent.shape[1]
    buffer = jnp.broadcast_to(goal, (capacity, 2))
    init = _Walk(
        jnp.where(found, goal, start_ij.astype(jnp.int32)), jnp.int32(0), jnp.int32(0), buffer
    )

    def unfinished(walk):
        return jnp.any(walk.cell != start_ij) & (walk.steps < limit)

    def back(walk):
        move = parent[walk.cell[0], walk.cell[1]].astype(jnp.int32)
        prev = walk.cell - offsets[jnp.maximum(move, 0)]
        steps = walk.steps + 1
        buffer = walk.buffer.at[steps].set(prev, mode="drop")
        return _Walk(prev, steps, walk.diagonals + (move >= 4), buffer)

    walk = jax.lax.while_loop(unfinished, back, init)
    n_cells = jnp.where(found, walk.steps + 1, 0)
    kept = jnp.minimum(n_cells, capacity)
    t = jnp.arange(capacity)
    picked = walk.buffer[jnp.clip(kept - 1 - t, 0, capacity - 1)]
    cells = jnp.where((t < kept)[:, None], picked, goal)
    return Path(cells, kept.astype(jnp.int32), walk.steps, walk.diagonals, n_cells > capacity)
