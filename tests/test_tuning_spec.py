"""Tune specs (`gapjax.tuning.spec`) and `gapjax tune`'s refusals (a tuning run of `gapjax
tune`: tests/test_notebooks.py, on the tuning study's smoke spec)."""

from __future__ import annotations

import pathlib

import pytest
import yaml

from gapjax.app.cli import main
from gapjax.sweep import SpecError
from gapjax.tuning import parse_tune_spec

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _spec(tmp_path, **changes):
    raw = {
        "train": [{"paper": [4]}],
        "validate": [{"paper": [3]}],
        "pipelines": ["gap"],
        "static": {"samples": 135, "max_steps": 40, "horizon_steps": 10},
        "tune": {
            "parameters": {"velocity": [0.1, 3.0]},
            "budget": 3,
            "batch": 1,
            "window_steps": 4,
            "population": 1,
        },
    }
    raw.update(changes)
    path = tmp_path / "tune.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path, raw


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"tune": {"parameters": {"speed": [0.1, 1.0]}}}, "tune.parameters.speed: unknown"),
        ({"tune": {"parameters": {"gap": [1.0, 0.5]}}}, "tune.parameters.gap: needs 0 < low"),
        ({"tune": {"parameters": {"gap": [0.1, 1]}, "bogus": 1}}, "tune.bogus: unknown"),
        ({"tune": {"parameters": {"gap": [0.1, 1]}, "budget": 2.5}}, "tune.budget: must be"),
        ({"tune": {"parameters": {"gap": [0.1, 1]}, "method": "sgd"}}, "tune: method must"),
        ({"static": {"samples": [135, 465]}}, "static.samples: a tune spec takes one value"),
        ({"pipelines": ["gap", "conventional"]}, "pipelines: a tune spec tunes one"),
        ({"scenarios": [{"paper": [3]}]}, "scenarios: unknown key"),
        ({"validate": []}, "validate: must be a non-empty list"),
    ],
)
def test_a_malformed_tune_spec_names_the_key(tmp_path, change, message):
    path, raw = _spec(tmp_path, **change)
    with pytest.raises(SpecError, match=message):
        parse_tune_spec(raw, path)


def test_gapjax_tune_refuses_a_malformed_spec_and_writes_nothing(tmp_path, capsys):
    bad, _ = _spec(tmp_path, tune={"parameters": {"velocity": [0.1, 3.0]}, "windows": 0})
    assert main(["tune", str(bad), "--out", str(tmp_path / "x.json")]) == 2
    assert "tune: windows must be" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


def test_the_tuning_studys_held_out_specs_share_the_robot_and_draw_other_scenarios():
    """sweeps/specs/tune_held_out/*.yaml: the tune spec's pipeline, robot and sample count,
    and no generator draw of the training or validation sets (another seed or map size)."""
    from gapjax.sweep import load_spec
    from gapjax.tuning import load_tune_spec

    specs = ROOT / "sweeps" / "specs"
    tune = load_tune_spec(specs / "tune_narrow_gaps.yaml")
    seen = {
        (s.options["name"], s.options["seed"], s.options["config"])
        for part in (tune.train, tune.validate)
        for s in part.sources
    }
    held_out = sorted((specs / "tune_held_out").glob("*.yaml"))
    assert [p.stem for p in held_out] == ["clutter", "movingai", "narrow_gaps", "narrow_gaps_45"]
    for path in held_out:
        spec = load_spec(path)
        assert spec.pipelines == (tune.pipeline,) and spec.robot == tune.train.robot
        assert spec.static["samples"] == tune.train.static["samples"]
        for source in spec.sources:
            if source.kind == "generator":
                drawn = (source.options["name"], source.options["seed"], source.options["config"])
                assert drawn not in seen, path.name
