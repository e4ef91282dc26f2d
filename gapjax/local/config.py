"""Static settings of the DWA local planner and its closed loop (Eq 7-16, Sec 2.2.2)."""

from __future__ import annotations

import dataclasses

from gapjax.core import validate as check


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
            check.integer(self, name, low=1)
        for name in ("horizon_s", "subgoal_threshold_m", "goal_tolerance_m"):
            check.number(self, name, positive=True)

    @property
    def num_samples(self) -> int:
        return self.num_v * self.num_w
