"""Recovery behaviours of the hard closed loop (gapjax.episode.recovery): the round robin's
state machine, each behaviour's command, and episodes that a stall no longer ends."""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from gapjax.core.status import Status
from gapjax.episode import EpisodeConfig, pipeline_weights, prepare_episode, run_episode
from gapjax.episode.recovery import (
    BACKUP,
    CRUMBS,
    NONE,
    ROTATE,
    WAIT,
    after_step,
    recovery_command,
    start_recovery,
)
from gapjax.local import DWAConfig, RobotState, make_discs
from gapjax.maps.grid import cell_to_world, make_grid

CONFIG = EpisodeConfig(  # a 2.5 s stall window: the blocked robot below waits longer
    dwa=DWAConfig(num_v=9, num_w=15, horizon_steps=20),
    max_steps=700,
    chunk_steps=50,
    stuck_steps=25,
)
FALSE, TRUE = jnp.asarray(False), jnp.asarray(True)


def _step(recovery, xy=(0.0, 0.0), blocked=FALSE, done=FALSE, stalled=FALSE, config=CONFIG):
    return after_step(recovery, jnp.asarray(xy), blocked, done, stalled, config)


def test_stalls_start_rotate_backup_wait_in_turn_then_stuck():
    recovery = start_recovery(jnp.zeros(2))
    seen = []
    for _ in range(CONFIG.max_recoveries):
        recovery, stuck, restart = _step(recovery, stalled=TRUE)
        assert not bool(stuck) and bool(restart)
        seen.append(int(recovery.mode))
        steps = int(recovery.left)
        for _ in range(steps - 1):  # a stall while a behaviour runs is not STUCK
            recovery, stuck, restart = _step(recovery, stalled=TRUE)
            assert not bool(stuck) and not bool(restart)
        recovery, stuck, restart = _step(recovery, done=TRUE)
        assert int(recovery.mode) == NONE and bool(restart) and not bool(stuck)
    assert seen == [ROTATE, BACKUP, WAIT] and int(recovery.used) == 3
    recovery, stuck, _ = _step(recovery, stalled=TRUE)
    assert bool(stuck) and int(recovery.mode) == NONE
    off = dataclasses.replace(CONFIG, max_recoveries=0)
    assert bool(_step(start_recovery(jnp.zeros(2)), stalled=TRUE, config=off)[1])


def test_a_long_block_starts_a_behaviour_and_crumbs_follow_the_driven_path():
    recovery = start_recovery(jnp.zeros(2))
    for k in range(CONFIG.blocked_steps - 1):
        recovery, _, _ = _step(recovery, blocked=TRUE)
        assert int(recovery.mode) == NONE and int(recovery.blocked) == k + 1
    recovery, _, restart = _step(recovery, blocked=TRUE)
    assert int(recovery.mode) == ROTATE and bool(restart) and int(recovery.blocked) == 0
    crumbs = start_recovery(jnp.zeros(2))
    for x in np.arange(1, 30) * 0.1:  # 0.1 m steps: a crumb every 0.3 m (spacing 0.25 m)
        crumbs, _, _ = _step(crumbs, xy=(float(x), 0.0))
    count = int(crumbs.crumb_count)
    kept = np.asarray(crumbs.crumbs_xy)[CRUMBS - count :, 0]
    np.testing.assert_allclose(kept, np.arange(count) * 0.3, atol=1e-9)


def _state(yaw, v=0.0, w=0.0):
    return RobotState.make((1.0, 1.0), yaw, v, w)


def _command(mode, state, target=(1.0, 3.0), clear=lambda s: jnp.asarray(1.0)):
    recovery = start_recovery(jnp.zeros(2))._replace(mode=jnp.int32(mode), left=jnp.int32(5))
    recovery = recovery._replace(crumbs_xy=recovery.crumbs_xy.at[-2].set(jnp.array([0.0, 1.0])))
    recovery = recovery._replace(crumb_count=jnp.int32(4))
    return recovery_command(recovery, state, jnp.asarray(target), clear, CONFIG)


def test_each_behaviour_commands_within_the_acceleration_limits():
    robot = CONFIG.robot
    v, w, done = _command(ROTATE, _state(0.0))  # the target is to the left (+90 deg)
    assert float(v) == 0.0 and float(w) == pytest.approx(robot.alpha_max * robot.dt)
    assert not bool(done)
    assert bool(_command(ROTATE, _state(np.pi / 2 - 0.05))[2])  # within 0.1 rad: done
    v, w, done = _command(BACKUP, _state(0.0))  # the crumb lies behind: straight back
    assert float(v) == pytest.approx(-min(CONFIG.backup_speed_m_s, robot.a_max * robot.dt))
    assert float(w) == pytest.approx(0.0, abs=1e-9) and not bool(done)
    v, w, done = _command(BACKUP, _state(0.0), clear=lambda s: jnp.asarray(0.0))
    assert float(v) == 0.0 and float(w) == 0.0 and bool(done)  # it would touch: stop
    v, w, _ = _command(WAIT, _state(0.0, v=0.5, w=0.4))
    assert float(v) == pytest.approx(0.5 - robot.a_max * robot.dt)
    assert float(w) == pytest.approx(max(0.0, 0.4 - robot.alpha_max * robot.dt))


def _blocked_corridor(speed_mps: float):
    """An 8 m corridor whose lane a disc of 1.2 m (it fills the lane) comes down into from
    3 m above, at ``speed_mps``, and leaves again; at 0 it stands in the lane."""
    occupied = np.zeros((13, 40), bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    grid = make_grid(occupied, 0.2)
    x, y = (float(c) for c in cell_to_world(grid, np.array([6.0, 24.0])))
    above = 3.0 if speed_mps > 0 else 0.0
    return grid, make_discs([(x, y + above, x, y, speed_mps, 1.2)])


def _episode(speed_mps: float, recoveries: int):
    grid, discs = _blocked_corridor(speed_mps)
    config = dataclasses.replace(CONFIG, max_recoveries=recoveries)
    prepared = prepare_episode(grid, (6, 3), (6, 36), 0.0, "gap", config, discs=discs)
    weights = pipeline_weights("gap", jnp.float64)
    return run_episode(prepared.world, prepared.reference, prepared.config, weights)


def _starts(episode) -> list[int]:
    """The behaviours started, in order."""
    modes = np.asarray(episode.trace.recovery)
    starts = np.flatnonzero((modes[1:] != 0) & (modes[:-1] == 0)) + 1
    return [int(m) for m in modes[starts]]


def test_a_lane_blocked_for_a_while_is_stuck_without_recoveries_and_arrives_with():
    """The disc blocks the lane for several stall windows: without recoveries the stall
    ends the episode; with them a rotation bridges it and the robot arrives."""
    without = _episode(0.3, 0)
    assert int(without.status) == Status.STUCK and _starts(without) == []
    episode = _episode(0.3, 3)
    assert int(episode.status) == Status.OK and not bool(episode.metrics.collision)
    used = int(episode.metrics.recoveries)
    assert 1 <= used <= 3 and _starts(episode) == [ROTATE, BACKUP, WAIT][:used]


def test_a_lane_blocked_for_good_is_stuck_after_every_behaviour_failed():
    episode = _episode(0.0, 3)
    assert int(episode.status) == Status.STUCK and not bool(episode.metrics.collision)
    assert _starts(episode) == [ROTATE, BACKUP, WAIT] and int(episode.metrics.recoveries) == 3
    backing = np.asarray(episode.trace.recovery) == BACKUP
    assert (np.asarray(episode.trace.v)[backing] <= 0).all()
    assert (np.asarray(episode.trace.v)[backing] < 0).any()  # it reversed
    assert (np.asarray(episode.trace.clearance_m) > 0).all()
