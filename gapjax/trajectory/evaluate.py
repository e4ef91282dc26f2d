"""Evaluation of piecewise quintics at any times: position, velocity, heading, curvature
(Eq 18). All jit-able."""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp

from gapjax.core import programs
from gapjax.trajectory.bernstein import DEGREE, basis, bernstein_to_monomial
from gapjax.trajectory.config import Trajectory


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


@programs.jit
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
    return jnp.einsum("si,nid->nsd", basis(s, jnp), traj.control_points)


@programs.jit(static_argnames="per_segment")
def sample_times(traj: Trajectory, per_segment: int) -> jax.Array:
    """(N * per_segment,) times, ``per_segment`` evenly spaced per segment incl. both ends."""
    starts = jnp.concatenate([jnp.zeros((1,), traj.durations.dtype), jnp.cumsum(traj.durations)])
    frac = jnp.linspace(0.0, 1.0, per_segment, dtype=traj.durations.dtype)
    times = starts[:-1, None] + traj.durations[:, None] * frac[None, :]
    return times.reshape(-1)


def duration(traj: Trajectory) -> jax.Array:
    """Total time [s]."""
    return jnp.sum(traj.durations)
