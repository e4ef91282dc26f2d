"""Forward speed (Eq 10's velocity term)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.local.critics.base import Context
from gapjax.local.critics.registry import Critic, register


def velocity_term(context: Context) -> jax.Array:
    """(K,) each sample's forward speed [m/s] (>= 0)."""
    return jnp.maximum(context.samples.v, 0.0)


register(
    Critic("velocity", lambda context, robot, config: velocity_term(context), lambda r, c: r.v_max)
)
