"""Landmark (ALT) lower bounds on the cost to go: the gap middles and the map corners as
landmarks (Goldberg and Harrelson 2005).

For landmarks L with exact grid distances d_L, the triangle inequality gives
``|d_L(goal) - d_L(n)| <= d(n, goal)`` for every cell n; the largest over the landmarks is an
admissible, consistent heuristic. The distance planes are per map (`landmark_keys`, held by
`gapjax.search.route.RoomGraph`); the plane of a query (`alt_bound`) costs O(L H W).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.core.grid_ops import moves, shift
from gapjax.search.config import AStarConfig, GapGuide
from gapjax.search.keys import CARDINAL_KEY, step_keys


def _nearest_free(occupied: jax.Array, corner) -> jax.Array:
    """(2,) int32 the free cell nearest (Manhattan) to ``corner``; cell 0 on a full grid."""
    rows, cols = jnp.indices(occupied.shape)
    far = occupied.shape[0] + occupied.shape[1]
    dist = jnp.where(occupied, 2 * far, jnp.abs(rows - corner[0]) + jnp.abs(cols - corner[1]))
    flat = jnp.argmin(dist.ravel())
    return jnp.stack(jnp.unravel_index(flat, occupied.shape)).astype(jnp.int32)


def landmark_cells(occupied: jax.Array, guide: GapGuide, n_gaps: int):
    """(L, 2) int32 landmark cells and (L,) bool valid: the free cells nearest the four corners
    of the free cells' bounding box (so padding a grid with obstacles moves none), then the
    middles of the first ``n_gaps`` gap region slots (valid where the slot is and its rounded
    middle is free). L = 4 + n_gaps."""
    height, width = occupied.shape
    free_rows, free_cols = jnp.any(~occupied, axis=1), jnp.any(~occupied, axis=0)
    top, left = jnp.argmax(free_rows), jnp.argmax(free_cols)
    bottom = height - 1 - jnp.argmax(free_rows[::-1])
    right = width - 1 - jnp.argmax(free_cols[::-1])
    corners = [(top, left), (top, right), (bottom, left), (bottom, right)]
    cells = [_nearest_free(occupied, c) for c in corners]
    valid = [jnp.any(~occupied)] * 4
    middles = jnp.rint(guide.region_middle_ij[:n_gaps]).astype(jnp.int32)
    middles = jnp.clip(middles, 0, jnp.asarray([height - 1, width - 1]))
    free = ~occupied[middles[:, 0], middles[:, 1]] & guide.region_valid[:n_gaps]
    return jnp.concatenate([jnp.stack(cells), middles]), jnp.concatenate([jnp.stack(valid), free])


def landmark_keys(occupied: jax.Array, cells: jax.Array, config: AStarConfig) -> jax.Array:
    """(L, H, W) int32 exact grid distance keys from each landmark cell, ``key_limit`` where
    unreachable: Jacobi relaxation of every plane at once until nothing changes."""
    unreached = config.key_limit
    into = step_keys(occupied, config)  # (D, H, W) key of the move into each cell
    n = cells.shape[0]
    g = jnp.full((n, *occupied.shape), unreached, jnp.int32)
    g = g.at[jnp.arange(n), cells[:, 0], cells[:, 1]].set(
        jnp.where(occupied[cells[:, 0], cells[:, 1]], unreached, 0)
    )

    def relax(state):
        g, _ = state
        best = g
        for d, (d_row, d_col) in enumerate(moves(config.connectivity)):
            cand = shift(g, d_row, d_col, unreached) + into[d][None]
            best = jnp.minimum(best, jnp.minimum(cand, unreached))
        return best, jnp.any(best < g)

    g, _ = jax.lax.while_loop(lambda s: s[1], relax, (g, jnp.asarray(True)))
    return g


def alt_bound(keys: jax.Array, valid: jax.Array, goal_ij, unreached: int, dtype) -> jax.Array:
    """(H, W) float lower bound [cells] on the cost to ``goal_ij``: the largest
    ``|d_L(goal) - d_L(n)|`` over the valid landmarks that reach both (0 where none),
    in keys / CARDINAL_KEY (within 3e-6 relative of the length; the engines round it down to
    keys, where it is exact)."""
    at_goal = keys[:, goal_ij[0], goal_ij[1]]
    usable = valid & (at_goal < unreached)
    both = usable[:, None, None] & (keys < unreached)
    gap = jnp.where(both, jnp.abs(at_goal[:, None, None] - keys), 0)
    return jnp.max(gap, axis=0).astype(dtype) / CARDINAL_KEY
