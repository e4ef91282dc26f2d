"""Fitting the quintic trajectory through pruned waypoints (eager; ProxQP for the corridor QP).

`fit_trajectory` turns waypoints (and a grid) into a `TrajectoryResult`: corridor boxes from
`gapjax.trajectory.corridor`, the QP of `gapjax.trajectory.assemble` solved by
`gapjax.trajectory.qp`, then dense samples checked against the distance field. Without a grid
(or without corridors) it is the banded solve of `gapjax.trajectory.banded`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import programs
from gapjax.core.status import Status
from gapjax.maps.clearance import DEFAULT_CAP_CELLS, point_clearance
from gapjax.maps.grid import cell_to_world, inflate, world_to_cell_float
from gapjax.trajectory.assemble import build_hermite_qp, build_qp, control_points_from_qp
from gapjax.trajectory.banded import min_jerk_banded
from gapjax.trajectory.config import Trajectory, TrajectoryConfig, TrajectoryResult
from gapjax.trajectory.corridor import region_bounds_world, safe_corridor, split_segments
from gapjax.trajectory.evaluate import curvature, evaluate
from gapjax.trajectory.qp import QPConfig, QPResult, solve_qp
from gapjax.trajectory.timing import allocate_times


def solve_corridor_qp(
    points_world,
    fixed,
    durations,
    config: TrajectoryConfig,
    start_velocity=None,
    box_lo_world=None,
    box_hi_world=None,
):
    """Builds and solves the trajectory QP with ProxQP (eager), in ``config.qp_form``.

    Returns:
      (control_points (K, 6, 2) numpy, `gapjax.trajectory.qp.QPResult`); the control points
      are zeros when the solve failed (never NaN).
    """
    qp_config = QPConfig(
        eps_abs=config.eps_abs,
        max_iter=config.max_iter,
        interface=config.qp_interface,
        preconditioner=config.qp_preconditioner,
        row_generation=config.qp_row_generation,
    )
    args = (points_world, fixed, durations, config, start_velocity, box_lo_world, box_hi_world)
    k = len(durations)
    if config.qp_form == "control_points":
        result = _solve_with_retry(build_qp(*args), qp_config, config.retry_eps_abs)
        ok = result.status == Status.OK
        return control_points_from_qp(result.x if ok else 0.0 * result.x, k), result
    hermite = build_hermite_qp(*args)
    if not hermite.feasible:
        zeros = np.zeros(hermite.problem.q.shape)
        result = QPResult(zeros, int(Status.INFEASIBLE), 0, 0.0, hermite.message)
    elif hermite.problem.q.shape[0] == 0:
        result = QPResult(np.zeros(0), int(Status.OK), 0, 0.0, "solved (no freedom)")
    else:
        result = _solve_with_retry(hermite.problem, qp_config, config.retry_eps_abs)
    if result.status != Status.OK:
        return np.zeros((k, 6, 2)), result
    return hermite.control_points(result.x), result


def _solve_with_retry(problem, qp_config: QPConfig, retry_eps_abs: float | None) -> QPResult:
    """`solve_qp`, and once more at ``retry_eps_abs`` when that ends NOT_CONVERGED (the
    result's time and iterations are both solves'; its message says so)."""
    result = solve_qp(problem, qp_config)
    looser = retry_eps_abs is not None and retry_eps_abs > qp_config.eps_abs
    if result.status != Status.NOT_CONVERGED or not looser:
        return result
    retry = solve_qp(problem, dataclasses.replace(qp_config, eps_abs=retry_eps_abs))
    first = f"{result.message} at {qp_config.eps_abs:g}"
    message = f"{retry.message} at eps {retry_eps_abs:g} ({first})"
    return retry._replace(
        iterations=result.iterations + retry.iterations,
        time_s=result.time_s + retry.time_s,
        message=message,
    )


def _validate_waypoints(waypoints_world) -> np.ndarray:
    points = np.asarray(waypoints_world, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 2:
        raise ValueError(f"waypoints_world must be (N+1, 2) with N >= 1, got {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError("waypoints_world contains NaN or inf")
    chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
    if np.any(chords <= 0):
        k = int(np.argmax(chords <= 0))
        raise ValueError(f"waypoints {k} and {k + 1} coincide; drop repeated waypoints")
    return points


def _validate_start_velocity(config: TrajectoryConfig, start_velocity) -> np.ndarray:
    if config.boundary == "rest":
        if start_velocity is not None:
            raise ValueError("start_velocity given but config.boundary is 'rest'")
        return np.zeros(2)
    v0 = np.asarray(start_velocity if start_velocity is not None else (), dtype=float)
    if v0.shape != (2,) or not np.all(np.isfinite(v0)):
        raise ValueError("boundary='start_velocity' needs a finite (2,) start_velocity [m/s]")
    return v0


class _GridFields(NamedTuple):
    """Per-fit grid data: the map, its robot-inflated occupancy (`gapjax.maps.inflate`, exact
    reach), the radius [cells]."""

    grid: object
    blocked: np.ndarray
    radius_cells: float


def _grid_fields(grid, robot_radius_m: float):
    if grid is None:
        return None
    radius_cells = robot_radius_m / float(grid.resolution)
    blocked = inflate(jnp.asarray(grid.occupied), radius_cells)
    return _GridFields(grid, np.asarray(blocked), radius_cells)


SEGMENT_BUCKET = 16  # the fewest segments a fit's jitted checks are padded to


def _bucket(count: int) -> int:
    """The padded segment count (`programs.bucket`): eager fits compile once per bucket."""
    return programs.bucket(count, SEGMENT_BUCKET)


def _padded(traj: Trajectory, config: TrajectoryConfig):
    """(trajectory, sample times) padded to a power-of-two segment count; the extra segments
    copy the last one and are never sampled (padded times repeat the final time)."""
    durations = np.asarray(traj.durations, dtype=float)
    count, bucket = durations.shape[0], _bucket(durations.shape[0])
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    frac = np.linspace(0.0, 1.0, config.samples_per_segment)
    times = (starts[:-1, None] + durations[:, None] * frac[None, :]).reshape(-1)
    times = np.concatenate([times, np.full((bucket - count) * frac.size, starts[-1])])
    pad = bucket - count
    control_points = np.asarray(traj.control_points)  # numpy: eager jnp ops compile each
    cps = np.concatenate([control_points, np.repeat(control_points[-1:], pad, 0)])
    durs = np.concatenate([durations, np.repeat(durations[-1:], pad, 0)])
    dtype = traj.durations.dtype
    return Trajectory(cps, durs.astype(dtype)), times.astype(dtype)


@programs.jit(static_argnums=(3, 4))
def _sample_checks(traj: Trajectory, times, grid, config: TrajectoryConfig, cap: int):
    """(smallest distance [cells] from the samples to an obstacle cell's square, up to
    ``cap``; max curvature; max speed) at the sample ``times``."""
    pos, vel, _ = evaluate(traj, times)
    speed = jnp.linalg.norm(vel, axis=-1)
    moving = speed >= config.curvature_min_speed * config.v_max
    max_kappa = jnp.max(jnp.where(moving, curvature(traj, times), 0.0))
    if grid is None:
        return jnp.inf, max_kappa, jnp.max(speed)
    clearance = point_clearance(grid.occupied, world_to_cell_float(grid, pos), cap=cap)
    return jnp.min(clearance), max_kappa, jnp.max(speed)


def _allocate_padded(points: np.ndarray, config: TrajectoryConfig) -> jax.Array:
    """`allocate_times` on points padded (repeating the last one) to a power-of-two count."""
    count = points.shape[0] - 1
    pad = np.repeat(points[-1:], _bucket(count) - count, axis=0)
    return np.asarray(allocate_times(np.concatenate([points, pad]), config))[:count]


def _corridor_inputs(points, fields: _GridFields, config: TrajectoryConfig):
    """(pieces, fixed flags, world boxes shrunk to keep the radius and padded to hold the
    joints, count of boxes that could not keep it), message."""
    grid = fields.grid
    corridor = split_segments(fields.blocked, np.asarray(world_to_cell_float(grid, points)))
    if not corridor.ok:
        return None, corridor.message
    occupied = np.asarray(grid.occupied)
    safe = safe_corridor(
        fields.blocked, occupied, corridor, fields.radius_cells, config.max_box_growth
    )
    lo, hi = region_bounds_world(grid, safe.lo_uv, safe.hi_uv)
    pieces = np.array(cell_to_world(grid, safe.points_uv), dtype=float)
    pieces[safe.fixed] = points
    lo = np.minimum(lo, np.minimum(pieces[:-1], pieces[1:]))
    hi = np.maximum(hi, np.maximum(pieces[:-1], pieces[1:]))
    return (pieces, safe.fixed, lo, hi, int(np.sum(~safe.kept))), ""


def _result(status, traj, config, fields, qp_time, message, lo=None, hi=None):
    grid = None if fields is None else fields.grid
    cap = 0 if fields is None else math.ceil(fields.radius_cells) + DEFAULT_CAP_CELLS
    clearance, max_kappa, max_speed = _sample_checks(*_padded(traj, config), grid, config, cap)
    clearance = math.inf if fields is None else float(clearance) - fields.radius_cells
    empty = np.zeros((0, 2))
    return TrajectoryResult(
        status=int(status),
        trajectory=traj,
        min_clearance=clearance,
        max_curvature=float(max_kappa),
        max_speed=float(max_speed),
        duration=float(np.sum(np.asarray(traj.durations))),  # numpy: no compile per count
        qp_time_s=qp_time,
        message=message,
        box_lo_world=empty if lo is None else lo,
        box_hi_world=empty if hi is None else hi,
    )


def _banded(points, config, v0):
    """Jitted banded solve; the time is that of a second, compiled call."""
    args = (jnp.asarray(points), jnp.asarray(v0))
    traj = jax.block_until_ready(_banded_fit(*args, config))
    start = time.perf_counter()
    jax.block_until_ready(_banded_fit(*args, config))
    return traj, time.perf_counter() - start


@programs.jit(static_argnums=2)
def _banded_fit(points, v0, config):
    return min_jerk_banded(points, allocate_times(points, config), v0)


def fit_trajectory(
    waypoints_world,
    config: TrajectoryConfig | None = None,
    grid=None,
    robot_radius_m: float = 0.0,
    start_velocity=None,
) -> TrajectoryResult:
    """Fits the minimum-jerk quintic through waypoints, inside corridor boxes on a grid.

    Without a grid (or with ``config.corridor`` False) this is the banded solve. With a grid,
    each segment gets free boxes on the robot-inflated grid (split where one box cannot hold
    it), shrunk to keep the robot radius from every obstacle square (`safe_corridor`; the
    message counts the boxes that could not), each piece is given at least
    ``config.min_piece_s``, and the QP (`build_hermite_qp`, or `build_qp`) is solved with
    ProxQP (once more at ``config.retry_eps_abs`` if it does not converge). Dense samples are
    then checked against the obstacle squares (``min_clearance``).

    Args:
      waypoints_world: (N+1, 2) waypoints [m] (e.g. ``gapjax.maps.cell_to_world`` of the
        pruned path), consecutive ones distinct.
      config: static `TrajectoryConfig` (default `TrajectoryConfig()`).
      grid: optional `gapjax.maps.Grid`.
      robot_radius_m: robot radius [m] (>= 0), respected by the boxes and the clearance.
      start_velocity: (2,) [m/s], required iff ``config.boundary == "start_velocity"``.

    Returns:
      `TrajectoryResult`: status OK, INFEASIBLE, NOT_CONVERGED or CORRIDOR_FAILED; on failure
      the trajectory is the corridor-free banded solution (finite, maybe colliding).

    Raises:
      ValueError: on malformed waypoints, radius or boundary arguments.
    """
    config = config or TrajectoryConfig()
    points = _validate_waypoints(waypoints_world)
    v0 = _validate_start_velocity(config, start_velocity)
    if not (math.isfinite(robot_radius_m) and robot_radius_m >= 0):
        raise ValueError(f"robot_radius_m must be >= 0, got {robot_radius_m}")
    fields = _grid_fields(grid, robot_radius_m)
    if fields is None or not config.corridor:
        traj, banded_time = _banded(points, config, v0)
        message = "banded min-jerk solve (no corridor)"
        return _result(Status.OK, traj, config, fields, banded_time, message)
    inputs, message = _corridor_inputs(points, fields, config)
    if inputs is None:
        fallback = _banded(points, config, v0)[0]
        return _result(Status.CORRIDOR_FAILED, fallback, config, fields, 0.0, message)
    pieces, fixed, lo, hi, unkept = inputs
    durations = _allocate_padded(pieces, config)
    durations = np.maximum(durations, config.min_piece_s).astype(durations.dtype)
    control_points, qp = solve_corridor_qp(pieces, fixed, durations, config, v0, lo, hi)
    message = f"corridor QP: {qp.message} ({len(durations)} pieces"
    message += f"; {unkept} boxes within the radius)" if unkept else ")"
    if qp.status != Status.OK:
        fallback = _banded(points, config, v0)[0]
        return _result(qp.status, fallback, config, fields, qp.time_s, message, lo, hi)
    dtype = np.dtype(durations.dtype)  # converted in numpy: no compile per segment count
    # device_put, not jnp.asarray: JAX compiles an identity program for each shape that
    # jnp.asarray lifts from numpy (10 ms a segment count)
    traj = Trajectory(jax.device_put(np.asarray(control_points, dtype=dtype)), durations)
    return _result(Status.OK, traj, config, fields, qp.time_s, message, lo, hi)


def trajectory_summary(result: TrajectoryResult) -> dict:
    """JSON-ready fields for ``gapjax plan --trajectory`` (see the CLI contract).

    Returns:
      dict with traj_status (int), traj_duration [s], traj_max_curvature [1/m],
      traj_min_clearance [cells, robot radius subtracted; None without a grid], qp_time_s.
    """
    clearance = result.min_clearance
    return {
        "traj_status": int(result.status),
        "traj_duration": float(result.duration),
        "traj_max_curvature": float(result.max_curvature),
        "traj_min_clearance": None if math.isinf(clearance) else float(clearance),
        "qp_time_s": float(result.qp_time_s),
    }
