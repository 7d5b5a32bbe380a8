"""Terrain features for Section 4.4: peaks, pits, ridge and valley lines of a heightfield.

``extract(heights, ...)`` (also ``tinfit.features``) returns a ``Features``; ``section44(features)``
(``tinfit.landforms.seeds``) turns them into the seeds and segments of a feature-fitted TIN;
``write_geojson`` (``tinfit.landforms.geojson``) saves them.

The method, step by step (modules in brackets):

1. Filter [surface]: Gaussian (normalised convolution: nodata carries no weight) or Wiener
   (``scipy.signal.wiener``, as in the paper, after filling nodata with the nearest valid height),
   the raster's edge padded by odd reflection so that planes stay planes. The white noise σ of
   the input is estimated (Immerkær's robust estimate).
2. Steepest-ascent forest of the filtered surface [flow]: each sample points to its steepest
   higher neighbour — D8 flow on the inverted surface; on the negated surface it is the drainage
   tree. Its roots are the local maxima; it gives each sample's basin and, with the saddles
   between basins, each root's exact topographic prominence.
3. Peaks [extrema]: roots of prominence at least ``prominence``, not on the data's edge, at least
   ``separation`` apart, each put back on the highest original sample of its basin nearby — so a
   known apex is returned exactly.
4. Ridges [lines, skeleton]: roots below ``prominence`` are breached (rerouted over their key
   saddle), so crests run on over minor bumps to their summit. Forest edges where climbing paths
   have merged (accumulation at least ``min_accumulation``) on ground at least ``ridge_strength``
   above its Gaussian mean at 3·sigma (ridge-ness) are ridge edges. Beside rounded or diagonal
   crests several climbing paths run side by side, so their samples are thinned to one-sample
   curves, cut into chains at junctions and summits, pruned of spurs and pieces shorter than
   ``min_length``, and simplified by Douglas–Peucker (vertices stay samples) within
   ``segment_tol``. Pits and valleys: the same on the negated surface.

Steps 1 (the Gaussian, the noise estimate, the rounding) and 2–4 (one call, both surfaces on
their own threads) run in the Rust core, computed as the numpy implementation computed them, so
the features are the same to the last bit; the Wiener filter and the distance to nodata are
scipy's.

Why this ridge detector. Tried on data_synth's pyramid, cone, ridged and fBm terrains and on
matplotlib's jacksboro and topobathy DEMs: (a) curvature (the Hessian's most negative eigenvalue,
non-maximum suppression across it) gives crests as broken, often two-sample-wide fragments that
need gap-bridging, and marks the cone's axes and diagonals as crests; (b) Peucker–Douglas (never
the lowest of a 2×2 window) is all ties on the pyramid's axis-aligned faces and a dense mesh on
noise; (c) D8 accumulation on the inverted surface gives connected networks that run up to the
summits, but alone it also marks parallel flow on planes, the combs of parallel paths at the foot
of cliffs (stairs), three parallel paths along the pyramid's smoothed crests and D8's convergence
spokes on divergent slopes (eight on the cone). (c) gated by ridge-ness (zero on planes), with
breaching and thinning, keeps the connectivity and drops all of those: the pyramid gives exactly
its four crests from apex to corners at 129² … 1025², the cone no ridge (its foot, a concave
break, gives valleys), stairs one line per terrace edge.

Noise. Defaults are derived from the data: ``prominence`` is the larger of 1 % of the valid
height range and 12 σ of the filtered noise (σ_noise times the filter's measured gain on white
noise; the filtered noise of a 10⁶-sample raster spans about ±5 σ, so no noise peak reaches
12 σ); ``ridge_strength`` the larger of 4 σ of the noise's ridge-ness and a quarter of the
ridge-ness of a V-shaped crest between two typical slopes (the mean gradient) — unit-free and
scale-free, so a pyramid has its crests at any size. White noise gives no feature at all.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tinfit import _core
from tinfit.errors import TinfitError
from tinfit.io.heights import HeightsLike, TransformLike, unwrap
from tinfit.io.nodata import valid_mask
from tinfit.io.transform import Transform, world_transform
from tinfit.landforms import lines as _lines
from tinfit.landforms import surface as _surface
from tinfit.landforms.geojson import dumps as _dumps
from tinfit.landforms.geojson import to_geojson as _to_geojson
from tinfit.landforms.geojson import write_geojson
from tinfit.validate import choice, nonnegative, positive

__all__ = ["Features", "extract"]

SIGMA = 1.5  # samples
SEPARATION = 5.0  # samples
SEGMENT_TOL = 1.0  # samples
MIN_LENGTH = 10.0  # samples
PROMINENCE_RANGE = 0.01  # of the valid height range
PROMINENCE_NOISE = 12.0  # σ of the filtered noise
RIDGE_NOISE = 4.0  # σ of the noise's ridge-ness
RIDGE_SLOPE = 0.25  # of the ridge-ness of a V crest between two mean slopes
MIN_ACCUMULATION = 2.0  # × min_length


@dataclass(frozen=True, eq=False, repr=False)
class Features:
    """Peaks, pits, ridges and valleys of a raster, in grid samples (column, row).

    ``peaks``/``pits``: (P, 2) int64 samples of the original raster, most prominent first
    (ties: by row, then column). ``ridges``/``valleys``: lists
    of (K, 2) int64 polylines (K ≥ 2; consecutive vertices joined by straight segments).
    ``transform``: the world transform, as ``tinfit.fit`` resolves it for the same input (the
    georeference, or DESIGN §2's default for the whole raster, placed at a window's offset). ``shape``: (H, W).
    ``*_heights``: the original heights at those samples; ``*_prominence``: each extremum's
    prominence (pits: depth) on the filtered surface; ``options``: the resolved extraction options.
    """
    peaks: np.ndarray
    pits: np.ndarray
    ridges: list
    valleys: list
    transform: Transform | None
    shape: tuple
    peak_heights: np.ndarray | None = None
    pit_heights: np.ndarray | None = None
    ridge_heights: list | None = None
    valley_heights: list | None = None
    peak_prominence: np.ndarray | None = None
    pit_prominence: np.ndarray | None = None
    options: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        c = self.counts()
        return f"<Features {c['peaks']} peaks, {c['pits']} pits, {c['ridges']} ridges, {c['valleys']} valleys of a {self.shape[0]}×{self.shape[1]} raster>"

    def to_geojson(self, *, z_scale: float = 1.0) -> dict[str, Any]:
        """A GeoJSON FeatureCollection in world coordinates (see ``tinfit.landforms.geojson``)."""
        return _to_geojson(self, z_scale=z_scale)

    def geojson_bytes(self, *, z_scale: float = 1.0) -> bytes:
        """The GeoJSON text, compact and byte-for-byte deterministic."""
        return _dumps(self, z_scale=z_scale)

    def write_geojson(self, path: str | os.PathLike[str], *, z_scale: float = 1.0) -> None:
        """Writes the GeoJSON to ``path`` atomically (no partial file, a good one never replaced)."""
        write_geojson(self, path, z_scale=z_scale)

    def counts(self) -> dict[str, int]:
        return {"peaks": len(self.peaks), "pits": len(self.pits), "ridges": len(self.ridges), "valleys": len(self.valleys)}


def extract(
    heights: HeightsLike,
    *,
    nodata: float | None = None,
    transform: TransformLike | None = None,
    filter: str = "gaussian",
    sigma: float = SIGMA,
    prominence: float | None = None,
    separation: float = SEPARATION,
    segment_tol: float = SEGMENT_TOL,
    min_length: float = MIN_LENGTH,
    ridge_strength: float | None = None,
    min_accumulation: float | None = None,
    lines: bool = True,
) -> Features:
    """Peaks, pits, ridges and valleys of a heightfield (see the module docstring for the method).

    ``heights``: a 2-D array (row 0 at the top) or a ``tinfit.Raster``, as ``tinfit.fit`` takes it;
    NaN and ``nodata`` samples are nodata and never hold a feature. ``filter``: "gaussian",
    "wiener" or "none"; ``sigma``: the feature scale in samples (the Gaussian's σ; the Wiener
    window √(12σ²+1); ridge-ness at 3σ). ``prominence``: minimum prominence of a peak (depth of a
    pit), in height units (default: from the data). ``separation``: minimum distance between two
    peaks (two pits), in samples. ``segment_tol``: Douglas–Peucker tolerance of the polylines, in
    samples. ``min_length``: shortest ridge or valley kept, in samples. ``ridge_strength``:
    minimum ridge-ness, in height units (default: from the data). ``min_accumulation``: samples
    that must climb through a ridge sample (default 2 × min_length). ``lines=False``: extrema only.
    Lines keep 6·sigma samples away from nodata, where the filters see one side only.
    """
    z, valid, tf = _heights(heights, nodata, transform)
    choice("filter", filter, _surface.FILTERS)
    sigma = positive("sigma", sigma)
    separation = nonnegative("separation", separation)
    segment_tol = nonnegative("segment_tol", segment_tol)
    min_length = nonnegative("min_length", min_length)
    prominence, ridge_strength, min_accumulation = (
        None if v is None else nonnegative(name, v)
        for name, v in (("prominence", prominence), ("ridge_strength", ridge_strength), ("min_accumulation", min_accumulation))
    )

    everywhere = bool(valid.all())
    # The heights as float64, NaN on nodata (read only: with every sample valid, z itself).
    z64 = np.ascontiguousarray(z, dtype=np.float64) if everywhere else np.where(valid, z.astype(np.float64), np.nan)
    noise = _surface.noise_sigma(z64, valid)
    zv = z64 if everywhere else z64[valid]
    lo, hi = float(zv.min()), float(zv.max())
    span = hi - lo
    f = _surface.smooth(z64, valid, filter, sigma, noise)
    # Filters leave rounding noise on flat ground; below 1e-9 of the heights' scale they are
    # equal, so a flat stays a plateau (one root, prominence 0) instead of a field of tiny extrema.
    quantum = 1e-9 * max(span, max(abs(lo), abs(hi)))
    f = _surface.quantize(f, quantum) if quantum > 0 else np.ascontiguousarray(f, dtype=np.float64)
    gain_f, gain_t = _surface.noise_gain(filter, sigma)
    if prominence is None:
        prominence = max(PROMINENCE_RANGE * span, PROMINENCE_NOISE * gain_f * noise)
    options = {"filter": filter, "sigma": sigma, "noise": noise, "prominence": prominence, "separation": separation}

    line_options = {}
    if lines:
        t = np.ascontiguousarray(_surface.ridge_ness(f, valid, sigma), dtype=np.float64)
        if ridge_strength is None:
            # A V crest between slopes ±s has ridge-ness ≈ s·scale·√(2/π) at scale 3σ.
            v_crest = _surface.mean_slope(f, valid) * _surface.RIDGE_SCALE * sigma * math.sqrt(2.0 / math.pi)
            ridge_strength = max(RIDGE_NOISE * gain_t * noise, RIDGE_SLOPE * v_crest)
        if min_accumulation is None:
            min_accumulation = MIN_ACCUMULATION * min_length
        options.update(ridge_strength=ridge_strength, min_accumulation=min_accumulation, min_length=min_length, segment_tol=segment_tol)
        # Ridge-ness must beat float rounding too: a flat raster's is ±1 ulp, not a crest.
        threshold = max(ridge_strength, 1e-9 * max(max(abs(lo), abs(hi)), span))
        line_options = dict(
            ridge=t,
            eligible=np.ascontiguousarray(_eligible(valid, sigma, segment_tol), dtype=bool),
            threshold=threshold,
            min_accumulation=min_accumulation,
            min_length=min_length,
            segment_tol=segment_tol,
        )
    # Steps 2–4 in the core, on f and on −f at once (tinfit_core::landforms::extract).
    found = _core.landform_extract(
        f, z64, np.ascontiguousarray(valid, dtype=bool), prominence=prominence, separation=separation, snap=max(1, math.ceil(sigma)), **line_options
    )
    ridges, ridge_heights = _lines_and_heights(found["ridges"], z64)
    valleys, valley_heights = _lines_and_heights(found["valleys"], z64)
    return Features(
        peaks=found["peaks"],
        pits=found["pits"],
        ridges=ridges,
        valleys=valleys,
        transform=tf,
        shape=tuple(int(v) for v in z.shape),
        peak_heights=found["peak_heights"],
        pit_heights=found["pit_heights"],
        ridge_heights=ridge_heights,
        valley_heights=valley_heights,
        peak_prominence=found["peak_prominence"],
        pit_prominence=found["pit_prominence"],
        options=options,
    )


def _lines_and_heights(lines: tuple[np.ndarray, np.ndarray], z64: np.ndarray) -> tuple[list, list]:
    """The core's polylines (vertices end to end, offsets) as lists of (K, 2) views, and the
    heights of ``z64`` along each."""
    vertices, offsets = lines
    heights = z64[vertices[:, 1], vertices[:, 0]]
    return _lines.split(vertices, offsets), _lines.split(heights, offsets)


def _heights(heights, nodata, transform):
    """(heights, valid mask, Transform or None), normalised as ``tinfit.fit`` does."""
    z, nodata, raster_transform, offset, full_height = unwrap(heights, nodata)
    # The transform the fit of the same input uses, so features lie on its TIN (a window of a
    # raster without georeference included).
    georeference = transform if transform is not None else raster_transform
    tf = world_transform(georeference, full_height or z.shape[0], offset=offset)
    valid = valid_mask(z, nodata)
    if not valid.any():
        raise TinfitError("heights: every sample is nodata")
    return z, valid, tf


def _eligible(valid: np.ndarray, sigma: float, segment_tol: float) -> np.ndarray:
    """Valid samples far enough from nodata for ridge-ness to be trusted (the filters see few
    valid samples on one side near a hole) and for a simplified segment to stay over valid data."""
    if valid.all():
        return valid
    from scipy import ndimage

    margin = max(2.0 * _surface.RIDGE_SCALE * sigma, segment_tol + 1.5)
    return ndimage.distance_transform_edt(valid) > margin
