"""atan2 from arithmetic XLA:CPU vectorizes.

XLA:CPU lowers ``jnp.arctan2`` to a scalar library call per element: 0.25-0.5 ms for 10,000
float32 values on this project's machines, a sixth of a whole DWA step
(``docs/decisions.md``). `atan2` computes the same angle from additions, multiplications, one
division and selects:

1. reduce to the first octant: t = min(|x|, |y|) / max(|x|, |y|) in [0, 1];
2. above tan(pi / 8), use atan(t) = pi / 4 + atan((t - 1) / (t + 1)), so that the argument s
   has |s| <= tan(pi / 8);
3. atan(s) from its Taylor series s - s^3 / 3 + s^5 / 5 - ..., cut where the next term falls
   below an eighth of the dtype's machine epsilon (9 terms in float32, 20 in float64);
4. undo the reductions by the signs and order of |x| and |y|.

Measured against numpy's long double ``arctan2``: within 2.2 machine epsilons (absolute) in
float32 and float64 (`tests/test_core_angles.py`).
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

TAN_PI_8 = math.tan(math.pi / 8)


@functools.cache
def series_terms(dtype) -> int:
    """How many Taylor terms of atan(s), |s| <= tan(pi / 8), ``dtype`` needs."""
    eps, z = float(np.finfo(dtype).eps), TAN_PI_8**2
    terms = 1
    while z**terms / (2 * terms + 1) > eps / 8:
        terms += 1
    return terms


def _atan_small(s: jax.Array) -> jax.Array:
    """atan(s) for |s| <= tan(pi / 8) (Horner form of the cut series)."""
    z = s * s
    tail = jnp.zeros_like(z)
    for k in reversed(range(1, series_terms(s.dtype))):
        tail = tail * z + (-1) ** k / (2 * k + 1)
    return s + s * z * tail


def atan2(y, x) -> jax.Array:
    """The angle [rad] of the point (x, y), in [-pi, pi], as ``jnp.arctan2``: atan2(0, x) is
    +-0 for x >= +0 and +-pi for x <= -0 (the signs of the zeros count).
    Differentiable away from the origin."""
    y, x = jnp.asarray(y), jnp.asarray(x)
    dtype = jnp.result_type(y, x, float)
    y, x = y.astype(dtype), x.astype(dtype)
    ax, ay = jnp.abs(x), jnp.abs(y)
    big, small = jnp.maximum(ax, ay), jnp.minimum(ax, ay)
    t = small / jnp.where(big > 0, big, 1.0)  # in [0, 1]
    far = t > TAN_PI_8
    angle = _atan_small(jnp.where(far, (t - 1.0) / (t + 1.0), t))
    angle = jnp.where(far, angle + math.pi / 4, angle)
    angle = jnp.where(ay > ax, math.pi / 2 - angle, angle)
    angle = jnp.where(jnp.signbit(x), math.pi - angle, angle)
    return jnp.where(jnp.signbit(y), -angle, angle)
