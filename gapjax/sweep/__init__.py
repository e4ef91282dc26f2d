"""Sweeps over scenarios and parameters: specs, the episodes they name, their chunks run in
this process or on Dask, tidy rows in Parquet (``gapjax sweep``, docs/sweeps.md)."""

from gapjax.sweep.errors import SpecError, SweepError
from gapjax.sweep.plan import EpisodeRef, Group, Task, chunks, episodes, row_id
from gapjax.sweep.run import DEFAULT_CHUNK, SweepResult, run_sweep
from gapjax.sweep.spec import Spec, load_spec, parse_spec, static_points, weight_points
from gapjax.sweep.store import open_store, read_rows

__all__ = [
    "DEFAULT_CHUNK",
    "EpisodeRef",
    "Group",
    "Spec",
    "SpecError",
    "SweepError",
    "SweepResult",
    "Task",
    "chunks",
    "episodes",
    "load_spec",
    "open_store",
    "parse_spec",
    "read_rows",
    "row_id",
    "run_sweep",
    "static_points",
    "weight_points",
]
