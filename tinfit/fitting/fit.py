"""Terrain fitting: a TIN whose vertical error is guaranteed within a tolerance.

``fit(heights, tol=...)`` normalises the heightfield (dtype, nodata mask, stand-in heights for
nodata), runs the greedy refinement of the Rust core with the GIL released, and returns a
``Tin`` in world coordinates (``../DESIGN.md`` section 2):

    X = x0 + c·dx,   Y = y0 − r·dy,   Z = z·z_scale

with, without georeferencing, dx = dy = 1, x0 = 0, y0 = H − 1 (Y grows northwards).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from tinfit import _core
from tinfit.errors import TinfitError
from tinfit.fitting.border import border_seeds, checked_halo, fill_border_nodata
from tinfit.fitting.progress import Progress
from tinfit.fitting.seeding import feature_seeding
from tinfit.fitting.tin import Report, Tin
from tinfit.io.heights import HeightsLike, TransformLike, unwrap
from tinfit.io.nodata import fill_nodata, valid_mask
from tinfit.io.transform import check_world_range, world_transform
from tinfit.validate import choice, finite, positive, positive_int

# The optimizer's level when none is asked for (``fit(optimize=...)``, ``--optimize``): the one
# place that says it; the CLI, TOML presets and tiles pass a level only when the user gives one.
DEFAULT_OPTIMIZE = "remove"


def fit(
    heights: HeightsLike,
    *,
    tol: float,
    max_vertices: int | None = None,
    max_triangles: int | None = None,
    nodata: float | None = None,
    z_scale: float = 1.0,
    transform: TransformLike | None = None,
    pixel_size: float | Sequence[float] | None = None,
    origin: Sequence[float] | None = None,
    strict: bool = False,
    progress: bool | Progress = False,
    fixed_border: bool = False,
    halo: Sequence[int] | None = None,
    threads: int | None = None,
    features: str = "none",
    feature_options: dict[str, Any] | None = None,
    optimize: str = DEFAULT_OPTIMIZE,
) -> Tin:
    """Fits a TIN to a heightfield so that every valid sample is within ``tol`` of it.

    ``heights``: a 2-D array (row 0 at the top) or a ``tinfit.Raster``. Errors are measured in
    the units of the heights (before ``z_scale``). NaN samples and samples equal to ``nodata``
    are nodata: never counted in the error, never the only support of an output triangle.
    ``transform``: a ``tinfit.Transform`` (x0, y0, dx, dy) or a GDAL-style 6-tuple; a Raster's
    own georeference is used when not given, else DESIGN §2's default for the whole raster.
    ``pixel_size`` (DX or (DX, DY)) and ``origin`` ((X, Y) of the top-left sample) replace those
    parts of it; without a georeference the raster then still sits on the world origin with Y
    northwards (y0 = (H − 1)·DY).
    ``fixed_border=True`` makes the TIN seam-compatible: the vertices on each of the four
    borders are chosen from that border's samples and ``tol`` alone (a 1-D simplification of the
    profile, west→east and north→south), and refinement never inserts a border sample. Two
    rasters that share a row or column of samples then meet with identical vertices and edges.
    ``halo=(top, bottom, left, right)`` (with ``fixed_border``): that many outer rows and
    columns of ``heights`` are context, not fitted: the TIN covers the rest, and each border's
    vertices also answer to a band of ``BORDER_BAND`` samples on both sides of it, so that the
    triangles along the border can be as well shaped as inside. Neighbours that each pass
    ``BORDER_BAND`` samples of halo (or all there are, at the raster's edge) still meet exactly.
    ``progress``: True draws the fit's progress (vertices placed, elapsed time, the current worst
    error) on standard error when it is a terminal; a ``tinfit.fitting.progress.Progress`` draws
    it as the "fit" phase of that display.
    ``threads``: threads for scanning big triangles (default: all cores); the TIN is the same
    for any value.
    ``features``: Section 4.4's feature seeding. ``"extrema"``: the peaks and pits
    (``tinfit.features``) are vertices; ``"ridges"``: also every ridge and valley segment, with
    the Section 4.4 projections, is a chain of TIN edges (constrained: no later insertion swaps
    it away). ``feature_options``: keywords of ``tinfit.features``. The constrained edges are in
    ``tin.extras["constrained"]`` (vertex index pairs). With ``fixed_border``, features on the
    outer rows and columns are left out (the border is decided by the seam rule alone).
    """
    z, nodata, raster_transform, offset, full_height = unwrap(heights, nodata)
    tol = positive("tol", tol)
    optimize = optimize_level(optimize)
    context = None
    if halo is not None:
        if not fixed_border:
            raise TinfitError("halo: only with fixed_border=True (it informs the border rule)")
        top, bottom, left, right = checked_halo(halo, z.shape)
        context = (z, valid_mask(z, nodata), (top, left))
        full_height = full_height or z.shape[0]  # an array's halo is part of its raster
        z = np.ascontiguousarray(z[top : z.shape[0] - bottom, left : z.shape[1] - right])
    z_scale = finite("z_scale", z_scale)
    for name, v in (("max_vertices", max_vertices), ("max_triangles", max_triangles)):
        if v is not None:
            positive_int(name, v)
    if max_vertices is not None and max_vertices < 4:
        raise TinfitError(f"max_vertices: expected at least 4 (the raster's corners), got {max_vertices}")
    if max_triangles is not None and max_triangles < 2:
        raise TinfitError(f"max_triangles: expected at least 2, got {max_triangles}")
    # A budget beyond the samples never binds (and must not overflow the core's integers).
    if max_vertices is not None and max_vertices >= z.size:
        max_vertices = None
    if max_triangles is not None and max_triangles >= 2 * z.size:
        max_triangles = None
    georeference = transform if transform is not None else raster_transform
    tf = world_transform(georeference, full_height or z.shape[0], offset=offset, pixel_size=pixel_size, origin=origin)
    if context is not None:
        tf = tf.window(*context[2])  # the fitted part starts after the halo

    valid = valid_mask(z, nodata)
    n_valid = int(valid.sum())
    if n_valid == 0:
        raise TinfitError("heights: every sample is nodata")
    check_world_range(tf, z, valid, z_scale)
    feature_seeds, segments = feature_seeding(z, nodata, features, feature_options, fixed_border)
    mask = None
    if n_valid < valid.size:
        z = fill_nodata(z, valid)
        if fixed_border:
            fill_border_nodata(z, valid)
        mask = np.ascontiguousarray(valid, dtype=np.uint8)
    seeds = border_seeds(z, valid, tol, context) if fixed_border else np.zeros((0, 2), dtype=np.uint32)
    if len(feature_seeds):
        segments = segments + len(seeds)  # feature seeds follow the border's
        seeds = np.ascontiguousarray(np.vstack([seeds, feature_seeds]), dtype=np.uint32)

    t0 = time.perf_counter()
    if threads is not None:
        positive_int("threads", threads)
    # The core writes the vertices in world coordinates from the global sample index (tiles
    # agree bit for bit), with Transform.to_world_in_place's operations.
    world = (tf.x0, tf.y0, tf.dx, tf.dy, float(tf.col0), float(tf.row0))
    out = _run(z, mask, tol, max_vertices, max_triangles, strict, progress, seeds, threads, segments, fixed_border, optimize, world, z_scale)
    seconds = time.perf_counter() - t0

    grid = out.pop("points")  # (N, 2) uint32 (column, row)
    vertices = out.pop("vertices")  # (N, 3) float64 (X, Y, Z)
    triangles = out.pop("triangles")  # CCW with Y northwards (the binding swapped two corners)
    r = out["report"]
    report = Report(
        vertices=r["vertices"],
        triangles=r["triangles"],
        max_error=r["max_error"],
        rms_error=r["rms_error"],
        stop_reason=r["stop_reason"],
        seconds=seconds,
        tol=tol,
        valid_samples=r["valid_samples"],
        optimize=optimize,
        greedy_vertices=r["greedy_vertices"],
        removed=r["removed"],
        relocated=r["relocated"],
        optimize_rounds=r["optimize_rounds"],
        blocks=r["blocks"],
        phase_seconds=dict(r["phase_seconds"]),
    )
    extras = {"constrained": out["constrained"]} if len(segments) else {}
    return Tin(vertices=vertices, triangles=triangles, report=report, grid=grid, transform=tf, z_scale=z_scale, shape=z.shape, extras=extras)


OPTIMIZE_LEVELS = ("none", "remove", "relocate")


def optimize_level(level: object) -> str:
    """An ``optimize`` level, or a one-line TinfitError naming the allowed values."""
    return choice("optimize", level, OPTIMIZE_LEVELS)


def _run(z, mask, tol, max_vertices, max_triangles, strict, progress, seeds, threads, segments, lock_border, optimize, transform, z_scale):
    kw = dict(tol=tol, valid=mask, max_vertices=max_vertices, max_triangles=max_triangles, strict=strict, threads=threads, optimize=optimize)
    kw.update(transform=transform, z_scale=z_scale, lock_border=lock_border)
    if seeds is not None and len(seeds):
        kw.update(seeds=seeds)
    if segments is not None and len(segments):
        kw.update(segments=segments)
    if not progress:
        return _core.refine_grid(z, **kw)
    shown = progress if isinstance(progress, Progress) else Progress()
    handle = _core.FitProgress()
    then = f", then optimize {optimize}" if optimize != "none" else ""
    # The core counts the vertices inserted so far (never fewer: a big fit's blocks, fitted in
    # parallel, all add to it); its error is one loop's, which is shown while a single loop runs.
    blocks = _core.fit_blocks(*z.shape, lock_border=lock_border, max_vertices=max_vertices, max_triangles=max_triangles, optimize=optimize)
    unit = "vertices" if blocks == 1 else f"vertices ({blocks} blocks)"

    def poll():
        vertices, worst = handle.read()
        stage, removed = handle.stage()
        if stage == "optimize":
            return vertices, f"optimize {optimize}: {removed:,} removed"
        if stage == "measure":
            return vertices, "measuring" + (f" ({removed:,} removed)" if removed else "")
        if blocks > 1 or not np.isfinite(worst):
            return vertices, (then[2:] or None)
        return vertices, f"max error {worst:.4g}{then}"

    with shown.phase("fit", unit=unit) as phase:
        phase.watch(poll)
        return _core.refine_grid(z, progress=handle, **kw)
