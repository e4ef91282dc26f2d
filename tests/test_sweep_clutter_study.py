"""The clutter study: the narrow robot's radius in its committed results and its summary
(`gapjax.sweep.summary.arrival_summary`); the study's episodes are the closed loop's, tested
in test_episode*.py; a quick run of sweeps/clutter_study.py: make test-slow."""

import json
import pathlib

import numpy as np
import pytest
from helpers import run_script

from gapjax.maps import cluttered_scenarios, largest_radius_m
from gapjax.sweep.summary import arrival_summary

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_the_narrow_robot_is_a_cm_and_a_half_narrower_than_each_world_admits():
    """The committed study's narrow robot, on its first worlds drawn again from its seed."""
    report = json.loads((ROOT / "sweeps" / "results" / "clutter_study.json").read_text())
    rows = report["rows"]["gap:narrow"][:2]
    worlds = cluttered_scenarios(report["seed"], len(rows))
    for row, world in zip(rows, worlds, strict=True):
        wanted = largest_radius_m(world) - report["narrower_m"]
        assert row["radius_m"] == pytest.approx(wanted, abs=1e-4)
    assert all(row["radius_m"] == 0.25 for row in report["rows"]["gap:0.25"])


def test_summary_counts_arrivals_and_the_speed_fraction():
    rows = [
        {
            "success": True,
            "collision": False,
            "status": "OK",
            "speed_fraction": 0.6,
            "motion_time_s": 10.0,
            "min_clearance_m": 0.05,
            "recoveries": 0,
            "replans": 0,
        },
        {
            "success": True,
            "collision": False,
            "status": "OK",
            "speed_fraction": 0.8,
            "motion_time_s": 12.0,
            "min_clearance_m": 0.02,
            "recoveries": 1,
            "replans": 0,
        },
        {
            "success": False,
            "collision": True,
            "status": "COLLISION",
            "speed_fraction": 0.1,
            "motion_time_s": 3.0,
            "min_clearance_m": -0.01,
            "recoveries": 0,
            "replans": 1,
        },
    ]
    summary = arrival_summary(rows, np.random.default_rng(0))
    assert summary["arrived"] == 2 and summary["worlds"] == 3 and summary["collisions"] == 1
    assert summary["speed_fraction"] == pytest.approx(0.7)  # over the arrivals only
    assert summary["median_motion_time_s"] == pytest.approx(11.0)
    assert summary["statuses"] == {"OK": 2, "COLLISION": 1}
    assert (summary["recoveries"], summary["replans"]) == (1, 1)


@pytest.mark.slow  # four child processes of closed-loop episodes (make test-slow)
def test_clutter_study_quick(tmp_path):
    run_script("clutter_study", "--quick", "--out", str(tmp_path))
    report = json.loads((tmp_path / "clutter_study.json").read_text())
    assert set(report["summary"]) == {
        "gap:0.25",
        "conventional:0.25",
        "gap:narrow",
        "conventional:narrow",
    }
    for rows in report["rows"].values():
        assert [r["world"] for r in rows] == [0, 1]
