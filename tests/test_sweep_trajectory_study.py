"""The trajectory study's choice rule (`gapjax.sweep.rules.tracking_time_choice`) on
hand-made summaries, and a smoke run of sweeps/trajectory_study.py."""

import json

import pytest
from helpers import run_script

from gapjax.sweep.rules import tracking_time_choice

TAUS = (None, 8.0, 4.0, 2.0, 1.0)  # the study's tracking times


def _summaries(medians: dict, unconverged=()) -> dict:
    """Summaries with the given median QP ms per variant name (others 100 ms)."""
    out = {}
    for tau in TAUS:
        for name in (f"tau_{tau}", f"tau_{tau}_all_rows"):
            converged = 9 if name in unconverged else 10
            out[name] = {
                "queries": 10,
                "converged": converged,
                "median_qp_ms": medians.get(name, 100),
            }
    return out


def choose(summaries):
    return tracking_time_choice(summaries, TAUS)


def test_choice_rule_takes_the_largest_tau_that_meets_the_goal():
    medians = {"tau_4.0": 6.0, "tau_2.0_all_rows": 4.0, "tau_2.0": 4.5, "tau_1.0": 1.0}
    assert choose(_summaries(medians)) == (2.0, False)
    medians["tau_8.0"] = 4.9
    assert choose(_summaries(medians)) == (8.0, True)
    # a mode with an unconverged QP does not count, whatever its time
    assert choose(_summaries(medians, unconverged=("tau_8.0",))) == (2.0, False)
    assert choose(_summaries({"tau_None_all_rows": 3.0})) == (None, False)
    # none meets: the smallest tau, in its faster mode
    assert choose(_summaries({"tau_1.0": 50.0})) == (1.0, True)
    assert tracking_time_choice(_summaries({"tau_4.0": 6.0}), TAUS, goal_ms=7.0) == (4.0, True)


@pytest.mark.slow  # fits on three MovingAI maps and generated scenarios (make test-slow)
def test_trajectory_study_smoke(tmp_path):
    run_script(
        "trajectory_study", "--city", "2", "--mapf", "1", "--generated", "2", "--out", str(tmp_path)
    )
    report = json.loads((tmp_path / "trajectory_study.json").read_text())
    assert set(report["sets"]) >= {"choice", "report_boston", "report_generated_seed3"}
    for part in report["sets"].values():
        for name, rows in part["rows"].items():
            assert part["summaries"][name]["converged"] == sum(r["status"] == 0 for r in rows)
            for row in rows:
                if row["status"] == 0:  # inside the corridor, which holds the polyline's cells
                    assert row["deviation_cells"] >= 0 and row["jerk"] > 0
