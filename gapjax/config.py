"""Static, hashable settings shared by several stages (Python scalars only).

A field here fixes a shape, a loop count or a unit convention; anything swept or
differentiated is an array leaf of a ``*Weights`` pytree instead (see the stage modules).
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """A disc-shaped differential-drive (unicycle) robot, Eq 12-16.

    Attributes:
      radius_m: footprint radius [m] (0 = a point robot); the width is ``2 * radius_m``.
      v_max: forward speed limit [m/s] (no reverse by default: ``v_min = 0``).
      v_min: lowest forward speed [m/s].
      w_max: yaw-rate limit [rad/s].
      a_max: linear acceleration limit [m/s^2].
      alpha_max: yaw acceleration limit [rad/s^2].
      dt: control period [s].
    """

    radius_m: float = 0.25
    v_max: float = 1.0
    v_min: float = 0.0
    w_max: float = 1.5
    a_max: float = 1.0
    alpha_max: float = 3.0
    dt: float = 0.1

    def __post_init__(self):
        if not (isinstance(self.radius_m, int | float) and 0 <= self.radius_m < float("inf")):
            raise ValueError(f"RobotConfig.radius_m must be finite and >= 0, got {self.radius_m}")
        positive = ("v_max", "w_max", "a_max", "alpha_max", "dt")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and value > 0 and value < float("inf")):
                raise ValueError(
                    f"RobotConfig.{name} must be a positive finite number, got {value}"
                )
        if not 0 <= self.v_min <= self.v_max:
            raise ValueError(
                f"need 0 <= v_min <= v_max, got v_min={self.v_min}, v_max={self.v_max}"
            )

    @property
    def width_m(self) -> float:
        return 2.0 * self.radius_m


@dataclasses.dataclass(frozen=True)
class DWAConfig:
    """Static settings of the DWA local planner and its closed loop (Eq 7-16, Sec 2.2.2).

    Attributes:
      num_v, num_w: samples of the dynamic window along v and w (``num_v * num_w`` arcs are
        scored at once with ``vmap``).
      horizon_s: prediction horizon of each constant-(v, w) arc [s].
      max_steps: closed-loop steps of one episode (a ``lax.scan`` length).
      subgoal_threshold_m: distance at which the guidance sub-goal switches to the next [m].
      goal_tolerance_m: distance to the goal that counts as arrival [m].
    """

    num_v: int = 21
    num_w: int = 41
    horizon_s: float = 2.0
    max_steps: int = 400
    subgoal_threshold_m: float = 0.5
    goal_tolerance_m: float = 0.2

    def __post_init__(self):
        for name in ("num_v", "num_w", "max_steps"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"DWAConfig.{name} must be a positive int, got {value!r}")
        for name in ("horizon_s", "subgoal_threshold_m", "goal_tolerance_m"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0 < value < float("inf")):
                raise ValueError(f"DWAConfig.{name} must be positive and finite, got {value!r}")

    @property
    def num_samples(self) -> int:
        return self.num_v * self.num_w
