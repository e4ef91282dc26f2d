"""Turning points of a polyline (Sec 3's "number of turning points")."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

TURN_THRESHOLD_DEG = 10.0  # heading change that counts as a turn (the paper gives none)


@jax.jit
def turning_points(points_ij, count, threshold_deg=TURN_THRESHOLD_DEG) -> jax.Array:
    """Number of interior points of a (N, 2) int polyline where the heading changes by more
    than ``threshold_deg`` degrees (traced; default `TURN_THRESHOLD_DEG`).

    The heading change at a point is the angle between its incoming and outgoing steps,
    atan2(|cross|, dot), in [0, 180] degrees: a reversal counts, a repeated point (a zero
    step) does not. int32 scalar.
    """
    points = jnp.asarray(points_ij, jnp.int32)
    d_in, d_out = points[1:-1] - points[:-2], points[2:] - points[1:-1]
    cross = (d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]).astype(jnp.result_type(float))
    dot = jnp.sum(d_in * d_out, axis=-1).astype(cross.dtype)
    change = jnp.arctan2(jnp.abs(cross), dot)
    moving = jnp.any(d_in != 0, axis=-1) & jnp.any(d_out != 0, axis=-1)
    threshold = jnp.asarray(threshold_deg, cross.dtype) * (math.pi / 180.0)
    interior = jnp.arange(1, points.shape[0] - 1) < count - 1
    return jnp.sum(interior & moving & (change > threshold), dtype=jnp.int32)
