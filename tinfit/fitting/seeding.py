"""Section 4.4's feature seeding of a fit (``fit(features=...)``): the extrema as vertices, and
with ``"ridges"`` the ridge and valley segments as constrained edges."""

from __future__ import annotations

import numpy as np

from tinfit.landforms.extract import extract
from tinfit.landforms.seeds import section44
from tinfit.validate import choice

FEATURE_MODES = ("none", "extrema", "ridges")


def feature_seeding(z, nodata, mode, options, fixed_border):
    """The seeds (N, 2) uint32 and segments (S, 2) uint32 (indices into the seeds) of
    ``features=mode``: nothing, the extrema, or Section 4.4's seeding of extrema and ridges."""
    none = np.zeros((0, 2), dtype=np.uint32)
    choice("features", mode, FEATURE_MODES)
    if mode == "none":
        return none, none

    found = extract(z, nodata=nodata, lines=mode == "ridges", **(options or {}))
    if mode == "extrema":
        seeds = np.vstack([found.peaks, found.pits]).reshape(-1, 2)
        segments = np.zeros((0, 2), dtype=np.int64)
    else:
        seeds, segments = section44(found)
    seeds = np.asarray(seeds, dtype=np.int64).reshape(-1, 2)
    segments = np.asarray(segments, dtype=np.int64).reshape(-1, 2)
    if fixed_border and len(seeds):
        h, w = z.shape
        inner = (seeds[:, 0] > 0) & (seeds[:, 1] > 0) & (seeds[:, 0] < w - 1) & (seeds[:, 1] < h - 1)
        new_index = np.cumsum(inner) - 1
        segments = segments[inner[segments].all(axis=1)]
        seeds, segments = seeds[inner], new_index[segments]
    return np.ascontiguousarray(seeds, dtype=np.uint32), np.ascontiguousarray(segments, dtype=np.uint32).reshape(-1, 2)
