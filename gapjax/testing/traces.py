"""Counting traces of jitted functions, through JAX's public compile log."""

from __future__ import annotations

import contextlib
import logging

import jax


class _Counter(logging.Handler):
    def __init__(self, name: str):
        super().__init__()
        self.pattern = f"Finished tracing {name} for jit"
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        if record.getMessage().startswith(self.pattern):
            self.count += 1


@contextlib.contextmanager
def count_traces(name: str):
    """Counts the traces of jitted functions named ``name`` inside the block.

    Yields an object whose ``count`` is the number of traces so far (a trace is what a
    recompile starts with). Uses `jax.log_compiles` and the log records it emits.

    Example::

        with count_traces("plan") as traces:
            plan(...)
        assert traces.count == 0
    """
    counter = _Counter(name)
    logger = logging.getLogger("jax")
    logger.addHandler(counter)
    try:
        with jax.log_compiles(True):
            yield counter
    finally:
        logger.removeHandler(counter)
