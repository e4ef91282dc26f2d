"""Time allocation: segment durations from a trapezoidal speed profile."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.core import programs
from gapjax.trajectory.config import TrajectoryConfig


def _safe_sqrt(x):
    positive = x > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, x, 1.0)), 0.0)


def _trapezoid_time(s, length, v_max, a_max):
    """Time to reach arc length ``s`` on a rest-to-rest trapezoid over ``length``."""
    ramp = jnp.minimum(v_max**2 / (2 * a_max), length / 2)
    v_peak = _safe_sqrt(2 * a_max * ramp)
    total = 2 * v_peak / a_max + (length - 2 * ramp) / jnp.maximum(v_peak, 1e-30)
    accel = _safe_sqrt(2 * s / a_max)
    decel = total - _safe_sqrt(2 * (length - s) / a_max)
    cruise = v_peak / a_max + (s - ramp) / jnp.maximum(v_peak, 1e-30)
    return jnp.where(s <= ramp, accel, jnp.where(s >= length - ramp, decel, cruise))


@programs.jit(static_argnums=1)
def allocate_times(waypoints_world, config: TrajectoryConfig) -> jax.Array:
    """Segment durations from a trapezoidal speed profile (v_max, a_max, time_scale).

    Args:
      waypoints_world: (N+1, 2) float waypoints [m], consecutive ones distinct (traced).
      config: static `TrajectoryConfig` (``allocation`` picks one profile along the path or
        one rest-to-rest profile per segment).

    Returns:
      (N,) durations [s]. Jit-able; differentiable in the waypoints.
    """
    waypoints_world = jnp.asarray(waypoints_world)
    chords = jnp.linalg.norm(jnp.diff(waypoints_world, axis=0), axis=-1)
    if config.allocation == "segment":
        durations = _trapezoid_time(chords, chords, config.v_max, config.a_max)
    else:
        arc = jnp.concatenate([jnp.zeros((1,), chords.dtype), jnp.cumsum(chords)])
        durations = jnp.diff(_trapezoid_time(arc, arc[-1], config.v_max, config.a_max))
    return durations * config.time_scale
