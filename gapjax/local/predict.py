"""Every sample's predicted arc, reduced to what the critics read: where it ends, its heading
there, its smallest clearance and how far it runs before it first touches an obstacle."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.local.config import DWAConfig
from gapjax.local.model import RobotState, arc_table
from gapjax.local.robot import RobotConfig
from gapjax.local.samples import Samples
from gapjax.local.world import LocalWorld, clearance_at


class Prediction(NamedTuple):
    """Per sample (K,), over the arc's points at steps 1..horizon_steps.

    Attributes:
      end_xy: (K, 2) position [m] at the end of the horizon.
      end_yaw: (K,) heading [rad] there.
      clearance_m: (K,) smallest clearance [m] over the points, robot radius subtracted
        (<= 0: the arc touches an obstacle).
      hit_distance_m: (K,) arc length [m] to the first point with clearance <= 0; inf if
        none.
    """

    end_xy: jax.Array
    end_yaw: jax.Array
    clearance_m: jax.Array
    hit_distance_m: jax.Array


def predict(
    state: RobotState, samples: Samples, world: LocalWorld, robot: RobotConfig, config: DWAConfig
) -> Prediction:
    """The `Prediction` of every sample (a running minimum over the horizon, one step of the
    loop per point: no (K, T) array of lookups is formed)."""
    table = arc_table(state.yaw, samples.w_table, config.step_s, config.horizon_steps, config.arc)
    speed = samples.v[:, None]
    inf = jnp.asarray(jnp.inf, state.v.dtype)

    def point(k, carry):
        lowest, hit = carry
        xy = state.xy + speed * table.unit[samples.w_index, k]
        clear = clearance_at(world, xy) - robot.radius_m
        travelled = samples.v * ((k + 1) * config.step_s)
        hit = jnp.where(jnp.isinf(hit) & (clear <= 0), travelled, hit)
        return jnp.minimum(lowest, clear), hit

    start = (jnp.full(samples.v.shape, inf), jnp.full(samples.v.shape, inf))
    lowest, hit = jax.lax.fori_loop(0, config.horizon_steps, point, start)
    last = config.horizon_steps - 1
    end_xy = state.xy + speed * table.unit[samples.w_index, last]
    return Prediction(end_xy, table.yaw[samples.w_index, last], lowest, hit)


def admissible(prediction: Prediction, samples: Samples, robot: RobotConfig, config: DWAConfig):
    """(K,) bool: the samples the DWA may choose (`DWAConfig.admissibility`)."""
    if config.admissibility == "horizon":
        return prediction.clearance_m > 0
    stop = jnp.sqrt(
        2.0
        * robot.a_max
        * jnp.where(jnp.isinf(prediction.hit_distance_m), 0.0, prediction.hit_distance_m)
    )
    return jnp.isinf(prediction.hit_distance_m) | (samples.v <= stop)
