"""Episodes: the global half as arrays (`plan_global`), the reference and its sub-goals, the
closed loop (`run_episode`, a `lax.scan`), its metrics, and batches of episodes."""

from gapjax.episode.batches import (
    iter_batches,
    pad_world,
    run_episodes,
    run_in_batches,
    stack_episodes,
)
from gapjax.episode.config import GUIDANCE, EpisodeConfig
from gapjax.episode.global_half import (
    GlobalPath,
    GlobalPlan,
    PipelineConfig,
    fit_waypoints,
    gap_config_for,
    plan_global,
    plan_paths,
)
from gapjax.episode.metrics import Metrics, episode_metrics
from gapjax.episode.pipelines import PIPELINES, Parts, parts, pipeline_weights
from gapjax.episode.prepare import Prepared, pipeline_config, prepare_episode
from gapjax.episode.reference import Reference, make_reference
from gapjax.episode.rollout import (
    Episode,
    Trace,
    advance_episodes,
    advance_window,
    begin_episode,
    finish_episode,
    run_episode,
    run_episode_states,
    start_state,
)

__all__ = [
    "GUIDANCE",
    "PIPELINES",
    "Episode",
    "EpisodeConfig",
    "GlobalPath",
    "GlobalPlan",
    "Metrics",
    "Parts",
    "PipelineConfig",
    "Prepared",
    "Reference",
    "Trace",
    "advance_episodes",
    "advance_window",
    "begin_episode",
    "episode_metrics",
    "finish_episode",
    "fit_waypoints",
    "gap_config_for",
    "iter_batches",
    "make_reference",
    "pad_world",
    "parts",
    "pipeline_config",
    "pipeline_weights",
    "plan_global",
    "plan_paths",
    "prepare_episode",
    "run_episode",
    "run_episode_states",
    "run_episodes",
    "run_in_batches",
    "stack_episodes",
    "start_state",
]
