"""Scenario generators: jit-able functions of a PRNG key and a static ``*Config``.

Same key, same scenario; ``jax.vmap`` over keys gives a batch. Each returns
``(scenario, ok)`` where ``ok`` says that start and goal are free and connected (4-connected,
hence connected for every planner mode); by construction it is always True for rooms and
mazes, and False for a random field only when no free cell pair at the requested distance
exists. Narrow-gap walls judge it for the robot's disc (on the grid inflated by its radius):
False when a gap is too narrow for it or two walls stand too close to turn between them.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.maps.grid import Grid, inflate, reachable
from gapjax.maps.scenarios import PAPER_RESOLUTION_M, Scenario


@dataclasses.dataclass(frozen=True)
class NarrowGapConfig:
    """Walls across the map, each pierced by one gap (static settings).

    Attributes:
      height, width: map size [cells].
      resolution_m: metres per cell.
      robot_radius_m: robot radius [m]; the gap width is ``gap_multiple`` robot diameters.
      gap_multiple: gap width as a multiple of the robot diameter (>= 1 to be passable).
      num_walls: walls in a row, evenly spaced with random jitter.
      wall_thickness: wall thickness [cells].
    """

    height: int = 30
    width: int = 30
    resolution_m: float = PAPER_RESOLUTION_M
    robot_radius_m: float = 0.25
    gap_multiple: float = 2.0
    num_walls: int = 3
    wall_thickness: int = 2

    @property
    def gap_cells(self) -> int:
        return max(1, int(np.ceil(self.gap_multiple * 2 * self.robot_radius_m / self.resolution_m)))


@dataclasses.dataclass(frozen=True)
class RandomFieldConfig:
    """Random axis-aligned rectangular obstacles inside a border (static settings).

    Attributes:
      num_obstacles: rectangles drawn.
      min_size, max_size: rectangle side range [cells].
      min_distance: minimal start-goal Euclidean distance [cells].
    """

    height: int = 30
    width: int = 30
    resolution_m: float = PAPER_RESOLUTION_M
    num_obstacles: int = 12
    min_size: int = 2
    max_size: int = 6
    min_distance: float = 15.0


@dataclasses.dataclass(frozen=True)
class RoomsConfig:
    """A ``rooms_y x rooms_x`` array of rooms; every wall between two rooms has one door."""

    height: int = 30
    width: int = 30
    resolution_m: float = PAPER_RESOLUTION_M
    rooms_y: int = 2
    rooms_x: int = 3
    door_cells: int = 3


@dataclasses.dataclass(frozen=True)
class MazeConfig:
    """A perfect corridor maze (binary-tree algorithm) of ``corridor_cells``-wide corridors
    and 1-cell walls; the map is ``cells_y * (corridor_cells + 1) + 1`` rows high."""

    cells_y: int = 7
    cells_x: int = 7
    corridor_cells: int = 3
    resolution_m: float = PAPER_RESOLUTION_M

    @property
    def shape(self) -> tuple[int, int]:
        pitch = self.corridor_cells + 1
        return self.cells_y * pitch + 1, self.cells_x * pitch + 1


@dataclasses.dataclass(frozen=True)
class ClutterConfig:
    """A dense obstacle field grown by a cellular automaton, after the BARN benchmark's worlds
    (Perille et al. 2020, "Benchmarking Metric Ground Navigation": 30 x 30 cells of 0.15 m,
    random fill smoothed by neighbour counts), between a free start band at the bottom and a
    free goal band at the top (static settings).

    Attributes:
      height, width: map size [cells], border included.
      resolution_m: metres per cell.
      fill: probability that a field cell starts as an obstacle.
      smoothing: automaton rounds: a free cell with at least ``birth`` of its 8 neighbours
        occupied becomes an obstacle, an obstacle with fewer than ``survive`` becomes free.
      birth, survive: the automaton's neighbour counts.
      band_rows: free rows above the bottom border (start) and below the top one (goal).
      robot_radius_m: the disc whose connectivity ``ok`` judges (exact inflation).
    """

    height: int = 30
    width: int = 30
    resolution_m: float = 0.15
    fill: float = 0.3
    smoothing: int = 3
    birth: int = 5
    survive: int = 2
    band_rows: int = 4
    robot_radius_m: float = 0.25


def _border(shape) -> jax.Array:
    rows = jnp.arange(shape[0])[:, None]
    cols = jnp.arange(shape[1])[None, :]
    return (rows == 0) | (rows == shape[0] - 1) | (cols == 0) | (cols == shape[1] - 1)


def _box(shape, r0, r1, c0, c1) -> jax.Array:
    """(H, W) bool mask of the half-open box [r0, r1) x [c0, c1) (traced bounds allowed)."""
    rows = jnp.arange(shape[0])[:, None]
    cols = jnp.arange(shape[1])[None, :]
    return (rows >= r0) & (rows < r1) & (cols >= c0) & (cols < c1)


def _sample_cell(key, mask: jax.Array) -> jax.Array:
    """A uniformly random True cell of ``mask`` as (row, col) int32 (cell 0 if none)."""
    logits = jnp.where(mask.ravel(), 0.0, -jnp.inf)
    logits = jnp.where(jnp.any(mask), logits, 0.0)
    flat = jax.random.categorical(key, logits)
    return jnp.stack(jnp.unravel_index(flat, mask.shape)).astype(jnp.int32)


def _make(occupied, resolution_m, start_ij, goal_ij, start_yaw=0.0) -> Scenario:
    grid = Grid(
        occupied=occupied,
        resolution=jnp.asarray(resolution_m, dtype=jnp.float32),
        origin_xy=jnp.zeros(2, dtype=jnp.float32),
    )
    return Scenario(grid, start_ij, goal_ij, jnp.asarray(start_yaw, dtype=jnp.float32))


def _connected(occupied, start_ij, goal_ij) -> jax.Array:
    return reachable(~occupied, start_ij)[goal_ij[0], goal_ij[1]]


def narrow_gap_walls(key, config: NarrowGapConfig) -> tuple[Scenario, jax.Array]:
    """Vertical walls, each with one gap at a random height (offset gaps); start left of the
    first wall, goal right of the last, both free for the robot (outside the obstacles
    inflated by its radius with `gapjax.maps.grid.inflate`'s conservative "squares" reach, so
    that the scenario sets stay what they were when the planner inflated that way: the exact
    reach frees a superset of cells, so ``ok`` scenarios stay connected for the planner);
    ``ok`` says they are connected for it. Jit-able; ``config`` is static."""
    return _walls_with_gap(key, config.gap_cells, config)


def _walls_with_gap(key, gap, config: NarrowGapConfig) -> tuple[Scenario, jax.Array]:
    """`narrow_gap_walls` with the gap width ``gap`` [cells] given (traced or static) in place
    of ``config.gap_multiple``'s."""
    shape, n = (config.height, config.width), config.num_walls
    k_jitter, k_gap, k_start, k_goal = jax.random.split(key, 4)
    spacing = (config.width - 2) / (n + 1)
    jitter = jax.random.randint(k_jitter, (n,), -int(spacing // 4), int(spacing // 4) + 1)
    cols = (1 + spacing * jnp.arange(1, n + 1)).astype(jnp.int32) + jitter
    gap_rows = jax.random.randint(k_gap, (n,), 1, config.height - 1 - gap + 1)
    occupied = _border(shape)
    for w in range(n):  # static unroll over walls (n is a Python int)
        wall = _box(shape, 0, config.height, cols[w], cols[w] + config.wall_thickness)
        hole = _box(shape, gap_rows[w], gap_rows[w] + gap, 0, config.width)
        occupied = occupied | (wall & ~hole)
    blocked = inflate(occupied, config.robot_radius_m / config.resolution_m, "squares")
    left = _box(shape, 1, config.height - 1, 1, cols[0]) & ~blocked
    right_edge = cols[-1] + config.wall_thickness
    right = _box(shape, 1, config.height - 1, right_edge, config.width - 1) & ~blocked
    start, goal = _sample_cell(k_start, left), _sample_cell(k_goal, right)
    scenario = _make(occupied, config.resolution_m, start, goal)
    return scenario, _connected(blocked, start, goal)


def random_field(key, config: RandomFieldConfig) -> tuple[Scenario, jax.Array]:
    """Random rectangles inside a border; the goal is drawn among the cells reachable from
    the start at least ``min_distance`` away. Jit-able; ``config`` is static."""
    shape = (config.height, config.width)
    k_pos, k_size, k_start, k_goal = jax.random.split(key, 4)
    corner = jax.random.randint(k_pos, (config.num_obstacles, 2), 1, jnp.array(shape) - 1)
    size = jax.random.randint(
        k_size, (config.num_obstacles, 2), config.min_size, config.max_size + 1
    )
    boxes = jax.vmap(lambda c, s: _box(shape, c[0], c[0] + s[0], c[1], c[1] + s[1]))(corner, size)
    occupied = _border(shape) | jnp.any(boxes, axis=0)
    start = _sample_cell(k_start, ~occupied)
    rows, cols = jnp.indices(shape)
    far = jnp.hypot(rows - start[0], cols - start[1]) >= config.min_distance
    candidates = reachable(~occupied, start) & far
    goal = _sample_cell(k_goal, candidates)
    return _make(occupied, config.resolution_m, start, goal), jnp.any(candidates)


def _neighbours(occupied: jax.Array) -> jax.Array:
    """(H, W) int32 count of occupied cells among each cell's 8 neighbours (off the map:
    occupied)."""
    padded = jnp.pad(occupied, 1, constant_values=True).astype(jnp.int32)
    height, width = occupied.shape
    total = -padded[1:-1, 1:-1]
    for d_row in range(3):
        for d_col in range(3):
            total = total + padded[d_row : d_row + height, d_col : d_col + width]
    return total


def cluttered_field(key, config: ClutterConfig) -> tuple[Scenario, jax.Array]:
    """A `ClutterConfig` world: the start in the bottom band, the goal in the top band (each
    at a random column, facing up), ``ok`` when the disc of ``robot_radius_m`` can drive from
    one to the other. Jit-able; ``config`` is static."""
    shape = (config.height, config.width)
    k_fill, k_start, k_goal = jax.random.split(key, 3)
    rows = jnp.arange(shape[0])[:, None] + jnp.zeros(shape, jnp.int32)
    bands = (rows <= config.band_rows) | (rows >= shape[0] - 1 - config.band_rows)
    field = jax.random.bernoulli(k_fill, config.fill, shape) & ~bands
    for _ in range(config.smoothing):
        count = _neighbours(field)
        field = jnp.where(field, count >= config.survive, count >= config.birth) & ~bands
    occupied = _border(shape) | field
    radius_cells = config.robot_radius_m / config.resolution_m
    blocked = inflate(occupied, radius_cells)
    start = _sample_cell(k_start, ~blocked & (rows >= shape[0] - 1 - config.band_rows))
    goal = _sample_cell(k_goal, ~blocked & (rows <= config.band_rows))
    scenario = _make(occupied, config.resolution_m, start, goal, start_yaw=jnp.pi / 2)
    free_ends = ~blocked[start[0], start[1]] & ~blocked[goal[0], goal[1]]
    return scenario, free_ends & _connected(blocked, start, goal)


def cluttered_scenarios(seed: int, count: int, **config) -> list[Scenario]:
    """``count`` connected `cluttered_field` worlds, eagerly, keys drawn from
    ``numpy.random.default_rng(seed)``; ``config``: `ClutterConfig` fields. Same seed, same
    list (a longer list starts with the shorter)."""
    return generated_scenarios(cluttered_field, ClutterConfig(**config), seed, count)


def largest_radius_m(scenario: Scenario, low_m: float = 0.0, high_m: float = 2.0) -> float:
    """The largest disc radius [m] for which the scenario's start and goal stay free and
    connected on the exactly inflated grid (bisection to 0.1 mm; ``low_m`` must admit it)."""
    grid = scenario.grid
    res = float(grid.resolution)
    start, goal = np.asarray(scenario.start_ij), np.asarray(scenario.goal_ij)

    def admits(radius_m: float) -> bool:
        blocked = inflate(grid.occupied, radius_m / res)
        free = ~bool(blocked[start[0], start[1]]) and ~bool(blocked[goal[0], goal[1]])
        return bool(free and _connected_jit(blocked, start, goal))

    while high_m - low_m > 1e-4:
        middle = 0.5 * (low_m + high_m)
        low_m, high_m = (middle, high_m) if admits(middle) else (low_m, middle)
    return low_m


_connected_jit = jax.jit(_connected)


def rooms_with_doors(key, config: RoomsConfig) -> tuple[Scenario, jax.Array]:
    """Rooms separated by 1-cell walls; every wall segment between two neighbouring rooms has
    one door of ``door_cells`` at a random place. Start in the top-left room, goal in the
    bottom-right one. Jit-able; ``config`` is static."""
    shape, ny, nx = (config.height, config.width), config.rooms_y, config.rooms_x
    row_walls = np.linspace(0, config.height - 1, ny + 1).round().astype(int)
    col_walls = np.linspace(0, config.width - 1, nx + 1).round().astype(int)
    keys = jax.random.split(key, 2 + ny * nx * 2)
    occupied = _border(shape)
    for c in col_walls[1:-1]:
        occupied = occupied | _box(shape, 0, config.height, c, c + 1)
    for r in row_walls[1:-1]:
        occupied = occupied | _box(shape, r, r + 1, 0, config.width)
    k = 2
    for i in range(ny):  # static unroll over rooms: carve the east and south doors
        for j in range(nx):
            r0, r1, c0, c1 = row_walls[i] + 1, row_walls[i + 1], col_walls[j] + 1, col_walls[j + 1]
            if j + 1 < nx:
                d = jax.random.randint(keys[k], (), r0, max(r0 + 1, r1 - config.door_cells + 1))
                occupied = occupied & ~_box(shape, d, d + config.door_cells, c1, c1 + 1)
            if i + 1 < ny:
                d = jax.random.randint(keys[k + 1], (), c0, max(c0 + 1, c1 - config.door_cells + 1))
                occupied = occupied & ~_box(shape, r1, r1 + 1, d, d + config.door_cells)
            k += 2
    first = _box(shape, 1, row_walls[1], 1, col_walls[1]) & ~occupied
    last = _box(shape, row_walls[-2] + 1, config.height - 1, col_walls[-2] + 1, config.width - 1)
    start, goal = _sample_cell(keys[0], first), _sample_cell(keys[1], last & ~occupied)
    scenario = _make(occupied, config.resolution_m, start, goal)
    return scenario, _connected(occupied, start, goal)


def corridor_maze(key, config: MazeConfig) -> tuple[Scenario, jax.Array]:
    """A perfect maze by the binary-tree algorithm (each maze cell opens north or east at
    random; the top row opens east, the right column north): one spanning tree, so every
    pair of corridor cells is connected. Start in the bottom-left maze cell, goal in the
    top-right one. Jit-able; ``config`` is static."""
    ny, nx, wide = config.cells_y, config.cells_x, config.corridor_cells
    pitch = wide + 1
    shape = config.shape
    k_dir, k_start, k_goal = jax.random.split(key, 3)
    north = jax.random.bernoulli(k_dir, 0.5, (ny, nx))
    north = jnp.where(jnp.arange(ny)[:, None] == 0, False, north)
    north = jnp.where(jnp.arange(nx)[None, :] == nx - 1, True, north).at[0, nx - 1].set(False)
    rows, cols = jnp.indices(shape)
    cell_r, in_r = (rows - 1) // pitch, (rows - 1) % pitch
    cell_c, in_c = (cols - 1) // pitch, (cols - 1) % pitch
    inside = (rows >= 1) & (cols >= 1) & (rows < shape[0] - 1) & (cols < shape[1] - 1)
    room = inside & (in_r < wide) & (in_c < wide)
    cr, cc = jnp.clip(cell_r, 0, ny - 1), jnp.clip(cell_c, 0, nx - 1)
    east_open = ~north[cr, cc] & (in_c == wide) & (in_r < wide) & (cell_c < nx - 1)
    below = jnp.clip(cell_r + 1, 0, ny - 1)
    north_open = north[below, cc] & (in_r == wide) & (in_c < wide) & (cell_r < ny - 1)
    occupied = ~(room | (inside & (east_open | north_open)))
    start_box = _box(shape, shape[0] - 1 - wide, shape[0] - 1, 1, 1 + wide)
    goal_box = _box(shape, 1, 1 + wide, shape[1] - 1 - wide, shape[1] - 1)
    start, goal = _sample_cell(k_start, start_box), _sample_cell(k_goal, goal_box)
    scenario = _make(occupied, config.resolution_m, start, goal)
    return scenario, _connected(occupied, start, goal)


def narrow_gap_scenarios(
    seed: int,
    count: int,
    gap_multiples: tuple[float, float] = (1.5, 4.0),
    walls: tuple[int, int] = (1, 4),
    **config,
) -> list[Scenario]:
    """``count`` connected `narrow_gap_walls` scenarios, eagerly: each draws its gap width
    (robot diameters, uniform in ``gap_multiples``) and wall count (uniform in ``walls``,
    inclusive) from ``numpy.random.default_rng(seed)``; ``config``: the other
    `NarrowGapConfig` fields. Same seed, same list (a longer list starts with the shorter)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(100 * count):
        if len(out) == count:
            break
        gap = float(rng.uniform(*gap_multiples))
        settings = NarrowGapConfig(
            gap_multiple=gap, num_walls=int(rng.integers(walls[0], walls[1] + 1)), **config
        )
        key = jax.random.key(int(rng.integers(1 << 30)))
        # the width as a traced argument: one compile per wall count, not per drawn width
        same_shape = dataclasses.replace(settings, gap_multiple=1.0)
        scenario, ok = _walls_with_gap_jit(key, np.int32(settings.gap_cells), same_shape)
        if bool(ok):
            out.append(scenario)
    return out


_walls_with_gap_jit = jax.jit(_walls_with_gap, static_argnums=2)


def generated_scenarios(generator, config, seed: int, count: int) -> list[Scenario]:
    """``count`` scenarios of ``generator(key, config)`` (`random_field`, `rooms_with_doors`,
    `corridor_maze`, ...) that it marks connected, eagerly, keys drawn from
    ``numpy.random.default_rng(seed)``. Same seed, same list."""
    rng = np.random.default_rng(seed)
    run = _generator_jit(generator)
    out = []
    for _ in range(100 * count):
        if len(out) == count:
            break
        scenario, ok = run(jax.random.key(int(rng.integers(1 << 30))), config)
        if bool(ok):
            out.append(scenario)
    return out


@functools.cache
def _generator_jit(generator):
    return jax.jit(generator, static_argnums=1)
