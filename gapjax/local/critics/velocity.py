"""Forward speed (Eq 10's velocity term)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.local.critics.base import Context


def velocity_term(context: Context) -> jax.Array:
    """(K,) each sample's forward speed [m/s] (>= 0)."""
    return jnp.maximum(context.samples.v, 0.0)
