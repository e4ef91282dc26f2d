"""Settings of the global search: `AStarConfig` (static), `AStarWeights` (traced) and the
`GapGuide` (the gap map fields the gap mode reads)."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import validate as check
from gapjax.search.registry import check_support

KEY_LIMIT = 2**29  # relaxation engines: int32 cost keys stay below this (no overflow in a sum)
ROUTED_MIX = (1.3, 0.6)  # `AStarWeights.routed`: h = scale (1.3 h1 + 0.6 h2) ...
ROUTED_SCALE = 0.7  # ... with this default scale (sweeps/gap_search_study.py)


@dataclasses.dataclass(frozen=True)
class AStarConfig:
    """Static search settings (hashable; pass as a static argument).

    Attributes:
      connectivity: 8 (cardinal cost 1, diagonal sqrt 2) or 4 (cardinal moves only).
      corner_cutting: allow a diagonal move past an occupied side cell (MovingAI: False).
      mode: "classical" (f = g + h, h from the weights, no gap terms) or "gap" (Eq 4-6).
      eq6: reading of the dynamic weight of Eq 6: "literal" uses i = cells closed so far,
        "normalized" divides i by the octile start-goal distance + 1 (`dynamic_weight`).
      direction_pruning: drop the moves pointing away from a gap lying between a cell and the
        goal (Sec 2.1.2); only in "gap" mode. Can make a reachable goal unreachable.
      band: f-width [cells] of the set of cells closed per iteration; 0 closes only ties
        (A* semantics, most iterations), larger values close more cells per iteration.
        The "relax_tiled" engine visits the tiles whose key is within ``band`` of the
        smallest; "relax" does not use it.
      max_iterations: outer-iteration budget; None = 4 H W (an inadmissible gap-mode
        heuristic re-opens cells).
      path_capacity: length of the fixed path buffer; None = 4 (H + W).
      engine: the registered engine that runs the search (`gapjax.search.registry`):
        "full" (`wavefront`: the whole grid every iteration, any mode), "tiled"
        (`wavefront_tiled`: active tiles only; in gap mode without Eq 6 and without
        direction pruning), "relax" (`relax`: every cell relaxed per iteration in exact
        integer costs; either mode, without Eq 6 and direction pruning) or "relax_tiled"
        (`relax_tiled`: the same relaxation on active tiles) or "best_first" (`best_first`:
        one cell per iteration, lowest f, ties to the highest g, then the lowest raster
        index; any mode without Eq 6).
      tile: tile side [cells] of the tiled engines.
      tile_capacity: tiles visited per iteration by the tiled engines.
      local_steps: rounds per tile visit of the tiled engines (closing/relaxation rounds,
        or relaxation rounds that stop early once no visited tile changes).
      landmarks: gap-middle landmark slots of the gap mode's landmark bound (besides the four
        corner landmarks; `gapjax.search.landmarks`), 0 = no landmark planes (the weights'
        ``landmark`` term then does nothing). One distance plane per landmark and map.
      count_expanded: report `PlanResult.expanded`: the "best_first" engine's own closures,
        or a best-first A* run after any other engine's search (one closure per iteration;
        after the relaxation engines it closes only the ties f = C*). False (the default on
        the planning path) reports -1 and costs nothing.
      key_limit: exclusive bound of the relaxation engines' int32 cost keys: a path of about
        ``key_limit / 19601`` moves or more ends BUDGET_EXHAUSTED (2**16 .. 2**29; small
        values are for tests).
    """

    connectivity: int = 8
    corner_cutting: bool = False
    mode: str = "classical"
    eq6: str = "normalized"
    direction_pruning: bool = False
    band: float = 0.0
    max_iterations: int | None = None
    path_capacity: int | None = None
    engine: str = "full"
    tile: int = 8
    tile_capacity: int = 16
    local_steps: int = 8
    landmarks: int = 0
    count_expanded: bool = False
    key_limit: int = KEY_LIMIT

    def __post_init__(self):
        check.one_of(self, "connectivity", (4, 8))
        check.one_of(self, "mode", ("classical", "gap"))
        check.one_of(self, "eq6", ("literal", "normalized"))
        check.number(self, "band", low=0)
        for name in ("tile", "tile_capacity", "local_steps"):
            check.integer(self, name, low=1)
        check.integer(self, "landmarks", low=0)
        for name in ("max_iterations", "path_capacity"):
            check.integer(self, name, low=1, optional=True)
        check.integer(self, "key_limit", low=2**16)
        if self.key_limit > KEY_LIMIT:
            raise ValueError(f"AStarConfig.key_limit must be <= 2**29, got {self.key_limit}")
        check_support(self)

    def iterations_for(self, shape: tuple[int, int]) -> int:
        """The iteration budget for a grid of ``shape``."""
        return self.max_iterations or 4 * shape[0] * shape[1]

    def capacity_for(self, shape: tuple[int, int]) -> int:
        """The path buffer length for a grid of ``shape``."""
        return self.path_capacity or 4 * (shape[0] + shape[1])


def _leaves(values, dtype) -> tuple:
    """Scalar weights as arrays of ``dtype`` (default: the float dtype); concrete values go
    to the device in one transfer, not by eager conversions (each compiles a program)."""
    dtype = dtype or jnp.result_type(float)
    if any(isinstance(v, jax.core.Tracer) for v in values):
        return tuple(jnp.asarray(v, dtype=dtype) for v in values)
    return tuple(jax.device_put(tuple(np.asarray(v, dtype=dtype) for v in values)))


class AStarWeights(NamedTuple):
    """Traced heuristic coefficients (a pytree of scalar float arrays; sweeps compile once).

    The priority is ``f = g + w (1 + gap_ratio * min(r / R, ratio_cap)) tau h`` with
    ``h = h_grid * octile + h_euclid * Euclidean + h_cheb * Chebyshev`` (Eq 1-5; the grid
    metric is Manhattan when 4-connected), ``r`` the distance to the relevant gap center, ``R``
    the distance to the goal, ``w = 1 + dynamic * (w_eq6 - 1)`` (Eq 6) and the route factor
    ``tau = 1 + gap_route * (route / octile - 1)`` (``route`` from `gap_route_bound`, a lower
    bound on the cost to go, so ``tau * octile`` stays admissible for ``gap_route`` in [0, 1]).
    The gap terms (r / R, Eq 6, tau) are used in ``mode="gap"`` only.

    Attributes:
      h_grid: coefficient of the exact grid metric (octile / Manhattan); admissible when <= 1.
      h_euclid: coefficient of the Euclidean distance h1 (Eq 2).
      h_cheb: coefficient of the Chebyshev distance h2 (Eq 3).
      gap_ratio: coefficient of r / R (Eq 4-5).
      ratio_cap: upper clip of r / R (bounds the inflation of h).
      dynamic: 1 applies the dynamic weight of Eq 6, 0 disables it (w = 1).
      gap_route: 1 stretches h by the gap-route lower bound (`gap_route_bound`), 0 disables
        it (tau = 1).
      landmark: 1 raises h to the landmark bound where that is larger (``h = max(h,
        landmark * alt)``, `gapjax.search.landmarks`; admissible), 0 disables it; needs
        ``AStarConfig.landmarks > 0``.
      clearance: weight of the clearance cost (`gapjax.search.costs`): with a proximity
        plane given to `plan`, a move into a cell costs its length times ``1 + clearance *
        proximity``; >= 0. Costs only grow, so every heuristic above stays admissible
        (consistent) where it was; 0 (every preset) leaves the costs as they are.
    """

    h_grid: jax.Array
    h_euclid: jax.Array
    h_cheb: jax.Array
    gap_ratio: jax.Array
    ratio_cap: jax.Array
    dynamic: jax.Array
    gap_route: jax.Array
    landmark: jax.Array
    clearance: jax.Array

    @classmethod
    def classical(cls, dtype=None) -> AStarWeights:
        """Octile heuristic with weight 1: exact shortest paths."""
        return cls.make(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, dtype=dtype)

    @classmethod
    def paper(cls, dtype=None) -> AStarWeights:
        """The paper's Eq 1-6: h = Euclidean + Chebyshev, (1 + r/R), dynamic weight on."""
        return cls.make(0.0, 1.0, 1.0, 1.0, 1.0, 1.0, dtype=dtype)

    @classmethod
    def paper_static(cls, dtype=None) -> AStarWeights:
        """Eq 1-5 as written, without the dynamic weight of Eq 6."""
        return cls.make(0.0, 1.0, 1.0, 1.0, 1.0, 0.0, dtype=dtype)

    @classmethod
    def routed(cls, scale: float = ROUTED_SCALE, *, dtype=None) -> AStarWeights:
        """The gap planner's default: h = scale (1.3 h1 + 0.6 h2) (Eq 1-3) stretched by the
        gap route, no r / R factor and no Eq 6. ``scale`` 0.7 (h = 0.91 h1 + 0.42 h2, bound
        1.33 x the optimum) was chosen by ``sweeps/gap_search_study.py``; 1.0 is the stronger
        default before it (bound 1.9, fewer cells, longer worst cases; ``docs/decisions.md``)."""
        h_euclid, h_cheb = (round(scale * c, 6) for c in ROUTED_MIX)
        return cls.make(0.0, h_euclid, h_cheb, 0.0, 1.0, 0.0, 1.0, dtype=dtype)

    @classmethod
    def landmarked(cls, dtype=None) -> AStarWeights:
        """The gap planner's default up to `gapjax.search.defaults.LANDMARK_MAX_CELLS` cells:
        the octile distance raised to the landmark bound (gap middles and corners,
        `gapjax.search.landmarks`; with ``AStarConfig.landmarks > 0``). Admissible and
        consistent: exact lengths (chosen by ``sweeps/gap_search_study.py``)."""
        return cls.make(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, dtype=dtype)

    @classmethod
    def make(
        cls,
        h_grid,
        h_euclid,
        h_cheb,
        gap_ratio,
        ratio_cap,
        dynamic,
        gap_route=0.0,
        landmark=0.0,
        clearance=0.0,
        dtype=None,
    ):
        """Builds weights with an explicit dtype on every leaf (default: the float dtype)."""
        values = (h_grid, h_euclid, h_cheb, gap_ratio, ratio_cap, dynamic, gap_route, landmark)
        return cls(*_leaves((*values, clearance), dtype))

    def with_clearance(self, weight) -> AStarWeights:
        """These weights with ``clearance = weight`` (same dtype)."""
        return self._replace(clearance=jnp.asarray(weight, dtype=jnp.asarray(self.h_grid).dtype))

    def inflation_bound(self) -> float:
        """Eager upper bound k on L / optimal for these weights (without direction pruning).

        ``h <= (h_grid + h_euclid + h_cheb) * octile``, the gap factor is at most
        ``1 + gap_ratio * ratio_cap`` and ``tau * octile <= max(1, gap_route) * h*`` (the route
        bound is admissible); with w <= 1 a weighted A* with re-opening returns a path of at
        most ``max(1, the product)`` times the optimum.
        """
        grid = float(self.h_grid) + float(self.h_euclid) + float(self.h_cheb)
        factor = 1.0 + max(float(self.gap_ratio), 0.0) * max(float(self.ratio_cap), 0.0)
        return max(1.0, grid * factor * max(1.0, float(self.gap_route)))


class GapGuide(NamedTuple):
    """The gap map fields the guided search needs (same names as `gapjax.gaps.GapMap`).

    Attributes:
      gap_mask: (H, W) bool, True on gap cells.
      region_label: (H, W) int32, gap region index of each cell, -1 where none.
      region_center_ij: (K, 2) float, centroid of each gap region's cells (row, col) [cells]
        (kept for callers; the gap-route bound measures to the regions' bounding boxes).
      region_middle_ij: (K, 2) float, "middle point" of each gap region (the middle of a
        narrowest cross-section), (row, col) cells: Eq 4's r measures to it.
      region_valid: (K,) bool, which of the K padded region slots are real.
      gap_width: (H, W) float, each gap cell's width [cells] (gap-middle pruning), or None.
      gap_middle_offset: (H, W, 2) float, offset to each gap cell's run middle [cells]
        (gap-middle pruning), or None.
    """

    gap_mask: jax.Array
    region_label: jax.Array
    region_center_ij: jax.Array
    region_middle_ij: jax.Array
    region_valid: jax.Array
    gap_width: jax.Array | None = None
    gap_middle_offset: jax.Array | None = None

    @classmethod
    def from_gapmap(cls, gap_map) -> GapGuide:
        """Takes the fields of a `gapjax.gaps.GapMap` (or any object with them)."""
        return cls(*(getattr(gap_map, name) for name in cls._fields))
