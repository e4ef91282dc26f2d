"""One DWA control step: score every sample of the dynamic window, then choose.

``scorer="gap"`` (Eq 10): G = sum over the critics `DWAConfig.critics` names of the weight of
that name times the critic's term (by default a heading + b clearance + c velocity + e gap +
the near-wall penalty), each term scaled to [0, 1] (``normalize="window"``: divided by its
largest value over the admissible samples, as Fox et al. normalize them, unless the critic
says otherwise; ``"fixed"``: by its largest possible value); the highest G wins.
``scorer="pythonrobotics"`` (the semantics of PythonRobotics' ``dynamic_window_approach.py``):
cost = a |heading error| +
c (v_max - v) + b / (distance to the nearest obstacle), the lowest cost wins; its score is
the negated cost. Either way an inadmissible sample never wins.

Execution uses the hard choice (`dwa_step`: argmax, ties to the lowest index); the soft twin
(`soft_command`) is the softmax(score / temperature)-weighted mean of the admissible samples'
commands (`Temperatures.choice`; the gap term's guidance angle its own softmax at
`Temperatures.gap`), differentiable in the weights. With no admissible sample both return
the recovery command: the slowest speed of the window, braking along the current arc, then
turning toward the sub-goal.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core import programs
from gapjax.core.reductions import largest
from gapjax.core.status import Status
from gapjax.local.config import DWAConfig
from gapjax.local.critics import Context, guidance_angle, heading_error, registry
from gapjax.local.model import RobotState, bearing, dynamic_window, wrap
from gapjax.local.predict import admissible, predict
from gapjax.local.robot import RobotConfig
from gapjax.local.samples import Samples, window_samples
from gapjax.local.weights import DWAWeights, Temperatures, floored
from gapjax.local.world import LocalWorld


class Scored(NamedTuple):
    """Every sample of one step with its score.

    Attributes:
      samples: the `Samples`.
      score: (K,) score (higher is better; only the admissible samples' count).
      admissible: (K,) bool.
      terms: (K, C) the terms: scaled, in `DWAConfig.critics` order (scorer "gap"), or the
        costs (scorer "pythonrobotics", `PYTHONROBOTICS_TERMS`: heading error [rad],
        v_max - v [m/s], 1 / distance [1/m]).
      guidance: () the gap term's guidance angle [rad] (0 when no gap is seen).
    """

    samples: Samples
    score: jax.Array
    admissible: jax.Array
    terms: jax.Array
    guidance: jax.Array


class DWAResult(NamedTuple):
    """The hard choice of one step.

    Attributes:
      v, w: the command [m/s], [rad/s].
      index: int32 chosen sample (K = num_samples when recovering).
      admissible: int32 number of admissible samples.
      status: int32 `Status.OK`, or `Status.NO_ADMISSIBLE` (the recovery command).
      terms: (C,) the chosen sample's terms (`Scored.terms`; zeros when recovering).
      score: the chosen sample's score (0 when recovering).
    """

    v: jax.Array
    w: jax.Array
    index: jax.Array
    admissible: jax.Array
    status: jax.Array
    terms: jax.Array
    score: jax.Array


PYTHONROBOTICS_TERMS = ("heading_error", "speed_cost", "obstacle_cost")


def term_names(config: DWAConfig) -> tuple[str, ...]:
    """The names of `Scored.terms`' columns under ``config``."""
    return config.critics if config.scorer == "gap" else PYTHONROBOTICS_TERMS


def _normalized(term: jax.Array, ok: jax.Array) -> jax.Array:
    """``term`` divided by its largest value over the admissible samples (0 if that is 0)."""
    top = largest(jnp.where(ok, term, 0.0))
    return term / jnp.where(top > 0, top, 1.0)


def _scaled(critic, context: Context, ok, robot: RobotConfig, config: DWAConfig):
    """One critic's term, scaled as ``config.normalize`` and the critic say."""
    raw = critic.term(context, robot, config)
    if config.normalize == "window" and critic.by_window(config):
        return _normalized(raw, ok)
    return raw / critic.scale(robot, config)


def _gap_scores(context: Context, ok, robot: RobotConfig, config: DWAConfig):
    critics = [registry.get(name) for name in config.critics]
    terms = [_scaled(critic, context, ok, robot, config) for critic in critics]
    gains = [getattr(context.weights, critic.name) for critic in critics]
    score = sum(gain.astype(term.dtype) * term for gain, term in zip(gains, terms, strict=True))
    guidance = jnp.where(context.gap_seen, context.guidance_yaw, 0.0)
    return score, jnp.stack(terms, axis=-1), guidance


def _pythonrobotics_scores(context: Context, robot: RobotConfig, config: DWAConfig):
    distance = context.prediction.clearance_m + (robot.radius_m + config.margin_m)
    obstacle = 1.0 / jnp.where(distance > 0, distance, 1.0)
    costs = (heading_error(context), robot.v_max - context.samples.v, obstacle)
    weights = context.weights
    gains = (weights.heading, weights.velocity, weights.clearance)
    cost = sum(gain.astype(term.dtype) * term for gain, term in zip(gains, costs, strict=True))
    return -cost, jnp.stack(costs, axis=-1), jnp.zeros((), obstacle.dtype)


def _score(
    state: RobotState,
    subgoal_xy,
    world: LocalWorld,
    weights: DWAWeights,
    robot: RobotConfig,
    config: DWAConfig,
    gap_temperature=None,
    reach_m=None,
) -> Scored:
    """`score_samples`, not jitted (the kernels below trace it); ``gap_temperature``: the gap
    term's soft guidance angle at that temperature (None: the hard one); ``reach_m``: the
    heading critic's reach (`gapjax.local.critics.heading_term`; None: none)."""
    samples = window_samples(state, robot, config)
    prediction = predict(state, samples, world, robot, config)
    ok = admissible(prediction, samples, robot, config)
    subgoal_xy = jnp.asarray(subgoal_xy, state.xy.dtype)
    unguided = jnp.zeros((), state.xy.dtype), jnp.asarray(False)
    if reach_m is not None:
        reach_m = jnp.asarray(reach_m, state.xy.dtype)
    context = Context(state, subgoal_xy, world, samples, prediction, weights, *unguided, reach_m)
    if config.scorer == "gap":
        if "gap" in config.critics:
            angle, seen = guidance_angle(
                context, config.sensor_range_m, robot.radius_m, gap_temperature
            )
            context = context._replace(guidance_yaw=angle, gap_seen=seen)
        score, terms, guidance = _gap_scores(context, ok, robot, config)
    else:
        score, terms, guidance = _pythonrobotics_scores(context, robot, config)
    return Scored(samples, score, ok, terms, guidance)


def recovery_command(state: RobotState, subgoal_xy, robot: RobotConfig):
    """(v, w): the slowest speed of the window. While it still moves, on the arc of the
    current command (the yaw rate scaled with the speed, within the window): the robot brakes
    along the arc the last step checked clear, instead of turning into what it could not see
    from there. Once it stands (the slowest speed 0), turning toward the sub-goal as fast as
    the window allows (at most the heading error per control period)."""
    window = dynamic_window(state, robot)
    error = wrap(bearing(jnp.asarray(subgoal_xy) - state.xy) - state.yaw)
    toward = jnp.clip(error / robot.dt, window.w_lo, window.w_hi)
    v = jnp.clip(state.v, robot.v_min, robot.v_max)
    scale = window.v_lo / jnp.where(v > 0, v, 1.0)
    on_arc = jnp.clip(state.w * scale, window.w_lo, window.w_hi)
    return window.v_lo, jnp.where(window.v_lo > 0, on_arc, toward)


def first_argmax(values: jax.Array) -> jax.Array:
    """``jnp.argmax`` of a 1-D array without NaN (the first of equal maxima), int32, as two
    plain reductions: XLA:CPU fuses the scores into argmax's (value, index) reduction and runs
    it as a scalar loop, while it vectorizes a maximum and a minimum."""
    top = jnp.max(values)
    order = jnp.arange(values.shape[0], dtype=jnp.int32)
    return jnp.min(jnp.where(values == top, order, values.shape[0] - 1))


def choose(scored: Scored, state: RobotState, subgoal_xy, robot: RobotConfig) -> DWAResult:
    """The hard choice: the highest score (ties to the lowest index), or the recovery."""
    count = jnp.sum(scored.admissible, dtype=jnp.int32)
    best = first_argmax(jnp.where(scored.admissible, scored.score, -jnp.inf))
    any_ok = count > 0
    v_rec, w_rec = recovery_command(state, subgoal_xy, robot)
    samples = scored.samples
    return DWAResult(
        v=jnp.where(any_ok, samples.v[best], v_rec),
        w=jnp.where(any_ok, samples.w[best], w_rec),
        index=jnp.where(any_ok, best, samples.v.shape[0]).astype(jnp.int32),
        admissible=count,
        status=jnp.where(any_ok, Status.OK, Status.NO_ADMISSIBLE).astype(jnp.int32),
        terms=jnp.where(any_ok, scored.terms[best], 0.0),
        score=jnp.where(any_ok, scored.score[best], 0.0),
    )


def soft_choice(scored: Scored, temperature, state: RobotState, subgoal_xy, robot: RobotConfig):
    """(v, w): the softmax(score / temperature)-weighted mean of the admissible samples'
    commands, or the recovery command when none is admissible. Differentiable in the scores
    and the temperature; tends to the hard choice as the temperature goes to 0."""
    ok = scored.admissible
    any_ok = jnp.any(ok)
    logits = jnp.where(ok, scored.score, 0.0) / floored(temperature)  # finite: no NaN
    share = jax.nn.softmax(jnp.where(ok | ~any_ok, logits, -jnp.inf)) * ok
    v_rec, w_rec = recovery_command(state, subgoal_xy, robot)
    v = jnp.where(any_ok, share @ scored.samples.v, v_rec)
    return v, jnp.where(any_ok, share @ scored.samples.w, w_rec)


@functools.partial(jax.jit, static_argnames=("robot", "config"))
def score_samples(
    state, subgoal_xy, world, weights, robot, config, gap_temperature=None, reach_m=None
) -> Scored:
    """Samples, their predicted arcs, admissibility and scores for one step (jitted; robot
    and config static; ``gap_temperature``: the gap term's guidance angle from its soft twin
    at that temperature, None: the hard one; ``reach_m`` as for `dwa_step`)."""
    return _score(state, subgoal_xy, world, weights, robot, config, gap_temperature, reach_m)


@programs.jit(static_argnames=("robot", "config"))
def dwa_step(
    state, subgoal_xy, world, weights, robot: RobotConfig, config: DWAConfig, reach_m=None
):
    """One control step's command (`DWAResult`), the hard choice.

    Args:
      state: `RobotState` (traced).
      subgoal_xy: (2,) sub-goal [m] (traced).
      world: `LocalWorld` (traced).
      weights: `DWAWeights` (traced: new values do not recompile).
      robot: `RobotConfig` (static); config: `DWAConfig` (static).
      reach_m: () distance [m] (traced) within which an arc counts as reaching the sub-goal:
        its heading term is 1, whichever way it faces at the horizon's end (the closed loop
        passes the goal tolerance while it steers to the goal, `EpisodeConfig.reach_goal`);
        None = the heading at the arc's end only (Fox et al.).

    Returns:
      `DWAResult`. Batch over states, sub-goals, worlds or weights with `jax.vmap`.
    """
    scored = _score(state, subgoal_xy, world, weights, robot, config, reach_m=reach_m)
    return choose(scored, state, subgoal_xy, robot)


@functools.partial(jax.jit, static_argnames=("robot", "config"))
def soft_command(
    state,
    subgoal_xy,
    world,
    weights,
    robot: RobotConfig,
    config: DWAConfig,
    temperatures: Temperatures | None = None,
    reach_m=None,
):
    """The differentiable twin of `dwa_step`'s (v, w): `soft_choice` at
    ``temperatures.choice``, with the gap term's soft guidance angle at ``temperatures.gap``
    (default `Temperatures.default`; traced); ``reach_m`` as for `dwa_step`. Differentiable in
    the weights."""
    if temperatures is None:
        temperatures = Temperatures.default(state.xy.dtype)
    scored = _score(state, subgoal_xy, world, weights, robot, config, temperatures.gap, reach_m)
    return soft_choice(scored, temperatures.choice, state, subgoal_xy, robot)
