"""Scenario sources of a sweep spec: checked when the spec is read, expanded into cases when
a chunk runs.

A source is the reconstructed paper scenarios (``paper``), a seeded generator
(``generator``), a map file with queries (``map``), a MovingAI ``.scen`` file (``scen``) or a
folder of maps with a ``queries.json`` (``folder``). Cells in a spec are ``x, y`` (x = column,
y = row from the top, as on the command line); a `Case` holds them as (row, col).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import pathlib
from typing import NamedTuple

import numpy as np

from gapjax.maps import generators
from gapjax.maps.grid import Grid, make_grid
from gapjax.maps.loaders import MapFormatError, load_map, load_scen
from gapjax.maps.scenarios import paper_scenario
from gapjax.sweep.errors import SpecError

SOURCE_KINDS = ("paper", "generator", "map", "scen", "folder")
# generator name -> (its config class, how to draw ``count`` scenarios of a seed)
GENERATORS = {
    "narrow_gaps": (generators.NarrowGapConfig, "narrow_gap_scenarios"),
    "clutter": (generators.ClutterConfig, "cluttered_scenarios"),
    "random_field": (generators.RandomFieldConfig, generators.random_field),
    "rooms": (generators.RoomsConfig, generators.rooms_with_doors),
    "maze": (generators.MazeConfig, generators.corridor_maze),
}
NARROW_GAP_RANGES = ("gap_multiples", "walls")  # `narrow_gap_scenarios`' own keyword ranges
KEYS = {
    "paper": ("paper",),
    "generator": (
        "generator",
        "count",
        "seed",
        "size",
        "resolution",
        "params",
        "radius_below_largest_m",
    ),
    "map": ("map", "resolution", "queries", "yaw"),
    "scen": ("scen", "map", "limit", "yaw"),
    "folder": ("folder", "queries", "resolution"),
}


@dataclasses.dataclass(frozen=True)
class Source:
    """One scenario source of a spec.

    Attributes:
      kind: one of `SOURCE_KINDS`.
      options: its settings, checked (paths absolute; ``files``: every file it reads).
      key: where it stands in the spec (``scenarios[2]``), for messages.
    """

    kind: str
    options: dict
    key: str


class Case(NamedTuple):
    """One planning problem of a source.

    Attributes:
      index: its position in the source (with the seed, its identity).
      label: a readable name (``paper4``, ``clutter[12]``, ``den312d.map.scen#3``).
      grid: the map; start_ij, goal_ij: (row, col) cells; yaw: start heading [rad].
      radius_m: the robot radius this query asks for, or None (the spec's robot).
    """

    index: int
    label: str
    grid: Grid
    start_ij: tuple[int, int]
    goal_ij: tuple[int, int]
    yaw: float
    radius_m: float | None


def check_source(kind: str, item: dict, path, key: str) -> dict:
    """The checked options of the source ``item`` (a spec mapping with the key ``kind``) of
    the spec file ``path``; raises `SpecError` naming ``key``."""
    for name in item:
        if name not in KEYS[kind]:
            raise SpecError(path, f"{key}.{name}", f"unknown key (known: {', '.join(KEYS[kind])})")
    folder = pathlib.Path(path).parent
    return _CHECKS[kind](item, folder, path, key)


def source_cases(source: Source, seed: int = 0) -> list[Case]:
    """The cases of ``source``; ``seed`` offsets a generator's seed (other sources have
    none)."""
    options = source.options
    if source.kind == "paper":
        return [
            _scenario_case(k, f"paper{n}", paper_scenario(n))
            for k, n in enumerate(options["numbers"])
        ]
    if source.kind == "generator":
        drawn = _generated(
            options["name"],
            options["config"],
            options["seed"] + seed,
            options["count"],
            options["ranges"],
        )
        below = options["radius_below_largest_m"]
        return [
            _scenario_case(k, f"{options['name']}[{k}]", s, _radius(s, below))
            for k, s in enumerate(drawn)
        ]
    return [
        Case(
            k,
            row["label"],
            _grid(row["file"], row["resolution"]),
            *row["cells"],
            row["yaw"],
            row["radius_m"],
        )
        for k, row in enumerate(options["rows"])
    ]


def is_seeded(source: Source) -> bool:
    """Whether the spec's seeds repeat ``source`` (generators: a new draw per seed)."""
    return source.kind == "generator"


def _scenario_case(index: int, label: str, scenario, radius_m: float | None = None) -> Case:
    start = tuple(int(c) for c in np.asarray(scenario.start_ij))
    goal = tuple(int(c) for c in np.asarray(scenario.goal_ij))
    return Case(index, label, scenario.grid, start, goal, float(scenario.start_yaw), radius_m)


def _radius(scenario, below_m: float | None) -> float | None:
    """The robot radius of a generated case: ``below_m`` under the largest its start and goal
    stay connected at (`gapjax.maps.largest_radius_m`), rounded down to 0.1 mm; or None (the
    spec's robot)."""
    if below_m is None:
        return None
    radius_m = np.floor((generators.largest_radius_m(scenario) - below_m) * 1e4) / 1e4
    if radius_m <= 0:
        raise ValueError(f"a generated world admits no robot {below_m} m below its largest")
    return float(radius_m)


def _generated(name: str, config, seed: int, count: int, ranges: dict) -> list:
    _, draw = GENERATORS[name]
    if name == "narrow_gaps":
        fields = dataclasses.asdict(config)
        fields.pop("gap_multiple"), fields.pop("num_walls")
        return generators.narrow_gap_scenarios(seed, count, **ranges, **fields)
    if name == "clutter":
        return generators.cluttered_scenarios(seed, count, **dataclasses.asdict(config))
    return generators.generated_scenarios(draw, config, seed, count)


@functools.lru_cache(maxsize=64)
def _grid(file: str, resolution: float | None) -> Grid:
    grid = load_map(file)
    if resolution is None:
        return grid
    return make_grid(grid.occupied, resolution, np.asarray(grid.origin_xy))


def is_int(value) -> bool:
    """A Python int, not a bool (a YAML integer)."""
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value) -> bool:
    """A finite int or float, not a bool (a YAML number)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)


def _number(item: dict, name: str, path, key: str, default=None, positive=False):
    if name not in item:
        return default
    value = item[name]
    if not is_number(value) or (positive and value <= 0):
        bound = " > 0" if positive else ""
        raise SpecError(path, f"{key}.{name}", f"must be a finite number{bound}, got {value!r}")
    return float(value)


def _check_paper(item, folder, path, key) -> dict:
    numbers = item["paper"] if isinstance(item["paper"], list) else [item["paper"]]
    if not numbers or not all(is_int(n) and 1 <= n <= 4 for n in numbers):
        raise SpecError(
            path, f"{key}.paper", f"must be scenario numbers 1-4, got {item['paper']!r}"
        )
    return {"numbers": tuple(numbers), "files": ()}


def _check_generator(item, folder, path, key) -> dict:
    name = item["generator"]
    if name not in GENERATORS:
        known = ", ".join(GENERATORS)
        raise SpecError(path, f"{key}.generator", f"unknown generator {name!r} (known: {known})")
    count, seed = item.get("count", 1), item.get("seed", 0)
    if not is_int(count) or count < 1:
        raise SpecError(path, f"{key}.count", f"must be an integer >= 1, got {count!r}")
    if not is_int(seed) or seed < 0:
        raise SpecError(path, f"{key}.seed", f"must be an integer >= 0, got {seed!r}")
    params = item.get("params", {})
    if not isinstance(params, dict):
        raise SpecError(path, f"{key}.params", "must be a mapping of the generator's settings")
    fields, ranges = dict(params), {}
    if name == "narrow_gaps":
        ranges = {k: tuple(fields.pop(k)) for k in NARROW_GAP_RANGES if k in fields}
        for k, value in ranges.items():
            if len(value) != 2 or not all(is_number(v) for v in value):
                raise SpecError(
                    path, f"{key}.params.{k}", f"must be [low, high], got {list(value)}"
                )
    if "size" in item:
        size = item["size"]
        if name == "maze":
            raise SpecError(
                path, f"{key}.size", "a maze's size follows from params cells_y, cells_x"
            )
        if not (
            isinstance(size, list) and len(size) == 2 and all(is_int(s) and s >= 4 for s in size)
        ):
            raise SpecError(
                path, f"{key}.size", f"must be [height, width] cells (>= 4), got {size!r}"
            )
        fields["height"], fields["width"] = size
    if "resolution" in item:
        fields["resolution_m"] = _number(item, "resolution", path, key, positive=True)
    config_class, _ = GENERATORS[name]
    known = [f.name for f in dataclasses.fields(config_class)]
    for field in fields:
        if field not in known:
            raise SpecError(
                path, f"{key}.params.{field}", f"unknown setting (known: {', '.join(known)})"
            )
    try:
        config = config_class(**fields)
    except (TypeError, ValueError) as err:
        raise SpecError(path, f"{key}.params", str(err)) from None
    below = _number(item, "radius_below_largest_m", path, key)
    if below is not None and below < 0:
        raise SpecError(path, f"{key}.radius_below_largest_m", f"must be >= 0, got {below!r}")
    return {
        "name": name,
        "count": count,
        "seed": seed,
        "config": config,
        "ranges": ranges,
        "radius_below_largest_m": below,
        "files": (),
    }


def _file(item, name: str, folder, path, key) -> pathlib.Path:
    value = item.get(name)
    if not isinstance(value, str):
        raise SpecError(path, f"{key}.{name}", f"must be a path, got {value!r}")
    file = (folder / value).resolve()
    if not file.exists():
        raise SpecError(path, f"{key}.{name}", f"no such file or folder: {file}")
    return file


def _load(file: pathlib.Path, resolution, path, key) -> Grid:
    if resolution is not None and file.suffix.lower() in (".yaml", ".yml"):
        raise SpecError(path, f"{key}.resolution", f"a ROS map carries its own ({file.name})")
    try:
        return _grid(str(file), resolution)
    except (MapFormatError, ValueError) as err:
        raise SpecError(path, key, str(err)) from None


def _cells(value, grid: Grid, path, key) -> tuple[tuple[int, int], tuple[int, int]]:
    """``[x0, y0, x1, y1]`` -> ((row, col) start, (row, col) goal), inside ``grid``."""
    if not (isinstance(value, list | tuple) and len(value) == 4 and all(is_int(v) for v in value)):
        raise SpecError(path, key, f"must be [x0, y0, x1, y1] integer cells, got {value!r}")
    height, width = np.asarray(grid.occupied).shape
    for x, y in (value[:2], value[2:]):
        if not (0 <= x < width and 0 <= y < height):
            raise SpecError(path, key, f"cell x,y = {x},{y} is outside the {width}x{height} map")
    return (value[1], value[0]), (value[3], value[2])


def _row(file, resolution, cells, yaw, radius_m, label) -> dict:
    return {
        "file": str(file),
        "resolution": resolution,
        "cells": cells,
        "yaw": yaw,
        "radius_m": radius_m,
        "label": label,
    }


def _check_map(item, folder, path, key) -> dict:
    file = _file(item, "map", folder, path, key)
    resolution = _number(item, "resolution", path, key, positive=True)
    yaw = _number(item, "yaw", path, key, default=0.0)
    grid = _load(file, resolution, path, f"{key}.map")
    queries = item.get("queries")
    if not isinstance(queries, list) or not queries:
        raise SpecError(path, f"{key}.queries", "must be a non-empty list of [x0, y0, x1, y1]")
    rows = [
        _row(
            file,
            resolution,
            _cells(q, grid, path, f"{key}.queries[{k}]"),
            yaw,
            None,
            f"{file.name}#{k}",
        )
        for k, q in enumerate(queries)
    ]
    return {"rows": rows, "files": (file,)}


def _check_scen(item, folder, path, key) -> dict:
    file = _file(item, "scen", folder, path, key)
    limit = item.get("limit")
    if limit is not None and (not is_int(limit) or limit < 1):
        raise SpecError(path, f"{key}.limit", f"must be an integer >= 1, got {limit!r}")
    yaw = _number(item, "yaw", path, key, default=0.0)
    try:
        table = load_scen(file)
    except MapFormatError as err:
        raise SpecError(path, f"{key}.scen", str(err)) from None
    map_file = (
        _file(item, "map", folder, path, key) if "map" in item else file.parent / table.map_name
    )
    if not map_file.exists():
        raise SpecError(
            path, f"{key}.map", f"the scen's map {table.map_name} is not beside it; name it"
        )
    grid = _load(map_file, None, path, f"{key}.map")
    count = len(table.start_xy) if limit is None else min(limit, len(table.start_xy))
    rows = []
    for k in range(count):
        query = [int(v) for v in (*table.start_xy[k], *table.goal_xy[k])]
        cells = _cells(query, grid, path, f"{key}.scen row {k + 1}")
        rows.append(_row(map_file, None, cells, yaw, None, f"{file.name}#{k}"))
    return {"rows": rows, "files": (file, map_file)}


def _check_folder(item, folder, path, key) -> dict:
    root = _file(item, "folder", folder, path, key)
    name = item.get("queries", "queries.json")
    resolution = _number(item, "resolution", path, key, positive=True)
    queries_file = root / str(name)
    try:
        entries = json.loads(queries_file.read_text())
    except OSError:
        raise SpecError(path, f"{key}.queries", f"no queries file {queries_file}") from None
    except json.JSONDecodeError as err:
        raise SpecError(path, f"{key}.queries", f"{queries_file} is not JSON ({err})") from None
    if not isinstance(entries, list) or not entries:
        raise SpecError(
            path, f"{key}.queries", f"{queries_file} must hold a non-empty list of rows"
        )
    rows, files = [], {queries_file}
    for k, entry in enumerate(entries):
        at = f"{key}.queries[{k}]"
        if not isinstance(entry, dict) or not {"map", "start", "goal"} <= set(entry):
            raise SpecError(path, at, "each row needs map, start [x, y] and goal [x, y]")
        unknown = set(entry) - {"map", "start", "goal", "yaw", "radius_m", "resolution"}
        if unknown:
            raise SpecError(path, f"{at}.{sorted(unknown)[0]}", "unknown key")
        file = _file(entry, "map", root, path, at)
        own = _number(entry, "resolution", path, at, default=resolution, positive=True)
        grid = _load(file, own, path, at)
        start, goal = entry["start"], entry["goal"]
        if not (isinstance(start, list) and isinstance(goal, list)):
            raise SpecError(path, at, "start and goal must be [x, y] cells")
        cells = _cells([*start, *goal], grid, path, at)
        yaw = _number(entry, "yaw", path, at, default=0.0)
        radius = _number(entry, "radius_m", path, at, positive=True)
        rows.append(_row(file, own, cells, yaw, radius, f"{file.name}#{k}"))
        files.add(file)
    return {"rows": rows, "files": tuple(sorted(files))}


_CHECKS = {
    "paper": _check_paper,
    "generator": _check_generator,
    "map": _check_map,
    "scen": _check_scen,
    "folder": _check_folder,
}
