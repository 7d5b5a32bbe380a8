"""Nodata: which samples are valid (finite, and not the file's or the user's sentinel), and
stand-in heights for the others, taken from the nearest valid sample so that nothing built on
them leaves the valid data's range."""

from __future__ import annotations

import math

import numpy as np


def valid_mask(z: np.ndarray, nodata=None) -> np.ndarray:
    """Valid samples: finite, and not equal to the nodata sentinel (NaN sentinels mean NaN)."""
    valid = np.isfinite(z)
    if nodata is not None and not (isinstance(nodata, float) and math.isnan(nodata)):
        # Floats: the sentinel as the file's type stores it (beyond its range: infinity, which no
        # valid sample equals); integers: compare exactly.
        with np.errstate(over="ignore"):
            valid &= z != (z.dtype.type(nodata) if z.dtype.kind == "f" else nodata)
    return valid


def fill_nodata(z: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Each nodata sample takes the height of its nearest valid sample (ties broken the same
    way every run), so vertices over nodata stay within the valid data's range. With every
    sample valid, or none (nothing to fill from), the heights come back as they are."""
    if valid.all() or not valid.any():
        return z
    from scipy import ndimage  # (only here: most rasters have nothing to fill)

    idx = ndimage.distance_transform_edt(~valid, return_distances=False, return_indices=True)
    return np.ascontiguousarray(z[tuple(idx)])


def filled(z: np.ndarray, nodata=None) -> np.ndarray:
    """Heights as float64 with nodata replaced by the nearest valid sample's height."""
    return fill_nodata(np.asarray(z, dtype=np.float64), valid_mask(z, nodata))


def valid_range(z: np.ndarray, nodata=None) -> tuple[float, float] | None:
    """(min, max) of the valid heights, or None if there are none."""
    v = np.asarray(z)[valid_mask(z, nodata)]
    return (float(v.min()), float(v.max())) if v.size else None
