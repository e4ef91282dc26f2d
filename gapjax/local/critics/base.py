"""What every critic reads."""

from __future__ import annotations

from typing import NamedTuple

import jax

from gapjax.local.model import RobotState
from gapjax.local.predict import Prediction
from gapjax.local.samples import Samples
from gapjax.local.weights import DWAWeights
from gapjax.local.world import LocalWorld


class Context(NamedTuple):
    """One DWA step's inputs and its predicted arcs (a pytree).

    Attributes:
      state: the robot's `RobotState`.
      subgoal_xy: (2,) the sub-goal [m] the step steers to.
      world: the `LocalWorld`.
      samples: the `Samples`.
      prediction: the samples' `Prediction`.
      weights: the `DWAWeights` (the gap critic reads its utility weights).
      guidance_yaw: () the gap term's guidance angle [rad] (`guidance_angle`; 0 when no gap
        is seen).
      gap_seen: () bool, whether any gap region is seen this step.
      reach_m: () distance [m] within which an arc counts as reaching the sub-goal (the
        heading critic then scores it 1), or None: the heading at the arc's end only.
    """

    state: RobotState
    subgoal_xy: jax.Array
    world: LocalWorld
    samples: Samples
    prediction: Prediction
    weights: DWAWeights
    guidance_yaw: jax.Array
    gap_seen: jax.Array
    reach_m: jax.Array | None = None
