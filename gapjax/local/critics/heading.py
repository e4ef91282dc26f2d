"""Heading to the sub-goal (Eq 10's heading term)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from gapjax.local.critics.base import Context
from gapjax.local.critics.registry import Critic, register
from gapjax.local.model import arc_table, bearing


def heading_error(context: Context) -> jax.Array:
    """(K,) |angle| [rad] between each arc's final heading and the direction from its end
    point to the sub-goal (0 at the sub-goal itself)."""
    end = context.prediction
    to_goal = context.subgoal_xy - end.end_xy
    cos, sin = end.end_heading[:, 0], end.end_heading[:, 1]
    cross = cos * to_goal[:, 1] - sin * to_goal[:, 0]
    dot = cos * to_goal[:, 0] + sin * to_goal[:, 1]
    return bearing(jnp.stack([dot, jnp.abs(cross)], axis=-1))  # atan2(|cross|, dot)


def reaches(context: Context, config) -> jax.Array:
    """(K,) bool: whether some point of each arc (steps 1..horizon_steps) comes within
    ``context.reach_m`` of the sub-goal.

    Along one yaw rate's unit-speed arc u_t the points are start + v u_t, so point t is
    within r of the goal g for the speeds v with B v^2 + A v + C <= 0 (B = |u_t|^2, A = 2 a .
    u_t, C = |a|^2 - r^2, a = start - g): an interval of speeds per (yaw rate, step). The
    grid's speeds are evenly spaced (`gapjax.local.samples`), so each interval is a range of
    speed indices; their union over the steps is a difference array summed along the speeds:
    O(yaw rates x steps + samples) work, not O(samples x steps). The current command's arc is
    tested point by point. A mask: no gradient flows through it (its inputs are cut)."""
    state, samples, subgoal_xy, reach_m = jax.lax.stop_gradient(
        (context.state, context.samples, context.subgoal_xy, context.reach_m)
    )
    # the (J + 1, T, 2) unit-speed table of `gapjax.local.model.arc_table`, as the prediction
    # builds it
    table = arc_table(state.yaw, samples.w_table, config.step_s, config.horizon_steps, config.arc)
    unit = table.unit
    offset = state.xy - subgoal_xy  # a
    b = jnp.sum(unit**2, axis=-1)  # (J + 1, T), > 0
    a = 2.0 * (unit @ offset)
    c = offset @ offset - reach_m**2
    num_v, num_w = config.num_v, config.num_w
    discriminant = a**2 - 4.0 * b * c
    root = jnp.sqrt(jnp.maximum(discriminant, 0.0))
    low, high = (-a - root) / (2.0 * b), (-a + root) / (2.0 * b)  # the interval's ends
    hit = discriminant >= 0.0
    speeds = samples.v[: num_v * num_w : num_w]
    v0, step = speeds[0], speeds[1] - speeds[0]
    spacing = jnp.where(step > 0, step, 1.0)
    first = jnp.clip(jnp.ceil((low - v0) / spacing), 0, num_v).astype(jnp.int32)
    last = jnp.clip(jnp.floor((high - v0) / spacing), -1, num_v - 1).astype(jnp.int32)
    # a window of one speed (step 0): the whole grid row is that speed
    alone = (low <= v0) & (v0 <= high)
    first = jnp.where(step > 0, first, jnp.where(alone, 0, num_v))
    last = jnp.where(step > 0, last, jnp.where(alone, num_v - 1, -1))
    used = hit[:num_w] & (first[:num_w] <= last[:num_w])  # (num_w, T)
    rows = jnp.broadcast_to(jnp.arange(num_w)[:, None], used.shape)
    marks = jnp.zeros((num_w, num_v + 1), jnp.int32)
    marks = marks.at[rows, first[:num_w]].add(used.astype(jnp.int32))
    marks = marks.at[rows, last[:num_w] + 1].add(-used.astype(jnp.int32))
    grid = jnp.cumsum(marks[:, :num_v], axis=1) > 0  # (num_w, num_v)
    v_now = samples.v[-1]
    now = jnp.any(b[num_w] * v_now**2 + a[num_w] * v_now + c <= 0.0)
    return jnp.concatenate([grid.T.reshape(-1), now[None]])


def heading_term(context: Context, config=None) -> jax.Array:
    """(K,) (pi - heading error) / pi in [0, 1] (Fox et al.'s 180 deg - angle); 1 for an
    arc that passes within ``context.reach_m`` of the sub-goal (it gets there within the
    horizon, whichever way it faces at the horizon's end; needs ``config``, the
    `DWAConfig`)."""
    term = (jnp.pi - heading_error(context)) / jnp.pi
    if context.reach_m is None or config is None:
        return term
    return jnp.where(reaches(context, config), 1.0, term)


register(
    Critic(
        "heading", lambda context, robot, config: heading_term(context, config), lambda r, c: 1.0
    )
)
