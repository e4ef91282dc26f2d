"""Search engines by name: each engine module registers one `Engine`; `plan` looks it up.

An engine is a function ``search(problem, config, dtype, tol) -> SearchOutcome`` (see
`gapjax.search.base`) plus what it supports. Adding an engine is one module that calls
`register` and one import in `gapjax.search.plan`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple


class Engine(NamedTuple):
    """One search engine and what it supports.

    Attributes:
      name: the `AStarConfig.engine` value that selects it.
      search: ``search(problem, config, dtype, tol) -> SearchOutcome`` for one query.
      modes: the `AStarConfig.mode` values it runs ("classical", "gap").
      direction_pruning: it applies Sec 2.1.2's move pruning.
      eq6: it applies Eq 6's dynamic weight (a heuristic that changes during the search).
    """

    name: str
    search: Callable
    modes: tuple[str, ...]
    direction_pruning: bool
    eq6: bool


_ENGINES: dict[str, Engine] = {}


def register(engine: Engine) -> Engine:
    """Adds ``engine`` under its name (once per name)."""
    if engine.name in _ENGINES:
        raise ValueError(f"a search engine named {engine.name!r} is registered already")
    _ENGINES[engine.name] = engine
    return engine


def names() -> tuple[str, ...]:
    """Registered engine names, in registration order."""
    return tuple(_ENGINES)


def get(name: str) -> Engine:
    """The engine registered as ``name``."""
    if name not in _ENGINES:
        raise ValueError(f"AStarConfig.engine must be one of {names()}, got {name!r}")
    return _ENGINES[name]


def check_support(config) -> None:
    """Raises ValueError when ``config.engine`` cannot run the rest of ``config``."""
    engine = get(config.engine)
    if config.mode not in engine.modes:
        raise ValueError(f"AStarConfig: engine={engine.name!r} runs mode {engine.modes} only")
    if config.direction_pruning and not engine.direction_pruning:
        raise ValueError(f"AStarConfig: engine={engine.name!r} does not support direction_pruning")
