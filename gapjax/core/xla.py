"""XLA flags for processes whose speed depends on them (set before JAX starts its backend)."""

from __future__ import annotations

import os

# XLA:CPU routes a reduction over gathered values through a "YNN" fusion that writes every
# gather out first; with those fusions off the DWA's scoring runs about 2x faster
# (``docs/decisions.md``). A process flag: it applies to everything the process compiles.
NO_YNN_FUSION = "--xla_cpu_experimental_ynn_fusion_type="


def add_xla_flag(flag: str, environ=None) -> None:
    """Appends ``flag`` to ``XLA_FLAGS`` in ``environ`` (default: this process's
    environment) unless it is there. Takes effect only before JAX initializes its backend."""
    environ = os.environ if environ is None else environ
    flags = environ.get("XLA_FLAGS", "")
    if flag not in flags.split():
        environ["XLA_FLAGS"] = f"{flags} {flag}".strip()
