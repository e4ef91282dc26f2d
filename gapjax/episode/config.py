"""Static settings of a closed-loop episode (Sec 2.2.2, Sec 3.2)."""

from __future__ import annotations

import dataclasses
import math

from gapjax.core import validate as check
from gapjax.local.config import DWAConfig
from gapjax.local.robot import RobotConfig
from gapjax.local.world import FIELDS

GUIDANCE = ("clear", "equal_arc", "waypoints")


@dataclasses.dataclass(frozen=True)
class EpisodeConfig:
    """Static settings of one closed-loop episode (hashable; a static argument).

    Attributes:
      robot: the robot (size, limits, control period ``dt``).
      dwa: the DWA step's settings.
      max_steps: control steps of the episode (the ``lax.scan`` length): the step budget,
        or with ``auto_budget`` its cap.
      goal_tolerance_m: distance to the goal that counts as arrival [m].
      subgoal_threshold_m: distance at which the guidance sub-goal switches to the next [m].
      guidance: how sub-goals are placed on the reference: "clear" (about every
        ``subgoal_spacing_m``, each moved into clearance; `gapjax.trajectory.clear_subgoals`),
        "equal_arc" (``num_subgoals`` at equal arc length) or "waypoints" (the pruned
        waypoints themselves, as the conventional pipeline tracks them).
      subgoal_spacing_m: nominal spacing of "clear" sub-goals [m].
      subgoal_margin_m: clearance beyond the robot radius that a "clear" sub-goal needs [m].
      num_subgoals: number of "equal_arc" sub-goals.
      max_subgoals: sub-goal slots of the padded reference (a static capacity).
      reference_points: points of the resampled reference polyline (a static size).
      progress_window_m: how far ahead along the reference the robot's progress may jump in
        one step [m] (a window, so that a path that folds back on itself is not skipped).
      stuck_steps, stuck_distance_m: an episode whose robot moved less than
        ``stuck_distance_m`` over ``stuck_steps`` steps ends as STUCK.
      clearance_field: the local world's clearance at cell centres (`gapjax.local.local_world`'s
        ``field``): "squares" (exact distance to the nearest obstacle square) or "bound".
      soft: drive with the DWA's soft (differentiable) choice instead of the hard one.
      chunk_steps: with the hard choice, steps run between checks for the end of the episode
        (the loop stops after the chunk in which every episode ended).
      lookahead_m: with "clear" or "equal_arc" sub-goals, each step steers to the furthest
        of the next sub-goals that lies within this distance and is seen from the robot
        through free space (`gapjax.trajectory.visible_subgoal`: the segment to it, and to
        each one before it, keeps ``subgoal_margin_m`` of clearance beyond the radius);
        the current one when the next is not; 0 steers to the current sub-goal always.
        Sub-goals still switch at ``subgoal_threshold_m``. "waypoints" guidance (the
        conventional pipeline's) tracks each waypoint in turn.
      max_recoveries: with the hard choice, recovery behaviours (rotate, back up, wait, in
        turn; `gapjax.episode.recovery`) an episode may run before a stall ends it as
        STUCK; 0 = none (a stall is STUCK at once, as with the soft choice always).
      blocked_steps: consecutive steps without an admissible DWA sample that start a
        recovery behaviour (a stall starts one too).
      rotate_steps, backup_steps, wait_steps: the step budgets of the three behaviours.
      backup_speed_m_s: reversing speed of the backup [m/s] (> 0; it reverses even when
        ``RobotConfig.v_min`` is 0, as nav2's backup behaviour does).
      crumb_spacing_m: spacing of the breadcrumbs of the driven path that the backup
        reverses to [m].
      reach_goal: while a step steers to the goal (the last sub-goal), the DWA's heading
        critic scores 1 every arc that passes within ``goal_tolerance_m`` of it
        (`gapjax.local.dwa_step`'s ``reach_m``), so that the robot drives through the goal
        instead of slowing to it (Fox et al.'s heading at the arc's end favours arcs that end
        at the goal: the speed falls to about distance / horizon). False = the heading at
        the arc's end always (Fox et al.).
      max_replans: with the hard choice in `gapjax.episode.run_in_batches`, new global plans
        an episode may ask for once its recovery behaviours are spent (from where the robot
        stands, on the map with the moving discs where they are then;
        `gapjax.episode.recovery`); each gives the behaviours again. `run_episode` (one
        scan, no host) does not replan.
      search_clearance: the global search's clearance cost weight
        (`gapjax.episode.PipelineConfig.clearance_weight`; >= 0, 0 = shortest paths).
      search_decay_m: its decay length [m] (`PipelineConfig.clearance_decay_m`).
      max_gap_fraction, passable_factor: the gap map's thresholds
        (`PipelineConfig.max_gap_fraction`, `passable_factor`: the paper's 1/6 of the map
        size and 1.5 robot widths).
      count_expanded: the global search reports ``expanded`` (`PipelineConfig.count_expanded`).
      auto_budget: each episode's step budget (`Reference.max_steps`) is `step_budget` of its
        reference's length (three times the time to drive it at full speed, and
        `SLACK_STEPS`), at most ``max_steps`` (the loop applies the cap); False =
        ``max_steps`` for every episode.

    The last six are settings of the episode's preparation: configs that differ only in them
    compare equal (one compiled closed loop for all of them).
    """

    robot: RobotConfig = RobotConfig()
    dwa: DWAConfig = DWAConfig()
    max_steps: int = 1000
    goal_tolerance_m: float = 0.2
    subgoal_threshold_m: float = 0.5
    guidance: str = "clear"
    subgoal_spacing_m: float = 1.0
    subgoal_margin_m: float = 0.1
    num_subgoals: int = 10
    max_subgoals: int = 64
    reference_points: int = 256
    progress_window_m: float = 1.5
    stuck_steps: int = 60
    stuck_distance_m: float = 0.1
    clearance_field: str = "squares"
    soft: bool = False
    chunk_steps: int = 50
    lookahead_m: float = 2.5
    max_recoveries: int = 3
    blocked_steps: int = 10
    rotate_steps: int = 20
    backup_steps: int = 20
    wait_steps: int = 20
    backup_speed_m_s: float = 0.15
    crumb_spacing_m: float = 0.25
    max_replans: int = 2
    reach_goal: bool = True
    # the preparation's settings: left out of equality and hashing, so that episodes which
    # differ only in them share the closed loop's compiled programs (which never read them)
    search_clearance: float = dataclasses.field(default=0.0, compare=False)
    search_decay_m: float = dataclasses.field(default=0.3, compare=False)
    max_gap_fraction: float = dataclasses.field(default=1.0 / 6.0, compare=False)
    passable_factor: float = dataclasses.field(default=1.5, compare=False)
    count_expanded: bool = dataclasses.field(default=False, compare=False)
    auto_budget: bool = dataclasses.field(default=False, compare=False)

    def __post_init__(self):
        for name in ("max_steps", "num_subgoals", "stuck_steps", "chunk_steps"):
            check.integer(self, name, low=1)
        for name in ("blocked_steps", "rotate_steps", "backup_steps", "wait_steps"):
            check.integer(self, name, low=1)
        check.integer(self, "max_recoveries", low=0)
        check.integer(self, "max_replans", low=0)
        check.number(self, "search_clearance", low=0)
        for name in ("backup_speed_m_s", "crumb_spacing_m", "search_decay_m"):
            check.number(self, name, positive=True)
        for name in ("max_gap_fraction", "passable_factor"):
            check.number(self, name, positive=True)
        check.integer(self, "max_subgoals", low=self.num_subgoals)
        check.integer(self, "reference_points", low=2)
        for name in ("goal_tolerance_m", "subgoal_threshold_m", "subgoal_spacing_m"):
            check.number(self, name, positive=True)
        for name in ("subgoal_margin_m", "progress_window_m", "stuck_distance_m", "lookahead_m"):
            check.number(self, name, low=0)
        if self.lookahead_m > 0 and self.subgoal_margin_m <= 0:
            raise ValueError("lookahead_m > 0 needs subgoal_margin_m > 0 (its visibility test)")
        check.one_of(self, "guidance", GUIDANCE)
        check.one_of(self, "clearance_field", FIELDS)
        check.one_of(self, "reach_goal", (False, True))
        check.one_of(self, "auto_budget", (False, True))
        if self.dwa.horizon_s < self.robot.stopping_horizon_s:
            raise ValueError(
                f"the DWA's horizon ({self.dwa.horizon_s} s) is shorter than the robot's"
                f" stopping horizon ({self.robot.stopping_horizon_s:.3g} s at v_max: one"
                " control period, then braking at a_max): it would drive at walls it cannot"
                " stop before; lengthen DWAConfig.horizon_s or lower RobotConfig.v_max"
            )

    @property
    def lookahead_slots(self) -> int:
        """Sub-goals after the current one that the lookahead considers."""
        return math.ceil(self.lookahead_m / self.subgoal_spacing_m) + 1

    @property
    def lookahead_points(self) -> int:
        """Points of each visibility test (at most ``subgoal_margin_m`` apart)."""
        return math.ceil(self.lookahead_m / self.subgoal_margin_m) + 1

    @property
    def duration_s(self) -> float:
        """The episode's time budget [s]."""
        return self.max_steps * self.robot.dt


SLACK_STEPS = 200  # steps `step_budget` adds


def step_budget(length_m: float, config: EpisodeConfig) -> int:
    """Steps to drive ``length_m`` three times over at full speed, plus `SLACK_STEPS`, rounded
    up to whole chunks (so that similar queries share a compiled program)."""
    steps = 3 * length_m / (config.robot.v_max * config.robot.dt) + SLACK_STEPS
    chunk = config.chunk_steps
    return int(math.ceil(steps / chunk) * chunk)
