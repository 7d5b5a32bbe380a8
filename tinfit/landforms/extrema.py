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

The selection runs in the Rust core (``tinfit_core::landforms::extrema``).
"""

from __future__ import annotations

import numpy as np

from tinfit import _core
from tinfit.landforms import flow


def interior(valid: np.ndarray) -> np.ndarray:
    """Valid samples whose 8 neighbours all exist and are valid."""
    valid = np.ascontiguousarray(valid, dtype=bool)
    return _core.landform_interior(valid).reshape(valid.shape)


def select(z, valid, root, summits: flow.Summits, *, prominence: float, separation: float, snap: int):
    """(K, 2) int64 (column, row) of the peaks, their original heights and their prominences,
    ordered by decreasing prominence, then (row, column). "Closer than ``separation``": a
    squared distance of at most (separation·(1 − 1e-12))² (the closed ball, shrunk by a hair)."""
    return _core.landform_select(
        np.ascontiguousarray(z, dtype=np.float64),
        np.ascontiguousarray(valid, dtype=bool),
        np.ascontiguousarray(root, dtype=np.int64).ravel(),
        np.ascontiguousarray(summits.roots, dtype=np.int64),
        np.ascontiguousarray(summits.prominence, dtype=np.float64),
        min_prominence=float(prominence),
        separation=float(separation),
        snap=int(snap),
    )
