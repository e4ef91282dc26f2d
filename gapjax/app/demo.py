"""``gapjax demo``: the embedded default scenario, conventional vs gap pipeline, end to end.

Each pipeline plans (gap map, A*, pruning, trajectory) and drives the closed-loop episode
(guidance sub-goals, DWA). Prints one metrics table (a column per pipeline: the global plan's
and the episode's metrics) and writes one figure: the map with its gap regions, each
pipeline's waypoints, reference, sub-goals and driven path.
"""

from __future__ import annotations

import dataclasses
import pathlib

from tabulate import tabulate

from gapjax.app.episode_run import RunReport, episode_config, run_report
from gapjax.app.local_step import default_weights
from gapjax.app.rows import global_plan_row
from gapjax.local import RobotConfig
from gapjax.maps.scenarios import default_scenario

PIPELINES = ("conventional", "gap")
METRICS = (
    ("status", "status"),
    ("grid path length [cells]", "length"),
    ("cells expanded", "expanded"),
    ("pruned length [cells]", "pruned_length"),
    ("turning points", "turning_points"),
    ("planning time [ms]", "time_s"),
    ("trajectory status", "traj_status"),
    ("trajectory duration [s]", "traj_duration"),
    ("QP time [ms]", "qp_time_s"),
    ("episode status", "episode_status"),
    ("motion time [s]", "motion_time"),
    ("driven length [m]", "path_length"),
    ("average curvature [1/m]", "avg_curvature"),
    ("tracking error [m]", "tracking_error"),
    ("min clearance [m]", "min_clearance"),
    ("control step [ms]", "control_time_s"),
)


def _cell(key: str, value):
    if value is None:
        return "-"
    if key.endswith("time_s"):
        return f"{1e3 * value:.2f}"
    return f"{value:.3f}" if isinstance(value, float) else value


def _row(report: RunReport) -> dict:
    row = global_plan_row(report.prepared.plan)
    episode = dict(report.row)
    episode["episode_status"] = episode.pop("status")
    return {**row, **episode}


def metrics_table(reports: dict[str, RunReport]) -> str:
    rows = [_row(report) for report in reports.values()]
    table = [[label, *(_cell(key, row.get(key)) for row in rows)] for label, key in METRICS]
    return tabulate(table, headers=["metric", *reports])


def run_demo(out_dir: pathlib.Path, samples: int = 4097) -> pathlib.Path:
    """Runs both pipelines on the embedded scenario (DWA of about ``samples`` arcs); prints
    the table, returns the figure."""
    from gapjax.plot.episode import episode_figure
    from gapjax.plot.grid import save_figure

    scenario = default_scenario()
    start, goal, yaw = scenario.start_ij, scenario.goal_ij, float(scenario.start_yaw)
    config = dataclasses.replace(episode_config(RobotConfig(), samples), count_expanded=True)
    reports = {
        name: run_report(
            scenario.grid, start, goal, yaw, name, default_weights(name), config, timed_runs=1
        )
        for name in PIPELINES
    }
    print(metrics_table(reports))
    out_dir.mkdir(parents=True, exist_ok=True)
    figure = out_dir / "demo.png"
    runs = {
        f"{name}: {report.row['status']}": (report.prepared, report.episode)
        for name, report in reports.items()
    }
    title = "gapjax demo: paper scenario 4 (reconstruction), closed loop"
    save_figure(episode_figure(scenario.grid, runs, title), figure)
    print(f"figure: {figure}")
    return figure
