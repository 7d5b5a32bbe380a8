"""The one heights contract of ``fit`` and ``features``: a 2-D array of numbers or a ``Raster``,
normalised before anything uses it (dtype, contiguity, shape)."""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
from numpy.typing import ArrayLike

from tinfit.errors import TinfitError
from tinfit.io.raster import Raster
from tinfit.io.transform import Transform

# What ``fit`` and ``features`` take as heights, and as a georeference.
HeightsLike: TypeAlias = "ArrayLike | Raster"
TransformLike: TypeAlias = "Transform | tuple[float, ...] | list[float]"


def unwrap(heights: HeightsLike, nodata: float | None) -> tuple[np.ndarray, float | None, Transform | None, tuple[int, int], int | None]:
    """The input of ``fit`` (and of ``tinfit.features``) taken apart: (heights array, nodata,
    the raster's georeference or None, its window offset (row0, col0), the whole raster's
    height or None). A ``Raster`` gives its own nodata unless one is passed."""
    if isinstance(heights, Raster):
        full_height = (heights.shape_full or heights.shape)[0]
        return as_heights(heights.z), heights.nodata if nodata is None else nodata, heights.transform, heights.offset, full_height
    return as_heights(heights), nodata, None, (0, 0), None


def as_heights(heights: ArrayLike) -> np.ndarray:
    try:
        z = np.asarray(heights)
    except Exception as exc:
        raise TinfitError(f"heights: expected a 2-D array of numbers ({exc})") from None
    if z.dtype == object or z.dtype.kind not in "iufb":
        raise TinfitError(f"heights: expected a 2-D array of numbers, got dtype {z.dtype}")
    if z.ndim != 2:
        raise TinfitError(f"heights: expected a 2-D array, got shape {z.shape}")
    if z.shape[0] < 2 or z.shape[1] < 2:
        raise TinfitError(f"heights: expected a raster of at least 2×2 samples, got {z.shape[0]}×{z.shape[1]}")
    # Integers of up to 16 bits are exact in float32 (half the memory); wider ones in float64.
    if z.dtype.kind in "iub":
        wide = z.dtype.itemsize > 2
        z = z.astype(np.float64 if wide else np.float32)
    elif z.dtype == np.float16:
        z = z.astype(np.float32)
    return np.ascontiguousarray(z)
