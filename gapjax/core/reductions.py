"""A minimum whose derivative does not hang on float equality.

`jnp.min`'s derivative finds the minimum's elements by comparing every element with the
result (``x == min(x)``). XLA may compute the elements and the result in different programs
with different roundings of the same expression (a fused multiply-add in one, a multiply
and an add in the other); then no element matches, and the derivative is 0 / 0 (NaN) or
0. `smallest`'s derivative is the tangent of its `jnp.argmin` element instead, which the
comparison inside one reduction always finds.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


@jax.custom_jvp
def smallest(x: jax.Array) -> jax.Array:
    """``jnp.min(x, axis=-1)``, differentiable through its first minimal element."""
    return jnp.min(x, axis=-1)


@smallest.defjvp
def _smallest_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    first = jnp.argmin(x, axis=-1)[..., None]
    return smallest(x), jnp.take_along_axis(dx, first, axis=-1)[..., 0]


@jax.custom_jvp
def largest(x: jax.Array) -> jax.Array:
    """``jnp.max(x, axis=-1)``, differentiable through its first maximal element."""
    return jnp.max(x, axis=-1)


@largest.defjvp
def _largest_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    first = jnp.argmax(x, axis=-1)[..., None]
    return largest(x), jnp.take_along_axis(dx, first, axis=-1)[..., 0]
