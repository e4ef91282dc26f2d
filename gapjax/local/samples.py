"""The (v, w) samples of one DWA step: a regular grid over the dynamic window, plus the
current command.

The grid has ``num_v`` speeds and ``num_w`` yaw rates, endpoints included, so pure rotation
(v = 0) is a row of it whenever the window reaches v = 0. Sample ``k < num_v * num_w`` is
speed ``k // num_w`` and yaw rate ``k % num_w``; the last sample is the current command
(clipped into the limits). Every sample names its yaw rate by an index into `Samples.w_table`,
so that arcs can share per-yaw-rate tables (`gapjax.local.model.arc_table`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.local.config import DWAConfig
from gapjax.local.model import RobotState, dynamic_window
from gapjax.local.robot import RobotConfig


class Samples(NamedTuple):
    """The K = num_v * num_w + 1 samples of one step.

    Attributes:
      v: (K,) speed [m/s] of each sample.
      w: (K,) yaw rate [rad/s] of each sample.
      w_index: (K,) int32 index of the sample's yaw rate in ``w_table``.
      w_table: (num_w + 1,) the grid's yaw rates, then the current command's.
    """

    v: jax.Array
    w: jax.Array
    w_index: jax.Array
    w_table: jax.Array


def window_samples(state: RobotState, robot: RobotConfig, config: DWAConfig) -> Samples:
    """The samples of the dynamic window of ``state`` (module docstring)."""
    window = dynamic_window(state, robot)
    dtype = state.v.dtype
    v_grid = jnp.linspace(window.v_lo, window.v_hi, config.num_v, dtype=dtype)
    w_grid = jnp.linspace(window.w_lo, window.w_hi, config.num_w, dtype=dtype)
    v_now = jnp.clip(state.v, robot.v_min, robot.v_max)
    w_now = jnp.clip(state.w, -robot.w_max, robot.w_max)
    v = jnp.concatenate([jnp.repeat(v_grid, config.num_w), v_now[None]])
    w_index = jnp.concatenate(
        [
            jnp.tile(jnp.arange(config.num_w, dtype=jnp.int32), config.num_v),
            jnp.int32([config.num_w]),
        ]
    )
    w_table = jnp.concatenate([w_grid, w_now[None]])
    return Samples(v, w_table[w_index], w_index, w_table)


def grid_size(samples: int) -> tuple[int, int]:
    """(num_v, num_w) of a sample grid of about ``samples`` arcs (num_w >= num_v)."""
    if samples < 5:
        raise ValueError(f"samples must be at least 5, got {samples}")
    num_v = max(2, math.isqrt(samples - 1))
    return num_v, max(2, (samples - 1) // num_v)
