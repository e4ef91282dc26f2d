"""Reference DWA steps in plain numpy: the same definition as `gapjax.local.dwa`, written
again without JAX.

`reference_scores` is vectorized over the samples (a loop over the horizon only) and serves
as the exactness reference and the "vectorized numpy" benchmark peer; `loop_scores` scores
one sample at a time in Python, as PythonRobotics' ``dynamic_window_approach.py`` does, for
the benchmark. Both return the same `ReferenceScores`. Inputs are numpy: the state as
``(x, y, yaw, v, w)``, the world as a `gapjax.local.LocalWorld` of numpy arrays
(``jax.tree.map(np.asarray, world)``), the weights as a `DWAWeights` of floats.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class ReferenceScores(NamedTuple):
    """v, w, score (K,), admissible (K,) bool, and the chosen index (-1 when none)."""

    v: np.ndarray
    w: np.ndarray
    score: np.ndarray
    admissible: np.ndarray
    choice: int


def _wrap(angle):
    return np.arctan2(np.sin(angle), np.cos(angle))


def _bearing(dx, dy):
    zero = (dx == 0) & (dy == 0)
    return np.where(zero, 0.0, np.arctan2(dy, np.where(zero, 1.0, dx)))


def samples(state, robot, config):
    """(v, w) of the regular grid over the dynamic window, then the current command."""
    _, _, _, v, w = state
    v = min(max(v, robot.v_min), robot.v_max)
    w = min(max(w, -robot.w_max), robot.w_max)
    v_lo, v_hi = (
        max(v - robot.a_max * robot.dt, robot.v_min),
        min(v + robot.a_max * robot.dt, robot.v_max),
    )
    w_lo = max(w - robot.alpha_max * robot.dt, -robot.w_max)
    w_hi = min(w + robot.alpha_max * robot.dt, robot.w_max)
    v_grid, w_grid = np.linspace(v_lo, v_hi, config.num_v), np.linspace(w_lo, w_hi, config.num_w)
    vs, ws = np.meshgrid(v_grid, w_grid, indexing="ij")
    return np.append(vs.ravel(), v), np.append(ws.ravel(), w)


def ringed_field(world) -> np.ndarray:
    """``world.clearance_m`` surrounded by a ring of -resolution (the outside of the map)."""
    res = float(world.resolution)
    return np.pad(np.asarray(world.clearance_m, float), 1, constant_values=-res)


def clearance(world, x, y, field=None):
    """Bilinear interpolation of ``world.clearance_m`` at points (x, y), the field surrounded
    by a ring of -resolution one cell outside the map (off the map: -resolution); ``field``
    is `ringed_field` when the caller has it already."""
    res = float(world.resolution)
    field = ringed_field(world) if field is None else field
    height, width = field.shape  # the map's size + 2
    col = (x - float(world.origin_xy[0])) / res + 0.5
    row = (height - 1.5) - (y - float(world.origin_xy[1])) / res
    row, col = np.clip(row, 0, height - 1), np.clip(col, 0, width - 1)
    r0 = np.minimum(np.floor(row), height - 2).astype(int)
    c0 = np.minimum(np.floor(col), width - 2).astype(int)
    fr, fc = row - r0, col - c0
    top = (1 - fc) * field[r0, c0] + fc * field[r0, c0 + 1]
    bottom = (1 - fc) * field[r0 + 1, c0] + fc * field[r0 + 1, c0 + 1]
    return (1 - fr) * top + fr * bottom


def _arc_point(state, v, w, t, step_s, k, arc):
    """Position at time t = k step_s of the command (v, w) from ``state`` (numpy arrays)."""
    x0, y0, yaw0 = state[:3]
    if arc == "exact":
        half = w * t / 2
        scale = t * np.sinc(half / np.pi)
        return x0 + v * scale * np.cos(yaw0 + half), y0 + v * scale * np.sin(yaw0 + half)
    m = np.arange(1, k + 1)
    yaw = yaw0 + np.multiply.outer(w, m * step_s)
    return x0 + v * step_s * np.cos(yaw).sum(-1), y0 + v * step_s * np.sin(yaw).sum(-1)


def _arcs(state, v, w, world, robot, config):
    """(end x, end y, end yaw, min clearance, hit distance) per sample."""
    step_s, steps = config.horizon_s / config.horizon_steps, config.horizon_steps
    lowest, hit = np.full(v.shape, np.inf), np.full(v.shape, np.inf)
    for k in range(1, steps + 1):
        x, y = _arc_point(state, v, w, k * step_s, step_s, k, config.arc)
        clear = clearance(world, x, y) - (robot.radius_m + config.margin_m)
        hit = np.where(np.isinf(hit) & (clear <= 0), v * k * step_s, hit)
        lowest = np.minimum(lowest, clear)
    return x, y, state[2] + w * steps * step_s, lowest, hit


def _guidance(state, subgoal, world, weights, robot, config):
    """(guidance angle, any gap seen) of the gap term, with the hard gap choice."""
    x0, y0 = state[:2]
    centres = np.asarray(world.gap_center_xy, float)
    dx, dy = centres[:, 0] - x0, centres[:, 1] - y0
    distance = np.hypot(dx, dy)
    seen = np.asarray(world.gap_valid) & (distance <= config.sensor_range_m)
    seen &= distance > robot.radius_m
    if not seen.any():
        return 0.0, False
    alpha = _bearing(dx, dy)
    beta = _bearing(np.float64(subgoal[0] - x0), np.float64(subgoal[1] - y0))
    widths = np.asarray(world.gap_width_m, float)
    widest = widths[seen].max()
    width = widths / (widest if widest > 0 else 1.0)
    utility = weights.gap_width * width + weights.gap_angle * (np.pi - np.abs(_wrap(alpha - beta)))
    return float(alpha[np.argmax(np.where(seen, utility, -np.inf))]), True


def _normalize(term, ok):
    top = np.max(np.where(ok, term, 0.0)) if ok.any() else 0.0
    return term / (top if top > 0 else 1.0)


def reference_scores(state, subgoal, world, weights, robot, config) -> ReferenceScores:
    """Scores of every sample of one step (`gapjax.local.dwa` semantics, vectorized numpy)."""
    state = np.asarray(state, float)
    v, w = samples(state, robot, config)
    x, y, yaw, lowest, hit = _arcs(state, v, w, world, robot, config)
    if config.admissibility == "horizon":
        ok = lowest > 0
    else:
        ok = np.isinf(hit) | (v <= np.sqrt(2 * robot.a_max * np.where(np.isinf(hit), 0, hit)))
    miss = np.abs(_wrap(_bearing(subgoal[0] - x, subgoal[1] - y) - yaw))
    if config.scorer == "pythonrobotics":
        distance = lowest + robot.radius_m + config.margin_m
        obstacle = 1.0 / np.where(distance > 0, distance, 1.0)
        cost = weights.heading * miss + weights.velocity * (robot.v_max - v)
        score = -(cost + weights.clearance * obstacle)
    else:
        angle, seen = _guidance(state, subgoal, world, weights, robot, config)
        off = np.abs(_wrap(yaw - angle))
        reward = (
            (np.pi - off) / np.pi if config.gap_reward == "bounded" else 1 / (off + config.gap_eps)
        )
        gap_top = 1.0 if config.gap_reward == "bounded" else 1.0 / config.gap_eps
        window = config.normalize == "window"
        # name: (raw term, largest possible value, normalized over the window)
        critics = {
            "heading": ((np.pi - miss) / np.pi, 1.0, window),
            "clearance": (
                np.clip(lowest, 0, config.clearance_cap_m),
                config.clearance_cap_m,
                window and config.clearance_scale == "window",
            ),
            "velocity": (np.maximum(v, 0), robot.v_max, window),
            "gap": (reward if seen else np.zeros_like(v), gap_top, window),
            "wall": (1.0 - np.exp(-np.maximum(lowest, 0) / config.wall_decay_m), 1.0, False),
        }
        score = np.zeros_like(v)
        for name in config.critics:
            term, top, by_window = critics[name]
            scaled = _normalize(term, ok) if by_window else term / top
            score = score + getattr(weights, name) * scaled
    choice = int(np.argmax(np.where(ok, score, -np.inf))) if ok.any() else -1
    return ReferenceScores(v, w, score, ok, choice)


def loop_scores(state, subgoal, world, weights, robot, config) -> ReferenceScores:
    """`reference_scores` for scorer "pythonrobotics", one sample at a time in Python loops
    (PythonRobotics' structure: predict a trajectory, then its to-goal, speed and obstacle
    costs)."""
    state = np.asarray(state, float)
    vs, ws = samples(state, robot, config)
    step_s = config.horizon_s / config.horizon_steps
    field = ringed_field(world)
    scores, ok = np.empty(vs.shape), np.empty(vs.shape, bool)
    for s, (v, w) in enumerate(zip(vs, ws, strict=True)):
        x, y, yaw = state[:3]
        lowest = math.inf
        for k in range(1, config.horizon_steps + 1):
            if config.arc == "euler":
                yaw += w * step_s
                x += v * math.cos(yaw) * step_s
                y += v * math.sin(yaw) * step_s
            else:
                half = w * k * step_s / 2
                scale = k * step_s * float(np.sinc(half / np.pi))
                x = state[0] + v * scale * math.cos(state[2] + half)
                y = state[1] + v * scale * math.sin(state[2] + half)
                yaw = state[2] + w * k * step_s
            here = float(clearance(world, np.float64(x), np.float64(y), field))
            lowest = min(lowest, here - robot.radius_m - config.margin_m)
        ok[s] = lowest > 0
        error = math.atan2(subgoal[1] - y, subgoal[0] - x) - yaw
        miss = abs(math.atan2(math.sin(error), math.cos(error)))
        distance = lowest + robot.radius_m + config.margin_m
        obstacle = 1.0 / distance if distance > 0 else 1.0
        cost = weights.heading * miss + weights.velocity * (robot.v_max - v)
        scores[s] = -(cost + weights.clearance * obstacle)
    choice = int(np.argmax(np.where(ok, scores, -np.inf))) if ok.any() else -1
    return ReferenceScores(vs, ws, scores, ok, choice)
