"""Heading to the sub-goal (Eq 10's heading term)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.local.critics.base import Context
from gapjax.local.model import bearing, wrap


def heading_error(context: Context) -> jax.Array:
    """(K,) |angle| [rad] between each arc's final heading and the direction from its end
    point to the sub-goal (0 at the sub-goal itself)."""
    end = context.prediction
    to_goal = bearing(context.subgoal_xy - end.end_xy)
    return jnp.abs(wrap(to_goal - end.end_yaw))


def heading_term(context: Context) -> jax.Array:
    """(K,) (pi - heading error) / pi in [0, 1] (Fox et al.'s 180 deg - angle)."""
    return (jnp.pi - heading_error(context)) / jnp.pi
