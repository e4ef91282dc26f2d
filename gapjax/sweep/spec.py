"""Sweep specs: the YAML format of ``docs/sweeps.md``, read and checked before anything runs.

A spec names scenario sources, the robot, the pipelines, weight axes (`DWAWeights` fields,
traced: every point runs through one compiled program), static axes (settings that fix a
shape or a loop: one compile per point) and seeds. `load_spec` turns a file into a `Spec`;
every problem is a `SpecError` whose one-line message names the file and the key.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import pathlib
from typing import Any

import yaml

from gapjax.episode.config import EpisodeConfig
from gapjax.episode.pipelines import PIPELINES
from gapjax.episode.weights_file import WeightsFileError, read_weights
from gapjax.local.config import DWAConfig, horizon_points, robot_horizon
from gapjax.local.robot import RobotConfig
from gapjax.local.samples import grid_size
from gapjax.local.weights import DWAWeights
from gapjax.sweep.errors import SpecError
from gapjax.sweep.sources import SOURCE_KINDS, Source, check_source, is_int, is_number

TOP_KEYS = (
    "scenarios",
    "robot",
    "pipelines",
    "weights_file",
    "weights",
    "static",
    "seeds",
    "dtype",
)
# Static settings a spec may set or sweep, and the config each belongs to. "samples" is the
# DWA's sample count (`gapjax.local.samples.grid_size` makes the grid of it), "radius_m" the
# robot's radius (the robot's own setting, as an axis).
EPISODE_KEYS = (
    "max_steps",
    "goal_tolerance_m",
    "subgoal_threshold_m",
    "subgoal_spacing_m",
    "subgoal_margin_m",
    "lookahead_m",
    "stuck_steps",
    "max_recoveries",
    "max_replans",
    "reach_goal",
    "auto_budget",
    "search_clearance",
    "search_decay_m",
    "max_gap_fraction",
    "passable_factor",
)
DWA_KEYS = ("horizon_s", "horizon_steps", "margin_m", "clearance_cap_m", "wall_decay_m")
STATIC_KEYS = ("samples", "radius_m", *EPISODE_KEYS, *DWA_KEYS)
BOOL_KEYS = ("reach_goal", "auto_budget")  # true / false
INTEGER_KEYS = (
    "samples",
    "max_steps",
    "stuck_steps",
    "max_recoveries",
    "max_replans",
    "horizon_steps",
)
DEFAULT_SAMPLES = 4097  # as `gapjax run`


@dataclasses.dataclass(frozen=True)
class Spec:
    """A checked sweep spec.

    Attributes:
      path: the spec file.
      sources: the scenario sources, in order.
      robot: `RobotConfig` fields given.
      pipelines: pipeline names (keys of `gapjax.episode.PIPELINES`).
      base_weights: pipeline -> its base weights as ((field, value), ...), from a weights
        file (``weights_file``, as `gapjax tune` writes it); a pipeline not in it starts
        from its defaults (`gapjax.episode.pipeline_weights`).
      weights: `DWAWeights` field -> its values (one value: fixed; more: an axis), applied
        over the base weights.
      static: static key -> its values (one value: fixed; more: an axis).
      seeds: repetitions of every generated source (seed, seed + 1, ...).
      dtype: "float64" or "float32".
      digest: a hash of the spec's content and of every file it reads (a sweep folder holds
        the rows of one digest).
    """

    path: pathlib.Path
    sources: tuple[Source, ...]
    robot: dict
    pipelines: tuple[str, ...]
    base_weights: dict
    weights: dict
    static: dict
    seeds: int
    dtype: str
    digest: str


def load_spec(path) -> Spec:
    """Reads and checks the spec at ``path``; raises `SpecError`."""
    return parse_spec(read_yaml(path), path)


def read_yaml(path) -> Any:
    """The YAML value of the spec file ``path``; raises `SpecError` when it cannot be read
    or is not YAML."""
    path = pathlib.Path(path)
    try:
        return yaml.safe_load(path.read_text())
    except OSError as err:
        raise SpecError(path, "file", f"cannot read it ({err.strerror})") from None
    except yaml.YAMLError as err:
        raise SpecError(path, "file", f"not YAML ({_first_line(err)})") from None


def parse_spec(raw: Any, path, scenarios_key: str = "scenarios") -> Spec:
    """A `Spec` from the YAML value ``raw`` of the file ``path`` (relative paths in it are
    resolved against that file's folder); raises `SpecError`. ``scenarios_key``: the name
    the messages give the scenario list (a tune spec's ``train`` and ``validate``)."""
    path = pathlib.Path(path)
    if not isinstance(raw, dict):
        raise SpecError(path, "file", "must be a mapping of keys (scenarios, pipelines, ...)")
    for key in raw:
        if key not in TOP_KEYS:
            raise SpecError(path, str(key), f"unknown key (known: {', '.join(TOP_KEYS)})")
    if "scenarios" not in raw:
        raise SpecError(path, scenarios_key, "missing (a list of scenario sources)")
    sources = _sources(raw["scenarios"], path, scenarios_key)
    robot = _robot(raw.get("robot", {}), path)
    pipelines = _pipelines(raw.get("pipelines", ["gap"]), path)
    base_weights, files = _weights_file(raw.get("weights_file"), path, pipelines)
    weights = _axes(raw.get("weights", {}), path, "weights", DWAWeights._fields)
    for name, values in weights.items():
        _check_weights(values, path, name)
    static = _axes(raw.get("static", {}), path, "static", STATIC_KEYS)
    _check_static(static, robot, path)
    seeds = raw.get("seeds", 1)
    if not is_int(seeds) or seeds < 1:
        raise SpecError(path, "seeds", f"must be an integer >= 1, got {seeds!r}")
    dtype = raw.get("dtype", "float64")
    if dtype not in ("float64", "float32"):
        raise SpecError(path, "dtype", f"must be float64 or float32, got {dtype!r}")
    digest = _digest(raw, sources, files)
    return Spec(
        path, sources, robot, pipelines, base_weights, weights, static, int(seeds), dtype, digest
    )


def weight_points(spec: Spec) -> list[dict]:
    """Every point of the weight axes (their product, in spec order), as field -> value."""
    return _product(spec.weights)


def static_points(spec: Spec) -> list[dict]:
    """Every point of the static axes (their product), as key -> value."""
    return _product(spec.static)


def episode_config(spec: Spec, static: dict, radius_m: float | None = None) -> EpisodeConfig:
    """The `EpisodeConfig` of one static point and a case's robot radius (None: the static
    point's, else the spec robot's)."""
    robot = RobotConfig(**spec.robot)
    if radius_m is not None:
        static = {**static, "radius_m": radius_m}
    return _config(robot, static)


def _config(robot: RobotConfig, static: dict) -> EpisodeConfig:
    if "radius_m" in static:
        robot = dataclasses.replace(robot, radius_m=float(static["radius_m"]))
    num_v, num_w = grid_size(int(static.get("samples", DEFAULT_SAMPLES)))
    dwa = {k: v for k, v in static.items() if k in DWA_KEYS}
    if "horizon_s" in dwa and "horizon_steps" not in dwa:  # points a control period apart
        dwa["horizon_steps"] = horizon_points(float(dwa["horizon_s"]), robot.dt)
    if "horizon_s" not in dwa and "horizon_steps" not in dwa:  # as gapjax run sets it
        dwa.update(robot_horizon(robot))
    episode = {k: v for k, v in static.items() if k in EPISODE_KEYS}
    return EpisodeConfig(robot=robot, dwa=DWAConfig(num_v=num_v, num_w=num_w, **dwa), **episode)


def _product(axes: dict) -> list[dict]:
    points = [{}]
    for name, values in axes.items():
        points = [{**point, name: value} for point in points for value in values]
    return points


def _first_line(err) -> str:
    return str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__


def _sources(value, path, name: str = "scenarios") -> tuple[Source, ...]:
    if not isinstance(value, list) or not value:
        raise SpecError(path, name, "must be a non-empty list of sources")
    out = []
    for k, item in enumerate(value):
        key = f"{name}[{k}]"
        if not isinstance(item, dict):
            raise SpecError(path, key, f"must be a mapping with one of {', '.join(SOURCE_KINDS)}")
        kinds = [kind for kind in SOURCE_KINDS if kind in item]
        if len(kinds) != 1:
            raise SpecError(path, key, f"needs exactly one of {', '.join(SOURCE_KINDS)}")
        out.append(Source(kinds[0], check_source(kinds[0], item, path, key), key))
    return tuple(out)


def _robot(value, path) -> dict:
    if not isinstance(value, dict):
        raise SpecError(path, "robot", "must be a mapping of RobotConfig fields")
    fields = [f.name for f in dataclasses.fields(RobotConfig)]
    for name, item in value.items():
        if name not in fields:
            raise SpecError(path, f"robot.{name}", f"unknown field (known: {', '.join(fields)})")
        if not is_number(item):
            raise SpecError(path, f"robot.{name}", f"must be a finite number, got {item!r}")
    try:
        RobotConfig(**value)
    except ValueError as err:
        raise SpecError(path, "robot", str(err)) from None
    return dict(value)


def _pipelines(value, path) -> tuple[str, ...]:
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, list) or not names:
        raise SpecError(path, "pipelines", "must be a pipeline name or a non-empty list of them")
    for name in names:
        if name not in PIPELINES:
            known = ", ".join(PIPELINES)
            raise SpecError(path, "pipelines", f"unknown pipeline {name!r} (known: {known})")
    if len(set(names)) != len(names):
        raise SpecError(path, "pipelines", "lists a pipeline twice")
    return tuple(names)


def _axes(value, path, key: str, known) -> dict:
    if not isinstance(value, dict):
        raise SpecError(path, key, "must be a mapping of names to a value or a list of values")
    out = {}
    for name, item in value.items():
        if name not in known:
            raise SpecError(path, f"{key}.{name}", f"unknown name (known: {', '.join(known)})")
        values = item if isinstance(item, list) else [item]
        if not values:
            raise SpecError(path, f"{key}.{name}", "an empty axis")
        for one in values:
            if name in BOOL_KEYS:
                if not isinstance(one, bool):
                    raise SpecError(path, f"{key}.{name}", f"must be true or false, got {one!r}")
            elif not is_number(one):
                raise SpecError(path, f"{key}.{name}", f"must be finite numbers, got {one!r}")
        if len(set(values)) != len(values):
            raise SpecError(path, f"{key}.{name}", "an axis lists a value twice")
        out[name] = tuple(values)
    return out


def _check_weights(values, path, name: str) -> None:
    for value in values:
        if value < 0:
            raise SpecError(path, f"weights.{name}", f"must be >= 0, got {value!r}")


def _check_static(static: dict, robot: dict, path) -> None:
    for name, values in static.items():
        for value in values:
            if name in INTEGER_KEYS and not is_int(value):
                raise SpecError(path, f"static.{name}", f"must be integers, got {value!r}")
            try:
                _config(RobotConfig(**robot), {name: value})
            except ValueError as err:
                raise SpecError(path, f"static.{name}", str(err)) from None


def _weights_file(value, path, pipelines) -> tuple[dict, tuple]:
    """({pipeline: ((field, value), ...)}, (the file,)) of a ``weights_file`` entry."""
    if value is None:
        return {}, ()
    if not isinstance(value, str):
        raise SpecError(path, "weights_file", f"must be a file name, got {value!r}")
    file = (pathlib.Path(path).parent / value).resolve()
    try:
        pipeline, weights = read_weights(file)
    except WeightsFileError as err:
        raise SpecError(path, "weights_file", str(err)) from None
    if pipeline not in pipelines:
        raise SpecError(path, "weights_file", f"its pipeline {pipeline!r} is not in pipelines")
    return {pipeline: tuple(weights.items())}, (file,)


def _digest(raw: dict, sources: tuple[Source, ...], files=()) -> str:
    """A hash of the spec's content and of the bytes of every file it reads."""
    h = hashlib.sha256(json.dumps(raw, sort_keys=True, default=str).encode())
    for source in sources:
        for file in source.options.get("files", ()):
            h.update(pathlib.Path(file).read_bytes())
    for file in files:
        h.update(pathlib.Path(file).read_bytes())
    return h.hexdigest()[:16]
