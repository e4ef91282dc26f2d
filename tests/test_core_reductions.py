"""Minima and maxima differentiable through their first extreme element
(gapjax.core.reductions), against numpy."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core.reductions import largest, smallest


def test_values_and_gradients_follow_the_first_extreme_element():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(5, 7))
    x[1, [2, 5]] = x[1].min() - 1.0  # a tie: the derivative goes to the first one
    x[2, [0, 3]] = x[2].max() + 1.0
    for reduce, ref, pick in ((smallest, np.min, np.argmin), (largest, np.max, np.argmax)):
        np.testing.assert_array_equal(reduce(jnp.asarray(x)), ref(x, axis=-1))
        weights = rng.normal(size=5)
        grad = jax.grad(lambda a, r=reduce, w=weights: jnp.sum(w * r(a)))(jnp.asarray(x))
        expected = np.zeros_like(x)
        expected[np.arange(5), pick(x, axis=-1)] = weights
        np.testing.assert_array_equal(grad, expected)
        batched = jax.vmap(jax.grad(lambda a, r=reduce: r(a)))(jnp.asarray(x))
        np.testing.assert_array_equal(batched != 0, expected != 0)
    # forward mode: the tangent of the chosen element
    tangent = rng.normal(size=x.shape)
    _, out = jax.jvp(smallest, (jnp.asarray(x),), (jnp.asarray(tangent),))
    np.testing.assert_array_equal(out, tangent[np.arange(5), np.argmin(x, axis=-1)])
