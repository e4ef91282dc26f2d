"""Gradient tuning of the DWA weights through soft closed-loop windows, and the black-box
baselines on the same parameters, scenarios and episode budget."""

from gapjax.tuning.batch import (
    Estimate,
    TuningBatch,
    WindowSettings,
    episode_equivalents,
    evaluate,
    hard_objective,
    hard_starts,
    make_batch,
    mixed_window_loss,
    window_gradient,
    window_loss,
)
from gapjax.tuning.loss import LossTerms, LossWeights, arc_position, weighted_loss, window_terms
from gapjax.tuning.methods import METHODS, CurvePoint, TuneResult, TuneSettings, tune
from gapjax.tuning.run import (
    curve_path,
    parameter_space,
    prepare_batches,
    run_tune,
    write_result,
)
from gapjax.tuning.space import ParameterSpace
from gapjax.tuning.spec import TuneSpec, load_tune_spec, parse_tune_spec

__all__ = [
    "METHODS",
    "CurvePoint",
    "Estimate",
    "LossTerms",
    "LossWeights",
    "ParameterSpace",
    "TuneResult",
    "TuneSettings",
    "TuneSpec",
    "TuningBatch",
    "WindowSettings",
    "arc_position",
    "curve_path",
    "episode_equivalents",
    "evaluate",
    "hard_objective",
    "hard_starts",
    "load_tune_spec",
    "make_batch",
    "mixed_window_loss",
    "parameter_space",
    "parse_tune_spec",
    "prepare_batches",
    "run_tune",
    "tune",
    "weighted_loss",
    "window_gradient",
    "window_loss",
    "window_terms",
    "write_result",
]
