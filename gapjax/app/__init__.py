"""The eager front doors: `plan_queries` (validation, threads, dict rows), the ``gapjax``
command line and its demo."""

from gapjax.app.queries import plan_queries, solve_queries
from gapjax.app.rows import global_plan_row, path_row, trajectory_row

__all__ = ["global_plan_row", "path_row", "plan_queries", "solve_queries", "trajectory_row"]
