"""From a map and a query to what `run_episode` takes, eagerly, and batches of them.

`prepare_episode` runs the global half once for a (map, query, pipeline): gap map, A*,
pruning, trajectory (`plan_global`), then builds the `LocalWorld` and the `Reference`. A query
with no path, or whose trajectory failed, becomes a reference with that status (its episode
ends at step 0), not an exception. `stack_episodes` pads worlds of different sizes to one
shape (obstacle cells at the bottom and right, the origin moved so that world coordinates are
unchanged) and stacks everything for `jax.vmap`; `run_episodes` is that vmapped, jitted call.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import programs
from gapjax.core.status import Status
from gapjax.episode.config import EpisodeConfig
from gapjax.episode.global_half import GlobalPlan, PipelineConfig, plan_global
from gapjax.episode.pipelines import SCORERS, parts
from gapjax.episode.reference import Reference, make_reference
from gapjax.episode.rollout import Episode, run_episode
from gapjax.local.discs import Discs, make_discs, pad_discs
from gapjax.local.world import LocalWorld, corners_table, local_world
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
    """``config`` with the DWA scorer of the pipeline's local part."""
    scorer = SCORERS[parts(pipeline).local]
    return dataclasses.replace(config, dwa=dataclasses.replace(config.dwa, scorer=scorer))


def _bucket(count: int) -> int:
    """The padded polyline size: a power of two >= 16 (few distinct compiles)."""
    return max(16, 1 << max(0, count - 1).bit_length())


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
    plan = plan_global(grid, start_ij, goal_ij, PipelineConfig(pipeline, robot=config.robot))
    qp_s = plan.trajectory.qp_time_s if plan.trajectory is not None else 0.0
    global_s = plan.time_s + qp_s
    gapmap = plan.gapmap if part.local == "gap" else None
    dtype = jnp.result_type(float)
    world = local_world(grid, gapmap, dtype, discs, field=config.clearance_field)
    points, status = _polyline(grid, plan, start_ij, goal_ij, part.reference)
    padded = np.zeros((_bucket(len(points)), 2))
    padded[: len(points)] = points
    padded[len(points) :] = points[-1]
    reference = make_reference(  # numpy arguments: no eager conversion programs
        padded.astype(dtype),
        np.int32(len(points)),
        np.asarray(start_yaw, dtype),
        np.int32(status),
        world,
        config,
        part.guidance,
    )
    return Prepared(world, reference, plan, config, global_s, qp_s)


def pad_world(world: LocalWorld, shape: tuple[int, int], gaps: int, discs: int = 0) -> LocalWorld:
    """``world`` padded to ``shape`` cells (obstacles at the bottom and right, the origin
    moved down so that world coordinates are unchanged), to ``gaps`` gap slots and, when
    ``discs`` > 0, to that many disc slots (a world without discs gets padding discs)."""
    height, width = world.clearance_m.shape
    if height > shape[0] or width > shape[1] or world.gap_valid.shape[0] > gaps:
        raise ValueError(f"cannot pad a {height}x{width} world to the smaller {shape}")
    res = world.resolution
    pad_rows, pad_cols = shape[0] - height, shape[1] - width
    clearance = jnp.pad(world.clearance_m, ((0, pad_rows), (0, pad_cols)), constant_values=-res)
    extra = gaps - world.gap_valid.shape[0]
    moving, time_s = world.discs, world.time_s
    if discs > 0:
        dtype = world.clearance_m.dtype
        moving = pad_discs(moving if moving is not None else make_discs([], dtype), discs)
        time_s = jnp.zeros((), dtype) if time_s is None else time_s
    return LocalWorld(
        clearance_m=clearance,
        corners=jax.jit(corners_table)(clearance, -res),
        resolution=res,
        origin_xy=world.origin_xy - jnp.stack([jnp.zeros_like(res), pad_rows * res]),
        gap_center_xy=jnp.pad(world.gap_center_xy, ((0, extra), (0, 0))),
        gap_width_m=jnp.pad(world.gap_width_m, (0, extra)),
        gap_valid=jnp.pad(world.gap_valid, (0, extra)),
        discs=moving,
        time_s=time_s,
    )


def stack_episodes(prepared) -> tuple[LocalWorld, Reference]:
    """(worlds, references) of ``prepared`` episodes stacked on a leading axis, worlds padded
    to the largest map, gap count and disc count."""
    prepared = list(prepared)
    if not prepared:
        raise ValueError("stack_episodes needs at least one episode")
    height = max(p.world.clearance_m.shape[0] for p in prepared)
    width = max(p.world.clearance_m.shape[1] for p in prepared)
    gaps = max(p.world.gap_valid.shape[0] for p in prepared)
    discs = max(0 if p.world.discs is None else p.world.discs.radius_m.shape[0] for p in prepared)
    if any(p.world.discs is not None for p in prepared):
        discs = max(discs, 1)
    worlds = [pad_world(p.world, (height, width), gaps, discs) for p in prepared]
    stack = functools.partial(jax.tree.map, lambda *leaves: jnp.stack(leaves))
    return stack(*worlds), stack(*(p.reference for p in prepared))


@programs.jit(static_argnames=("config", "batched_weights"))
def run_episodes(
    worlds, references, config: EpisodeConfig, weights, batched_weights: bool = False
) -> Episode:
    """`run_episode` over a leading batch axis of worlds and references (one weights pytree
    for all, or one per episode with ``batched_weights``)."""
    axes = (0, 0, None, 0 if batched_weights else None)
    return jax.vmap(run_episode, in_axes=axes)(worlds, references, config, weights)


def run_in_batches(prepared, weights, batch_size: int = 16) -> list[Episode]:
    """Runs ``prepared`` episodes (one `EpisodeConfig`) in vmapped batches of ``batch_size``
    and returns their `Episode`s (numpy leaves) in the order given.

    A batch runs until its last episode ends, so episodes are batched by the length of their
    reference (similar lengths, similar step counts); the last batch is filled up with copies
    of one of its episodes, so that every batch of worlds of one size has one shape (one
    compile; `stack_episodes` pads each batch to its largest map). Fewer episodes than
    ``batch_size`` run as one batch of their number."""
    prepared = list(prepared)
    if not prepared:
        return []
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    config = prepared[0].config
    if any(p.config != config for p in prepared):
        raise ValueError("run_in_batches needs episodes of one EpisodeConfig")
    length = [float(np.asarray(p.reference.arc_m)[-1]) for p in prepared]
    order = np.argsort(length, kind="stable")
    size = min(batch_size, len(prepared))  # fewer episodes than a batch: no filling
    results: list[Episode | None] = [None] * len(prepared)
    for begin in range(0, len(order), size):
        members = list(order[begin : begin + size])
        filled = members + [members[-1]] * (size - len(members))
        worlds, references = stack_episodes([prepared[k] for k in filled])
        batch = jax.device_get(run_episodes(worlds, references, config, weights))
        for slot, k in enumerate(members):
            results[k] = jax.tree.map(lambda leaf, slot=slot: leaf[slot], batch)
    return results
