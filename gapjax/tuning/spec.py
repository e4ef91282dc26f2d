"""Tune specs: a sweep spec (`gapjax.sweep.spec`) with ``train`` and ``validate`` scenario
lists in place of ``scenarios``, one pipeline, single values for ``weights`` and ``static``
(the base weights and the episode settings), and a ``tune`` block:

    tune:
      parameters: {heading: [0.02, 5.0], velocity: [0.02, 5.0]}   # DWAWeights: bounds
      method: adam                  # adam | cma | tpe | random
      budget: 2000                  # simulated episodes
      population: 8                 # black-box points per round
      batch: 8                      # scenarios per gradient step
      window_steps: 40              # soft windows (gradient)
      windows: 3
      learning_rate: 0.05
      clip: 1.0
      temperatures: {choice: [0.2, 0.2], gap: [0.2, 0.2]}   # (start, end), or one number
      zero_order_sigma: 0.0         # > 0: mix in a zeroth-order estimate (gradient)
      seed: 0

Every problem is a `gapjax.sweep.SpecError` naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import pathlib
from typing import Any

from gapjax.local.weights import DWAWeights
from gapjax.sweep.errors import SpecError
from gapjax.sweep.sources import is_int, is_number
from gapjax.sweep.spec import TOP_KEYS, Spec, parse_spec, read_yaml
from gapjax.tuning.methods import TuneSettings

TUNE_TOP_KEYS = ("train", "validate", "tune", *(k for k in TOP_KEYS if k != "scenarios"))
TUNE_KEYS = (
    "parameters",
    "method",
    "budget",
    "population",
    "batch",
    "window_steps",
    "windows",
    "learning_rate",
    "clip",
    "temperatures",
    "zero_order_sigma",
    "seed",
)

INTEGER_KEYS = ("budget", "population", "batch", "window_steps", "windows", "seed")


@dataclasses.dataclass(frozen=True)
class TuneSpec:
    """A checked tune spec: the training and validation `Spec`s (one pipeline, no axes), the
    tuned fields' bounds and the `TuneSettings`."""

    path: pathlib.Path
    train: Spec
    validate: Spec
    bounds: dict
    settings: TuneSettings

    @property
    def pipeline(self) -> str:
        """The tuned pipeline."""
        return self.train.pipelines[0]


def load_tune_spec(path, method: str | None = None, budget: int | None = None) -> TuneSpec:
    """Reads and checks the tune spec at ``path``; ``method`` and ``budget`` override the
    spec's. Raises `SpecError`."""
    return parse_tune_spec(read_yaml(path), path, method, budget)


def parse_tune_spec(raw: Any, path, method=None, budget=None) -> TuneSpec:
    """A `TuneSpec` from the YAML value ``raw`` of the file ``path``."""
    path = pathlib.Path(path)
    if not isinstance(raw, dict):
        raise SpecError(path, "file", "must be a mapping of keys (train, validate, tune, ...)")
    for key in raw:
        if key not in TUNE_TOP_KEYS:
            raise SpecError(path, str(key), f"unknown key (known: {', '.join(TUNE_TOP_KEYS)})")
    for key in ("train", "validate", "tune"):
        if key not in raw:
            raise SpecError(path, key, "missing")
    common = {k: v for k, v in raw.items() if k not in ("train", "validate", "tune")}
    train = parse_spec({**common, "scenarios": raw["train"]}, path, "train")
    validate = parse_spec({**common, "scenarios": raw["validate"]}, path, "validate")
    if len(train.pipelines) != 1:
        raise SpecError(path, "pipelines", "a tune spec tunes one pipeline")
    for key, axes in (("weights", train.weights), ("static", train.static)):
        for name, values in axes.items():
            if len(values) != 1:
                raise SpecError(path, f"{key}.{name}", "a tune spec takes one value, not an axis")
    block = raw["tune"]
    if not isinstance(block, dict):
        raise SpecError(path, "tune", "must be a mapping (parameters, method, budget, ...)")
    for key in block:
        if key not in TUNE_KEYS:
            raise SpecError(path, f"tune.{key}", f"unknown key (known: {', '.join(TUNE_KEYS)})")
    bounds = _bounds(block.get("parameters"), path)
    options = {k: v for k, v in block.items() if k not in ("parameters", "temperatures")}
    if method is not None:
        options["method"] = method
    if budget is not None:
        options["budget"] = budget
    for key, value in options.items():
        if key in INTEGER_KEYS and not is_int(value):
            raise SpecError(path, f"tune.{key}", f"must be an integer, got {value!r}")
        if key in ("learning_rate", "clip", "zero_order_sigma") and not is_number(value):
            raise SpecError(path, f"tune.{key}", f"must be a finite number, got {value!r}")
    options.update(_temperatures(block.get("temperatures", {}), path))
    try:
        settings = TuneSettings(**options)
    except (TypeError, ValueError) as err:
        raise SpecError(path, "tune", str(err)) from None
    return TuneSpec(path, train, validate, bounds, settings)


def _bounds(value, path) -> dict:
    if not isinstance(value, dict) or not value:
        raise SpecError(path, "tune.parameters", "must map DWAWeights fields to [low, high]")
    out = {}
    for name, pair in value.items():
        key = f"tune.parameters.{name}"
        if name not in DWAWeights._fields:
            known = ", ".join(DWAWeights._fields)
            raise SpecError(path, key, f"unknown weight (known: {known})")
        if not isinstance(pair, list) or len(pair) != 2 or not all(map(is_number, pair)):
            raise SpecError(path, key, f"must be [low, high], got {pair!r}")
        if not 0 < pair[0] < pair[1]:
            raise SpecError(path, key, f"needs 0 < low < high, got {pair!r}")
        out[name] = (float(pair[0]), float(pair[1]))
    return out


def _temperatures(value, path) -> dict:
    if not isinstance(value, dict):
        raise SpecError(path, "tune.temperatures", "must map choice and gap to [start, end]")
    out = {}
    for name, item in value.items():
        key = f"tune.temperatures.{name}"
        if name not in ("choice", "gap"):
            raise SpecError(path, key, "unknown temperature (known: choice, gap)")
        ends = item if isinstance(item, list) else [item, item]
        if len(ends) != 2 or not all(is_number(e) and e > 0 for e in ends):
            raise SpecError(path, key, f"must be a positive number or [start, end], got {item!r}")
        out[f"{name}_temperature"] = (float(ends[0]), float(ends[1]))
    return out
