"""One closed-loop episode as a `lax.scan` over control steps (Sec 2.2.2, Sec 3.2).

Each step: the current guidance sub-goal -> one DWA step (hard choice, or its soft twin; it
sees the world's moving discs where they are at the step's time and predicts them along its
arcs) -> the unicycle advances one control period -> collision (with the map or a disc),
arrival, progress along the reference, sub-goal switch, recovery, stuck and time-out checks.
With the hard choice a stall (or a long run of steps without an admissible sample) starts
the next recovery behaviour (`gapjax.episode.recovery`: rotate, back up, wait), whose
commands replace the DWA's while it runs; a stall with none left ends the episode, or, in
`advance_episodes` with ``replanning``, waits at rest for the host to plan again from there
(`replanned_carry` resumes it). Once an
episode has ended its state is frozen (done-masking), so every episode of a batch runs the
same number of steps and `jax.vmap` batches them.

With the soft choice (``EpisodeConfig.soft``, for gradients) the loop is one `lax.scan` over
the whole step budget, its step wrapped in `jax.checkpoint` so that gradients through long
rollouts store one carry per step instead of every intermediate. With the hard choice the
scan runs in chunks of ``EpisodeConfig.chunk_steps`` inside a `lax.while_loop` that stops
once every episode (of a vmapped batch: all of them) has ended: the same trace, without the
steps after the end. `begin_episode`, `advance_episodes` (a vmapped batch, some steps at a
time) and `finish_episode` are the loop's three parts, for a caller that steps a batch
itself (`gapjax.episode.run_in_batches` refills the slots of ended episodes).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.core import programs
from gapjax.core.status import Status
from gapjax.episode.config import EpisodeConfig
from gapjax.episode.metrics import Metrics, episode_metrics
from gapjax.episode.recovery import (
    NONE,
    REPLAN,
    RecoveryState,
    after_step,
    recovery_command,
    start_recovery,
)
from gapjax.episode.reference import Reference
from gapjax.local.dwa import dwa_step, soft_command
from gapjax.local.model import RobotState, advance
from gapjax.local.weights import DWAWeights, Temperatures
from gapjax.local.world import LocalWorld, at_time, clearance_at, clearance_now
from gapjax.trajectory.guidance import (
    distance_to_polyline,
    next_subgoal_index,
    path_progress,
    visible_subgoal,
)


class Trace(NamedTuple):
    """Per control step (a leading axis of ``max_steps``): what happened in that step.

    Attributes:
      xy: (T, 2) position after the step [m]; yaw: (T,) heading after it [rad].
      v, w: (T,) the command of the step [m/s], [rad/s] (0 once the episode has ended).
      subgoal: (T,) int32 index of the sub-goal the step steered to.
      dwa_status: (T,) int32 the DWA's status (OK or NO_ADMISSIBLE; OK in soft mode).
      status: (T,) int32 the episode's status after the step (RUNNING until it ends).
      active: (T,) bool, whether the step ran (the episode had not ended before it).
      tracking_error_m: (T,) distance from the position to the reference polyline [m].
      clearance_m: (T,) clearance of the position, robot radius subtracted [m].
      wall_clearance_m: (T,) the same from the map alone (the moving discs left out).
      recovery: (T,) int32 the recovery behaviour that drove the step
        (`gapjax.episode.recovery`: NONE = the DWA's command).
    """

    xy: jax.Array
    yaw: jax.Array
    v: jax.Array
    w: jax.Array
    subgoal: jax.Array
    dwa_status: jax.Array
    status: jax.Array
    active: jax.Array
    tracking_error_m: jax.Array
    clearance_m: jax.Array
    wall_clearance_m: jax.Array
    recovery: jax.Array


class Episode(NamedTuple):
    """A finished episode: its trace, its metrics and its final status (int32)."""

    trace: Trace
    metrics: Metrics
    status: jax.Array


class _Carry(NamedTuple):
    """The loop's state between steps (`begin_episode`, `run_episode_states`): the robot, the
    sub-goal index, the progress along the reference [m], the status, the step, the stall
    window's anchor and the recovery state."""

    robot: RobotState
    subgoal: jax.Array
    progress_m: jax.Array
    status: jax.Array
    step: jax.Array
    anchor_xy: jax.Array
    anchor_step: jax.Array
    recovery: RecoveryState


def start_state(reference: Reference) -> RobotState:
    """The robot at the reference's start pose, at rest."""
    dtype = reference.path_xy.dtype
    zero = jnp.zeros((), dtype)
    return RobotState(reference.start_xy, reference.start_yaw.astype(dtype), zero, zero)


def _initial_status(reference: Reference, start_clearance_m):
    """RUNNING, the global half's failure, or COLLISION for a start in collision."""
    clear = start_clearance_m
    status = jnp.where(clear <= 0, Status.COLLISION, Status.RUNNING)
    return jnp.where(reference.status != Status.OK, reference.status, status).astype(jnp.int32)


def _command(state, subgoal_xy, world, weights, config: EpisodeConfig, temperatures, reach_m):
    """(v, w, DWA status) of one step: the hard choice, or the soft twin's mean command."""
    if config.soft:
        robot, dwa = config.robot, config.dwa
        v, w = soft_command(state, subgoal_xy, world, weights, robot, dwa, temperatures, reach_m)
        return v, w, jnp.int32(Status.OK)
    result = dwa_step(state, subgoal_xy, world, weights, config.robot, config.dwa, reach_m)
    return result.v, result.w, result.status


def _target(carry: _Carry, world, reference: Reference, config: EpisodeConfig):
    """The index of the sub-goal the step steers to (`EpisodeConfig.lookahead_m`), seen
    through ``world`` (its discs where they are at the step)."""
    if config.lookahead_m <= 0 or config.guidance == "waypoints":
        return carry.subgoal
    robot = config.robot

    def clearance_of(points_xy):
        return clearance_now(world, points_xy) - robot.radius_m

    return visible_subgoal(
        reference.subgoals_xy,
        reference.subgoal_count,
        carry.subgoal,
        carry.robot.xy,
        clearance_of,
        config.lookahead_m,
        config.subgoal_margin_m,
        config.lookahead_slots,
        config.lookahead_points,
    )


def _end_status(carry: _Carry, moved_xy, clear, stuck, reference, config: EpisodeConfig):
    """The episode's status after a step: collision, arrival, stuck, time-out or running."""
    arrived = jnp.linalg.norm(moved_xy - reference.goal_xy) <= config.goal_tolerance_m
    budget = jnp.minimum(reference.max_steps, config.max_steps)
    status = jnp.where(carry.step + 1 >= budget, Status.TIMEOUT, Status.RUNNING)
    status = jnp.where(stuck, Status.STUCK, status)
    status = jnp.where(arrived, Status.OK, status)
    return jnp.where(clear <= 0, Status.COLLISION, status).astype(jnp.int32)


def _recovers(config: EpisodeConfig) -> bool:
    """Whether the loop runs recovery behaviours (the hard choice, with some allowed)."""
    return not config.soft and config.max_recoveries > 0


def _reach(target, reference: Reference, config: EpisodeConfig):
    """The DWA's reach [m] of a step that steers to sub-goal ``target``: the goal tolerance
    when that is the goal (the last sub-goal), else 0; None without `EpisodeConfig.reach_goal`."""
    if not config.reach_goal:
        return None
    at_goal = target >= reference.subgoal_count - 1
    return jnp.where(at_goal, config.goal_tolerance_m, 0.0).astype(reference.path_xy.dtype)


def _drive(carry: _Carry, subgoal_xy, now, after, weights, config, temperatures, reach_m):
    """(v, w, DWA status, whether a running recovery behaviour is over) of one step: the
    DWA's command, or the running behaviour's."""
    v, w, dwa_status = _command(
        carry.robot, subgoal_xy, now, weights, config, temperatures, reach_m
    )
    if not _recovers(config):
        return v, w, dwa_status, jnp.asarray(False)

    def clear_after(state):
        return clearance_now(after, state.xy) - config.robot.radius_m

    rv, rw, done = recovery_command(carry.recovery, carry.robot, subgoal_xy, clear_after, config)
    recovering = carry.recovery.mode != NONE
    return jnp.where(recovering, rv, v), jnp.where(recovering, rw, w), dwa_status, done


def _stall(carry: _Carry, moved_xy, dwa_status, done, config: EpisodeConfig, replanning: bool):
    """(recovery state, stuck, whether the stall window ends) after a step: a stall window
    that is over with the robot still is a stall; with recoveries, `after_step` decides
    (``replanning``: the host replans, so a stall with no behaviour left may ask for it)."""
    window_over = carry.step + 1 - carry.anchor_step >= config.stuck_steps
    still = jnp.linalg.norm(moved_xy - carry.anchor_xy) < config.stuck_distance_m
    stalled = window_over & still
    if not _recovers(config):
        return carry.recovery, stalled, window_over
    blocked = dwa_status == Status.NO_ADMISSIBLE
    recovery, stuck, restart = after_step(
        carry.recovery, moved_xy, blocked, done, stalled, config, replanning
    )
    return recovery, stuck, window_over | restart


def _step(
    carry: _Carry,
    world,
    reference,
    weights,
    config: EpisodeConfig,
    replanning=False,
    temperatures=None,
):
    """One control step (the body of the scan): the new carry and the step's trace row
    (``temperatures``: the soft choice's, `gapjax.local.Temperatures`)."""
    robot = config.robot
    now = at_time(world, carry.step * robot.dt)  # the discs where they are at this step
    after = at_time(world, (carry.step + 1) * robot.dt)
    target = _target(carry, now, reference, config)
    subgoal_xy = reference.subgoals_xy[target]
    reach_m = _reach(target, reference, config)
    step = (subgoal_xy, now, after, weights, config, temperatures, reach_m)
    v, w, dwa_status, done = _drive(carry, *step)
    moved = advance(carry.robot, v, w, robot.dt, config.dwa.arc)
    clear = clearance_now(after, moved.xy) - robot.radius_m
    progress = path_progress(
        reference.path_xy, reference.arc_m, moved.xy, carry.progress_m, config.progress_window_m
    )
    index = next_subgoal_index(
        reference.subgoals_xy,
        carry.subgoal,
        moved.xy,
        config.subgoal_threshold_m,
        reference.subgoal_count,
        reference.subgoal_arc_m,
        progress,
    )
    recovery, stuck, new_window = _stall(carry, moved.xy, dwa_status, done, config, replanning)
    status = _end_status(carry, moved.xy, clear, stuck, reference, config)
    new = _Carry(
        robot=moved,
        subgoal=index,
        progress_m=progress,
        status=status,
        step=carry.step + 1,
        anchor_xy=jnp.where(new_window, moved.xy, carry.anchor_xy),
        anchor_step=jnp.where(new_window, carry.step + 1, carry.anchor_step),
        recovery=recovery,
    )
    active = carry.status == Status.RUNNING
    kept = jax.tree.map(lambda a, b: jnp.where(active, a, b), new, carry)
    zero = jnp.zeros_like(v)
    kept_clear = clearance_now(at_time(world, kept.step * robot.dt), kept.robot.xy)
    wall_clear = kept_clear if world.discs is None else clearance_at(world, kept.robot.xy)
    row = Trace(
        xy=kept.robot.xy,
        yaw=kept.robot.yaw,
        v=jnp.where(active, v, zero),
        w=jnp.where(active, w, zero),
        subgoal=target,
        dwa_status=jnp.where(active, dwa_status, Status.OK).astype(jnp.int32),
        status=kept.status,
        active=active,
        tracking_error_m=distance_to_polyline(reference.path_xy, kept.robot.xy),
        clearance_m=kept_clear - robot.radius_m,
        wall_clearance_m=wall_clear - robot.radius_m,
        recovery=jnp.where(active, carry.recovery.mode, NONE).astype(jnp.int32),
    )
    return kept, row


def _chunked_scan(step, carry: _Carry, config: EpisodeConfig):
    """``lax.scan(step, carry, length=max_steps)`` in chunks, stopping after the chunk in
    which the episode ended (the rest of the trace repeats the final state, as the scan's
    done-masked steps would)."""
    chunk = min(config.chunk_steps, config.max_steps)
    chunks = -(-config.max_steps // chunk)
    _, row = jax.eval_shape(step, carry, None)
    buffer = jax.tree.map(lambda x: jnp.zeros((chunks * chunk, *x.shape), x.dtype), row)

    def running(state):
        index, carry, _ = state
        return (index < chunks) & (carry.status == Status.RUNNING)

    def body(state):
        index, carry, buffer = state
        carry, rows = jax.lax.scan(step, carry, None, length=chunk)
        buffer = jax.tree.map(
            lambda b, r: jax.lax.dynamic_update_slice_in_dim(b, r, index * chunk, axis=0),
            buffer,
            rows,
        )
        return index + 1, carry, buffer

    filled, final, buffer = jax.lax.while_loop(running, body, (jnp.int32(0), carry, buffer))
    # the unrun chunks: what the done-masked steps would have written (one such step)
    _, frozen = step(final, None)
    unrun = jnp.arange(chunks * chunk) >= filled * chunk
    trace = jax.tree.map(
        lambda b, f: jnp.where(unrun.reshape((-1,) + (1,) * (b.ndim - 1)), f, b), buffer, frozen
    )
    return final, jax.tree.map(lambda x: x[: config.max_steps], trace)


@programs.jit(static_argnames=("config",))
def begin_episode(world: LocalWorld, reference: Reference, config: EpisodeConfig):
    """(carry, start clearance [m]) of an episode before its first step: the robot at rest at
    the reference's start, RUNNING, or the global half's failure, or COLLISION for a start in
    collision. The carry is what `advance_episodes` steps (a pytree; its fields are
    private)."""
    dtype = reference.path_xy.dtype
    start = start_state(reference)
    start_clearance = clearance_now(at_time(world, 0.0), start.xy) - config.robot.radius_m
    carry = _Carry(
        robot=start,
        subgoal=jnp.int32(0),
        progress_m=jnp.zeros((), dtype),
        status=_initial_status(reference, start_clearance),
        step=jnp.int32(0),
        anchor_xy=start.xy,
        anchor_step=jnp.int32(0),
        recovery=start_recovery(start.xy),
    )
    return carry, start_clearance


@programs.jit(static_argnames=("config",))
def finish_episode(reference: Reference, start_clearance, final, trace: Trace, config):
    """The `Episode` of a whole ``trace`` (``config.max_steps`` rows) whose last carry is
    ``final``: a status still RUNNING becomes TIMEOUT, and the metrics."""
    status = jnp.where(final.status == Status.RUNNING, Status.TIMEOUT, final.status)
    start = start_state(reference)
    metrics = episode_metrics(start, start_clearance, trace, status, reference, config)
    return Episode(trace, metrics, status.astype(jnp.int32))


def _stepper(world, reference, weights, config, replanning: bool = False, temperatures=None):
    """The scan body of one episode: a checkpointed `_step`."""

    def step(carry, _):
        return _step(carry, world, reference, weights, config, replanning, temperatures)

    return jax.checkpoint(step)


@programs.jit(static_argnames=("config",))
def run_episode(
    world: LocalWorld,
    reference: Reference,
    config: EpisodeConfig,
    weights: DWAWeights,
    temperatures: Temperatures | None = None,
) -> Episode:
    """Runs one closed-loop episode: ``config.max_steps`` DWA steps with done-masking.

    Args:
      world: the `LocalWorld` (clearance field, gap regions, optional moving discs, which
        step k sees at time k * dt; traced).
      reference: the `Reference` from the global half (traced).
      config: static `EpisodeConfig` (one compile per shape and config).
      weights: `DWAWeights` (traced: new values do not recompile).
      temperatures: the soft choice's `gapjax.local.Temperatures` (traced; default
        `Temperatures.default`; the hard choice reads none).

    Returns:
      `Episode` (trace, metrics, final status). An episode whose reference has a failure
      status, or whose start is in collision, does not move and ends with that status (or
      COLLISION) at step 0. Batch with `jax.vmap` over worlds, references and weights of one
      shape (`gapjax.episode.stack_episodes` pads them). With ``config.soft`` it is
      differentiable in the weights.
    """
    carry, start_clearance = begin_episode(world, reference, config)
    step = _stepper(world, reference, weights, config, temperatures=temperatures)
    if config.soft:
        final, trace = jax.lax.scan(step, carry, None, length=config.max_steps)
    else:
        final, trace = _chunked_scan(step, carry, config)
    return finish_episode(reference, start_clearance, final, trace, config)


@programs.jit(static_argnames=("config", "steps", "replanning", "batched_weights"))
def advance_episodes(
    worlds,
    references,
    carries,
    config: EpisodeConfig,
    weights,
    steps: int,
    replanning=False,
    batched_weights=False,
):
    """``steps`` more control steps of a batch of episodes (leading axis): (carries, trace
    rows (B, steps, ...), and each episode's done-masked row after them, which is what
    every later row of its trace will be once it has ended). ``replanning`` (static): a
    stall with no recovery behaviour left asks for a new plan (`replanned_carry`) instead
    of ending STUCK, up to ``config.max_replans`` times. ``batched_weights`` (static): the
    weights carry the batch axis too (one weights set per episode)."""

    def one(world, reference, carry, weights):
        step = _stepper(world, reference, weights, config, replanning)
        carry, rows = jax.lax.scan(step, carry, None, length=steps)
        return carry, rows, step(carry, None)[1]

    axes = (0, 0, 0, 0 if batched_weights else None)
    return jax.vmap(one, in_axes=axes)(worlds, references, carries, weights)


def wants_replan(carry) -> bool:
    """Whether the episode of ``carry`` (one, numpy or jax) waits for a new global plan."""
    return int(carry.status) == Status.RUNNING and int(carry.recovery.mode) == REPLAN


def replanned_carry(carry: _Carry, reference: Reference) -> _Carry:
    """``carry`` of an episode that waited for a plan, resumed on its new ``reference``: the
    robot as it is, progress and sub-goals from the new reference's start, a new stall
    window, the recovery behaviours available again (the replans asked for kept)."""
    xy = jnp.asarray(carry.robot.xy)
    return carry._replace(
        subgoal=jnp.int32(0),
        progress_m=jnp.zeros_like(carry.progress_m),
        anchor_xy=xy,
        anchor_step=carry.step,
        recovery=start_recovery(xy, carry.recovery.replans),
    )


@programs.jit(static_argnames=("config",))
def run_episode_states(world, reference, config: EpisodeConfig, weights: DWAWeights):
    """`run_episode` with the hard choice, keeping the state before every step: (`Episode`,
    carries with a leading axis of ``config.max_steps``; an ended episode's rows repeat its
    final state). A row is where `advance_window` may start a soft window from."""
    if config.soft:
        raise ValueError("run_episode_states runs the hard choice (config.soft is True)")
    carry, start_clearance = begin_episode(world, reference, config)
    step = _stepper(world, reference, weights, config)

    def with_state(before, _):
        after, row = step(before, None)
        return after, (row, before)

    final, (trace, states) = _chunked_scan(with_state, carry, config)
    return finish_episode(reference, start_clearance, final, trace, config), states


@programs.jit(static_argnames=("config", "steps"))
def advance_window(world, reference, carry, config: EpisodeConfig, weights, temperatures, steps):
    """``steps`` control steps of one episode from ``carry`` (a row of `run_episode_states`'
    states) with the soft choice at ``temperatures`` (`config.soft` is forced on): (the
    carry after them, their `Trace` rows). Differentiable in the weights and temperatures."""
    soft = dataclasses.replace(config, soft=True)
    step = _stepper(world, reference, weights, soft, temperatures=temperatures)
    return jax.lax.scan(step, carry, None, length=steps)
