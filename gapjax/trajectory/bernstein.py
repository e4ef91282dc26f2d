"""The degree-5 Bernstein basis of the piecewise quintic (Eq 17) and its jerk cost (Eq 19).

A `Trajectory` holds, per segment k, six Bernstein control points ``c[k, i]`` (world metres)
and a duration ``T[k]``; on ``t in [t_k, t_k + T_k]`` with ``s = (t - t_k) / T_k``::

    p(t) = sum_i c[k, i] * C(5, i) s^i (1 - s)^(5 - i)          (Eq 17, Bernstein form)

The objective of Eq 19 is the exact integral of squared jerk, ``sum_k T_k^-5 c_k' Q c_k`` per
axis (`jerk_cost_matrix`); the integral of a squared quintic is ``T_k d_k' G d_k``
(`gram_matrix`). The Hermite data of a segment, (p0, v0, a0, p1, v1, a1), map to
its control points linearly (`hermite_to_bernstein`).
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.trajectory.config import Trajectory

DEGREE = 5
HERMITE_POWERS = np.array([0, 1, 2, 0, 1, 2])  # power of T scaling each Hermite datum


def frozen(array: np.ndarray) -> np.ndarray:
    """Marks a cached constant read-only."""
    array.setflags(write=False)
    return array


def basis(s, xp=np):
    """(S, 6) the degree-5 Bernstein basis at local parameters ``s`` (S,) in [0, 1], in the
    array module ``xp`` (numpy, or jax.numpy inside a trace)."""
    s = xp.asarray(s)
    terms = [math.comb(DEGREE, i) * s**i * (1 - s) ** (DEGREE - i) for i in range(DEGREE + 1)]
    return xp.stack(terms, -1)


@functools.cache
def hermite_unit() -> np.ndarray:
    """`hermite_to_bernstein` at T = 1, as a numpy constant."""
    unit = np.zeros((6, 6))
    unit[0, 0] = unit[1, 0] = unit[2, 0] = 1.0
    unit[3, 3] = unit[4, 3] = unit[5, 3] = 1.0
    unit[1, 1], unit[2, 1], unit[2, 2] = 0.2, 0.4, 0.05
    unit[4, 4], unit[3, 4], unit[3, 5] = -0.2, -0.4, 0.05
    return frozen(unit)


@functools.cache
def bernstein_to_monomial() -> np.ndarray:
    """(6, 6) matrix M with ``a = M @ c``: monomial coefficients a_i (of s^i) from control
    points c_k of the degree-5 Bernstein form."""
    m = np.zeros((DEGREE + 1, DEGREE + 1))
    for k in range(DEGREE + 1):
        for i in range(k, DEGREE + 1):
            m[i, k] = math.comb(DEGREE, k) * math.comb(DEGREE - k, i - k) * (-1.0) ** (i - k)
    return frozen(m)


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
    return frozen(m.T @ q_mono @ m)


@functools.cache
def gram_matrix() -> np.ndarray:
    """(6, 6) PSD G with ``int_0^1 p(s)^2 ds = c' G c`` for ``p = sum_i c_i b_i`` (one axis):
    ``G_ij = C(5, i) C(5, j) / (11 C(10, i + j))``."""
    i = np.arange(DEGREE + 1)
    comb = np.array([math.comb(DEGREE, k) for k in i], dtype=float)
    pair = np.array([[math.comb(2 * DEGREE, a + b) for b in i] for a in i], dtype=float)
    return frozen(np.outer(comb, comb) / ((2 * DEGREE + 1) * pair))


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


@functools.cache
def jerk_gram_matrix() -> np.ndarray:
    """(3, 3) PSD Gram matrix of the degree-2 Bernstein basis, the basis of the jerk:
    ``d^3 p / ds^3 = 60 sum_i (third difference of c)_i b_{i,2}(s)``."""
    i = np.arange(3)
    comb = np.array([math.comb(2, k) for k in i], dtype=float)
    pair = np.array([[math.comb(4, a + b) for b in i] for a in i], dtype=float)
    return frozen(np.outer(comb, comb) / (5 * pair))


@jax.jit
def jerk_cost(traj: Trajectory) -> jax.Array:
    """Exact integral of squared jerk over the whole trajectory, both axes (Eq 19).

    Computed from the control points' third differences (the jerk's own Bernstein
    coefficients, ``3600 T^-5 d' G2 d`` per segment and axis): the same value as
    ``c' Q c / T^5`` (`jerk_cost_matrix`), but free of the cancellation that quadratic form
    suffers in float32 at world coordinates of metres, so it stays >= 0 in any precision.
    """
    c = traj.control_points
    third = c[:, 3:] - 3 * c[:, 2:-1] + 3 * c[:, 1:-2] - c[:, :-3]  # (N, 3, 2)
    gram = jnp.asarray(jerk_gram_matrix(), dtype=c.dtype)
    per_segment = jnp.einsum("nid,ij,njd->n", third, gram, third)
    return jnp.sum(3600.0 * per_segment / traj.durations**5)
