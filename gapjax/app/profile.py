"""``--profile``: where a command's wall time went (import, load, compile, run).

- import: from the process's start to the command's entry (Python, JAX, gapjax);
- load: reading the map file (`Profile.phase`);
- compile: JAX's tracing, lowering and XLA compiling, or loading a program from the
  persistent cache instead (summed from `jax.monitoring`'s duration events);
- run: the rest of the command (computing, printing, writing figures).
"""

from __future__ import annotations

import contextlib
import os
import sys
import time

import jax

# jax.monitoring's duration events of a compile (jax/_src/dispatch.py)
TRACE_EVENT = "/jax/core/compile/jaxpr_trace_duration"
LOWER_EVENT = "/jax/core/compile/jaxpr_to_mlir_module_duration"
BACKEND_EVENT = "/jax/core/compile/backend_compile_duration"  # cache loads included
CACHE_HIT_EVENT = "/jax/compilation_cache/cache_hits"


def seconds_since_process_start() -> float | None:
    """Wall seconds since this process started (Linux ``/proc``), or None elsewhere."""
    try:
        with open("/proc/self/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        with open("/proc/uptime") as uptime:
            up_s = float(uptime.read().split()[0])
    except (OSError, ValueError, IndexError):
        return None
    ticks = os.sysconf("SC_CLK_TCK")
    return max(0.0, up_s - int(fields[19]) / ticks)  # field 22 of stat: start time in ticks


class Profile:
    """Collects a command's time split; `report` formats it. Listeners are registered once
    per instance (`start`), so make one per process."""

    def __init__(self):
        self.import_s = None
        self.load_s = 0.0
        self.compile = {TRACE_EVENT: 0.0, LOWER_EVENT: 0.0, BACKEND_EVENT: 0.0}
        self.programs = 0  # backend compiles, cache loads included
        self.cache_hits = 0
        self._t0 = None

    def start(self) -> None:
        """Marks the command's entry and starts listening to JAX's compile events."""
        self.import_s = seconds_since_process_start()
        self._t0 = time.perf_counter()
        jax.monitoring.register_event_duration_secs_listener(self._on_duration)
        jax.monitoring.register_event_listener(self._on_event)

    def _on_duration(self, event: str, duration_s: float, **_) -> None:
        if event in self.compile:
            self.compile[event] += duration_s
        self.programs += event == BACKEND_EVENT

    def _on_event(self, event: str, **_) -> None:
        self.cache_hits += event == CACHE_HIT_EVENT

    @contextlib.contextmanager
    def phase(self):
        """Counts the time of the ``with`` block as load time."""
        start = time.perf_counter()
        try:
            yield
        finally:
            self.load_s += time.perf_counter() - start

    def split(self) -> dict:
        """The time split so far [s]: import, load, compile, run, total (import None when the
        process start is unknown)."""
        elapsed = time.perf_counter() - self._t0
        compile_s = sum(self.compile.values())
        run_s = max(0.0, elapsed - self.load_s - compile_s)
        total = elapsed + (self.import_s or 0.0)
        return {
            "import_s": self.import_s,
            "load_s": self.load_s,
            "compile_s": compile_s,
            "run_s": run_s,
            "total_s": total,
            "trace_s": self.compile[TRACE_EVENT],
            "lower_s": self.compile[LOWER_EVENT],
            "xla_s": self.compile[BACKEND_EVENT],
            "programs": self.programs,
            "cache_hits": self.cache_hits,
        }

    def report(self, stream=None) -> None:
        """Writes the split as one line to ``stream`` (default stderr)."""
        s = self.split()
        imported = "?" if s["import_s"] is None else f"{s['import_s']:.2f}"
        print(
            f"profile: import {imported} s, load {s['load_s']:.2f} s, "
            f"compile {s['compile_s']:.2f} s (trace {s['trace_s']:.2f}, lower "
            f"{s['lower_s']:.2f}, XLA or cache {s['xla_s']:.2f}; {s['programs']} programs, "
            f"{s['cache_hits']} from the cache), run {s['run_s']:.2f} s, "
            f"total {s['total_s']:.2f} s",
            file=stream or sys.stderr,
        )
