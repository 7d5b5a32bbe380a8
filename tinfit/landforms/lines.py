"""Ridge lines (and, on the negated surface, valley lines) as polylines of grid samples.

1. Ridge edges: edges of the (breached) steepest-ascent forest where climbing paths have merged
   (accumulation at least ``min_accumulation``) on ground standing above its surroundings
   (ridge-ness at least the threshold, at both ends).
2. Their samples are thinned to one-sample-wide curves (``skeleton.thin``): the forest is one
   sample wide, but beside a rounded or diagonal crest, and at the foot of a cliff, several
   climbing paths run side by side, and thinning merges them into the middle line.
3. The curves are cut into chains at junctions and summits (``skeleton.trace``); spurs and
   pieces shorter than ``min_length`` are pruned, shortest first, a junction left with two
   chains joining them (``prune``).
4. Douglas–Peucker within ``segment_tol`` samples keeps a subset of each chain's samples.

All of it runs in the Rust core (``tinfit_core::landforms::lines`` and ``::skeleton``); these
are its entry points, in flat int64 indices.
"""

from __future__ import annotations

import numpy as np

from tinfit import _core


def _flat(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int64).ravel()


def network(parent, eligible, ridge, acc, *, threshold: float, min_accumulation: float):
    """Children whose edge to their parent is a ridge edge (flat indices)."""
    return _core.landform_network(
        _flat(parent),
        np.ascontiguousarray(eligible, dtype=bool),
        np.ascontiguousarray(ridge, dtype=np.float64),
        np.ascontiguousarray(acc, dtype=np.float64).ravel(),
        float(threshold),
        float(min_accumulation),
    )


def prune(chains: list[list[int]], w: int, min_length: float, keep_ends: set[int]) -> list[list[int]]:
    """Removes chains shorter than ``min_length`` that have a free end (spurs, short pieces,
    short loops), shortest first; a node left with exactly two chains (and not in ``keep_ends``)
    joins them into one, which may then be long enough to stay."""
    flat = np.fromiter((v for c in chains for v in c), dtype=np.int64)
    offsets = np.r_[0, np.cumsum([len(c) for c in chains], dtype=np.int64)].astype(np.int64)
    out, starts = _core.landform_prune(flat, offsets, int(w), float(min_length), np.asarray(sorted(keep_ends), dtype=np.int64))
    out, starts = out.tolist(), starts.tolist()
    return [out[a:e] for a, e in zip(starts[:-1], starts[1:])]


def douglas_peucker(xy: np.ndarray, starts: np.ndarray, tol: float) -> np.ndarray:
    """Mask of the vertices kept by Douglas–Peucker within ``tol``, for all polylines at once:
    ``xy`` holds them end to end, polyline k from ``starts[k]`` to ``starts[k+1]`` (exclusive).
    Each span is split at its farthest vertex (the first of equals) while that is farther than
    ``tol``."""
    return _core.landform_douglas_peucker(np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2), _flat(starts), float(tol))


def split(vertices: np.ndarray, offsets: np.ndarray) -> list[np.ndarray]:
    """Polylines end to end (``vertices``, ``offsets`` as the core returns them) as a list of
    (K, 2) views."""
    o = offsets.tolist()
    return [vertices[a:e] for a, e in zip(o[:-1], o[1:])]


def polylines(parent, child, height, eligible, *, min_length: float, segment_tol: float) -> list[np.ndarray]:
    """Simplified (K, 2) int64 (column, row) polylines of the ridge edges, in a fixed order.
    ``height``: the (filtered) surface; a junction is met at its highest sample. ``eligible``:
    where a line may run."""
    vertices, offsets = _core.landform_polylines(
        _flat(parent),
        _flat(child),
        np.ascontiguousarray(height, dtype=np.float64),
        np.ascontiguousarray(eligible, dtype=bool),
        min_length=float(min_length),
        segment_tol=float(segment_tol),
    )
    return split(vertices, offsets)
