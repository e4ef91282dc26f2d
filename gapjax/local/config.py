"""Static settings of one DWA control step (Eq 7-16)."""

from __future__ import annotations

import dataclasses
import math

from gapjax.core import validate as check
from gapjax.local.robot import RobotConfig

SCORERS = ("gap", "pythonrobotics")
ARCS = ("exact", "euler")
ADMISSIBILITY = ("horizon", "braking")
GAP_REWARDS = ("bounded", "reciprocal")
NORMALIZE = ("window", "fixed")
CLEARANCE_SCALES = ("window", "cap")
LOOKUPS = ("auto", "points")
CRITICS = ("heading", "clearance", "velocity", "gap", "wall")


@dataclasses.dataclass(frozen=True)
class DWAConfig:
    """Static settings of one DWA control step (Eq 7-16); the closed loop's are in
    `gapjax.episode.EpisodeConfig`.

    Attributes:
      num_v, num_w: the regular grid of samples over the dynamic window (endpoints
        included); one more sample is the current command, so ``num_v * num_w + 1`` arcs are
        scored at once.
      horizon_s: prediction horizon of each constant-(v, w) arc [s]: at least the robot's
        `RobotConfig.stopping_horizon_s` (the closed loop checks it), so that the robot can
        always brake along the arc it chose; longer arcs reach obstacles the robot need not
        avoid yet, and in clutter it drives slower (docs/decisions.md, "The DWA's horizon").
      horizon_steps: points checked along each arc (every ``horizon_s / horizon_steps`` s;
        keep that at most the control period, or a moving disc can pass between two points
        unseen, as can a wall corner at speed).
      arc: "exact" (closed-form circular arcs) or "euler" (Eq 14-16 read literally, stepped
        as PythonRobotics does); see `gapjax.local.model`.
      scorer: "gap" (Eq 10: the weighted sum of the ``critics``' terms, the highest total
        wins) or "pythonrobotics" (the conventional DWA: to-goal, speed and obstacle costs,
        the lowest total wins).
      critics: the critics scorer "gap" sums (names registered in
        `gapjax.local.critics.registry`, each weighted by the `DWAWeights` field of its
        name); the pipelines set theirs (`gapjax.episode.pipelines.LOCAL_PARTS`).
      wall_decay_m: decay length of the near-wall penalty, exp(-clearance / decay) [m].
      normalize: how scorer "gap" scales its terms to [0, 1]: "window" (each divided by its
        largest value over the admissible samples, as Fox et al. do) or "fixed" (by its
        largest possible value: clearance by ``clearance_cap_m``, speed by v_max, the
        reciprocal gap reward by 1 / ``gap_eps``; heading and the bounded gap reward are in
        [0, 1] already).
      clearance_scale: with ``normalize="window"``, how the clearance term is scaled:
        "window" (by its largest value over the admissible samples, like the other terms) or
        "cap" (by ``clearance_cap_m``, so that it weighs metres, not shares of the best arc).
      admissibility: "horizon" (a sample whose arc comes within the robot radius plus
        ``margin_m`` of an obstacle anywhere on the horizon is out) or "braking" (Fox et al.
        1997: out when the robot could not stop before the first such point,
        v > sqrt(2 a_max d)).
      clearance_cap_m: clearances above this count as this much (the clearance term).
      sensor_range_m: gap regions whose middle point is farther than this are not seen.
      gap_reward: Eq 11's reward of a sample heading d away from the guidance angle:
        "bounded" ((pi - |d|) / pi) or "reciprocal" (the paper's 1 / (|d| + gap_eps)).
      gap_eps: guard of the reciprocal reward [rad].
      lookup: how the arcs' clearance is read from the map: "auto" (from one small block
        per yaw rate and step where the world's `CellFloor` makes that pay and the world has
        no discs, `gapjax.local.blocks`; else one lookup per point) or "points" (one lookup
        per point always). Both give the same values, up to the float rounding of XLA's
        multiply-adds, which it may order differently in different programs.
      margin_m: safety margin [m]: the arcs' clearance is measured from a robot this much
        larger than ``RobotConfig.radius_m`` (admissibility and the clearance term), so that
        the chosen arc keeps the margin and float rounding cannot graze a wall (with no
        margin, a float32 episode crept along a wall at 1 mm and touched it).
      disc_dwell_s: how long [s] past the horizon each arc's end point must stay clear of
        the moving discs (checked ``step_s`` apart), as if the robot stopped there: an arc
        that ends in a disc's way is out before the disc arrives. 0 (the default): the
        horizon's points only (docs/decisions.md, "Moving discs past the horizon").
    """

    num_v: int = 64
    num_w: int = 64
    horizon_s: float = 0.8
    horizon_steps: int = 8
    arc: str = "exact"
    scorer: str = "gap"
    critics: tuple[str, ...] = CRITICS
    wall_decay_m: float = 0.1
    normalize: str = "window"
    clearance_scale: str = "cap"
    admissibility: str = "horizon"
    clearance_cap_m: float = 1.0
    sensor_range_m: float = 5.0
    gap_reward: str = "bounded"
    gap_eps: float = 0.1
    lookup: str = "auto"
    margin_m: float = 0.01
    disc_dwell_s: float = 0.0

    def __post_init__(self):
        for name in ("num_v", "num_w"):
            check.integer(self, name, low=2)
        check.integer(self, "horizon_steps", low=1)
        for name in ("horizon_s", "clearance_cap_m", "sensor_range_m", "gap_eps", "wall_decay_m"):
            check.number(self, name, positive=True)
        check.number(self, "margin_m", low=0)
        check.number(self, "disc_dwell_s", low=0)
        check.one_of(self, "arc", ARCS)
        check.one_of(self, "scorer", SCORERS)
        check.one_of(self, "normalize", NORMALIZE)
        check.one_of(self, "clearance_scale", CLEARANCE_SCALES)
        check.one_of(self, "admissibility", ADMISSIBILITY)
        check.one_of(self, "gap_reward", GAP_REWARDS)
        check.one_of(self, "lookup", LOOKUPS)
        _check_critics(self.critics)

    @property
    def disc_dwell_steps(self) -> int:
        """Points past the horizon at which the arcs' end points are checked against the
        discs: ``disc_dwell_s`` in whole ``step_s``, rounded up."""
        return math.ceil(self.disc_dwell_s / self.step_s - 1e-9)

    @property
    def num_samples(self) -> int:
        """Arcs scored per step: the grid plus the current command."""
        return self.num_v * self.num_w + 1

    @property
    def step_s(self) -> float:
        """Time between the points checked along an arc [s]."""
        return self.horizon_s / self.horizon_steps


def horizon_points(horizon_s: float, period_s: float) -> int:
    """Points of an arc held for ``horizon_s`` [s] when they are checked one control period
    ``period_s`` [s] apart (at least 1): the ``horizon_steps`` that goes with ``horizon_s``."""
    return max(1, round(horizon_s / period_s))


def robot_horizon(robot: RobotConfig) -> dict:
    """``horizon_s`` and ``horizon_steps`` for ``robot`` when the user gave none: the default
    horizon, or the robot's `RobotConfig.stopping_horizon_s` rounded up to whole control
    periods where that is longer (a faster robot looks further ahead), its points one
    control period apart."""
    periods = math.ceil(robot.stopping_horizon_s / robot.dt - 1e-9)
    horizon_s = max(DWAConfig.horizon_s, periods * robot.dt)
    return {"horizon_s": horizon_s, "horizon_steps": horizon_points(horizon_s, robot.dt)}


def _check_critics(critics) -> None:
    """A non-empty tuple of distinct names (whether each is registered is checked when the
    step is traced: the registry lives with the critics, which import this module)."""
    if not isinstance(critics, tuple) or not critics:
        raise ValueError(f"DWAConfig.critics must be a non-empty tuple of names, got {critics!r}")
    if not all(isinstance(name, str) for name in critics) or len(set(critics)) != len(critics):
        raise ValueError(f"DWAConfig.critics must be distinct names, got {critics!r}")
