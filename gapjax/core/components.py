"""Connected-component labelling of boolean grids as an array program (jit/vmap-able).

Labels are flat cell indices that only decrease: each round takes the minimum over a cell's
neighbours within its class, hooks component roots to that minimum (a scatter-min, on grids
of at least `HOOK_MIN_CELLS` cells) and jumps pointers (``label = label[label]``), inside a
``lax.while_loop`` that stops once every label is its neighbourhood minimum. Several
disjoint classes (obstacles and gap cells, say) share one loop. Components are then
numbered in raster order of their first cell, as `scipy.ndimage.label` numbers them.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core.gather import batch_axis, segment_op, take
from gapjax.core.grid_ops import moves, shift

HOOK_MIN_CELLS = 2048  # grids with at least this many cells hook roots while labelling


def _neighbor_min(labels: jax.Array, mask: jax.Array, connectivity: int, big: int) -> jax.Array:
    """Minimum label over a cell and its 8 (separable 3x3) or 4 neighbours, on ``mask``."""
    if connectivity == 8:
        rows = jnp.minimum(labels, jnp.minimum(shift(labels, 0, 1, big), shift(labels, 0, -1, big)))
        out = jnp.minimum(rows, jnp.minimum(shift(rows, -1, 0, big), shift(rows, 1, 0, big)))
    else:
        out = labels
        for d_row, d_col in moves(4):
            out = jnp.minimum(out, shift(labels, d_row, d_col, big))
    return jnp.where(mask, out, big)


def _hook_and_jump(labels, low, mask, big: int, hook: bool) -> jax.Array:
    """One union-find-style round: hook roots to the neighbour minimum, two pointer jumps.

    ``low`` is the neighbour minimum of ``labels`` (`_class_min`). Labels are flat cell
    indices (``big`` off the mask); every step only lowers a label to the index of a cell in
    the same component, so the loop ends at the component minimum. ``hook`` also lowers each
    root to the smallest ``low`` of its members (a scatter-min): fewer rounds on large maps.
    """
    table = jnp.append(labels.ravel(), big)
    if hook:
        hooked = segment_op("min", big)(low.ravel(), jnp.where(mask, labels, big).ravel())
        hooked = jnp.append(hooked, big)
        table = jnp.minimum(table, hooked)
    new = jnp.minimum(low, take(table, labels))
    new = take(table, new)
    return take(jnp.append(new.ravel(), big), new)


def _class_min(labels, masks, connectivity: int, big: int) -> jax.Array:
    """Neighbour minimum of ``labels`` within each of the disjoint ``masks``; ``big`` off them."""
    low = jnp.full(labels.shape, big, labels.dtype)
    for mask in masks:
        own = _neighbor_min(jnp.where(mask, labels, big), mask, connectivity, big)
        low = own if len(masks) == 1 else jnp.where(mask, own, low)
    return low


@functools.cache
def _settle(connectivity: int, big: int, hook: bool):
    """Rounds of `_hook_and_jump` until every label is its neighbourhood minimum.

    The loop stops when every cell already holds its neighbourhood minimum: labels are then
    constant on each component, and (being indices of the component's cells that only ever
    decrease) equal to its minimum index. That test costs one neighbour pass, not a round.
    Under `jax.vmap` the whole batch shares one loop that runs while any grid is unsettled; a
    settled grid is a fixed point of a round, so no per-grid select is needed.
    """

    def one_round(state, masks):
        labels, low = state
        new = _hook_and_jump(labels, low, functools.reduce(jnp.logical_or, masks), big, hook)
        return new, _class_min(new, masks, connectivity, big)

    def unsettled(state):
        labels, low = state
        return jnp.any(low != labels)

    @jax.custom_batching.custom_vmap
    def settle(labels, masks):
        start = (labels, _class_min(labels, masks, connectivity, big))
        return jax.lax.while_loop(unsettled, lambda state: one_round(state, masks), start)[0]

    @settle.def_vmap
    def rule(axis_size, in_batched, labels, masks):
        labels = batch_axis(labels, in_batched[0], axis_size)
        masks = tuple(
            batch_axis(m, b, axis_size) for m, b in zip(masks, in_batched[1], strict=True)
        )
        batched_round = jax.vmap(one_round)
        start = (labels, jax.vmap(lambda x, m: _class_min(x, m, connectivity, big))(labels, masks))
        out = jax.lax.while_loop(unsettled, lambda state: batched_round(state, masks), start)
        return out[0], True

    return settle


def _root_labels(masks: tuple[jax.Array, ...], connectivity: int) -> jax.Array:
    """Each masked cell's component minimum flat index; H*W off the masks.

    ``masks`` are disjoint classes labelled together: components never cross classes, and
    the classes share one loop and its pointer jumps (half the gathers of two calls).
    """
    height, width = masks[0].shape
    big = height * width
    dtype = jnp.int16 if big < 2**15 - 1 else jnp.int32  # less memory traffic on small maps
    any_mask = functools.reduce(jnp.logical_or, masks)
    init = jnp.where(any_mask, jnp.arange(big, dtype=dtype).reshape(height, width), big)
    return _settle(connectivity, big, big >= HOOK_MIN_CELLS)(init, masks)


def _cumsum(x: jax.Array, block: int = 32) -> jax.Array:
    """Inclusive cumulative sum of a 1-D int array: a triangular matmul within blocks of
    ``block`` entries, then `jnp.cumsum` over the block totals.

    Faster than `jnp.cumsum` (a reduce-window on XLA:CPU) on batches of small maps. Exact:
    float32 sums of 0/1 entries within a block are small integers.
    """
    n = x.shape[0]
    rows = -(-n // block)
    blocks = jnp.pad(x, (0, rows * block - n)).reshape(rows, block).astype(jnp.float32)
    within = (blocks @ jnp.asarray(np.triu(np.ones((block, block), np.float32)))).astype(x.dtype)
    before = jnp.cumsum(within[:, -1]) - within[:, -1]
    return (within + before[:, None]).reshape(-1)[:n]


def _ranked(masks: tuple[jax.Array, ...], roots: jax.Array):
    """Root labels renumbered 0..n-1 per mask, in raster order of each component's first cell.

    One cumulative sum per mask, then one lookup shared by all masks (a cell's root lies in
    its own mask).
    """
    flat_index = jnp.arange(roots.size, dtype=jnp.int32).reshape(roots.shape)
    is_root = roots == flat_index
    table = jnp.full(roots.size + 1, -1, jnp.int32)  # last entry: off every mask
    counts = []
    for mask in masks:
        own_root = (mask & is_root).ravel()
        rank = _cumsum(own_root.astype(jnp.int32)) - 1
        table = table.at[:-1].set(jnp.where(mask.ravel(), rank, table[:-1]))
        counts.append(jnp.sum(own_root, dtype=jnp.int32))
    labels = take(table, roots)
    return tuple(
        (jnp.where(mask, labels, -1), count) for mask, count in zip(masks, counts, strict=True)
    )


def label_disjoint(masks, connectivity: int = 8) -> tuple[tuple[jax.Array, jax.Array], ...]:
    """`label_components` of several disjoint boolean grids at the cost of about one.

    Args:
      masks: sequence of (H, W) bool grids, no cell in two of them (traced; not checked).
      connectivity: 8 or 4 (static).

    Returns:
      One ``(labels, count)`` pair per mask, as `label_components` gives it.
    """
    moves(connectivity)  # checks it is 4 or 8
    masks = tuple(jnp.asarray(mask, dtype=bool) for mask in masks)
    return _ranked(masks, _root_labels(masks, connectivity))


def label_components(mask: jax.Array, connectivity: int = 8) -> tuple[jax.Array, jax.Array]:
    """Connected components of a boolean grid, numbered in raster order of their first cell.

    Equal to ``scipy.ndimage.label(mask, structure) - 1`` (8- or 4-connectivity).

    Args:
      mask: (H, W) bool (traced).
      connectivity: 8 or 4 (static).

    Returns:
      labels: (H, W) int32, 0..n-1 on the mask, -1 elsewhere.
      count: () int32, number n of components.
    """
    return label_disjoint((mask,), connectivity)[0]
