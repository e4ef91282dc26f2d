"""The gap map (Sec 2.1, Fig 1b): gap cells, obstacle labels and gap regions."""

from gapjax.gaps.config import GapConfig
from gapjax.gaps.gapmap import BORDER_LABEL, GapMap, gap_map, obstacle_labels, regions_to_records

__all__ = [
    "BORDER_LABEL",
    "GapConfig",
    "GapMap",
    "gap_map",
    "obstacle_labels",
    "regions_to_records",
]
