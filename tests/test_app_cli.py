"""The command line: output contract and one-line errors with exit status 2."""

import json

import pytest

from gapjax.app.cli import main, parse_cell


def test_info_json(data_dir, capsys):
    assert main(["info", str(data_dir / "movingai/mapf/den312d.map"), "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert (row["height"], row["width"]) == (81, 65)
    assert 0 < row["free_fraction"] < 1 and row["free_components"] >= 1


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (["info", "tests/data/malformed/unknown_char.map"], "unknown_char.map:6"),
        (["info", "tests/data/malformed/image_missing.yaml"], "missing.pgm"),
        (["info", "nowhere.npy"], "not found"),
        (["info"], "required"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_is_one_error_line_with_status_2(argv, fragment, capsys):
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gapjax: error: ")
    assert fragment in lines[0]
    assert captured.out == ""


def test_parse_cell_is_x_then_y():
    assert parse_cell("3,15") == (15, 3)


@pytest.mark.slow  # ~28 s from a cold cache: both pipelines' programs (make test-slow)
def test_demo_writes_figure_and_table(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--samples", "401"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["metric", "conventional", "gap"]
    status = next(line for line in lines if line.startswith("status"))
    assert status.split()[1:] == ["OK", "OK"]
    episode = next(line for line in lines if line.startswith("episode status"))
    assert episode.split()[2:] == ["OK", "OK"]  # both pipelines arrive
    figure = tmp_path / "demo.png"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _json_rows(capsys):
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


def test_plan_scen_rows_are_exact(data_dir, capsys):
    folder = data_dir / "movingai/mapf"
    argv = ["plan", str(folder / "den312d.map"), "--scen", str(folder / "den312d-random-1.scen")]
    assert main([*argv, "--limit", "12", "--json", "--count-expanded"]) == 0
    rows = _json_rows(capsys)
    assert len(rows) == 12
    for row in rows:
        assert row["status"] == "OK"
        assert abs(row["length"] - row["optimal"]) < 1e-6
        assert row["pruned_length"] <= row["length"] + 1e-9
        for key in ("expanded", "turning_points", "time_s", "pruned_min_clearance"):
            assert row[key] >= 0


def test_plan_gap_planner_with_trajectory(tmp_path, capsys):
    import numpy as np

    from gapjax.maps import paper_scenario

    np.save(tmp_path / "s4.npy", np.asarray(paper_scenario(4).grid.occupied).astype(np.uint8))
    argv = ["plan", str(tmp_path / "s4.npy"), "--start", "3,15", "--goal", "26,15"]
    assert main([*argv, "--planner", "gap", "--trajectory", "--json"]) == 0
    (row,) = _json_rows(capsys)
    assert row["status"] == "OK" and row["length"] > 22
    assert row["expanded"] is None  # counted only with --count-expanded
    for key in ("traj_status", "traj_duration", "traj_max_curvature", "qp_time_s"):
        assert key in row
    assert row["traj_duration"] > 0


def test_plan_unreachable_goal_is_a_status_not_an_error(tmp_path, capsys):
    import numpy as np

    walled = np.zeros((5, 7), dtype=np.uint8)
    walled[:, 3] = 1
    np.save(tmp_path / "wall.npy", walled)
    assert (
        main(["plan", str(tmp_path / "wall.npy"), "--start", "0,0", "--goal", "6,4", "--json"]) == 0
    )
    (row,) = _json_rows(capsys)
    assert row["status"] == "NO_PATH" and row["length"] is None


@pytest.mark.parametrize(
    "extra,fragment",
    [
        (["--start", "0,0", "--goal", "8,14"], "start 0,0 is on an obstacle"),
        (["--start", "61,40", "--goal", "65,14"], "goal 65,14 is outside"),
        (["--start", "61,40"], "needs --start X,Y and --goal X,Y"),
        (["--start", "61;40", "--goal", "8,14"], "expected a cell"),
        (["--scen", "tests/data/malformed/other_size.scen"], "other_size.scen:2"),
        (["--scen", "tests/data/movingai/mapf/den312d-random-1.scen", "--limit", "0"], "positive"),
        (["--start", "61,40", "--goal", "8,14", "--planner", "magic"], "invalid choice"),
    ],
)
def test_plan_bad_input(extra, fragment, capsys):
    assert main(["plan", "tests/data/movingai/mapf/den312d.map", *extra]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert line.startswith("gapjax: error: ") and fragment in line


def test_gaps_json_on_a_door(tmp_path, capsys):
    import numpy as np

    room = np.zeros((20, 20), dtype=np.uint8)
    room[[0, -1], :] = room[:, [0, -1]] = 1
    room[:, 10] = 1
    room[8:11, 10] = 0  # a 3-cell door in the middle wall
    np.save(tmp_path / "door.npy", room)
    assert main(["gaps", str(tmp_path / "door.npy"), "--robot-radius", "0.5", "--json"]) == 0
    rows = _json_rows(capsys)
    assert len(rows) == 1
    (door,) = rows
    assert door["center"] == pytest.approx([10.0, 9.0]) and door["width"] == pytest.approx(3.0)
    assert door["cells"] == 3 and abs(door["orientation"][1]) == pytest.approx(1.0)


def test_plan_world_coordinates_map_to_cells(data_dir, capsys):
    # TenByTen: 1 m cells, origin (0, 0) at the bottom-left corner, row 0 at the top
    argv = ["plan", str(data_dir / "ros/TenByTen.yaml"), "--world", "--json"]
    assert main([*argv, "--start", "0.5,0.5", "--goal", "5.2,9.9"]) == 0
    (row,) = _json_rows(capsys)
    assert row["status"] == "OK"
    assert row["pruned_xy"][0] == [0, 9] and row["pruned_xy"][-1] == [5, 0]
    assert main([*argv, "--start", "0.5,0.5,1", "--goal", "5.2,9.9"]) == 2
    assert "expected X,Y in metres" in capsys.readouterr().err


def _corridor_npy(tmp_path):
    import numpy as np

    room = np.zeros((40, 40), dtype=np.uint8)
    room[[0, -1], :] = room[:, [0, -1]] = 1
    room[:, 20] = 1
    room[15:22, 20] = 0  # a door
    path = tmp_path / "room.npy"
    np.save(path, room)
    return path


def test_dwa_json_fields_and_plot(tmp_path, capsys):
    room = _corridor_npy(tmp_path)
    argv = ["dwa", str(room), "--resolution", "0.1", "--pose", "5,18,0.2", "--velocity", "0.3,0"]
    argv += ["--subgoal", "30,18", "--samples", "401", "--json", "--plot", str(tmp_path / "f.png")]
    assert main(argv) == 0
    (row,) = _json_rows(capsys)
    assert {"v", "w", "admissible", "status", "terms", "samples", "horizon_steps"} <= set(row)
    assert row["status"] == "OK" and 0 < row["admissible"] <= row["samples"]
    assert row["samples"] == 401 and row["step_time_s"] > 0
    assert set(row["terms"]) == {"heading", "clearance", "velocity", "gap", "wall"}
    assert 0.2 - 1e-9 <= row["v"] <= 0.4 + 1e-9  # within the window of one 0.1 s period
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    conventional = [*argv[:-2], "--pipeline", "conventional"]
    assert main(conventional) == 0
    (row,) = _json_rows(capsys)
    # the conventional (Fox et al.) DWA: no gap term, no near-wall penalty
    assert set(row["terms"]) == {"heading", "clearance", "velocity"}


def test_dwa_weights_file(tmp_path, capsys):
    from gapjax.episode.weights_file import load_weights, write_weights
    from gapjax.local import DWAWeights

    room = _corridor_npy(tmp_path)
    good = tmp_path / "w.json"
    write_weights(good, "gap", DWAWeights.paper()._replace(gap=2.0))
    pipeline, weights = load_weights(good)
    assert pipeline == "gap" and float(weights.gap) == 2.0
    argv = ["dwa", str(room), "--resolution", "0.1", "--pose", "5,18,0", "--velocity", "0,0"]
    argv += ["--subgoal", "30,18", "--samples", "101", "--json"]
    assert main([*argv, "--weights", str(good)]) == 0
    capsys.readouterr()
    values = {name: 1.0 for name in DWAWeights._fields}
    for broken, fragment in [
        ({**values, "speed": 1.0}, "unknown weight 'speed'"),
        ({k: v for k, v in values.items() if k != "gap"}, "missing weight 'gap'"),
        ({**values, "gap": -1.0}, "'gap' must be >= 0"),
        ({**values, "heading": "fast"}, "'heading' must be a finite number"),
    ]:
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps({"pipeline": "gap", "weights": broken}))
        assert main([*argv, "--weights", str(bad)]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line.startswith("gapjax: error: ") and fragment in line and "bad.json" in line


@pytest.mark.parametrize(
    "extra,fragment",
    [
        (["--pose", "0,0,0", "--velocity", "0,0", "--subgoal", "30,18"], "on an obstacle"),
        (["--pose", "50,5,0", "--velocity", "0,0", "--subgoal", "30,18"], "outside"),
        (["--pose", "5,18", "--velocity", "0,0", "--subgoal", "30,18"], "3 finite numbers"),
        (["--pose", "5,18,0", "--velocity", "nan,0", "--subgoal", "30,18"], "2 finite numbers"),
        (["--pose", "5,18,0", "--velocity", "0,0", "--subgoal", "30,18", "--samples", "3"], "5"),
    ],
)
def test_dwa_bad_input(tmp_path, extra, fragment, capsys):
    room = _corridor_npy(tmp_path)
    assert main(["dwa", str(room), "--resolution", "0.1", *extra]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert line.startswith("gapjax: error: ") and fragment in line


def test_resolution_flag(tmp_path, data_dir, capsys):
    room = _corridor_npy(tmp_path)
    assert main(["info", str(room), "--resolution", "0.25", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["resolution_m"] == 0.25
    assert main(["info", str(data_dir / "ros/TenByTen.yaml"), "--resolution", "0.5"]) == 2
    assert "does not apply to ROS maps" in capsys.readouterr().err
    assert main(["info", str(room), "--resolution", "-1"]) == 2


RUN_FIELDS = {
    "status",
    "success",
    "collision",
    "motion_time",
    "path_length",
    "avg_curvature",
    "tracking_error",
    "min_clearance",
    "steps",
    "control_time_s",
}


def test_run_json_fields_and_plot(tmp_path, capsys):
    room = _corridor_npy(tmp_path)  # 40 x 40 at 0.1 m: a wall with a 7-cell door
    figure = tmp_path / "run.png"
    argv = ["run", str(room), "--resolution", "0.1", "--start", "5,18,0", "--goal", "34,18"]
    argv += ["--samples", "401", "--robot-radius", "0.1", "--json"]
    assert main([*argv, "--plot", str(figure)]) == 0
    (row,) = _json_rows(capsys)
    assert RUN_FIELDS <= set(row)
    assert row["status"] == "OK" and row["success"] and not row["collision"]
    assert row["min_clearance"] > 0 and 0 < row["steps"] < row["max_steps"]
    assert 2.9 - 0.2 <= row["path_length"] <= 1.2 * 2.9  # 29 cells door to door, 0.1 m each
    assert row["motion_time"] == pytest.approx(row["steps"] * 0.1)
    assert row["control_time_s"] > 0 and row["samples"] == 401
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow  # discs: tests/test_episode_traffic.py; `gapjax run`: the JSON test
def test_run_with_a_disc_on_the_start_is_a_collision(tmp_path, capsys):
    """A disc parked on the start: the episode ends at step 0 with COLLISION (a status, not
    an error); the plot draws the disc."""
    room = _corridor_npy(tmp_path)
    argv = ["run", str(room), "--resolution", "0.1", "--start", "5,18,0", "--goal", "34,18"]
    argv += [
        "--samples",
        "401",
        "--robot-radius",
        "0.1",
        "--json",
        "--plot",
        str(tmp_path / "d.png"),
    ]
    assert main([*argv, "--disc", "0.55,2.15,0.55,2.15,0,0.1"]) == 0  # cell (5, 18)'s centre
    (row,) = _json_rows(capsys)
    assert row["status"] == "COLLISION" and row["steps"] == 0 and row["collision"]


@pytest.mark.slow  # ~10 s of matplotlib frames (make test-slow)
def test_run_gif(tmp_path):
    room = _corridor_npy(tmp_path)
    gif = tmp_path / "run.gif"
    argv = ["run", str(room), "--resolution", "0.1", "--start", "5,18,0", "--goal", "34,18"]
    assert main([*argv, "--samples", "401", "--robot-radius", "0.1", "--gif", str(gif)]) == 0
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


@pytest.mark.parametrize(
    "extra,fragment",
    [
        (["--start", "20,5"], "on an obstacle cell"),  # the wall at column 20
        (["--start", "1,5"], "within the robot radius"),  # next to the border
        (["--start", "5,18,nan"], "finite"),
        (["--start", "5,18,0,1"], "X,Y or X,Y,YAW"),
        (["--goal", "50,18"], "outside the 40x40 map"),
        (["--max-steps", "0"], "positive integer"),
        (["--disc", "1,2,3"], "6 numbers"),
        (["--disc", "1,2,3,4,fast,0.2"], "6 numbers"),
        (["--disc", "1,2,3,4,-1,0.2"], "speed >= 0"),
        (["--disc", "1,2,3,4,1,nan"], "finite"),
    ],
)
def test_run_bad_input(tmp_path, extra, fragment, capsys):
    room = _corridor_npy(tmp_path)
    argv = ["run", str(room), "--resolution", "0.1", "--start", "5,18", "--goal", "34,18"]
    assert main([*argv, "--robot-radius", "0.2", *extra]) == 2  # the last value of a flag wins
    captured = capsys.readouterr()
    assert captured.err.startswith("gapjax: error: ") and fragment in captured.err
    assert captured.out == ""
