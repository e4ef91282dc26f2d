"""Smoke run of sweeps/paths_study.py (quick size): the sets, readings and summary keys."""

import json

import pytest
from helpers import run_script


@pytest.mark.slow  # every reading's global half on three map sizes (make test-slow)
def test_paths_study_quick(tmp_path):
    run_script("paths_study", "--quick", "--out", str(tmp_path))
    report = json.loads((tmp_path / "paths_study_quick.json").read_text())
    assert set(report["sets"]) == {"choice_seed2", "report_seed3", "paper", "movingai", "mpd"}
    for part in report["sets"].values():
        summary = part["summary"]
        assert set(part["rows"]) == set(report["readings"])
        for reading, rows in part["rows"].items():
            found = [r for r in rows if r["status"] == "OK"]
            assert summary[reading]["found"] == len(found)
            assert summary[reading]["within_radius"] == 0  # the segments keep the radius
            moved = report["readings"][reading][1]["gap_points"] == "middle"
            for row in found:  # waypoints on the grid path: no longer than it
                assert moved or row["pruned_length"] <= row["grid_length"] + 1e-9
                assert row["turning_points"] >= 0
            pairs = summary[reading]["vs_conventional"]["pairs"]
            assert 0 <= pairs <= len(rows)


@pytest.mark.slow  # two readings' global half on the quick sets (make test-slow)
def test_paths_study_reading_subset(tmp_path):
    run_script("paths_study", "--quick", "--readings", "gap_middle", "--out", str(tmp_path))
    report = json.loads((tmp_path / "paths_study_gap_middle_quick.json").read_text())
    assert list(report["readings"]) == ["conventional", "gap_middle"]
    for part in report["sets"].values():
        assert set(part["summary"]) == {"conventional", "gap_middle"}
