"""From a map and a query to what `run_episode` takes, eagerly.

`prepare_episode` runs the global half once for a (map, query, pipeline): gap map, A*,
pruning, trajectory (`plan_global`), then builds the `LocalWorld` and the `Reference`. A query
with no path, or whose trajectory failed, becomes a reference with that status (its episode
ends at step 0), not an exception. `gapjax.episode.batches` runs many of them.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from gapjax.core import programs
from gapjax.core.status import Status
from gapjax.episode.config import EpisodeConfig
from gapjax.episode.global_half import GlobalPlan, PipelineConfig, plan_global
from gapjax.episode.pipelines import parts, pipeline_dwa
from gapjax.episode.reference import Reference, make_reference
from gapjax.local.discs import Discs
from gapjax.local.world import LocalWorld, local_world
from gapjax.maps.grid import Grid, cell_to_world
from gapjax.trajectory.bernstein import basis

TRAJECTORY_SAMPLES_PER_SEGMENT = 16  # dense samples of the quintic per segment


class Prepared(NamedTuple):
    """One episode's inputs and how they were made.

    Attributes:
      world: the `LocalWorld`.
      reference: the `Reference`.
      plan: the `GlobalPlan` (path, trajectory, gap map).
      config: the `EpisodeConfig` for the pipeline (its DWA scorer set by the pipeline).
      global_s: wall time of the global half [s]: search and pruning (compile excluded) plus
        the trajectory QP.
      qp_s: the trajectory solver's share of it [s].
    """

    world: LocalWorld
    reference: Reference
    plan: GlobalPlan
    config: EpisodeConfig
    global_s: float
    qp_s: float


def pipeline_config(pipeline: str, config: EpisodeConfig) -> EpisodeConfig:
    """``config`` with the DWA scorer and critics of the pipeline's local part, and its
    guidance where the pipeline sets one."""
    guidance = parts(pipeline).guidance or config.guidance
    return dataclasses.replace(config, dwa=pipeline_dwa(pipeline, config.dwa), guidance=guidance)


def _polyline(grid: Grid, plan: GlobalPlan, start_ij, goal_ij, reference: str):
    """(points [m], status) of the reference polyline of a plan."""
    ends = cell_to_world(grid, np.asarray([start_ij, goal_ij], float))
    if int(plan.path.search.status) != Status.OK:
        return np.asarray(ends), int(plan.path.search.status)
    waypoints = np.asarray(cell_to_world(grid, plan.waypoints_ij().astype(float)))
    if reference == "waypoints" or plan.trajectory is None:
        return waypoints, Status.OK
    if plan.trajectory.status != Status.OK:
        return waypoints, int(plan.trajectory.status)
    # in numpy (eager glue): a jitted evaluation would compile once per segment count
    along = basis(np.linspace(0.0, 1.0, TRAJECTORY_SAMPLES_PER_SEGMENT))  # (S, 6)
    points = np.asarray(plan.trajectory.trajectory.control_points, float)  # (N, 6, 2)
    return np.einsum("si,nid->nsd", along, points).reshape(-1, 2), Status.OK


def prepare_episode(
    grid: Grid,
    start_ij,
    goal_ij,
    start_yaw: float,
    pipeline: str,
    config: EpisodeConfig | None = None,
    discs: Discs | None = None,
) -> Prepared:
    """The global half of one episode and its inputs (module docstring).

    Args:
      grid: the map; start_ij, goal_ij: free cells (row, col) inside it (validated by the
        caller: `plan_global`'s contract).
      start_yaw: start heading [rad], world frame.
      pipeline: a key of `gapjax.episode.PIPELINES`.
      config: the `EpisodeConfig` (robot, DWA, guidance; None = the defaults); the pipeline
        sets the DWA scorer.
      discs: scripted moving discs (`gapjax.local.make_discs`) the local half sees and can
        collide with, or None. The global half plans on the map alone.
    """
    part = parts(pipeline)
    config = pipeline_config(pipeline, config or EpisodeConfig())
    global_config = PipelineConfig(pipeline, robot=config.robot, margin_m=config.dwa.margin_m)
    plan = plan_global(grid, start_ij, goal_ij, global_config)
    qp_s = plan.trajectory.qp_time_s if plan.trajectory is not None else 0.0
    global_s = plan.time_s + qp_s
    gapmap = plan.gapmap if part.local == "gap" else None
    dtype = jnp.result_type(float)
    world = local_world(grid, gapmap, dtype, discs, field=config.clearance_field)
    points, status = _polyline(grid, plan, start_ij, goal_ij, part.reference)
    padded = np.zeros((programs.bucket(len(points), 16), 2))
    padded[: len(points)] = points
    padded[len(points) :] = points[-1]
    reference = make_reference(  # numpy arguments: no eager conversion programs
        padded.astype(dtype),
        np.int32(len(points)),
        np.asarray(start_yaw, dtype),
        np.int32(status),
        world,
        config,
    )
    return Prepared(world, reference, plan, config, global_s, qp_s)
