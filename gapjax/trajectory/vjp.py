"""The corridor QP as a differentiable JAX function.

`corridor_control_points` calls ProxQP through `jax.pure_callback` and differentiates the
solution implicitly, from the KKT conditions at the active set (`jax.custom_vjp`): gradients
in waypoints and box bounds (fixed joints; durations get a zero gradient).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp

from gapjax.core.status import Status
from gapjax.trajectory.assemble import (
    build_hermite_qp,
    higher_continuity_matrix,
    jerk_matrix,
    tracking_matrix,
)
from gapjax.trajectory.bernstein import DEGREE, HERMITE_POWERS, hermite_unit
from gapjax.trajectory.qp import QPConfig, QPProblem, solve_qp

# ----------------------------------------------------------------------------- differentiable QP


def _active_rows(problem: QPProblem, x, tol: float = 1e-7):
    """Rows of C at their lower / upper bound at ``x`` (boolean masks)."""
    cx = problem.C @ x
    return (cx - problem.l) <= tol, (problem.u - cx) <= tol


def _kkt_adjoint(problem: QPProblem, active, g_x):
    """Solves the active-set KKT system against ``g_x``: returns (w_x, w_eq, w_active)."""
    c_act = problem.C[active]
    blocks = [problem.P] + ([problem.A] if problem.A is not None else []) + [c_act]
    lower = sp.vstack(blocks[1:], format="csc") if len(blocks) > 1 else None
    n = problem.q.shape[0]
    m = 0 if lower is None else lower.shape[0]
    kkt = sp.bmat([[problem.P, None if lower is None else lower.T], [lower, None]], format="csc")
    rhs = np.concatenate([g_x, np.zeros(m)])
    w = np.linalg.lstsq(kkt.toarray(), rhs, rcond=None)[0]
    n_eq = 0 if problem.A is None else problem.A.shape[0]
    return w[:n], w[n : n + n_eq], w[n + n_eq :]


def _corridor_forward(waypoints, durations, box_lo, box_hi, config):
    """Numpy forward of `corridor_control_points`: (control points, status, x)."""
    fixed = np.ones(waypoints.shape[0], bool)
    args = (waypoints, fixed, durations, config, None, box_lo, box_hi)
    hermite = build_hermite_qp(*args)
    qp_config = QPConfig(
        eps_abs=config.eps_abs,
        max_iter=config.max_iter,
        interface="proxsuite",
        row_generation=config.qp_row_generation,
    )
    if not hermite.feasible:
        return np.zeros((len(durations), 6, 2)), int(Status.INFEASIBLE), None, hermite
    result = solve_qp(hermite.problem, qp_config)
    if result.status != Status.OK:
        return np.zeros((len(durations), 6, 2)), int(result.status), None, hermite
    return hermite.control_points(result.x), int(Status.OK), result.x, hermite


def _corridor_backward(waypoints, durations, box_lo, box_hi, g_cp, config):
    """Cotangents (waypoints, box_lo, box_hi) of the control points by implicit
    differentiation of the KKT conditions at the solution's active set (durations fixed)."""
    _, status, x, hermite = _corridor_forward(waypoints, durations, box_lo, box_hi, config)
    k = len(durations)
    zeros = (np.zeros_like(waypoints), np.zeros_like(box_lo), np.zeros_like(box_hi))
    if status != Status.OK:
        return zeros
    problem, basis = hermite.problem, hermite.basis
    at_lo, at_hi = _active_rows(problem, x)
    g_cp = np.asarray(g_cp, dtype=float).reshape(6 * k, 2)
    g_x = np.concatenate([basis.T @ g_cp[:, 0], basis.T @ g_cp[:, 1]])
    w_x, w_eq, w_act = _kkt_adjoint(problem, at_lo | at_hi, g_x)
    adjoint = _Adjoint(w_x, w_eq, w_act, at_lo, at_hi)
    return _offset_cotangents(hermite, waypoints, durations, g_cp, adjoint, config)


class _Adjoint(NamedTuple):
    """The KKT adjoint at the solution: (w_x, w_eq, w_active) and the active box rows."""

    w_x: np.ndarray
    w_eq: np.ndarray
    w_act: np.ndarray
    at_lo: np.ndarray
    at_hi: np.ndarray


def _offset_cotangents(hermite, waypoints, durations, g_cp, adjoint: _Adjoint, config):
    """Chains the KKT adjoint through q, b, l, u (all affine in the offset, the chords of
    the tracking term and the boxes)."""
    w_x, w_eq, w_act, at_lo, at_hi = adjoint
    k = len(durations)
    basis = hermite.basis
    track = tracking_matrix(durations, config)
    cost = jerk_matrix(durations) if track is None else jerk_matrix(durations) + track
    p_axis = basis.T @ cost @ basis
    scale = max(float(p_axis.diagonal().mean()), 1e-300)
    n_axis = basis.shape[1]
    g_offset = g_cp.copy()  # d cp / d offset = I
    g_chord = np.zeros_like(g_cp)
    for axis in range(2):
        moved = basis @ w_x[axis * n_axis : (axis + 1) * n_axis]
        g_offset[:, axis] -= cost @ moved / scale
        if track is not None:
            g_chord[:, axis] += track @ moved / scale
    if config.continuity > 2:
        a_cp = higher_continuity_matrix(durations, config.continuity, basis.shape[0])
        half = w_eq.shape[0] // 2
        for axis in range(2):
            g_offset[:, axis] -= a_cp.T @ w_eq[axis * half : (axis + 1) * half]
    moving = np.flatnonzero(np.diff(basis.indptr) > 0)  # C rows -> control point rows
    n_rows = moving.shape[0]
    g_lo, g_hi = np.zeros((k, 2)), np.zeros((k, 2))
    active = at_lo | at_hi
    which = np.flatnonzero(active)
    for w, row in zip(w_act, which, strict=True):
        axis, cp_row = divmod(int(row), n_rows)
        cp_index = moving[cp_row]
        g_offset[cp_index, axis] -= w
        target = g_lo if at_lo[row] else g_hi
        target[cp_index // 6, axis] += w
    g_points = _waypoint_cotangent(durations, g_offset, waypoints.shape[0])
    return g_points + _chord_cotangent(g_chord), g_lo, g_hi


def _chord_cotangent(g_chord) -> np.ndarray:
    """Waypoint cotangents of the chord control points (`chord_control_points` transposed)."""
    g = g_chord.reshape(-1, DEGREE + 1, 2)
    frac = np.arange(DEGREE + 1)[None, :, None] / DEGREE
    grad = np.zeros((g.shape[0] + 1, 2))
    grad[:-1] += np.sum((1 - frac) * g, axis=1)
    grad[1:] += np.sum(frac * g, axis=1)
    return grad


def _waypoint_cotangent(durations, g_offset, n_points: int) -> np.ndarray:
    """offset[k, i] = sum over the two fixed positions of piece k of W_k[i, s] p: the
    transpose map from offset cotangents to waypoint cotangents."""
    k = durations.shape[0]
    weights = hermite_unit()[None] * durations[:, None, None] ** HERMITE_POWERS  # (K, 6, 6)
    g = g_offset.reshape(k, 6, 2)
    grad = np.zeros((n_points, 2))
    np.add.at(grad, np.arange(k), np.einsum("ki,kid->kd", weights[:, :, 0], g))
    np.add.at(grad, np.arange(k) + 1, np.einsum("ki,kid->kd", weights[:, :, 3], g))
    return grad


@functools.partial(jax.custom_vjp, nondiff_argnums=(4,))
def corridor_control_points(waypoints_world, durations, box_lo_world, box_hi_world, config):
    """Corridor QP solution as a differentiable JAX function (ProxQP via `pure_callback`).

    All joints are fixed waypoints (no splitting), rest-to-rest, the objective that of
    `build_hermite_qp` (chord tracking included, ``config.tracking_time_s``); the hermite
    form is solved with proxsuite directly. Gradients flow to the waypoints and the box
    bounds by implicit differentiation of the KKT conditions at the active set (exact where
    the active set is locally stable; durations get a zero cotangent). Failed solves give
    zero control points and zero gradients.

    Args:
      waypoints_world: (N+1, 2) float [m] (traced).
      durations: (N,) [s] (traced, not differentiated).
      box_lo_world: (N, 2) [m] per-segment boxes' lower corners (traced).
      box_hi_world: (N, 2) [m] their upper corners (traced).
      config: static `TrajectoryConfig` (continuity, tolerances).

    Returns:
      (control_points (N, 6, 2), status int32).
    """
    return _corridor_call(waypoints_world, durations, box_lo_world, box_hi_world, config)


def _corridor_call(waypoints, durations, box_lo, box_hi, config):
    dtype = jnp.result_type(waypoints)
    n = durations.shape[0]

    def host(*arrays):
        cp, status, _, _ = _corridor_forward(*(np.asarray(a, float) for a in arrays), config)
        return cp.astype(dtype), np.int32(status)

    shapes = (jax.ShapeDtypeStruct((n, 6, 2), dtype), jax.ShapeDtypeStruct((), jnp.int32))
    return jax.pure_callback(
        host, shapes, waypoints, durations, box_lo, box_hi, vmap_method="sequential"
    )


def _corridor_fwd(waypoints, durations, box_lo, box_hi, config):
    out = _corridor_call(waypoints, durations, box_lo, box_hi, config)
    return out, (waypoints, durations, box_lo, box_hi)


def _corridor_bwd(config, residuals, cotangents):
    waypoints, durations, box_lo, box_hi = residuals
    g_cp = cotangents[0]
    dtype = jnp.result_type(waypoints)

    def host(*arrays):
        grads = _corridor_backward(*(np.asarray(a, float) for a in arrays), config)
        return tuple(np.asarray(x, dtype=dtype) for x in grads)

    shapes = tuple(jax.ShapeDtypeStruct(x.shape, dtype) for x in (waypoints, box_lo, box_hi))
    g_w, g_lo, g_hi = jax.pure_callback(
        host, shapes, waypoints, durations, box_lo, box_hi, g_cp, vmap_method="sequential"
    )
    return g_w, jnp.zeros_like(durations), g_lo, g_hi


corridor_control_points.defvjp(_corridor_fwd, _corridor_bwd)
