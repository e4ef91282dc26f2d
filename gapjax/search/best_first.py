"""The exact best-first A* (``AStarConfig(engine="best_first")``) and the ``expanded`` count.

One cell is closed per iteration: the open cell with the lowest ``f = g + h``, ties to the
highest ``g``, then to the lowest raster index (row * W + col). Costs and heuristic are
integer keys (`gapjax.search.keys`: the float heuristic plane rounded down), so ties are
exact and a heapq A* with the same keys and rule closes the same cells in the same order
(`gapjax.testing.search.best_first_astar`). A cell whose ``g`` improves re-opens, closed or
not (an inadmissible gap-mode heuristic needs it); the search ends when the goal is closed.

This rule defines ``expanded`` for every planner and engine (`count_expanded`): the number of
closures (a re-opened cell counts each time it is closed; the goal counts once). The loop keeps
each row's smallest key and recomputes the three rows a closure touches: O(H + W) per closure.
After a relaxation engine (exact costs, consistent heuristic) the count resumes from the state
in which every cell with ``f < C*`` is closed, so only the ties are closed one by one.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core.grid_ops import DIRECTIONS, moves, shift
from gapjax.search.base import SearchOutcome, SearchProblem
from gapjax.search.config import AStarConfig
from gapjax.search.costs import cell_cost
from gapjax.search.gap_terms import priority
from gapjax.search.keys import heuristic_keys, query_heuristic_keys, step_keys
from gapjax.search.registry import Engine, register


class _Search(NamedTuple):
    """Loop carry: (H, W) planes and counters."""

    g: jax.Array  # int32 cost keys, key_limit where unreached
    open: jax.Array  # bool
    parent: jax.Array  # int8 index into DIRECTIONS of the move into the cell, -1 none
    row_f: jax.Array  # (H,) int32 smallest open f of each row, _BIG where none
    row_rank: jax.Array  # (H,) int32 smallest key_limit - g among the row's cells at row_f
    closures: jax.Array  # int32 cells closed so far (re-closures counted)
    done: jax.Array  # bool
    found: jax.Array  # bool


def out_keys(occupied: jax.Array, config: AStarConfig, allowed=None, cost=None) -> jax.Array:
    """(H, W, D) int32 key cost of the move DIRECTIONS[d] *out of* each cell, ``key_limit``
    where invalid (or dropped by direction pruning: ``allowed`` (D, H, W) per source cell);
    ``cost`` the clearance surcharge plane (`gapjax.search.costs`) or None."""
    return out_from_into(step_keys(occupied, config, cost), config, allowed)


def out_from_into(into: jax.Array, config: AStarConfig, allowed=None) -> jax.Array:
    """`out_keys` from (D, H, W) `gapjax.search.keys.step_keys` (moves *into* each cell)."""
    out = []
    for d, (d_row, d_col) in enumerate(moves(config.connectivity)):
        ahead = shift(into[d], -d_row, -d_col, config.key_limit)  # into the cell d ahead
        out.append(ahead if allowed is None else jnp.where(allowed[d], ahead, config.key_limit))
    return jnp.stack(out, axis=-1).astype(jnp.int32)


_BIG = 2**31 - 1  # above every f key (keys stay below 2**30)


def _row_keys(g, open_, h_keys, unreached: int):
    """Per row of (R, W) planes: (smallest open f, smallest ``unreached - g`` among the open
    cells at that f), _BIG where a row has no open cell."""
    f = jnp.where(open_, g + h_keys, _BIG)
    f_min = jnp.min(f, axis=1)
    rank = jnp.where(f == f_min[:, None], unreached - g, _BIG)
    return f_min, jnp.min(rank, axis=1)


def _pick(state: _Search, h_keys: jax.Array, unreached: int):
    """Flat index of the next cell to close (lowest f, highest g, lowest raster index) and
    whether any cell is open: the row from the per-row keys, then the column in that row."""
    f_min = jnp.min(state.row_f)
    row = jnp.argmin(jnp.where(state.row_f == f_min, state.row_rank, _BIG)).astype(jnp.int32)
    f = jnp.where(state.open[row], state.g[row] + h_keys[row], _BIG)
    rank = jnp.where(f == f_min, unreached - state.g[row], _BIG)
    col = jnp.argmin(rank).astype(jnp.int32)
    return row * state.g.shape[1] + col, f_min < _BIG


def _update_rows(state: _Search, row, h_keys, unreached: int) -> _Search:
    """Recomputes the row keys of rows ``row - 1 .. row + 1`` (the rows a closure touches)."""
    height, width = state.g.shape
    span = min(3, height)
    first = jnp.clip(row - 1, 0, height - span)

    def rows(a):
        return jax.lax.dynamic_slice(a, (first, jnp.zeros_like(first)), (span, width))

    f_min, rank = _row_keys(rows(state.g), rows(state.open), rows(h_keys), unreached)
    return state._replace(
        row_f=jax.lax.dynamic_update_slice(state.row_f, f_min, (first,)),
        row_rank=jax.lax.dynamic_update_slice(state.row_rank, rank, (first,)),
    )


def _close(state: _Search, cell, any_open, out, goal_flat, unreached: int) -> _Search:
    """Closes the flat cell ``cell`` and relaxes its moves; only the end test when ``cell`` is
    the goal, nothing but ``done`` when no cell is open. Every plane changes by scatters
    (in place in the loop), never by a whole-plane select."""
    height, width = state.g.shape
    i, j = cell // width, cell % width
    is_goal = any_open & (cell == goal_flat)
    n_moves = out.shape[-1]
    offsets = jnp.asarray(DIRECTIONS[:n_moves], jnp.int32)
    rows, cols = i + offsets[:, 0], j + offsets[:, 1]
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    rows, cols = jnp.clip(rows, 0, height - 1), jnp.clip(cols, 0, width - 1)
    cand = state.g[i, j] + out[i, j]  # (D,) keys below 2**30: no overflow
    better = any_open & ~is_goal & inside & (out[i, j] < unreached)
    better &= cand < state.g[rows, cols]
    rows_w, cols_w = jnp.where(better, rows, height), jnp.where(better, cols, width)
    moves_d = jnp.arange(n_moves, dtype=jnp.int8)
    return state._replace(
        g=state.g.at[rows_w, cols_w].set(cand, mode="drop"),
        open=state.open.at[i, j]
        .set(state.open[i, j] & ~any_open)
        .at[rows_w, cols_w]
        .set(True, mode="drop"),
        parent=state.parent.at[rows_w, cols_w].set(moves_d, mode="drop"),
        closures=state.closures + any_open.astype(jnp.int32),
        done=is_goal | ~any_open,
        found=is_goal,
    )


def query_keys(problem: SearchProblem, config: AStarConfig):
    """(h_keys (H, W) int32, out (H, W, D) int32) of one query: the heuristic the engines of
    ``config.mode`` use (the gap terms folded in) and the move costs (with direction pruning)."""
    occupied, cost = problem.occupied, cell_cost(problem)
    if config.mode == "classical":
        h_keys = query_heuristic_keys(occupied.shape, problem.goal_ij, config, problem.weights)
        return h_keys, out_keys(occupied, config, cost=cost)
    prio, allowed = priority(problem, config, jnp.result_type(float))
    return heuristic_keys(prio.h_eff, config), out_keys(occupied, config, allowed, cost)


def best_first(problem: SearchProblem, config: AStarConfig) -> _Search:
    """Runs the exact best-first A* of one query; the final loop carry."""
    h_keys, out = query_keys(problem, config)
    return run_keys(problem.occupied, problem.start_ij, problem.goal_ij, h_keys, out, config)


def run_keys(occupied, start_ij, goal_ij, h_keys, out, config: AStarConfig) -> _Search:
    """The best-first loop on given key planes: ``h_keys`` (H, W) int32 heuristic keys (any,
    admissible or not, below ``key_limit``) and ``out`` (H, W, D) `out_keys`."""
    unreached = config.key_limit
    shape = occupied.shape
    ends_free = ~occupied[start_ij[0], start_ij[1]] & ~occupied[goal_ij[0], goal_ij[1]]
    g = jnp.full(shape, unreached, jnp.int32).at[start_ij[0], start_ij[1]].set(0)
    open_ = jnp.zeros(shape, bool).at[start_ij[0], start_ij[1]].set(ends_free)
    return run_from(g, open_, jnp.int32(0), goal_ij, h_keys, out, config)


def run_from(g, open_, closures, goal_ij, h_keys, out, config: AStarConfig) -> _Search:
    """The best-first loop from a given state: cost keys ``g``, the open cells and the
    closures so far (closed cells are those with ``g`` below ``key_limit`` not open)."""
    unreached = config.key_limit
    shape = g.shape
    row_f, row_rank = _row_keys(g, open_, h_keys, unreached)
    init = _Search(
        g=g,
        open=open_,
        parent=jnp.full(shape, -1, jnp.int8),
        row_f=row_f,
        row_rank=row_rank,
        closures=closures,
        done=jnp.asarray(False),
        found=jnp.asarray(False),
    )
    goal_flat = (goal_ij[0] * shape[1] + goal_ij[1]).astype(jnp.int32)
    budget = config.iterations_for(shape)

    def running(state):
        return ~state.done & (state.closures < budget)

    def body(state):
        cell, any_open = _pick(state, h_keys, unreached)
        closed = _close(state, cell, any_open, out, goal_flat, unreached)
        return _update_rows(closed, cell // shape[1], h_keys, unreached)

    return jax.lax.while_loop(running, body, init)


def _after_exact_costs(g_exact, h_keys, into, start_ij, goal_ij, config: AStarConfig):
    """The best-first state once every cell with ``f < C*`` is closed, from exact cost keys
    (a relaxation engine's, settled): those cells closed with their costs, their neighbours
    open with the costs the closures offered. With a consistent heuristic the best-first A*
    passes through this state (it closes cells in non-decreasing f, each once), whatever
    order it closed them in: (g, open, closures)."""
    unreached = config.key_limit
    shape = g_exact.shape
    g_goal = g_exact[goal_ij[0], goal_ij[1]]
    cells = jnp.arange(shape[0] * shape[1], dtype=jnp.int32).reshape(shape)
    is_start = cells == start_ij[0] * shape[1] + start_ij[1]
    is_goal = cells == goal_ij[0] * shape[1] + goal_ij[1]
    reached = g_exact < unreached
    below = jnp.where(g_goal < unreached, g_exact + h_keys < g_goal, True)
    closed = (below | is_start) & reached & ~is_goal
    g_closed = jnp.where(closed, g_exact, unreached)
    offered = jnp.full(shape, unreached, jnp.int32)
    for d, (d_row, d_col) in enumerate(moves(config.connectivity)):
        cand = shift(g_closed, d_row, d_col, unreached) + into[d]
        offered = jnp.minimum(offered, jnp.minimum(cand, unreached))
    open_ = ~closed & ((offered < unreached) | (is_start & reached))  # start == goal: open
    g = jnp.where(closed, g_exact, jnp.where(open_, offered, unreached))
    return g, open_, jnp.sum(closed, dtype=jnp.int32)


def search(problem: SearchProblem, config: AStarConfig, dtype, tol: float) -> SearchOutcome:
    """The "best_first" engine: ``expanded`` and ``iterations`` are its closures."""
    del dtype, tol  # integer keys: exact
    state = best_first(problem, config)
    return SearchOutcome(state.parent, state.closures, state.closures, state.done, state.found)


def count_expanded(
    problem: SearchProblem, config: AStarConfig, g_exact=None, settled=None
) -> jax.Array:
    """int32 ``expanded`` of one query: the closures of the best-first A* with the heuristic
    of ``config.mode`` and the weights (whatever engine found the path).

    Args:
      g_exact: (H, W) int32 cost keys of a relaxation search, exact on every cell with f
        below the goal's cost once ``settled`` (bool), or None. With a consistent heuristic
        (classical mode, only the grid metric, weight <= 1) and ``settled`` the count then
        resumes from the state after those cells (`_after_exact_costs`): the same count, a
        loop over the ties only.
    """
    if g_exact is None or config.mode != "classical":
        return best_first(problem, config).closures
    into = step_keys(problem.occupied, config, cell_cost(problem))
    out = out_from_into(into, config)
    h_keys = query_heuristic_keys(problem.occupied.shape, problem.goal_ij, config, problem.weights)
    w = problem.weights
    consistent = (w.h_euclid == 0) & (w.h_cheb == 0) & (w.h_grid >= 0) & (w.h_grid <= 1)
    consistent &= settled

    def resumed():
        state = _after_exact_costs(g_exact, h_keys, into, problem.start_ij, problem.goal_ij, config)
        return run_from(*state, problem.goal_ij, h_keys, out, config).closures

    def fresh():
        occupied, start_ij, goal_ij = problem.occupied, problem.start_ij, problem.goal_ij
        return run_keys(occupied, start_ij, goal_ij, h_keys, out, config).closures

    return jax.lax.cond(consistent, resumed, fresh)


register(
    Engine("best_first", search, modes=("classical", "gap"), direction_pruning=True, eq6=False)
)
