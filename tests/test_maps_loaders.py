"""Map and scenario loaders on the real shared maps and on malformed files."""

import numpy as np
import pytest

from gapjax.maps.grid import cell_to_world, world_to_cell
from gapjax.maps.loaders import (
    MapFormatError,
    load_map,
    load_npy,
    load_png,
    load_ros_map,
    load_scen,
)

# (file, height, width, obstacle cells) read off the files by an independent count below.
MOVINGAI = sorted(
    [
        "mapf/Berlin_1_256",
        "mapf/den312d",
        "mapf/den520d",
        "mapf/empty-32-32",
        "mapf/ht_chantry",
        "mapf/lak303d",
        "mapf/maze-128-128-2",
        "mapf/maze-32-32-2",
        "mapf/ost003d",
        "mapf/random-32-32-20",
        "mapf/random-64-64-10",
        "mapf/room-32-32-4",
        "mapf/warehouse-10-20-10-2-1",
        "single/64room_005",
        "single/Boston_0_256",
        "single/den312d",
        "single/random512-40-5",
    ]
)


def _scen_path(data_dir, name):
    folder, stem = name.split("/")
    suffix = "-random-1.scen" if folder == "mapf" else ".map.scen"
    return data_dir / "movingai" / folder / f"{stem}{suffix}"


def _raw_rows(path):
    lines = path.read_bytes().decode().replace("\r\n", "\n").split("\n")
    height = int(lines[1].split()[1])
    return lines[4 : 4 + height]


@pytest.mark.parametrize("name", MOVINGAI)
def test_movingai_maps_match_raw_characters(data_dir, name):
    path = data_dir / "movingai" / f"{name}.map"
    grid = load_map(path)
    rows = _raw_rows(path)
    expected = np.array([[c in "@OTW" for c in row] for row in rows])
    assert grid.shape == expected.shape
    np.testing.assert_array_equal(np.asarray(grid.occupied), expected)
    assert float(grid.resolution) == 1.0


@pytest.mark.parametrize("name", MOVINGAI)
def test_scen_rows_are_free_cells_of_their_map(data_dir, name):
    grid = load_map(data_dir / "movingai" / f"{name}.map")
    scen = load_scen(_scen_path(data_dir, name), map_shape=grid.shape)
    assert (scen.height, scen.width) == grid.shape
    occupied = np.asarray(grid.occupied)
    for cells in (scen.start_xy, scen.goal_xy):
        assert not occupied[cells[:, 1], cells[:, 0]].any()  # x = column, y = row
    assert np.all(scen.optimal >= 0)


def test_scen_first_row_values(data_dir):
    scen = load_scen(data_dir / "movingai/mapf/den312d-random-1.scen")
    # first data row of the file: "16 den312d.map 65 81 61 40 8 14 66.69848480"
    assert scen.map_name == "den312d.map"
    assert (scen.width, scen.height) == (65, 81)
    np.testing.assert_array_equal(scen.start_xy[0], [61, 40])
    np.testing.assert_array_equal(scen.goal_xy[0], [8, 14])
    assert scen.optimal[0] == pytest.approx(66.69848480)
    assert len(scen.optimal) == 1000


def test_boston_crlf_and_known_cells(data_dir):
    path = data_dir / "movingai/single/Boston_0_256.map"
    assert b"\r\n" in path.read_bytes()
    grid = load_map(path)
    assert grid.shape == (256, 256)
    rows = _raw_rows(path)
    occupied = np.asarray(grid.occupied)
    for row, col in [(0, 0), (100, 37), (255, 255), (128, 128)]:
        assert occupied[row, col] == (rows[row][col] in "@OTW")


def test_ros_maps_follow_map_server_semantics(data_dir):
    from PIL import Image

    for name, shape, res, origin in [
        ("TenByTen", (10, 10), 1.0, (0.0, 0.0)),
        ("depot", (307, 604), 0.05, (0.0, 0.0)),
        ("tb3_sandbox", (384, 384), 0.05, (-10.0, -10.0)),
    ]:
        grid = load_map(data_dir / "ros" / f"{name}.yaml")
        assert grid.shape == shape
        assert float(grid.resolution) == pytest.approx(res)
        np.testing.assert_allclose(np.asarray(grid.origin_xy), origin)
        pixels = np.asarray(Image.open(data_dir / "ros" / f"{name}.pgm"))
        p = (255 - pixels.astype(float)) / 255
        free_thresh = 0.25 if name == "depot" else 0.196
        np.testing.assert_array_equal(np.asarray(grid.occupied), ~(p < free_thresh))


def test_ros_unknown_option_and_tiny_map(data_dir):
    path = data_dir / "malformed/tiny_ok.yaml"
    blocked = np.asarray(load_ros_map(path).occupied)
    free = np.asarray(load_ros_map(path, unknown="free").occupied)
    # tiny.pgm: 254 free, 0 occupied, 205 unknown (p = 0.196, not < free_thresh)
    np.testing.assert_array_equal(blocked, [[0, 0, 1, 1], [0, 1, 0, 0], [1, 0, 0, 1]])
    np.testing.assert_array_equal(free, [[0, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


def test_ros_world_transform_round_trip(data_dir):
    grid = load_map(data_dir / "malformed/tiny_ok.yaml")  # origin (-1, 2), 0.5 m cells, 3 rows
    # the bottom-left cell (row 2, col 0) has its centre 0.25 m inside the origin corner
    np.testing.assert_allclose(np.asarray(cell_to_world(grid, np.array([2, 0]))), [-0.75, 2.25])
    np.testing.assert_allclose(np.asarray(cell_to_world(grid, np.array([0, 3]))), [0.75, 3.25])
    cells = np.array([[r, c] for r in range(3) for c in range(4)])
    back = np.asarray(world_to_cell(grid, cell_to_world(grid, cells)))
    np.testing.assert_array_equal(back, cells)


def test_png_and_npy(tmp_path):
    from PIL import Image

    pixels = np.array([[0, 255, 127], [128, 10, 200]], dtype=np.uint8)
    Image.fromarray(pixels).save(tmp_path / "m.png")
    np.testing.assert_array_equal(np.asarray(load_png(tmp_path / "m.png").occupied), pixels < 128)
    array = np.array([[0, 2, 0], [0.0, 0, -1]])
    np.save(tmp_path / "m.npy", array)
    np.testing.assert_array_equal(np.asarray(load_npy(tmp_path / "m.npy").occupied), array != 0)


MALFORMED = [
    ("missing_type.map", "type octile", 1),
    ("missing_height.map", "height", 2),
    ("wrong_row_length.map", "4 cells", 6),
    ("unknown_char.map", "unknown map character", 6),
    ("too_few_rows.map", "height 4", None),
    ("missing_map_line.map", "'map'", 4),
    ("other_size.scen", "5x5", 3),
    ("goal_out_of_bounds.scen", "goal (3,1) outside", 2),
    ("short_row.scen", "9 tab-separated", 2),
    ("missing_version.scen", "version", 1),
    ("image_missing.yaml", "missing.pgm", None),
    ("missing_resolution.yaml", "resolution", None),
    ("bad_resolution.yaml", "resolution", None),
    ("bad_origin.yaml", "origin", None),
    ("bad_syntax.yaml", "invalid YAML", None),
    ("bad_mode.yaml", "mode", None),
    ("corrupt_image.yaml", "unreadable image", None),
    ("garbage.png", "unreadable image", None),
    ("garbage.npy", "not a plain .npy", None),
    ("three_d.npy", "2-D", None),
    ("nan.npy", "NaN", None),
    ("objects.npy", "numeric", None),
    ("does_not_exist.map", "not found", None),
    ("tiny.pgm.txt", "unknown map type", None),
]


@pytest.mark.parametrize("name,message,line", MALFORMED)
def test_malformed_files_raise_map_format_error(data_dir, name, message, line):
    path = data_dir / "malformed" / name
    with pytest.raises(MapFormatError) as info:
        if name.endswith(".scen"):
            load_scen(path, map_shape=(2, 3))
        else:
            load_map(path)
    text = str(info.value)
    assert str(path) in text
    assert message in text
    if line is not None:
        assert info.value.line == line
        assert f"{path}:{line}:" in text


def test_crlf_map_parses(data_dir):
    grid = load_map(data_dir / "malformed/crlf_ok.map")
    np.testing.assert_array_equal(np.asarray(grid.occupied), [[0, 1, 0], [0, 1, 0]])


@pytest.mark.parametrize("name", ["alternating_gaps_032_moore_c8", "shifting_gaps_032_moore_c8"])
@pytest.mark.parametrize("split,count", [("train", 800), ("validation", 100), ("test", 100)])
def test_mpd_splits(data_dir, name, split, count):
    from gapjax.maps.loaders import load_mpd

    maps = load_mpd(data_dir / "mpd" / f"{name}.npz", split)
    assert maps.occupied.shape == (count, 32, 32) and maps.occupied.dtype == bool
    raw = np.load(data_dir / "mpd" / f"{name}.npz")
    first = {"train": 0, "validation": 4, "test": 8}[split]
    np.testing.assert_array_equal(maps.occupied, raw[f"arr_{first}"] == 0)
    rows, cols = maps.goal_ij[:, 0], maps.goal_ij[:, 1]
    assert np.all(raw[f"arr_{first + 1}"][np.arange(count), 0, rows, cols] == 1)
    assert not maps.occupied[np.arange(count), rows, cols].any()  # goals are free
    assert np.all(maps.distance[np.arange(count), rows, cols] == 0)
    assert np.all(np.isinf(maps.distance[maps.occupied]))
    for distance in maps.distance[:3]:  # unit moves, 8-connected: one less at a neighbour
        padded = np.pad(distance, 1, constant_values=np.inf)
        shifts = [(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1) if (a, b) != (0, 0)]
        best = np.min([padded[1 + a : 33 + a, 1 + b : 33 + b] for a, b in shifts], axis=0)
        moving = np.isfinite(distance) & (distance > 0)
        np.testing.assert_array_equal(best[moving], distance[moving] - 1)


def test_mpd_bad_file(data_dir):
    from gapjax.maps.loaders import load_mpd

    with pytest.raises(MapFormatError, match="planning-datasets"):
        load_mpd(data_dir / "malformed/garbage.npy")
