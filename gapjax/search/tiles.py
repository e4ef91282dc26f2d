"""Static tilings of a grid for the active-tile engines.

An (H, W) grid is cut into ``rows`` x ``cols`` tiles of ``tile`` x ``tile`` cells and padded
into larger planes: ``margin`` whole tiles around the tile grid (top, bottom, left, right;
obstacle tiles the engines may use as fillers) and one more cell all round, so that the window
of every tile with its one-cell halo lies inside the planes.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class TileLayout(NamedTuple):
    """A static tiling (Python ints; hashable).

    Attributes:
      tile: tile side [cells].
      rows, cols: tiles covering the grid.
      margin: (top, bottom, left, right) padding tiles around them.
    """

    tile: int
    rows: int
    cols: int
    margin: tuple[int, int, int, int]

    @classmethod
    def of(cls, shape: tuple[int, int], tile: int, margin=(0, 0, 0, 0)) -> TileLayout:
        """The tiling of an (H, W) grid by ``tile``-cell tiles."""
        return cls(tile, -(-shape[0] // tile), -(-shape[1] // tile), tuple(margin))

    @property
    def padded_rows(self) -> int:
        """Tile rows of the padded planes (margins included)."""
        return self.margin[0] + self.rows + self.margin[1]

    @property
    def padded_cols(self) -> int:
        """Tile columns of the padded planes (margins included)."""
        return self.margin[2] + self.cols + self.margin[3]

    @property
    def height(self) -> int:
        """Rows of the padded planes [cells]."""
        return self.padded_rows * self.tile + 2

    @property
    def width(self) -> int:
        """Columns of the padded planes [cells]."""
        return self.padded_cols * self.tile + 2

    @property
    def offset(self) -> tuple[int, int]:
        """Padded (row, col) of grid cell (0, 0)."""
        return self.margin[0] * self.tile + 1, self.margin[2] * self.tile + 1

    def pad(self, a: jax.Array, fill) -> jax.Array:
        """(H, W) -> (height, width): ``a`` at `offset`, ``fill`` around it."""
        out = jnp.full((self.height, self.width), fill, a.dtype)
        row, col = self.offset
        return out.at[row : row + a.shape[0], col : col + a.shape[1]].set(a)

    def crop(self, padded: jax.Array, shape: tuple[int, int]) -> jax.Array:
        """The (H, W) grid out of a padded plane."""
        row, col = self.offset
        return padded[row : row + shape[0], col : col + shape[1]]

    def window_origin(self, padded_tile_row, padded_tile_col):
        """Padded (row, col) of the top-left halo cell of the given padded tile(s)."""
        return padded_tile_row * self.tile, padded_tile_col * self.tile
