"""Clearance along the arc (Eq 10's dist term)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.local.critics.base import Context


def clearance_term(context: Context, cap_m: float) -> jax.Array:
    """(K,) each arc's smallest clearance [m] (robot radius subtracted), between 0 and
    ``cap_m``."""
    return jnp.clip(context.prediction.clearance_m, 0.0, cap_m)
