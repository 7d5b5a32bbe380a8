"""Cesium terrain pyramids: a geographic raster as quantized-mesh-1.0 tiles, zoom by zoom.

The tiling scheme is CesiumJS's ``GeographicTilingScheme`` (EPSG:4326): 2×1 tiles at zoom 0,
tile (z, x, y) spans 180/2^z degrees, x from −180° eastwards, y from −90° northwards (TMS).
Files are ``OUTDIR/z/x/y.terrain`` (not gzipped) and ``OUTDIR/layer.json``.

Each tile is fitted on its own regular grid of (n+1)×(n+1) samples spanning exactly the tile's
bounds, sample (i, j) at longitude −180 + (x·n + j)·step and latitude −90 + (y·n + n − i)·step
(step = 180/2^z/n), its height interpolated bilinearly from the raster. The height at a grid
point depends on its longitude and latitude alone, so neighbouring tiles share their border
samples exactly, and fitting with ``fixed_border=True`` (as ``tinfit.tiles`` does) gives both
the same border vertices: the seams are watertight. Outside the raster, and where all four
samples around a point are nodata, the height is 0 (the ellipsoid, Cesium's terrain-less globe).

The error guarantee is relative to each zoom's grid: every grid sample is within the zoom's
tolerance of the tile's TIN. A TIN triangle is flat in ECEF, so it also cuts below the curved
ellipsoid by up to R·(1 − cos(θ/2)) for a triangle θ radians across; tiles are therefore fitted
in square blocks small enough that this chord depth stays within half the tolerance, and the fit
uses the tolerance less that depth (coarse zooms thus keep enough vertices to stay round).

With normals, a border vertex's normal sums the ECEF face normals of the tile *and* of its
neighbours at that zoom (every tile is fitted once for its border sums, then again — the fit is
deterministic — to be written), in the same order from every side: shared vertices get
identical normals, and no lighting seam shows. The sums are added by the engine
``tinfit.tiles`` uses (``tinfit.normals.shared_sums``).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass

import numpy as np

from tinfit.cesium import geodesy
from tinfit.cesium.quantized_mesh import MAX, encode_tile
from tinfit.errors import TinfitError
from tinfit.fitting.border import BORDER_BAND
from tinfit.fitting.fit import fit
from tinfit.fitting.seeding import FEATURE_MODES
from tinfit.io.atomic import atomic_write
from tinfit.io.nodata import valid_mask
from tinfit.io.raster import coordinate_system, read
from tinfit.io.transform import world_transform
from tinfit.io.window import Window
from tinfit.normals import normalize, shared_sums, vertex_normal_sums
from tinfit.tiles.manifest import UNOPTIMIZED, completed, optimize_option, sha256
from tinfit.tiles.runner import run_tasks
from tinfit.validate import choice, positive, positive_int

MAX_ZOOM = 22  # 180/2^22/217 degrees ≈ 2 cm; keeps the global sample keys within 63 bits
MAX_TILES = 1_000_000
# Grid intervals per tile side, by zoom vs raster resolution: divisors of 32767 = 7·31·151, so
# that every vertex's u and v are exact multiples (u = column × 32767/n) and the grid maps to
# (u, v) affinely: no rounding moves a vertex or flips a thin triangle.
GRID_SIZES = (31, 217)
READ_LIMIT = 1 << 22  # samples read in one window; sparser needs are read row pair by row pair
CHORD_RADIUS = geodesy.A + 10_000.0  # above the highest terrain: an upper bound on chord depth
LAYER = "layer.json"


@dataclass(frozen=True)
class Source:
    """A geographic raster: its path, reading options, georeference and footprint."""
    path: str
    height: int
    width: int
    transform: tuple[float, float, float, float]  # x0, y0 (centre of the top-left sample), dx, dy: degrees
    channel: str | None = None
    nodata: float | None = None

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(west, south, east, north) of the sample centres."""
        x0, y0, dx, dy = self.transform
        return (x0, y0 - (self.height - 1) * dy, x0 + (self.width - 1) * dx, y0)

    @property
    def resolution(self) -> float:
        return min(self.transform[2], self.transform[3])


def open_source(path, *, channel=None, nodata=None, pixel_size=None, origin=None) -> Source:
    """The raster's header, if it is in longitude and latitude degrees; otherwise a one-line
    TinfitError saying why not.

    ``pixel_size`` (DX or (DX, DY)) and ``origin`` ((longitude, latitude) of the top-left
    sample), in degrees, replace those parts of a geographic raster's georeference, as ``fit``
    replaces them in a raster's own units. Both given, they place a raster that has no
    coordinate system at all (a PNG heightmap, a bare .npy) on the globe."""
    path = os.fspath(path)
    head = read(path, window=Window(0, 2, 0, 2), channel=channel, nodata=nodata)
    crs = coordinate_system(path)
    placed = pixel_size is not None and origin is not None
    if crs.kind is None and not placed:
        raise TinfitError(
            f"{path}: terrain tiles need longitude/latitude rasters; this file has no coordinate system (a GeoTIFF with a geographic GeoKey, "
            "or an SRTM .hgt), or give pixel_size and origin in degrees to place it"
        )
    if crs.kind not in (None, "geographic"):
        what = f"EPSG:{crs.epsg}" if crs.epsg else "a projected CRS"
        raise TinfitError(f"{path}: terrain tiles need longitude/latitude rasters; this one is {crs.kind} ({what}): reproject it to EPSG:4326")
    if crs.angular_unit not in (None, 9102):
        raise TinfitError(f"{path}: terrain tiles need longitude/latitude in degrees; this file's angular unit is EPSG:{crs.angular_unit}")
    if head.transform is None and not placed:
        raise TinfitError(f"{path}: a geographic raster without a geotransform (ModelPixelScale and ModelTiepoint), or give pixel_size and origin in degrees")
    h, w = head.shape_full
    tf = world_transform(head.transform, h, pixel_size=pixel_size, origin=origin)
    src = Source(path, h, w, (tf.x0, tf.y0, tf.dx, tf.dy), channel, head.nodata)
    west, south, east, north = src.bounds
    if west < -180.0 or east > 180.0 or south < -90.0 or north > 90.0:
        raise TinfitError(
            f"{path}: samples span longitudes {west:g}…{east:g} and latitudes {south:g}…{north:g}, outside −180…180 and −90…90"
        )
    return src


def natural_max_zoom(resolution: float) -> int:
    """The coarsest zoom whose 217-interval tiles are at least as fine as the raster."""
    z = max(0, math.ceil(math.log2(180.0 / (GRID_SIZES[-1] * resolution)) - 1e-9))
    return min(z, MAX_ZOOM)


def grid_size(zoom: int, resolution: float) -> int:
    """Grid intervals per tile side at a zoom: the raster samples a tile spans, rounded up to one
    of GRID_SIZES (zooms finer than the raster get smaller grids, not oversampled ones)."""
    spanned = 180.0 / (1 << zoom) / resolution
    for n in GRID_SIZES:
        if n >= spanned * (1 - 1e-9):
            return n
    return GRID_SIZES[-1]


def chord_depth(samples: int, step_deg: float) -> float:
    """Metres a flat triangle inside a square block of `samples` grid steps can sink below the
    curved surface: R·(1 − cos(θ/2)) for θ the block's diagonal (the latitude step, conservative)."""
    theta = math.radians(samples * step_deg) * math.sqrt(2.0)
    return CHORD_RADIUS * (1.0 - math.cos(theta / 2.0))


@dataclass(frozen=True)
class Zoom:
    """One level of the pyramid: grid, tolerances (in the raster's height units) and tiles."""
    zoom: int
    n: int  # grid intervals per tile side
    block: int  # fitted in blocks of block×block intervals (a divisor of n)
    tol: float  # the zoom's tolerance
    fit_tol: float  # the tolerance of each block's fit: tol less the chord depth
    chord: float  # the chord depth bound, height units
    xs: range  # the tiles' x (west to east) and y (south to north, TMS)
    ys: range

    @property
    def tiles(self) -> list[tuple[int, int]]:
        return [(x, y) for x in self.xs for y in self.ys]

    @property
    def count(self) -> int:
        return len(self.xs) * len(self.ys)

    @property
    def chord_exceeds_tol(self) -> bool:
        return self.chord > self.tol / 2

    def as_dict(self) -> dict:
        """The zoom as the manifest records it: the tiles' x and y as [first, last]."""
        return {
            "zoom": self.zoom, "n": self.n, "block": self.block, "tol": self.tol, "fit_tol": self.fit_tol,
            "chord": self.chord, "x_range": [self.xs[0], self.xs[-1]], "y_range": [self.ys[0], self.ys[-1]],
        }

    @staticmethod
    def from_dict(d: dict) -> Zoom:
        """A zoom from its manifest record (``as_dict``)."""
        rest = {k: v for k, v in d.items() if k not in ("x_range", "y_range")}
        (x0, x1), (y0, y1) = d["x_range"], d["y_range"]
        return Zoom(**rest, xs=range(x0, x1 + 1), ys=range(y0, y1 + 1))


def metres_per_sample(zoom: int, n: int) -> float:
    """Ground size of one grid step north–south (on a sphere of the equatorial radius)."""
    return geodesy.A * math.radians(180.0 / (1 << zoom) / n)


def _covering(lo: float, hi: float, origin: float, size: float, count: int) -> range:
    """The tiles of ``size`` (``count`` of them from ``origin``) that cover lo…hi; one at least."""
    first = math.floor((lo - origin) / size)
    stop = math.ceil((hi - origin) / size)
    first = max(0, min(first, count - 1))
    return range(first, max(first + 1, min(stop, count)))


def plan_zooms(src: Source, *, min_zoom=None, max_zoom=None, tol=None, tol_factor=None, z_scale=1.0) -> list[Zoom]:
    """The zooms from ``min_zoom`` (default 0) to ``max_zoom`` (default: the raster's own
    resolution), each with its grid, blocks, tolerance and the tiles covering the raster.

    The tolerance of a zoom is ``tol`` (height units) if given, else ``tol_factor`` (default
    0.5) × the metres of one grid step, converted to height units by ``z_scale``.
    """
    natural = natural_max_zoom(src.resolution)
    lo = 0 if min_zoom is None else min_zoom
    hi = natural if max_zoom is None else max_zoom
    for name, v in (("min_zoom", lo), ("max_zoom", hi)):
        if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v <= MAX_ZOOM:
            raise TinfitError(f"{name}: expected an integer from 0 to {MAX_ZOOM}, got {v!r}")
    if lo > hi:
        raise TinfitError(f"min_zoom: {lo} is above max_zoom {hi}")
    if tol is not None and tol_factor is not None:
        raise TinfitError("tol and tol_factor: give one or the other")
    if tol is not None:
        tol = positive("tol", tol)
    factor = positive("tol_factor", 0.5 if tol_factor is None else tol_factor)
    z_scale = positive("z_scale", z_scale)
    west, south, east, north = src.bounds
    zooms = []
    for z in range(lo, hi + 1):
        n = grid_size(z, src.resolution)
        step = 180.0 / (1 << z) / n
        tol_m = tol * z_scale if tol is not None else factor * metres_per_sample(z, n)
        fitting = [b for b in range(n, 0, -1) if n % b == 0 and chord_depth(b, step) <= tol_m / 2]
        block = fitting[0] if fitting else 1
        chord_m = chord_depth(block, step)
        fit_m = tol_m - chord_m if chord_m <= tol_m / 2 else tol_m / 2
        size = 180.0 / (1 << z)
        if z == 0:  # CesiumJS always loads both root tiles
            xr, yr = range(2), range(1)
        else:
            xr = _covering(west, east, -180.0, size, 2 << z)
            yr = _covering(south, north, -90.0, size, 1 << z)
        zooms.append(Zoom(z, n, block, tol_m / z_scale, fit_m / z_scale, chord_m / z_scale, xr, yr))
    count = sum(zm.count for zm in zooms)
    if count > MAX_TILES:
        raise TinfitError(f"max_zoom: {hi} makes {count} tiles (more than {MAX_TILES}); choose a coarser one (the raster's own is {natural})")
    return zooms


def tile_file(zoom: int, x: int, y: int) -> str:
    return f"{zoom}/{x}/{y}.terrain"


# --- heights on a tile's grid ------------------------------------------------------------


def grid_lonlat(zoom: int, x: int, y: int, n: int, margin: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Longitudes of the grid's columns (west→east) and latitudes of its rows (north→south),
    with ``margin`` more on each side (the halo of the border rule).

    Each is −180 (or −90) plus a global sample index times the zoom's step, the same
    expression on the same integers from both sides of a border: the very same numbers."""
    step = 180.0 / (1 << zoom) / n
    lon = -180.0 + (x * n + np.arange(-margin, n + 1 + margin)) * step
    lat = -90.0 + ((y + 1) * n - np.arange(-margin, n + 1 + margin)) * step
    return lon, lat


def _axis(pos: np.ndarray, count: int):
    """Raster cells (index of the lower sample, fraction) for fractional positions; `inside`
    marks the positions within the samples' span."""
    inside = (pos >= -1e-9) & (pos <= count - 1 + 1e-9)
    p = np.clip(pos, 0.0, count - 1.0)
    i0 = np.minimum(np.floor(p).astype(np.int64), count - 2)
    return i0, p - i0, inside


def _read_samples(src: Source, rows: np.ndarray, cols: np.ndarray):
    """Heights and validity of the raster at rows × cols (sorted unique indices), reading one
    window when it is small, else the needed rows in runs (coarse zooms of big rasters)."""

    def covering(rs) -> Window:
        """The window of rows rs[0] … rs[-1] and of every needed column."""
        return Window(int(rs[0]), int(rs[-1]) + 1, int(cols[0]), int(cols[-1]) + 1)

    def heights(win: Window):
        r = read(src.path, window=win, channel=src.channel, nodata=src.nodata)
        return r.z, valid_mask(r.z, r.nodata)

    whole = covering(rows)
    if whole.shape[0] * whole.shape[1] <= READ_LIMIT:
        z, ok = heights(whole)
        pick = np.ix_(rows - whole.row0, cols - whole.col0)
        return z[pick].astype(np.float64), ok[pick]
    breaks = np.flatnonzero(np.diff(rows) > 1) + 1
    zs, oks = [], []
    for run in np.split(rows, breaks):
        z, ok = heights(covering(run))
        zs.append(z[:, cols - whole.col0].astype(np.float64))
        oks.append(ok[:, cols - whole.col0])
    return np.vstack(zs), np.vstack(oks)


def tile_heights(src: Source, zoom: int, x: int, y: int, n: int, margin: int = 0) -> np.ndarray:
    """(n+1, n+1) float64 heights (raster units) of the tile's grid, row 0 at the north, with
    ``margin`` more rows and columns on each side: bilinear between the four samples around
    each point, renormalised over the valid ones; 0 outside the raster and where all four are
    nodata."""
    lon, lat = grid_lonlat(zoom, x, y, n, margin)
    x0, y0, dx, dy = src.transform
    ci, cf, c_in = _axis((lon - x0) / dx, src.width)
    ri, rf, r_in = _axis((y0 - lat) / dy, src.height)
    out = np.zeros((n + 1 + 2 * margin, n + 1 + 2 * margin))
    if not c_in.any() or not r_in.any():
        return out
    ci, cf, ri, rf = ci[c_in], cf[c_in], ri[r_in], rf[r_in]
    rows = np.unique(np.concatenate([ri, ri + 1]))
    cols = np.unique(np.concatenate([ci, ci + 1]))
    z, ok = _read_samples(src, rows, cols)
    r_a, c_a = np.searchsorted(rows, ri), np.searchsorted(cols, ci)
    corners = [(r_a, c_a), (r_a, c_a + 1), (r_a + 1, c_a), (r_a + 1, c_a + 1)]
    v = [z[np.ix_(r, c)] for r, c in corners]
    good = [ok[np.ix_(r, c)] for r, c in corners]
    fr, fc = rf[:, None], cf[None, :]
    top = v[0] + fc * (v[1] - v[0])
    bottom = v[2] + fc * (v[3] - v[2])
    h = top + fr * (bottom - top)
    all_good = good[0] & good[1] & good[2] & good[3]
    if not all_good.all():
        weights = [(1 - fr) * (1 - fc), (1 - fr) * fc, fr * (1 - fc), fr * fc]
        num = sum(np.where(g, w * vi, 0.0) for g, w, vi in zip(good, weights, v))
        den = sum(np.where(g, w, 0.0) for g, w in zip(good, weights))
        with np.errstate(invalid="ignore", divide="ignore"):
            partial = np.where(den > 0, num / den, 0.0)
        h = np.where(all_good, h, partial)
    out[np.ix_(r_in, c_in)] = h
    return out


# --- fitting ----------------------------------------------------------------------------


@dataclass(frozen=True)
class TileMesh:
    """A fitted tile: grid positions (column, row; row 0 at the north), triangles
    counter-clockwise seen from above, heights in raster units, the fit's worst error."""
    grid: np.ndarray  # (N, 2) int64
    triangles: np.ndarray  # (M, 3) int64
    heights: np.ndarray  # (N,) float64
    max_error: float


def full_grid(z: np.ndarray) -> TileMesh:
    """Every sample a vertex, two triangles a cell (blocks of one interval: nothing to fit)."""
    n = z.shape[0] - 1
    r, c = np.divmod(np.arange((n + 1) ** 2), n + 1)
    cell = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    sw, se, nw, ne = cell + n + 1, cell + n + 2, cell, cell + 1  # rows grow southwards
    triangles = np.vstack([np.column_stack([sw, se, ne]), np.column_stack([sw, ne, nw])])
    return TileMesh(np.column_stack([c, r]), triangles, z.ravel().copy(), 0.0)


def fit_grid(
    z: np.ndarray, tol: float, block: int, optimize: str | None = None, margin: int = 0, features: str = "none", strict: bool = False,
    threads: int = 1,
) -> TileMesh:
    """Fits an (n+1)² grid in block×block pieces, each seam-compatibly, merged into one mesh;
    ``optimize``: the optimizer level of every piece (default: the fit's); ``features``: the
    Section 4.4 seeding of every piece (``fit``'s: those on a piece's border are left out, so
    the seams stay the border rule's); ``strict``: the invariant checker on every piece;
    ``threads``: of every piece's fit (the same mesh for any number). ``z``
    may carry ``margin`` more samples on each side (of the same global lattice): each piece then
    gets a halo of up to ``BORDER_BAND`` of them, so its border triangles are well shaped."""
    n = z.shape[0] - 1 - 2 * margin
    if block == 1:
        return full_grid(z[margin : margin + n + 1, margin : margin + n + 1])
    k = min(margin, BORDER_BAND)
    grids, tris, worst, offset = [], [], 0.0, 0
    for i0 in range(0, n, block):
        for j0 in range(0, n, block):
            # block + 1 samples a side (neighbouring pieces share one), and k more around.
            core = Window.at((margin + i0, margin + j0), (block + 1, block + 1))
            piece = z[core.grow(k).slices]
            halo = {"halo": (k, k, k, k)} if k else {}
            # A level piece (the ellipsoid outside the raster, most of a coarse zoom) has no
            # landforms: its extraction, which costs more than its fit, would find none.
            seeding = features if features != "none" and np.ptp(z[core.slices]) > 0 else "none"
            tin = fit(
                piece, tol=tol, fixed_border=True, threads=threads, features=seeding, strict=strict, **halo,
                **({} if optimize is None else {"optimize": optimize}),
            )
            grids.append(tin.grid.astype(np.int64) + (j0, i0))
            tris.append(tin.triangles.astype(np.int64) + offset)
            offset += len(tin.grid)
            worst = max(worst, tin.report.max_error)
    grid = np.vstack(grids)
    _, first, inverse = np.unique(grid[:, 1] * (n + 1) + grid[:, 0], return_index=True, return_inverse=True)
    merged = grid[first]
    return TileMesh(merged, inverse.ravel()[np.vstack(tris)], z[margin + merged[:, 1], margin + merged[:, 0]], worst)


def _source(task: dict) -> Source:
    return Source(task["input"], task["shape"][0], task["shape"][1], tuple(task["transform"]), task.get("channel"), task.get("nodata"))


def fit_tile(task: dict) -> TileMesh:
    """The TIN of one tile of a pyramid task (deterministic: the same task, the same mesh)."""
    margin = BORDER_BAND if task["block"] > 1 else 0
    z = tile_heights(_source(task), task["zoom"], task["x"], task["y"], task["n"], margin)
    return fit_grid(
        z, task["fit_tol"], task["block"], optimize=task.get("optimize", UNOPTIMIZED), margin=margin,
        features=task.get("features", "none"), strict=bool(task.get("strict", False)), threads=task.get("threads", 1),
    )


def _geometry(task: dict, mesh: TileMesh):
    """Longitude, latitude, metres and ECEF of the mesh's vertices; their global sample keys."""
    zoom, x, y, n = task["zoom"], task["x"], task["y"], task["n"]
    c, r = mesh.grid[:, 0], mesh.grid[:, 1]
    columns, rows = grid_lonlat(zoom, x, y, n)  # where tile_heights sampled them
    lon, lat = columns[c], rows[r]
    gx, gy = x * n + c, (y + 1) * n - r
    metres = mesh.heights * task.get("z_scale", 1.0)
    keys = np.column_stack([gx, gy]).astype(np.float64)  # exact: below 2^53 at every zoom
    return lon, lat, metres, geodesy.ecef(lon, lat, metres), keys


def _on_border(mesh: TileMesh, n: int) -> np.ndarray:
    c, r = mesh.grid[:, 0], mesh.grid[:, 1]
    return (c == 0) | (c == n) | (r == 0) | (r == n)


def border_sums(task: dict) -> dict:
    """Phase 1 of a pyramid with normals: the tile's own area-weighted ECEF face-normal sums at
    its border vertices, keyed by global sample (runs in a worker)."""
    out = {k: task[k] for k in ("file", "zoom", "x", "y")}
    try:
        mesh = fit_tile(task)
        *_, points, keys = _geometry(task, mesh)
        border = _on_border(mesh, task["n"])
        out.update(status="ok", keys=keys[border], sums=vertex_normal_sums(points, mesh.triangles)[border])
    except TinfitError as exc:
        out.update(status="failed", error=str(exc))
    return out


def seamless_normals(task: dict, mesh: TileMesh, lon, lat, points, keys) -> np.ndarray:
    """Unit ECEF normals: own faces inside; on the border, the partial sums of the tile and its
    neighbours (``task["border_parts"]``, in (x, y) order, the tile's own among them) added by
    ``tinfit.normals.shared_sums``, as ``tinfit.tiles`` does."""
    sums = vertex_normal_sums(points, mesh.triangles)
    border = _on_border(mesh, task["n"])
    own = task["border_own"]
    if not np.array_equal(task["border_parts"][own][0], keys[border]):
        raise TinfitError(f"tile {task['file']}: its border vertices differ from phase 1's (internal)")
    sums[border] = shared_sums(keys[border], task["border_parts"])
    return normalize(sums, geodesy.up(lon, lat))  # a vertex without area around it (a pole) points up


def write_tile(task: dict) -> dict:
    """Fits one tile, encodes it, writes ``OUTDIR/z/x/y.terrain`` atomically and returns its
    manifest entry (runs in a worker; a user error comes back as a failed entry)."""
    entry = {k: task[k] for k in ("file", "zoom", "x", "y")}
    try:
        if task.get("error"):
            raise TinfitError(task["error"])
        mesh = fit_tile(task)
        n = task["n"]
        lon, lat, metres, points, keys = _geometry(task, mesh)
        normals = seamless_normals(task, mesh, lon, lat, points, keys) if task.get("normals") else None
        c, r = mesh.grid[:, 0], mesh.grid[:, 1]
        data = encode_tile(
            u=c * (MAX // n),  # exact: n divides 32767, so 0 and n are 0 and 32767
            v=(n - r) * (MAX // n),
            heights=metres,
            triangles=mesh.triangles,
            lon=lon,
            lat=lat,
            normals=normals,
        )
        out = os.path.join(task["outdir"], task["file"])
        os.makedirs(os.path.dirname(out), exist_ok=True)
        with atomic_write(out, "wb") as f:
            f.write(data)
        entry.update(
            status="ok",
            vertices=len(mesh.grid),
            triangles=len(mesh.triangles),
            max_error=mesh.max_error,
            tol=task["tol"],
            bytes=len(data),
            sha256=sha256(out),
        )
    except TinfitError as exc:
        entry.update(status="failed", error=str(exc))
    except OSError as exc:
        entry.update(status="failed", error=f"{task['file']}: cannot write ({exc.strerror})")
    return entry


# --- the pyramid ------------------------------------------------------------------------


def available_ranges(tiles, max_zoom: int) -> list[list[dict]]:
    """layer.json's ``available``: per zoom 0…max_zoom, rectangles {startX, startY, endX, endY}
    (inclusive, TMS y) covering exactly the given (zoom, x, y) tiles."""
    levels: list[list[dict]] = [[] for _ in range(max_zoom + 1)]
    by_zoom: dict[int, set] = {}
    for z, x, y in tiles:
        by_zoom.setdefault(z, set()).add((x, y))
    for z, cells in sorted(by_zoom.items()):
        runs: dict[tuple[int, int], list[int]] = {}  # (startX, endX) → rows having that run
        for y in sorted({y for _, y in cells}):
            xs = sorted(x for x, yy in cells if yy == y)
            start = xs[0]
            for a, b in zip(xs, xs[1:] + [None]):
                if b != a + 1:
                    runs.setdefault((start, a), []).append(y)
                    start = b
        for (sx, ex), ys in sorted(runs.items()):
            first = ys[0]
            for a, b in zip(ys, ys[1:] + [None]):
                if b != a + 1:
                    levels[z].append({"startX": sx, "startY": first, "endX": ex, "endY": a})
                    first = b
    return levels


def layer_json(src: Source, zooms: list[Zoom], normals: bool, name: str) -> dict:
    """The TileJSON 2.1.0 manifest CesiumJS's ``CesiumTerrainProvider`` reads first."""
    tiles = [(zm.zoom, x, y) for zm in zooms for x, y in zm.tiles]
    doc = {
        "tilejson": "2.1.0",
        "name": name,
        "description": "tinfit quantized-mesh terrain",
        "version": "1.0.0",
        "format": "quantized-mesh-1.0",
        "attribution": "",
        "scheme": "tms",
        "tiles": ["{z}/{x}/{y}.terrain?v={version}"],
        "projection": "EPSG:4326",
        "bounds": [float(b) for b in src.bounds],
        "minzoom": zooms[0].zoom,
        "maxzoom": zooms[-1].zoom,
        "available": available_ranges(tiles, zooms[-1].zoom),
    }
    if normals:
        doc["extensions"] = ["octvertexnormals"]
    return doc


def pyramid_tasks(
    src: Source, zooms: list[Zoom], outdir: str, *, normals: bool, z_scale: float = 1.0, optimize: str | None = None,
    features: str | None = None, strict: bool = False, pixel_size=None, origin=None, threads: int | None = None,
) -> tuple[list[dict], dict]:
    """One task per tile, and the run's options as the manifest records them. ``optimize``: the
    optimizer level of every fit (default: the fit's), recorded unless greedy only;
    ``features``: the Section 4.4 seeding of every block fit, and ``strict``: its invariant
    checker, each recorded when asked for; ``pixel_size`` and ``origin``: what placed ``src``
    (``open_source``), recorded when given, so that a run placed otherwise is not resumed;
    ``threads``: of every fit (default 1: the parallelism is across tiles), not recorded (it
    never changes a tile)."""
    level = optimize_option(optimize)
    features = "none" if features is None else choice("features", features, FEATURE_MODES)
    options = {
        "input": os.path.abspath(src.path),
        "format": "terrain",
        "normals": bool(normals),
        "z_scale": z_scale,
        "channel": src.channel,
        "nodata": src.nodata,
        "zooms": [zm.as_dict() for zm in zooms],
    }
    common = {
        "input": os.path.abspath(src.path),
        "outdir": os.path.abspath(outdir),
        "shape": [src.height, src.width],
        "transform": list(src.transform),
        "channel": src.channel,
        "nodata": src.nodata,
        "z_scale": z_scale,
        "normals": bool(normals),
    }
    if level != UNOPTIMIZED:  # absent: greedy only, as before the optimizer (those runs still resume)
        options["optimize"] = common["optimize"] = level
    # Absent unless asked for, so that runs made before these knobs still resume.
    if features != "none":
        options["features"] = common["features"] = features
    if strict:
        options["strict"] = common["strict"] = True
    if threads is not None:
        common["threads"] = positive_int("threads", threads)
    for name, value in (("pixel_size", pixel_size), ("origin", origin)):
        if value is not None:
            options[name] = [float(v) for v in (value if isinstance(value, (list, tuple)) else [value])]
    tasks = [
        {**common, "file": tile_file(zm.zoom, x, y), "zoom": zm.zoom, "x": x, "y": y, "n": zm.n, "block": zm.block, "tol": zm.tol, "fit_tol": zm.fit_tol}
        for zm in zooms
        for x, y in zm.tiles
    ]
    return tasks, options


def _neighbours(task: dict) -> list[tuple[int, int, int]]:
    z, x, y = task["zoom"], task["x"], task["y"]
    return [(z, x + i, y + j) for i in (-1, 0, 1) for j in (-1, 0, 1)]


def run_pyramid(
    src: Source, zooms: list[Zoom], outdir: str, *, normals: bool, z_scale: float = 1.0, optimize: str | None = None,
    features: str | None = None, strict: bool = False, pixel_size=None, origin=None, threads: int | None = None, make_executor, progress=None,
) -> list[dict]:
    """Writes the pyramid into ``outdir`` (which must exist): the tiles not already complete in
    its manifest, then ``layer.json`` once every tile is. Returns the manifest entries. The
    options are ``pyramid_tasks``'s.

    ``make_executor()`` gives a fresh executor per phase (a Dask client closes after its map).
    """
    tasks, options = pyramid_tasks(
        src, zooms, outdir, normals=normals, z_scale=z_scale, optimize=optimize, features=features, strict=strict,
        pixel_size=pixel_size, origin=origin, threads=threads,
    )
    if normals:
        done = completed(outdir, options)
        by_key = {(t["zoom"], t["x"], t["y"]): t for t in tasks}
        todo = [t for t in tasks if t["file"] not in done]
        needed = sorted({k for t in todo for k in _neighbours(t) if k in by_key})
        results = {(r["zoom"], r["x"], r["y"]): r for r in make_executor().map_unordered(border_sums, [by_key[k] for k in needed])}
        failed = {k: r["error"] for k, r in results.items() if r["status"] != "ok"}
        for t in todo:
            bad = [failed[k] for k in _neighbours(t) if k in failed]
            if bad:
                t["error"] = bad[0] if (t["zoom"], t["x"], t["y"]) in failed else f"a neighbouring tile failed: {bad[0]}"
            else:
                # The tile's and its neighbours' border sums, in (x, y) order (as _neighbours
                # lists them), for shared_sums to add in the same order from every side.
                around = [k for k in _neighbours(t) if k in results]
                t["border_parts"] = [(results[k]["keys"], results[k]["sums"]) for k in around]
                t["border_own"] = around.index((t["zoom"], t["x"], t["y"]))
    entries = run_tasks(tasks, options, outdir, make_executor(), write_tile, progress)
    if all(e.get("status") == "ok" for e in entries):
        doc = layer_json(src, zooms, normals, os.path.splitext(os.path.basename(src.path))[0])
        with atomic_write(os.path.join(outdir, LAYER), "wb") as f:
            f.write(json.dumps(doc, indent=1).encode())
    return entries
