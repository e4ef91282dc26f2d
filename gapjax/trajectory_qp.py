"""The trajectory QP (Eq 19 with corridor constraints), assembled for ProxQP (eager).

`fit_trajectory` turns waypoints (and a grid) into a `gapjax.trajectory.TrajectoryResult`:
corridor boxes from `gapjax.corridor`, the minimum-jerk objective of `gapjax.trajectory` as a
sparse QP in one of two equivalent forms (`build_hermite_qp`, the default: joint velocities
and accelerations as variables, C0-C2 by construction; `build_qp`: all Bernstein control
points as variables, continuity as equalities), solved by `gapjax.qp`, then checked on dense
samples against the distance field.
"""

from __future__ import annotations

import functools
import math
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from gapjax.corridor import (
    box_bounds_world,
    clearance_cells,
    grow_boxes,
    split_segments,
    uv_to_world,
    world_to_uv,
)
from gapjax.grid import distance_field
from gapjax.qp import QPConfig, QPProblem, QPResult, solve_qp
from gapjax.trajectory import (
    DEGREE,
    HERMITE_POWERS,
    Trajectory,
    TrajectoryConfig,
    TrajectoryResult,
    TrajectoryStatus,
    allocate_times,
    curvature,
    duration,
    evaluate,
    hermite_unit,
    jerk_cost_matrix,
    min_jerk_banded,
)

# ----------------------------------------------------------------------------- QP path


def _difference_weights(order: int) -> np.ndarray:
    """Forward-difference weights (order+1,): ``Delta^d c_0 = sum_i w_i c_i``."""
    return np.array([(-1.0) ** (order - i) * math.comb(order, i) for i in range(order + 1)])


class SparseRows:
    """Accumulates sparse equality rows (one axis) as COO triplets plus a (m, 2) rhs."""

    def __init__(self):
        self.rows, self.cols, self.vals, self.rhs = [], [], [], []
        self.count = 0

    def add(self, cols, vals, rhs):
        """Adds len(rhs) rows; ``cols``/``vals`` are (m, t) arrays, ``rhs`` (m, 2)."""
        cols, vals = np.atleast_2d(cols), np.atleast_2d(vals)
        m = cols.shape[0]
        self.rows.append(np.repeat(np.arange(self.count, self.count + m), cols.shape[1]))
        self.cols.append(cols.reshape(-1))
        self.vals.append(vals.reshape(-1))
        self.rhs.append(np.broadcast_to(rhs, (m, 2)))
        self.count += m


def _position_rows(rows: SparseRows, points, fixed) -> None:
    """Waypoint equalities at fixed joints and C0 at free joints (control point 0 / 5)."""
    k = points.shape[0] - 1
    starts, ends = 6 * np.arange(k), 6 * np.arange(k) + 5
    fixed_start = np.flatnonzero(fixed[:-1])
    rows.add(starts[fixed_start, None], np.ones((fixed_start.size, 1)), points[fixed_start])
    fixed_end = np.flatnonzero(fixed[1:])
    rows.add(ends[fixed_end, None], np.ones((fixed_end.size, 1)), points[fixed_end + 1])
    free = np.flatnonzero(~fixed[1:-1]) + 1
    cols = np.stack([ends[free - 1], starts[free]], axis=1)
    rows.add(cols, np.tile([1.0, -1.0], (free.size, 1)), np.zeros((free.size, 2)))


def continuity_rows(rows: SparseRows, durations, order: int, first: int = 1) -> None:
    """Derivative d = first..order equal across interior joints (rows scaled by T_ref^d)."""
    k = durations.shape[0]
    j = np.arange(1, k)
    t_prev, t_next = durations[j - 1], durations[j]
    t_ref = np.minimum(t_prev, t_next)
    for d in range(first, order + 1):
        w = _difference_weights(d)
        cols_end = 6 * (j - 1)[:, None] + (6 - 1 - d) + np.arange(d + 1)[None, :]
        cols_start = 6 * j[:, None] + np.arange(d + 1)[None, :]
        vals_end = w[None, :] * ((t_ref / t_prev) ** d)[:, None]
        vals_start = -w[None, :] * ((t_ref / t_next) ** d)[:, None]
        cols = np.concatenate([cols_end, cols_start], axis=1)
        rows.add(cols, np.concatenate([vals_end, vals_start], axis=1), np.zeros((j.size, 2)))


def _boundary_rows(rows: SparseRows, durations, start_velocity) -> None:
    """Start velocity (or rest) and zero acceleration at the start; rest at the goal."""
    last = 6 * (durations.shape[0] - 1)
    rows.add([[0, 1]], [[-1.0, 1.0]], durations[0] * start_velocity[None, :] / DEGREE)
    rows.add([[0, 1, 2]], [[1.0, -2.0, 1.0]], np.zeros((1, 2)))
    rows.add([[last + 4, last + 5]], [[-1.0, 1.0]], np.zeros((1, 2)))
    rows.add([[last + 3, last + 4, last + 5]], [[1.0, -2.0, 1.0]], np.zeros((1, 2)))


def build_qp(
    points_world,
    fixed,
    durations,
    config: TrajectoryConfig,
    start_velocity=None,
    box_lo_world=None,
    box_hi_world=None,
):
    """Sparse QP of Eq 19 over all control points (x axis block, then y), as a `QPProblem`.

    Variables: ``x[a * 6K + 6 k + i]`` = control point i of piece k on axis a. Objective: the
    exact squared-jerk integral (scaled to unit mean diagonal; the minimizer is unchanged).
    Equalities: positions at fixed joints, C0 at free joints, C1..C``config.continuity`` at
    interior joints, boundary velocity / acceleration. Boxes: all six control points of
    piece k inside ``[box_lo[k], box_hi[k]]`` (convex hull => the whole piece inside).

    Args:
      points_world: (K+1, 2) joint positions [m] (only fixed ones are imposed).
      fixed: (K+1,) bool; both ends must be fixed.
      durations: (K,) positive [s].
      config: static settings (continuity).
      start_velocity: (2,) [m/s] or None (rest).
      box_lo_world, box_hi_world: (K, 2) [m] or None (equality-only).

    Returns:
      `gapjax.qp.QPProblem` (eager numpy / scipy).
    """
    points = np.asarray(points_world, dtype=float)
    durations = np.asarray(durations, dtype=float)
    v0 = np.zeros(2) if start_velocity is None else np.asarray(start_velocity, dtype=float)
    k = durations.shape[0]
    p_axis = sp.kron(sp.diags(durations**-5.0), jerk_cost_matrix(), format="csc")
    p_axis = p_axis / p_axis.diagonal().mean()
    rows = SparseRows()
    _position_rows(rows, points, np.asarray(fixed, dtype=bool))
    continuity_rows(rows, durations, config.continuity)
    _boundary_rows(rows, durations, v0)
    a_axis = sp.csc_matrix(
        (np.concatenate(rows.vals), (np.concatenate(rows.rows), np.concatenate(rows.cols))),
        shape=(rows.count, 6 * k),
    )
    rhs = np.concatenate(rows.rhs)
    lb = ub = None
    if box_lo_world is not None:
        lb = np.repeat(np.asarray(box_lo_world, dtype=float).T, 6, axis=1).reshape(-1)
        ub = np.repeat(np.asarray(box_hi_world, dtype=float).T, 6, axis=1).reshape(-1)
    return QPProblem(
        P=sp.block_diag([p_axis, p_axis], format="csc"),
        q=np.zeros(12 * k),
        A=sp.block_diag([a_axis, a_axis], format="csc"),
        b=np.concatenate([rhs[:, 0], rhs[:, 1]]),
        lb=lb,
        ub=ub,
    )


def control_points_from_qp(x, n_pieces: int) -> np.ndarray:
    """QP vector (12 K,) -> control points (K, 6, 2)."""
    return np.asarray(x).reshape(2, n_pieces, 6).transpose(1, 2, 0)


class HermiteQP(NamedTuple):
    """The trajectory QP in joint (Hermite) variables, and the map back to control points.

    Variables per axis: velocity and acceleration at interior joints and the position of
    free joints; C0-C2 hold by construction. Control points are ``basis @ z + offset``.

    Attributes:
      problem: `gapjax.qp.QPProblem` over ``x = [z_x, z_y]``; boxes are rows of ``C``.
      basis: (6K, n) sparse map, shared by both axes.
      offset: (6K, 2) contribution of the known joint values.
      feasible: False when a control point fixed by the data (a waypoint) leaves its box.
      message: why not.
    """

    problem: QPProblem
    basis: sp.csr_matrix
    offset: np.ndarray
    feasible: bool
    message: str

    def control_points(self, x) -> np.ndarray:
        """QP vector (2 n,) -> control points (K, 6, 2)."""
        z = np.asarray(x).reshape(2, -1).T
        return (self.basis @ z + self.offset).reshape(-1, 6, 2)


def _joint_variables(fixed):
    """Variable id (K+1, 3) of each joint's (p, v, a) on one axis; -1 where known."""
    known = np.zeros((fixed.shape[0], 3), dtype=bool)
    known[:, 0] = fixed
    known[[0, -1], 1:] = True
    ids = np.full(known.shape, -1)
    ids[~known] = np.arange(np.count_nonzero(~known))
    return ids


def _hermite_basis(points, fixed, durations, start_velocity):
    """(basis (6K, n) csr, offset (6K, 2)) with control points = basis @ z + offset."""
    k = durations.shape[0]
    ids = _joint_variables(fixed)
    known = np.zeros((k + 1, 3, 2))
    known[:, 0] = np.where(fixed[:, None], points, 0.0)
    known[0, 1] = start_velocity
    slot_joint = np.arange(k)[:, None] + np.array([0, 0, 0, 1, 1, 1])[None, :]  # (K, 6)
    slot_comp = np.broadcast_to(np.array([0, 1, 2, 0, 1, 2]), (k, 6))
    weights = hermite_unit()[None] * durations[:, None, None] ** HERMITE_POWERS  # (K, 6, 6)
    var = np.broadcast_to(ids[slot_joint, slot_comp][:, None, :], (k, 6, 6))
    rows = np.broadcast_to(6 * np.arange(k)[:, None, None] + np.arange(6)[None, :, None], var.shape)
    is_var = var >= 0
    basis = sp.csr_matrix(
        (weights[is_var], (rows[is_var], var[is_var])), shape=(6 * k, int(ids.max()) + 1)
    )
    basis.eliminate_zeros()
    values = known[slot_joint, slot_comp]  # (K, 6 slots, 2)
    offset = np.einsum("kis,ksd->kid", np.where(is_var, 0.0, weights), values)
    return basis, offset.reshape(6 * k, 2)


def _box_rows(basis, offset, box_lo_world, box_hi_world):
    """Rows of ``basis`` that move (C), their bounds, and whether the fixed rows fit."""
    lo = np.repeat(np.asarray(box_lo_world, dtype=float), 6, axis=0)  # (6K, 2)
    hi = np.repeat(np.asarray(box_hi_world, dtype=float), 6, axis=0)
    moving = np.diff(basis.indptr) > 0
    tol = 1e-9 * max(1.0, float(np.max(np.abs(offset))))
    fits = np.all((offset[~moving] >= lo[~moving] - tol) & (offset[~moving] <= hi[~moving] + tol))
    c = basis[moving]
    return c, lo[moving] - offset[moving], hi[moving] - offset[moving], bool(fits)


def higher_continuity_matrix(durations, continuity: int, n_control_points: int):
    """Rows of the C3..C``continuity`` joint equalities over one axis' control points (csr).

    The hermite form has C0-C2 by construction; these are the extra rows it needs.
    """
    rows = SparseRows()
    continuity_rows(rows, durations, continuity, first=3)
    return sp.csr_matrix(
        (np.concatenate(rows.vals), (np.concatenate(rows.rows), np.concatenate(rows.cols))),
        shape=(rows.count, n_control_points),
    )


def build_hermite_qp(
    points_world,
    fixed,
    durations,
    config: TrajectoryConfig,
    start_velocity=None,
    box_lo_world=None,
    box_hi_world=None,
) -> HermiteQP:
    """The QP of `build_qp` in joint variables (smaller, no C0-C2 equalities; the default).

    Same arguments as `build_qp`. Objective ``1/2 z' (B' Pc B) z + (B' Pc o)' z`` with
    ``Pc`` the control-point jerk cost, scaled to unit mean diagonal; C3/C4 equalities when
    ``config.continuity > 2``; box rows ``lo - o <= B z <= hi - o`` for every control point
    that depends on a variable.
    """
    points = np.asarray(points_world, dtype=float)
    durations = np.asarray(durations, dtype=float)
    fixed = np.asarray(fixed, dtype=bool)
    v0 = np.zeros(2) if start_velocity is None else np.asarray(start_velocity, dtype=float)
    basis, offset = _hermite_basis(points, fixed, durations, v0)
    cost = sp.kron(sp.diags(durations**-5.0), jerk_cost_matrix(), format="csr")
    p_axis = (basis.T @ cost @ basis).tocsc()
    scale = max(float(p_axis.diagonal().mean()), 1e-300) if p_axis.shape[0] else 1.0
    q_axis = (basis.T @ (cost @ offset)) / scale
    parts = {"P": sp.block_diag([p_axis / scale] * 2, format="csc"), "q": q_axis.T.reshape(-1)}
    if config.continuity > 2:
        a_cp = higher_continuity_matrix(durations, config.continuity, basis.shape[0])
        parts["A"] = sp.block_diag([a_cp @ basis] * 2, format="csc")
        parts["b"] = -(a_cp @ offset).T.reshape(-1)
    feasible, message = True, ""
    if box_lo_world is not None:
        c, low, up, feasible = _box_rows(basis, offset, box_lo_world, box_hi_world)
        parts.update(C=sp.block_diag([c] * 2, format="csc"), l=low.T.reshape(-1),
                     u=up.T.reshape(-1))  # fmt: skip
        message = "" if feasible else "a waypoint lies outside its corridor box"
    return HermiteQP(QPProblem(**parts), basis, offset, feasible, message)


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
      (control_points (K, 6, 2) numpy, `gapjax.qp.QPResult`); the control points are zeros
      when the solve failed (never NaN).
    """
    qp_config = QPConfig(
        eps_abs=config.eps_abs,
        max_iter=config.max_iter,
        interface=config.qp_interface,
        preconditioner=config.qp_preconditioner,
    )
    args = (points_world, fixed, durations, config, start_velocity, box_lo_world, box_hi_world)
    k = len(durations)
    if config.qp_form == "control_points":
        result = solve_qp(build_qp(*args), qp_config)
        ok = result.status == TrajectoryStatus.OK
        return control_points_from_qp(result.x if ok else 0.0 * result.x, k), result
    hermite = build_hermite_qp(*args)
    if not hermite.feasible:
        result = QPResult(np.zeros(hermite.problem.q.shape), int(TrajectoryStatus.INFEASIBLE),
                          0, 0.0, hermite.message)  # fmt: skip
    elif hermite.problem.q.shape[0] == 0:
        result = QPResult(np.zeros(0), int(TrajectoryStatus.OK), 0, 0.0, "solved (no freedom)")
    else:
        result = solve_qp(hermite.problem, qp_config)
    if result.status != TrajectoryStatus.OK:
        return np.zeros((k, 6, 2)), result
    return hermite.control_points(result.x), result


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
    """Per-fit grid data: the map, its distance field [cells], the inflated occupancy."""

    grid: object
    distance: jax.Array
    blocked: np.ndarray
    radius_cells: float


@jax.jit
def _distance_and_blocked(occupied, radius_cells):
    distance = distance_field(occupied)
    return distance, occupied | (distance <= radius_cells)


def _grid_fields(grid, robot_radius_m: float):
    if grid is None:
        return None
    radius_cells = robot_radius_m / float(grid.resolution)
    distance, blocked = _distance_and_blocked(jnp.asarray(grid.occupied), radius_cells)
    return _GridFields(grid, distance, np.asarray(blocked), radius_cells)


def _bucket(count: int) -> int:
    """Next power of two >= count: padded shapes keep eager fits from compiling per size."""
    return 1 << max(count - 1, 0).bit_length()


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
    cps = jnp.concatenate([traj.control_points, jnp.repeat(traj.control_points[-1:], pad, 0)])
    durs = jnp.concatenate([traj.durations, jnp.repeat(traj.durations[-1:], pad, 0)])
    return Trajectory(cps, durs), jnp.asarray(times, dtype=traj.durations.dtype)


@functools.partial(jax.jit, static_argnums=4)
def _sample_checks(traj: Trajectory, times, grid, distance, config: TrajectoryConfig):
    """(min distance field [cells] of the cells holding the samples, max curvature, max
    speed) at the sample ``times``."""
    pos, vel, _ = evaluate(traj, times)
    speed = jnp.linalg.norm(vel, axis=-1)
    moving = speed >= config.curvature_min_speed * config.v_max
    max_kappa = jnp.max(jnp.where(moving, curvature(traj, times), 0.0))
    if grid is None:
        return jnp.inf, max_kappa, jnp.max(speed)
    return jnp.min(clearance_cells(distance, world_to_uv(grid, pos))), max_kappa, jnp.max(speed)


def _allocate_padded(points: np.ndarray, config: TrajectoryConfig) -> jax.Array:
    """`allocate_times` on points padded (repeating the last one) to a power-of-two count."""
    count = points.shape[0] - 1
    pad = np.repeat(points[-1:], _bucket(count) - count, axis=0)
    return allocate_times(jnp.asarray(np.concatenate([points, pad])), config)[:count]


def _corridor_inputs(points, fields: _GridFields, config: TrajectoryConfig):
    """Pieces, fixed flags and grown world boxes (padded to hold the fixed joints)."""
    grid = fields.grid
    corridor = split_segments(fields.blocked, np.asarray(world_to_uv(grid, points)))
    if not corridor.ok:
        return None, corridor.message
    boxes = grow_boxes(fields.blocked, corridor.boxes, config.max_box_growth)
    lo, hi = (np.asarray(b, dtype=float) for b in box_bounds_world(grid, boxes))
    pieces = np.array(uv_to_world(grid, corridor.points_uv), dtype=float)
    pieces[corridor.fixed] = points
    lo = np.minimum(lo, np.minimum(pieces[:-1], pieces[1:]))
    hi = np.maximum(hi, np.maximum(pieces[:-1], pieces[1:]))
    return (pieces, corridor.fixed, lo, hi), ""


def _result(status, traj, config, fields, qp_time, message, lo=None, hi=None):
    grid, distance = (None, None) if fields is None else (fields.grid, fields.distance)
    clearance, max_kappa, max_speed = _sample_checks(*_padded(traj, config), grid, distance, config)
    clearance = math.inf if fields is None else float(clearance) - fields.radius_cells
    empty = np.zeros((0, 2))
    return TrajectoryResult(
        int(status), traj, clearance, float(max_kappa), float(max_speed),
        float(duration(traj)), qp_time, message,
        empty if lo is None else lo, empty if hi is None else hi,
    )  # fmt: skip


def _banded(points, config, v0):
    """Jitted banded solve; the time is that of a second, compiled call."""
    args = (jnp.asarray(points), jnp.asarray(v0))
    traj = jax.block_until_ready(_banded_fit(*args, config))
    start = time.perf_counter()
    jax.block_until_ready(_banded_fit(*args, config))
    return traj, time.perf_counter() - start


@functools.partial(jax.jit, static_argnums=2)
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
    it), and the QP (`build_hermite_qp`, or `build_qp`) is solved with ProxQP. Dense samples
    are then checked against the distance field.

    Args:
      waypoints_world: (N+1, 2) waypoints [m] (e.g. ``gapjax.grid.cell_to_world`` of the
        pruned path), consecutive ones distinct.
      config: static `TrajectoryConfig` (default `TrajectoryConfig()`).
      grid: optional `gapjax.grid.Grid`.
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
        return _result(TrajectoryStatus.OK, traj, config, fields, banded_time, message)
    inputs, message = _corridor_inputs(points, fields, config)
    if inputs is None:
        fallback = _banded(points, config, v0)[0]
        return _result(TrajectoryStatus.CORRIDOR_FAILED, fallback, config, fields, 0.0, message)
    pieces, fixed, lo, hi = inputs
    durations = _allocate_padded(pieces, config)
    control_points, qp = solve_corridor_qp(pieces, fixed, durations, config, v0, lo, hi)
    message = f"corridor QP: {qp.message} ({len(durations)} pieces)"
    if qp.status != TrajectoryStatus.OK:
        fallback = _banded(points, config, v0)[0]
        return _result(qp.status, fallback, config, fields, qp.time_s, message, lo, hi)
    traj = Trajectory(jnp.asarray(control_points, dtype=durations.dtype), durations)
    return _result(TrajectoryStatus.OK, traj, config, fields, qp.time_s, message, lo, hi)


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
