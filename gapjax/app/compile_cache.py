"""JAX's persistent compilation cache for the command line.

A ``gapjax`` command compiles its programs once per (shapes, static settings); with the cache
on, a later call that needs the same programs loads them from disk instead. The command line
turns it on unless ``--no-cache`` is given; the library never does (see docs/command_line.md,
"Start-up and the compilation cache", for turning it on in a script or notebook).

The folder is ``$GAPJAX_JAX_CACHE`` when that is set (an empty value turns the cache off),
else JAX's own ``JAX_COMPILATION_CACHE_DIR`` when that is set, else
``$XDG_CACHE_HOME/gapjax/jax`` (``~/.cache/gapjax/jax``).
"""

from __future__ import annotations

import os
import pathlib

import jax

CACHE_ENV = "GAPJAX_JAX_CACHE"


def default_cache_dir(environ=None) -> pathlib.Path | None:
    """The command line's cache folder (module docstring), or None when it is turned off."""
    environ = os.environ if environ is None else environ
    if CACHE_ENV in environ:
        value = environ[CACHE_ENV]
        return pathlib.Path(value).expanduser() if value else None
    if environ.get("JAX_COMPILATION_CACHE_DIR"):
        return pathlib.Path(environ["JAX_COMPILATION_CACHE_DIR"]).expanduser()
    base = environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache"
    return pathlib.Path(base).expanduser() / "gapjax" / "jax"


def enable_compilation_cache(folder: pathlib.Path | str) -> None:
    """Stores every program this process compiles in ``folder`` (and loads it from there next
    time), however short its compile. Call before the first compile: JAX opens its cache
    once per process."""
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
