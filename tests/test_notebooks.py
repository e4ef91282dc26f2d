"""Notebook studies run end to end (jupytext py:percent scripts executed as Python)."""

import json
import pathlib
import runpy

import numpy as np
import pytest
import yaml

from gapjax.app.cli import main
from gapjax.episode.weights_file import load_weights
from gapjax.sweep import parse_spec
from gapjax.tuning import parse_tune_spec

NOTEBOOKS = pathlib.Path(__file__).parent.parent / "notebooks"


def test_global_planning_study_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GAPJAX_NOTEBOOK_OUT", str(tmp_path))
    namespace = runpy.run_path(str(NOTEBOOKS / "global_planning_study.py"))
    rows = namespace["table"]  # the rows of every (scenario, pipeline) plan
    assert len(rows) == 8
    # scenario 1's goal cell lies 1/6 m from a block: no room for the 0.25 m robot
    assert rows[1, "conventional"]["status"] == rows[1, "gap"]["status"] == "NO_PATH"
    assert all(row["status"] == "OK" for (n, _), row in rows.items() if n != 1)
    for number in (2, 3, 4):  # both pipelines solve the same query; exact one is shortest
        conv, gap = rows[number, "conventional"], rows[number, "gap"]
        assert conv["length"] <= gap["length"] + 1e-9
    assert (tmp_path / "global_planning_study.png").read_bytes()[:4] == b"\x89PNG"
    assert "scenario 4: expanded" in capsys.readouterr().out


def _run_smoke(name, tmp_path, monkeypatch):
    monkeypatch.setenv("GAPJAX_NOTEBOOK_OUT", str(tmp_path))
    monkeypatch.setenv("GAPJAX_NOTEBOOK_SMOKE", "1")
    monkeypatch.setenv("GAPJAX_ROOT", str(NOTEBOOKS.parent))
    return runpy.run_path(str(NOTEBOOKS / name))


def test_gap_maps_study_runs_at_smoke_size(tmp_path, monkeypatch):
    namespace = _run_smoke("gap_maps_study.py", tmp_path, monkeypatch)
    rows = {(row["map"], row["reading"]): row for row in namespace["rows"]}
    assert set(rows) == {(m, r) for m in namespace["SMOKE_MAPS"] for r in ("literal", "passage")}
    for (name, reading), row in rows.items():
        gapmap, grid = namespace["gapmaps"][name, reading], namespace["grids"][name]
        mask = np.asarray(gapmap.gap_mask)
        assert row["gap cells"] == mask.sum() and not (mask & np.asarray(grid.occupied)).any()
        assert row["min width [m]"] <= row["median width [m]"] <= row["widest allowed [m]"]
    for name in ("alternating_gaps[0]", "shifting_gaps[0]"):  # one door in one wall
        occupied = np.asarray(namespace["grids"][name].occupied)
        wall_columns = np.flatnonzero(occupied.any(axis=0))
        for reading in ("literal", "passage"):
            gapmap = namespace["gapmaps"][name, reading]
            assert int(gapmap.region_count) == 1
            columns = np.flatnonzero(np.asarray(gapmap.gap_mask).any(axis=0))
            assert set(columns) <= set(wall_columns)  # the door lies in the wall
    # scattered obstacles: the literal reading floods rooms, the passage one keeps to doors
    room = ("room-32-32-4", "literal"), ("room-32-32-4", "passage")
    assert rows[room[0]]["gap cells"] > rows[room[1]]["gap cells"]
    assert rows[room[0]]["regions"] < rows[room[1]]["regions"]
    assert (tmp_path / "gap_maps_study.png").read_bytes()[:4] == b"\x89PNG"


def test_trajectory_qp_study_runs_at_smoke_size(tmp_path, monkeypatch):
    namespace = _run_smoke("trajectory_qp_study.py", tmp_path, monkeypatch)
    rows, names = namespace["rows"], list(namespace["waypoints"])
    assert len(names) == 2
    for name in names:
        default = rows[name, "corridor (hermite, proxsuite)"]
        assert default["status"] == "OK" and default["min clearance [cells]"] > 0
        for variant in namespace["VARIANTS"]:
            assert rows[name, variant]["jerk [m^2/s^5]"] >= 0
            assert rows[name, variant]["duration [s]"] == pytest.approx(default["duration [s]"])
    assert namespace["agreement"] < 1e-3  # the two forms and the two interfaces: one minimiser
    assert (tmp_path / "trajectory_qp_study.png").read_bytes()[:4] == b"\x89PNG"


def test_hybrid_study_runs_at_smoke_size(tmp_path, monkeypatch):
    namespace = _run_smoke("hybrid_study.py", tmp_path, monkeypatch)
    rows = namespace["rows"]
    pipelines = {row["pipeline"] for row in rows}
    assert [line[0] for line in namespace["lines"]] == sorted(pipelines)
    for line, group in zip(namespace["lines"], namespace["summary"]["groups"], strict=True):
        assert line[1] == sum(row["pipeline"] == line[0] for row in rows)
        low, high = group["success_ci95"]
        assert low <= group["success_rate"] <= high
    assert set(namespace["runs"]) == {
        (f"paper {n}", p) for n in (3, 4) for p in ("gap", "conventional")
    }
    for pipeline, row, _scenario, prepared, episode in namespace["shown"]:
        assert not row["success"] and pipeline in namespace["SHOWN_PIPELINES"]
        assert int(episode.metrics.steps) <= namespace["STATIC"]["max_steps"]
        cells = np.asarray(prepared.plan.waypoints_ij())
        assert tuple(cells[0]) == (row["start_y"], row["start_x"])  # the committed case drawn again
        assert tuple(cells[-1]) == (row["goal_y"], row["goal_x"])
    for name in ("trajectories", "success"):
        assert (tmp_path / f"hybrid_study_{name}.png").read_bytes()[:4] == b"\x89PNG"


def test_sweep_study_runs_at_smoke_size(tmp_path, monkeypatch):
    namespace = _run_smoke("sweep_study.py", tmp_path, monkeypatch)
    bins, weights = len(namespace["BINS"]), len(namespace["GAP_WEIGHTS"])
    assert len(namespace["rows"]["row_id"]) == bins * namespace["COUNT"] * weights
    rate, time = namespace["success_rate"], namespace["median_time"]
    assert rate.shape == time.shape == (bins, weights)
    assert ((rate >= 0) & (rate <= 1)).all()
    assert ((time > 0) | ((rate == 0) & (time != time))).all()  # NaN exactly where none arrived
    assert (tmp_path / "sweep_study.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "sweep_study.yaml").exists()  # the spec, for `gapjax sweep`


def test_tuning_study_runs_at_smoke_size_and_gapjax_tune_runs_its_spec(tmp_path, monkeypatch):
    """The tuning study at smoke size (it writes its smoke spec), then `gapjax tune` on that
    spec: both compile the same programs, once (the sweep study before them in this file
    compiles the scenario generator and the global half for these maps)."""
    study = _run_smoke("tuning_study.py", tmp_path, monkeypatch)
    assert set(study["results"]) == {"adam", "random"}
    for result in study["results"].values():
        assert result.episodes >= study["budget"] and result.curve[0].episodes == 0
    assert [row[0] for row in study["rows"]] == ["default", "adam", "random"]
    for name in ("tuning_study.png", "tuning_study_committed.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"

    spec, out = tmp_path / "tuning_study_smoke.yaml", tmp_path / "w.json"
    argv = ["tune", str(spec), "--out", str(out), "--method", "random", "--budget", "2"]
    assert main([*argv, "--quiet", "--no-cache"]) == 0  # plain jit: the study's programs
    pipeline, weights = load_weights(out)
    low, high = parse_tune_spec(yaml.safe_load(spec.read_text()), spec).bounds["velocity"]
    assert pipeline == "gap" and low <= float(weights.velocity) <= high
    curve = json.loads((tmp_path / "w.curve.json").read_text())
    assert curve["method"] == "random" and curve["curve"][0]["episodes"] == 0
    assert (tmp_path / "w.png").stat().st_size > 0
    sweep = {"scenarios": [{"paper": [4]}], "weights_file": "w.json", "pipelines": ["gap"]}
    spec = parse_spec(sweep, tmp_path / "sweep.yaml")
    assert dict(spec.base_weights["gap"])["velocity"] == pytest.approx(float(weights.velocity))
