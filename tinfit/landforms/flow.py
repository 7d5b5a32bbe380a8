"""The steepest-ascent forest of a surface: every sample points to its steepest higher neighbour.

It is D8 flow on the inverted surface: paths climb, merge on crests and end at local maxima
(the roots). On −f it is the ordinary drainage tree, whose roots are the pits. From it:

- ``trees``: the steepest-ascent and steepest-descent forests, in one pass over the 8 offsets;
- ``roots``: the local maximum every sample climbs to (its ascending basin);
- ``accumulation``: how many samples climb through each sample (contributing area) — crests
  collect both flanks, so it grows along them;
- ``summits``: each root's topographic prominence, exactly, on the 8-connected grid, and the key
  saddles where the roots merge; ``breach`` reroutes the minor roots over them.

"Higher" is a strict total order, (height, −flat index), so plateaus have no ties: a plateau
drains to one of its samples and any extra maxima on it have prominence 0. The work runs in the
Rust core (``tinfit_core::landforms::flow``); these are its entry points, in flat int64 indices.
A parent array that is not a forest (a cycle) is a ``TinfitError``, not a hang.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tinfit import _core

# The 8 neighbours; a tie in slope goes to the first in this order.
OFFSETS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


def _flat(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int64).ravel()


def trees(f: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The steepest-ascent forest of ``f`` and that of ``−f`` (steepest descent): flat index of
    each sample's steepest higher (lower) valid neighbour, itself for roots and nodata."""
    return _core.landform_trees(np.ascontiguousarray(f, dtype=np.float64), np.ascontiguousarray(valid, dtype=bool))


def roots(parent: np.ndarray) -> np.ndarray:
    """The root each sample's path ends in."""
    return _core.landform_roots(_flat(parent))


def depths(parent: np.ndarray) -> np.ndarray:
    """Number of steps from each sample to its root."""
    return _core.landform_depths(_flat(parent))


def accumulation(parent: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Valid samples whose path passes through each sample (itself included), as float64."""
    return _core.landform_accumulation(_flat(parent), np.ascontiguousarray(valid, dtype=bool).ravel())


@dataclass(frozen=True)
class Summits:
    """The roots of a forest, their prominence, and how they merge.

    ``merges``: (M, 3) int64 rows (lower root, sample on its side, sample on the other side), one
    per key saddle, from the highest saddle down — the lower root's prominence is its height
    above that saddle."""

    roots: np.ndarray
    prominence: np.ndarray
    merges: np.ndarray


def summits(f: np.ndarray, valid: np.ndarray, parent: np.ndarray, root: np.ndarray) -> Summits:
    """Every valid root and its exact topographic prominence: its height above the highest saddle
    through which a higher root is reached (the highest root of a connected region of valid
    samples: its height above the region's lowest sample)."""
    peaks, prom, merges = _core.landform_summits(
        np.ascontiguousarray(f, dtype=np.float64), np.ascontiguousarray(valid, dtype=bool), _flat(parent), _flat(root)
    )
    return Summits(peaks, prom, merges)


def breach(parent: np.ndarray, s: Summits, threshold: float) -> np.ndarray:
    """The forest with every root of prominence below ``threshold`` rerouted over its key saddle:
    the path from the saddle sample up to the root is reversed and the saddle sample points
    across to the higher side. A crest then runs on over minor bumps to the summit it belongs to
    (on the negated surface: the drainage flows through minor pits, as depression breaching does).
    Merges come highest saddle first, so a lower root's own minor roots were rerouted into it."""
    merges = np.ascontiguousarray(s.merges, dtype=np.int64).reshape(-1, 3)
    return _core.landform_breach(_flat(parent), _flat(s.roots), np.ascontiguousarray(s.prominence, dtype=np.float64), merges, float(threshold))
