"""Gap map (Sec 2.1, Fig 1b): obstacle labels, gap cells and gap regions, as array programs.

A free cell is a *gap cell* when, along one of four line orientations, the free run through it
ends on obstacle cells on both sides, its width lies in ``[min_passable, max_gap]`` and the two
ends are "adjacent obstacles" (see `GapConfig.reading`). Gap regions are the 8-connected
components of gap cells; each has a centre (the "middle point of the obstacle gap" of Eq 4-5),
a minimum width, an orientation across the gap and the two obstacles it separates.

Orientation ``k`` in 0..3 is the line at ``45 k`` degrees in the *cell frame* (x = column to the
right, y = row downwards), so its unit step is ``(dx, dy) = (1, 0), (1, 1), (0, 1), (-1, 1)``
(normalized). Widths are in cells: the number of free cells of the run times the step length
(1 or sqrt 2), so a 3-cell gap between two blocks has width 3.

Readings of "adjacent obstacles" (``GapConfig.reading``):

* ``"literal"`` (the paper's words): the two end cells belong to different 8-connected obstacle
  components. Doors in a closed wall and corridors between parts of one wall are lost: both
  jambs of a door are connected through the wall, and a bordered map is often one component.
* ``"passage"`` (default): purely geometric. Along the perpendicular orientation, the free
  space continues on both sides of the cell for at least ``depth_factor`` x the gap width
  (an open run off the map counts as unbounded). A run across a door, a corridor or the space
  between two blocks passes; a run across a shallow notch or a room corner (depth about half
  the width) does not.

Default chosen by measurement (``sweeps/bench_gapmap.py --readings``, robot width 1 cell on
MovingAI/MPD maps, 0.3 m on ROS maps, paper max_gap / min_passable):

* MPD "walls with gaps" (50 closed openings in 50 test maps): both readings find 50/50.
* ROS tb3_sandbox / depot, 4 hand-picked passages each (between pillars / shelves): both find
  4/4, but "literal" marks 85% / 36% of the free cells as gap cells (everything between any two
  specks or pillars) against 35% / 13% for "passage".
* MovingAI room-32-32-4 (3 x 3 rooms, 1-cell doors: below min_passable = 1.5 in both readings):
  "literal" marks 81% of the free cells (6 regions), "passage" 9% (34 small regions).
* Hand-made bordered room with a 3-cell door (tests): "passage" finds the door as the only
  region; "literal" finds nothing, since both jambs belong to the one wall component.

So "passage" is the default: it keeps doors in closed walls and narrow corridors (which the
literal reading cannot see when both sides are one wall) and marks far less open space.

Connected components use min-label propagation over the 8 (or 4) neighbours, hooking of roots
(a scatter-min, on grids of at least `HOOK_MIN_CELLS` cells) and pointer jumping
(``label = label[label]``) inside a ``lax.while_loop`` that stops once every label is its
neighbourhood minimum; Berlin_1_256 needs 4 rounds (57 without hooking). Under "passage" the
obstacles and the gap cells are disjoint and are labelled together in one loop. Runs to the
nearest obstacle along the 8 directions use min-plus doubling of shifted arrays, only as far as
``max_gap`` and the depth test need (uint8 counts on most maps). Gathers and scatters go
through helpers whose vmap rule flattens the batch (XLA:CPU gathers with batch dimensions were
~30x slower), and cells outside every segment are dropped from scatters rather than summed
into a spare one.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.status import Status

READINGS = ("literal", "passage")
BORDERS = ("open", "obstacle")
BORDER_LABEL = -2  # obstacle label of the virtual map border (``border="obstacle"``)
HOOK_MIN_CELLS = 2048  # grids with at least this many cells hook roots while labelling
STATUS_OK = int(Status.OK)
STATUS_OVERFLOW = int(Status.REGION_OVERFLOW)  # more regions than ``max_regions``: label -1
# Unit steps (di, dj) = (row, col) of orientations k = 0..3 (0, 45, 90, 135 degrees).
STEPS_IJ = ((0, 1), (1, 1), (1, 0), (1, -1))
STEP_LENGTHS = (1.0, math.sqrt(2.0), 1.0, math.sqrt(2.0))
_NEIGHBORS_8 = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
_NEIGHBORS_4 = ((-1, 0), (0, -1), (0, 1), (1, 0))


@dataclasses.dataclass(frozen=True)
class GapConfig:
    """Static gap-map settings (hashable; pass as a static argument).

    Attributes:
      max_gap_cells: widest gap [cells] (paper: 1/6 of the map size).
      min_passable_cells: narrowest gap [cells] (paper: 1.5 x robot width).
      reading: ``"passage"`` (default) or ``"literal"``; see the module docstring.
      max_regions: static capacity K of the per-region arrays.
      depth_factor: ``"passage"`` reading: free depth required on both sides of the gap line,
        as a multiple of the gap width.
      border: ``"open"`` (default; a run leaving the map has no end obstacle) or
        ``"obstacle"`` (the map is surrounded by a virtual wall with label `BORDER_LABEL`).
    """

    max_gap_cells: float
    min_passable_cells: float
    reading: str = "passage"
    max_regions: int = 64
    depth_factor: float = 1.0
    border: str = "open"

    def __post_init__(self):
        for name in ("max_gap_cells", "min_passable_cells", "depth_factor"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0 <= value < math.inf):
                raise ValueError(f"GapConfig.{name} must be a finite number >= 0, got {value!r}")
        if self.min_passable_cells > self.max_gap_cells:
            raise ValueError(
                f"GapConfig needs min_passable_cells <= max_gap_cells, got "
                f"{self.min_passable_cells} > {self.max_gap_cells}"
            )
        if self.reading not in READINGS:
            raise ValueError(f"GapConfig.reading must be one of {READINGS}, got {self.reading!r}")
        if self.border not in BORDERS:
            raise ValueError(f"GapConfig.border must be one of {BORDERS}, got {self.border!r}")
        if not (isinstance(self.max_regions, int) and self.max_regions >= 1):
            raise ValueError(f"GapConfig.max_regions must be an int >= 1, got {self.max_regions!r}")

    @classmethod
    def from_robot(
        cls,
        map_shape: tuple[int, int],
        robot_width_cells: float,
        *,
        max_gap_fraction: float = 1.0 / 6.0,
        passable_factor: float = 1.5,
        **options,
    ) -> GapConfig:
        """Paper defaults: max_gap = max(H, W) / 6, min_passable = 1.5 x robot width [cells].

        Args:
          map_shape: (H, W) of the grid.
          robot_width_cells: robot width [cells] (> 0).
          max_gap_fraction: max gap as a fraction of the map size max(H, W).
          passable_factor: min passable width as a multiple of the robot width.
          **options: other `GapConfig` fields (reading, max_regions, depth_factor, border).
        """
        if len(map_shape) != 2 or min(map_shape) < 1:
            raise ValueError(f"map_shape must be (H, W) with H, W >= 1, got {map_shape}")
        if not robot_width_cells > 0:
            raise ValueError(f"robot_width_cells must be > 0, got {robot_width_cells}")
        max_gap = float(max(map_shape)) * max_gap_fraction
        min_passable = min(float(robot_width_cells) * passable_factor, max_gap)
        return cls(max_gap_cells=max_gap, min_passable_cells=min_passable, **options)

    @classmethod
    def from_metres(
        cls,
        map_shape: tuple[int, int],
        resolution_m: float,
        robot_width_m: float,
        *,
        max_gap_m: float | None = None,
        min_passable_m: float | None = None,
        **options,
    ) -> GapConfig:
        """Like `from_robot` with lengths in metres (``resolution_m`` metres per cell).

        ``max_gap_m`` / ``min_passable_m`` override the paper defaults when given.
        """
        if not resolution_m > 0:
            raise ValueError(f"resolution_m must be > 0, got {resolution_m}")
        base = cls.from_robot(map_shape, robot_width_m / resolution_m, **options)
        max_gap = base.max_gap_cells if max_gap_m is None else max_gap_m / resolution_m
        passable = (
            base.min_passable_cells if min_passable_m is None else min_passable_m / resolution_m
        )
        return dataclasses.replace(base, max_gap_cells=max_gap, min_passable_cells=passable)


class GapMap(NamedTuple):
    """The gap map of one grid (a pytree; a leading batch axis under `jax.vmap`).

    Attributes:
      gap_mask: (H, W) bool, gap cells.
      gap_width: (H, W) float, narrowest qualifying width [cells]; 0 off-gap.
      gap_orientation: (H, W) int32, orientation 0..3 of that width; -1 off-gap.
      obstacle_label: (H, W) int32, 8-connected obstacle components 0..n-1 in raster order of
        their first cell (as `scipy.ndimage.label` minus 1); -1 on free cells.
      region_label: (H, W) int32, gap region 0..K-1 (raster order); -1 off-region (and for
        regions beyond the capacity K, see ``overflow``).
      region_center_ij: (K, 2) float, centroid (row, col) of the region's cells [cells].
      region_width: (K,) float, minimum cell width in the region [cells].
      region_orientation: (K, 2) float, unit vector (dx, dy) = (col, row) across the gap at the
        region's narrowest cell, from ``region_obstacles[:, 0]`` to ``region_obstacles[:, 1]``.
      region_cells: (K,) int32, number of cells.
      region_obstacles: (K, 2) int32, obstacle labels at the two ends of that narrowest run
        (equal for a door in one wall under "passage"; `BORDER_LABEL` for the virtual border;
        -1 for invalid slots).
      region_valid: (K,) bool, slot k holds a region.
      region_count: () int32, true number of regions (may exceed K).
      overflow: () bool, ``region_count > K``.
      status: () int32, `STATUS_OK` or `STATUS_OVERFLOW`.
    """

    gap_mask: jax.Array
    gap_width: jax.Array
    gap_orientation: jax.Array
    obstacle_label: jax.Array
    region_label: jax.Array
    region_center_ij: jax.Array
    region_width: jax.Array
    region_orientation: jax.Array
    region_cells: jax.Array
    region_obstacles: jax.Array
    region_valid: jax.Array
    region_count: jax.Array
    overflow: jax.Array
    status: jax.Array


class _Runs(NamedTuple):
    """Per-orientation run data: tuples over k = 0..3 of (H, W) step counts (uint8/int32)."""

    back: tuple  # steps to the obstacle behind (-step k); saturated at ``big`` if far / none
    fwd: tuple  # steps to the obstacle ahead (+step k)


# --------------------------------------------------------------------------- batched helpers
# Under `jax.vmap`, XLA:CPU runs gathers/scatters with batch dimensions ~10-30x slower than the
# same work on flattened arrays (measured: 36 ms vs 1 ms for 1024 x 900 lookups). These helpers
# are written for one instance; their vmap rules flatten the batch into one table.


def _batch_axis(x: jax.Array, batched: bool, size: int) -> jax.Array:
    return x if batched else jnp.broadcast_to(x, (size, *x.shape))


@jax.custom_batching.custom_vmap
def _take(table: jax.Array, index: jax.Array) -> jax.Array:
    """``table[index]`` for a 1-D ``table`` and in-bounds int ``index`` of any shape."""
    return table.at[index].get(mode="promise_in_bounds")


@_take.def_vmap
def _take_vmap(axis_size, in_batched, table, index):
    table_batched, index_batched = in_batched
    if not table_batched:
        return _take(table, index), True
    index = _batch_axis(index, index_batched, axis_size).astype(jnp.int32)
    offset = jnp.arange(axis_size, dtype=jnp.int32) * table.shape[1]
    offset = offset.reshape((axis_size,) + (1,) * (index.ndim - 1))
    return _take(table.ravel(), index + offset), True


@functools.cache
def _segment_op(kind: str, num_segments: int):
    """``segment_{sum,min}(data, ids, num_segments)``; ids outside ``[0, num_segments)`` are
    dropped, with a flattening vmap rule.

    Give cells that belong to no segment an out-of-range id: XLA:CPU skips dropped updates
    about 3x faster than it piles them onto one spare segment.
    """
    reduce = jax.ops.segment_sum if kind == "sum" else jax.ops.segment_min

    @jax.custom_batching.custom_vmap
    def op(data, ids):
        return reduce(data, ids, num_segments=num_segments, mode="drop")

    @op.def_vmap
    def rule(axis_size, in_batched, data, ids):
        data = _batch_axis(data, in_batched[0], axis_size)
        ids = _batch_axis(ids, in_batched[1], axis_size).astype(jnp.int32)
        total = axis_size * num_segments
        offset = (jnp.arange(axis_size, dtype=jnp.int32) * num_segments)[:, None]
        inside = (ids >= 0) & (ids < num_segments)
        flat_ids = jnp.where(inside, ids + offset, total).ravel()
        flat_data = data.reshape((-1, *data.shape[2:]))
        out = _segment_op(kind, total)(flat_data, flat_ids)
        return out.reshape((axis_size, num_segments, *data.shape[2:])), True

    return op


# --------------------------------------------------------------------------- components


def _shift(x: jax.Array, di: int, dj: int, fill) -> jax.Array:
    """``out[i, j] = x[i + di, j + dj]``, ``fill`` outside the grid (any offset size)."""
    height, width = x.shape
    pi, pj = abs(di), abs(dj)
    padded = jnp.pad(x, ((pi, pi), (pj, pj)), constant_values=fill)
    return jax.lax.slice(padded, (pi + di, pj + dj), (pi + di + height, pj + dj + width))


def _neighbor_min(labels: jax.Array, mask: jax.Array, connectivity: int, big: int) -> jax.Array:
    """Minimum label over a cell and its 8 (separable 3x3) or 4 neighbours, on ``mask``."""
    if connectivity == 8:
        rows = jnp.minimum(
            labels, jnp.minimum(_shift(labels, 0, 1, big), _shift(labels, 0, -1, big))
        )
        out = jnp.minimum(rows, jnp.minimum(_shift(rows, 1, 0, big), _shift(rows, -1, 0, big)))
    else:
        out = labels
        for di, dj in _NEIGHBORS_4:
            out = jnp.minimum(out, _shift(labels, di, dj, big))
    return jnp.where(mask, out, big)


def _hook_and_jump(labels, low, mask, big: int, hook: bool) -> jax.Array:
    """One union-find-style round: hook roots to the neighbour minimum, two pointer jumps.

    ``low`` is the neighbour minimum of ``labels`` (`_class_min`). Labels are flat cell
    indices (``big`` off the mask); every step only lowers a label to the index of a cell in
    the same component, so the loop ends at the component minimum. Hooking (a scatter-min into
    the roots) cuts the round count on large maps (Berlin_1_256: 57 -> 5) but costs more than
    it saves on small ones (`HOOK_MIN_CELLS`).
    """
    table = jnp.append(labels.ravel(), big)
    if hook:
        hooked = _segment_op("min", big)(low.ravel(), jnp.where(mask, labels, big).ravel())
        hooked = jnp.append(hooked, big)
        table = jnp.minimum(table, hooked)
    new = jnp.minimum(low, _take(table, labels))
    new = _take(table, new)
    return _take(jnp.append(new.ravel(), big), new)


def _class_min(labels, masks, connectivity: int, big: int) -> jax.Array:
    """Neighbour minimum of ``labels`` within each of the disjoint ``masks``; ``big`` off them."""
    low = jnp.full(labels.shape, big, labels.dtype)
    for mask in masks:
        own = _neighbor_min(jnp.where(mask, labels, big), mask, connectivity, big)
        low = own if len(masks) == 1 else jnp.where(mask, own, low)
    return low


@functools.cache
def _settle(connectivity: int, big: int, hook: bool):
    """Rounds of `_hook_and_jump` until every label is its neighbourhood minimum.

    The loop stops when every cell already holds its neighbourhood minimum: labels are then
    constant on each component, and (being indices of the component's cells that only ever
    decrease) equal to its minimum index. That test costs one neighbour pass, not a round.
    Under `jax.vmap` the whole batch shares one loop that runs while any grid is unsettled; a
    settled grid is a fixed point of a round, so no per-grid select is needed.
    """

    def one_round(state, masks):
        labels, low = state
        new = _hook_and_jump(labels, low, functools.reduce(jnp.logical_or, masks), big, hook)
        return new, _class_min(new, masks, connectivity, big)

    def unsettled(state):
        labels, low = state
        return jnp.any(low != labels)

    @jax.custom_batching.custom_vmap
    def settle(labels, masks):
        start = (labels, _class_min(labels, masks, connectivity, big))
        return jax.lax.while_loop(unsettled, lambda state: one_round(state, masks), start)[0]

    @settle.def_vmap
    def rule(axis_size, in_batched, labels, masks):
        labels = _batch_axis(labels, in_batched[0], axis_size)
        masks = tuple(
            _batch_axis(m, b, axis_size) for m, b in zip(masks, in_batched[1], strict=True)
        )
        batched_round = jax.vmap(one_round)
        start = (labels, jax.vmap(lambda x, m: _class_min(x, m, connectivity, big))(labels, masks))
        out = jax.lax.while_loop(unsettled, lambda state: batched_round(state, masks), start)
        return out[0], True

    return settle


def _root_labels(masks: tuple[jax.Array, ...], connectivity: int) -> jax.Array:
    """Each masked cell's component minimum flat index; H*W off the masks.

    ``masks`` are disjoint classes labelled together: components never cross classes, and
    the classes share one loop and its pointer jumps (half the gathers of two calls).
    """
    height, width = masks[0].shape
    big = height * width
    dtype = jnp.int16 if big < 2**15 - 1 else jnp.int32  # less memory traffic on small maps
    any_mask = functools.reduce(jnp.logical_or, masks)
    init = jnp.where(any_mask, jnp.arange(big, dtype=dtype).reshape(height, width), big)
    return _settle(connectivity, big, big >= HOOK_MIN_CELLS)(init, masks)


def _cumsum(x: jax.Array, block: int = 32) -> jax.Array:
    """Inclusive cumulative sum of a 1-D int array: a triangular matmul within blocks of
    ``block`` entries, then `jnp.cumsum` over the block totals.

    XLA:CPU lowers `jnp.cumsum` to a reduce-window that measured 2.5x slower on batches of
    900-cell maps. Exact: float32 sums of 0/1 entries within a block are small integers.
    """
    n = x.shape[0]
    rows = -(-n // block)
    blocks = jnp.pad(x, (0, rows * block - n)).reshape(rows, block).astype(jnp.float32)
    within = (blocks @ jnp.asarray(np.triu(np.ones((block, block), np.float32)))).astype(x.dtype)
    before = jnp.cumsum(within[:, -1]) - within[:, -1]
    return (within + before[:, None]).reshape(-1)[:n]


def _check_connectivity(connectivity) -> None:
    if connectivity not in (4, 8):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity!r}")


def _ranked(masks: tuple[jax.Array, ...], roots: jax.Array):
    """Root labels renumbered 0..n-1 per mask, in raster order of each component's first cell.

    One cumulative sum per mask, then one lookup shared by all masks (a cell's root lies in
    its own mask).
    """
    flat_index = jnp.arange(roots.size, dtype=jnp.int32).reshape(roots.shape)
    is_root = roots == flat_index
    table = jnp.full(roots.size + 1, -1, jnp.int32)  # last entry: off every mask
    counts = []
    for mask in masks:
        own_root = (mask & is_root).ravel()
        rank = _cumsum(own_root.astype(jnp.int32)) - 1
        table = table.at[:-1].set(jnp.where(mask.ravel(), rank, table[:-1]))
        counts.append(jnp.sum(own_root, dtype=jnp.int32))
    labels = _take(table, roots)
    return tuple(
        (jnp.where(mask, labels, -1), count) for mask, count in zip(masks, counts, strict=True)
    )


def label_disjoint(masks, connectivity: int = 8) -> tuple[tuple[jax.Array, jax.Array], ...]:
    """`label_components` of several disjoint boolean grids at the cost of about one.

    Args:
      masks: sequence of (H, W) bool grids, no cell in two of them (traced; not checked).
      connectivity: 8 or 4 (static).

    Returns:
      One ``(labels, count)`` pair per mask, as `label_components` gives it.
    """
    _check_connectivity(connectivity)
    masks = tuple(jnp.asarray(mask, dtype=bool) for mask in masks)
    return _ranked(masks, _root_labels(masks, connectivity))


def label_components(mask: jax.Array, connectivity: int = 8) -> tuple[jax.Array, jax.Array]:
    """Connected components of a boolean grid, numbered in raster order of their first cell.

    Equal to ``scipy.ndimage.label(mask, structure) - 1`` (8- or 4-connectivity).

    Args:
      mask: (H, W) bool (traced).
      connectivity: 8 or 4 (static).

    Returns:
      labels: (H, W) int32, 0..n-1 on the mask, -1 elsewhere.
      count: () int32, number n of components.
    """
    return label_disjoint((mask,), connectivity)[0]


def obstacle_labels(occupied: jax.Array) -> jax.Array:
    """8-connected obstacle components: (H, W) int32, 0..n-1 on obstacles, -1 on free cells."""
    return label_components(occupied, 8)[0]


# --------------------------------------------------------------------------- runs


def _ray_steps(obstacle: jax.Array, di: int, dj: int, rounds: int, big: int) -> jax.Array:
    """Steps from each cell along (di, dj) to the first obstacle cell (0 on obstacles).

    Min-plus doubling: after ``rounds`` rounds the count is exact below ``2**rounds`` and
    ``big`` beyond (or when the ray leaves the grid first).
    """
    dtype = jnp.uint8 if 2 * big <= 255 else jnp.int32  # 4x less memory traffic when small
    steps = jnp.where(obstacle, 0, big).astype(dtype)
    for r in range(rounds):
        s = 2**r
        steps = jnp.minimum(steps, _shift(steps, s * di, s * dj, big) + s)
    return jnp.minimum(steps, big)


def _runs(occupied: jax.Array, rounds: int, big: int) -> _Runs:
    """Steps to the obstacles on both sides of every cell, for the four orientations."""
    back = tuple(_ray_steps(occupied, -di, -dj, rounds, big) for di, dj in STEPS_IJ)
    fwd = tuple(_ray_steps(occupied, di, dj, rounds, big) for di, dj in STEPS_IJ)
    return _Runs(back, fwd)


def _doubling_rounds(config: GapConfig, shape: tuple[int, int]) -> int:
    """Rounds after which every run that can matter is measured exactly.

    A side >= cap makes the width exceed ``max_gap`` (so the run is no gap whatever its exact
    length) and a perpendicular depth >= cap passes the depth test for any width <= max_gap.
    """
    cap = max(
        math.floor(config.max_gap_cells), math.ceil(config.depth_factor * config.max_gap_cells)
    )
    needed = max(1, math.ceil(math.log2(cap + 2)))
    return min(needed, max(1, math.ceil(math.log2(max(shape) + 2))))


def _end_cells(steps: jax.Array, k, sign: int, ij: tuple[jax.Array, jax.Array], width: int):
    """Flat index of the end obstacle ``steps`` cells from ``ij`` along ``sign`` x step k."""
    step_i = jnp.asarray([d[0] for d in STEPS_IJ], dtype=jnp.int32)[k]
    step_j = jnp.asarray([d[1] for d in STEPS_IJ], dtype=jnp.int32)[k]
    steps = steps.astype(jnp.int32)
    return (ij[0] + sign * steps * step_i) * width + ij[1] + sign * steps * step_j


# --------------------------------------------------------------------------- gap cells


def _orientation_ok(runs: _Runs, k: int, grid, labels_flat, config: GapConfig, big: int, dtype):
    """Width [cells] along orientation k and whether it makes each cell a gap cell."""
    back, fwd = runs.back[k], runs.fwd[k]
    closed = (back < big) & (fwd < big)
    width = (back.astype(jnp.int32) + fwd - 1).astype(dtype) * STEP_LENGTHS[k]
    ok = closed & ~grid & (width >= config.min_passable_cells) & (width <= config.max_gap_cells)
    if config.reading == "literal":  # the two end obstacles are different components
        height, grid_width = grid.shape
        ij = jnp.meshgrid(jnp.arange(height), jnp.arange(grid_width), indexing="ij")
        back_end = _end_cells(jnp.where(closed, back, 0), k, -1, ij, grid_width)
        fwd_end = _end_cells(jnp.where(closed, fwd, 0), k, 1, ij, grid_width)
        ends = (back_end, fwd_end)
        return width, ok & (_take(labels_flat, ends[0]) != _take(labels_flat, ends[1]))
    perp = (k + 2) % 4  # "passage": free depth >= depth_factor x width on both sides
    depth_steps = jnp.minimum(runs.back[perp], runs.fwd[perp])
    depth = (depth_steps.astype(jnp.int32) - 1).astype(dtype) * STEP_LENGTHS[perp]
    deep = (depth_steps >= big) | (depth >= jnp.asarray(config.depth_factor, dtype) * width)
    return width, ok & deep


def _gap_cells(runs: _Runs, grid, labels_flat, config: GapConfig, big: int, dtype):
    """Narrowest qualifying orientation (ties: lowest k; -1 where none) and its width."""
    best_width = jnp.full(grid.shape, jnp.inf, dtype)
    best_k = jnp.full(grid.shape, -1, jnp.int32)
    for k in range(4):
        width, ok = _orientation_ok(runs, k, grid, labels_flat, config, big, dtype)
        better = ok & (width < best_width)
        best_width = jnp.where(better, width, best_width)
        best_k = jnp.where(better, k, best_k)
    return best_k, jnp.where(best_k >= 0, best_width, 0).astype(dtype)


# --------------------------------------------------------------------------- regions


class _Regions(NamedTuple):
    label: jax.Array
    center_ij: jax.Array
    width: jax.Array
    cells: jax.Array
    rep: jax.Array  # (K,) flat index of the narrowest cell (lowest index on ties)
    valid: jax.Array
    count: jax.Array


def _region_stats(components, gap_mask: jax.Array, gap_width: jax.Array, k_max: int, dtype):
    """Per-region centroid, minimum width, size and narrowest cell (a `_Regions`).

    ``components`` is the ``(labels, count)`` pair of `label_components` of ``gap_mask``.
    """
    labels, count = components
    seg = jnp.where((labels >= 0) & (labels < k_max), labels, k_max).ravel()  # k_max: none
    height, width = gap_mask.shape
    ii, jj = jnp.meshgrid(jnp.arange(height), jnp.arange(width), indexing="ij")
    # the narrowest type no moment sum can overflow (int16 halves the scatter traffic)
    bound = max(height, width) * gap_mask.size
    moment_type = jnp.int16 if bound < 2**15 else jnp.int32 if bound < 2**31 else dtype
    moments = jnp.stack([jnp.ones(gap_mask.size, int), ii.ravel(), jj.ravel()], axis=-1)
    sums = _segment_op("sum", k_max)(moments.astype(moment_type), seg).astype(dtype)
    cells = sums[:, 0].astype(jnp.int32)
    valid = jnp.arange(k_max) < count
    center = jnp.where(valid[:, None], sums[:, 1:] / jnp.maximum(sums[:, :1], 1), 0)
    min_width = _segment_op("min", k_max)(gap_width.ravel(), seg)
    flat = jnp.arange(gap_mask.size, dtype=jnp.int32)
    at_min = gap_width.ravel() == _take(jnp.append(min_width, jnp.inf), seg)
    rep = _segment_op("min", k_max)(jnp.where(at_min, flat, gap_mask.size), seg)
    region_label = jnp.where(seg < k_max, seg, -1).reshape(gap_mask.shape).astype(jnp.int32)
    width_out = jnp.where(valid, min_width, 0).astype(dtype)
    return _Regions(region_label, center.astype(dtype), width_out, cells, rep, valid, count)


def _region_geometry(regions: _Regions, orientation, runs: _Runs, labels_flat, pad: int, dtype):
    """Orientation unit vectors (K, 2) and end obstacle labels (K, 2) at each narrowest cell."""
    height, width = orientation.shape
    rep = jnp.where(regions.valid, regions.rep, 0)
    k = jnp.maximum(_take(orientation.ravel(), rep), 0)
    steps = np.asarray([(dj, di) for di, dj in STEPS_IJ], dtype=np.float64)
    unit = jnp.asarray(steps / np.linalg.norm(steps, axis=1, keepdims=True), dtype=dtype)[k]
    ij = (rep // width + pad, rep % width + pad)  # in the (bordered) grid the runs measured
    ext_width = width + 2 * pad
    ext_rep = ij[0] * ext_width + ij[1]
    ends = []
    for sign, side in ((-1, runs.back), (1, runs.fwd)):
        # K lookups per orientation, then pick k: no (4, H, W) stack of the run planes
        per_k = [_take(plane.ravel(), ext_rep).astype(jnp.int32) for plane in side]
        at_rep = jnp.select([k == o for o in range(3)], per_k[:3], per_k[3])
        ends.append(_take(labels_flat, _end_cells(at_rep, k, sign, ij, ext_width)))
    valid = regions.valid[:, None]
    obstacles = jnp.where(valid, jnp.stack(ends, axis=-1), -1).astype(jnp.int32)
    return jnp.where(valid, unit, 0), obstacles


# --------------------------------------------------------------------------- public


def _check_grid(occupied) -> jax.Array:
    occupied = jnp.asarray(occupied)
    if occupied.ndim != 2 or occupied.size == 0:
        raise ValueError(
            f"gap_map expects one non-empty (H, W) grid, got shape {occupied.shape}; "
            "use jax.vmap for batches"
        )
    return occupied.astype(bool)


def _extended_grid(occupied: jax.Array, border: str) -> jax.Array:
    """The grid the runs are measured on (with a virtual border ring)."""
    return occupied if border == "open" else jnp.pad(occupied, 1, constant_values=True)


def _extended_labels(labels: jax.Array, border: str) -> jax.Array:
    """Flat obstacle label table of `_extended_grid` (the ring has `BORDER_LABEL`)."""
    if border == "open":
        return labels.ravel()
    return jnp.pad(labels, 1, constant_values=BORDER_LABEL).ravel()


def _crop(x: jax.Array, border: str) -> jax.Array:
    return x if border == "open" else x[..., 1:-1, 1:-1]


@functools.partial(jax.jit, static_argnames="config")
def gap_map(occupied: jax.Array, config: GapConfig) -> GapMap:
    """Gap cells, obstacle labels and gap regions of one grid (Sec 2.1, Fig 1b).

    Args:
      occupied: (H, W) bool, True = obstacle (traced; batch with `jax.vmap`).
      config: `GapConfig` (static).

    Returns:
      `GapMap`. Not differentiable (a geometric query on a boolean map).
    """
    occupied = _check_grid(occupied)
    dtype = jnp.result_type(float)
    grid = _extended_grid(occupied, config.border)
    rounds = _doubling_rounds(config, grid.shape)
    big = 2**rounds  # step counts saturate here: ">= big" means far or no obstacle
    runs = _runs(grid, rounds, big)
    if config.reading == "literal":  # gap cells need the obstacle labels first
        labels = obstacle_labels(occupied)
        labels_flat = _extended_labels(labels, config.border)
        orientation, gap_width = _gap_cells(runs, grid, labels_flat, config, big, dtype)
        orientation, gap_width = _crop(orientation, config.border), _crop(gap_width, config.border)
        gap_mask = orientation >= 0
        components = label_components(gap_mask, 8)
    else:  # obstacles and gap cells are disjoint: label both in one loop
        orientation, gap_width = _gap_cells(runs, grid, None, config, big, dtype)
        orientation, gap_width = _crop(orientation, config.border), _crop(gap_width, config.border)
        gap_mask = orientation >= 0
        (labels, _), components = label_disjoint((occupied, gap_mask), 8)
        labels_flat = _extended_labels(labels, config.border)
    regions = _region_stats(components, gap_mask, gap_width, config.max_regions, dtype)
    pad = 0 if config.border == "open" else 1
    unit, obstacles = _region_geometry(regions, orientation, runs, labels_flat, pad, dtype)
    overflow = regions.count > config.max_regions
    return GapMap(
        gap_mask=gap_mask,
        gap_width=gap_width,
        gap_orientation=orientation,
        obstacle_label=labels,
        region_label=regions.label,
        region_center_ij=regions.center_ij,
        region_width=regions.width,
        region_orientation=unit,
        region_cells=regions.cells,
        region_obstacles=obstacles,
        region_valid=regions.valid,
        region_count=regions.count,
        overflow=overflow,
        status=jnp.where(overflow, STATUS_OVERFLOW, STATUS_OK).astype(jnp.int32),
    )


def regions_to_records(result: GapMap) -> list[dict]:
    """Valid regions of one (unbatched) `GapMap` as JSON-ready dicts (eager Python).

    Each dict: ``center`` [x, y] (cells, x = column), ``width`` (cells), ``cells`` (count),
    ``orientation`` [dx, dy] (unit, across the gap), ``obstacles`` [a, b] (labels) and
    ``label`` (the region's index in ``region_label``).
    """
    valid = np.asarray(result.region_valid)
    if valid.ndim != 1:
        raise ValueError(f"regions_to_records expects one GapMap, got region_valid {valid.shape}")
    center = np.asarray(result.region_center_ij, dtype=float)
    width = np.asarray(result.region_width, dtype=float)
    orient = np.asarray(result.region_orientation, dtype=float)
    cells = np.asarray(result.region_cells)
    obstacles = np.asarray(result.region_obstacles)
    return [
        {
            "label": int(k),
            "center": [float(center[k, 1]), float(center[k, 0])],
            "width": float(width[k]),
            "cells": int(cells[k]),
            "orientation": [float(orient[k, 0]), float(orient[k, 1])],
            "obstacles": [int(obstacles[k, 0]), int(obstacles[k, 1])],
        }
        for k in np.flatnonzero(valid)
    ]
