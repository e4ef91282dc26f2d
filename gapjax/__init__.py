"""gapjax: batched, differentiable gap-feature path planning (Wang et al. 2025) in JAX."""

from gapjax.config import RobotConfig
from gapjax.grid import Grid, cell_to_world, distance_field, inflate, make_grid, world_to_cell
from gapjax.io import MapFormatError, ScenTable, load_map, load_scen
from gapjax.scenarios import Scenario, default_scenario, paper_scenario

__all__ = [
    "Grid",
    "MapFormatError",
    "RobotConfig",
    "ScenTable",
    "Scenario",
    "cell_to_world",
    "default_scenario",
    "distance_field",
    "inflate",
    "load_map",
    "load_scen",
    "make_grid",
    "paper_scenario",
    "world_to_cell",
]

__version__ = "0.1.0"
