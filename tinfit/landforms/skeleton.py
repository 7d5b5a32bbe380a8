"""Thinning a set of samples to one-sample-wide 8-connected curves, and tracing them.

``thin``: Guo and Hall's parallel thinning with two subiterations (Comm. ACM 32(3), 1989,
algorithm A1). A sample is removed when its neighbourhood (an 8-bit code, neighbours
counter-clockwise from east) has one crossing (G1), two or three neighbour pairs on both
counts (G2: so end points stay), and — alternating — is not on the south-east / north-west
side (G3). Its conditions keep connectivity, and unlike thinning by subfields it leaves no spurs
along diagonal edges (tried: a diagonal band became a lattice of them). Bands collapse to their
middle lines; one-sample-wide curves stay. A last pass removes the simple samples that are not
ends (a sample in the corner of two others), so curves are minimal 8-connected.

``trace``: the curves as chains of flat indices between nodes. Nodes are junctions (three or
more neighbours; a cluster of adjacent junction samples is one node) and the samples in
``breaks``. A closed curve without nodes is a closed chain.

Both run in the Rust core (``tinfit_core::landforms::skeleton``); these are their entry points.
"""

from __future__ import annotations

import numpy as np

from tinfit import _core

# Neighbour k (bit k of a neighbourhood code), counter-clockwise from east: (drow, dcol).
RING = ((0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1))


def _mask(m: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(m, dtype=bool)


def thin(mask: np.ndarray) -> np.ndarray:
    """The mask thinned to one-sample-wide curves with the same connectivity."""
    mask = _mask(mask)
    return _core.landform_thin(mask).reshape(mask.shape)


def fill_holes(mask: np.ndarray, max_area: float) -> np.ndarray:
    """The mask with its holes (4-connected background not reaching the border) of at most
    ``max_area`` samples filled: thinning keeps every hole as a loop, and small ones are only the
    gaps between parallel lines."""
    mask = _mask(mask)
    return _core.landform_fill_holes(mask, float(max_area)).reshape(mask.shape)


def trace(skel: np.ndarray, breaks=(), rank=None) -> list[list[int]]:
    """Chains of flat indices covering the curves of ``skel``, each from node to node (its ends
    are the representative samples of the node clusters it meets: the one of highest ``rank``,
    then the first), or closed loops."""
    skel = _mask(skel)
    b = np.asarray(sorted(breaks), dtype=np.int64)
    r = None if rank is None else np.ascontiguousarray(rank, dtype=np.float64).reshape(skel.shape)
    flat, offsets = _core.landform_trace(skel, b, r)
    flat, offsets = flat.tolist(), offsets.tolist()
    return [flat[a:e] for a, e in zip(offsets[:-1], offsets[1:])]


def drop_small(skel: np.ndarray, min_samples: int) -> np.ndarray:
    """The skeleton without its 8-connected pieces of fewer than ``min_samples`` samples."""
    skel = _mask(skel)
    return _core.landform_drop_small(skel, max(int(min_samples), 0)).reshape(skel.shape)
