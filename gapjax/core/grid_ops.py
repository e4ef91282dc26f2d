"""Grid operations shared by every stage: one shift, one direction table, one metric.

Cells are indexed ``(row, col)`` with row 0 at the top. A move ``(d_row, d_col)`` goes from
cell ``(i, j)`` to ``(i + d_row, j + d_col)``.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

SQRT2 = math.sqrt(2.0)
# Moves (d_row, d_col): the four cardinal moves first, then the four diagonals. Index d of a
# move is the same everywhere (parents, move masks, tile halos).
DIRECTIONS = ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1))


def moves(connectivity: int) -> tuple[tuple[int, int], ...]:
    """The first ``connectivity`` (4 or 8) entries of `DIRECTIONS`."""
    if connectivity not in (4, 8):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity!r}")
    return DIRECTIONS[:connectivity]


def shift(a: jax.Array, d_row: int, d_col: int, fill, axes: tuple[int, int] = (-2, -1)):
    """``a`` moved by ``(d_row, d_col)`` cells: ``out[i, j] = a[i - d_row, j - d_col]``.

    Cells that come from outside the grid hold ``fill``. Any offset size; ``axes`` are the
    (row, col) axes of ``a``. So ``shift(g, *move)[cell]`` is the value at the cell the
    move came from, and ``shift(x, -d_row, -d_col)[cell]`` the value ``d`` ahead. Both axes
    are padded by the same width, even when one offset is 0: XLA:CPU fuses that form into
    its consumers better (``docs/decisions.md``).
    """
    reach = max(abs(d_row), abs(d_col), 1)
    pad = [(0, 0)] * a.ndim
    index = [slice(None)] * a.ndim
    for axis, offset in zip(axes, (d_row, d_col), strict=True):
        size = a.shape[axis]
        width = min(reach, size)
        pad[axis] = (width, width)
        start = width - max(-width, min(offset, width))
        index[axis] = slice(start, start + size)
    return jnp.pad(a, pad, constant_values=fill)[tuple(index)]


def grid_metric(d_row, d_col, connectivity: int = 8):
    """Exact shortest-path length on an empty grid between cells ``|d_row|, |d_col|`` apart:
    octile distance (8-connected: cardinal 1, diagonal sqrt 2) or Manhattan (4-connected).

    JAX arrays in, JAX out (traceable); Python or numpy numbers in, numpy out (fast in the
    Python loops of the reference implementations).
    """
    xp = jnp if isinstance(d_row, jax.Array) or isinstance(d_col, jax.Array) else np
    d_row, d_col = xp.abs(d_row), xp.abs(d_col)
    if connectivity == 4:
        return d_row + d_col
    return xp.maximum(d_row, d_col) + (SQRT2 - 1.0) * xp.minimum(d_row, d_col)


def cell_coordinates(shape: tuple[int, int], dtype) -> jax.Array:
    """(H, W, 2) float (row, col) of every cell."""
    rows, cols = (jnp.arange(s, dtype=dtype) for s in shape)
    return jnp.stack(jnp.meshgrid(rows, cols, indexing="ij"), axis=-1)


def dilate(mask: jax.Array) -> jax.Array:
    """A cell and its 8 neighbours (boolean dilation by a 3 x 3 square)."""
    out = mask
    for d_row, d_col in DIRECTIONS:
        out = out | shift(mask, d_row, d_col, False)
    return out
