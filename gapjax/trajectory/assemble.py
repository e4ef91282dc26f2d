"""The trajectory QP (Eq 19 with corridor boxes) assembled as sparse matrices (eager).

Two equivalent forms with the same minimizer: `build_hermite_qp` (the default: joint
velocities and accelerations as variables, C0-C2 by construction) and `build_qp` (all
Bernstein control points as variables, continuity as equalities). Box constraints on all six
control points of a piece keep the whole piece inside its box (convex hull property).

The objective, per axis over the control points ``c`` (6K,), is the squared jerk plus the
chord-tracking term of ``TrajectoryConfig.tracking_time_s`` (weight ``w = tau^-6``)::

    c' J c + w (c - r)' D (c - r),    J = blockdiag(T_k^-5 Q),  D = blockdiag(T_k G)

with ``r`` the control points of each piece's chord (`chord_control_points`), Q the unit jerk
cost and G the Bernstein Gram matrix (`gapjax.trajectory.bernstein`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from gapjax.trajectory.bernstein import (
    DEGREE,
    HERMITE_POWERS,
    gram_matrix,
    hermite_unit,
    jerk_cost_matrix,
)
from gapjax.trajectory.config import TrajectoryConfig
from gapjax.trajectory.qp import QPProblem


def _difference_weights(order: int) -> np.ndarray:
    """Forward-difference weights (order+1,): ``Delta^d c_0 = sum_i w_i c_i``."""
    return np.array([(-1.0) ** (order - i) * math.comb(order, i) for i in range(order + 1)])


def tracking_weight(config: TrajectoryConfig) -> float:
    """``tracking_time_s^-6`` [1/s^6], 0 without tracking."""
    tau = config.tracking_time_s
    return 0.0 if tau is None else float(tau) ** -6.0


def chord_control_points(points) -> np.ndarray:
    """(6K, 2) control points of the straight pieces ``points[k] -> points[k + 1]`` at
    uniform speed (control point i at fraction i / 5)."""
    points = np.asarray(points, dtype=float)
    frac = np.arange(DEGREE + 1)[None, :, None] / DEGREE
    chords = points[:-1, None, :] + frac * (points[1:] - points[:-1])[:, None, :]
    return chords.reshape(-1, 2)


def tracking_matrix(durations, config: TrajectoryConfig) -> sp.csr_matrix | None:
    """``w D`` (6K, 6K): the tracking term's matrix per axis; None without tracking."""
    w = tracking_weight(config)
    if w == 0.0:
        return None
    return sp.kron(sp.diags(w * np.asarray(durations, dtype=float)), gram_matrix(), format="csr")


def jerk_matrix(durations) -> sp.csr_matrix:
    """``J`` (6K, 6K): the squared-jerk matrix per axis, ``blockdiag(T_k^-5 Q)``."""
    durations = np.asarray(durations, dtype=float)
    return sp.kron(sp.diags(durations**-5.0), jerk_cost_matrix(), format="csr")


def objective_terms(points, durations, config: TrajectoryConfig):
    """(M (6K, 6K) csr, t (6K, 2)): the objective per axis is ``c' M c - 2 t' c`` + const
    (``M = J + w D``, ``t = w D r``; module docstring)."""
    cost = jerk_matrix(durations)
    track = tracking_matrix(durations, config)
    if track is None:
        return cost, np.zeros((cost.shape[0], 2))
    return (cost + track).tocsr(), track @ chord_control_points(points)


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
    exact squared-jerk integral plus the chord tracking of ``config.tracking_time_s``
    (`objective_terms`; scaled to unit mean diagonal, the minimizer is unchanged).
    Equalities: positions at fixed joints, C0 at free joints, C1..C``config.continuity`` at
    interior joints, boundary velocity / acceleration. Boxes: all six control points of
    piece k inside ``[box_lo[k], box_hi[k]]`` (convex hull => the whole piece inside).

    Args:
      points_world: (K+1, 2) joint positions [m]: fixed ones are imposed, all of them give
        the pieces' chords of the tracking term.
      fixed: (K+1,) bool; both ends must be fixed.
      durations: (K,) positive [s].
      config: static settings (continuity).
      start_velocity: (2,) [m/s] or None (rest).
      box_lo_world, box_hi_world: (K, 2) [m] or None (equality-only).

    Returns:
      `gapjax.trajectory.qp.QPProblem` (eager numpy / scipy).
    """
    points = np.asarray(points_world, dtype=float)
    durations = np.asarray(durations, dtype=float)
    v0 = np.zeros(2) if start_velocity is None else np.asarray(start_velocity, dtype=float)
    k = durations.shape[0]
    p_axis, target = objective_terms(points, durations, config)
    scale = p_axis.diagonal().mean()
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
        P=sp.block_diag([p_axis / scale] * 2, format="csc"),
        q=-(target / scale).T.reshape(-1),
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
      problem: `gapjax.trajectory.qp.QPProblem` over ``x = [z_x, z_y]``; boxes are rows of ``C``.
      basis: (6K, n) sparse map, shared by both axes.
      offset: (6K, 2) contribution of the known joint values.
      feasible: False when a control point fixed by the data (a waypoint) leaves its box, or
        the two boxes of a free joint do not meet (a QP solver can run to its iteration cap
        on such problems instead of reporting them).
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


def _free_joints_fit(fixed, box_lo_world, box_hi_world) -> bool:
    """Each free joint's two boxes meet (its position must lie in both)."""
    free = np.flatnonzero(~fixed[1:-1]) + 1
    lo, hi = np.asarray(box_lo_world, dtype=float), np.asarray(box_hi_world, dtype=float)
    return bool(np.all(np.maximum(lo[free - 1], lo[free]) <= np.minimum(hi[free - 1], hi[free])))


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

    Same arguments as `build_qp`. Objective ``1/2 z' (B' M B) z + (B' (M o - t))' z`` with
    ``M``, ``t`` the control-point terms of `objective_terms`, scaled to unit mean diagonal;
    C3/C4 equalities when ``config.continuity > 2``; box rows ``lo - o <= B z <= hi - o``
    for every control point that depends on a variable.
    """
    points = np.asarray(points_world, dtype=float)
    durations = np.asarray(durations, dtype=float)
    fixed = np.asarray(fixed, dtype=bool)
    v0 = np.zeros(2) if start_velocity is None else np.asarray(start_velocity, dtype=float)
    basis, offset = _hermite_basis(points, fixed, durations, v0)
    cost, target = objective_terms(points, durations, config)
    p_axis = (basis.T @ cost @ basis).tocsc()
    scale = max(float(p_axis.diagonal().mean()), 1e-300) if p_axis.shape[0] else 1.0
    q_axis = (basis.T @ (cost @ offset - target)) / scale
    parts = {"P": sp.block_diag([p_axis / scale] * 2, format="csc"), "q": q_axis.T.reshape(-1)}
    if config.continuity > 2:
        a_cp = higher_continuity_matrix(durations, config.continuity, basis.shape[0])
        parts["A"] = sp.block_diag([a_cp @ basis] * 2, format="csc")
        parts["b"] = -(a_cp @ offset).T.reshape(-1)
    feasible, message = True, ""
    if box_lo_world is not None:
        c, low, up, feasible = _box_rows(basis, offset, box_lo_world, box_hi_world)
        parts["C"] = sp.block_diag([c] * 2, format="csc")
        parts["l"], parts["u"] = low.T.reshape(-1), up.T.reshape(-1)
        message = "" if feasible else "a waypoint lies outside its corridor box"
        if feasible and not _free_joints_fit(fixed, box_lo_world, box_hi_world):
            feasible, message = (
                False,
                "the corridor boxes on both sides of a free joint do not meet",
            )
    return HermiteQP(QPProblem(**parts), basis, offset, feasible, message)
