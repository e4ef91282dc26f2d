"""The local half (Sec 2.2): the robot model and the DWA's settings and weights."""

from gapjax.local.config import DWAConfig
from gapjax.local.robot import RobotConfig
from gapjax.local.weights import DWAWeights

__all__ = ["DWAConfig", "DWAWeights", "RobotConfig"]
