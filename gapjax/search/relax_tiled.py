"""Active-tile relaxation engine (``AStarConfig(engine="relax_tiled")``), classical or gap mode.

The relaxation of `gapjax.search.relax` (a Jacobi Bellman-Ford step in exact integer keys)
run on T x T tiles instead of the whole grid. Every tile has a key: a lower bound on the
``g + h`` of the improvements still to be made through it (``key_limit`` if none). An outer
iteration

1. splits the tiles into ``tile_capacity`` fixed groups (every a x b block of tiles holds one
   of each) and picks each group's smallest-key tile if its key is below the smallest key
   plus ``band`` cells (and below the goal's cost); the smallest-key tile is always picked,
2. gathers each picked tile with a one-cell halo of its neighbours' costs and runs up to
   ``local_steps`` relaxation rounds inside it (the halo stays fixed; it stops early once no
   tile changes),
3. writes the interiors back and updates the keys: a tile keeps the smallest ``g + h`` of the
   cells that changed in its last round (they have not been relaxed from yet), and a
   neighbour tile is woken only where the new interior would lower one of its cells (one
   more round, evaluated on the halo): its key takes the smallest new ``g + h`` offered.

The goal is settled once its cost is at most the smallest key: with a consistent heuristic
every later improvement passes through a cell counted in some key and costs at least that
key. This is A*'s goal test, as in the full-grid engine, so the cost is exact, and so is every
cell with ``g + h`` below it (in gap mode, with a heuristic at most e times the cost to go,
the goal cost is at most e times the optimum); `gapjax.search.keys.finish` then picks the
parents and counts ``closed`` the same way for both relaxation engines.

Work is O(tile_capacity T^2 local_steps) per iteration, and only tiles near the front are
visited. The per-query loop batches with plain `jax.vmap` (the batch runs until its slowest
query is settled).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core.grid_ops import DIRECTIONS, shift
from gapjax.search.base import SearchOutcome, SearchProblem
from gapjax.search.config import AStarConfig
from gapjax.search.costs import cell_cost, surcharge_keys
from gapjax.search.gap_terms import fixed_heuristic_keys
from gapjax.search.keys import CARDINAL_KEY, DIAGONAL_KEY, finish, step_keys
from gapjax.search.registry import Engine, register
from gapjax.search.tiles import TileLayout

# Halo cells of a window that belong to the neighbour tile in DIRECTIONS[d]: (row, col)
# index of the window, None = the tile's whole span of rows / columns.
_HALO = ((0, None), (-1, None), (None, 0), (None, -1), (0, 0), (0, -1), (-1, 0), (-1, -1))


def _layout(shape, tile: int) -> TileLayout:
    """Tiles of the grid plus one extra tile row at the bottom, whose first tile (id
    ``rows * cols``, `_dummy`) fills unused slots."""
    return TileLayout.of(shape, tile, margin=(0, 1, 0, 0))


def _dummy(layout: TileLayout) -> int:
    return layout.rows * layout.cols


def _origin(tile_id: jax.Array, layout: TileLayout):
    """Padded (row, col) of the top-left halo cell of tiles ``tile_id``."""
    return layout.window_origin(tile_id // layout.cols, tile_id % layout.cols)


def _windows(plane: jax.Array, tile_id: jax.Array, layout: TileLayout) -> jax.Array:
    """(T + 2, T + 2, K) windows (tile and halo) of ``plane`` for the K tiles ``tile_id``."""
    side = layout.tile + 2

    def one(t):
        row, col = _origin(t, layout)
        return jax.lax.dynamic_slice(plane, (row, col), (side, side))

    return jax.vmap(one, out_axes=-1)(tile_id)


def _shift(a: jax.Array, d_row: int, d_col: int, fill) -> jax.Array:
    """`gapjax.core.grid_ops.shift` on the two leading axes of window stacks."""
    return shift(a, d_row, d_col, fill, axes=(0, 1))


class _Terrain(NamedTuple):
    """Obstacles of the visited windows as keys: 0 free, ``key_limit`` blocked, (T + 2, T + 2, K).
    ``side[d]`` is ``blocked`` shifted by the cardinal move d (the side cells of a diagonal);
    ``cardinal`` and ``diagonal`` are the keys of a move into each cell: the constants, or
    (T + 2, T + 2, K) windows with the clearance surcharge (`gapjax.search.costs`)."""

    blocked: jax.Array
    side: tuple
    cardinal: jax.Array | int = CARDINAL_KEY
    diagonal: jax.Array | int = DIAGONAL_KEY


def _round(g: jax.Array, terrain: _Terrain, cells: np.ndarray, config) -> jax.Array:
    """One Jacobi step on the ``cells`` (static mask) of (T + 2, T + 2, K) windows: the
    interiors, or the halo ring for the offers of `_visit`; the other cells stay as they are.

    A move into a cell costs ``terrain.cardinal`` or ``terrain.diagonal``; ``max`` with
    ``key_limit`` blocks a
    move from an obstacle (its g is ``key_limit``), past an occupied side cell (no corner
    cutting) or into an obstacle (the last ``max``)."""
    unreached = config.key_limit
    near = [_shift(g, d_row, d_col, unreached) for d_row, d_col in DIRECTIONS[:4]]
    nearest = jnp.minimum(jnp.minimum(near[0], near[1]), jnp.minimum(near[2], near[3]))
    best = jnp.minimum(g, nearest + terrain.cardinal)
    if config.connectivity == 8:
        for d_row, d_col in DIRECTIONS[4:]:
            source = _shift(g, d_row, d_col, unreached)
            if not config.corner_cutting:
                source = jnp.maximum(source, terrain.side[DIRECTIONS.index((d_row, 0))])
                source = jnp.maximum(source, terrain.side[DIRECTIONS.index((0, d_col))])
            best = jnp.minimum(best, source + terrain.diagonal)
    return jnp.where(cells, jnp.maximum(best, terrain.blocked), g)


def _interior(side: int) -> np.ndarray:
    """(side, side, 1) static mask of a window's interior (the tile without its halo)."""
    interior = np.zeros((side, side, 1), bool)
    interior[1:-1, 1:-1] = True
    return interior


def _local_rounds(g: jax.Array, terrain: _Terrain, config):
    """Up to ``local_steps`` rounds (fewer once no window changes). Returns (g after the
    last round, g before it)."""
    interior = _interior(g.shape[0])

    def more(carry):
        count, g, before = carry
        return (count < config.local_steps) & jnp.any(g < before)

    def again(carry):
        count, g, _ = carry
        return count + 1, _round(g, terrain, interior, config), g

    first = _round(g, terrain, interior, config)
    _, g, before = jax.lax.while_loop(more, again, (jnp.int32(1), first, g))
    return g, before


def _halo_minima(f: jax.Array) -> jax.Array:
    """(8, K): for (T + 2, T + 2, K) window values, the minimum over the halo cells of each
    neighbour tile (its edge or corner next to the tile; order of DIRECTIONS)."""
    out = []
    for row, col in _HALO:
        if row is None:
            out.append(jnp.min(f[1:-1, col], axis=0))
        elif col is None:
            out.append(jnp.min(f[row, 1:-1], axis=0))
        else:
            out.append(f[row, col])
    return jnp.stack(out)


def _neighbour_ids(tile_id: jax.Array, layout: TileLayout) -> jax.Array:
    """(8, K) ids of the neighbour tiles (order of DIRECTIONS); the dummy outside the
    map and for the dummy itself."""
    row, col = tile_id // layout.cols, tile_id % layout.cols
    real = tile_id < _dummy(layout)
    out = []
    for d_row, d_col in DIRECTIONS:
        r, c = row + d_row, col + d_col
        inside = real & (r >= 0) & (r < layout.rows) & (c >= 0) & (c < layout.cols)
        out.append(jnp.where(inside, r * layout.cols + c, _dummy(layout)))
    return jnp.stack(out).astype(jnp.int32)


class _Loop(NamedTuple):
    g: jax.Array  # (height, width) int32 cost keys
    g_goal: jax.Array  # int32 the goal's cost key (read right after each write-back)
    key: jax.Array  # (rows * cols + 1,) int32 tile keys (module docstring); dummy last
    iterations: jax.Array  # int32 outer iterations run
    settled: jax.Array  # bool: the goal test passed (or nothing is pending)


def _visit(loop: _Loop, tile_id, live, goal_p, h_free, move_keys, layout, config) -> _Loop:
    """Steps 2 and 3 of the module docstring for the tiles ``tile_id`` (dummy where not
    ``live``); ``h_free`` is the padded heuristic plane with ``key_limit`` on obstacles and
    ``move_keys`` the padded (cardinal, diagonal) key planes with the surcharge, or None."""
    unreached = config.key_limit
    g_win = _windows(loop.g, tile_id, layout)
    h_win = _windows(h_free, tile_id, layout)
    blocked_win = jnp.where(h_win < unreached, 0, unreached)
    side = tuple(_shift(blocked_win, d_row, d_col, unreached) for d_row, d_col in DIRECTIONS[:4])
    terrain = _Terrain(blocked_win, side)
    if move_keys is not None:
        cardinal, diagonal = (_windows(plane, tile_id, layout) for plane in move_keys)
        terrain = terrain._replace(cardinal=cardinal, diagonal=diagonal)
    g_last, g_before = _local_rounds(g_win, terrain, config)
    # What the new interiors offer the halo: a halo cell that would improve wakes its tile
    # with its new g + h (a consistent h: no less than the g + h of the cell it comes from).
    interior = _interior(g_win.shape[0])
    from_tile = jnp.where(interior, g_last, unreached)
    across = _round(from_tile, terrain, ~interior, config)
    offered = jnp.where(across < g_last, jnp.minimum(across + h_win, unreached - 1), unreached)
    inner = (slice(1, -1), slice(1, -1))
    g_last, g_before = g_last[inner], g_before[inner]
    f = jnp.minimum(g_last + h_win[inner], unreached - 1)  # changed cells are free
    pending = jnp.where(g_last < g_before, f, unreached)  # not relaxed from yet
    row, col = _origin(tile_id, layout)
    update = jax.lax.ScatterDimensionNumbers(
        update_window_dims=(1, 2), inserted_window_dims=(), scatter_dims_to_operand_dims=(0, 1)
    )
    interiors = jnp.moveaxis(g_last, -1, 0)
    g = jax.lax.scatter(loop.g, jnp.stack([row + 1, col + 1], 1), interiors, update)
    key = loop.key.at[tile_id].set(jnp.where(live, jnp.min(pending, axis=(0, 1)), unreached))
    neighbours = _neighbour_ids(tile_id, layout).ravel()
    key = key.at[neighbours].min(_halo_minima(offered).ravel())
    key = key.at[_dummy(layout)].set(unreached)
    return loop._replace(g=g, g_goal=g[goal_p[0], goal_p[1]], key=key)


def _move_key_planes(cost: jax.Array, layout: TileLayout, config):
    """Padded int32 (cardinal, diagonal) keys of a move into each cell with its surcharge
    (`gapjax.search.keys.step_keys`' values on valid moves)."""
    planes = []
    for key in (CARDINAL_KEY, DIAGONAL_KEY):
        plane = jnp.minimum(key + surcharge_keys(key, cost), config.key_limit - 1)
        planes.append(layout.pad(plane.astype(jnp.int32), config.key_limit - 1))
    return tuple(planes)


def _tile_groups(layout: TileLayout, count: int) -> np.ndarray:
    """(count, M) static tile ids, padded with the dummy: tile (r, c) is in group
    ``(r % a) * b + c % b`` with ``a * b = count`` (a the largest divisor <= sqrt count), so
    the tiles of a group lie apart and every a x b block of tiles has one of each group."""
    a = max(d for d in range(1, math.isqrt(count) + 1) if count % d == 0)
    b = count // a
    row, col = np.divmod(np.arange(_dummy(layout)), layout.cols)
    group = (row % a) * b + col % b
    members = [np.flatnonzero(group == k) for k in range(count)]
    out = np.full((count, max(1, *map(len, members))), _dummy(layout), np.int32)
    for k, ids in enumerate(members):
        out[k, : len(ids)] = ids
    return out


def _step(loop: _Loop, goal_p, h_free, move_keys, groups: np.ndarray, layout, config) -> _Loop:
    """One outer iteration (module docstring): each group's smallest-key tile is visited
    when its key is within the band (so the tile of the smallest key always is)."""
    unreached = config.key_limit
    keys = loop.key[groups]
    first = jnp.argmin(keys, axis=1)
    picked = jnp.take_along_axis(jnp.asarray(groups), first[:, None], axis=1)[:, 0]
    picked_key = jnp.take_along_axis(keys, first[:, None], axis=1)[:, 0]
    smallest = jnp.min(picked_key)
    # The goal's cost comes from the carry: XLA may fuse a read of the plane here into
    # consumers that run after the write-back, and it then copies the plane twice per step.
    g_goal = loop.g_goal
    settled = (g_goal <= smallest) | (smallest >= unreached)
    band = min(round(config.band * CARDINAL_KEY), unreached)  # no int32 overflow below
    bound = jnp.minimum(jnp.minimum(g_goal, unreached), smallest + 1 + band)
    live = (picked_key < bound) & ~settled
    tile_id = jnp.where(live, picked, _dummy(layout)).astype(jnp.int32)
    loop = _visit(loop, tile_id, live, goal_p, h_free, move_keys, layout, config)
    return loop._replace(iterations=loop.iterations + (~settled).astype(jnp.int32), settled=settled)


def search(problem: SearchProblem, config: AStarConfig, dtype=None, tol=None) -> SearchOutcome:
    """Runs the active-tile relaxation for one query (batch it with `jax.vmap`).

    As `gapjax.search.relax.search`; ``config.tile``, ``tile_capacity``, ``local_steps`` and
    ``band`` [cells] set the tiling, and ``max_iterations`` bounds the outer iterations.
    """
    occupied, start_ij, goal_ij = problem.occupied, problem.start_ij, problem.goal_ij
    unreached = config.key_limit
    shape = occupied.shape
    layout = _layout(shape, config.tile)
    cost = cell_cost(problem)
    steps = step_keys(occupied, config, cost)
    move_keys = None if cost is None else _move_key_planes(cost, layout, config)
    h_keys = fixed_heuristic_keys(problem, config)
    h_free = jnp.where(occupied, unreached, jnp.minimum(h_keys, unreached - 1))
    h_free = layout.pad(h_free.astype(jnp.int32), unreached)  # one plane: h and obstacles
    ends_free = ~occupied[start_ij[0], start_ij[1]] & ~occupied[goal_ij[0], goal_ij[1]]
    start_p, goal_p = start_ij + 1, goal_ij + 1  # the layout's offset is (1, 1)
    g = jnp.full((layout.height, layout.width), unreached, jnp.int32)
    g = g.at[start_p[0], start_p[1]].set(jnp.where(ends_free, 0, unreached))
    start_tile = (start_ij[0] // layout.tile) * layout.cols + start_ij[1] // layout.tile
    start_key = jnp.minimum(h_keys[start_ij[0], start_ij[1]], unreached - 1)
    key = jnp.full((_dummy(layout) + 1,), unreached, jnp.int32)
    key = key.at[start_tile].set(jnp.where(ends_free, start_key, unreached))
    budget = config.iterations_for(shape)

    def running(loop):
        return ~loop.settled & (loop.iterations < budget)

    groups = _tile_groups(layout, min(config.tile_capacity, _dummy(layout)))

    def body(loop):
        return _step(loop, goal_p, h_free, move_keys, groups, layout, config)

    init = _Loop(g, g[goal_p[0], goal_p[1]], key, jnp.int32(0), jnp.asarray(False))
    final = jax.lax.while_loop(running, body, init)
    g = layout.crop(final.g, shape)
    return finish(g, final.settled, final.iterations, steps, h_keys, start_ij, goal_ij, config)


register(
    Engine("relax_tiled", search, modes=("classical", "gap"), direction_pruning=False, eq6=False)
)
