"""The DWA's critics, one file each. A critic maps a `Context` to one raw term per sample
(K,), >= 0, larger = better; `gapjax.local.dwa` normalizes each over the admissible samples
and adds it, weighted, to the score (Eq 10)."""

from gapjax.local.critics.base import Context
from gapjax.local.critics.clearance import clearance_term
from gapjax.local.critics.gap import gap_term, guidance_angle
from gapjax.local.critics.heading import heading_error, heading_term
from gapjax.local.critics.velocity import velocity_term

__all__ = [
    "Context",
    "clearance_term",
    "gap_term",
    "guidance_angle",
    "heading_error",
    "heading_term",
    "velocity_term",
]
