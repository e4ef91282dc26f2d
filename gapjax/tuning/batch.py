"""Scenario batches for tuning, and the two compiled calls every tuner uses.

`evaluate` runs a population of weight sets (points of a `ParameterSpace`) on a batch of
scenarios with the hard (deployed) planner: P x B episodes in one compiled call (a vmap
over the population of `gapjax.episode.run_episodes`). `window_gradient` is the gradient
tuner's estimate: it runs the batch's hard episodes at the current point, starts ``windows``
soft windows of ``window_steps`` steps from states of each hard rollout (spread over the
steps it ran, the last ending where it ended), and differentiates the mean window loss
(`gapjax.tuning.loss`) with respect to the point.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.episode import (
    EpisodeConfig,
    Metrics,
    advance_window,
    run_episode_states,
    run_episodes,
    stack_episodes,
)
from gapjax.local.weights import Temperatures
from gapjax.tuning.loss import LossWeights, weighted_loss, window_terms
from gapjax.tuning.space import ParameterSpace

FAILURE_WEIGHT = 1.0  # the hard objective: failure rate + TIME_WEIGHT x mean time fraction
TIME_WEIGHT = 0.1


class TuningBatch(NamedTuple):
    """Prepared scenarios stacked for vmap (`gapjax.episode.stack_episodes`).

    Attributes:
      worlds, references: stacked `LocalWorld` and `Reference` (leading axis B).
      config: their one `EpisodeConfig` (static).
    """

    worlds: object
    references: object
    config: EpisodeConfig

    @property
    def size(self) -> int:
        """The number of scenarios B."""
        return int(self.references.status.shape[0])

    def take(self, indices) -> TuningBatch:
        """The scenarios at ``indices`` (a minibatch)."""
        index = jnp.asarray(indices)
        pick = jax.tree.map(lambda x: x[index], (self.worlds, self.references))
        return TuningBatch(*pick, self.config)


def make_batch(prepared) -> TuningBatch:
    """The `TuningBatch` of ``prepared`` episodes (`gapjax.episode.Prepared`, one config)."""
    prepared = list(prepared)
    configs = {p.config for p in prepared}
    if len(configs) != 1:
        raise ValueError("a tuning batch needs episodes of one EpisodeConfig (one robot)")
    worlds, references = stack_episodes(prepared)
    return TuningBatch(worlds, references, prepared[0].config)


class WindowSettings(NamedTuple):
    """How `window_gradient` cuts the hard rollouts (static).

    Attributes:
      window_steps: K, steps of each soft window.
      windows: J, windows per episode, started at steps floor(j max(n - K, 0) / J)
        (j = 1..J) of the n steps its hard rollout ran: the last ends where the rollout
        ended (an arrival, a collision, a stall), so that its outcome is in a window.
    """

    window_steps: int
    windows: int = 1


def hard_objective(metrics: Metrics, config: EpisodeConfig) -> jax.Array:
    """Per weight set (a leading population axis, then scenarios): the failure rate plus
    `TIME_WEIGHT` times the mean time fraction (motion time over the step budget's duration
    for an arrival, 1 for a failure). Lower is better; success comes first."""
    success = metrics.success.astype(metrics.motion_time_s.dtype)
    fraction = jnp.where(metrics.success, metrics.motion_time_s / config.duration_s, 1.0)
    return FAILURE_WEIGHT * (1.0 - success.mean(-1)) + TIME_WEIGHT * fraction.mean(-1)


def evaluate(space: ParameterSpace, units, batch: TuningBatch) -> Metrics:
    """`Metrics` (P, B) of the hard planner for the points ``units`` (P, n) on ``batch``."""
    return _evaluate(space, jnp.asarray(units), batch.worlds, batch.references, batch.config)


@functools.partial(jax.jit, static_argnames=("space", "config"))
def _evaluate(space, units, worlds, references, config) -> Metrics:
    population = space.population(units, references.path_xy.dtype)
    run = lambda w: run_episodes(worlds, references, config, w)  # noqa: E731
    return jax.vmap(run)(population).metrics


def _starts(steps, settings: WindowSettings):
    """(J,) start steps of the windows of an episode whose hard rollout ran ``steps``: spread
    evenly, the last ending where the rollout ended (its arrival, collision or stall)."""
    j = jnp.arange(1, settings.windows + 1)
    room = jnp.maximum(steps - settings.window_steps, 0)
    return jnp.floor(j * room / settings.windows).astype(jnp.int32)


class Estimate(NamedTuple):
    """One gradient estimate: the mean window loss, its gradient (n,) w.r.t. the point, the
    hard rollouts' metrics (B,) and the soft steps simulated (the windows' steps that ran)."""

    loss: jax.Array
    gradient: jax.Array
    metrics: Metrics
    soft_steps: jax.Array


def hard_starts(space: ParameterSpace, unit, batch: TuningBatch, settings: WindowSettings):
    """(the hard rollouts' `Metrics` (B,), the carries (B, J) the windows start from) at the
    point ``unit`` (n,): the batch's episodes run with the deployed (hard) planner."""
    args = (batch.worlds, batch.references, batch.config, settings)
    return _hard_starts(space, jnp.asarray(unit), *args)


@functools.partial(jax.jit, static_argnames=("space", "config", "settings"))
def _hard_starts(space, unit, worlds, references, config, settings):
    deployed = space.weights(unit, references.path_xy.dtype)
    run = lambda w, r: run_episode_states(w, r, config, deployed)  # noqa: E731
    episodes, states = jax.vmap(run)(worlds, references)
    starts = jax.vmap(lambda n: _starts(n, settings))(episodes.metrics.steps)
    carries = jax.vmap(lambda s, k: jax.tree.map(lambda x: x[k], s))(states, starts)
    return episodes.metrics, carries


def _window(space, temperatures, loss_weights, config, settings: WindowSettings):
    """``window(point, world, reference, carry) -> (loss, steps that ran)``: one soft window
    of ``settings.window_steps`` steps from ``carry`` at the weights of ``point``."""
    steps = settings.window_steps

    def window(point, world, reference, carry):
        weights = space.weights(point, reference.path_xy.dtype)
        _, trace = advance_window(world, reference, carry, config, weights, temperatures, steps)
        terms = window_terms(trace, carry.robot.xy, carry.progress_m, reference, config)
        return weighted_loss(terms, loss_weights), jnp.sum(trace.active)

    return window


def window_loss(
    space: ParameterSpace,
    unit,
    batch: TuningBatch,
    carries,
    settings: WindowSettings,
    temperatures: Temperatures,
    loss_weights: LossWeights,
):
    """(mean window loss, its gradient (n,) w.r.t. ``unit``, soft steps that ran) of the
    soft windows started from ``carries`` (B, J) (`hard_starts`). ``temperatures`` and
    ``loss_weights`` are traced (a schedule does not recompile)."""
    args = (batch.worlds, batch.references, carries, temperatures, loss_weights)
    return _window_loss(space, jnp.asarray(unit), *args, batch.config, settings)


@functools.partial(jax.jit, static_argnames=("space", "config", "settings"))
def _window_loss(
    space, unit, worlds, references, carries, temperatures, loss_weights, config, settings
):
    window = _window(space, temperatures, loss_weights, config, settings)

    def mean_loss(point):
        per_episode = jax.vmap(window, in_axes=(None, None, None, 0))
        losses, ran = jax.vmap(per_episode, in_axes=(None, 0, 0, 0))(
            point, worlds, references, carries
        )
        return jnp.mean(losses), jnp.sum(ran)

    (loss, ran), gradient = jax.value_and_grad(mean_loss, has_aux=True)(unit)
    return loss, gradient, ran


def mixed_window_loss(
    space: ParameterSpace,
    unit,
    batch: TuningBatch,
    carries,
    settings: WindowSettings,
    temperatures: Temperatures,
    loss_weights: LossWeights,
    sigma,
    key,
):
    """`window_loss` with the gradient a mix of first- and zeroth-order estimates (Suh et
    al. 2022): per window, the first-order gradient (forward mode, n tangents) and an
    antithetic Gaussian-smoothing estimate (L(u + sigma e) - L(u - sigma e)) e / (2 sigma)
    with e ~ N(0, I) drawn from ``key``; the two means are mixed as alpha g1 + (1 - alpha)
    g0 with alpha = s0 / (s0 + s1), s the estimates' sample variances (the noisier one weighs
    less). Returns (loss, gradient, soft steps that ran, alpha)."""
    args = (batch.worlds, batch.references, carries, temperatures, loss_weights)
    extra = (jnp.asarray(sigma), key)
    return _mixed_window_loss(space, jnp.asarray(unit), *args, *extra, batch.config, settings)


@functools.partial(jax.jit, static_argnames=("space", "config", "settings"))
def _mixed_window_loss(
    space,
    unit,
    worlds,
    references,
    carries,
    temperatures,
    loss_weights,
    sigma,
    key,
    config,
    settings,
):
    window = _window(space, temperatures, loss_weights, config, settings)

    def each(fn):  # over the windows (J) of each episode (B)
        per_episode = jax.vmap(fn, in_axes=(0, None, None, 0))
        return jax.vmap(per_episode, in_axes=(0, 0, 0, 0))

    shape = carries.step.shape  # (B, J)
    points = jnp.broadcast_to(unit, (*shape, unit.shape[0]))
    losses, ran = each(window)(points, worlds, references, carries)
    first = each(jax.jacfwd(lambda u, w, r, c: window(u, w, r, c)[0]))(
        points, worlds, references, carries
    )
    noise = jax.random.normal(key, points.shape, references.path_xy.dtype)
    up, _ = each(window)(points + sigma * noise, worlds, references, carries)
    down, _ = each(window)(points - sigma * noise, worlds, references, carries)
    zeroth = ((up - down) / (2 * sigma))[..., None] * noise
    first, zeroth = first.reshape(-1, unit.shape[0]), zeroth.reshape(-1, unit.shape[0])

    def spread(samples):
        return jnp.sum(jnp.var(samples, axis=0))

    s1, s0 = spread(first), spread(zeroth)
    alpha = jnp.where(s0 + s1 > 0, s0 / jnp.where(s0 + s1 > 0, s0 + s1, 1.0), 1.0)
    alpha = jnp.where(jnp.isfinite(s1), alpha, 0.0)  # an exploding first order: none of it
    first_mean = jnp.nan_to_num(first.mean(0), posinf=0.0, neginf=0.0)
    gradient = alpha * first_mean + (1 - alpha) * zeroth.mean(0)
    return losses.mean(), gradient, jnp.sum(ran), alpha


def window_gradient(
    space: ParameterSpace,
    unit,
    batch: TuningBatch,
    settings: WindowSettings,
    temperatures: Temperatures,
    loss_weights: LossWeights,
) -> Estimate:
    """The gradient tuner's `Estimate` at the point ``unit`` (n,) (module docstring):
    `hard_starts`, then `window_loss` from them."""
    metrics, carries = hard_starts(space, unit, batch, settings)
    loss, gradient, ran = window_loss(
        space, unit, batch, carries, settings, temperatures, loss_weights
    )
    return Estimate(loss, gradient, metrics, ran)


def episode_equivalents(estimate: Estimate) -> float:
    """Episodes an `Estimate` simulated, in the unit every tuner is charged in: its B hard
    episodes plus its soft steps over the hard episodes' mean length."""
    steps = np.asarray(estimate.metrics.steps)
    mean_steps = max(float(steps.mean()), 1.0)
    return float(steps.shape[0]) + float(estimate.soft_steps) / mean_steps
