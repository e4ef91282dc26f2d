"""One DWA control step on a map, eagerly, for ``gapjax dwa``: the step, its timing, a row."""

from __future__ import annotations

import statistics
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core.status import status_name
from gapjax.episode import gap_config_for, pipeline_weights
from gapjax.episode.pipelines import pipeline_dwa
from gapjax.gaps import gap_map
from gapjax.local import (
    DWAConfig,
    DWAWeights,
    RobotConfig,
    RobotState,
    Scored,
    dwa_step,
    local_world,
    score_samples,
    term_names,
)
from gapjax.local.config import robot_horizon
from gapjax.local.samples import grid_size  # noqa: F401  (re-exported)
from gapjax.maps.grid import Grid

TIMED_CALLS = 21


class StepReport(NamedTuple):
    """A step's JSON row, its `DWAResult`, and what a figure of it needs."""

    row: dict
    result: object
    state: RobotState
    scored: Scored
    config: DWAConfig


def default_weights(pipeline: str) -> DWAWeights:
    """The pipeline's DWA weights (`gapjax.episode.pipeline_weights`)."""
    return pipeline_weights(pipeline)


def dwa_report(
    grid: Grid, state, subgoal_xy, pipeline: str, weights, robot: RobotConfig, samples: int
) -> StepReport:
    """Runs one step (compiled once, then timed over repeated calls) and its row."""
    num_v, num_w = grid_size(samples)
    dwa = DWAConfig(num_v=num_v, num_w=num_w, **robot_horizon(robot))
    config = pipeline_dwa(pipeline, dwa)
    gaps = "gap" in config.critics and config.scorer == "gap"
    gapmap = gap_map(grid.occupied, gap_config_for(grid, robot)) if gaps else None
    dtype = jnp.result_type(float)
    world = local_world(grid, gapmap, dtype)
    weights = DWAWeights(*(jnp.asarray(x, dtype) for x in weights))
    subgoal = jnp.asarray(subgoal_xy, dtype)
    result = jax.block_until_ready(dwa_step(state, subgoal, world, weights, robot, config))
    times = []
    for _ in range(TIMED_CALLS):
        start = time.perf_counter()
        jax.block_until_ready(dwa_step(state, subgoal, world, weights, robot, config))
        times.append(time.perf_counter() - start)
    scored = score_samples(state, subgoal, world, weights, robot, config)
    names = term_names(config)
    row = {
        "v": float(result.v),
        "w": float(result.w),
        "admissible": int(result.admissible),
        "status": status_name(result.status),
        "terms": {name: float(value) for name, value in zip(names, result.terms, strict=False)},
        "score": float(result.score),
        "samples": config.num_samples,
        "horizon_steps": config.horizon_steps,
        "step_time_s": statistics.median(times),
    }
    return StepReport(row, result, state, scored, config)
