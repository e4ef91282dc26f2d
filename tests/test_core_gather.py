"""gapjax.core.gather: the flattening vmap rules give what plain indexing gives."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gapjax.core.gather import segment_op, take


@pytest.mark.parametrize("trailing", [(), (4,), (3, 2)])
def test_take_matches_indexing_and_its_vmap_a_loop(trailing):
    rng = np.random.default_rng(0)
    tables = rng.normal(size=(5, 7, *trailing)).astype(np.float32)
    index = rng.integers(0, 7, size=(5, 6, 3)).astype(np.uint32)
    np.testing.assert_array_equal(take(tables[0], index[0]), tables[0][index[0]])
    expected = np.stack([t[i] for t, i in zip(tables, index, strict=True)])
    batched = jax.jit(jax.vmap(take))(tables, index)
    np.testing.assert_array_equal(batched, expected)
    # a batched table with one shared index, and one table with batched indices
    shared = jax.vmap(take, in_axes=(0, None))(tables, index[0])
    np.testing.assert_array_equal(shared, np.stack([t[index[0]] for t in tables]))
    one_table = jax.vmap(take, in_axes=(None, 0))(tables[0], index)
    np.testing.assert_array_equal(one_table, tables[0][index])


@pytest.mark.parametrize("kind", ["sum", "min"])
def test_segment_op_vmap_is_a_loop_and_drops_out_of_range_ids(kind):
    rng = np.random.default_rng(1)
    data = rng.normal(size=(3, 20)).astype(np.float32)
    ids = rng.integers(-1, 6, size=(3, 20)).astype(np.int32)  # -1 and 5: dropped
    op = segment_op(kind, 5)
    batched = jax.vmap(op)(jnp.asarray(data), jnp.asarray(ids))
    for b in range(3):
        empty = 0.0 if kind == "sum" else np.inf  # an empty segment
        want = np.full(5, empty, np.float32)
        for value, k in zip(data[b], ids[b], strict=True):
            if 0 <= k < 5:
                want[k] = want[k] + value if kind == "sum" else min(want[k], value)
        np.testing.assert_allclose(batched[b], want, rtol=1e-6)
        np.testing.assert_allclose(op(data[b], ids[b]), want, rtol=1e-6)


def test_take_gradients_under_vmap_equal_a_loop():
    """Gradients through `take` inside a vmap over batched tables (where a custom_vmap alone
    fails to linearize), in the table and in what multiplies the gathered values."""
    rng = np.random.default_rng(2)
    tables = jnp.asarray(rng.normal(size=(3, 8, 2)))
    index = jnp.asarray(rng.integers(0, 8, size=(3, 5)), jnp.int32)
    scale = jnp.asarray(rng.normal(size=(3,)))

    def f(table, s, i):
        return jnp.sum(jnp.sin(take(table, i)) * s)

    for argnums in (0, 1):
        batched = jax.jit(jax.vmap(jax.grad(f, argnums=argnums)))(tables, scale, index)
        for b in range(3):
            single = jax.grad(f, argnums=argnums)(tables[b], scale[b], index[b])
            np.testing.assert_allclose(batched[b], single, rtol=1e-12)
