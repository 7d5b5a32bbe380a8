"""Peaks (and, on the negated surface, pits): the prominent local maxima of the filtered surface,
returned at a sample of the original raster.

1. Candidates are the roots of the steepest-ascent forest (local maxima under a strict order, so
   a plateau yields one) whose prominence reaches the threshold and exceeds 0.
2. A maximum on the edge of the data (the raster's border, or next to nodata) is where the data
   stops, not a summit: it is dropped (it still counts as higher ground for the others' prominence).
3. Separation: by decreasing prominence, a candidate closer than ``separation`` samples to a kept
   one is dropped.
4. The filter moves and flattens summits, so each one is put back on the highest original sample
   of its own ascending basin within ``snap`` samples (ties: the smallest (row, column)); a known
   apex is returned exactly.
"""

from __future__ import annotations

import numpy as np

from . import flow


def interior(valid: np.ndarray) -> np.ndarray:
    """Valid samples whose 8 neighbours all exist and are valid."""
    from scipy import ndimage

    return ndimage.minimum_filter(valid, size=3, mode="constant", cval=False)


def select(z, valid, root, summits: flow.Summits, *, prominence: float, separation: float, snap: int):
    """(K, 2) int64 (column, row) of the peaks, their original heights and their prominences,
    ordered by decreasing prominence, then (row, column)."""
    from scipy.spatial import cKDTree

    h, w = z.shape
    peaks, prom = summits.roots, summits.prominence
    inner = interior(valid).ravel()
    keep = (prom >= prominence) & (prom > 0) & inner[peaks]
    peaks, prom = peaks[keep], prom[keep]
    order = np.lexsort((peaks, -prom))  # prominence down, then flat index (row, column) up
    peaks, prom = peaks[order], prom[order]

    if separation > 0 and peaks.size > 1:
        xy = np.column_stack([peaks % w, peaks // w]).astype(np.float64)
        # "closer than separation": the ball is closed, so shrink it by a hair (integer distances).
        near = cKDTree(xy).query_ball_point(xy, r=separation * (1 - 1e-12))
        dropped = np.zeros(peaks.size, bool)
        for i in range(peaks.size):
            if not dropped[i]:
                for j in near[i]:
                    if j > i:
                        dropped[j] = True
        peaks, prom = peaks[~dropped], prom[~dropped]

    zl = z.ravel()
    out = np.empty((peaks.size, 2), dtype=np.int64)
    for k, p in enumerate(peaks.tolist()):
        r, c = divmod(p, w)
        r0, r1, c0, c1 = max(r - snap, 0), min(r + snap + 1, h), max(c - snap, 0), min(c + snap + 1, w)
        win = np.arange(r0, r1)[:, None] * w + np.arange(c0, c1)[None, :]
        win = win.ravel()
        win = win[(root[win] == p) & inner[win]]
        # Highest original sample; np.argmax takes the first, i.e. the smallest (row, column).
        best = int(win[np.argmax(zl[win])])
        out[k] = (best % w, best // w)
    # Two summits may land on one sample: the more prominent keeps it.
    _, first = np.unique(out[:, 1] * w + out[:, 0], return_index=True)
    first = np.sort(first)
    out, prom = out[first], prom[first]
    return out, zl[out[:, 1] * w + out[:, 0]].astype(np.float64), prom
