"""Traced, tunable weights of the local half (DWA, Eq 7-11).

Every leaf is a float array with an explicit dtype (a weakly typed leaf retraces after the
first optax step), so that a sweep or a gradient step over weights never recompiles. Check
them eagerly with `gapjax.core.validate.validate_weights`.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


def _leaf(value, dtype=jnp.float32) -> jax.Array:
    return jnp.asarray(value, dtype=dtype)


WALL_WEIGHT = 0.5  # the gap pipeline's near-wall penalty weight (docs/decisions.md)
VELOCITY_WEIGHT = 1.0  # the gap pipeline's speed weight (docs/decisions.md, dense clutter)
GAP_WEIGHT = 0.25  # the gap pipeline's gap-angle weight, eta (docs/decisions.md)


class DWAWeights(NamedTuple):
    """Evaluation weights of Eq 10, G(v, w) = a*heading + b*dist + c*vel + e*gap, plus the
    near-wall penalty; one weight per critic of `gapjax.local.critics`, named as the critic.

    Attributes:
      heading: a, weight of the heading-to-sub-goal term.
      clearance: b, weight of the obstacle-distance term.
      velocity: c, weight of the forward-speed term.
      gap: e (the paper's eta), weight of the gap-angle term (Eq 11); 0 = classical DWA.
      wall: weight of the near-wall penalty (`gapjax.local.critics.wall`); 0 = none.
      gap_width: m1 of the gap utility U = m1*d_gap + m2*(pi - delta_n) (Eq 8-9).
      gap_angle: m2 of the gap utility.

    The soft (differentiable) choice's temperatures are not weights: `Temperatures`.
    """

    heading: jax.Array
    clearance: jax.Array
    velocity: jax.Array
    gap: jax.Array
    wall: jax.Array
    gap_width: jax.Array
    gap_angle: jax.Array

    @classmethod
    def classical(cls, dtype=jnp.float32) -> DWAWeights:
        """Fox et al. 1997 style weights, no gap term, no near-wall penalty (the conventional
        baseline)."""
        return cls(*(_leaf(v, dtype) for v in (1.0, 0.5, 0.3, 0.0, 0.0, 1.0, 1.0)))

    @classmethod
    def pythonrobotics(cls, dtype=jnp.float32) -> DWAWeights:
        """The gains of PythonRobotics' ``dynamic_window_approach.py`` for the conventional
        scorer (``DWAConfig(scorer="pythonrobotics")``): to-goal 0.15 (``heading``), speed 1.0
        (``velocity``), obstacle 1.0 (``clearance``); no gap term."""
        return cls(*(_leaf(v, dtype) for v in (0.15, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0)))

    @classmethod
    def paper(cls, dtype=jnp.float32) -> DWAWeights:
        """The gap pipeline's weights: the classical ones with the speed weighed
        `VELOCITY_WEIGHT` (1.0, not 0.3: chosen in dense clutter), plus the gap-angle term
        weighed `GAP_WEIGHT` (0.25) and the near-wall penalty (`WALL_WEIGHT`)."""
        return cls.classical(dtype)._replace(
            velocity=_leaf(VELOCITY_WEIGHT, dtype),
            gap=_leaf(GAP_WEIGHT, dtype),
            wall=_leaf(WALL_WEIGHT, dtype),
        )


TEMPERATURE_FLOOR = 1e-6  # the smallest temperature a soft choice divides by


class Temperatures(NamedTuple):
    """Softmax temperatures of the soft (differentiable) DWA step (`gapjax.local.soft_command`),
    kept apart from the weights so that no tuner moves them by accident; traced (a schedule
    does not recompile). Each is used as max(value, `TEMPERATURE_FLOOR`).

    Attributes:
      choice: of softmax(score / choice) over the admissible samples (scores are sums of
        weighted terms in [0, 1]).
      gap: of softmax(U / gap) over the seen gap regions (utilities U of Eq 8, in [0, m1 +
        m2 pi]).
    """

    choice: jax.Array
    gap: jax.Array

    @classmethod
    def default(cls, dtype=jnp.float32) -> Temperatures:
        """0.05 for both."""
        return cls(_leaf(0.05, dtype), _leaf(0.05, dtype))


def floored(temperature) -> jax.Array:
    """``temperature`` clamped to at least `TEMPERATURE_FLOOR` (finite softmax logits)."""
    return jnp.maximum(temperature, TEMPERATURE_FLOOR)
