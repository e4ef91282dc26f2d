"""Set-up of a Dask worker process that runs sweep tasks: ``dask worker --preload
gapjax.sweep.worker`` (`gapjax.sweep.run_sweep` preloads it into its LocalCluster's workers).

It pins the worker to one core before anything starts JAX's backend, so that XLA runs one
thread and the workers of a machine do not compete for its cores. It imports nothing heavy.
"""

from __future__ import annotations

import os

_PINNED: list[int] = []  # the core this process runs on, once pinned


def pin_worker(name=None) -> None:
    """Pins this process to one core, once: worker ``name`` ``k`` (an int, as a
    `LocalCluster` names them) to core ``k`` mod the cores it may use, another by its process
    id. Where the platform cannot pin, nothing happens."""
    if _PINNED or not hasattr(os, "sched_setaffinity"):
        return
    if name is None:
        try:
            from distributed import get_worker

            name = get_worker().name
        except (ImportError, ValueError):
            name = None
    cores = sorted(os.sched_getaffinity(0))
    index = name if isinstance(name, int) else os.getpid()
    core = cores[index % len(cores)]
    os.sched_setaffinity(0, {core})
    _PINNED.append(core)


def dask_setup(worker) -> None:
    """Dask's preload hook: pins the starting worker (`pin_worker`)."""
    pin_worker(worker.name)
