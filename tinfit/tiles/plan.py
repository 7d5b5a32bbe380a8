"""The tiles of a raster: tile (i, j) of tile size S covers rows i·S … min((i+1)·S, H−1) and
columns j·S … min((j+1)·S, W−1), both ends included (DESIGN §5), so neighbours share one row or
column of samples: as a half-open ``Window``, rows i·S up to min((i+1)·S, H−1) + 1."""

from __future__ import annotations

from dataclasses import dataclass

from tinfit.errors import TinfitError
from tinfit.io.window import Window


@dataclass(frozen=True)
class Tile:
    row: int
    col: int
    window: Window  # its samples in the raster (half-open; one row/column shared with each neighbour)


def plan(height: int, width: int, size: int) -> list[Tile]:
    """The tiles of an H×W raster, row-major; each at least 2×2 samples."""
    if not isinstance(size, int) or size < 2:
        raise TinfitError(f"tile_size: expected an integer of at least 2, got {size!r}")
    if height < 2 or width < 2:
        raise TinfitError(f"expected a raster of at least 2×2 samples, got {height}×{width}")
    n_rows, n_cols = -(-(height - 1) // size), -(-(width - 1) // size)
    return [
        Tile(i, j, Window(i * size, min((i + 1) * size + 1, height), j * size, min((j + 1) * size + 1, width)))
        for i in range(n_rows)
        for j in range(n_cols)
    ]


def tile_name(tile: Tile, fmt: str) -> str:
    return f"tile_r{tile.row:04d}_c{tile.col:04d}.{fmt}"
