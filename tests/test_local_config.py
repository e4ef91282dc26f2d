"""Weights pytrees: explicit dtypes, no retrace across values, NaN rejected by name."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gapjax.core.validate import validate_weights
from gapjax.local import DWAWeights
from gapjax.local.weights import VELOCITY_WEIGHT


def test_presets_have_explicit_dtypes_and_differ_only_in_speed_gap_and_wall():
    classical, paper = DWAWeights.classical(), DWAWeights.paper()
    for leaf in (*classical, *paper):
        assert leaf.dtype == jnp.float32 and not leaf.weak_type
    assert float(classical.gap) == 0.0 and float(paper.gap) > 0.0
    assert float(classical.wall) == 0.0 and float(paper.wall) > 0.0
    assert float(classical.velocity) == pytest.approx(0.3)  # Fox et al.'s ratio
    assert float(paper.velocity) == VELOCITY_WEIGHT
    moved = classical._replace(gap=paper.gap, wall=paper.wall, velocity=paper.velocity)
    assert all(bool(a == b) for a, b in zip(moved, paper, strict=True))


def test_new_weight_values_do_not_retrace():
    traces = []

    @jax.jit
    def score(w):
        traces.append(1)
        return w.heading + 2 * w.gap

    score(DWAWeights.classical())
    score(DWAWeights.paper())
    score(jax.tree.map(lambda x: x * 3, DWAWeights.paper()))
    assert len(traces) == 1


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "heavy"])
def test_validate_weights_names_the_bad_leaf(bad):
    weights = DWAWeights.paper()._replace(clearance=bad)
    with pytest.raises(ValueError, match=r"DWAWeights\.clearance"):
        validate_weights(weights)
    validate_weights(DWAWeights.paper())  # the presets pass


def test_configs_are_hashable_and_validated():
    from gapjax.local import DWAConfig, RobotConfig

    assert hash(DWAConfig()) == hash(DWAConfig()) and hash(RobotConfig()) == hash(RobotConfig())
    assert DWAConfig(num_v=10, num_w=100).num_samples == 1001  # the grid + the current command
    assert DWAConfig().num_samples >= 4096  # the default size
    bad_fields = ({"num_w": 1}, {"arc": "spline"}, {"scorer": "x"}, {"gap_reward": "inverse"})
    for bad in (*bad_fields, {"clearance_scale": "max"}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            DWAConfig(**bad)
    with pytest.raises(ValueError, match="radius_m"):
        RobotConfig(radius_m=float("nan"))
    with pytest.raises(ValueError, match="v_min"):
        RobotConfig(v_min=2.0, v_max=1.0)
    from gapjax.episode import EpisodeConfig
    from gapjax.local import local_world
    from gapjax.maps import make_grid

    with pytest.raises(ValueError, match="clearance_field"):
        EpisodeConfig(clearance_field="centres")
    # a horizon shorter than the time the robot needs to stop: 0.1 + 2 / (2 * 1) = 1.1 s
    fast = RobotConfig(v_max=2.0)
    assert fast.stopping_horizon_s == pytest.approx(1.1)
    with pytest.raises(ValueError, match="stopping horizon"):
        EpisodeConfig(robot=fast)
    EpisodeConfig(robot=fast, dwa=DWAConfig(horizon_s=1.1, horizon_steps=11))
    # the horizon `gapjax run` and the sweep specs give a robot: the default, or longer
    from gapjax.local.config import robot_horizon

    assert robot_horizon(RobotConfig()) == {"horizon_s": 0.8, "horizon_steps": 8}
    longer = robot_horizon(fast)
    assert longer["horizon_s"] == pytest.approx(1.1) and longer["horizon_steps"] == 11
    EpisodeConfig(robot=fast, dwa=DWAConfig(**longer))
    coarse = RobotConfig(dt=0.25, v_max=1.5)  # 0.25 + 0.75 = 1.0 s: four periods
    assert robot_horizon(coarse) == {"horizon_s": 1.0, "horizon_steps": 4}
    with pytest.raises(ValueError, match="field"):
        local_world(make_grid(np.zeros((3, 3), bool), 1.0), field="centres")
