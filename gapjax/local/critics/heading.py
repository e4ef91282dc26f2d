"""Heading to the sub-goal (Eq 10's heading term)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.local.critics.base import Context
from gapjax.local.critics.registry import Critic, register
from gapjax.local.model import bearing


def heading_error(context: Context) -> jax.Array:
    """(K,) |angle| [rad] between each arc's final heading and the direction from its end
    point to the sub-goal (0 at the sub-goal itself)."""
    end = context.prediction
    to_goal = context.subgoal_xy - end.end_xy
    cos, sin = end.end_heading[:, 0], end.end_heading[:, 1]
    cross = cos * to_goal[:, 1] - sin * to_goal[:, 0]
    dot = cos * to_goal[:, 0] + sin * to_goal[:, 1]
    return bearing(jnp.stack([dot, jnp.abs(cross)], axis=-1))  # atan2(|cross|, dot)


def heading_term(context: Context) -> jax.Array:
    """(K,) (pi - heading error) / pi in [0, 1] (Fox et al.'s 180 deg - angle)."""
    return (jnp.pi - heading_error(context)) / jnp.pi


register(Critic("heading", lambda context, robot, config: heading_term(context), lambda r, c: 1.0))
