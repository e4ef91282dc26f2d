"""Whole-grid relaxation engine (``AStarConfig(engine="relax")``), classical or gap mode.

Every iteration relaxes every cell at once (a Jacobi Bellman-Ford step: each cell takes the
cheapest of its own cost and its valid neighbours' costs plus the move cost), with A*'s
stopping rule: the goal is settled as soon as its cost is at most the smallest ``g + h`` over
the cells that changed in the last iteration, because every later improvement must pass
through one of them. With a consistent heuristic (the ``classical`` preset) the goal cost is
then exact, and so is every cell with ``g + h`` below it; with a heuristic at most e times
the cost to go (the gap mode's stretched h, `AStarWeights.inflation_bound`) the goal cost is
at most e times the optimum, as for weighted A*. Costs are exact integer keys
(`gapjax.search.keys`).

There are no open/closed sets, no parents and no priority selection in the loop: the carry
is the cost plane alone, and the goal test runs every ``CHECK_EVERY`` iterations (each test
is a reduction over the grid). `gapjax.search.keys.finish` then picks the parents and counts
``closed`` (the lower bound every A* closes). Work is O(H W) per iteration and the iterations
are about the optimal path's number of moves.

Under `jax.vmap` a batch shares one loop over a (H, W, B) stack (grid axes first: shifts move
whole vectors) until every query is settled; a settled query's result no longer changes (a
custom batching rule, no per-query select), but it waits for the slowest query of the batch.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core.grid_ops import DIRECTIONS, shift
from gapjax.search.base import SearchOutcome, SearchProblem
from gapjax.search.config import AStarConfig
from gapjax.search.costs import cell_cost
from gapjax.search.gap_terms import fixed_heuristic_keys
from gapjax.search.keys import finish, step_keys
from gapjax.search.registry import Engine, register

CHECK_EVERY = 4


class _Planes(NamedTuple):
    """Move costs of the loop, grid axes first and the batch axis last (size 1 or B)."""

    cardinal: jax.Array  # (H, W, b) key of a cardinal move into the cell, unreached if none
    diagonal: jax.Array  # (n, H, W, b) key of each valid diagonal move into the cell


def _planes(steps: jax.Array, unreached: int) -> _Planes:
    """From (b, D, H, W) `step_keys`. A cardinal move is valid iff both cells are free, and an
    obstacle's key stays ``unreached``; the four valid cardinal moves into a cell cost the same
    (the surcharge is the target's), so one plane serves all four."""
    steps = jnp.moveaxis(steps, 0, -1)  # (D, H, W, b)
    cardinal = jnp.minimum(jnp.min(steps[:4], axis=0), unreached)
    return _Planes(cardinal.astype(jnp.int32), steps[4:])


def _relax(g: jax.Array, planes: _Planes, unreached: int) -> jax.Array:
    """One Jacobi step on (H, W, B) keys (grid axes first: whole-vector shifts)."""

    def source(d_row, d_col):
        return shift(g, d_row, d_col, unreached, axes=(0, 1))

    near = [source(d_row, d_col) for d_row, d_col in DIRECTIONS[:4]]
    nearest = jnp.minimum(jnp.minimum(near[0], near[1]), jnp.minimum(near[2], near[3]))
    best = jnp.minimum(g, nearest + planes.cardinal)
    for k, (d_row, d_col) in enumerate(DIRECTIONS[4 : 4 + planes.diagonal.shape[0]]):
        best = jnp.minimum(best, source(d_row, d_col) + planes.diagonal[k])
    return best


def _grid_min(x: jax.Array, unreached: int) -> jax.Array:
    """(B,) minimum of (H, W, B) keys over the grid axes, as a tree of elementwise minima of
    halves (faster than XLA:CPU's reduction over the leading axes)."""
    for _ in range(2):
        while x.shape[0] > 1:
            if x.shape[0] % 2:
                x = jnp.concatenate([x, jnp.full((1, *x.shape[1:]), unreached, x.dtype)])
            half = x.shape[0] // 2
            x = jnp.minimum(x[:half], x[half:])
        x = x[0]
    return x


class _Loop(NamedTuple):
    g: jax.Array  # (H, W, B)
    settled: jax.Array  # (B,)
    iterations: jax.Array  # (B,) iterations run until settled
    total: jax.Array  # iterations run by the loop


def _search_batch(g0, steps, h, goal_flat, budget: int, unreached: int) -> _Loop:
    """The shared loop over a batch: ``g0`` (B, H, W), ``steps`` (b, D, H, W) and ``h``
    (b, H, W) with b = 1 (shared) or B, ``goal_flat`` (B,). Returns (H, W, B) keys."""
    batch, height, width = g0.shape
    planes = _planes(steps, unreached)
    h = jnp.moveaxis(h, 0, -1)
    goal_flat = jnp.broadcast_to(goal_flat, (batch,))

    def settled_now(g, changed):
        # A changed cell keeps the goal open even where g + h is out of key range: then the
        # loop runs until nothing changes and `best_moves` reports the range exhausted.
        goal_cost = g.reshape(height * width, batch)[goal_flat, jnp.arange(batch)]
        f = jnp.minimum(g + h, unreached - 1)
        return goal_cost <= _grid_min(jnp.where(changed, f, unreached), unreached)

    g0 = jnp.moveaxis(g0, 0, -1)
    zeros = jnp.zeros((batch,), jnp.int32)
    init = _Loop(g0, settled_now(g0, g0 < unreached), zeros, jnp.int32(0))

    def running(loop):
        return ~jnp.all(loop.settled) & (loop.total < budget)

    def body(loop):
        relax = functools.partial(_relax, planes=planes, unreached=unreached)
        steps_now = jnp.minimum(CHECK_EVERY, budget - loop.total)
        before = jax.lax.fori_loop(0, steps_now - 1, lambda _, g: relax(g), loop.g)
        g = relax(before)
        total = loop.total + steps_now
        iterations = jnp.where(loop.settled, loop.iterations, total)
        return _Loop(g, loop.settled | settled_now(g, g < before), iterations, total)

    return jax.lax.while_loop(running, body, init)


@functools.cache
def _kernel(config: AStarConfig, budget: int):
    """The per-query search with a batching rule that runs a batch in one shared loop."""
    unreached = config.key_limit

    @jax.custom_batching.custom_vmap
    def kernel(g0, steps, h, goal_flat):
        out = _search_batch(g0[None], steps[None], h[None], goal_flat[None], budget, unreached)
        return out.g[..., 0], out.settled[0], out.iterations[0]

    @kernel.def_vmap
    def rule(axis_size, in_batched, g0, steps, h, goal_flat):
        def lead(x, batched):  # batch axis first; size 1 where unbatched (it broadcasts)
            return x if batched else x[None]

        g0_b, steps_b, h_b, goal_b = in_batched
        g0 = jnp.broadcast_to(lead(g0, g0_b), (axis_size, *g0.shape[g0_b:]))
        goal_flat = jnp.broadcast_to(goal_flat, (axis_size,))
        out = _search_batch(g0, lead(steps, steps_b), lead(h, h_b), goal_flat, budget, unreached)
        return (jnp.moveaxis(out.g, -1, 0), out.settled, out.iterations), (True, True, True)

    return kernel


def search(problem: SearchProblem, config: AStarConfig, dtype=None, tol=None) -> SearchOutcome:
    """Runs the relaxation search for one query (batch it with `jax.vmap`).

    ``config.max_iterations`` bounds the relaxation iterations; the heuristic is the
    query's plane in ``config.mode`` (`fixed_heuristic_keys`; exact lengths when it is
    consistent).
    ``dtype`` and ``tol`` are unused (integer keys).
    """
    occupied, start_ij, goal_ij = problem.occupied, problem.start_ij, problem.goal_ij
    shape = occupied.shape
    steps = step_keys(occupied, config, cell_cost(problem))
    h_keys = fixed_heuristic_keys(problem, config)
    ends_free = ~occupied[start_ij[0], start_ij[1]] & ~occupied[goal_ij[0], goal_ij[1]]
    g0 = jnp.full(shape, config.key_limit, jnp.int32)
    g0 = g0.at[start_ij[0], start_ij[1]].set(jnp.where(ends_free, 0, config.key_limit))
    goal_flat = (goal_ij[0] * shape[1] + goal_ij[1]).astype(jnp.int32)
    budget = config.iterations_for(shape)
    g, settled, iterations = _kernel(config, budget)(g0, steps, h_keys, goal_flat)
    return finish(g, settled, iterations, steps, h_keys, start_ij, goal_ij, config)


register(Engine("relax", search, modes=("classical", "gap"), direction_pruning=False, eq6=False))
