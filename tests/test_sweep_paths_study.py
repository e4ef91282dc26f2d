"""Smoke run of sweeps/paths_study.py (quick size): the sets, pipelines and summary keys."""

import json

import pytest
from helpers import run_script


@pytest.mark.slow  # every pipeline's global half on three map sizes (make test-slow)
def test_paths_study_quick(tmp_path):
    run_script("paths_study", "--quick", "--out", str(tmp_path))
    report = json.loads((tmp_path / "paths_study_quick.json").read_text())
    assert set(report["sets"]) == {"generated_seed2", "paper", "movingai"}
    for part in report["sets"].values():
        summary = part["summary"]
        assert set(part["rows"]) == {"conventional", "no_gap_search", "no_gap_pruning", "gap"}
        for pipeline, rows in part["rows"].items():
            found = [r for r in rows if r["status"] == "OK"]
            assert summary[pipeline]["found"] == len(found)
            for row in found:
                assert row["pruned_length"] <= row["grid_length"] + 1e-9
                assert row["turning_points"] >= 0
        pairs = summary["gap_vs_conventional"]["pairs"]
        assert 0 <= pairs <= len(part["rows"]["gap"])
