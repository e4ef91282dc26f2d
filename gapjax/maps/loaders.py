"""Map and scenario file loaders: MovingAI ``.map``/``.scen``, ROS map_server ``.yaml`` +
``.pgm``, ``.png`` and ``.npy``.

Every malformed input raises `MapFormatError`, whose message names the file and, where there
is one, the line. Loaders are eager Python (file parsing never runs under ``jit``); they return
a `gapjax.maps.Grid`.
"""

from __future__ import annotations

import pathlib
from typing import NamedTuple

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from gapjax.maps.grid import Grid, make_grid

MOVINGAI_PASSABLE = frozenset(".GS")
MOVINGAI_BLOCKED = frozenset("@OTW")
PNG_DARK_THRESHOLD = 128  # pixels with value < 128 are obstacles
ROS_REQUIRED_KEYS = ("image", "resolution", "origin")


class MapFormatError(ValueError):
    """A map or scenario file could not be read; ``str(err)`` names the file and line."""

    def __init__(self, path, message: str, line: int | None = None):
        where = f"{path}" if line is None else f"{path}:{line}"
        super().__init__(f"{where}: {message}")
        self.path = str(path)
        self.line = line


class ScenTable(NamedTuple):
    """Rows of a MovingAI ``.scen`` file (numpy arrays, one row per query).

    Attributes:
      bucket: (N,) int.
      start_xy: (N, 2) int, (x = column, y = row) from the top-left.
      goal_xy: (N, 2) int.
      optimal: (N,) float64, optimal 8-connected length without corner cutting.
      map_name: the map file named by the rows.
      width, height: map size stated by the rows.
    """

    bucket: np.ndarray
    start_xy: np.ndarray
    goal_xy: np.ndarray
    optimal: np.ndarray
    map_name: str
    width: int
    height: int


def _read_lines(path: pathlib.Path) -> list[str]:
    try:
        text = path.read_text(encoding="ascii")
    except FileNotFoundError:
        raise MapFormatError(path, "file not found") from None
    except (UnicodeDecodeError, IsADirectoryError) as err:
        raise MapFormatError(path, f"not a text file ({err.__class__.__name__})") from None
    return text.splitlines()  # tolerates CRLF and a missing final newline


def _header_int(path, lines: list[str], index: int, key: str) -> int:
    if index >= len(lines):
        raise MapFormatError(path, f"missing header line '{key} N'", index + 1)
    parts = lines[index].split()
    if len(parts) != 2 or parts[0] != key or not parts[1].isdigit() or int(parts[1]) == 0:
        raise MapFormatError(path, f"expected '{key} N' (N > 0), got {lines[index]!r}", index + 1)
    return int(parts[1])


def _parse_movingai_rows(path, rows: list[str], width: int, first_line: int) -> np.ndarray:
    occupied = np.zeros((len(rows), width), dtype=bool)
    for r, row in enumerate(rows):
        line_no = first_line + r
        if len(row) != width:
            raise MapFormatError(path, f"row has {len(row)} cells, header says {width}", line_no)
        unknown = set(row) - MOVINGAI_PASSABLE - MOVINGAI_BLOCKED
        if unknown:
            raise MapFormatError(path, f"unknown map character(s) {sorted(unknown)}", line_no)
        occupied[r] = [c in MOVINGAI_BLOCKED for c in row]
    return occupied


def load_movingai_map(path) -> Grid:
    """Reads a MovingAI ``.map`` (``type octile``, ``height``, ``width``, ``map``, rows).

    Passable: ``.`` ``G`` ``S``; blocked: ``@`` ``O`` ``T`` ``W``. Resolution 1 m/cell.
    """
    path = pathlib.Path(path)
    lines = _read_lines(path)
    if not lines or lines[0].split() != ["type", "octile"]:
        raise MapFormatError(path, "missing header line 'type octile'", 1)
    height = _header_int(path, lines, 1, "height")
    width = _header_int(path, lines, 2, "width")
    if len(lines) < 4 or lines[3].strip() != "map":
        raise MapFormatError(path, "missing header line 'map'", 4)
    rows = [line for line in lines[4:]]
    while rows and rows[-1] == "":
        rows.pop()
    if len(rows) != height:
        raise MapFormatError(path, f"found {len(rows)} map rows, header says height {height}")
    return make_grid(_parse_movingai_rows(path, rows, width, first_line=5))


def _parse_scen_row(path, line: str, line_no: int):
    fields = line.split("\t")
    if len(fields) != 9:
        raise MapFormatError(path, f"expected 9 tab-separated fields, got {len(fields)}", line_no)
    try:
        ints = [int(f) for f in (fields[0], *fields[2:8])]
        optimal = float(fields[8])
    except ValueError:
        raise MapFormatError(path, f"non-numeric field in {line!r}", line_no) from None
    if not np.isfinite(optimal) or optimal < 0:
        raise MapFormatError(path, f"optimal length must be finite and >= 0: {line!r}", line_no)
    return fields[1], ints, optimal


def _check_scen_row(path, line_no, name, ints, first, shape):
    bucket, width, height, sx, sy, gx, gy = ints
    if first is not None and (name, width, height) != first:
        raise MapFormatError(path, f"row refers to {name} {width}x{height}, not {first}", line_no)
    if shape is not None and (height, width) != tuple(shape):
        raise MapFormatError(
            path, f"row is for a {width}x{height} map, the map is {shape[1]}x{shape[0]}", line_no
        )
    for label, x, y in (("start", sx, sy), ("goal", gx, gy)):
        if not (0 <= x < width and 0 <= y < height):
            raise MapFormatError(
                path, f"{label} ({x},{y}) outside the {width}x{height} map", line_no
            )


def load_scen(path, map_shape: tuple[int, int] | None = None) -> ScenTable:
    """Reads a MovingAI ``.scen`` (``version 1`` then 9 tab-separated fields per row).

    Args:
      path: the ``.scen`` file.
      map_shape: optional (H, W) of the map the rows are used on; rows stating another size
        raise `MapFormatError`.
    """
    path = pathlib.Path(path)
    lines = _read_lines(path)
    if not lines or lines[0].split()[:1] != ["version"]:
        raise MapFormatError(path, "missing header line 'version 1'", 1)
    first, rows = None, []
    for line_no, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        name, ints, optimal = _parse_scen_row(path, line, line_no)
        _check_scen_row(path, line_no, name, ints, first, map_shape)
        first = first or (name, ints[1], ints[2])
        rows.append((*ints, optimal))
    if not rows:
        raise MapFormatError(path, "no scenario rows")
    table = np.array(rows, dtype=np.float64)
    as_int = table[:, :7].astype(np.int64)
    return ScenTable(
        bucket=as_int[:, 0],
        start_xy=as_int[:, 3:5],
        goal_xy=as_int[:, 5:7],
        optimal=table[:, 7],
        map_name=first[0],
        width=first[1],
        height=first[2],
    )


def _read_image(path: pathlib.Path) -> np.ndarray:
    try:
        with Image.open(path) as image:
            return np.asarray(image.convert("L"), dtype=np.uint8)
    except FileNotFoundError:
        raise MapFormatError(path, "image file not found") from None
    except (UnidentifiedImageError, OSError) as err:
        raise MapFormatError(path, f"unreadable image ({err})") from None


def _ros_yaml(path: pathlib.Path) -> dict:
    try:
        meta = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise MapFormatError(path, "file not found") from None
    except yaml.YAMLError as err:
        line = getattr(getattr(err, "problem_mark", None), "line", None)
        line = None if line is None else line + 1
        raise MapFormatError(path, f"invalid YAML: {err}", line) from None
    if not isinstance(meta, dict):
        raise MapFormatError(path, "expected a YAML mapping of map_server keys")
    missing = [k for k in ROS_REQUIRED_KEYS if k not in meta]
    if missing:
        raise MapFormatError(path, f"missing key(s) {missing}")
    return meta


def _ros_number(path, meta: dict, key: str, default=None) -> float:
    value = meta.get(key, default)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise MapFormatError(path, f"key '{key}' must be a number, got {value!r}") from None
    if not np.isfinite(number):
        raise MapFormatError(path, f"key '{key}' must be finite, got {value!r}")
    return number


def _ros_origin(path, meta: dict) -> tuple[float, float]:
    origin = meta["origin"]
    if not isinstance(origin, list | tuple) or len(origin) != 3:
        raise MapFormatError(path, f"key 'origin' must be [x, y, yaw], got {origin!r}")
    x, y, yaw = (_ros_number(path, {"origin": v}, "origin") for v in origin)
    if yaw != 0.0:
        raise MapFormatError(path, f"rotated maps are not supported (origin yaw {yaw})")
    return x, y


def ros_occupancy(pixels: np.ndarray, meta: dict, path, unknown: str = "blocked") -> np.ndarray:
    """map_server trinary semantics: p = (255 - v) / 255 (or v / 255 with ``negate: 1``);
    occupied if p > occupied_thresh, free if p < free_thresh, else unknown."""
    negate = int(_ros_number(path, meta, "negate", 0))
    occ_t = _ros_number(path, meta, "occupied_thresh", 0.65)
    free_t = _ros_number(path, meta, "free_thresh", 0.196)
    if not 0.0 <= free_t <= occ_t <= 1.0:
        raise MapFormatError(
            path, f"need 0 <= free_thresh <= occupied_thresh <= 1 ({free_t}, {occ_t})"
        )
    mode = meta.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise MapFormatError(path, f"key 'mode' must be trinary, scale or raw, got {mode!r}")
    p = pixels.astype(np.float64) / 255.0
    p = p if negate else 1.0 - p
    occupied, free = p > occ_t, p < free_t
    unknown_cells = ~occupied & ~free
    return occupied | unknown_cells if unknown == "blocked" else occupied


def load_ros_map(path, unknown: str = "blocked") -> Grid:
    """Reads a ROS map_server map: the ``.yaml`` and the image it names (PGM/PNG).

    Args:
      path: the ``.yaml`` file.
      unknown: "blocked" (default: unknown cells are obstacles) or "free".
    """
    if unknown not in ("blocked", "free"):
        raise ValueError(f"unknown must be 'blocked' or 'free', got {unknown!r}")
    path = pathlib.Path(path)
    meta = _ros_yaml(path)
    resolution = _ros_number(path, meta, "resolution")
    if resolution <= 0:
        raise MapFormatError(path, f"key 'resolution' must be > 0, got {resolution}")
    image_path = path.parent / str(meta["image"])
    if not image_path.is_file():
        raise MapFormatError(path, f"image {meta['image']!r} not found next to the YAML file")
    try:
        pixels = _read_image(image_path)
    except MapFormatError as err:
        raise MapFormatError(path, f"image {meta['image']!r}: {err}") from None
    occupied = ros_occupancy(pixels, meta, path, unknown)
    return make_grid(occupied, resolution, _ros_origin(path, meta))


def load_png(path, resolution: float = 1.0) -> Grid:
    """Reads an image map: pixels darker than 128 (in grey) are obstacles."""
    path = pathlib.Path(path)
    return make_grid(_read_image(path) < PNG_DARK_THRESHOLD, resolution)


def load_npy(path, resolution: float = 1.0) -> Grid:
    """Reads a 2-D ``.npy`` array; nonzero entries are obstacles."""
    path = pathlib.Path(path)
    try:
        array = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise MapFormatError(path, "file not found") from None
    except ValueError as err:
        raise MapFormatError(path, f"not a plain .npy array ({err})") from None
    if array.ndim != 2 or array.size == 0:
        raise MapFormatError(path, f"expected a non-empty 2-D array, got shape {array.shape}")
    if not np.issubdtype(array.dtype, np.number) and array.dtype != bool:
        raise MapFormatError(path, f"expected a numeric array, got dtype {array.dtype}")
    if np.issubdtype(array.dtype, np.floating) and not np.all(np.isfinite(array)):
        raise MapFormatError(path, "array contains NaN or infinite values")
    return make_grid(array != 0, resolution)


MPD_SPLITS = {"train": 0, "validation": 4, "test": 8}
MPD_UNREACHABLE = 1024.0  # the files' (negated) distance of obstacles and unreachable cells


class MPDMaps(NamedTuple):
    """One split of a Neural A* "planning-datasets" ``.npz`` (omron-sinicx/planning-datasets).

    Attributes:
      occupied: (N, H, W) bool, True = obstacle (the file stores 1 = free).
      goal_ij: (N, 2) int, the goal cell (row, col) of each map.
      distance: (N, H, W) float, optimal distance-to-goal under the dataset's own cost rule
        (every move costs 1, corner cutting allowed); inf on obstacles and unreachable cells
        (the file stores the negated distance, with -1024 there).
    """

    occupied: np.ndarray
    goal_ij: np.ndarray
    distance: np.ndarray


def load_mpd(path, split: str = "test") -> MPDMaps:
    """Reads one split ("train", "validation", "test") of a planning-datasets ``.npz``."""
    path = pathlib.Path(path)
    if split not in MPD_SPLITS:
        raise ValueError(f"split must be one of {sorted(MPD_SPLITS)}, got {split!r}")
    first = MPD_SPLITS[split]
    try:
        with np.load(path, allow_pickle=False) as data:
            maps, goals, _, dist = (data[f"arr_{first + k}"] for k in range(4))
    except FileNotFoundError:
        raise MapFormatError(path, "file not found") from None
    except (KeyError, ValueError, OSError) as err:
        raise MapFormatError(path, f"not a planning-datasets .npz ({err})") from None
    if maps.ndim != 3 or goals.shape != (len(maps), 1, *maps.shape[1:]):
        raise MapFormatError(path, f"unexpected array shapes {maps.shape}, {goals.shape}")
    goal_flat = goals.reshape(len(maps), -1).argmax(axis=1)
    goal_ij = np.stack(np.unravel_index(goal_flat, maps.shape[1:]), axis=-1)
    distance = -np.asarray(dist[:, 0], dtype=float)
    distance[distance >= MPD_UNREACHABLE] = np.inf
    return MPDMaps(maps == 0, goal_ij, distance)


_LOADERS = {
    ".map": load_movingai_map,
    ".yaml": load_ros_map,
    ".yml": load_ros_map,
    ".png": load_png,
    ".pgm": load_png,
    ".npy": load_npy,
}


def load_map(path, **options) -> Grid:
    """Loads any supported map file, chosen by suffix (.map, .yaml/.yml, .png/.pgm, .npy)."""
    path = pathlib.Path(path)
    loader = _LOADERS.get(path.suffix.lower())
    if loader is None:
        known = ", ".join(sorted(_LOADERS))
        raise MapFormatError(path, f"unknown map type {path.suffix!r} (known: {known})")
    return loader(path, **options)
