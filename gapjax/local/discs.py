"""Scripted moving discs: dynamic obstacles that shuttle along straight segments.

Disc d starts at ``start_xy[d]`` at time 0 and moves toward ``end_xy[d]`` at ``speed_mps[d]``,
turns back on arrival, and so on (a triangle wave along the segment; a disc with a zero-length
segment or zero speed stands still). Its clearance to a point is the distance to its centre
minus its radius. Times are seconds since the episode's start. Slots with a radius of -inf
are padding: their clearance is +inf.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core.reductions import smallest


class Discs(NamedTuple):
    """D scripted discs (a pytree; a leading axis for a batch of worlds).

    Attributes:
      start_xy: (D, 2) position at time 0 [m], world frame.
      end_xy: (D, 2) the other end of its segment [m].
      speed_mps: (D,) speed along the segment [m/s], >= 0.
      radius_m: (D,) radius [m]; -inf marks a padding slot.
    """

    start_xy: jax.Array
    end_xy: jax.Array
    speed_mps: jax.Array
    radius_m: jax.Array


def make_discs(rows, dtype=None) -> Discs:
    """`Discs` from rows ``(x0, y0, x1, y1, speed, radius)`` [m, m/s] (a sequence or an
    (D, 6) array). Raises ValueError on a malformed row, a non-finite value, a negative speed
    or a non-positive radius."""
    dtype = dtype or jnp.result_type(float)
    table = np.asarray(rows, float) if len(rows) else np.zeros((0, 6))
    if table.ndim != 2 or table.shape[1] != 6:
        raise ValueError(f"disc rows need 6 numbers each, got an array of shape {table.shape}")
    if not np.isfinite(table).all():
        raise ValueError("disc rows must be finite numbers")
    if (table[:, 4] < 0).any() or (table[:, 5] <= 0).any():
        raise ValueError("a disc needs a speed >= 0 and a radius > 0")
    table = table.astype(dtype)
    return Discs(
        *(jax.device_put(a) for a in (table[:, :2], table[:, 2:4], table[:, 4], table[:, 5]))
    )


def pad_discs(discs: Discs, count: int) -> Discs:
    """``discs`` with padding slots (radius -inf) up to ``count`` discs."""
    extra = count - discs.radius_m.shape[0]
    if extra < 0:
        raise ValueError(f"cannot pad {discs.radius_m.shape[0]} discs to {count}")
    return Discs(
        jnp.pad(discs.start_xy, ((0, extra), (0, 0))),
        jnp.pad(discs.end_xy, ((0, extra), (0, 0))),
        jnp.pad(discs.speed_mps, (0, extra)),
        jnp.pad(discs.radius_m, (0, extra), constant_values=-jnp.inf),
    )


def disc_centers(discs: Discs, time_s) -> jax.Array:
    """(..., D, 2) centres [m] at times ``time_s`` (...) [s]."""
    offset = discs.end_xy - discs.start_xy  # (D, 2)
    length = jnp.linalg.norm(offset, axis=-1)
    moving = length > 0
    safe = jnp.where(moving, length, 1.0)
    travelled = discs.speed_mps * jnp.asarray(time_s)[..., None]  # (..., D)
    phase = jnp.mod(travelled, 2 * safe)
    along = jnp.where(moving, safe - jnp.abs(safe - phase), 0.0)  # in [0, length]
    return discs.start_xy + (along / safe)[..., None] * offset


def disc_clearance(discs: Discs, xy: jax.Array, time_s) -> jax.Array:
    """(...,) the smallest clearance [m] of points ``xy`` (..., 2) to the discs at times
    ``time_s`` (broadcast with ``xy[..., 0]``): distance to a centre minus its radius; +inf
    with no disc."""
    time_s = jnp.broadcast_to(jnp.asarray(time_s, xy.dtype), xy.shape[:-1])
    gap = xy[..., None, :] - disc_centers(discs, time_s)  # (..., D, 2)
    # sqrt of a sum of squares with a floor: finite gradients at a centre
    distance = jnp.sqrt(jnp.maximum(jnp.sum(gap * gap, axis=-1), 1e-12))
    clearance = distance - discs.radius_m
    if clearance.shape[-1] == 0:
        return jnp.full(clearance.shape[:-1], jnp.inf, clearance.dtype)
    return smallest(clearance)
