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


def _through_first(reduce, choose, doc: str):
    """``reduce(x, axis=-1)`` whose derivative is the tangent of element ``choose(x)``."""

    @jax.custom_jvp
    def fn(x: jax.Array) -> jax.Array:
        return reduce(x, axis=-1)

    @fn.defjvp
    def _jvp(primals, tangents):
        (x,), (dx,) = primals, tangents
        first = choose(x, axis=-1)[..., None]
        return fn(x), jnp.take_along_axis(dx, first, axis=-1)[..., 0]

    fn.__doc__ = doc
    return fn


smallest = _through_first(
    jnp.min,
    jnp.argmin,
    "``jnp.min(x, axis=-1)``, differentiable through its first minimal element.",
)
largest = _through_first(
    jnp.max,
    jnp.argmax,
    "``jnp.max(x, axis=-1)``, differentiable through its first maximal element.",
)
