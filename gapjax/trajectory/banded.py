"""Minimum-jerk quintics through fixed waypoints in O(N): a block-tridiagonal solve.

`min_jerk_banded`: waypoints fixed, continuity C0-C2 at the joints, rest-to-rest (or a given
start velocity). Unknowns are the joint velocities and accelerations; the optimality
conditions are block tridiagonal (2x2 blocks) and solved by a block Thomas `lax.scan`.
Jit-able, vmap-able and differentiable in waypoints and durations. Its solution is C4 at
interior joints (the Euler-Lagrange condition of min-jerk), so asking for C3/C4 continuity
changes nothing here. The corridor-constrained version is the QP of `gapjax.trajectory.fit`.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.trajectory.bernstein import HERMITE_POWERS, frozen, hermite_unit, jerk_cost_matrix
from gapjax.trajectory.config import Trajectory


@functools.cache
def _unit_hessian() -> np.ndarray:
    unit = hermite_unit()
    return frozen(unit.T @ jerk_cost_matrix() @ unit)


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


def joint_system(durations, waypoints, start_state, end_state):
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
      diag: (J, 2, 2) blocks on the diagonal; row j reads
        ``lower[j] x[j-1] + diag[j] x[j] + upper[j] x[j+1] = rhs[j]``.
      lower: (J, 2, 2) blocks left of the diagonal (lower[0] unused).
      upper: (J, 2, 2) blocks right of the diagonal (upper[-1] unused).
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
    rows = joint_system(durations, waypoints_world, start_state, jnp.zeros((2, 2), dtype))
    joint = block_thomas(*rows)  # (N+1, 2 [v, a], 2 [x, y])
    hermite = jnp.concatenate(
        [waypoints_world[:-1, None], joint[:-1], waypoints_world[1:, None], joint[1:]], axis=1
    )  # (N, 6, 2)
    scale = durations[:, None] ** jnp.asarray(HERMITE_POWERS, dtype)  # (N, 6)
    unit = jnp.asarray(hermite_unit(), dtype)
    return Trajectory(jnp.einsum("ij,njd->nid", unit, hermite * scale[..., None]), durations)
