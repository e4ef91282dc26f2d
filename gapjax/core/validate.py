"""Eager validators for static configs and traced weights (Python, outside `jit`).

Each check reads field ``name`` of ``owner`` (a frozen dataclass, usually ``self`` in
``__post_init__``) and raises ValueError with a message that names the class and field, e.g.
``AStarConfig.band must be a finite number >= 0, got nan``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


def _label(owner, name: str) -> str:
    return f"{type(owner).__name__}.{name}"


def is_real(value) -> bool:
    """True for a Python or numpy real number (not bool)."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


def one_of(owner, name: str, choices) -> None:
    """``owner.name`` is one of ``choices``."""
    value = getattr(owner, name)
    if value not in choices:
        raise ValueError(f"{_label(owner, name)} must be one of {tuple(choices)}, got {value!r}")


def integer(owner, name: str, low: int = 1, optional: bool = False) -> None:
    """``owner.name`` is an int >= ``low`` (or None when ``optional``)."""
    value = getattr(owner, name)
    if optional and value is None:
        return
    if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < low:
        extra = " or None" if optional else ""
        raise ValueError(f"{_label(owner, name)} must be an int >= {low}{extra}, got {value!r}")


def number(owner, name: str, low: float | None = None, positive: bool = False) -> None:
    """``owner.name`` is a finite real number, > 0 when ``positive``, >= ``low`` if given."""
    value = getattr(owner, name)
    ok = is_real(value) and math.isfinite(value)
    ok = ok and (not positive or value > 0) and (low is None or value >= low)
    if not ok:
        bound = " > 0" if positive else "" if low is None else f" >= {low}"
        raise ValueError(f"{_label(owner, name)} must be a finite number{bound}, got {value!r}")


def validate_weights(weights: NamedTuple, name: str | None = None) -> None:
    """Every leaf of the ``weights`` NamedTuple is a finite real scalar or array.

    Called at public entry points so that a NaN weight is reported by name instead of
    propagating through a jitted search or rollout.
    """
    label = name or type(weights).__name__
    for field, value in zip(weights._fields, weights, strict=True):
        array = np.asarray(value)
        if not np.issubdtype(array.dtype, np.number) or np.iscomplexobj(array):
            raise ValueError(f"{label}.{field} must be a real number, got {value!r}")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{label}.{field} must be finite, got {array}")
