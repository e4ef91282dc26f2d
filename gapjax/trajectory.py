"""Piecewise quintic minimum-jerk trajectories in the Bernstein basis (Eq 17-19).

A `Trajectory` holds, per segment k, six Bernstein control points ``c[k, i]`` (world metres)
and a duration ``T[k]``; on ``t in [t_k, t_k + T_k]`` with ``s = (t - t_k) / T_k``::

    p(t) = sum_i c[k, i] * C(5, i) s^i (1 - s)^(5 - i)          (Eq 17, Bernstein form)

The objective of Eq 19 is the exact integral of squared jerk, ``sum_k T_k^-5 c_k' Q c_k`` per
axis (`jerk_cost_matrix`). Two solvers:

* `min_jerk_banded`: waypoints fixed, continuity C0-C2 at the joints, rest-to-rest (or a given
  start velocity). Unknowns are the joint velocities and accelerations; the optimality
  conditions are block tridiagonal (2x2 blocks) and solved in O(N) by a block Thomas
  `lax.scan`. Jit-able, vmap-able and differentiable in waypoints and durations. Its solution
  is C4 at interior joints (the Euler-Lagrange condition of min-jerk), so asking for C3/C4
  continuity changes nothing here.
* `gapjax.trajectory_qp.fit_trajectory` (eager): the same objective as a sparse QP with
  corridor boxes, solved by ProxQP; `gapjax.trajectory_vjp.corridor_control_points`: that QP
  as a differentiable JAX function.

Evaluation (`evaluate`, `heading`, `curvature` of Eq 18) is jit-able at any times.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.status import Status

DEGREE = 5


# Trajectory outcomes are codes of the shared table: OK, INFEASIBLE, NOT_CONVERGED,
# CORRIDOR_FAILED.
TrajectoryStatus = Status


@dataclasses.dataclass(frozen=True)
class TrajectoryConfig:
    """Static settings of the trajectory stage (hashable; pass as a static argument).

    Attributes:
      v_max: cruise speed [m/s] of the trapezoidal time allocation.
      a_max: acceleration [m/s^2] of the trapezoidal time allocation.
      time_scale: factor applied to every allocated duration (> 1 = slower).
      allocation: "path" (one trapezoid along the whole polyline; the robot does not stop at
        waypoints) or "segment" (one rest-to-rest trapezoid per segment, the classic choice).
      continuity: highest derivative continuous at joints in the QP path (2..4).
      boundary: "rest" (zero velocity and acceleration at both ends) or "start_velocity"
        (given start velocity, zero start acceleration, rest at the goal).
      eps_abs: ProxQP absolute tolerance.
      max_iter: ProxQP iteration cap.
      corridor: use corridor boxes when `fit_trajectory` gets a grid.
      qp_form: "hermite" (joint velocities/accelerations as variables, `build_hermite_qp`)
        or "control_points" (all Bernstein control points, `build_qp`); same minimizer.
      qp_interface: `gapjax.qp.QPConfig.interface`: "proxsuite" (direct, two-sided rows
        native; measured faster on the hermite form) or "qpsolvers".
      qp_preconditioner: `gapjax.qp.QPConfig.preconditioner`.
      max_box_growth: growth rounds (cells per side) of each corridor box.
      samples_per_segment: dense samples per segment for clearance and curvature checks.
      curvature_min_speed: speeds below this fraction of ``v_max`` are left out of
        ``max_curvature`` (curvature blows up where a rest-to-rest trajectory starts/stops).
    """

    v_max: float = 1.0
    a_max: float = 1.0
    time_scale: float = 1.0
    allocation: str = "path"
    continuity: int = 2
    boundary: str = "rest"
    eps_abs: float = 1e-9
    max_iter: int = 1_000
    corridor: bool = True
    qp_form: str = "hermite"
    qp_interface: str = "proxsuite"
    qp_preconditioner: bool = False
    max_box_growth: int = 8
    samples_per_segment: int = 64
    curvature_min_speed: float = 0.05

    def __post_init__(self):
        for name in ("v_max", "a_max", "time_scale", "eps_abs"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"TrajectoryConfig.{name} must be positive, got {value}")
        if self.allocation not in ("path", "segment"):
            raise ValueError(f"allocation must be 'path' or 'segment', got {self.allocation!r}")
        if self.boundary not in ("rest", "start_velocity"):
            raise ValueError(f"boundary must be 'rest' or 'start_velocity', got {self.boundary!r}")
        if self.qp_form not in ("hermite", "control_points"):
            raise ValueError(f"qp_form must be 'hermite' or 'control_points', got {self.qp_form!r}")
        if self.continuity not in (2, 3, 4):
            raise ValueError(f"continuity must be 2, 3 or 4, got {self.continuity}")
        if self.max_box_growth < 0 or self.samples_per_segment < 2 or self.max_iter < 1:
            raise ValueError("max_box_growth >= 0, samples_per_segment >= 2, max_iter >= 1")


class Trajectory(NamedTuple):
    """A piecewise quintic (a pytree).

    Attributes:
      control_points: (N, 6, 2) Bernstein control points per segment, world metres (x, y).
      durations: (N,) segment durations [s], positive.
    """

    control_points: jax.Array
    durations: jax.Array


class TrajectoryResult(NamedTuple):
    """Eager outcome of `fit_trajectory`.

    Attributes:
      status: int `TrajectoryStatus`.
      trajectory: the fitted `Trajectory` (on failure: the corridor-free min-jerk fallback).
      min_clearance: min over dense samples of the distance field of the cell holding the
        sample (`gapjax.corridor.clearance_cells`) minus the robot
        radius [cells] (> 0 = collision-free); +inf without a grid.
      max_curvature: max |kappa| [1/m] over samples moving faster than the speed cut-off.
      max_speed: max speed [m/s] over the samples (the allocation uses ``v_max`` along the
        polyline; the smooth curve can exceed it, nothing bounds it in the QP).
      duration: total time [s].
      qp_time_s: solver wall time [s] (the banded solve when no QP was needed).
      message: human-readable status.
      box_lo_world, box_hi_world: (K, 2) corridor boxes [m] per piece (K = 0 without grid).
    """

    status: int
    trajectory: Trajectory
    min_clearance: float
    max_curvature: float
    max_speed: float
    duration: float
    qp_time_s: float
    message: str
    box_lo_world: np.ndarray
    box_hi_world: np.ndarray


# ----------------------------------------------------------------------------- Bernstein basis


def _frozen(array: np.ndarray) -> np.ndarray:
    """Marks a cached constant read-only."""
    array.setflags(write=False)
    return array


@functools.cache
def bernstein_to_monomial() -> np.ndarray:
    """(6, 6) matrix M with ``a = M @ c``: monomial coefficients a_i (of s^i) from control
    points c_k of the degree-5 Bernstein form."""
    m = np.zeros((DEGREE + 1, DEGREE + 1))
    for k in range(DEGREE + 1):
        for i in range(k, DEGREE + 1):
            m[i, k] = math.comb(DEGREE, k) * math.comb(DEGREE - k, i - k) * (-1.0) ** (i - k)
    return _frozen(m)


@functools.cache
def jerk_cost_matrix() -> np.ndarray:
    """(6, 6) PSD Q with ``int_0^1 |d^3 p / ds^3|^2 ds = c' Q c`` (one axis, unit duration).

    For duration T the cost of Eq 19 is ``c' Q c / T^5`` (jerk scales as T^-3, dt = T ds).
    """
    falling = np.array([i * (i - 1) * (i - 2) for i in range(DEGREE + 1)], dtype=float)
    q_mono = np.zeros((DEGREE + 1, DEGREE + 1))
    for i in range(3, DEGREE + 1):
        for j in range(3, DEGREE + 1):
            q_mono[i, j] = falling[i] * falling[j] / (i + j - 5)
    m = bernstein_to_monomial()
    return _frozen(m.T @ q_mono @ m)


def hermite_to_bernstein(duration) -> jax.Array:
    """(6, 6) matrix B(T): control points from (p0, v0, a0, p1, v1, a1) of one segment.

    ``c1 = p0 + T v0 / 5``, ``c2 = p0 + 2 T v0 / 5 + T^2 a0 / 20`` and the mirror at the end.
    """
    t = jnp.asarray(duration)
    one, zero = jnp.ones_like(t), jnp.zeros_like(t)
    rows = [
        [one, zero, zero, zero, zero, zero],
        [one, t / 5, zero, zero, zero, zero],
        [one, 2 * t / 5, t**2 / 20, zero, zero, zero],
        [zero, zero, zero, one, -2 * t / 5, t**2 / 20],
        [zero, zero, zero, one, -t / 5, zero],
        [zero, zero, zero, one, zero, zero],
    ]
    return jnp.stack([jnp.stack(r) for r in rows])


# ----------------------------------------------------------------------------- time allocation


def _safe_sqrt(x):
    positive = x > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, x, 1.0)), 0.0)


def _trapezoid_time(s, length, v_max, a_max):
    """Time to reach arc length ``s`` on a rest-to-rest trapezoid over ``length``."""
    ramp = jnp.minimum(v_max**2 / (2 * a_max), length / 2)
    v_peak = _safe_sqrt(2 * a_max * ramp)
    total = 2 * v_peak / a_max + (length - 2 * ramp) / jnp.maximum(v_peak, 1e-30)
    accel = _safe_sqrt(2 * s / a_max)
    decel = total - _safe_sqrt(2 * (length - s) / a_max)
    cruise = v_peak / a_max + (s - ramp) / jnp.maximum(v_peak, 1e-30)
    return jnp.where(s <= ramp, accel, jnp.where(s >= length - ramp, decel, cruise))


@functools.partial(jax.jit, static_argnums=1)
def allocate_times(waypoints_world, config: TrajectoryConfig) -> jax.Array:
    """Segment durations from a trapezoidal speed profile (v_max, a_max, time_scale).

    Args:
      waypoints_world: (N+1, 2) float waypoints [m], consecutive ones distinct (traced).
      config: static `TrajectoryConfig` (``allocation`` picks one profile along the path or
        one rest-to-rest profile per segment).

    Returns:
      (N,) durations [s]. Jit-able; differentiable in the waypoints.
    """
    waypoints_world = jnp.asarray(waypoints_world)
    chords = jnp.linalg.norm(jnp.diff(waypoints_world, axis=0), axis=-1)
    if config.allocation == "segment":
        durations = _trapezoid_time(chords, chords, config.v_max, config.a_max)
    else:
        arc = jnp.concatenate([jnp.zeros((1,), chords.dtype), jnp.cumsum(chords)])
        durations = jnp.diff(_trapezoid_time(arc, arc[-1], config.v_max, config.a_max))
    return durations * config.time_scale


# ----------------------------------------------------------------------------- banded solve


HERMITE_POWERS = np.array([0, 1, 2, 0, 1, 2])


@functools.cache
def hermite_unit() -> np.ndarray:
    """`hermite_to_bernstein` at T = 1, as a numpy constant."""
    unit = np.zeros((6, 6))
    unit[0, 0] = unit[1, 0] = unit[2, 0] = 1.0
    unit[3, 3] = unit[4, 3] = unit[5, 3] = 1.0
    unit[1, 1], unit[2, 1], unit[2, 2] = 0.2, 0.4, 0.05
    unit[4, 4], unit[3, 4], unit[3, 5] = -0.2, -0.4, 0.05
    return _frozen(unit)


@functools.cache
def _unit_hessian() -> np.ndarray:
    unit = hermite_unit()
    return _frozen(unit.T @ jerk_cost_matrix() @ unit)


def _hessian_block(durations, rows, cols):
    """Sub-block ``H(T)[rows][:, cols]`` (N, len(rows), len(cols)) of the segment cost in
    Hermite data (p0, v0, a0, p1, v1, a1).

    ``hermite_to_bernstein(T) = hermite_to_bernstein(1) @ diag(T^e)``, e = (0,1,2,0,1,2), so
    ``H(T)_ij = H(1)_ij T^(e_i + e_j - 5)``: elementwise, no small matrix products.
    """
    rows, cols = np.asarray(rows), np.asarray(cols)
    const = _unit_hessian()[np.ix_(rows, cols)]
    powers = 5 - HERMITE_POWERS[rows][:, None] - HERMITE_POWERS[cols][None, :]  # 1 .. 5
    inv = 1.0 / durations
    inv_pow = jnp.stack([inv**k for k in range(6)], axis=-1)  # (N, 6): T^0 .. T^-5
    return jnp.asarray(const, durations.dtype) * inv_pow[:, powers]


def _segment_hessians(durations):
    """(N, 6, 6) cost matrices of each segment in its Hermite data (p0, v0, a0, p1, v1, a1)."""
    return _hessian_block(durations, range(6), range(6))


def _joint_system(durations, waypoints, start_state, end_state):
    """Block-tridiagonal rows (D, L, U, r) per joint j = 0..N; boundary rows are identities.

    Row j is the optimality condition of the joint (velocity, acceleration) x_j: it couples
    the segment ending at j (its end block ``[4, 5]``) and the one starting at j (``[1, 2]``).
    """
    x0, x1 = (1, 2), (4, 5)
    pad = jnp.zeros((1, 2, 2), durations.dtype)
    padv = jnp.zeros((1, 2, 1), durations.dtype)

    def before(block):  # segment ending at joint j (none for j = 0)
        return jnp.concatenate([pad if block.shape[-1] == 2 else padv, block])

    def after(block):  # segment starting at joint j (none for j = N)
        return jnp.concatenate([block, pad if block.shape[-1] == 2 else padv])

    blk = functools.partial(_hessian_block, durations)
    diag = before(blk(x1, x1)) + after(blk(x0, x0))
    lower, upper = before(blk(x1, x0)), after(blk(x0, x1))
    p_prev = jnp.concatenate([waypoints[:1], waypoints[:-1]])
    p_next = jnp.concatenate([waypoints[1:], waypoints[-1:]])
    rhs = -(
        before(blk(x1, (0,))) * p_prev[:, None, :]
        + (before(blk(x1, (3,))) + after(blk(x0, (0,)))) * waypoints[:, None, :]
        + after(blk(x0, (3,))) * p_next[:, None, :]
    )
    eye = jnp.eye(2, dtype=durations.dtype)
    boundary = jnp.zeros(waypoints.shape[0], bool).at[0].set(True).at[-1].set(True)
    diag = jnp.where(boundary[:, None, None], eye, diag)
    lower = jnp.where(boundary[:, None, None], 0.0, lower)
    upper = jnp.where(boundary[:, None, None], 0.0, upper)
    rhs = rhs.at[0].set(start_state).at[-1].set(end_state)
    return diag, lower, upper, rhs


def _mm(a, b):
    """2x2 (or 2x2 @ 2xm) product written elementwise (fuses well under vmap)."""
    return a[..., :, 0, None] * b[..., None, 0, :] + a[..., :, 1, None] * b[..., None, 1, :]


def _inv2(m):
    """Inverse of a 2x2 matrix (closed form; the joint blocks are SPD or identities)."""
    a, b, c, d = m[..., 0, 0], m[..., 0, 1], m[..., 1, 0], m[..., 1, 1]
    inv = jnp.stack([jnp.stack([d, -b], -1), jnp.stack([-c, a], -1)], -2)
    return inv / (a * d - b * c)[..., None, None]


def block_thomas(diag, lower, upper, rhs):
    """Solves a block-tridiagonal system with 2x2 blocks in O(N) (two `lax.scan` passes).

    Args:
      diag, lower, upper: (J, 2, 2) blocks; row j reads
        ``lower[j] x[j-1] + diag[j] x[j] + upper[j] x[j+1] = rhs[j]`` (lower[0], upper[-1]
        unused).
      rhs: (J, 2, m) right-hand sides (m columns solved together).

    Returns:
      (J, 2, m) solution. Differentiable (reverse mode goes through the scans).
    """

    def forward(carry, row):
        c_prev, r_prev = carry
        d, low, up, r = row
        inv = _inv2(d - _mm(low, c_prev))
        c, rr = _mm(inv, up), _mm(inv, r - _mm(low, r_prev))
        return (c, rr), (c, rr)

    init = (jnp.zeros_like(diag[0]), jnp.zeros_like(rhs[0]))
    _, (c, rr) = jax.lax.scan(forward, init, (diag, lower, upper, rhs), unroll=4)

    def backward(x_next, row):
        c_j, r_j = row
        x = r_j - _mm(c_j, x_next)
        return x, x

    _, x = jax.lax.scan(backward, jnp.zeros_like(rhs[0]), (c, rr), reverse=True, unroll=4)
    return x


@jax.jit
def min_jerk_banded(waypoints_world, durations, start_velocity=None) -> Trajectory:
    """Minimum-jerk piecewise quintic through fixed waypoints (Eq 17, 19) in O(N).

    Rest-to-rest by default (zero velocity and acceleration at both ends); ``start_velocity``
    sets the start velocity instead (start acceleration zero, rest at the goal).

    Args:
      waypoints_world: (N+1, 2) float waypoints [m], N >= 1 (traced).
      durations: (N,) positive segment durations [s] (traced).
      start_velocity: optional (2,) start velocity [m/s] (traced).

    Returns:
      `Trajectory` with C0-C2 (in fact C4) continuity at interior joints. Jit-able, vmap-able,
      differentiable in all three arguments.
    """
    waypoints_world = jnp.asarray(waypoints_world)
    durations = jnp.asarray(durations, dtype=waypoints_world.dtype)
    dtype = waypoints_world.dtype
    v0 = jnp.zeros(2, dtype) if start_velocity is None else jnp.asarray(start_velocity, dtype)
    start_state = jnp.stack([v0, jnp.zeros(2, dtype)])
    rows = _joint_system(durations, waypoints_world, start_state, jnp.zeros((2, 2), dtype))
    joint = block_thomas(*rows)  # (N+1, 2 [v, a], 2 [x, y])
    hermite = jnp.concatenate(
        [waypoints_world[:-1, None], joint[:-1], waypoints_world[1:, None], joint[1:]], axis=1
    )  # (N, 6, 2)
    scale = durations[:, None] ** jnp.asarray(HERMITE_POWERS, dtype)  # (N, 6)
    unit = jnp.asarray(hermite_unit(), dtype)
    return Trajectory(jnp.einsum("ij,njd->nid", unit, hermite * scale[..., None]), durations)


@jax.jit
def jerk_cost(traj: Trajectory) -> jax.Array:
    """Exact integral of squared jerk over the whole trajectory, both axes (Eq 19)."""
    q = jnp.asarray(jerk_cost_matrix(), dtype=traj.control_points.dtype)
    per_segment = jnp.einsum("nid,ij,njd->n", traj.control_points, q, traj.control_points)
    return jnp.sum(per_segment / traj.durations**5)


# ----------------------------------------------------------------------------- evaluation


def _locate(traj: Trajectory, t):
    """Segment index and local parameter s in [0, 1] of times ``t`` (clamped to the span)."""
    starts = jnp.concatenate([jnp.zeros((1,), traj.durations.dtype), jnp.cumsum(traj.durations)])
    t = jnp.clip(t, 0.0, starts[-1])
    k = jnp.clip(jnp.searchsorted(starts, t, side="right") - 1, 0, traj.durations.shape[0] - 1)
    s = jnp.clip((t - starts[k]) / traj.durations[k], 0.0, 1.0)
    return k, s


def _derivatives(traj: Trajectory, t, orders: int):
    """[p, p', p'', ...] (``orders`` arrays of shape t.shape + (2,)) at times ``t``."""
    t = jnp.asarray(t, dtype=traj.durations.dtype)
    k, s = _locate(traj, t)
    mono = jnp.asarray(bernstein_to_monomial(), t.dtype)
    coeffs = jnp.einsum("ij,...jd->...id", mono, traj.control_points[k])  # (..., 6, 2)
    powers = jnp.arange(DEGREE + 1)
    out = []
    for d in range(orders):
        factor = jnp.asarray([math.perm(i, d) for i in range(DEGREE + 1)], t.dtype)
        s_pow = jnp.where(powers >= d, s[..., None] ** jnp.maximum(powers - d, 0), 0.0)
        value = jnp.einsum("...i,...id->...d", factor * s_pow, coeffs)
        out.append(value / traj.durations[k][..., None] ** d)
    return out


@jax.jit
def evaluate(traj: Trajectory, t):
    """Position, velocity and acceleration at times ``t`` (any shape; clamped to the span).

    Args:
      traj: `Trajectory` (traced).
      t: times [s] of any shape (traced).

    Returns:
      (pos, vel, acc), each ``t.shape + (2,)`` in m, m/s, m/s^2. Jit-able.
    """
    pos, vel, acc = _derivatives(traj, t, 3)
    return pos, vel, acc


@functools.partial(jax.jit, static_argnames="eps")
def heading(traj: Trajectory, t, eps: float = 1e-9):
    """Direction of motion [rad] at ``t``: the velocity angle, or the acceleration / jerk
    angle where the speed is below ``eps`` (rest-to-rest ends start along the jerk)."""
    _, vel, acc, jerk = _derivatives(traj, t, 4)
    speed = jnp.linalg.norm(vel, axis=-1, keepdims=True)
    accel = jnp.linalg.norm(acc, axis=-1, keepdims=True)
    tangent = jnp.where(speed > eps, vel, jnp.where(accel > eps, acc, jerk))
    return jnp.arctan2(tangent[..., 1], tangent[..., 0])


@functools.partial(jax.jit, static_argnames=("signed", "eps"))
def curvature(traj: Trajectory, t, signed: bool = False, eps: float = 1e-12):
    """Curvature (Eq 18) ``kappa = |x'y'' - y'x''| / (x'^2 + y'^2)^(3/2)`` [1/m] at ``t``.

    Args:
      traj: `Trajectory` (traced).
      t: times [s], any shape (traced).
      signed: static; keep the sign (left turn > 0).
      eps: speeds below this give 0 instead of 0/0.
    """
    _, vel, acc = _derivatives(traj, t, 3)
    cross = vel[..., 0] * acc[..., 1] - vel[..., 1] * acc[..., 0]
    speed = jnp.linalg.norm(vel, axis=-1)
    kappa = jnp.where(speed > eps, cross / jnp.maximum(speed, eps) ** 3, 0.0)
    return kappa if signed else jnp.abs(kappa)


@jax.jit
def evaluate_segments(traj: Trajectory, s) -> jax.Array:
    """Positions (N, S, 2) of every segment at local parameters ``s`` (S,) in [0, 1]."""
    s = jnp.asarray(s, dtype=traj.control_points.dtype)
    basis = jnp.stack(
        [math.comb(DEGREE, i) * s**i * (1 - s) ** (DEGREE - i) for i in range(DEGREE + 1)], -1
    )
    return jnp.einsum("si,nid->nsd", basis, traj.control_points)


def sample_times(traj: Trajectory, per_segment: int) -> jax.Array:
    """(N * per_segment,) times, ``per_segment`` evenly spaced per segment incl. both ends."""
    starts = jnp.concatenate([jnp.zeros((1,), traj.durations.dtype), jnp.cumsum(traj.durations)])
    frac = jnp.linspace(0.0, 1.0, per_segment, dtype=traj.durations.dtype)
    times = starts[:-1, None] + traj.durations[:, None] * frac[None, :]
    return times.reshape(-1)


def duration(traj: Trajectory) -> jax.Array:
    """Total time [s]."""
    return jnp.sum(traj.durations)
