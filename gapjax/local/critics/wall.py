"""A steep near-wall penalty: arcs that pass close to obstacles lose score fast.

The term is ``1 - exp(-clearance / wall_decay_m)`` of each arc's smallest clearance (robot
radius and margin subtracted), in [0, 1): with weight ``w`` it adds ``w`` to an arc far from
every obstacle and takes ``w exp(-clearance / decay)`` off one that comes near, the
exponential decay of nav2's inflation layer read as a critic. It is never normalized over the
window (so a window where every arc is near a wall still ranks them by distance).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.local.critics.base import Context
from gapjax.local.critics.registry import Critic, register


def wall_term(context: Context, decay_m: float) -> jax.Array:
    """(K,) 1 - exp(-clearance / ``decay_m``) of each arc's smallest clearance [m] (>= 0)."""
    clearance = jnp.maximum(context.prediction.clearance_m, 0.0)
    return -jnp.expm1(-clearance / decay_m)


register(
    Critic(
        "wall",
        lambda context, robot, config: wall_term(context, config.wall_decay_m),
        lambda robot, config: 1.0,
        lambda config: False,
    )
)
