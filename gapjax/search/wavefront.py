"""The full-grid wavefront A* (``AStarConfig(engine="full")``): any mode, any weights.

Each outer iteration closes every open cell whose priority ``f`` is within ``band`` of the
smallest open ``f`` at once and relaxes its neighbours with shifted-array operations (eight
bool move masks, one per direction). Cells re-open when their cost ``g`` improves and the
search stops as soon as the goal is settled (``g(goal) <= min f`` over the open set), so with
an admissible heuristic (the ``classical`` preset: octile distance, weight 1) the length is
exact for any ``band``; ``band = 0`` closes only ties and reproduces a best-first A*.

In gap mode the priority is recomputed for every open cell each iteration with the current
Eq 6 weight (a heap would keep the weight of insertion time), and direction pruning
(Sec 2.1.2) masks the moves out of each cell.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.search.base import SearchOutcome, SearchProblem, move_masks, relax_moves
from gapjax.search.config import AStarConfig
from gapjax.search.costs import cell_cost
from gapjax.search.gap_terms import Priority, dynamic_weight, priority
from gapjax.search.registry import Engine, register


class _Search(NamedTuple):
    """Loop carry of the wavefront."""

    g: jax.Array  # (H, W) cost so far, inf when unreached
    open: jax.Array  # (H, W) bool
    closed: jax.Array  # (H, W) bool
    parent: jax.Array  # (H, W) int8 index into DIRECTIONS of the move into the cell, -1 none
    searched: jax.Array  # (K,) bool gap regions with a closed cell (Eq 6)
    expanded: jax.Array  # int32
    iterations: jax.Array  # int32
    done: jax.Array  # bool: the search has ended
    found: jax.Array  # bool: the goal was settled


def _f_values(state: _Search, prio: Priority, config: AStarConfig) -> jax.Array:
    """Priority plane of the iteration (Eq 4-6)."""
    if config.mode == "classical":
        return state.g + prio.h_eff
    n_regions = jnp.sum(prio.valid)
    n_searched = jnp.sum(state.searched & prio.valid)
    w = dynamic_weight(state.expanded, n_regions, n_searched, prio.scale)
    return state.g + (1.0 + prio.dynamic * (w - 1.0)) * prio.h_eff


def _step(state, goal_ij, masks, allowed, cost, prio, config, tol):
    """One wavefront iteration: settle-test, close the f-band, relax its neighbours."""
    f = _f_values(state, prio, config)
    f_min = jnp.min(jnp.where(state.open, f, jnp.inf))
    g_goal = state.g[goal_ij[0], goal_ij[1]]
    found = jnp.isfinite(g_goal) & (g_goal <= f_min + tol)
    stop = found | ~jnp.isfinite(f_min)
    goal_open = state.open[goal_ij[0], goal_ij[1]]
    expand = state.open & (f <= f_min + config.band + tol) & ~stop
    best, move = relax_moves(jnp.where(expand, state.g, jnp.inf), masks, allowed, config, cost)
    improved = best < state.g - tol
    searched = state.searched
    if config.mode == "gap":
        hits = jax.ops.segment_max(expand.ravel(), prio.labels.ravel(), searched.shape[0] + 1)
        searched = searched | hits[:-1]
    return _Search(
        g=jnp.where(improved, best, state.g),
        open=(state.open & ~expand) | improved,
        closed=(state.closed | expand) & ~improved,
        parent=jnp.where(improved, move, state.parent),
        searched=searched,
        expanded=state.expanded + jnp.sum(expand, dtype=jnp.int32) + (found & goal_open),
        iterations=state.iterations + (~stop).astype(jnp.int32),
        done=stop,
        found=found,
    )


def _initial(occupied, start_ij, goal_ij, n_slots, dtype) -> _Search:
    shape = occupied.shape
    ends_free = ~occupied[start_ij[0], start_ij[1]] & ~occupied[goal_ij[0], goal_ij[1]]
    g = jnp.full(shape, jnp.inf, dtype).at[start_ij[0], start_ij[1]].set(0.0)
    open_ = jnp.zeros(shape, bool).at[start_ij[0], start_ij[1]].set(ends_free)
    zero = jnp.int32(0)
    return _Search(
        g=g,
        open=open_,
        closed=jnp.zeros(shape, bool),
        parent=jnp.full(shape, -1, jnp.int8),
        searched=jnp.zeros((n_slots,), bool),
        expanded=zero,
        iterations=zero,
        done=jnp.asarray(False),
        found=jnp.asarray(False),
    )


def search(problem: SearchProblem, config: AStarConfig, dtype, tol: float) -> SearchOutcome:
    """Runs the full-grid wavefront for one query (the "full" engine).

    ``closed`` counts cell closures (a re-opened cell counts each time; ties and the band
    closed together).
    """
    occupied, start_ij, goal_ij = problem.occupied, problem.start_ij, problem.goal_ij
    prio, allowed = priority(problem, config, dtype)
    masks = move_masks(occupied, config)
    cost = cell_cost(problem)
    n_slots = 1 if prio.valid is None else prio.valid.shape[0]
    budget = config.iterations_for(occupied.shape)
    init = _initial(occupied, start_ij, goal_ij, n_slots, prio.h_eff.dtype)

    def running(state):
        return ~state.done & (state.iterations < budget)

    def body(state):
        return _step(state, goal_ij, masks, allowed, cost, prio, config, tol)

    state = jax.lax.while_loop(running, body, init)
    return SearchOutcome(state.parent, state.expanded, state.iterations, state.done, state.found)


register(Engine("full", search, modes=("classical", "gap"), direction_pruning=True, eq6=True))
