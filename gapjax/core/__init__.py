"""Shared foundations: status codes, validators, grid operations, component labelling."""

from gapjax.core.components import label_components, label_disjoint
from gapjax.core.grid_ops import DIRECTIONS, SQRT2, grid_metric, moves, shift
from gapjax.core.status import Status, status_name
from gapjax.core.validate import validate_weights

__all__ = [
    "DIRECTIONS",
    "SQRT2",
    "Status",
    "grid_metric",
    "label_components",
    "label_disjoint",
    "moves",
    "shift",
    "status_name",
    "validate_weights",
]
