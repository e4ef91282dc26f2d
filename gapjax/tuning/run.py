"""A tune spec, run: its scenarios prepared and stacked, the tuner run, the result written.

`prepare_batches` plans the global half of every training and validation scenario once
(`gapjax.episode.prepare_episode`) and stacks each set (`gapjax.tuning.batch.make_batch`);
`run_tune` runs the spec's tuner on them; `write_result` writes the weights file (the format
`gapjax run --weights` and a sweep spec's ``weights_file`` read) and the learning curve as
JSON beside it.
"""

from __future__ import annotations

import json
import pathlib
from collections.abc import Callable

import jax.numpy as jnp
import numpy as np

from gapjax.episode import pipeline_weights, prepare_episode
from gapjax.episode.weights_file import write_weights
from gapjax.sweep.provenance import provenance
from gapjax.sweep.sources import is_seeded, source_cases
from gapjax.sweep.spec import Spec, episode_config
from gapjax.tuning.batch import TuningBatch, make_batch
from gapjax.tuning.methods import TuneResult, tune
from gapjax.tuning.space import ParameterSpace
from gapjax.tuning.spec import TuneSpec


def prepared_episodes(spec: Spec) -> list:
    """The prepared episodes of every case of ``spec`` (its one pipeline and static point)."""
    static = {name: values[0] for name, values in spec.static.items()}
    pipeline = spec.pipelines[0]
    out = []
    for source in spec.sources:
        for seed in range(spec.seeds) if is_seeded(source) else [0]:
            for case in source_cases(source, seed):
                config = episode_config(spec, static, case.radius_m)
                start, goal = np.asarray(case.start_ij), np.asarray(case.goal_ij)
                out.append(prepare_episode(case.grid, start, goal, case.yaw, pipeline, config))
    return out


def prepare_batches(spec: TuneSpec) -> tuple[TuningBatch, TuningBatch]:
    """(training batch, validation batch) of a tune spec."""
    return make_batch(prepared_episodes(spec.train)), make_batch(prepared_episodes(spec.validate))


def parameter_space(spec: TuneSpec) -> ParameterSpace:
    """The tuned fields of ``spec`` around its base weights (the pipeline's defaults with the
    spec's ``weights_file`` and ``weights`` over them)."""
    train = spec.train
    base = pipeline_weights(spec.pipeline, jnp.float64)._replace(
        **dict(train.base_weights.get(spec.pipeline, ()))
    )
    base = base._replace(**{k: float(v[0]) for k, v in train.weights.items()})
    return ParameterSpace.make(spec.bounds, base)


def run_tune(spec: TuneSpec, progress: Callable | None = None, batches=None) -> TuneResult:
    """Runs the spec's tuner (`gapjax.tuning.tune`); ``batches``: `prepare_batches`' result
    when the caller has it."""
    train, validate = prepare_batches(spec) if batches is None else batches
    return tune(parameter_space(spec), train, validate, spec.settings, progress)


def curve_path(out) -> pathlib.Path:
    """Where `write_result` puts the learning curve of the weights file ``out``."""
    out = pathlib.Path(out)
    return out.with_name(out.stem + ".curve.json")


def write_result(out, spec: TuneSpec, result: TuneResult) -> None:
    """Writes the weights file ``out`` and its learning curve (`curve_path`)."""
    write_weights(out, spec.pipeline, result.weights)
    document = {
        "spec": str(spec.path),
        "pipeline": spec.pipeline,
        "method": result.method,
        "episodes": result.episodes,
        "settings": {k: v for k, v in vars(spec.settings).items()},
        "parameters": {k: list(v) for k, v in spec.bounds.items()},
        "curve": [p._asdict() for p in result.curve],
        **provenance(),
    }
    path = curve_path(out)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(document, indent=1, default=_plain) + "\n")
    tmp.replace(path)


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON: {type(value).__name__}")
