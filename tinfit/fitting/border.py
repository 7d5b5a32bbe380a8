"""The border rule of a seam-compatible fit (``fit(fixed_border=True)``): the vertices of each of
the raster's four borders are chosen from that border's samples and the tolerance alone (a 1-D
simplification of its profile), or, given a halo, from a band of ``BORDER_BAND`` samples on both
sides of it as well — so two neighbours, which share the border and read the same band, choose
the same vertices."""

from __future__ import annotations

import numpy as np

from tinfit import _core
from tinfit.errors import TinfitError

# Samples on each side of a tile border that the border rule reads, given a halo (see fit()).
BORDER_BAND = _core.BORDER_BAND


def _borders(z: np.ndarray, valid: np.ndarray):
    """The four borders as (heights, valid, grid (x, y) of each sample), each in its canonical
    direction: rows west→east, columns north→south."""
    h, w = z.shape
    cols, rows = np.arange(w), np.arange(h)
    yield z[0], valid[0], np.column_stack([cols, np.zeros(w, int)])
    yield z[h - 1], valid[h - 1], np.column_stack([cols, np.full(w, h - 1)])
    yield z[:, 0], valid[:, 0], np.column_stack([np.zeros(h, int), rows])
    yield z[:, w - 1], valid[:, w - 1], np.column_stack([np.full(h, w - 1), rows])


def border_seeds(z: np.ndarray, valid: np.ndarray, tol: float, context=None) -> np.ndarray:
    """Grid vertices (x, y) on the raster's border, from each border's samples alone, or with a
    ``context`` (heights and valid mask around the raster, the raster's (row, column) in them)
    from a band of ``BORDER_BAND`` samples on both sides of each border as well."""
    seeds = []
    bands = _border_bands(z, valid, context) if context is not None else [None] * 4
    for (zb, vb, xy), band in zip(_borders(z, valid), bands):
        if band is None:
            keep = _core.simplify_profile(np.ascontiguousarray(zb, dtype=np.float64), np.ascontiguousarray(vb, dtype=np.uint8), tol)
        else:
            keep = _core.band_border(*band, tol)
        seeds.append(xy[keep])
    return np.ascontiguousarray(np.unique(np.vstack(seeds), axis=0), dtype=np.uint32)


def _border_bands(z, valid, context):
    """For each border of ``_borders``: (heights, valid, row of the border) of the band of
    ``BORDER_BAND`` samples on both sides of it (as far as the context reaches), laid out
    along the border's canonical direction; the border's own row is the raster's (its nodata
    filled as ``fill_border_nodata`` did), the others the context's, nodata masked."""
    cz, cvalid, (top, left) = context
    h, w = z.shape
    ch, cw = cz.shape
    k = BORDER_BAND

    def band(lines, at, lo, hi, transpose, profile, profile_valid):
        first, last = max(at - k, 0), min(at + k, lines - 1)
        if transpose:
            bz, bv = cz[lo:hi, first : last + 1].T, cvalid[lo:hi, first : last + 1].T
        else:
            bz, bv = cz[first : last + 1, lo:hi], cvalid[first : last + 1, lo:hi]
        bz = np.where(bv, bz, 0.0).astype(np.float64)
        bv = bv.astype(np.uint8)
        mid = at - first
        bz[mid], bv[mid] = profile, profile_valid
        return np.ascontiguousarray(bz), np.ascontiguousarray(bv), mid

    return [
        band(ch, top, left, left + w, False, z[0], valid[0]),
        band(ch, top + h - 1, left, left + w, False, z[h - 1], valid[h - 1]),
        band(cw, left, top, top + h, True, z[:, 0], valid[:, 0]),
        band(cw, left + w - 1, top, top + h, True, z[:, w - 1], valid[:, w - 1]),
    ]


def checked_halo(halo, shape):
    """``halo`` checked: four non-negative integers leaving at least 2×2 samples to fit."""
    try:
        parts = [int(v) for v in halo]
        ok = len(parts) == 4 and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in halo)
    except (TypeError, ValueError):
        ok = False
    if not ok or min(parts) < 0:
        raise TinfitError(f"halo: expected four non-negative integers (top, bottom, left, right), got {halo!r}")
    top, bottom, left, right = parts
    if shape[0] - top - bottom < 2 or shape[1] - left - right < 2:
        raise TinfitError(f"halo: {tuple(parts)} leaves less than 2×2 of the {shape[0]}×{shape[1]} samples to fit")
    return top, bottom, left, right


def fill_border_nodata(z: np.ndarray, valid: np.ndarray) -> None:
    """Refills the nodata samples of each border from the nearest valid sample along that
    border (ties to the west/north), so that neighbours, which share the border but not the
    interior, agree. A border without any valid sample keeps the 2-D fill."""
    for zb, vb, _ in _borders(z, valid):
        good = np.flatnonzero(vb)
        if good.size == 0 or good.size == vb.size:
            continue
        i = np.arange(vb.size)
        right = np.clip(np.searchsorted(good, i), 0, good.size - 1)
        left = np.clip(right - 1, 0, good.size - 1)
        nearest = np.where(np.abs(good[left] - i) <= np.abs(good[right] - i), good[left], good[right])
        zb[~vb] = zb[nearest[~vb]]  # zb is a view into z
