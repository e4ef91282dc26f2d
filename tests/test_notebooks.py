"""Notebook studies run end to end (jupytext py:percent scripts executed as Python)."""

import pathlib
import runpy

NOTEBOOKS = pathlib.Path(__file__).parent.parent / "notebooks"


def test_global_planning_study_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("GAPJAX_NOTEBOOK_OUT", str(tmp_path))
    namespace = runpy.run_path(str(NOTEBOOKS / "global_planning_study.py"))
    rows = namespace["table"]  # the rows of every (scenario, pipeline) plan
    assert len(rows) == 8 and all(row["status"] == "OK" for row in rows.values())
    for number in (1, 2, 3, 4):  # both pipelines solve the same query; exact one is shortest
        conv, gap = rows[number, "conventional"], rows[number, "gap"]
        assert conv["length"] <= gap["length"] + 1e-9
    assert (tmp_path / "global_planning_study.png").read_bytes()[:4] == b"\x89PNG"
    assert "scenario 4: expanded" in capsys.readouterr().out
