"""The gap term (Eq 8-11): steer toward the gap that best combines width and direction.

Of the gap regions whose middle point lies within the sensor range (and farther than
``min_range_m``, so that a gap the robot stands in does not pull it around), each gets the
utility ``U = m1 * width / widest + m2 * (pi - delta)`` (Eq 8), delta = |alpha - beta| the
wrapped angle between the bearing alpha of the gap's middle point and the bearing beta of the
sub-goal (Eq 9). The best gap's bearing is the guidance angle; a sample is rewarded for an
arc that ends heading close to it (Eq 11). The soft twin averages the bearings' unit vectors
with softmax(U / temperature) weights (`gapjax.local.Temperatures.gap`), so that the choice
has gradients in m1 and m2.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.local.critics.base import Context
from gapjax.local.critics.registry import Critic, register
from gapjax.local.model import bearing, wrap
from gapjax.local.weights import floored

_NONE = -1e30  # utility of a gap that is not seen (a finite stand-in for -inf)


def guidance_angle(context: Context, sensor_range_m: float, min_range_m: float, temperature=None):
    """(guidance angle [rad], any gap seen: bool) of the step (module docstring): the best
    gap's bearing, or with a ``temperature`` the soft twin's mean bearing."""
    world, state, weights = context.world, context.state, context.weights
    offset = world.gap_center_xy - state.xy
    distance = jnp.linalg.norm(offset, axis=-1)
    seen = world.gap_valid & (distance <= sensor_range_m) & (distance > min_range_m)
    alpha = bearing(offset)
    delta = jnp.abs(wrap(alpha - bearing(context.subgoal_xy - state.xy)))
    widest = jnp.max(jnp.where(seen, world.gap_width_m, 0.0))
    width = world.gap_width_m / jnp.where(widest > 0, widest, 1.0)
    utility = weights.gap_width * width + weights.gap_angle * (jnp.pi - delta)
    utility = jnp.where(seen, utility, _NONE)
    if temperature is not None:
        share = jax.nn.softmax(utility / floored(temperature)) * seen
        angle = bearing(jnp.stack([share @ jnp.cos(alpha), share @ jnp.sin(alpha)]))
    else:
        angle = alpha[jnp.argmax(utility)]
    return angle, jnp.any(seen)


def gap_term(context: Context, angle, any_seen, reward: str, eps: float) -> jax.Array:
    """(K,) Eq 11's reward for each arc's final heading d away from ``angle``: "bounded"
    (pi - |d|) / pi or "reciprocal" 1 / (|d| + eps); 0 for every sample when no gap is seen."""
    miss = jnp.abs(wrap(context.prediction.end_yaw - angle))
    value = (jnp.pi - miss) / jnp.pi if reward == "bounded" else 1.0 / (miss + eps)
    return jnp.where(any_seen, value, 0.0)


def _gap_critic_term(context: Context, robot, config) -> jax.Array:
    return gap_term(
        context, context.guidance_yaw, context.gap_seen, config.gap_reward, config.gap_eps
    )


def _gap_scale(robot, config) -> float:
    return 1.0 if config.gap_reward == "bounded" else 1.0 / config.gap_eps


register(Critic("gap", _gap_critic_term, _gap_scale))
