"""What a tuner moves: some `DWAWeights` fields on a log scale between bounds.

Every tuner works on the unit box: a point u in [0, 1]^n is the weights

    w_i = exp(log(low_i) + u_i (log(high_i) - log(low_i)))

for the tuned fields, the base weights (the pipeline's defaults) for the others. The map is
positive, smooth and traced (a population of points vmaps), and the box is where random
search samples, where CMA-ES and TPE search, and where a gradient step is projected back to.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.local.weights import DWAWeights


@dataclasses.dataclass(frozen=True)
class ParameterSpace:
    """The tuned fields and their bounds (static: one compile per space).

    Attributes:
      names: tuned `DWAWeights` fields, in order (the unit box's axes).
      low, high: their bounds (0 < low < high).
      base: the value of every field of `DWAWeights` (the untuned ones stay at theirs), as
        ``(name, value)`` pairs.
    """

    names: tuple[str, ...]
    low: tuple[float, ...]
    high: tuple[float, ...]
    base: tuple[tuple[str, float], ...]

    def __post_init__(self):
        if not self.names:
            raise ValueError("a ParameterSpace needs at least one tuned field")
        for name, lo, hi in zip(self.names, self.low, self.high, strict=True):
            if name not in DWAWeights._fields:
                raise ValueError(f"{name!r} is not a DWAWeights field")
            if not (0 < lo < hi and math.isfinite(hi)):
                raise ValueError(f"bounds of {name!r} must satisfy 0 < low < high, got {lo, hi}")
        if len(set(self.names)) != len(self.names):
            raise ValueError("a field is tuned twice")

    @classmethod
    def make(cls, bounds: dict, base: DWAWeights) -> ParameterSpace:
        """The space of ``bounds`` (field -> (low, high)) around the weights ``base``."""
        names = tuple(bounds)
        pairs = tuple((k, float(v)) for k, v in base._asdict().items())
        low = tuple(float(bounds[k][0]) for k in names)
        return cls(names, low, tuple(float(bounds[k][1]) for k in names), pairs)

    @property
    def size(self) -> int:
        """The number of tuned fields."""
        return len(self.names)

    def base_unit(self) -> np.ndarray:
        """The point of the unit box of the base weights (where every tuner starts)."""
        return self.unit(DWAWeights(**dict(self.base)))

    def weights(self, unit, dtype=jnp.float64) -> DWAWeights:
        """The `DWAWeights` of a point ``unit`` (n,) of the unit box (traced; differentiable;
        clipped to the box)."""
        unit = jnp.clip(jnp.asarray(unit, dtype), 0.0, 1.0)
        log_low = jnp.log(jnp.asarray(self.low, dtype))
        log_high = jnp.log(jnp.asarray(self.high, dtype))
        tuned = jnp.exp(log_low + unit * (log_high - log_low))
        values = {k: jnp.asarray(v, dtype) for k, v in self.base}
        for index, name in enumerate(self.names):
            values[name] = tuned[index]
        return DWAWeights(**values)

    def population(self, units, dtype=jnp.float64) -> DWAWeights:
        """`weights` of points ``units`` (P, n): weights with a leading axis of P."""
        return jax.vmap(lambda u: self.weights(u, dtype))(jnp.asarray(units, dtype))

    def unit(self, weights: DWAWeights) -> np.ndarray:
        """The point of the unit box of ``weights``' tuned fields (clipped to the box)."""
        value = np.array([float(getattr(weights, k)) for k in self.names])
        low, high = np.log(self.low), np.log(self.high)
        return np.clip((np.log(np.maximum(value, 1e-300)) - low) / (high - low), 0.0, 1.0)
