"""Smoke runs of sweeps/bench_episode.py and sweeps/closed_loop_maps.py (quick sizes), slow."""

import json

import pytest
from helpers import run_script


@pytest.mark.slow  # ~150 s: four child processes compiling every stage (make test-slow)
def test_bench_episode_quick(tmp_path):
    run_script("bench_episode", "--quick", "--out", str(tmp_path))
    report = json.loads((tmp_path / "bench_episode.json").read_text())
    assert {"machine", "loop", "loop_two_processes", "pipeline_two_processes", "goals"} <= set(
        report
    )
    loop = report["loop"]
    assert loop["single_s"] > 0 and loop["numpy_episode_s_estimate"] > 0
    assert report["loop_two_processes"]["episodes"] == 32  # a batch of 16 per child
    pipeline = report["pipeline_two_processes"]
    assert pipeline["episodes"] == 4 and pipeline["episodes_per_min"] > 0
    for child in pipeline["children"]:
        assert child["global_s"] > 0 and child["local_s"] > 0
        assert 0 < child["mean_steps"] <= child["max_steps"]
    assert report["goals"]["loop_goal_met"] == (report["goals"]["loop_episodes_per_s"] >= 20)


@pytest.mark.slow  # ~40 s: two batched episodes on a MovingAI map, 4,097 samples (make test-slow)
def test_closed_loop_maps_smoke(tmp_path):
    run_script(
        "closed_loop_maps", "--queries", "2", "--maps", "room-32-32-4", "--out", str(tmp_path)
    )
    report = json.loads((tmp_path / "closed_loop_maps.json").read_text())
    assert report["field"] == "squares" and report["clearance_scale"] == "cap"  # the defaults
    rows = report["maps"]["room-32-32-4"]["gap"]["rows"]
    assert len(rows) == 2 and report["queries"] == 2
    for pipeline in ("gap", "conventional"):
        summary = report["maps"]["room-32-32-4"][pipeline]["summary"]
        assert sum(summary["statuses"].values()) == 2
        assert report["total"][pipeline] == summary["arrived"]
