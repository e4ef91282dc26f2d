"""The DWA's critics, one file each, registered by name (`gapjax.local.critics.registry`). A
critic maps a `Context` to one raw term per sample (K,), >= 0, larger = better;
`gapjax.local.dwa` scales each (over the admissible samples or by its largest possible value)
and adds it, weighted by the `DWAWeights` field of its name, to the score (Eq 10)."""

from gapjax.local.critics import registry
from gapjax.local.critics.base import Context
from gapjax.local.critics.clearance import clearance_term
from gapjax.local.critics.gap import gap_term, guidance_angle
from gapjax.local.critics.heading import heading_error, heading_term
from gapjax.local.critics.registry import Critic
from gapjax.local.critics.velocity import velocity_term
from gapjax.local.critics.wall import wall_term

__all__ = [
    "Context",
    "Critic",
    "clearance_term",
    "gap_term",
    "guidance_angle",
    "heading_error",
    "heading_term",
    "registry",
    "velocity_term",
    "wall_term",
]
