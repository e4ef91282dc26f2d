"""Recovery behaviours of the hard closed loop: rotate, back up, wait, before giving up.

When the episode stalls (the robot moved less than ``stuck_distance_m`` over ``stuck_steps``
steps) or the DWA has found no admissible sample for ``blocked_steps`` steps in a row, the
loop runs the next recovery behaviour in turn instead of ending the episode, as nav2's
recovery round robin does; only a stall after ``max_recoveries`` behaviours ends it as STUCK.
Each behaviour drives for a fixed number of steps (or until it is done) with commands
computed here, inside the loop, within the robot's acceleration limits:

* ROTATE: turn in place toward the sub-goal the step steers to (done within 0.1 rad);
* BACKUP: reverse at ``backup_speed_m_s`` toward a breadcrumb of the driven path (the
  breadcrumbs are positions at least ``crumb_spacing_m`` apart, the newest last), stopping
  early at it or where the next pose would come within the DWA's margin of an obstacle;
* WAIT: come to rest (moving discs may pass);
* REPLAN: when the loop may replan (`gapjax.episode.run_in_batches`, up to
  ``max_replans`` times) a stall with no behaviour left comes to rest and asks for a new
  global plan from where the robot stands; the host plans between chunks of steps and
  resumes the episode on the new reference with the behaviours available again
  (`gapjax.episode.batches`). Without replanning that stall is STUCK.

After a behaviour the stall window starts anew. Everything is array code (`jnp.where` over
the modes), so the loop stays one trace and batches with `vmap`.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from gapjax.local.model import RobotState, advance, bearing, wrap

NONE, ROTATE, BACKUP, WAIT, REPLAN = 0, 1, 2, 3, 4
BEHAVIOURS = (ROTATE, BACKUP, WAIT)  # the round robin's order
CRUMBS = 16  # breadcrumb slots (the newest CRUMBS positions of the driven path)
DONE_ANGLE = 0.1  # a rotation within this of its target is done [rad]
DONE_DISTANCE_M = 0.05  # a backup within this of its breadcrumb is done [m]
UNTIL_REPLANNED = 2**30  # REPLAN's step budget: it runs until the host replans


class RecoveryState(NamedTuple):
    """The recovery part of the loop's carry.

    Attributes:
      mode: int32 the behaviour running (`NONE`, `ROTATE`, `BACKUP`, `WAIT`, `REPLAN`).
      left: int32 steps the running behaviour still has.
      used: int32 behaviours started since the last plan.
      blocked: int32 consecutive steps without an admissible DWA sample.
      crumbs_xy: (CRUMBS, 2) breadcrumbs of the driven path [m], the newest last.
      crumb_count: int32 breadcrumbs recorded (at most CRUMBS count).
      replans: int32 new global plans asked for so far.
    """

    mode: jax.Array
    left: jax.Array
    used: jax.Array
    blocked: jax.Array
    crumbs_xy: jax.Array
    crumb_count: jax.Array
    replans: jax.Array


def start_recovery(start_xy, replans=0) -> RecoveryState:
    """No behaviour running, none used, the start as the only breadcrumb; ``replans`` asked
    for before."""
    crumbs = jnp.broadcast_to(jnp.asarray(start_xy), (CRUMBS, 2))
    zero = jnp.int32(0)
    replans = jnp.asarray(replans, jnp.int32)
    return RecoveryState(jnp.int32(NONE), zero, zero, zero, crumbs, jnp.int32(1), replans)


def behaviour_steps(mode, config) -> jax.Array:
    """The step budget of behaviour ``mode`` under the `EpisodeConfig` ``config``."""
    budgets = [0, config.rotate_steps, config.backup_steps, config.wait_steps, UNTIL_REPLANNED]
    return jnp.array(budgets, jnp.int32)[mode]


def _limited(state: RobotState, v, w, robot):
    """(v, w) moved toward the wanted command within one period's acceleration limits."""
    dv, dw = robot.a_max * robot.dt, robot.alpha_max * robot.dt
    v = jnp.clip(v, state.v - dv, state.v + dv)
    w = jnp.clip(jnp.clip(w, -robot.w_max, robot.w_max), state.w - dw, state.w + dw)
    return v.astype(state.v.dtype), w.astype(state.w.dtype)


def _backup_target(recovery: RecoveryState) -> jax.Array:
    """The breadcrumb to reverse to: the one before the newest when there is one."""
    index = jnp.where(recovery.crumb_count >= 2, CRUMBS - 2, CRUMBS - 1)
    return recovery.crumbs_xy[index]


def recovery_command(recovery: RecoveryState, state: RobotState, target_xy, clear_after, config):
    """(v, w, done) of the running behaviour: its command, and whether it is over after this
    step. ``clear_after(state) -> clearance [m]`` (radius subtracted) of a pose after the
    step, for the backup's stop rule."""
    robot = config.robot
    to_target = wrap(bearing(jnp.asarray(target_xy) - state.xy) - state.yaw)
    rotate = _limited(state, jnp.zeros_like(state.v), to_target / robot.dt, robot)
    crumb = _backup_target(recovery)
    behind = wrap(bearing(crumb - state.xy) - (state.yaw + jnp.pi))
    back = _limited(state, -config.backup_speed_m_s, behind / robot.dt, robot)
    moved = advance(state, back[0], back[1], robot.dt, config.dwa.arc)
    safe = clear_after(moved) > config.dwa.margin_m
    back = (jnp.where(safe, back[0], 0.0 * back[0]), jnp.where(safe, back[1], 0.0 * back[1]))
    wait = _limited(state, jnp.zeros_like(state.v), jnp.zeros_like(state.w), robot)
    mode = recovery.mode
    v = jnp.where(mode == ROTATE, rotate[0], jnp.where(mode == BACKUP, back[0], wait[0]))
    w = jnp.where(mode == ROTATE, rotate[1], jnp.where(mode == BACKUP, back[1], wait[1]))
    reached = jnp.linalg.norm(crumb - state.xy) <= DONE_DISTANCE_M
    done = (recovery.left <= 1) | ((mode == ROTATE) & (jnp.abs(to_target) <= DONE_ANGLE))
    done |= (mode == BACKUP) & (reached | ~safe)
    return v, w, done


def _dropped(recovery: RecoveryState, moved_xy) -> RecoveryState:
    """``recovery`` with ``moved_xy`` appended as a breadcrumb when it lies at least the
    spacing from the newest one (the oldest drops out)."""
    return recovery._replace(
        crumbs_xy=jnp.concatenate([recovery.crumbs_xy[1:], moved_xy[None]]),
        crumb_count=jnp.minimum(recovery.crumb_count + 1, CRUMBS),
    )


def after_step(
    recovery: RecoveryState, moved_xy, no_admissible, done, stalled, config, replan=False
):
    """(recovery after the step, whether the episode is STUCK, whether a behaviour started or
    ended: the stall window starts anew). The running behaviour counts down (and ends when
    ``done``); a stall or ``config.blocked_steps`` steps without an admissible sample start
    the next behaviour while any are left; a stall with none left starts REPLAN when
    ``replan`` (bool: the loop may replan) and fewer than ``config.max_replans`` were asked
    for, else it is STUCK. Breadcrumbs are dropped only while no behaviour runs (a backup
    lays no trail to reverse along)."""
    running = recovery.mode != NONE
    blocked = jnp.where(no_admissible & ~running, recovery.blocked + 1, 0).astype(jnp.int32)
    spacing = jnp.linalg.norm(moved_xy - recovery.crumbs_xy[-1]) >= config.crumb_spacing_m
    dropped = _dropped(recovery, moved_xy)
    lay = ~running & spacing
    recovery = jax.tree.map(lambda a, b: jnp.where(lay, a, b), dropped, recovery)
    ended = running & done
    mode = jnp.where(ended, NONE, recovery.mode)
    left = jnp.where(running, recovery.left - 1, 0)
    trigger = ~running & (stalled | (blocked >= config.blocked_steps))
    start = trigger & (recovery.used < config.max_recoveries)
    next_mode = jnp.asarray(BEHAVIOURS, jnp.int32)[recovery.used % len(BEHAVIOURS)]
    mode = jnp.where(start, next_mode, mode).astype(jnp.int32)
    left = jnp.where(start, behaviour_steps(next_mode, config), left).astype(jnp.int32)
    updated = recovery._replace(
        mode=mode,
        left=left,
        used=(recovery.used + start).astype(jnp.int32),
        blocked=jnp.where(start, 0, blocked).astype(jnp.int32),
    )
    given_up = ~running & stalled & ~start
    ask = given_up & replan & (recovery.replans < config.max_replans)
    updated = updated._replace(
        mode=jnp.where(ask, REPLAN, updated.mode).astype(jnp.int32),
        left=jnp.where(ask, UNTIL_REPLANNED, updated.left).astype(jnp.int32),
        replans=(recovery.replans + ask).astype(jnp.int32),
    )
    return updated, given_up & ~ask, start | ended | ask
