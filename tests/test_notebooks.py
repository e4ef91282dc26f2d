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
