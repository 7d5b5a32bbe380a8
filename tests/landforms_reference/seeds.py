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
(Python integers; int64 orientation tests, coordinates below 2^30):

- inside the diametral circle of a→b:  (2q − a − b)² < (b − a)²;
- the foot's lattice index: k = round(g · (q − a)·(b − a) / |b − a|²), rounding half up.

Guarantees for the core: every segment has non-zero length; no two segments cross or overlap
except at a shared end point (where two cross properly or overlap, the shorter is dropped and
counted); no seed lies in the interior of a segment (a seed exactly on one, say an end point of
another that touches it, projects onto itself and splits it). One pass, as written: the split
points P are not projected again.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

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


def _segments(features) -> tuple[np.ndarray, np.ndarray]:
    """(S, 4) int64 (ax, ay, bx, by) with a before b in (row, column) order, and each one's kind."""
    parts, kinds = [], []
    for kind, name in ((RIDGE, "ridges"), (VALLEY, "valleys")):
        for i, line in enumerate(getattr(features, name)):
            p = _points(line, f"{name}[{i}]")
            if len(p) < 2:
                raise TinfitError(f"features.{name}[{i}]: a polyline needs at least 2 vertices, got {len(p)}")
            s = np.hstack([p[:-1], p[1:]])
            s = s[(s[:, 0] != s[:, 2]) | (s[:, 1] != s[:, 3])]  # a repeated vertex is no segment
            parts.append(s)
            kinds.append(np.full(len(s), kind))
    if not parts:
        return np.zeros((0, 4), dtype=np.int64), np.zeros(0, dtype=np.int64)
    s, k = np.vstack(parts), np.concatenate(kinds)
    swap = (s[:, 3] < s[:, 1]) | ((s[:, 3] == s[:, 1]) & (s[:, 2] < s[:, 0]))
    s[swap] = s[swap][:, [2, 3, 0, 1]]
    # The same segment twice (as ridge and valley, say) is one segment: the first one stays.
    _, first = np.unique(s, axis=0, return_index=True)
    first = np.sort(first)
    return s[first], k[first]


def _orient(ax, ay, bx, by, cx, cy):
    """Twice the signed area of (a, b, c); exact in int64 for coordinates below 2^30."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def _conflicts(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j) of segments that cross properly or overlap along a stretch."""
    n = len(s)
    if n < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    x0, x1 = np.minimum(s[:, 0], s[:, 2]), np.maximum(s[:, 0], s[:, 2])
    y0, y1 = np.minimum(s[:, 1], s[:, 3]), np.maximum(s[:, 1], s[:, 3])
    order = np.argsort(x0, kind="stable")
    sx0 = x0[order]
    # Sweep in x: segment order[i] may meet order[i+1 .. stop[i]-1] only.
    stop = np.searchsorted(sx0, x1[order], side="right")
    count = np.maximum(stop - np.arange(n) - 1, 0)
    i = np.repeat(np.arange(n), count)
    j = i + 1 + (np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count))
    i, j = order[i], order[j]
    m = (y0[i] <= y1[j]) & (y0[j] <= y1[i])
    i, j = i[m], j[m]
    a, b = s[i], s[j]
    o1 = _orient(a[:, 0], a[:, 1], a[:, 2], a[:, 3], b[:, 0], b[:, 1])
    o2 = _orient(a[:, 0], a[:, 1], a[:, 2], a[:, 3], b[:, 2], b[:, 3])
    o3 = _orient(b[:, 0], b[:, 1], b[:, 2], b[:, 3], a[:, 0], a[:, 1])
    o4 = _orient(b[:, 0], b[:, 1], b[:, 2], b[:, 3], a[:, 2], a[:, 3])
    proper = (np.sign(o1) * np.sign(o2) < 0) & (np.sign(o3) * np.sign(o4) < 0)
    # Collinear: positions along a's direction; overlapping intervals of positive length.
    dx, dy = a[:, 2] - a[:, 0], a[:, 3] - a[:, 1]
    t1 = (b[:, 0] - a[:, 0]) * dx + (b[:, 1] - a[:, 1]) * dy
    t2 = (b[:, 2] - a[:, 0]) * dx + (b[:, 3] - a[:, 1]) * dy
    lo, hi = np.maximum(np.minimum(t1, t2), 0), np.minimum(np.maximum(t1, t2), dx * dx + dy * dy)
    overlap = (o1 == 0) & (o2 == 0) & (hi > lo)
    m = proper | overlap
    return i[m], j[m]


def _resolve(s: np.ndarray, kinds: np.ndarray) -> np.ndarray:
    """Keeps, longest first (then ridges before valleys, then by position), every segment that
    meets no kept one; returns the mask of kept segments."""
    i, j = _conflicts(s)
    keep = np.ones(len(s), bool)
    if i.size == 0:
        return keep
    length2 = (s[:, 2] - s[:, 0]) ** 2 + (s[:, 3] - s[:, 1]) ** 2
    rank = np.empty(len(s), np.int64)
    rank[np.lexsort((s[:, 2], s[:, 3], s[:, 0], s[:, 1], kinds, -length2))] = np.arange(len(s))
    partners: dict[int, list[int]] = {}
    for u, v in zip(i.tolist(), j.tolist()):
        partners.setdefault(u, []).append(v)
        partners.setdefault(v, []).append(u)
    for u in sorted(partners, key=lambda u: rank[u]):
        if keep[u] and any(keep[v] and rank[v] < rank[u] for v in partners[u]):
            keep[u] = False
    return keep


def section44(features: Features) -> Seeding:
    """Seeds L ∪ E ∪ P and the segments between them (see the module docstring)."""
    from math import gcd

    from scipy.spatial import cKDTree

    extrema = np.vstack([_points(features.peaks, "peaks"), _points(features.pits, "pits")])
    s, kinds = _segments(features)
    coords = np.vstack([extrema, s[:, :2], s[:, 2:]])
    if coords.size and (coords.min() < 0 or coords.max() >= 2**30):
        raise TinfitError("features: sample coordinates must lie in 0 … 2^30 − 1")
    keep = _resolve(s, kinds)
    dropped = int((~keep).sum())
    s = s[keep]

    q = np.unique(np.vstack([extrema, s[:, :2], s[:, 2:]]), axis=0)  # L ∪ E
    splits: list[list[int]] = [[] for _ in range(len(s))]
    projections = 0
    if len(s) and len(q):
        a, b = s[:, :2], s[:, 2:]
        half = np.hypot(*(b - a).T) / 2
        near = cKDTree(q.astype(np.float64)).query_ball_point((a + b) / 2.0, r=half * (1 + 1e-9) + 1e-9)
        for n, cand in enumerate(near):
            if not cand:
                continue
            ax, ay, bx, by = (int(v) for v in s[n])
            dx, dy = bx - ax, by - ay
            den = dx * dx + dy * dy
            g = gcd(abs(dx), abs(dy))
            ks = set()
            for qx, qy in q[np.asarray(cand, dtype=np.int64)].tolist():
                if (2 * qx - ax - bx) ** 2 + (2 * qy - ay - by) ** 2 < den:  # strictly inside
                    k = (2 * g * ((qx - ax) * dx + (qy - ay) * dy) + den) // (2 * den)
                    if 0 < k < g:
                        ks.add(k)
                        projections += 1
            splits[n] = sorted(ks)

    pieces = []
    for n, ks in enumerate(splits):
        (ax, ay), (bx, by) = s[n, :2], s[n, 2:]
        if not ks:
            pieces.append((ax, ay, bx, by))
            continue
        g = gcd(int(abs(bx - ax)), int(abs(by - ay)))
        sx, sy = (bx - ax) // g, (by - ay) // g
        stops = [0, *ks, g]
        pieces.extend((ax + u * sx, ay + u * sy, ax + v * sx, ay + v * sy) for u, v in zip(stops[:-1], stops[1:]))
    pieces = np.asarray(pieces, dtype=np.int64).reshape(-1, 4)

    points = np.vstack([extrema, pieces[:, :2], pieces[:, 2:]])
    if len(points) == 0:
        return Seeding(np.zeros((0, 2), np.int64), np.zeros((0, 2), np.int64), dropped=dropped, projections=0)
    order = np.lexsort((points[:, 0], points[:, 1]))
    points = points[order]
    first = np.r_[True, np.any(points[1:] != points[:-1], axis=1)]
    seeds = np.ascontiguousarray(points[first])
    key = seeds[:, 1] * (1 << 31) + seeds[:, 0]

    def index(p):
        return np.searchsorted(key, p[:, 1] * (1 << 31) + p[:, 0])

    ia, ib = index(pieces[:, :2]), index(pieces[:, 2:])
    seg = np.column_stack([np.minimum(ia, ib), np.maximum(ia, ib)])
    seg = np.unique(seg, axis=0) if len(seg) else np.zeros((0, 2), np.int64)
    return Seeding(seeds, np.ascontiguousarray(seg, dtype=np.int64), dropped=dropped, projections=projections)
