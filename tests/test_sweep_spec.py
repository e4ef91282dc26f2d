"""Sweep specs: every malformed key is one clear error naming the key and the file; a good
spec expands into the episodes, identities and chunks it names."""

import json

import numpy as np
import pytest
import yaml

from gapjax.app.cli import main
from gapjax.sweep import SpecError, chunks, episodes, load_spec, parse_spec
from gapjax.sweep.plan import case_table
from gapjax.sweep.sources import source_cases

GOOD = {
    "scenarios": [{"paper": [3, 4]}],
    "pipelines": ["gap", "conventional"],
    "weights": {"gap": [0.0, 0.5], "heading": 0.2},
    "static": {"samples": [25, 49], "max_steps": 300},
}


def _spec(tmp_path, body, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(body, sort_keys=False))
    return path


def _with(**changes):
    body = json.loads(json.dumps(GOOD))
    for key, value in changes.items():
        body[key] = value
    return body


@pytest.fixture
def room(tmp_path):
    """A 12 x 10 .npy room with a wall and its MovingAI-style twin files."""
    occupied = np.zeros((10, 12), bool)
    occupied[:, 6] = True
    occupied[4:6, 6] = False
    np.save(tmp_path / "room.npy", occupied)
    return tmp_path / "room.npy"


BAD = [
    ("top", {"scenario": []}, "scenario: unknown key"),
    ("missing", {}, "scenarios: missing"),
    ("empty", {"scenarios": []}, "scenarios: must be a non-empty list"),
    ("two kinds", {"scenarios": [{"paper": [3], "map": "x.npy"}]}, "scenarios[0]: needs exactly"),
    ("paper number", {"scenarios": [{"paper": [7]}]}, "scenarios[0].paper: must be"),
    ("source key", {"scenarios": [{"paper": [3], "limit": 2}]}, "scenarios[0].limit: unknown"),
    ("generator", {"scenarios": [{"generator": "forest"}]}, "scenarios[0].generator: unknown"),
    ("count", {"scenarios": [{"generator": "clutter", "count": 0}]}, "scenarios[0].count"),
    ("seed", {"scenarios": [{"generator": "clutter", "seed": -1}]}, "scenarios[0].seed"),
    ("size", {"scenarios": [{"generator": "clutter", "size": [3]}]}, "scenarios[0].size"),
    (
        "param",
        {"scenarios": [{"generator": "clutter", "params": {"trees": 3}}]},
        "scenarios[0].params.trees: unknown",
    ),
    (
        "param value",
        {"scenarios": [{"generator": "narrow_gaps", "params": {"walls": [1]}}]},
        "scenarios[0].params.walls",
    ),
    (
        "radius below",
        {"scenarios": [{"generator": "clutter", "radius_below_largest_m": -0.1}]},
        "scenarios[0].radius_below_largest_m: must be >= 0",
    ),
    ("map file", {"scenarios": [{"map": "nowhere.npy", "queries": [[0, 0, 1, 1]]}]}, "no such"),
    ("robot field", {"robot": {"wheels": 2}}, "robot.wheels: unknown"),
    ("robot value", {"robot": {"radius_m": "big"}}, "robot.radius_m: must be"),
    ("robot config", {"robot": {"v_max": -1.0}}, "robot:"),
    ("pipeline", {"pipelines": ["fast"]}, "pipelines: unknown pipeline 'fast'"),
    ("pipeline twice", {"pipelines": ["gap", "gap"]}, "pipelines: lists a pipeline twice"),
    ("weights field", {"weights": {"speed": [1.0]}}, "weights.speed: unknown"),
    ("weights nan", {"weights": {"gap": [float("nan")]}}, "weights.gap: must be finite"),
    ("weights negative", {"weights": {"gap": [-1.0]}}, "weights.gap: must be >= 0"),
    ("not a weight", {"weights": {"temperature": [0.1]}}, "weights.temperature: unknown"),
    ("empty axis", {"weights": {"gap": []}}, "weights.gap: an empty axis"),
    ("twice", {"weights": {"gap": [0.1, 0.1]}}, "weights.gap: an axis lists a value twice"),
    ("static key", {"static": {"beams": 3}}, "static.beams: unknown"),
    ("static int", {"static": {"samples": 40.5}}, "static.samples: must be integers"),
    ("static range", {"static": {"samples": 3}}, "static.samples: samples must be at least 5"),
    ("static config", {"static": {"horizon_s": -1.0}}, "static.horizon_s"),
    ("static bool", {"static": {"reach_goal": [1, 0]}}, "static.reach_goal: must be true or"),
    ("static bool", {"static": {"auto_budget": "yes"}}, "static.auto_budget: must be true or"),
    ("seeds", {"seeds": 0}, "seeds: must be an integer >= 1"),
    ("dtype", {"dtype": "float16"}, "dtype: must be float64 or float32"),
]


@pytest.mark.parametrize("changes, fragment", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_a_malformed_key_is_one_error_naming_it_and_the_file(tmp_path, changes, fragment):
    # {} stands for a spec without scenarios
    body = {**GOOD, **changes} if changes else {k: v for k, v in GOOD.items() if k != "scenarios"}
    path = _spec(tmp_path, body)
    with pytest.raises(SpecError) as err:
        load_spec(path)
    message = str(err.value)
    assert message.startswith(f"{path}: ") and fragment in message
    assert "\n" not in message


def test_not_yaml_and_not_a_mapping(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("scenarios: [\n")
    with pytest.raises(SpecError, match="file: not YAML"):
        load_spec(path)
    path.write_text("- 1\n- 2\n")
    with pytest.raises(SpecError, match="file: must be a mapping"):
        load_spec(path)


def test_map_queries_outside_the_map_name_the_query(tmp_path, room):
    body = _with(scenarios=[{"map": "room.npy", "queries": [[1, 1, 10, 8], [0, 0, 12, 3]]}])
    with pytest.raises(SpecError, match=r"scenarios\[0\]\.queries\[1\]: cell x,y = 12,3"):
        load_spec(_spec(tmp_path, body))


def test_the_command_line_exits_2_with_one_line(tmp_path, capsys):
    path = _spec(tmp_path, _with(pipelines=["fast"]))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("gapjax: error: ") and "pipelines" in err
    assert not (tmp_path / "out").exists()


def test_episodes_are_the_product_of_the_axes_with_stable_ids(tmp_path):
    spec = load_spec(_spec(tmp_path, GOOD))
    groups = episodes(spec)
    # 2 static points x 2 pipelines -> 4 groups of 2 cases x 2 weight points
    assert len(groups) == 4 and all(len(refs) == 4 for refs in groups.values())
    ids = [ref.row_id for refs in groups.values() for ref in refs]
    assert len(set(ids)) == 16
    again = load_spec(_spec(tmp_path, GOOD, "copy.yaml"))
    assert [r.row_id for refs in episodes(again).values() for r in refs] == ids
    other = load_spec(_spec(tmp_path, _with(weights={"gap": [0.0, 0.6], "heading": 0.2})))
    other_ids = {r.row_id for refs in episodes(other).values() for r in refs}
    assert len(other_ids & set(ids)) == 8  # the gap = 0 points are the same episodes
    tasks = chunks(groups, 3, done=set(ids[:5]))
    assert sum(len(t.episodes) for t in tasks) == 11
    assert all(
        len(t.episodes) <= 3 and len({r.row_id for r in t.episodes}) == len(t.episodes)
        for t in tasks
    )


def test_the_sources_give_their_cases(tmp_path, room):
    scen = tmp_path / "room.scen"
    scen.write_text(
        "version 1\n" + "".join(f"0\troom.map\t12\t10\t{x}\t2\t{x + 7}\t8\t1.0\n" for x in range(4))
    )
    (tmp_path / "room.map").write_text(
        "type octile\nheight 10\nwidth 12\nmap\n"
        + "".join(
            "".join("@" if c == 6 and not 4 <= r < 6 else "." for c in range(12)) + "\n"
            for r in range(10)
        )
    )
    folder = tmp_path / "maps"
    folder.mkdir()
    np.save(folder / "a.npy", np.zeros((8, 8), bool))
    (folder / "queries.json").write_text(
        json.dumps([{"map": "a.npy", "start": [1, 1], "goal": [6, 5], "radius_m": 0.3}])
    )
    body = _with(
        scenarios=[
            {"map": "room.npy", "resolution": 0.2, "queries": [[1, 1, 10, 8]], "yaw": 0.5},
            {"scen": "room.scen", "limit": 3},
            {"folder": "maps", "resolution": 0.5},
            {"generator": "clutter", "count": 2, "seed": 4},
        ],
        seeds=2,
    )
    spec = load_spec(_spec(tmp_path, body))
    cases = [source_cases(s) for s in spec.sources]
    assert cases[0][0].start_ij == (1, 1) and cases[0][0].goal_ij == (8, 10)
    assert float(cases[0][0].grid.resolution) == pytest.approx(0.2) and cases[0][0].yaw == 0.5
    assert [c.start_ij for c in cases[1]] == [(2, 0), (2, 1), (2, 2)]  # x,y -> row, col
    assert cases[2][0].radius_m == 0.3 and float(cases[2][0].grid.resolution) == 0.5
    assert len(cases[3]) == 2
    table = case_table(spec)
    assert len(table) == 1 + 3 + 1 + 2 * 2  # the generator once per seed
    redrawn = source_cases(spec.sources[3], seed=1)
    assert not np.array_equal(redrawn[0].grid.occupied, cases[3][0].grid.occupied)


def test_a_generator_can_size_each_robot_below_the_largest_its_world_admits(tmp_path):
    """``radius_below_largest_m``: each case's robot is that much below the largest disc whose
    start and goal stay connected on the exactly inflated grid (found here by scipy's
    labelling at the radius and at 3 cm more); the groups carry the radii."""
    from scipy import ndimage

    from gapjax.maps.grid import inflate

    source = {"generator": "clutter", "count": 3, "seed": 4, "radius_below_largest_m": 0.015}
    spec = load_spec(_spec(tmp_path, _with(scenarios=[source], pipelines=["gap"])))
    cases = source_cases(spec.sources[0])

    def connected(case, radius_m):
        free = ~np.asarray(inflate(case.grid.occupied, radius_m / float(case.grid.resolution)))
        labels, _ = ndimage.label(free)
        start, goal = labels[case.start_ij], labels[case.goal_ij]
        return bool(start) and start == goal

    for case in cases:
        assert connected(case, case.radius_m) and not connected(case, case.radius_m + 0.03)
    assert len({c.radius_m for c in cases}) == 2
    assert [r for *_, r in case_table(spec)] == [c.radius_m for c in cases]
    radii = {group.radius_m for group in episodes(spec)}
    assert radii == {c.radius_m for c in cases}


def test_static_points_set_the_configs_and_global_settings_share_a_closed_loop(tmp_path):
    from gapjax.episode.global_half import gap_config_for
    from gapjax.episode.prepare import global_config
    from gapjax.maps.scenarios import paper_scenario
    from gapjax.sweep.spec import episode_config, static_points

    body = _with(
        static={"samples": 26, "radius_m": [0.2, 0.3], "max_gap_fraction": [0.1667, 0.3333]}
    )
    spec = load_spec(_spec(tmp_path, body))
    points = static_points(spec)
    configs = [episode_config(spec, p) for p in points]
    assert [c.robot.radius_m for c in configs] == [0.2, 0.2, 0.3, 0.3]
    assert (configs[0].dwa.num_v, configs[0].dwa.num_w) == (5, 5)
    # the gap threshold is a global-half setting: equal closed-loop configs, other gap maps
    assert configs[0] == configs[1] and hash(configs[0]) == hash(configs[1])
    assert configs[0] != configs[2]
    grid = paper_scenario(4).grid
    widest = [
        gap_config_for(grid, c.robot, global_config("gap", c).max_gap_fraction).max_gap_cells
        for c in configs[:2]
    ]
    assert widest == pytest.approx([30 * 0.1667, 30 * 0.3333])
    assert episode_config(spec, points[0], radius_m=0.4).robot.radius_m == 0.4


def test_a_true_or_false_static_axis_sets_the_closed_loop(tmp_path):
    from gapjax.sweep.spec import episode_config, static_points

    spec = load_spec(_spec(tmp_path, _with(static={"samples": 26, "reach_goal": [False, True]})))
    configs = [episode_config(spec, p) for p in static_points(spec)]
    assert [c.reach_goal for c in configs] == [False, True] and configs[0] != configs[1]
    raw = _with(static={"samples": 26, "auto_budget": [False, True]})
    spec = load_spec(_spec(tmp_path, raw))
    configs = [episode_config(spec, p) for p in static_points(spec)]
    assert [c.auto_budget for c in configs] == [False, True]
    assert configs[0] == configs[1]  # the preparation's setting: one closed loop


def test_a_horizon_axis_keeps_its_points_a_control_period_apart(tmp_path):
    from gapjax.sweep.spec import episode_config, static_points

    spec = load_spec(_spec(tmp_path, _with(static={"samples": 26, "horizon_s": [0.8, 2.0]})))
    configs = [episode_config(spec, p) for p in static_points(spec)]
    assert [(c.dwa.horizon_s, c.dwa.horizon_steps) for c in configs] == [(0.8, 8), (2.0, 20)]
    assert all(c.dwa.step_s == pytest.approx(c.robot.dt) for c in configs)
    raw = _with(static={"samples": 26, "horizon_s": 2.0, "horizon_steps": 10})
    spec = load_spec(_spec(tmp_path, raw))
    config = episode_config(spec, static_points(spec)[0])
    assert config.dwa.horizon_steps == 10  # given steps are kept
    fast = _with(static={"samples": 26}, robot={"v_max": 2.0})  # it needs 1.1 s to stop
    spec = load_spec(_spec(tmp_path, fast))
    config = episode_config(spec, static_points(spec)[0])
    assert config.dwa.horizon_s == pytest.approx(1.1) and config.dwa.horizon_steps == 11


def test_a_weights_file_is_checked_when_the_spec_is_read(tmp_path):
    import jax.numpy as jnp

    from gapjax.episode import pipeline_weights
    from gapjax.episode.weights_file import write_weights

    write_weights(tmp_path / "w.json", "conventional", pipeline_weights("conventional"))
    body = {"scenarios": [{"paper": [3]}], "pipelines": ["gap"]}
    with pytest.raises(SpecError, match="weights_file: its pipeline 'conventional' is not in"):
        parse_spec({**body, "weights_file": "w.json"}, tmp_path / "s.yaml")
    with pytest.raises(SpecError, match="weights_file: .*file not found"):
        parse_spec({**body, "weights_file": "none.json"}, tmp_path / "s.yaml")
    spec = parse_spec(
        {**body, "pipelines": ["conventional"], "weights_file": "w.json"}, tmp_path / "s.yaml"
    )
    expected = pipeline_weights("conventional", jnp.float64)
    assert dict(spec.base_weights["conventional"])["heading"] == float(expected.heading)
