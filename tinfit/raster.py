"""Heightfield rasters: reading every common DEM format without GDAL, whole or by window.

A ``Raster`` is an H×W array of heights (row 0 at the top), its nodata sentinel and its
georeference. ``read(path, window=...)`` picks the format by content (magic bytes), then by
suffix:

- OpenEXR (half or float; channel Z, Y, R, … or ``channel=``) and PNG (8/16-bit), and TIFF
  pixels, through OpenImageIO — windows are read as scanline ranges or aligned tiles;
- TIFF/GeoTIFF georeference and GDAL_NODATA through tifffile;
- SRTM ``.hgt`` (big-endian int16, size from the file length, −32768 = nodata), memory-mapped;
- ESRI ASCII grid ``.asc`` (header with NODATA_value), rows of a window parsed alone;
- ``.npy``, memory-mapped.

A window is ``(row0, row1, col0, col1)``, half-open, in samples.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, replace

import numpy as np

from tinfit.errors import TinfitError


@dataclass(frozen=True)
class Transform:
    """Where samples lie in the world: (x0, y0) is the centre of the top-left sample of the whole
    raster, dx and dy the (positive) sample spacing, and (row0, col0) the position of a window in
    that raster (0, 0 for the whole). Sample (r, c) of the window lies at

        X = x0 + (col0 + c)·dx,   Y = y0 − (row0 + r)·dy,

    computed from the *global* sample index in this one order of float64 operations (``x``,
    ``y``), so a sample has bit-identical coordinates in every window that holds it: the seams
    of neighbouring tiles match exactly."""

    x0: float
    y0: float
    dx: float
    dy: float
    row0: int = 0
    col0: int = 0

    def __post_init__(self):
        for name in ("row0", "col0"):
            v = getattr(self, name)
            if isinstance(v, bool) or not float(v).is_integer():
                raise TinfitError(f"transform: {name} is a whole number of samples, got {v!r}")
            object.__setattr__(self, name, int(v))

    @staticmethod
    def default(height: int, dx: float = 1.0, dy: float = 1.0) -> "Transform":
        """No georeference (DESIGN §2): the bottom-left sample at the world origin, Y northwards;
        with unit spacing y0 = H − 1, with a pixel size y0 = (H − 1)·dy."""
        return Transform(0.0, (height - 1) * float(dy), float(dx), float(dy))

    @staticmethod
    def parse(value) -> "Transform":
        """A Transform, a 4-tuple (x0, y0, dx, dy), or a GDAL geotransform (6 numbers, no rotation,
        GDAL's origin being the top-left *corner*)."""
        if isinstance(value, Transform):
            return value
        try:
            v = [float(x) for x in value]
        except (TypeError, ValueError):
            raise TinfitError(f"transform: expected (x0, y0, dx, dy) or a GDAL 6-tuple, got {value!r}") from None
        if len(v) == 6:
            if v[2] != 0 or v[4] != 0:
                raise TinfitError("transform: rotated geotransforms are not supported")
            v = [v[0] + v[1] / 2, v[3] + v[5] / 2, v[1], -v[5]]
        if len(v) != 4 or not all(math.isfinite(x) for x in v) or v[2] <= 0 or v[3] <= 0:
            raise TinfitError(f"transform: expected finite (x0, y0, dx, dy) with dx, dy > 0, got {value!r}")
        return Transform(*v)

    def to_world(self, col, row) -> tuple[np.ndarray, np.ndarray]:
        """World (X, Y) of the window's grid points (column, row), as float64; for whole samples
        the same bits as ``x`` and ``y``."""
        c = np.asarray(col, dtype=np.float64)
        r = np.asarray(row, dtype=np.float64)
        return self.x0 + (self.col0 + c) * self.dx, self.y0 - (self.row0 + r) * self.dy

    def window(self, row0: int, col0: int) -> "Transform":
        """The transform of a window starting at (row0, col0) of this one's samples."""
        return replace(self, row0=self.row0 + int(row0), col0=self.col0 + int(col0))

    def x(self, col):
        """World X of the window's column(s) ``col`` (integers)."""
        return self.x0 + (self.col0 + np.asarray(col, dtype=np.int64)).astype(np.float64) * self.dx

    def y(self, row):
        """World Y of the window's row(s) ``row`` (integers)."""
        return self.y0 - (self.row0 + np.asarray(row, dtype=np.int64)).astype(np.float64) * self.dy

    def column(self, x):
        """The window column (a float) at world X: the inverse of ``x``."""
        return (np.asarray(x, dtype=np.float64) - self.x0) / self.dx - self.col0

    def row(self, y):
        """The window row (a float) at world Y: the inverse of ``y``."""
        return (self.y0 - np.asarray(y, dtype=np.float64)) / self.dy - self.row0

    def with_pixel_size(self, dx: float, dy: float) -> "Transform":
        return replace(self, dx=float(dx), dy=float(dy))

    def with_origin(self, x0: float, y0: float) -> "Transform":
        return replace(self, x0=float(x0), y0=float(y0))


def world_transform(georeference, full_height: int, *, offset=(0, 0), pixel_size=None, origin=None, names=("pixel_size", "origin")) -> Transform:
    """The transform a fit uses: the file's georeference (already placed at its window), or the
    default of DESIGN §2 for the whole raster shifted to the window at ``offset`` (row0, col0);
    then ``pixel_size`` (DX or (DX, DY)) and ``origin`` ((X, Y) of the whole raster's top-left
    sample) replace what they name. Without a georeference the pixel size scales the default,
    so the raster still sits on the origin with Y northwards: y0 = (H − 1)·DY. ``names``: how
    error messages call the two options (keywords, or the CLI's flags)."""
    ps_name, origin_name = names
    dx = dy = None
    if pixel_size is not None:
        ps = [pixel_size] if isinstance(pixel_size, (int, float)) else list(pixel_size)
        if len(ps) not in (1, 2):
            raise TinfitError(f"{ps_name}: expected DX or DX DY, got {pixel_size!r}")
        try:
            dx, dy = float(ps[0]), float(ps[-1])
        except (TypeError, ValueError):
            raise TinfitError(f"{ps_name}: expected numbers, got {pixel_size!r}") from None
        if not (math.isfinite(dx) and math.isfinite(dy) and dx > 0 and dy > 0):
            raise TinfitError(f"{ps_name}: expected positive sizes, got {pixel_size!r}")
    if georeference is not None:
        tf = Transform.parse(georeference)
        if dx is not None:
            tf = tf.with_pixel_size(dx, dy)
    else:
        tf = Transform.default(full_height, *((dx, dy) if dx is not None else ())).window(*offset)
    if origin is not None:
        try:
            ox, oy = (float(v) for v in origin)
        except (TypeError, ValueError):
            raise TinfitError(f"{origin_name}: expected X Y, got {origin!r}") from None
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise TinfitError(f"{origin_name}: expected finite X Y, got {origin!r}")
        tf = tf.with_origin(ox, oy)
    return tf


GRID_SLACK = 1e-6  # samples: origins this close to a whole number of samples apart are one grid


def common_grid(transforms: list) -> list:
    """The transforms of separate rasters (``None`` for one without a georeference), those that
    lie on one sample grid re-expressed on it: the same (x0, y0) for all (the westernmost and
    northernmost origins among them) and each raster's integer offset (row0, col0) in that grid.
    Rasters share a grid when their pixel sizes are equal and their top-left samples lie a whole
    number of samples apart (to ``GRID_SLACK`` of a sample, which absorbs the rounding of
    georeferences computed separately). A sample then has the same world coordinates in every
    raster that holds it, bit for bit, whatever the rounding of each file's own origin."""
    clusters: list[list[int]] = []
    present = [i for i, t in enumerate(transforms) if t is not None]
    for i in sorted(present, key=lambda i: (float(transforms[i].x(0)), -float(transforms[i].y(0)), i)):
        t = transforms[i]
        for members in clusters:
            ref = transforms[members[0]]
            if (t.dx, t.dy) == (ref.dx, ref.dy) and _whole((t.x(0) - ref.x(0)) / t.dx) and _whole((ref.y(0) - t.y(0)) / t.dy):
                members.append(i)
                break
        else:
            clusters.append([i])
    out = list(transforms)
    for members in clusters:
        if len(members) < 2:
            continue
        x0 = min(float(transforms[i].x(0)) for i in members)
        y0 = max(float(transforms[i].y(0)) for i in members)
        for i in members:
            t = transforms[i]
            col0, row0 = round((float(t.x(0)) - x0) / t.dx), round((y0 - float(t.y(0))) / t.dy)
            out[i] = Transform(x0, y0, t.dx, t.dy, row0, col0)
    return out


def _whole(samples) -> bool:
    return abs(float(samples) - round(float(samples))) <= GRID_SLACK


@dataclass(frozen=True)
class Raster:
    z: np.ndarray
    transform: Transform | None = None
    nodata: float | None = None
    path: str | None = None
    shape_full: tuple[int, int] | None = None  # the whole file's (H, W) when z is a window
    offset: tuple[int, int] = (0, 0)  # (row0, col0) of the window in the whole file

    @property
    def shape(self) -> tuple[int, int]:
        return self.z.shape

    @property
    def valid(self) -> np.ndarray:
        """The mask of valid samples: finite and not the nodata sentinel."""
        return valid_mask(self.z, self.nodata)


def valid_mask(z: np.ndarray, nodata=None) -> np.ndarray:
    """Valid samples: finite, and not equal to the nodata sentinel (NaN sentinels mean NaN)."""
    valid = np.isfinite(z)
    if nodata is not None and not (isinstance(nodata, float) and math.isnan(nodata)):
        # Floats: the sentinel as the file's type stores it; integers: compare exactly.
        valid &= z != (z.dtype.type(nodata) if z.dtype.kind == "f" else nodata)
    return valid


def _magic(path: str) -> str | None:
    with open(path, "rb") as f:
        head = f.read(16)
    if head.startswith(b"\x76\x2f\x31\x01"):
        return "exr"
    if head[:4] in (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+"):
        return "tiff"
    if head.startswith(b"\x89PNG"):
        return "png"
    if head.startswith(b"\x93NUMPY"):
        return "npy"
    if re.match(rb"\s*ncols\b", head, re.IGNORECASE):
        return "asc"
    return None


SUFFIXES = {".exr": "exr", ".tif": "tiff", ".tiff": "tiff", ".png": "png", ".npy": "npy", ".asc": "asc", ".hgt": "hgt"}


def detect_format(path: str) -> str:
    kind = _magic(path)
    if kind is None:
        kind = SUFFIXES.get(os.path.splitext(path)[1].lower())
    if kind is None:
        raise TinfitError(f"{path}: not a heightfield this tool reads (EXR, TIFF, PNG, .hgt, .asc, .npy)")
    return kind


def read(path, *, window=None, channel: str | None = None, nodata=None) -> Raster:
    """Reads a heightfield (or a window of it) with its georeference and nodata value."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise TinfitError(f"{path}: no such file")
    if os.path.isdir(path):
        raise TinfitError(f"{path}: is a directory, not a heightfield")
    try:
        kind = detect_format(path)
        reader = {"exr": _read_oiio, "tiff": _read_tiff, "png": _read_oiio, "npy": _read_npy, "asc": _read_asc, "hgt": _read_hgt}[kind]
        r = reader(path, window, channel)
    except TinfitError:
        raise
    except (OSError, ValueError, EOFError, IndexError, KeyError, RuntimeError) as exc:
        raise TinfitError(f"{path}: cannot read ({' '.join(str(exc).split())})") from None
    if nodata is not None:
        r = replace(r, nodata=float(nodata))
    if r.z.ndim != 2 or r.z.shape[0] < 2 or r.z.shape[1] < 2:
        raise TinfitError(f"{path}: expected a raster of at least 2×2 samples, got {'×'.join(map(str, r.z.shape))}")
    return r


def _window(shape, window):
    h, w = shape
    if window is None:
        return 0, h, 0, w
    r0, r1, c0, c1 = (int(v) for v in window)
    if not (0 <= r0 < r1 <= h and 0 <= c0 < c1 <= w):
        raise TinfitError(f"window {window} lies outside the {h}×{w} raster")
    return r0, r1, c0, c1


def _finish(path, z, full_shape, win, transform, nodata):
    r0, _, c0, _ = win
    tf = transform.window(r0, c0) if transform is not None else None
    return Raster(np.ascontiguousarray(z), tf, nodata, path, full_shape, (r0, c0))


def _read_npy(path, window, channel):
    a = np.load(path, mmap_mode="r", allow_pickle=False)
    if a.ndim != 2:
        raise TinfitError(f"{path}: expected a 2-D array, got shape {a.shape}")
    win = _window(a.shape, window)
    r0, r1, c0, c1 = win
    return _finish(path, np.array(a[r0:r1, c0:c1]), a.shape, win, None, None)


_HGT_NAME = re.compile(r"([NS])(\d{2})([EW])(\d{3})", re.IGNORECASE)


def _read_hgt(path, window, channel):
    size = os.path.getsize(path)
    n = math.isqrt(size // 2)
    if n < 2 or 2 * n * n != size:
        raise TinfitError(f"{path}: an .hgt file holds n×n big-endian int16 samples; {size} bytes is not that")
    a = np.memmap(path, dtype=">i2", mode="r", shape=(n, n))
    win = _window(a.shape, window)
    r0, r1, c0, c1 = win
    tf = None
    m = _HGT_NAME.search(os.path.basename(path))
    if m:
        lat = int(m.group(2)) * (1 if m.group(1).upper() == "N" else -1)
        lon = int(m.group(4)) * (1 if m.group(3).upper() == "E" else -1)
        step = 1.0 / (n - 1)
        tf = Transform(float(lon), float(lat + 1), step, step)
    z = np.asarray(a[r0:r1, c0:c1]).astype(np.int16)
    return _finish(path, z, (n, n), win, tf, -32768.0)


def _read_asc(path, window, channel):
    header = {}
    with open(path, "r", encoding="ascii", errors="replace") as f:
        while True:
            pos = f.tell()
            line = f.readline()
            if not line:
                break
            parts = line.split()
            if len(parts) == 2 and re.match(r"[a-zA-Z_]+$", parts[0]):
                header[parts[0].lower()] = parts[1]
            else:
                f.seek(pos)
                break
        try:
            h, w = int(header["nrows"]), int(header["ncols"])
            cell = float(header["cellsize"])
        except (KeyError, ValueError):
            raise TinfitError(f"{path}: ESRI ASCII grid header lacks nrows, ncols or cellsize") from None
        win = _window((h, w), window)
        r0, r1, c0, c1 = win
        rows = []
        for i, line in enumerate(f):
            if i >= r1:
                break
            if i >= r0:
                vals = np.array(line.split(), dtype=np.float64)
                if vals.size != w:
                    raise TinfitError(f"{path}: row {i} has {vals.size} values, expected {w}")
                rows.append(vals[c0:c1])
    if len(rows) != r1 - r0:
        raise TinfitError(f"{path}: truncated: expected {h} rows")
    if "xllcenter" in header:
        x0 = float(header["xllcenter"])
    else:
        x0 = float(header.get("xllcorner", 0.0)) + cell / 2
    if "yllcenter" in header:
        y0 = float(header["yllcenter"]) + (h - 1) * cell
    else:
        y0 = float(header.get("yllcorner", 0.0)) + h * cell - cell / 2
    nodata = float(header["nodata_value"]) if "nodata_value" in header else None
    return _finish(path, np.vstack(rows), (h, w), win, Transform(x0, y0, cell, cell), nodata)


def _oiio():
    try:
        import OpenImageIO as oiio
    except ImportError:
        raise TinfitError("reading EXR, PNG and TIFF needs OpenImageIO: pip install openimageio") from None
    return oiio


def _pick_channel(path, names, channel):
    if channel is not None:
        if channel not in names:
            raise TinfitError(f"{path}: no channel {channel!r} (channels: {', '.join(names)})")
        return names.index(channel)
    for want in ("Z", "Y", "R", "elevation", "height"):
        if want in names:
            return names.index(want)
    return 0


def _read_oiio(path, window, channel, transform=None, nodata=None):
    oiio = _oiio()
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise TinfitError(f"{path}: cannot read ({' '.join(oiio.geterror().split())})")
    try:
        spec = inp.spec()
        full = (spec.height, spec.width)
        win = _window(full, window)
        r0, r1, c0, c1 = win
        ch = _pick_channel(path, list(spec.channelnames), channel)
        fmt = spec.format
        if spec.tile_width > 0:
            tw, th = spec.tile_width, spec.tile_height
            ax0, ay0 = (c0 // tw) * tw, (r0 // th) * th
            ax1, ay1 = min(-(-c1 // tw) * tw, spec.width), min(-(-r1 // th) * th, spec.height)
            a = inp.read_tiles(0, 0, spec.x + ax0, spec.x + ax1, spec.y + ay0, spec.y + ay1, 0, 1, ch, ch + 1, fmt)
            off = (r0 - ay0, c0 - ax0)
        else:
            a = inp.read_scanlines(0, 0, spec.y + r0, spec.y + r1, 0, ch, ch + 1, fmt)
            off = (0, c0)
        if a is None or (hasattr(a, "size") and a.size == 0):
            why = " ".join(oiio.geterror().split()) or "corrupt data"
            raise TinfitError(f"{path}: cannot read rows {r0}–{r1 - 1}, columns {c0}–{c1 - 1} ({why})")
        a = np.asarray(a)
        a = a.reshape(a.shape[0], a.shape[1], -1)[..., 0]
        z = a[off[0] : off[0] + (r1 - r0), off[1] : off[1] + (c1 - c0)]
        if z.shape != (r1 - r0, c1 - c0):
            raise TinfitError(f"{path}: truncated: read {z.shape}, expected {(r1 - r0, c1 - c0)}")
        if z.dtype == np.float16:
            z = z.astype(np.float32)
    finally:
        inp.close()
    err = oiio.geterror()
    if err:
        raise TinfitError(f"{path}: cannot read ({' '.join(err.split())})")
    return _finish(path, z, full, win, transform, nodata)


def _read_tiff(path, window, channel):
    tf, nodata = geotiff_tags(path)
    return _read_oiio(path, window, channel, tf, nodata)


def geotiff_tags(path):
    """(Transform or None, nodata or None) from a GeoTIFF's tags, read with tifffile."""
    try:
        import tifffile
    except ImportError:
        raise TinfitError("reading GeoTIFF tags needs tifffile: pip install tifffile") from None
    import logging

    # tifffile logs damage to stderr as well as raising: one line from us is enough.
    logging.getLogger("tifffile").setLevel(logging.CRITICAL)
    with tifffile.TiffFile(path) as tif:
        if len(tif.pages) == 0:
            raise TinfitError(f"{path}: cannot read (a TIFF without any readable image)")
        tags = tif.pages[0].tags
        get = lambda name: tags[name].value if name in tags else None  # noqa: E731
        scale, tie, matrix = get("ModelPixelScaleTag"), get("ModelTiepointTag"), get("ModelTransformationTag")
        nodata_tag = get("GDAL_NODATA")
        keys = get("GeoKeyDirectoryTag")
    pixel_is_point = geokeys(keys).get(1025) == 2  # GTRasterTypeGeoKey: 1 = PixelIsArea, 2 = PixelIsPoint
    tf = None
    if scale is not None and tie is not None and len(tie) >= 6:
        sx, sy = float(scale[0]), float(scale[1])
        i, j, x, y = float(tie[0]), float(tie[1]), float(tie[3]), float(tie[4])
        half = 0.0 if pixel_is_point else 0.5
        tf = Transform(x + (half - i) * sx, y - (half - j) * sy, sx, sy)
    elif matrix is not None and len(matrix) >= 8 and matrix[1] == 0 and matrix[4] == 0:
        sx, sy = float(matrix[0]), -float(matrix[5])
        half = 0.0 if pixel_is_point else 0.5
        tf = Transform(float(matrix[3]) + half * sx, float(matrix[7]) - half * sy, sx, sy)
    nodata = None
    if nodata_tag is not None:
        text = nodata_tag.decode() if isinstance(nodata_tag, bytes) else str(nodata_tag)
        text = text.strip().strip("\x00")
        try:
            nodata = float(text)
        except ValueError:
            nodata = None
    return tf, nodata


def geokeys(directory) -> dict[int, int]:
    """The GeoKeys stored inline in a GeoKeyDirectoryTag (key id → value); keys whose value lives
    in another tag (strings, doubles) are left out."""
    out = {}
    if directory is not None and len(directory) >= 4:
        for k in range(4, len(directory) - 3, 4):
            if directory[k + 1] == 0:  # TIFFTagLocation 0: the value is the short itself
                out[int(directory[k])] = int(directory[k + 3])
    return out


@dataclass(frozen=True)
class CoordinateSystem:
    """What a file says about its coordinates: ``kind`` is "geographic" (longitude, latitude),
    "projected", "geocentric" or None (the file does not say); ``epsg`` the code of the CRS (the
    geographic one for geographic files) when given; ``angular_unit`` the EPSG unit code of a
    geographic CRS (9102 = degree) when given."""

    kind: str | None
    epsg: int | None = None
    angular_unit: int | None = None


_MODEL_TYPES = {1: "projected", 2: "geographic", 3: "geocentric"}


def coordinate_system(path) -> CoordinateSystem:
    """The coordinate system of a heightfield file: GeoTIFF GeoKeys (GTModelTypeGeoKey,
    GeographicTypeGeoKey, ProjectedCSTypeGeoKey, GeogAngularUnitsGeoKey), or WGS84 longitude and
    latitude for an SRTM ``.hgt`` file named after its corner (N37W122.hgt)."""
    path = os.fspath(path)
    kind = detect_format(path)
    if kind == "hgt":
        named = _HGT_NAME.search(os.path.basename(path))
        return CoordinateSystem("geographic", 4326, 9102) if named else CoordinateSystem(None)
    if kind != "tiff":
        return CoordinateSystem(None)
    import logging

    import tifffile

    logging.getLogger("tifffile").setLevel(logging.CRITICAL)
    try:
        with tifffile.TiffFile(path) as tif:
            tags = tif.pages[0].tags if len(tif.pages) else {}
            keys = geokeys(tags["GeoKeyDirectoryTag"].value) if "GeoKeyDirectoryTag" in tags else {}
    except (OSError, ValueError, IndexError, KeyError) as exc:
        raise TinfitError(f"{path}: cannot read ({' '.join(str(exc).split())})") from None
    model = _MODEL_TYPES.get(keys.get(1024))
    if model == "geographic":
        return CoordinateSystem(model, keys.get(2048), keys.get(2054))
    if model == "projected":
        return CoordinateSystem(model, keys.get(3072))
    return CoordinateSystem(model)
