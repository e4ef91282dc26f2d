"""gapjax.core.angles.atan2 against numpy's long double arctan2."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gapjax.core.angles import atan2, series_terms


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_atan2_within_a_few_epsilons_of_numpy(dtype):
    rng = np.random.default_rng(0)
    n = 100_000
    scale = rng.choice([1e-6, 1e-2, 1.0, 1e3], n)
    y = (rng.standard_normal(n) * scale).astype(dtype)
    x = (rng.standard_normal(n) * rng.permutation(scale)).astype(dtype)
    y[:5], x[5:10] = 0.0, 0.0  # the axes
    got = np.asarray(jax.jit(atan2)(jnp.asarray(y), jnp.asarray(x)))
    assert got.dtype == dtype
    ref = np.arctan2(y.astype(np.longdouble), x.astype(np.longdouble))
    assert np.max(np.abs(got - ref)) <= 3 * np.finfo(dtype).eps


def test_atan2_signed_zeros_and_axes_as_numpy():
    y = np.array([0.0, -0.0, 0.0, -0.0, 1.0, -1.0, 0.0, 2.0, 0.0])
    x = np.array([1.0, 1.0, -1.0, -1.0, 0.0, 0.0, 0.0, 2.0, -0.0])
    np.testing.assert_array_equal(np.asarray(atan2(y, x)), np.arctan2(y, x))


def test_atan2_gradient_matches_the_exact_one():
    y, x = jnp.float64(0.3), jnp.float64(-1.7)
    gy, gx = jax.grad(atan2, argnums=(0, 1))(y, x)
    r2 = float(x * x + y * y)
    assert float(gy) == pytest.approx(float(x) / r2, rel=1e-12)
    assert float(gx) == pytest.approx(-float(y) / r2, rel=1e-12)


def test_series_is_longer_in_float64():
    assert series_terms(np.float32) < series_terms(np.float64) <= 24
