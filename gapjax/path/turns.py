"""Turning points of a polyline."""

from __future__ import annotations

import jax
import jax.numpy as jnp


@jax.jit
def turning_points(points_ij, count) -> jax.Array:
    """Number of interior points where the direction of a (N, 2) int polyline changes.

    A point turns when the cross product of its incoming and outgoing steps is nonzero or
    the path doubles back (dot product <= 0). int32 scalar.
    """
    points = jnp.asarray(points_ij, jnp.int32)
    d_in, d_out = points[1:-1] - points[:-2], points[2:] - points[1:-1]
    cross = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
    dot = jnp.sum(d_in * d_out, axis=-1)
    interior = jnp.arange(1, points.shape[0] - 1) < count - 1
    return jnp.sum(interior & ((cross != 0) | (dot <= 0)), dtype=jnp.int32)
