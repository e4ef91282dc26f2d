"""Active-tile relaxation engine of the classical search (``AStarConfig(engine="relax_tiled")``).

The relaxation of `gapjax.astar_relax` (a Jacobi Bellman-Ford step in exact integer keys)
run on T x T tiles instead of the whole grid. Every tile has a key: the smallest ``g + h``
over its cells whose improvement has not reached all their neighbours yet (UNREACHED if
none). An outer iteration

1. picks up to ``tile_capacity`` tiles with a key below the smallest key plus ``band`` cells
   (and below the goal's cost),
2. gathers each with a one-cell halo of its neighbours' costs and runs up to ``local_steps``
   relaxation rounds inside it (the halo stays fixed; it stops early once no tile changes),
3. writes the interiors back and updates the keys: a tile keeps the smallest ``g + h`` of the
   cells that changed in its last round (they have not been relaxed from yet), and every
   neighbour tile gets the smallest ``g + h`` of the changed cells on the edge or corner it
   shares (it will pull them through its halo).

The goal is settled once its cost is at most the smallest key: with a consistent heuristic
every later improvement passes through a pending cell and costs at least that cell's
``g + h``. This is A*'s goal test, as in the full-grid engine, so the cost is exact, and so is
every cell with ``g + h`` below it; `gapjax.astar_relax.finish` then picks the parents and
counts ``expanded`` the same way for both engines.

Work is O(tile_capacity T^2 local_steps) per iteration, and only tiles near the front are
visited. Measured (`sweeps/bench_global.py`, one query per call): much faster than the
full-grid engine from about 64 x 64 cells up, slower on 32 x 32 maps. The per-query loop
batches with plain `jax.vmap` (the batch runs until its slowest query is settled).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax import astar
from gapjax.astar_relax import (
    CARDINAL_KEY,
    DIAGONAL_KEY,
    UNREACHED,
    finish,
    query_heuristic_keys,
    shift_keys,
    step_keys,
)

# Edge or corner of a tile shared with the neighbour in astar.DIRECTIONS[d]: (row, col) index
# of the tile's cells, None = the whole row / column.
_SHARED = ((0, None), (-1, None), (None, 0), (None, -1), (0, 0), (0, -1), (-1, 0), (-1, -1))


class _Layout(NamedTuple):
    """Static tiling of an (H, W) grid: ``rows`` x ``cols`` tiles of ``tile`` cells. The
    padded planes are (height, width): a one-cell obstacle ring around the tiles and one
    extra tile row at the bottom, whose first tile (id ``rows * cols``) is the "dummy" that
    fills unused slots; every window of a tile with its halo lies inside the planes."""

    tile: int
    rows: int
    cols: int

    @property
    def dummy(self) -> int:
        return self.rows * self.cols

    @property
    def height(self) -> int:
        return (self.rows + 1) * self.tile + 2

    @property
    def width(self) -> int:
        return self.cols * self.tile + 2


def _layout(shape, tile: int) -> _Layout:
    return _Layout(tile, -(-shape[0] // tile), -(-shape[1] // tile))


def _pad(a: jax.Array, layout: _Layout, fill) -> jax.Array:
    """(H, W) -> (height, width): ``a`` at offset (1, 1), ``fill`` around it."""
    out = jnp.full((layout.height, layout.width), fill, a.dtype)
    return out.at[1 : 1 + a.shape[0], 1 : 1 + a.shape[1]].set(a)


def _origin(tile_id: jax.Array, layout: _Layout):
    """Padded (row, col) of the top-left halo cell of tiles ``tile_id``."""
    return (tile_id // layout.cols) * layout.tile, (tile_id % layout.cols) * layout.tile


def _windows(plane: jax.Array, tile_id: jax.Array, layout: _Layout) -> jax.Array:
    """(T + 2, T + 2, K) windows (tile and halo) of ``plane`` for the K tiles ``tile_id``."""
    side = layout.tile + 2

    def one(t):
        row, col = _origin(t, layout)
        return jax.lax.dynamic_slice(plane, (row, col), (side, side))

    return jax.vmap(one, out_axes=-1)(tile_id)


def _shift(a: jax.Array, d_row: int, d_col: int) -> jax.Array:
    """``out[i, j] = a[i - d_row, j - d_col]`` on the two leading axes, UNREACHED outside."""
    return shift_keys(a, d_row, d_col, axes=(0, 1))


class _Terrain(NamedTuple):
    """Obstacles of the visited windows as keys: 0 free, UNREACHED blocked, (T + 2, T + 2, K).
    ``side[d]`` is ``blocked`` shifted by the cardinal move d (the side cells of a diagonal)."""

    blocked: jax.Array
    side: tuple


def _round(g: jax.Array, terrain: _Terrain, interior: jax.Array, config) -> jax.Array:
    """One Jacobi step on the interiors of (T + 2, T + 2, K) windows; halos stay as they are.

    A move into a cell costs CARDINAL_KEY or DIAGONAL_KEY; ``max`` with UNREACHED blocks a
    move from an obstacle (its g is UNREACHED), past an occupied side cell (no corner
    cutting) or into an obstacle (the last ``max``)."""
    near = [_shift(g, d_row, d_col) for d_row, d_col in astar.DIRECTIONS[:4]]
    nearest = jnp.minimum(jnp.minimum(near[0], near[1]), jnp.minimum(near[2], near[3]))
    best = jnp.minimum(g, nearest + CARDINAL_KEY)
    if config.connectivity == 8:
        for d_row, d_col in astar.DIRECTIONS[4:]:
            source = _shift(g, d_row, d_col)
            if not config.corner_cutting:
                source = jnp.maximum(source, terrain.side[astar.DIRECTIONS.index((d_row, 0))])
                source = jnp.maximum(source, terrain.side[astar.DIRECTIONS.index((0, d_col))])
            best = jnp.minimum(best, source + DIAGONAL_KEY)
    return jnp.where(interior, jnp.maximum(best, terrain.blocked), g)


def _local_rounds(g: jax.Array, terrain: _Terrain, config):
    """Up to ``local_steps`` rounds (fewer once no window changes). Returns (g after the
    last round, g before it)."""
    side = g.shape[0]
    interior = np.zeros((side, side, 1), bool)
    interior[1:-1, 1:-1] = True

    def more(carry):
        count, g, before = carry
        return (count < config.local_steps) & jnp.any(g < before)

    def again(carry):
        count, g, _ = carry
        return count + 1, _round(g, terrain, interior, config), g

    first = _round(g, terrain, interior, config)
    _, g, before = jax.lax.while_loop(more, again, (jnp.int32(1), first, g))
    return g, before


def _shared_minima(f: jax.Array) -> jax.Array:
    """(8, K): for (T, T, K) values, the minimum over the edge or corner shared with each
    neighbour (order of astar.DIRECTIONS)."""
    out = []
    for row, col in _SHARED:
        if row is None:
            out.append(jnp.min(f[:, col], axis=0))
        elif col is None:
            out.append(jnp.min(f[row], axis=0))
        else:
            out.append(f[row, col])
    return jnp.stack(out)


def _neighbour_ids(tile_id: jax.Array, layout: _Layout) -> jax.Array:
    """(8, K) ids of the neighbour tiles (order of astar.DIRECTIONS); the dummy outside the
    map and for the dummy itself."""
    row, col = tile_id // layout.cols, tile_id % layout.cols
    real = tile_id < layout.dummy
    out = []
    for d_row, d_col in astar.DIRECTIONS:
        r, c = row + d_row, col + d_col
        inside = real & (r >= 0) & (r < layout.rows) & (c >= 0) & (c < layout.cols)
        out.append(jnp.where(inside, r * layout.cols + c, layout.dummy))
    return jnp.stack(out).astype(jnp.int32)


class _Loop(NamedTuple):
    g: jax.Array  # (height, width) int32 cost keys
    key: jax.Array  # (rows * cols + 1,) int32 smallest pending g + h per tile; dummy last
    iterations: jax.Array  # int32 outer iterations run
    settled: jax.Array  # bool: the goal test passed (or nothing is pending)


def _visit(loop: _Loop, tile_id, live, h_free, layout: _Layout, config) -> _Loop:
    """Steps 2 and 3 of the module docstring for the tiles ``tile_id`` (dummy where not
    ``live``); ``h_free`` is the padded heuristic plane with UNREACHED on obstacles."""
    g_win = _windows(loop.g, tile_id, layout)
    h_win = _windows(h_free, tile_id, layout)
    blocked_win = jnp.where(h_win < UNREACHED, 0, UNREACHED)
    side = tuple(_shift(blocked_win, d_row, d_col) for d_row, d_col in astar.DIRECTIONS[:4])
    g_last, g_before = _local_rounds(g_win, _Terrain(blocked_win, side), config)
    inner = (slice(1, -1), slice(1, -1))
    g_last, g_before, g_win = g_last[inner], g_before[inner], g_win[inner]
    f = jnp.minimum(g_last + h_win[inner], UNREACHED - 1)  # changed cells are free
    pending = jnp.where(g_last < g_before, f, UNREACHED)  # not relaxed from yet
    changed = jnp.where(g_last < g_win, f, UNREACHED)  # neighbours must pull these
    row, col = _origin(tile_id, layout)
    update = jax.lax.ScatterDimensionNumbers(
        update_window_dims=(1, 2), inserted_window_dims=(), scatter_dims_to_operand_dims=(0, 1)
    )
    interiors = jnp.moveaxis(g_last, -1, 0)
    g = jax.lax.scatter(loop.g, jnp.stack([row + 1, col + 1], 1), interiors, update)
    key = loop.key.at[tile_id].set(jnp.where(live, jnp.min(pending, axis=(0, 1)), UNREACHED))
    neighbours = _neighbour_ids(tile_id, layout).ravel()
    key = key.at[neighbours].min(_shared_minima(changed).ravel())
    key = key.at[layout.dummy].set(UNREACHED)
    return loop._replace(g=g, key=key)


def _step(loop: _Loop, goal_p, h_free, layout: _Layout, config) -> _Loop:
    """One outer iteration (module docstring)."""
    smallest = jnp.min(loop.key)
    g_goal = loop.g[goal_p[0], goal_p[1]]
    settled = (g_goal <= smallest) | (smallest >= UNREACHED)
    band = min(round(config.band * CARDINAL_KEY), UNREACHED)  # no int32 overflow below
    bound = jnp.minimum(jnp.minimum(g_goal, UNREACHED), smallest + 1 + band)
    capacity = min(config.tile_capacity, layout.dummy)
    (picked,) = jnp.nonzero(loop.key < bound, size=capacity, fill_value=layout.dummy)
    live = (picked != layout.dummy) & ~settled
    tile_id = jnp.where(live, picked, layout.dummy).astype(jnp.int32)
    loop = _visit(loop, tile_id, live, h_free, layout, config)
    return loop._replace(iterations=loop.iterations + (~settled).astype(jnp.int32), settled=settled)


def search(occupied, start_ij, goal_ij, h, config: astar.AStarConfig, weights):
    """Runs the active-tile relaxation for one query (batch it with `jax.vmap`).

    Args and returns as `gapjax.astar_relax.search`; ``config.tile``, ``tile_capacity``,
    ``local_steps`` and ``band`` [cells] set the tiling, and ``max_iterations`` bounds the
    outer iterations (`RelaxSearch.iterations` counts them).
    """
    shape = occupied.shape
    layout = _layout(shape, config.tile)
    steps = step_keys(occupied, config)
    h_keys = query_heuristic_keys(shape, goal_ij, h, config, weights)
    h_free = jnp.where(occupied, UNREACHED, jnp.minimum(h_keys, UNREACHED - 1))
    h_free = _pad(h_free.astype(jnp.int32), layout, UNREACHED)  # one plane: h and obstacles
    ends_free = ~occupied[start_ij[0], start_ij[1]] & ~occupied[goal_ij[0], goal_ij[1]]
    start_p, goal_p = start_ij + 1, goal_ij + 1
    g = jnp.full((layout.height, layout.width), UNREACHED, jnp.int32)
    g = g.at[start_p[0], start_p[1]].set(jnp.where(ends_free, 0, UNREACHED))
    start_tile = (start_ij[0] // layout.tile) * layout.cols + start_ij[1] // layout.tile
    start_key = jnp.minimum(h_keys[start_ij[0], start_ij[1]], UNREACHED - 1)
    # The start never counts as changed, so its neighbour tiles start pending too.
    woken = jnp.concatenate([start_tile[None], _neighbour_ids(start_tile[None], layout)[:, 0]])
    key = jnp.full((layout.dummy + 1,), UNREACHED, jnp.int32)
    key = key.at[woken].set(jnp.where(ends_free, start_key, UNREACHED))
    key = key.at[layout.dummy].set(UNREACHED)
    budget = config.iterations_for(shape)

    def running(loop):
        return ~loop.settled & (loop.iterations < budget)

    def body(loop):
        return _step(loop, goal_p, h_free, layout, config)

    init = _Loop(g, key, jnp.int32(0), jnp.asarray(False))
    final = jax.lax.while_loop(running, body, init)
    g = final.g[1 : 1 + shape[0], 1 : 1 + shape[1]]
    return finish(g, final.settled, final.iterations, steps, h_keys, start_ij, goal_ij, config)
