"""Active-tile engine of the wavefront A* (``AStarConfig(engine="tiled")``).

The grid is cut into T x T tiles (padded with a ring of obstacle tiles). A per-tile key holds
the smallest open ``f`` of the tile. Each outer iteration takes the ``tile_capacity`` tiles
with the smallest keys that lie within ``band`` of the global minimum, gathers each with a
one-cell halo, runs ``local_steps`` closing/relaxation rounds inside it (same rule as the
full-grid engine: close open interior cells with ``f <= min f + band``), scatters interiors
back, merges halo improvements with a scatter-min (re-opening the cell), and refreshes the
keys of the visited tiles and their eight neighbours. Work per iteration is
O(tile_capacity T^2) instead of O(H W). The goal test uses the exact global minimum of the
keys, so lengths stay exact; cells closed differ from the full-grid engine's order. The
heuristic plane is fixed for the whole search (classical h, or the gap mode's Eq 1-5 h with the
gap route; Eq 6's per-iteration weight needs the full-grid engine).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.search.base import SearchOutcome, SearchProblem, move_masks, relax_moves
from gapjax.search.config import AStarConfig
from gapjax.search.costs import cell_cost
from gapjax.search.gap_terms import priority
from gapjax.search.registry import Engine, register
from gapjax.search.tiles import TileLayout


class _Loop(NamedTuple):
    """Loop carry of the tiled engine (flat padded arrays)."""

    g: jax.Array  # (Hp * Wp,)
    open: jax.Array  # (Hp * Wp,) bool
    closed: jax.Array  # (Hp * Wp,) bool
    parent: jax.Array  # (Hp * Wp,) int8
    key: jax.Array  # (nR * nC,) smallest open f per tile (inf if none)
    expanded: jax.Array
    iterations: jax.Array
    done: jax.Array
    found: jax.Array


def _padded_id(real, layout: TileLayout):
    """Padded tile id of real tile ids (row-major in the (rows + 2) x (cols + 2) grid)."""
    return (real // layout.cols + 1) * layout.padded_cols + real % layout.cols + 1


def _ring(layout: TileLayout) -> np.ndarray:
    """Padded ids of the obstacle ring tiles (harmless fillers for unused slots)."""
    ids = np.arange(layout.padded_rows * layout.padded_cols).reshape(layout.padded_rows, -1)
    return np.concatenate([ids[0], ids[-1], ids[1:-1, 0], ids[1:-1, -1]])


def _window_index(padded, layout: TileLayout, halo: int):
    """(N, T + 2 halo, T + 2 halo) flat cell indices of padded tiles ``padded`` (N,)."""
    offsets = jnp.arange(1 - halo, layout.tile + 1 + halo)
    row0, col0 = layout.window_origin(padded // layout.padded_cols, padded % layout.padded_cols)
    rows = row0[:, None, None] + offsets[None, :, None]
    cols = col0[:, None, None] + offsets[None, None, :]
    return rows * layout.width + cols


def _tile_keys(real, g, open_, h, layout):
    """Smallest open f of each real tile in ``real`` (N,)."""
    idx = _window_index(_padded_id(real, layout), layout, 0)
    f = jnp.where(open_[idx], g[idx] + h[idx], jnp.inf)
    return jnp.min(f, axis=(1, 2))


def _neighbours(real, layout):
    """(N * 9,) real tiles and their 8 neighbours, clipped to the map (duplicates allowed)."""
    r, c = real // layout.cols, real % layout.cols
    out = []
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            rr = jnp.clip(r + dr, 0, layout.rows - 1)
            cc = jnp.clip(c + dc, 0, layout.cols - 1)
            out.append(rr * layout.cols + cc)
    return jnp.concatenate(out)


class _Window(NamedTuple):
    g: jax.Array
    open: jax.Array
    closed: jax.Array
    parent: jax.Array
    expanded: jax.Array


def _visit(win: _Window, h, masks, cost, active, threshold, config, tol) -> _Window:
    """``local_steps`` closing/relaxation rounds inside one tile window (halo never closes);
    ``cost`` is the window's surcharge plane (`gapjax.search.costs`) or None."""
    interior = jnp.zeros(win.g.shape, bool).at[1:-1, 1:-1].set(True)

    def expandable(w):
        return w.open & interior & (w.g + h <= threshold) & active

    def more(carry):
        step, w = carry
        return (step < config.local_steps) & jnp.any(expandable(w))

    def round_(carry):
        step, w = carry
        expand = expandable(w)
        best, move = relax_moves(jnp.where(expand, w.g, jnp.inf), masks, None, config, cost)
        improved = best < w.g - tol
        return step + 1, _Window(
            g=jnp.where(improved, best, w.g),
            open=(w.open & ~expand) | improved,
            closed=(w.closed | expand) & ~improved,
            parent=jnp.where(improved, move, w.parent),
            expanded=w.expanded + jnp.sum(expand, dtype=jnp.int32),
        )

    return jax.lax.while_loop(more, round_, (jnp.int32(0), win))[1]


def _merge(state, idx, before, after, layout, tol):
    """Scatter interiors back and merge halo improvements (scatter-min, then re-open)."""
    inner = idx[:, 1:-1, 1:-1]
    g = state.g.at[inner].set(after.g[:, 1:-1, 1:-1])
    open_ = state.open.at[inner].set(after.open[:, 1:-1, 1:-1])
    closed = state.closed.at[inner].set(after.closed[:, 1:-1, 1:-1])
    parent = state.parent.at[inner].set(after.parent[:, 1:-1, 1:-1])
    halo = jnp.ones(idx.shape[1:], bool).at[1:-1, 1:-1].set(False)
    offer = halo & (after.g < before.g - tol)
    g = g.at[idx].min(jnp.where(offer, after.g, jnp.inf))
    win = offer & (after.g <= g[idx])
    target = jnp.where(win, idx, g.shape[0])  # out of range: dropped
    parent = parent.at[target].set(after.parent, mode="drop")
    open_ = open_.at[target].set(True, mode="drop")
    closed = closed.at[target].set(False, mode="drop")
    return g, open_, closed, parent


def _step(state: _Loop, goal_flat, h, masks, cost, layout, config, tol) -> _Loop:
    f_min = jnp.min(state.key)
    g_goal = state.g[goal_flat]
    found = jnp.isfinite(g_goal) & (g_goal <= f_min + tol)
    stop = found | ~jnp.isfinite(f_min)
    threshold = f_min + config.band + tol
    capacity = min(config.tile_capacity, layout.rows * layout.cols, len(_ring(layout)))
    (real,) = jnp.nonzero(state.key <= threshold, size=capacity, fill_value=0)
    active = (state.key[real] <= threshold) & ~stop
    active &= (jnp.arange(capacity) == 0) | (real != 0)  # fill slots repeat tile 0
    filler = jnp.asarray(_ring(layout)[:capacity])
    idx = _window_index(jnp.where(active, _padded_id(real, layout), filler), layout, 1)
    before = _Window(
        state.g[idx],
        state.open[idx],
        state.closed[idx],
        state.parent[idx],
        jnp.zeros(real.shape, jnp.int32),
    )
    win_masks = jnp.moveaxis(masks[:, idx], 0, 1)
    win_cost = None if cost is None else cost[idx]
    visit = jax.vmap(_visit, in_axes=(0, 0, 0, 0, 0, None, None, None))
    after = visit(before, h[idx], win_masks, win_cost, active, threshold, config, tol)
    g, open_, closed, parent = _merge(state, idx, before, after, layout, tol)
    touched = _neighbours(jnp.where(active, real, real[0]), layout)
    key = state.key.at[touched].set(_tile_keys(touched, g, open_, h, layout))
    goal_open = state.open[goal_flat]
    return _Loop(
        g,
        open_,
        closed,
        parent,
        key,
        expanded=state.expanded + jnp.sum(after.expanded, dtype=jnp.int32) + (found & goal_open),
        iterations=state.iterations + (~stop).astype(jnp.int32),
        done=stop,
        found=found,
    )


def search(problem: SearchProblem, config: AStarConfig, dtype, tol: float) -> SearchOutcome:
    """Runs the tiled wavefront for one query (the "tiled" engine).

    The heuristic plane is fixed for the whole search (`gap_terms.priority`: the classical
    h, or the gap mode's Eq 1-5 h with the gap route; Eq 6 needs the full-grid engine).
    ``closed`` counts cell closures, in this engine's order.
    """
    occupied, start_ij, goal_ij = problem.occupied, problem.start_ij, problem.goal_ij
    h = priority(problem, config, dtype)[0].h_eff
    shape = occupied.shape
    layout = TileLayout.of(shape, config.tile, margin=(1, 1, 1, 1))
    row, col = layout.offset
    occ_p = layout.pad(occupied, True)
    masks = move_masks(occ_p, config).reshape(config.connectivity, -1)
    h_p = layout.pad(h, 0.0).ravel()
    cost = cell_cost(problem)
    cost_p = None if cost is None else layout.pad(cost, 0.0).ravel()
    start = (start_ij[0] + row) * layout.width + start_ij[1] + col
    goal_flat = (goal_ij[0] + row) * layout.width + goal_ij[1] + col
    ends_free = ~occ_p.ravel()[start] & ~occ_p.ravel()[goal_flat]
    n_cells = occ_p.size
    g = jnp.full((n_cells,), jnp.inf, h.dtype).at[start].set(0.0)
    open_ = jnp.zeros((n_cells,), bool).at[start].set(ends_free)
    all_tiles = jnp.arange(layout.rows * layout.cols)
    key = _tile_keys(all_tiles, g, open_, h_p, layout)
    zero = jnp.int32(0)
    init = _Loop(
        g,
        open_,
        jnp.zeros((n_cells,), bool),
        jnp.full((n_cells,), -1, jnp.int8),
        key,
        zero,
        zero,
        jnp.asarray(False),
        jnp.asarray(False),
    )
    budget = config.iterations_for(shape)

    def running(state):
        return ~state.done & (state.iterations < budget)

    def body(state):
        return _step(state, goal_flat, h_p, masks, cost_p, layout, config, tol)

    final = jax.lax.while_loop(running, body, init)

    parent = layout.crop(final.parent.reshape(layout.height, layout.width), shape)
    return SearchOutcome(parent, final.expanded, final.iterations, final.done, final.found)


register(Engine("tiled", search, modes=("classical", "gap"), direction_pruning=False, eq6=False))
