"""Episodes: the global half as arrays (`plan_global`), later the closed loop."""

from gapjax.episode.global_half import (
    PIPELINES,
    GlobalPath,
    GlobalPlan,
    PipelineConfig,
    fit_waypoints,
    gap_config_for,
    plan_global,
    plan_paths,
)

__all__ = [
    "PIPELINES",
    "GlobalPath",
    "GlobalPlan",
    "PipelineConfig",
    "fit_waypoints",
    "gap_config_for",
    "plan_global",
    "plan_paths",
]
