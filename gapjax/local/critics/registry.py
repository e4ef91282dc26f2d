"""DWA critics by name: each critic module registers one `Critic`; `gapjax.local.dwa` scores
the critics `DWAConfig.critics` names, each weighted by the `DWAWeights` field of its name.

A critic's term is ``term(context, robot, config) -> (K,)``: one raw value per sample, >= 0,
larger = better. Adding a critic is one module that calls `register`, one import in
`gapjax.local.critics`, and a `DWAWeights` field of its name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple


def _always(config) -> bool:
    return True


class Critic(NamedTuple):
    """One DWA critic.

    Attributes:
      name: the `DWAConfig.critics` entry that selects it and the `DWAWeights` field that
        weighs it.
      term: ``term(context, robot, config) -> (K,)`` raw values, >= 0, larger = better.
      scale: ``scale(robot, config) -> float``, the largest possible raw value: the term is
        divided by it under ``normalize="fixed"``, and whenever ``by_window`` is False.
      by_window: ``by_window(config) -> bool``: under ``normalize="window"``, whether the
        term is divided by its largest value over the admissible samples (Fox et al.'s
        normalization) rather than by ``scale``.
    """

    name: str
    term: Callable
    scale: Callable
    by_window: Callable = _always


_CRITICS: dict[str, Critic] = {}


def register(critic: Critic) -> Critic:
    """Adds ``critic`` under its name (once per name)."""
    if critic.name in _CRITICS:
        raise ValueError(f"a DWA critic named {critic.name!r} is registered already")
    _CRITICS[critic.name] = critic
    return critic


def names() -> tuple[str, ...]:
    """Registered critic names, in registration order."""
    return tuple(_CRITICS)


def get(name: str) -> Critic:
    """The critic registered as ``name``."""
    if name not in _CRITICS:
        raise ValueError(f"DWAConfig.critics: unknown critic {name!r}; known: {names()}")
    return _CRITICS[name]
