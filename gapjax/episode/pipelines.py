"""The hybrid pipelines (Sec 3.2) and their ablations, each a choice of four parts."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import NamedTuple

import jax.numpy as jnp

from gapjax.local.config import DWAConfig
from gapjax.local.weights import DWAWeights


class Parts(NamedTuple):
    """What a pipeline uses at each stage.

    Attributes:
      search: "gap" (the gap-weighted A*) or "classical" (exact octile A*).
      pruning: "gap" (gap-point path optimization) or "sight" (line-of-sight pruning).
      reference: "trajectory" (the quintic through the waypoints) or "waypoints" (the
        pruned polyline itself).
      local: a key of `LOCAL_PARTS`: "gap" (Eq 10 with the gap term and the near-wall
        penalty, `DWAWeights.paper`), "no_gap" (the same without the gap term), "classical"
        (Fox et al.'s Eq 10, `DWAWeights.classical`) or "pythonrobotics" (the conventional
        DWA's costs, `DWAWeights.pythonrobotics`).
      guidance: sub-goal placement override ("waypoints": the pruned waypoints), or None
        for `gapjax.episode.EpisodeConfig.guidance`.
    """

    search: str
    pruning: str
    reference: str
    local: str
    guidance: str | None = None


PIPELINES = {
    "gap": Parts("gap", "gap", "trajectory", "gap"),
    # the paper's baseline: classical A*, its line-of-sight waypoints tracked by a classical
    # (Fox et al.) DWA
    "conventional": Parts("classical", "sight", "waypoints", "classical", "waypoints"),
    # the same with PythonRobotics' DWA costs
    "conventional_pythonrobotics": Parts(
        "classical", "sight", "waypoints", "pythonrobotics", "waypoints"
    ),
    # the gap pipeline with one gap part switched off
    "no_gap_search": Parts("classical", "gap", "trajectory", "gap"),
    "no_gap_pruning": Parts("gap", "sight", "trajectory", "gap"),
    "no_trajectory": Parts("gap", "gap", "waypoints", "gap"),
    "no_gap_dwa": Parts("gap", "gap", "trajectory", "no_gap"),
    # the conventional pipeline with the gap pipeline's sub-goals ("clear", placed in
    # clearance along the reference) instead of its waypoints: the part no ablation removes
    "conventional_clear": Parts("classical", "sight", "waypoints", "classical"),
}


class LocalPart(NamedTuple):
    """A pipeline's DWA: its scorer, its critics (scorer "gap") and its default weights.

    Attributes:
      scorer: the `DWAConfig.scorer`.
      critics: the `DWAConfig.critics` (unused by scorer "pythonrobotics").
      weights: ``weights(dtype) -> DWAWeights``, the default weights.
    """

    scorer: str
    critics: tuple[str, ...]
    weights: Callable


def _paper_without_gap(dtype) -> DWAWeights:
    return DWAWeights.paper(dtype)._replace(gap=jnp.asarray(0.0, dtype))


FOX = ("heading", "clearance", "velocity")  # Eq 10 without the gap term (Fox et al. 1997)
LOCAL_PARTS = {
    "gap": LocalPart("gap", (*FOX, "gap", "wall"), DWAWeights.paper),
    "no_gap": LocalPart("gap", (*FOX, "wall"), _paper_without_gap),
    "classical": LocalPart("gap", FOX, DWAWeights.classical),
    "pythonrobotics": LocalPart("pythonrobotics", FOX, DWAWeights.pythonrobotics),
}


def parts(pipeline: str) -> Parts:
    """The `Parts` of a pipeline name (a key of `PIPELINES`)."""
    if pipeline not in PIPELINES:
        raise ValueError(f"pipeline must be one of {tuple(PIPELINES)}, got {pipeline!r}")
    return PIPELINES[pipeline]


def pipeline_weights(pipeline: str, dtype=jnp.float32) -> DWAWeights:
    """The default `DWAWeights` of a pipeline's local part."""
    return LOCAL_PARTS[parts(pipeline).local].weights(dtype)


def pipeline_dwa(pipeline: str, dwa: DWAConfig) -> DWAConfig:
    """``dwa`` with the scorer and the critics of the pipeline's local part."""
    local = LOCAL_PARTS[parts(pipeline).local]
    return dataclasses.replace(dwa, scorer=local.scorer, critics=local.critics)
