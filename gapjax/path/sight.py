"""Line of sight on an occupancy grid: a conservative supercover test between cell centres.

Every cell the segment between two cell centres touches, including both side cells where it
passes exactly through a grid corner, must be free. A one-step diagonal therefore passes
exactly when the no-corner-cutting move is valid.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class _Ray(NamedTuple):
    cell: jax.Array  # (2,) int32 current cell
    crossed: jax.Array  # (2,) int32 row / column boundaries crossed so far
    blocked: jax.Array  # bool


def _free(occupied, cell):
    return ~occupied[cell[0], cell[1]]


@jax.jit
def line_of_sight(occupied, a_ij, b_ij) -> jax.Array:
    """True when the segment between the centres of cells a and b touches only free cells.

    Exact integer grid traversal (Amanatides-Woo with rational crossing times); where the
    segment passes exactly through a grid corner both side cells must be free (conservative
    supercover). `jit`/`vmap`-able; a `while_loop` of at most |di| + |dj| steps.

    Args:
      occupied: (H, W) bool, True = obstacle.
      a_ij: (2,) int (row, col) cell inside the grid.
      b_ij: (2,) int (row, col) cell inside the grid.

    Returns:
      bool scalar.
    """
    occupied = jnp.asarray(occupied, bool)
    a_ij = jnp.asarray(a_ij, jnp.int32)
    delta = jnp.asarray(b_ij, jnp.int32) - a_ij
    n = jnp.abs(delta)
    sign = jnp.sign(delta)

    def going(ray):
        return jnp.any(ray.crossed < n) & ~ray.blocked

    def advance(ray):
        k = ray.crossed
        row_t, col_t = (2 * k[0] + 1) * n[1], (2 * k[1] + 1) * n[0]  # crossing times x 2 n0 n1
        row_left, col_left = k[0] < n[0], k[1] < n[1]
        row_go = row_left & (~col_left | (row_t <= col_t))
        col_go = col_left & (~row_left | (col_t <= row_t))
        corner = row_go & col_go
        side_a = ray.cell + jnp.stack([sign[0], 0])
        side_b = ray.cell + jnp.stack([0, sign[1]])
        corner_free = ~corner | (_free(occupied, side_a) & _free(occupied, side_b))
        step = jnp.stack([row_go, col_go]).astype(jnp.int32)
        cell = ray.cell + step * sign
        blocked = ~corner_free | ~_free(occupied, cell)
        return _Ray(cell, k + step, blocked)

    init = _Ray(a_ij, jnp.zeros(2, jnp.int32), ~_free(occupied, a_ij))
    return ~jax.lax.while_loop(going, advance, init).blocked


def visible_from(occupied, path_ij, anchor, active, chunk: int) -> jax.Array:
    """(P,) bool line of sight from path node ``anchor`` to every node (False where inactive).

    The slots go in chunks of ``chunk``, from the first chunk with an active node to the last
    (a `lax.fori_loop` with traced bounds): a vmapped ray loop runs every lane for as long as
    its longest ray, and the path buffer (4 (H + W) slots) is mostly empty."""
    origin = path_ij[anchor]
    slots = path_ij.shape[0]
    targets = jnp.where(active[:, None], path_ij, origin)

    def sight(part_targets):
        return jax.vmap(line_of_sight, in_axes=(None, None, 0))(occupied, origin, part_targets)

    if slots <= chunk:
        return sight(targets) & active
    pad = -slots % chunk
    targets = jnp.concatenate([targets, jnp.broadcast_to(origin, (pad, 2))])
    idx = jnp.arange(slots)
    first = jnp.min(jnp.where(active, idx, slots)) // chunk
    last = jnp.max(jnp.where(active, idx, -1)) // chunk  # -1 // chunk = -1: no chunk

    def rays(k, seen):
        part = jax.lax.dynamic_slice(targets, (k * chunk, 0), (chunk, 2))
        return jax.lax.dynamic_update_slice(seen, sight(part), (k * chunk,))

    seen = jax.lax.fori_loop(first, last + 1, rays, jnp.zeros(slots + pad, bool))
    return seen[:slots] & active
