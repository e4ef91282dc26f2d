"""Clearance along the arc (Eq 10's dist term)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.local.critics.base import Context
from gapjax.local.critics.registry import Critic, register


def clearance_term(context: Context, cap_m: float) -> jax.Array:
    """(K,) each arc's smallest clearance [m] (robot radius subtracted), between 0 and
    ``cap_m``."""
    return jnp.clip(context.prediction.clearance_m, 0.0, cap_m)


register(
    Critic(
        "clearance",
        lambda context, robot, config: clearance_term(context, config.clearance_cap_m),
        lambda robot, config: config.clearance_cap_m,
        lambda config: config.clearance_scale == "window",
    )
)
