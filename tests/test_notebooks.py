"""Notebook studies run end to end (jupytext py:percent scripts executed as Python)."""

import pathlib
import runpy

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


def test_tuning_study_runs_at_smoke_size(tmp_path, monkeypatch):
    namespace = _run_smoke("tuning_study.py", tmp_path, monkeypatch)
    results = namespace["results"]
    assert set(results) == {"adam", "random"}
    for result in results.values():
        assert result.episodes >= namespace["budget"] and result.curve[0].episodes == 0
    names = [row[0] for row in namespace["rows"]]
    assert names == ["default", "adam", "random"]
    for name in ("tuning_study.png", "tuning_study_committed.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"
