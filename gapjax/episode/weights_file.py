"""Weights files (``--weights FILE``, written by ``gapjax tune``): JSON
``{"pipeline": "gap" | "conventional", "weights": {name: number}}`` with every `DWAWeights`
field name once."""

from __future__ import annotations

import json
import math
import pathlib

import jax.numpy as jnp

from gapjax.episode.pipelines import PIPELINES
from gapjax.local import DWAWeights


class WeightsFileError(ValueError):
    """A weights file could not be used; ``str(err)`` names the file and the key."""


def load_weights(path, dtype=jnp.float32) -> tuple[str, DWAWeights]:
    """(pipeline, `DWAWeights` of ``dtype``) from a weights file (`read_weights`)."""
    pipeline, values = read_weights(path)
    return pipeline, DWAWeights(*(jnp.asarray(values[k], dtype) for k in DWAWeights._fields))


def read_weights(path) -> tuple[str, dict]:
    """(pipeline, {`DWAWeights` field: float}) from a weights file, the numbers as written.

    Raises:
      WeightsFileError: unreadable JSON, a missing, unknown or duplicate key, a value that is
        not a finite number >= 0, an unknown pipeline.
    """
    path = pathlib.Path(path)
    try:
        document = json.loads(path.read_text(), object_pairs_hook=_no_duplicates(path))
    except FileNotFoundError:
        raise WeightsFileError(f"{path}: file not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise WeightsFileError(f"{path}: not JSON ({err})") from None
    if not isinstance(document, dict) or set(document) != {"pipeline", "weights"}:
        raise WeightsFileError(f'{path}: expected {{"pipeline": ..., "weights": {{...}}}}')
    pipeline, values = document["pipeline"], document["weights"]
    if pipeline not in PIPELINES:
        raise WeightsFileError(f"{path}: pipeline must be one of {sorted(PIPELINES)}")
    if not isinstance(values, dict):
        raise WeightsFileError(f"{path}: 'weights' must be an object of numbers")
    for key in values:
        if key not in DWAWeights._fields:
            raise WeightsFileError(f"{path}: unknown weight {key!r}")
    return pipeline, {key: _value(path, values, key) for key in DWAWeights._fields}


def write_weights(path, pipeline: str, weights: DWAWeights) -> None:
    """Writes a weights file (whole, or not at all: a temporary file is renamed)."""
    path = pathlib.Path(path)
    document = {
        "pipeline": pipeline,
        "weights": {k: float(v) for k, v in weights._asdict().items()},
    }
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(document, indent=1) + "\n")
    tmp.replace(path)


def _value(path, values: dict, key: str) -> float:
    if key not in values:
        raise WeightsFileError(f"{path}: missing weight {key!r}")
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise WeightsFileError(f"{path}: weight {key!r} must be a finite number, got {value!r}")
    if value < 0:
        raise WeightsFileError(f"{path}: weight {key!r} must be >= 0, got {value!r}")
    return float(value)


def _no_duplicates(path):
    def hook(pairs):
        keys = [key for key, _ in pairs]
        for key in keys:
            if keys.count(key) > 1:
                raise WeightsFileError(f"{path}: key {key!r} given twice")
        return dict(pairs)

    return hook
