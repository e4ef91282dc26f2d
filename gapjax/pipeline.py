"""The episode pipeline, stage by stage (global half so far).

```
Grid -> gap map -> global plan (A*) -> pruned waypoints -> quintic trajectory (QP)
```

`plan_global` reads as that list of stages. The local half (guidance sub-goals -> DWA closed
loop -> metrics) will be appended as `run_episode`.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from gapjax.astar import GapGuide
from gapjax.config import RobotConfig
from gapjax.gapmap import GapConfig, GapMap, gap_map
from gapjax.global_plan import plan_queries
from gapjax.grid import Grid, cell_to_world
from gapjax.status import status_name
from gapjax.trajectory import TrajectoryConfig, TrajectoryResult
from gapjax.trajectory_qp import fit_trajectory, trajectory_summary

PIPELINES = {"conventional": "classical", "gap": "gap"}


@dataclasses.dataclass(frozen=True)
class PipelineConfig:
    """Static settings of one episode's global half.

    Attributes:
      pipeline: "conventional" (exact octile A*, line-of-sight pruning) or "gap" (the paper's
        gap-weighted A* and gap-point pruning).
      robot: the robot (its radius inflates the grid for search, pruning and corridors).
      trajectory: settings of the quintic trajectory stage (speed limits come from ``robot``
        unless set explicitly).
    """

    pipeline: str = "gap"
    robot: RobotConfig = RobotConfig()
    trajectory: TrajectoryConfig | None = None

    def __post_init__(self):
        if self.pipeline not in PIPELINES:
            raise ValueError(f"pipeline must be one of {sorted(PIPELINES)}, got {self.pipeline!r}")

    def trajectory_config(self) -> TrajectoryConfig:
        return self.trajectory or TrajectoryConfig(v_max=self.robot.v_max, a_max=self.robot.a_max)


class GlobalPlan(NamedTuple):
    """The global half's outcome for one query.

    Attributes:
      row: the planner's metrics (see `gapjax.global_plan.plan_queries`) plus, when a
        trajectory was fitted, its summary (`trajectory_row`).
      waypoints_ij: (K, 2) float pruned waypoints, (row, col) cells; empty without a path.
      trajectory: the fitted `TrajectoryResult`, or None without a path.
      gapmap: the `GapMap` that guided the search ("gap" pipeline), else None.
    """

    row: dict
    waypoints_ij: np.ndarray
    trajectory: TrajectoryResult | None
    gapmap: GapMap | None = None


def trajectory_row(result: TrajectoryResult) -> dict:
    """`trajectory_summary` with the status as a name, as in the CLI contract."""
    row = trajectory_summary(result)
    row["traj_status"] = status_name(row["traj_status"])
    return row


def row_waypoints_ij(row: dict) -> np.ndarray:
    """The pruned waypoints of a `plan_queries` row as (K, 2) float (row, col) cells."""
    return np.asarray(row["pruned_xy"], dtype=float).reshape(-1, 2)[:, ::-1]


def fit_waypoints(grid: Grid, waypoints_ij, config: PipelineConfig) -> TrajectoryResult | None:
    """Quintic trajectory through pruned waypoints (cells), with corridors on ``grid``."""
    waypoints_ij = np.asarray(waypoints_ij, dtype=float)
    if len(waypoints_ij) < 2:
        return None  # start == goal: nothing to fit
    waypoints_world = np.asarray(cell_to_world(grid, waypoints_ij))
    return fit_trajectory(waypoints_world, config.trajectory_config(), grid, config.robot.radius_m)


def plan_global(grid: Grid, start_ij, goal_ij, config: PipelineConfig) -> GlobalPlan:
    """Gap map -> A* -> pruning -> trajectory for one query (eager; each stage is jitted)."""
    planner = PIPELINES[config.pipeline]
    radius_cells = config.robot.radius_m / float(grid.resolution)
    gapmap = None
    if planner == "gap":
        gap_config = GapConfig.from_robot(grid.shape, max(1.0, 2 * radius_cells))
        gapmap = gap_map(grid.occupied, gap_config)
    guide = None if gapmap is None else GapGuide.from_gapmap(gapmap)
    start_xy = np.asarray(start_ij)[::-1][None]
    goal_xy = np.asarray(goal_ij)[::-1][None]
    (row,) = plan_queries(
        grid.occupied, start_xy, goal_xy, planner, guide=guide, inflate_cells=radius_cells
    )
    waypoints_ij = row_waypoints_ij(row)
    del row["pruned_xy"]  # kept as waypoints_ij
    trajectory = fit_waypoints(grid, waypoints_ij, config) if row["status"] == "OK" else None
    if trajectory is not None:
        row.update(trajectory_row(trajectory))
    return GlobalPlan(row, waypoints_ij, trajectory, gapmap)
