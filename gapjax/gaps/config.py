"""Static settings of the gap map (Sec 2.1): widths, the reading of "adjacent obstacles"."""

from __future__ import annotations

import dataclasses

from gapjax.core import validate as check

READINGS = ("literal", "passage")
BORDERS = ("open", "obstacle")


@dataclasses.dataclass(frozen=True)
class GapConfig:
    """Static gap-map settings (hashable; pass as a static argument).

    Attributes:
      max_gap_cells: widest gap [cells] (paper: 1/6 of the map size).
      min_passable_cells: narrowest gap [cells] (paper: 1.5 x robot width).
      reading: which two run ends count as "adjacent obstacles": ``"passage"`` (default:
        along the perpendicular line the free space continues on both sides for at least
        ``depth_factor`` x the run's width, so doors and corridors in one wall count) or
        ``"literal"`` (the paper's words: the ends lie on different 8-connected obstacles).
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
            check.number(self, name, low=0)
        if self.min_passable_cells > self.max_gap_cells:
            raise ValueError(
                f"GapConfig needs min_passable_cells <= max_gap_cells, got "
                f"{self.min_passable_cells} > {self.max_gap_cells}"
            )
        check.one_of(self, "reading", READINGS)
        check.one_of(self, "border", BORDERS)
        check.integer(self, "max_regions", low=1)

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
