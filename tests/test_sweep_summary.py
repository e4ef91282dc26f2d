"""The summary of sweep rows against sums done by hand on synthetic rows."""

import numpy as np
import pyarrow as pa
import pytest

from gapjax.sweep.summary import axis_columns, format_summary, summarize


def _rows():
    rng = np.random.default_rng(3)
    rows = []
    for case in range(20):
        for pipeline, velocity in (("gap", 1.0), ("conventional", 0.3)):
            for gap in (0.0, 0.5):
                success = bool(rng.random() < (0.9 if pipeline == "gap" else 0.6))
                rows.append({
                    "row_id": f"{case}-{pipeline}-{gap}", "source": 0, "seed": 0, "case": case,
                    "pipeline": pipeline, "w_gap": gap, "w_velocity": velocity,
                    "radius_m": 0.25, "success": success, "collision": False,
                    "disc_collision": False, "status": "OK" if success else "STUCK",
                    "motion_time_s": float(rng.uniform(10, 30)) if success else 0.0,
                    "min_clearance_m": 0.05, "gapjax_version": "0", "jax_version": "0",
                    "git_commit": "x", "cpu": "test",
                })  # fmt: skip
    return rows


def test_groups_and_pairs_equal_sums_by_hand():
    rows = _rows()
    assert axis_columns(rows) == ["w_gap"]  # w_velocity differs between pipelines only
    summary = summarize(pa.Table.from_pylist(rows))
    assert summary["episodes"] == 80 and len(summary["groups"]) == 4
    for group in summary["groups"]:
        members = [
            r for r in rows
            if r["pipeline"] == group["pipeline"] and r["w_gap"] == group["point"]["w_gap"]
        ]  # fmt: skip
        rate = np.mean([r["success"] for r in members])
        assert group["success_rate"] == pytest.approx(rate)
        low, high = group["success_ci95"]
        assert low <= rate <= high
        arrived = [r["motion_time_s"] for r in members if r["success"]]
        assert group["median_motion_time_s"] == pytest.approx(np.median(arrived))
    for pair in summary["paired"]:
        assert pair["baseline"] == "conventional" and pair["pipeline"] == "gap"
        gap_w = pair["point"]["w_gap"]
        ours = {r["case"]: r for r in rows if r["pipeline"] == "gap" and r["w_gap"] == gap_w}
        theirs = {
            r["case"]: r for r in rows if r["pipeline"] == "conventional" and r["w_gap"] == gap_w
        }
        diff = [float(ours[c]["success"]) - float(theirs[c]["success"]) for c in ours]
        assert pair["success_diff"] == pytest.approx(np.mean(diff))
        both = [c for c in ours if ours[c]["success"] and theirs[c]["success"]]
        times = [ours[c]["motion_time_s"] - theirs[c]["motion_time_s"] for c in both]
        assert pair["both_arrived"] == len(both)
        assert pair["motion_time_diff_s"] == pytest.approx(np.mean(times))
        base = sum(theirs[c]["motion_time_s"] for c in both)
        assert pair["motion_time_diff_pct"] == pytest.approx(100 * sum(times) / base)
    text = format_summary(summary)
    assert "gap - conventional" in text and "w_gap=0.5" in text and "CPU: test" in text


def test_more_columns_split_the_groups():
    rows = _rows()
    for row in rows:
        row["source_kind"] = "paper" if row["case"] < 5 else "generator"
    summary = summarize(pa.Table.from_pylist(rows), by=("source_kind",))
    assert len(summary["groups"]) == 8
    paper = [g for g in summary["groups"] if g["point"]["source_kind"] == "paper"]
    assert sum(g["episodes"] for g in paper) == 20
    with pytest.raises(ValueError, match="no column 'planet'"):
        summarize(pa.Table.from_pylist(rows), by=("planet",))
