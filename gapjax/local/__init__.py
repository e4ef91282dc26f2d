"""The local half (Sec 2.2): the unicycle model, the dynamic window and its samples, the
critics, and one DWA control step with hard and soft selection."""

from gapjax.local.config import DWAConfig
from gapjax.local.dwa import (
    TERMS,
    DWAResult,
    Scored,
    choose,
    dwa_step,
    recovery_command,
    score_samples,
    soft_choice,
    soft_command,
)
from gapjax.local.model import RobotState, Window, advance, arc_table, dynamic_window, wrap
from gapjax.local.predict import Prediction, admissible, predict
from gapjax.local.robot import RobotConfig
from gapjax.local.samples import Samples, window_samples
from gapjax.local.weights import DWAWeights
from gapjax.local.world import LocalWorld, clearance_at, local_world

__all__ = [
    "TERMS",
    "DWAConfig",
    "DWAResult",
    "DWAWeights",
    "LocalWorld",
    "Prediction",
    "RobotConfig",
    "RobotState",
    "Samples",
    "Scored",
    "Window",
    "admissible",
    "advance",
    "arc_table",
    "choose",
    "clearance_at",
    "dwa_step",
    "dynamic_window",
    "local_world",
    "predict",
    "recovery_command",
    "score_samples",
    "soft_choice",
    "soft_command",
    "window_samples",
    "wrap",
]
