"""Planning scenarios: the `Scenario` pytree, the paper's four 30 x 30 scenarios
(reconstructed), and batching.

A `Scenario` is a pytree (grid, start, goal, start yaw), so a batch is a `Scenario` whose
leaves have a leading axis: `stack` builds one from same-shape scenarios, `pad_and_stack`
from mixed shapes (padding is obstacle, added at the bottom and right so that cell indices
are unchanged). PRNG generators are in `gapjax.maps.generators`.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.maps.grid import Grid, make_grid

PAPER_MAP_CELLS = 30
PAPER_RESOLUTION_M = 10.0 / 30.0  # a 10 m x 10 m environment (Sec 2.1) on a 30 x 30 grid


class Scenario(NamedTuple):
    """One planning problem (or a batch, with a leading axis on every leaf).

    Attributes:
      grid: the occupancy `Grid`.
      start_ij: (2,) int32 start cell (row, col).
      goal_ij: (2,) int32 goal cell (row, col).
      start_yaw: scalar float, initial heading [rad] in the world frame (x right, y up).
    """

    grid: Grid
    start_ij: jax.Array
    goal_ij: jax.Array
    start_yaw: jax.Array


def _rect_map(shape, rects, border: bool = True) -> np.ndarray:
    """(H, W) bool map with obstacle rectangles ``(row0, row1, col0, col1)`` (half-open)."""
    occupied = np.zeros(shape, dtype=bool)
    for r0, r1, c0, c1 in rects:
        occupied[r0:r1, c0:c1] = True
    if border:
        occupied[[0, -1], :] = True
        occupied[:, [0, -1]] = True
    return occupied


def _paper_scenario(rects, start_ij, goal_ij, start_yaw=0.0) -> Scenario:
    occupied = _rect_map((PAPER_MAP_CELLS, PAPER_MAP_CELLS), rects)
    return Scenario(
        grid=make_grid(occupied, PAPER_RESOLUTION_M),
        start_ij=jax.device_put(np.asarray(start_ij, np.int32)),
        goal_ij=jax.device_put(np.asarray(goal_ij, np.int32)),
        start_yaw=jax.device_put(np.float32(start_yaw)),
    )


# Rectangles (row0, row1, col0, col1) of the reconstructed scenarios. Gaps between blocks are
# 3-5 cells (1.0-1.7 m at 1/3 m per cell): passable for a 0.5 m robot, below the paper's
# 1/6-of-map-size gap threshold.
_SCENARIO_RECTS = {
    # Global planning, scenario 1 (Fig 5): scattered blocks between a bottom-left start and a
    # top-right goal, separated by gaps.
    1: [
        (3, 10, 5, 11),
        (13, 19, 3, 10),
        (21, 28, 9, 14),
        (4, 12, 15, 20),
        (15, 23, 14, 20),
        (3, 9, 24, 29),
        (12, 19, 23, 27),
        (22, 27, 18, 24),
    ],
    # Global planning, scenario 2 (Fig 6): two walls of blocks across the map, the gaps of
    # the second offset from those of the first.
    2: [
        (1, 8, 9, 13),
        (12, 18, 9, 13),
        (22, 29, 9, 13),
        (1, 5, 18, 22),
        (9, 20, 18, 22),
        (24, 29, 18, 22),
    ],
    # Hybrid planning, scenario 3 (Fig 7): a cluttered field with wide and narrow gaps.
    3: [
        (4, 9, 4, 9),
        (4, 12, 13, 17),
        (14, 18, 5, 12),
        (3, 8, 21, 26),
        (11, 17, 20, 25),
        (21, 26, 4, 10),
        (20, 27, 14, 18),
        (21, 26, 22, 27),
    ],
    # Hybrid planning, scenario 4 (Fig 8): a chain of continuous narrow gaps: three 1-cell
    # walls 7 cells apart (the rooms between them are wider than the 5-cell gap threshold),
    # each pierced by one 3-cell (1 m) gap, the gaps alternating above, below and above the
    # start's row, so that the shortest path (37.0 cells for a point robot) is of the order
    # of the paper's Table 4 (37.01).
    4: [
        (1, 9, 7, 8),
        (12, 29, 7, 8),
        (1, 19, 14, 15),
        (22, 29, 14, 15),
        (1, 9, 21, 22),
        (12, 29, 21, 22),
    ],
}
_SCENARIO_ENDS = {
    1: ((26, 2), (2, 27), 0.0),
    2: ((15, 3), (14, 26), 0.0),
    3: ((26, 2), (2, 27), float(np.pi / 2)),
    4: ((15, 3), (15, 26), 0.0),
}


def paper_scenario(number: int) -> Scenario:
    """The paper's scenario 1-4 (Sec 3.1-3.2) on its 30 x 30 grid, 1/3 m per cell.

    These are *reconstructions*: the paper's figures are not available in the text copy, so
    the layouts follow its descriptions (1-2: global planning among obstacle gaps; 3: hybrid
    planning in clutter; 4: hybrid planning through a chain of continuous narrow gaps where
    the conventional A* + DWA baselines fail). Numbers measured on them are not the paper's.
    """
    if number not in _SCENARIO_RECTS:
        raise ValueError(f"paper scenarios are 1-4, got {number}")
    start_ij, goal_ij, yaw = _SCENARIO_ENDS[number]
    return _paper_scenario(_SCENARIO_RECTS[number], start_ij, goal_ij, yaw)


def default_scenario() -> Scenario:
    """The embedded default of ``gapjax demo``: paper scenario 4 (continuous narrow gaps)."""
    return paper_scenario(4)


def stack(scenarios) -> Scenario:
    """Stacks same-shape scenarios into one batched `Scenario` (leading axis)."""
    scenarios = list(scenarios)
    if not scenarios:
        raise ValueError("stack needs at least one scenario")
    shapes = {tuple(s.grid.occupied.shape) for s in scenarios}
    if len(shapes) != 1:
        raise ValueError(f"stack needs one grid shape, got {sorted(shapes)}; use pad_and_stack")
    return jax.tree.map(lambda *leaves: jnp.stack(leaves), *scenarios)


def pad_to(scenario: Scenario, shape: tuple[int, int]) -> Scenario:
    """Pads a scenario's grid with obstacle cells at the bottom and right to ``shape``."""
    height, width = scenario.grid.occupied.shape
    if height > shape[0] or width > shape[1]:
        raise ValueError(f"cannot pad a {height}x{width} grid to the smaller {shape}")
    occupied = jnp.pad(
        scenario.grid.occupied,
        ((0, shape[0] - height), (0, shape[1] - width)),
        constant_values=True,
    )
    return scenario._replace(grid=scenario.grid._replace(occupied=occupied))


def pad_and_stack(scenarios) -> Scenario:
    """Stacks scenarios of mixed shapes, padding each to the largest height and width.

    Padding adds obstacle rows/columns at the bottom and right, so cell (row, col) indices
    keep their meaning. Note that world coordinates of ROS grids are defined from the
    bottom-left corner and shift with bottom padding: use padded batches in cell space.
    """
    scenarios = list(scenarios)
    if not scenarios:
        raise ValueError("pad_and_stack needs at least one scenario")
    height = max(s.grid.occupied.shape[0] for s in scenarios)
    width = max(s.grid.occupied.shape[1] for s in scenarios)
    return stack(pad_to(s, (height, width)) for s in scenarios)
