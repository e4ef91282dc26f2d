"""The local half (Sec 2.2): the unicycle model, the dynamic window and its samples, the
critics, and one DWA control step with hard and soft selection; scripted moving discs."""

from gapjax.local.config import DWAConfig
from gapjax.local.discs import Discs, disc_centers, disc_clearance, make_discs, pad_discs
from gapjax.local.dwa import (
    DWAResult,
    Scored,
    choose,
    dwa_step,
    recovery_command,
    score_samples,
    soft_choice,
    soft_command,
    term_names,
)
from gapjax.local.model import RobotState, Window, advance, arc_table, dynamic_window, wrap
from gapjax.local.predict import Prediction, admissible, predict
from gapjax.local.robot import RobotConfig
from gapjax.local.samples import Samples, window_samples
from gapjax.local.weights import DWAWeights, Temperatures
from gapjax.local.world import LocalWorld, at_time, clearance_at, clearance_now, local_world

__all__ = [
    "DWAConfig",
    "DWAResult",
    "DWAWeights",
    "Temperatures",
    "Discs",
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
    "at_time",
    "choose",
    "clearance_at",
    "clearance_now",
    "disc_centers",
    "disc_clearance",
    "dwa_step",
    "dynamic_window",
    "local_world",
    "make_discs",
    "pad_discs",
    "predict",
    "recovery_command",
    "score_samples",
    "soft_choice",
    "soft_command",
    "term_names",
    "window_samples",
    "wrap",
]
