"""Running a sweep: its episodes planned, the rows already in its folder skipped, the others
run in this process or as tasks on a Dask cluster, rows written a chunk at a time.

In this process each group (one compiled program) runs as one stream of episodes through
one batch of slots, and every ``chunk_size`` episodes that end are a rows file. On Dask a
task is a chunk of ``chunk_size`` episodes, its rows one file.

With ``workers`` a `dask.distributed.LocalCluster` of that many single-threaded worker
processes runs the chunks (XLA's flags in their environment before they import jax, each
pinned to a core by `gapjax.sweep.worker`); with
``scheduler`` the chunks go to an existing cluster at that address. Either way the chunks
are futures collected with ``as_completed``; a chunk whose worker dies is run again by Dask
(``retries`` more times when it fails), and only this process writes rows.
"""

from __future__ import annotations

import os
import sys
import time
from typing import NamedTuple

from tqdm import tqdm

from gapjax.core.xla import NO_YNN_FUSION, add_xla_flag
from gapjax.sweep.errors import SweepError
from gapjax.sweep.execute import run_task, stream_task
from gapjax.sweep.plan import chunks, episodes
from gapjax.sweep.spec import Spec
from gapjax.sweep.store import open_store

DEFAULT_CHUNK = 64  # episodes per chunk
# XLA:CPU flags of a worker process: one thread (a worker per core does the parallelism)
WORKER_XLA_FLAGS = (
    NO_YNN_FUSION,
    "--xla_cpu_multi_thread_eigen=false",
    "intra_op_parallelism_threads=1",
)


class SweepResult(NamedTuple):
    """What one `run_sweep` call did.

    Attributes:
      folder: the sweep's folder.
      episodes: episodes of the spec; ran: episodes this call ran (the others were there).
      wall_s: this call's wall time [s]; write_s: its share writing rows [s].
    """

    folder: str
    episodes: int
    ran: int
    wall_s: float
    write_s: float


def run_sweep(
    spec: Spec,
    out,
    chunk_size: int = DEFAULT_CHUNK,
    workers: int = 0,
    scheduler: str | None = None,
    quiet: bool = False,
    retries: int = 2,
) -> SweepResult:
    """Runs the episodes of ``spec`` that folder ``out`` does not hold yet (module
    docstring) and writes their rows there. ``workers`` > 0: a local Dask cluster of that
    many processes; ``scheduler``: the address of a running one; neither: this process. A
    progress bar with ETA goes to stderr unless ``quiet``."""
    t0 = time.perf_counter()
    store = open_store(out, spec)
    groups = episodes(spec)
    total = sum(len(refs) for refs in groups.values())
    in_process = workers == 0 and scheduler is None
    # in this process a group is one task whose rows are written as its episodes end;
    # on Dask a task is a chunk
    task_size = total if in_process else chunk_size
    tasks = chunks(groups, max(task_size, 1), store.done_ids())
    pending = sum(len(task.episodes) for task in tasks)
    bar = tqdm(total=total, initial=total - pending, disable=quiet, file=sys.stderr, unit="episode")
    write_s = 0.0

    def write(rows: list[dict]) -> None:
        nonlocal write_s
        started = time.perf_counter()
        store.write(rows)
        write_s += time.perf_counter() - started
        bar.update(len(rows))

    try:
        if in_process:
            for task in tasks:
                for rows in stream_task(spec, task, rows_per_part=chunk_size):
                    write(rows)
        elif tasks:
            _run_on_dask(spec, tasks, write, workers, scheduler, retries, chunk_size)
    finally:
        bar.close()
    return SweepResult(str(out), total, pending, time.perf_counter() - t0, write_s)


def worker_environment() -> dict[str, str]:
    """The environment a worker process starts with: this one's XLA flags plus
    `WORKER_XLA_FLAGS`."""
    environ = {"XLA_FLAGS": os.environ.get("XLA_FLAGS", "")}
    for flag in WORKER_XLA_FLAGS:
        add_xla_flag(flag, environ)
    return environ


def _run_on_dask(spec, tasks, write, workers, scheduler, retries: int, chunk_size: int):
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise SweepError(
            "--workers and --scheduler need Dask: pip install 'gapjax[distributed]'"
        ) from None

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            env=worker_environment(),
            preload=["gapjax.sweep.worker"],
        )
    client = Client(cluster if cluster is not None else scheduler)
    try:
        futures = [
            client.submit(
                run_task,
                spec,
                task,
                True,
                chunk_size,
                key=f"gapjax-chunk-{task.episodes[0].row_id}",
                retries=retries,
                pure=False,
            )
            for task in tasks
        ]
        for future in as_completed(futures):
            write(future.result())
            future.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
