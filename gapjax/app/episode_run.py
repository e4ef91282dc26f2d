"""One closed-loop episode on a map, eagerly, for ``gapjax run`` and ``gapjax demo``: the
global half, the episode (compiled once, then timed), its JSON row."""

from __future__ import annotations

import dataclasses
import math
import statistics
import time
from typing import NamedTuple

import numpy as np

from gapjax.core.status import status_name
from gapjax.episode import Episode, EpisodeConfig, Prepared, prepare_episode, run_in_batches
from gapjax.episode.config import step_budget  # noqa: F401  (re-exported)
from gapjax.local import DWAConfig, DWAWeights, RobotConfig
from gapjax.local.config import robot_horizon
from gapjax.local.samples import grid_size
from gapjax.maps.grid import Grid

TIMED_RUNS = 3


class RunReport(NamedTuple):
    """An episode's JSON row, its inputs and the episode itself."""

    row: dict
    prepared: Prepared
    episode: Episode


def episode_config(robot: RobotConfig, samples: int, max_steps: int | None = None):
    """The `EpisodeConfig` of a run: the DWA's grid of about ``samples`` arcs, its horizon
    for the robot (`gapjax.local.config.robot_horizon`: longer for a robot that needs longer
    to stop), and the step budget (None: set later from the reference, `step_budget`)."""
    num_v, num_w = grid_size(samples)
    dwa = DWAConfig(num_v=num_v, num_w=num_w, **robot_horizon(robot))
    config = EpisodeConfig(robot=robot, dwa=dwa)
    return config if max_steps is None else dataclasses.replace(config, max_steps=max_steps)


def _row(prepared: Prepared, episode: Episode, step_s: float, pipeline: str) -> dict:
    m = episode.metrics
    return {
        "status": status_name(episode.status),
        "success": bool(m.success),
        "collision": bool(m.collision),
        "disc_collision": bool(m.disc_collision),
        "motion_time": float(m.motion_time_s),
        "path_length": float(m.path_length_m),
        "avg_curvature": float(m.avg_curvature),
        "max_curvature": float(m.max_curvature),
        "tracking_error": float(m.tracking_error_m),
        "max_tracking_error": float(m.max_tracking_error_m),
        "iae": float(m.iae),
        "itae": float(m.itae),
        "ise": float(m.ise),
        "itse": float(m.itse),
        "min_clearance": float(m.min_clearance_m),
        "steps": int(m.steps),
        "recoveries": int(m.recoveries),
        "replans": int(m.replans),
        "max_steps": prepared.config.max_steps,
        "control_time_s": step_s,
        "global_time_s": prepared.global_s,
        "qp_time_s": prepared.qp_s,
        "reference_status": status_name(prepared.reference.status),
        "subgoals": int(prepared.reference.subgoal_count),
        "pipeline": pipeline,
        "samples": prepared.config.dwa.num_samples,
    }


def _steps_run(steps: int, config: EpisodeConfig) -> int:
    """Steps the episode loop ran: whole chunks up to the end, and the step after it."""
    chunk = min(config.chunk_steps, config.max_steps)
    return min(config.max_steps, max(1, math.ceil(steps / chunk)) * chunk) + 1


def run_report(
    grid: Grid,
    start_ij,
    goal_ij,
    start_yaw: float,
    pipeline: str,
    weights: DWAWeights,
    config: EpisodeConfig,
    auto_budget: bool = True,
    timed_runs: int = TIMED_RUNS,
    discs=None,
) -> RunReport:
    """Plans, runs the episode (compiled once, then timed) and makes its row.

    The episode runs in chunks of steps with replanning between them
    (`gapjax.episode.run_in_batches`, one slot). ``control_time_s`` is the median over
    ``timed_runs`` runs (after one that compiles) of the episode's wall time, replans
    included, divided by the steps its loop ran. With ``auto_budget`` the step budget comes from the
    reference's length (`step_budget`). ``discs``: scripted moving discs
    (`gapjax.local.make_discs`) or None.
    """
    prepared = prepare_episode(grid, start_ij, goal_ij, start_yaw, pipeline, config, discs)
    if auto_budget:
        length = float(np.asarray(prepared.reference.arc_m)[-1])
        budget = dataclasses.replace(prepared.config, max_steps=step_budget(length, config))
        prepared = prepared._replace(config=budget)
    dtype = prepared.reference.path_xy.dtype
    weights = DWAWeights(*(np.asarray(x, dtype) for x in weights))
    run_in_batches([prepared], weights, 1)  # compiles (and replans, as the timed runs do)
    times, episode = [], None
    for _ in range(max(1, timed_runs)):
        start = time.perf_counter()
        episode = run_in_batches([prepared], weights, 1)[0]
        times.append(time.perf_counter() - start)
    step_s = statistics.median(times) / _steps_run(int(episode.metrics.steps), prepared.config)
    row = _row(prepared, episode, step_s, pipeline)
    if not all(np.isfinite(v) for v in row.values() if isinstance(v, float)):
        raise RuntimeError(f"non-finite metric in {row}")  # never expected: a bug
    return RunReport(row, prepared, episode)
