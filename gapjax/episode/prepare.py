"""From a map and a query to what `run_episode` takes, eagerly.

`prepare_episode` runs the global half once for a (map, query, pipeline): gap map, A*,
pruning, trajectory (`plan_global`), then builds the `LocalWorld` and the `Reference`. A query
with no path, or whose trajectory failed, becomes a reference with that status (its episode
ends at step 0), not an exception. `gapjax.episode.batches` runs many of them, and
`replan_reference` plans again from where a robot stands when an episode asks for it.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from gapjax.core import programs
from gapjax.core.status import Status
from gapjax.episode.config import EpisodeConfig, step_budget
from gapjax.episode.global_half import GlobalPlan, PipelineConfig, plan_global
from gapjax.episode.pipelines import parts, pipeline_dwa
from gapjax.episode.reference import Reference, make_reference
from gapjax.local.discs import Discs, disc_centers
from gapjax.local.world import LocalWorld, local_world
from gapjax.maps.grid import Grid, cell_to_world, inflate, world_to_cell_float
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
      query: the `Query` it was planned for (what a replan needs), or None.
    """

    world: LocalWorld
    reference: Reference
    plan: GlobalPlan
    config: EpisodeConfig
    global_s: float
    qp_s: float
    query: Query | None = None


class Query(NamedTuple):
    """What an episode was planned for: the map, the goal cell, the pipeline, the discs."""

    grid: Grid
    goal_ij: tuple[int, int]
    pipeline: str
    discs: Discs | None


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
    plan = plan_global(grid, start_ij, goal_ij, global_config(pipeline, config))
    qp_s = plan.trajectory.qp_time_s if plan.trajectory is not None else 0.0
    global_s = plan.time_s + qp_s
    gapmap = plan.gapmap if part.local == "gap" else None
    dtype = jnp.result_type(float)
    world = local_world(grid, gapmap, dtype, discs, field=config.clearance_field)
    reference = _reference(grid, plan, start_ij, goal_ij, start_yaw, part.reference, world, config)
    if config.auto_budget:  # the loop caps it at config.max_steps
        length_m = float(np.asarray(reference.arc_m)[-1])
        reference = reference._replace(max_steps=np.int32(step_budget(length_m, config)))
    query = Query(grid, tuple(int(c) for c in goal_ij), pipeline, discs)
    return Prepared(world, reference, plan, config, global_s, qp_s, query)


def global_config(pipeline: str, config: EpisodeConfig) -> PipelineConfig:
    """The global half's settings of an episode: the robot, the DWA's margin, the search's
    clearance cost."""
    return PipelineConfig(
        pipeline,
        robot=config.robot,
        margin_m=config.dwa.margin_m,
        clearance_weight=config.search_clearance,
        clearance_decay_m=config.search_decay_m,
        max_gap_fraction=config.max_gap_fraction,
        passable_factor=config.passable_factor,
        count_expanded=config.count_expanded,
    )


def _reference(grid, plan, start_ij, goal_ij, start_yaw, kind: str, world, config) -> Reference:
    """The `Reference` of a plan (its polyline padded to a bucket of 16 points)."""
    dtype = world.clearance_m.dtype
    points, status = _polyline(grid, plan, start_ij, goal_ij, kind)
    padded = np.zeros((programs.bucket(len(points), 16), 2))
    padded[: len(points)] = points
    padded[len(points) :] = points[-1]
    return make_reference(  # numpy arguments: no eager conversion programs
        padded.astype(dtype),
        np.int32(len(points)),
        np.asarray(start_yaw, dtype),
        np.int32(status),
        world,
        config,
    )


def replan_reference(one: Prepared, xy_m, yaw: float, time_s: float) -> Reference | None:
    """A new `Reference` for episode ``one`` from the robot at ``xy_m`` [m] heading ``yaw``
    [rad] at episode time ``time_s`` [s]: the global half planned again (the same pipeline
    and settings) on the map with the moving discs where they are then marked as obstacles,
    from the cell nearest the robot that the inflated grid leaves free (within
    `REPLAN_REACH_CELLS`) to the episode's goal. None when there is no such cell or no path.
    """
    query = one.query
    occupied = with_discs(query.grid, query.discs, time_s)
    grid = query.grid._replace(occupied=occupied)
    keep_cells = global_config(query.pipeline, one.config).keep_m / float(grid.resolution)
    start_ij = nearest_free_cell(inflate(occupied, keep_cells), grid, xy_m)
    if start_ij is None:
        return None
    plan = plan_global(grid, start_ij, query.goal_ij, global_config(query.pipeline, one.config))
    if int(plan.path.search.status) != Status.OK:
        return None
    kind = parts(query.pipeline).reference
    reference = _reference(grid, plan, start_ij, query.goal_ij, yaw, kind, one.world, one.config)
    reference = reference._replace(max_steps=one.reference.max_steps)  # the episode's budget
    return reference if int(reference.status) == Status.OK else None


REPLAN_REACH_CELLS = 3  # how far from the robot a replan's start cell may lie [cells]


def with_discs(grid: Grid, discs: Discs | None, time_s: float) -> np.ndarray:
    """(H, W) bool: ``grid``'s obstacles and every cell whose square a disc overlaps at
    ``time_s`` [s] (a padding slot overlaps nothing)."""
    occupied = np.asarray(grid.occupied, bool).copy()
    if discs is None:
        return occupied
    centres = np.asarray(cell_to_world(grid, np.indices(occupied.shape).reshape(2, -1).T))
    half = float(grid.resolution) / 2
    for centre, radius in zip(
        np.asarray(disc_centers(discs, time_s)), np.asarray(discs.radius_m), strict=True
    ):
        if not np.isfinite(radius):
            continue
        gap = np.maximum(np.abs(centres - centre) - half, 0.0)
        occupied |= (np.hypot(gap[:, 0], gap[:, 1]) < radius).reshape(occupied.shape)
    return occupied


def nearest_free_cell(inflated, grid: Grid, xy_m) -> tuple[int, int] | None:
    """The free cell of ``inflated`` whose centre is nearest ``xy_m`` [m], within
    `REPLAN_REACH_CELLS` of the robot's cell; None if there is none."""
    row, col = (int(round(c)) for c in np.asarray(world_to_cell_float(grid, np.asarray(xy_m))))
    free = ~np.asarray(inflated, bool)
    reach = REPLAN_REACH_CELLS
    rows = np.arange(max(row - reach, 0), min(row + reach + 1, free.shape[0]))
    cols = np.arange(max(col - reach, 0), min(col + reach + 1, free.shape[1]))
    cells = np.stack(np.meshgrid(rows, cols, indexing="ij"), -1).reshape(-1, 2)
    cells = cells[free[cells[:, 0], cells[:, 1]]]
    if len(cells) == 0:
        return None
    centres = np.asarray(cell_to_world(grid, cells.astype(float)))
    nearest = cells[np.argmin(np.linalg.norm(centres - np.asarray(xy_m), axis=1))]
    return int(nearest[0]), int(nearest[1])
