"""The robot: a disc-shaped differential-drive (unicycle) robot's size and limits (Eq 12-16)."""

from __future__ import annotations

import dataclasses

from gapjax.core import validate as check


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
        check.number(self, "radius_m", low=0)
        for name in ("v_max", "w_max", "a_max", "alpha_max", "dt"):
            check.number(self, name, positive=True)
        check.number(self, "v_min", low=0)
        if not self.v_min <= self.v_max:
            raise ValueError(
                f"need 0 <= v_min <= v_max, got v_min={self.v_min}, v_max={self.v_max}"
            )

    @property
    def stopping_horizon_s(self) -> float:
        """The time at ``v_max`` [s] that covers the distance the robot needs to stop from
        it: one control period at ``v_max`` (the command just chosen), then braking at
        ``a_max`` (v_max^2 / (2 a_max), covered at v_max in v_max / (2 a_max)). A DWA whose
        arcs are checked clear for at least this long can brake along the last one it chose
        (`gapjax.local.recovery_command`), where the window can keep that arc's curvature
        while braking (|w / v| <= alpha_max / a_max)."""
        return self.dt + self.v_max / (2.0 * self.a_max)

    @property
    def width_m(self) -> float:
        return 2.0 * self.radius_m
