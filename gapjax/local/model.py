"""The unicycle model (Eq 12-16): state, dynamic window, constant-(v, w) arcs.

A command (v, w) held for time t moves the robot along a circular arc. In closed form
(``arc="exact"``), with u = w t / 2::

    x(t) = x0 + v t sinc(u) cos(yaw0 + u),   y(t) = y0 + v t sinc(u) sin(yaw0 + u),
    yaw(t) = yaw0 + w t

which is exact for any w (sinc(u) = sin(u) / u, 1 at u = 0: a straight line). The literal
reading of Eq 14-16 (``arc="euler"``) advances the position by v dt along the heading of each
step, the heading first (PythonRobotics' ``motion``): yaw_k = yaw0 + k w dt and
x_k = x0 + v dt sum_{m=1..k} cos(yaw_m).

Both are linear in v for a fixed w: position = start + v * (a table of w and t), which the
DWA uses to score many samples that share a few yaw rates.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core.angles import atan2
from gapjax.local.config import ARCS
from gapjax.local.robot import RobotConfig


class RobotState(NamedTuple):
    """The unicycle state (a pytree of scalars; a leading axis for a batch).

    Attributes:
      xy: (2,) position [m], world frame (x right, y up).
      yaw: heading [rad], counter-clockwise from +x.
      v: forward speed [m/s].
      w: yaw rate [rad/s], counter-clockwise positive.
    """

    xy: jax.Array
    yaw: jax.Array
    v: jax.Array
    w: jax.Array

    @classmethod
    def make(cls, xy, yaw, v=0.0, w=0.0, dtype=None) -> RobotState:
        """A state with every leaf an array of one float dtype (default: the float dtype)."""
        dtype = dtype or jnp.result_type(float)
        leaves = (jnp.asarray(xy, dtype), *(jnp.asarray(x, dtype) for x in (yaw, v, w)))
        return cls(*leaves)


def wrap(angle):
    """``angle`` wrapped to [-pi, pi] (``angle - 2 pi round(angle / 2 pi)``; derivative 1)."""
    return angle - 2 * jnp.pi * jnp.round(angle / (2 * jnp.pi))


def bearing(delta_xy):
    """Direction [rad] of the vectors ``delta_xy`` (..., 2); 0 for a zero vector, with finite
    gradients there too."""
    x, y = delta_xy[..., 0], delta_xy[..., 1]
    zero = (x == 0) & (y == 0)
    return jnp.where(zero, 0.0, atan2(y, jnp.where(zero, 1.0, x)))


class Window(NamedTuple):
    """The dynamic window: the commands reachable within one control period and allowed."""

    v_lo: jax.Array
    v_hi: jax.Array
    w_lo: jax.Array
    w_hi: jax.Array


def dynamic_window(state: RobotState, robot: RobotConfig) -> Window:
    """[v - a dt, v + a dt] within [v_min, v_max] and [w - alpha dt, w + alpha dt] within
    [-w_max, w_max]. A current command outside the limits is first clipped into them, so the
    window is never empty."""
    v = jnp.clip(state.v, robot.v_min, robot.v_max)
    w = jnp.clip(state.w, -robot.w_max, robot.w_max)
    dv, dw = robot.a_max * robot.dt, robot.alpha_max * robot.dt
    return Window(
        v_lo=jnp.maximum(v - dv, robot.v_min),
        v_hi=jnp.minimum(v + dv, robot.v_max),
        w_lo=jnp.maximum(w - dw, -robot.w_max),
        w_hi=jnp.minimum(w + dw, robot.w_max),
    )


class ArcTable(NamedTuple):
    """Per yaw rate and step: the position of an arc of unit speed, and the heading.

    ``xy(v) = start + v * unit[j, k]`` for yaw rate ``w[j]`` after step k.

    Attributes:
      unit: (J, T, 2) displacement [m per m/s] at steps 1..T.
      yaw: (J, T) heading [rad] at steps 1..T.
    """

    unit: jax.Array
    yaw: jax.Array


def arc_table(yaw0, w: jax.Array, step_s: float, steps: int, arc: str = "exact") -> ArcTable:
    """`ArcTable` of the yaw rates ``w`` (J,) from heading ``yaw0``, ``steps`` steps of
    ``step_s`` seconds (static), ``arc`` "exact" or "euler" (module docstring)."""
    if arc not in ARCS:
        raise ValueError(f"arc must be one of {ARCS}, got {arc!r}")
    k = jnp.arange(1, steps + 1, dtype=w.dtype)
    yaw = yaw0 + w[:, None] * (k * step_s)[None, :]
    if arc == "exact":
        t = (k * step_s)[None, :]
        half = w[:, None] * t / 2
        scale = t * jnp.sinc(half / jnp.pi)  # t sinc(u), jnp.sinc is sin(pi x) / (pi x)
        mid = yaw0 + half
        unit = jnp.stack([scale * jnp.cos(mid), scale * jnp.sin(mid)], axis=-1)
    else:
        unit = step_s * jnp.cumsum(jnp.stack([jnp.cos(yaw), jnp.sin(yaw)], axis=-1), axis=1)
    return ArcTable(unit, yaw)


def advance(state: RobotState, v, w, duration_s: float, arc: str = "exact") -> RobotState:
    """The state after holding the command (v, w) for ``duration_s`` (one `arc_table` step)."""
    table = arc_table(state.yaw, jnp.reshape(w, (1,)), duration_s, 1, arc)
    xy = state.xy + v * table.unit[0, 0]
    dtype = state.v.dtype
    return RobotState(xy, table.yaw[0, 0], jnp.asarray(v, dtype), jnp.asarray(w, dtype))
