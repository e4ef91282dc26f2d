"""The global half of an episode as array code: gap map -> A* -> pruning -> trajectory.

`plan_paths` is the jitted part (search, pruning and turning points for the queries on one
map, returning a `GlobalPath` pytree with a leading query axis); `plan_global` runs the
global half of one query top to bottom and adds the quintic trajectory, whose corridor QP is
eager (ProxQP). Nothing here formats rows: `gapjax.app` does that.
"""

from __future__ import annotations

import dataclasses
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import programs
from gapjax.core import validate as check
from gapjax.core.status import Status
from gapjax.episode.pipelines import PIPELINES, parts
from gapjax.gaps import GapConfig, GapMap, gap_map
from gapjax.local.robot import RobotConfig
from gapjax.maps.grid import Grid, cell_to_world, inflate, proximity_field
from gapjax.path import (
    GapCrossings,
    PruneConfig,
    PrunedPath,
    prune_path,
    shared_radius,
    simplify_line_of_sight,
    turning_points,
    with_clearance,
)
from gapjax.search import AStarConfig, AStarWeights, GapGuide, PlanResult, gap_rooms, plan
from gapjax.search.defaults import default_config, default_weights
from gapjax.trajectory import TrajectoryConfig, TrajectoryResult, fit_trajectory


class GlobalPath(NamedTuple):
    """Search and pruning results (arrays; a leading query axis from `plan_paths`).

    Attributes:
      search: `gapjax.search.PlanResult` (grid path, length, status, expanded).
      pruned: `gapjax.path.PrunedPath` (fixed-size padded waypoints with a count).
      turning_points: int32 turning points of the pruned polyline.
    """

    search: PlanResult
    pruned: PrunedPath
    turning_points: jax.Array


def _one_query(occ_inflated, obstacles, proximity, ends, weights, guide, rooms, keep, *static):
    """Search, prune (gap points or plain line of sight), count turning points."""
    config, prune_config, pruning = static
    result = plan(occ_inflated, *ends, config, weights, guide, rooms, proximity)
    path = (result.path_ij, result.path_len)
    if pruning == "gap":
        crossings = None
        if prune_config.gap_points == "middle":
            crossings = GapCrossings(guide.region_label, guide.gap_width, guide.gap_middle_offset)
        mask = guide.gap_mask
        pruned = prune_path(occ_inflated, *path, mask, prune_config, crossings, obstacles, keep)
    else:
        shortest = _shortest_paths(config, weights, proximity)
        pruned = simplify_line_of_sight(
            occ_inflated, *path, prune_config, obstacles, shortest, keep
        )
    return GlobalPath(result, pruned, turning_points(pruned.waypoints_ij, pruned.count))


def _shortest_paths(config: AStarConfig, weights: AStarWeights, proximity) -> jax.Array:
    """Traced bool: the search returns shortest grid paths (classical mode, where every engine
    is exact, with a consistent heuristic, h <= the grid metric, and the grid's own move
    costs), which lets `simplify_line_of_sight` skip the rays it knows are blocked."""
    if config.mode != "classical":
        return jnp.asarray(False)
    coefficients = jnp.stack([weights.h_grid, weights.h_euclid, weights.h_cheb])
    consistent = jnp.all(coefficients >= 0) & (jnp.sum(coefficients) <= 1)
    return consistent & (True if proximity is None else weights.clearance == 0)


@programs.jit(static_argnames=("config", "prune_config", "planner", "pruning"))
def plan_paths(
    occupied_inflated,
    starts_ij,
    goals_ij,
    weights: AStarWeights,
    guide: GapGuide | None,
    config: AStarConfig,
    prune_config: PruneConfig,
    planner: str,
    pruning: str | None = None,
    obstacles=None,
    proximity=None,
    rooms=None,
    keep_radius=None,
) -> GlobalPath:
    """Plans and prunes N queries on one map, one after another (`jax.lax.map`).

    Args:
      occupied_inflated: (H, W) bool robot-inflated grid (search and pruning run on it).
      starts_ij: (N, 2) int32 cells (row, col), inside the grid (traced).
      goals_ij: (N, 2) int32 cells (row, col), inside the grid (traced).
      weights: `AStarWeights` (traced).
      guide: `GapGuide` for the gap planner (traced), or None.
      config: `AStarConfig` (static); prune_config: `PruneConfig` (static).
      planner: "classical" or "gap" (static).
      pruning: "sight" (line of sight) or "gap" (gap points, needs ``guide``); static; None =
        "gap" for the gap planner, else "sight".
      obstacles: (H, W) bool un-inflated grid (traced), needed when
        ``prune_config.keep_clearance`` is set (`gapjax.path.with_clearance`).
      proximity: (H, W) float `gapjax.maps.proximity_field` of the clearance cost (traced,
        weighed by ``weights.clearance``; `gapjax.search.costs`), or None.
      rooms: the gap route's `gapjax.search.RoomGraph` of (``occupied_inflated``, ``guide``,
        ``config``) (traced), to share it between calls; None computes it here once for the
        map (gap mode).
      keep_radius: the radius [cells] the pruned segments keep in place of
        ``prune_config.keep_clearance`` (traced, at most it), or None: with
        `gapjax.path.shared_radius`'s split, robots and resolutions share one program.

    Returns:
      `GlobalPath` with a leading axis of N. The gap route's room graph is shared by the
      queries. Not differentiable (a discrete search).
    """
    pruning = pruning or ("gap" if planner == "gap" else "sight")
    if rooms is None and planner == "gap" and config.mode == "gap":
        rooms = gap_rooms(occupied_inflated, guide, config, jnp.result_type(float))

    def query(ends):
        static = (config, prune_config, pruning)
        return _one_query(
            occupied_inflated,
            obstacles,
            proximity,
            ends,
            weights,
            guide,
            rooms,
            keep_radius,
            *static,
        )

    return jax.lax.map(query, (starts_ij, goals_ij))


def whole_path_config(config: AStarConfig, occupied_inflated, lengths=None) -> AStarConfig:
    """``config`` with a path buffer that holds the paths of ``lengths`` (grid path lengths
    [cells]: a path of length L has at most L + 1 cells), or, without them, any path the
    search returns on the grid (the free cells: a path visits each at most once); rounded up
    to a power of two so that similar queries and grids share a program."""
    if lengths is None:
        cells = int(np.count_nonzero(~np.asarray(occupied_inflated, bool)))
    else:
        cells = int(np.floor(np.max(lengths))) + 1
    capacity = max(
        config.capacity_for(np.shape(occupied_inflated)), 2 ** max(cells - 1, 1).bit_length()
    )
    return dataclasses.replace(config, path_capacity=capacity)


def replan_overflows(
    paths: GlobalPath,
    occupied_inflated,
    starts_ij,
    goals_ij,
    weights,
    guide,
    *static,
    obstacles=None,
    proximity=None,
    rooms=None,
    keep_radius=None,
):
    """``paths`` (numpy, leading query axis, from `plan_paths` with ``static`` = (config,
    prune_config, planner[, pruning])) with every PATH_OVERFLOW query planned again with
    `whole_path_config`'s buffer for the longest of their paths (the first search measured
    their lengths), so that every path the search finds comes out whole; the
    path and waypoint buffers of all queries grow to the new length (padded with their last
    cell, as they are), and their pruning looks a default buffer's length ahead at each jump
    (`gapjax.path.PruneConfig.sight_window`); ``obstacles``, ``proximity``, ``rooms`` and
    ``keep_radius`` as for `plan_paths`.
    Returns (paths, seconds of the new plans, compile excluded)."""
    overflow = np.flatnonzero(np.asarray(paths.search.status) == Status.PATH_OVERFLOW)
    if overflow.size == 0:
        return paths, 0.0
    config, prune_config, *rest = static
    # the walk looks one default buffer ahead: a whole path's pruning stays linear in its length
    window = config.capacity_for(np.shape(occupied_inflated))
    prune_config = dataclasses.replace(prune_config, sight_window=window)
    lengths = np.asarray(paths.search.length)[overflow]  # a found path's whole length
    whole = (whole_path_config(config, occupied_inflated, lengths), prune_config, *rest)
    ends = (np.asarray(starts_ij)[overflow], np.asarray(goals_ij)[overflow])
    arrays = (occupied_inflated, *ends, weights, guide)
    costs = {"obstacles": obstacles, "proximity": proximity, "rooms": rooms}
    costs["keep_radius"] = keep_radius
    compiled = plan_paths.precompile(*arrays, *whole, **costs)
    start = time.perf_counter()
    again = jax.block_until_ready(compiled(*arrays, *costs.values()))
    seconds = time.perf_counter() - start
    return jax.tree.map(lambda old, new: _merged(old, new, overflow), paths, again), seconds


def _merged(old, new, rows: np.ndarray) -> np.ndarray:
    """``old`` with ``rows`` replaced by ``new``; a buffer axis (axis 1) padded to the longer
    one by repeating its last entry."""
    old, new = np.asarray(old), np.asarray(new)
    if old.ndim >= 2 and old.shape[1] < new.shape[1]:
        pad = [(0, 0)] * old.ndim
        pad[1] = (0, new.shape[1] - old.shape[1])
        old = np.pad(old, pad, mode="edge")
    merged = old.copy()
    merged[rows] = new
    return merged


@dataclasses.dataclass(frozen=True)
class PipelineConfig:
    """Static settings of one episode's global half.

    Attributes:
      pipeline: a key of `gapjax.episode.PIPELINES`: "conventional" (exact octile A*,
        line-of-sight pruning), "gap" (the paper's gap-weighted A* and gap-point pruning), or
        an ablation of the gap pipeline; this stage reads its search and pruning parts.
      robot: the robot (its radius inflates the grid for search, pruning and corridors).
      trajectory: settings of the quintic trajectory stage (speed limits come from ``robot``
        unless set explicitly).
      search: search settings; None = `gapjax.search.default_config` for the map.
      prune: pruning settings.
      margin_m: clearance beyond the robot radius that search, pruning and corridors keep
        [m]: the closed loop sets the DWA's `DWAConfig.margin_m`, so that the plan passes
        only where the local planner admits the robot.
      clearance_weight: the search's clearance cost (`AStarWeights.clearance`, >= 0): a move
        into a cell costs its length times ``1 + clearance_weight * proximity``, the
        proximity decaying from 1 at ``keep_m`` with ``clearance_decay_m``
        (`gapjax.maps.proximity_field`); 0 = shortest paths.
      clearance_decay_m: decay length of that proximity [m], > 0.
      max_gap_fraction: the gap map's widest gap as a fraction of the map size max(H, W)
        (the paper's 1/6; `gapjax.gaps.GapConfig.from_robot`).
      passable_factor: the gap map's narrowest passable gap as a multiple of the robot
        width (the paper's 1.5).
      count_expanded: the search reports ``expanded`` (`AStarConfig.count_expanded`); off
        by default, since counting costs a best-first run after the relaxation engines.
    """

    pipeline: str = "gap"
    robot: RobotConfig = RobotConfig()
    trajectory: TrajectoryConfig | None = None
    search: AStarConfig | None = None
    prune: PruneConfig = PruneConfig()
    margin_m: float = 0.0
    clearance_weight: float = 0.0
    clearance_decay_m: float = 0.3
    max_gap_fraction: float = 1.0 / 6.0
    passable_factor: float = 1.5
    count_expanded: bool = False

    def __post_init__(self):
        check.one_of(self, "pipeline", tuple(PIPELINES))
        check.number(self, "margin_m", low=0)
        check.number(self, "clearance_weight", low=0)
        for name in ("clearance_decay_m", "max_gap_fraction", "passable_factor"):
            check.number(self, name, positive=True)

    @property
    def keep_m(self) -> float:
        """The clearance the global half keeps from obstacles [m]: radius plus margin."""
        return self.robot.radius_m + self.margin_m

    @property
    def planner(self) -> str:
        """The global planner of the pipeline ("classical" or "gap")."""
        return parts(self.pipeline).search

    @property
    def pruning(self) -> str:
        """The pipeline's pruning ("gap" or "sight")."""
        return parts(self.pipeline).pruning

    @property
    def uses_gaps(self) -> bool:
        """Whether the global half needs the gap map (gap search or gap-point pruning)."""
        return "gap" in (self.planner, self.pruning)

    def trajectory_config(self) -> TrajectoryConfig:
        return self.trajectory or TrajectoryConfig(v_max=self.robot.v_max, a_max=self.robot.a_max)

    def search_config(self, shape: tuple[int, int]) -> AStarConfig:
        """``search`` or the planner's `default_config`, counting ``expanded`` if asked."""
        config = self.search or default_config(self.planner, shape)
        return dataclasses.replace(config, count_expanded=True) if self.count_expanded else config

    def search_weights(self, shape: tuple[int, int]) -> AStarWeights:
        """The planner's default weights on a grid of ``shape`` with ``clearance_weight``."""
        return default_weights(self.planner, shape).with_clearance(self.clearance_weight)

    def proximity(self, grid: Grid):
        """The clearance cost's proximity plane on ``grid`` (None at weight 0)."""
        if self.clearance_weight == 0:
            return None
        resolution = float(grid.resolution)
        keep, decay = self.keep_m / resolution, self.clearance_decay_m / resolution
        return proximity_field(grid.occupied, keep, decay)


class GlobalPlan(NamedTuple):
    """The global half's outcome for one query.

    Attributes:
      path: `GlobalPath` of the query (arrays, no query axis).
      trajectory: the fitted `TrajectoryResult` (its `Trajectory` holds the arrays), or None
        without a path or when start == goal.
      gapmap: the `GapMap` that guided the search or pruning (when the pipeline uses gaps),
        else None.
      time_s: wall time of the search and pruning call [s] (compile excluded).
    """

    path: GlobalPath
    trajectory: TrajectoryResult | None
    gapmap: GapMap | None
    time_s: float

    def waypoints_ij(self) -> np.ndarray:
        """(count, 2) int pruned waypoints, (row, col) cells; empty without a path."""
        count = int(self.path.pruned.count)
        return np.asarray(self.path.pruned.waypoints_ij)[:count]


def gap_config_for(
    grid: Grid, robot: RobotConfig, max_gap_fraction: float = 1 / 6, passable_factor=1.5
) -> GapConfig:
    """The paper's gap-map settings for ``robot`` on ``grid`` (`GapConfig.from_robot`; the
    widest gap a fraction of the map size, the narrowest a multiple of the robot width)."""
    radius_cells = robot.radius_m / float(grid.resolution)
    return GapConfig.from_robot(
        grid.shape,
        max(1.0, 2 * radius_cells),
        max_gap_fraction=max_gap_fraction,
        passable_factor=passable_factor,
    )


def fit_waypoints(grid: Grid, waypoints_ij, config: PipelineConfig) -> TrajectoryResult | None:
    """Quintic trajectory through pruned waypoints (cells), with corridors on ``grid``; None
    for fewer than two waypoints (start == goal: nothing to fit)."""
    waypoints_ij = np.asarray(waypoints_ij, dtype=float)
    if len(waypoints_ij) < 2:
        return None
    waypoints_world = cell_to_world(grid, waypoints_ij)
    return fit_trajectory(waypoints_world, config.trajectory_config(), grid, config.keep_m)


def plan_global(grid: Grid, start_ij, goal_ij, config: PipelineConfig) -> GlobalPlan:
    """Gap map -> A* -> pruning -> trajectory for one query (each stage is jitted; the
    corridor QP is eager). Start and goal must be free cells inside the grid."""
    radius_cells = config.keep_m / float(grid.resolution)
    gapmap = guide = None
    if config.uses_gaps:
        settings = gap_config_for(
            grid, config.robot, config.max_gap_fraction, config.passable_factor
        )
        gapmap = gap_map(grid.occupied, settings)
        guide = GapGuide.from_gapmap(gapmap)
    occupied = inflate(grid.occupied, radius_cells) if radius_cells > 0 else grid.occupied
    weights = config.search_weights(grid.shape)
    ends = (np.asarray(start_ij, np.int32)[None], np.asarray(goal_ij, np.int32)[None])
    prune, keep_radius = shared_radius(with_clearance(config.prune, radius_cells))
    static = (config.search_config(grid.shape), prune, config.planner, config.pruning)
    costs = {
        "obstacles": grid.occupied if prune.keep_clearance is not None else None,
        "proximity": config.proximity(grid),
        "rooms": None,
        "keep_radius": keep_radius,
    }
    arrays = (occupied, *ends, weights, guide)
    compiled = plan_paths.precompile(*arrays, *static, **costs)
    start = time.perf_counter()
    batch = jax.block_until_ready(compiled(*arrays, *costs.values()))
    plan_time = time.perf_counter() - start
    batch = jax.tree.map(np.asarray, batch)
    batch, replan_time = replan_overflows(batch, *arrays, *static, **costs)
    plan_time += replan_time
    path = jax.tree.map(lambda x: x[0], batch)
    trajectory = None
    if int(path.search.status) == Status.OK:
        count = int(path.pruned.count)
        trajectory = fit_waypoints(grid, np.asarray(path.pruned.waypoints_ij)[:count], config)
    return GlobalPlan(path, trajectory, gapmap, plan_time)
