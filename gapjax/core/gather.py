"""Gathers and segment reductions whose `jax.vmap` rules flatten the batch.

Under `jax.vmap`, XLA:CPU runs gathers and scatters with batch dimensions much slower than
the same work on flattened arrays. The helpers here are written for one instance; their
batching rules fold the batch into one flat table (``docs/decisions.md`` has the numbers).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp


def batch_axis(x: jax.Array, batched: bool, size: int) -> jax.Array:
    """``x`` with a leading batch axis of ``size`` (broadcast when ``x`` has none)."""
    return x if batched else jnp.broadcast_to(x, (size, *x.shape))


@jax.custom_jvp
def take(table: jax.Array, index: jax.Array) -> jax.Array:
    """``table[index]`` for a ``table`` of shape (N, ...) and in-bounds int ``index`` of any
    shape: (*index.shape, ...). Differentiable in ``table``, under `jax.vmap` too: the
    tangent is a plain gather (a `custom_vmap` function alone cannot be linearized inside a
    vmap)."""
    return _flat_take(table, index)


@take.defjvp
def _take_jvp(primals, tangents):
    table, index = primals
    return take(table, index), tangents[0].at[index].get(mode="promise_in_bounds")


@jax.custom_batching.custom_vmap
def _flat_take(table: jax.Array, index: jax.Array) -> jax.Array:
    """`take` with the flattening vmap rule."""
    return table.at[index].get(mode="promise_in_bounds")


@_flat_take.def_vmap
def _take_vmap(axis_size, in_batched, table, index):
    table_batched, index_batched = in_batched
    if not table_batched:
        return _flat_take(table, index), True
    index = batch_axis(index, index_batched, axis_size).astype(jnp.int32)
    offset = jnp.arange(axis_size, dtype=jnp.int32) * table.shape[1]
    offset = offset.reshape((axis_size,) + (1,) * (index.ndim - 1))
    return _flat_take(table.reshape((-1, *table.shape[2:])), index + offset), True


@functools.cache
def segment_op(kind: str, num_segments: int):
    """``segment_{sum,min}(data, ids, num_segments)``; ids outside ``[0, num_segments)`` are
    dropped, with a flattening vmap rule.

    Give cells that belong to no segment an out-of-range id: XLA:CPU skips dropped updates
    faster than it piles them onto one spare segment.
    """
    reduce = jax.ops.segment_sum if kind == "sum" else jax.ops.segment_min

    @jax.custom_batching.custom_vmap
    def op(data, ids):
        return reduce(data, ids, num_segments=num_segments, mode="drop")

    @op.def_vmap
    def rule(axis_size, in_batched, data, ids):
        data = batch_axis(data, in_batched[0], axis_size)
        ids = batch_axis(ids, in_batched[1], axis_size).astype(jnp.int32)
        total = axis_size * num_segments
        offset = (jnp.arange(axis_size, dtype=jnp.int32) * num_segments)[:, None]
        inside = (ids >= 0) & (ids < num_segments)
        flat_ids = jnp.where(inside, ids + offset, total).ravel()
        flat_data = data.reshape((-1, *data.shape[2:]))
        out = segment_op(kind, total)(flat_data, flat_ids)
        return out.reshape((axis_size, num_segments, *data.shape[2:])), True

    return op
