"""Section 4.4 of the paper, on a grid: the seeds and segments of a feature-fitted TIN.

    "Let L denote the set of local extrema and E the set of endpoints of the ridge segments.
    For each element of L ∪ E falling within the smallest circumscribing circle of a ridge
    segment, construct a normal projection onto the segment. Let P denote the projection point
    set. Now, let the points in L ∪ E ∪ P seed a Delaunay triangulation."

Here L = peaks ∪ pits, the segments are the straight pieces of every ridge and valley polyline,
E the end points of the segments kept (see below). TIN vertices must be raster samples (their heights are exact samples, which
the error guarantee rests on), so a projection is snapped along the segment to the nearest
lattice point lying exactly on it, a + k·(b − a)/g with g = gcd(|dx|, |dy|); an end point adds
nothing, any other splits the segment there. Everything is decided in exact integer arithmetic
(int64 orientation tests, 128-bit products for the feet, coordinates below 2^30):

- inside the diametral circle of a→b:  (2q − a − b)² < (b − a)²;
- the foot's lattice index: k = round(g · (q − a)·(b − a) / |b − a|²), rounding half up.

Guarantees for the core: every segment has non-zero length; no two segments cross or overlap
except at a shared end point (where two cross properly or overlap, the shorter is dropped and
counted); no seed lies in the interior of a segment (a seed exactly on one, say an end point of
another that touches it, projects onto itself and splits it). One pass, as written: the split
points P are not projected again.

The lines are checked here; the rest runs in the Rust core (``tinfit_core::landforms::seeds``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from tinfit import _core
from tinfit.errors import TinfitError

if TYPE_CHECKING:
    from tinfit.landforms.extract import Features

RIDGE, VALLEY = 0, 1


class Seeding(tuple):
    """``(seeds, segments)``, with the counts of what Section 4.4 did as attributes.

    ``seeds`` (N, 2) int64 unique (column, row) samples, sorted by (row, column);
    ``segments`` (S, 2) int64 pairs of indices into ``seeds`` (smaller first, sorted).
    """

    def __new__(cls, seeds, segments, *, dropped: int, projections: int):
        self = super().__new__(cls, (seeds, segments))
        self.dropped = dropped  # segments dropped where they crossed or overlapped a longer one
        self.projections = projections  # points of L ∪ E that split a segment (|P|, with repeats)
        return self

    @property
    def seeds(self) -> np.ndarray:
        return self[0]

    @property
    def segments(self) -> np.ndarray:
        return self[1]


def _points(a, name: str) -> np.ndarray:
    a = np.asarray(a)
    if a.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if a.ndim != 2 or a.shape[1] != 2 or a.dtype.kind not in "iu":
        raise TinfitError(f"features.{name}: expected an (N, 2) array of integer (column, row) samples, got {a.dtype} {a.shape}")
    return a.astype(np.int64)


def _lines(features) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every ridge and valley polyline end to end: (N, 2) int64 vertices, (L + 1,) offsets and
    (L,) kinds, ridges first; a line that is not an (K ≥ 2, 2) array of integers is an error
    naming it."""
    parts, sizes, kinds = [], [], []
    for kind, name in ((RIDGE, "ridges"), (VALLEY, "valleys")):
        for i, line in enumerate(getattr(features, name)):
            ok = isinstance(line, np.ndarray) and line.ndim == 2 and line.shape[1] == 2 and line.dtype.kind in "iu"
            p = line if ok else _points(line, f"{name}[{i}]")
            if len(p) < 2:
                raise TinfitError(f"features.{name}[{i}]: a polyline needs at least 2 vertices, got {len(p)}")
            parts.append(p.astype(np.int64, copy=False))
            sizes.append(len(p))
            kinds.append(kind)
    if not parts:
        return np.zeros((0, 2), np.int64), np.zeros(1, np.int64), np.zeros(0, np.uint8)
    offsets = np.zeros(len(sizes) + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    return np.concatenate(parts), offsets, np.asarray(kinds, dtype=np.uint8)


def section44(features: Features) -> Seeding:
    """Seeds L ∪ E ∪ P and the segments between them (see the module docstring)."""
    extrema = np.vstack([_points(features.peaks, "peaks"), _points(features.pits, "pits")])
    vertices, offsets, kinds = _lines(features)
    out = _core.section44(np.ascontiguousarray(extrema), np.ascontiguousarray(vertices), offsets, kinds)
    return Seeding(out["seeds"], out["segments"], dropped=int(out["dropped"]), projections=int(out["projections"]))
