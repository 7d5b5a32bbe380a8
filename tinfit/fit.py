"""Terrain fitting: a TIN whose vertical error is guaranteed within a tolerance.

``fit(heights, tol=...)`` normalises the heightfield (dtype, nodata mask, stand-in heights for
nodata), runs the greedy refinement of the Rust core with the GIL released, and returns a
``Tin`` in world coordinates (``../DESIGN.md`` section 2):

    X = x0 + c·dx,   Y = y0 − r·dy,   Z = z·z_scale

with, without georeferencing, dx = dy = 1, x0 = 0, y0 = H − 1 (Y grows northwards).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from tinfit import _core
from tinfit.errors import TinfitError
from tinfit.validate import choice, finite, positive, positive_int
from tinfit.io.heights import unwrap
from tinfit.io.nodata import fill_nodata, valid_mask
from tinfit.io.transform import Transform, check_world_range, world_transform

# The optimizer's level when none is asked for (``fit(optimize=...)``, ``--optimize``): the one
# place that says it; the CLI, TOML presets and tiles pass a level only when the user gives one.
DEFAULT_OPTIMIZE = "remove"
# Samples on each side of a tile border that the border rule reads, given a halo (see fit()).
BORDER_BAND = _core.BORDER_BAND

# Vertices built at a time: bounded temporaries, not ones the size of the mesh (which would
# set the peak memory of a big fit).
BLOCK_ROWS = 1 << 20


@dataclass(frozen=True)
class Report:
    """What a fit achieved: counts, errors over all valid samples (float64), why it stopped."""

    vertices: int
    triangles: int
    max_error: float
    rms_error: float
    stop_reason: str
    seconds: float
    tol: float
    valid_samples: int
    # The optimizer (``optimize``): its level, the greedy TIN's vertex count before it, the
    # moves it kept, its relocation rounds, and the seconds of each phase (greedy, optimize,
    # measure) in the core.
    optimize: str = "none"
    greedy_vertices: int = 0
    removed: int = 0
    relocated: int = 0
    optimize_rounds: int = 0
    phase_seconds: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class Tin:
    """A triangulated irregular network.

    ``vertices`` (N, 3) float64 world coordinates; ``triangles`` (M, 3) uint32,
    counter-clockwise seen from +Z; ``grid`` (N, 2) the (column, row) sample of each vertex;
    ``shape`` the (H, W) of the heights it was fitted to.

    Display attributes are absent (None) until asked for, and every writer that can carry them
    writes them when present: ``normals`` (N, 3) unit vertex normals in world axes
    (``with_normals``), ``uv`` (N, 2) texture coordinates in [0, 1], u eastwards and v
    northwards — the OBJ/PLY convention, v = 0 on the image's bottom row (``with_uv``).
    """

    vertices: np.ndarray
    triangles: np.ndarray
    report: Report
    grid: np.ndarray
    transform: Transform
    z_scale: float = 1.0
    extras: dict = field(default_factory=dict)
    shape: tuple[int, int] | None = None
    normals: np.ndarray | None = None
    uv: np.ndarray | None = None

    def with_normals(self, normals=None) -> "Tin":
        """This TIN with vertex normals: area-weighted (``tinfit.normals``) unless given."""
        from tinfit.normals import vertex_normals

        n = vertex_normals(self.vertices, self.triangles) if normals is None else np.asarray(normals, dtype=np.float64)
        if n.shape != (len(self.vertices), 3):
            raise TinfitError(f"normals: expected shape ({len(self.vertices)}, 3), got {n.shape}")
        return replace(self, normals=n)

    def with_uv(self, span=None, *, offset=(0, 0)) -> "Tin":
        """This TIN with texture coordinates from its vertices' samples.

        A vertex at sample (r, c) of the full raster — its ``grid`` plus ``offset`` (row0, col0),
        the position of the fitted window in the raster — gets u = (c − c0)/(c1 − c0) and
        v = (r1 − r)/(r1 − r0), where ``span`` = (r0, r1, c0, c1) is the rectangle of samples
        (inclusive) the [0, 1]² square covers: by default the whole raster fitted,
        (0, H − 1, 0, W − 1), so u = c/(W − 1) and v = 1 − r/(H − 1).
        """
        if span is None:
            if self.shape is None:
                raise TinfitError("uv: this TIN does not know its raster's shape; give span=(r0, r1, c0, c1)")
            span = (0, self.shape[0] - 1, 0, self.shape[1] - 1)
        if self.grid is None:
            raise TinfitError("uv: this TIN has no sample grid (Tin.grid) to take texture coordinates from")
        r0, r1, c0, c1 = (float(v) for v in span)
        if not (r1 > r0 and c1 > c0):
            raise TinfitError(f"uv: expected a span (r0, r1, c0, c1) with r1 > r0 and c1 > c0, got {span}")
        col = np.asarray(self.grid[:, 0], dtype=np.float64) + offset[1]
        row = np.asarray(self.grid[:, 1], dtype=np.float64) + offset[0]
        uv = np.column_stack([(col - c0) / (c1 - c0), (r1 - row) / (r1 - r0)])
        return replace(self, uv=uv)

    def sample(self, x, y) -> np.ndarray:
        """Heights of the TIN at world coordinates (x, y) by linear interpolation inside the
        triangle that contains each point (Section 4.2); NaN outside the TIN."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        shape = np.broadcast_shapes(x.shape, y.shape)
        q = np.column_stack([np.broadcast_to(x, shape).ravel(), np.broadcast_to(y, shape).ravel()])
        xy = np.ascontiguousarray(self.vertices[:, :2])
        z = np.ascontiguousarray(self.vertices[:, 2])
        tris = np.ascontiguousarray(self.triangles, dtype=np.uint32)
        return _core.sample_tin(xy, z, tris, np.ascontiguousarray(q)).reshape(shape)


def _progress_bar(progress, tol: float, stop_event, stream) -> None:
    """Draws a progress bar on `stream` once the fit has run for a second."""
    start = time.monotonic()
    first = None
    while not stop_event.wait(0.2):
        if time.monotonic() - start < 1.0:
            continue
        vertices, worst = progress.read()
        if not np.isfinite(worst) or worst <= 0:
            continue
        first = first or worst
        # Progress in log(error): from the first reported worst error down to tol.
        span = math.log(first / tol) if first > tol else 1.0
        frac = min(max(math.log(first / worst) / span, 0.0), 1.0) if span > 0 else 1.0
        bar = "#" * int(30 * frac)
        stream.write(f"\rfitting [{bar:<30}] {vertices} vertices, max error {worst:.4g} ")
        stream.flush()
    if first is not None:
        stream.write("\r" + " " * 79 + "\r")
        stream.flush()


def fit(
    heights,
    *,
    tol: float,
    max_vertices: int | None = None,
    max_triangles: int | None = None,
    nodata=None,
    z_scale: float = 1.0,
    transform=None,
    pixel_size=None,
    origin=None,
    strict: bool = False,
    progress: bool = False,
    fixed_border: bool = False,
    halo=None,
    threads: int | None = None,
    features: str = "none",
    feature_options: dict | None = None,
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
        top, bottom, left, right = _halo(halo, z.shape)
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
    feature_seeds, segments = _feature_seeding(z, nodata, features, feature_options, fixed_border)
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
    out = _run(z, mask, tol, max_vertices, max_triangles, strict, progress, seeds, threads, segments=segments, lock_border=fixed_border, optimize=optimize)
    seconds = time.perf_counter() - t0

    grid = out.pop("points")  # (N, 2) uint32 (column, row)
    vertices = np.empty((len(grid), 3))
    for start in range(0, len(grid), BLOCK_ROWS):
        g, v = grid[start : start + BLOCK_ROWS], vertices[start : start + BLOCK_ROWS]
        v[:, 0] = tf.x(g[:, 0])  # from the global sample index: tiles agree bit for bit
        v[:, 1] = tf.y(g[:, 1])
        v[:, 2] = z[g[:, 1], g[:, 0]]
    vertices[:, 2] *= z_scale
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
        phase_seconds=dict(r["phase_seconds"]),
    )
    extras = {"constrained": out["constrained"]} if len(segments) else {}
    return Tin(vertices=vertices, triangles=triangles, report=report, grid=grid, transform=tf, z_scale=z_scale, shape=z.shape, extras=extras)


FEATURE_MODES = ("none", "extrema", "ridges")
OPTIMIZE_LEVELS = ("none", "remove", "relocate")


def optimize_level(level) -> str:
    """An ``optimize`` level, or a one-line TinfitError naming the allowed values."""
    return choice("optimize", level, OPTIMIZE_LEVELS)


def _feature_seeding(z, nodata, mode, options, fixed_border):
    """The seeds (N, 2) uint32 and segments (S, 2) uint32 (indices into the seeds) of
    ``features=mode``: nothing, the extrema, or Section 4.4's seeding of extrema and ridges."""
    none = np.zeros((0, 2), dtype=np.uint32)
    choice("features", mode, FEATURE_MODES)
    if mode == "none":
        return none, none
    from tinfit.landforms.extract import extract
    from tinfit.landforms.seeds import section44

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


def _borders(z: np.ndarray, valid: np.ndarray):
    """The four borders as (heights, valid, grid (x, y) of each sample), each in its canonical
    direction: rows west→east, columns north→south."""
    h, w = z.shape
    cols, rows = np.arange(w), np.arange(h)
    yield z[0], valid[0], np.column_stack([cols, np.zeros(w, int)])
    yield z[h - 1], valid[h - 1], np.column_stack([cols, np.full(w, h - 1)])
    yield z[:, 0], valid[:, 0], np.column_stack([np.zeros(h, int), rows])
    yield z[:, w - 1], valid[:, w - 1], np.column_stack([np.full(h, w - 1), rows])


def border_seeds(z: np.ndarray, valid: np.ndarray, tol: float, context=None) -> np.ndarray:
    """Grid vertices (x, y) on the raster's border, from each border's samples alone, or with a
    ``context`` (heights and valid mask around the raster, the raster's (row, column) in them)
    from a band of ``BORDER_BAND`` samples on both sides of each border as well."""
    seeds = []
    bands = _border_bands(z, valid, context) if context is not None else [None] * 4
    for (zb, vb, xy), band in zip(_borders(z, valid), bands):
        if band is None:
            keep = _core.simplify_profile(np.ascontiguousarray(zb, dtype=np.float64), np.ascontiguousarray(vb, dtype=np.uint8), tol)
        else:
            keep = _core.band_border(*band, tol)
        seeds.append(xy[keep])
    return np.ascontiguousarray(np.unique(np.vstack(seeds), axis=0), dtype=np.uint32)


def _border_bands(z, valid, context):
    """For each border of ``_borders``: (heights, valid, row of the border) of the band of
    ``BORDER_BAND`` samples on both sides of it (as far as the context reaches), laid out
    along the border's canonical direction; the border's own row is the raster's (its nodata
    filled as ``fill_border_nodata`` did), the others the context's, nodata masked."""
    cz, cvalid, (top, left) = context
    h, w = z.shape
    ch, cw = cz.shape
    k = BORDER_BAND

    def band(lines, at, lo, hi, transpose, profile, profile_valid):
        first, last = max(at - k, 0), min(at + k, lines - 1)
        if transpose:
            bz, bv = cz[lo:hi, first : last + 1].T, cvalid[lo:hi, first : last + 1].T
        else:
            bz, bv = cz[first : last + 1, lo:hi], cvalid[first : last + 1, lo:hi]
        bz = np.where(bv, bz, 0.0).astype(np.float64)
        bv = bv.astype(np.uint8)
        mid = at - first
        bz[mid], bv[mid] = profile, profile_valid
        return np.ascontiguousarray(bz), np.ascontiguousarray(bv), mid

    return [
        band(ch, top, left, left + w, False, z[0], valid[0]),
        band(ch, top + h - 1, left, left + w, False, z[h - 1], valid[h - 1]),
        band(cw, left, top, top + h, True, z[:, 0], valid[:, 0]),
        band(cw, left + w - 1, top, top + h, True, z[:, w - 1], valid[:, w - 1]),
    ]


def _halo(halo, shape):
    """``halo`` checked: four non-negative integers leaving at least 2×2 samples to fit."""
    try:
        parts = [int(v) for v in halo]
        ok = len(parts) == 4 and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in halo)
    except (TypeError, ValueError):
        ok = False
    if not ok or min(parts) < 0:
        raise TinfitError(f"halo: expected four non-negative integers (top, bottom, left, right), got {halo!r}")
    top, bottom, left, right = parts
    if shape[0] - top - bottom < 2 or shape[1] - left - right < 2:
        raise TinfitError(f"halo: {tuple(parts)} leaves less than 2×2 of the {shape[0]}×{shape[1]} samples to fit")
    return top, bottom, left, right


def fill_border_nodata(z: np.ndarray, valid: np.ndarray) -> None:
    """Refills the nodata samples of each border from the nearest valid sample along that
    border (ties to the west/north), so that neighbours, which share the border but not the
    interior, agree. A border without any valid sample keeps the 2-D fill."""
    for zb, vb, _ in _borders(z, valid):
        good = np.flatnonzero(vb)
        if good.size == 0 or good.size == vb.size:
            continue
        i = np.arange(vb.size)
        right = np.clip(np.searchsorted(good, i), 0, good.size - 1)
        left = np.clip(right - 1, 0, good.size - 1)
        nearest = np.where(np.abs(good[left] - i) <= np.abs(good[right] - i), good[left], good[right])
        zb[~vb] = zb[nearest[~vb]]  # zb is a view into z


def _run(z, mask, tol, max_vertices, max_triangles, strict, progress, seeds=None, threads=None, segments=None, lock_border=False, optimize="none"):
    kw = dict(tol=tol, valid=mask, max_vertices=max_vertices, max_triangles=max_triangles, strict=strict, threads=threads, optimize=optimize)
    if seeds is not None and len(seeds):
        kw.update(seeds=seeds)
    if segments is not None and len(segments):
        kw.update(segments=segments)
    kw.update(lock_border=lock_border)
    if not progress:
        return _core.refine_grid(z, **kw)
    import sys
    import threading

    handle = _core.FitProgress()
    done = threading.Event()
    bar = threading.Thread(target=_progress_bar, args=(handle, tol, done, sys.stderr), daemon=True)
    bar.start()
    try:
        return _core.refine_grid(z, progress=handle, **kw)
    finally:
        done.set()
        bar.join()
