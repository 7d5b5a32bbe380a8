"""EXR heightfields with their georeference: the header attributes that carry it, their checked
reading, and a writer (through the OpenEXR package) that records them.

An EXR has no georeference of its own; tinfit keeps one in four typed, namespaced header
attributes, each optional (an EXR without them reads as it always did):

    tinfit:origin     v2d    (x0, y0): world position of the top-left sample's *centre*
    tinfit:pixelSize  v2d    (dx, dy): sample spacing, both positive (Y grows northwards)
    tinfit:nodata     float  the nodata sentinel of the heights
    tinfit:epsg       int    EPSG code of the coordinate system (1…65535)

``tinfit:origin`` and ``tinfit:pixelSize`` go together (one without the other is damage) and
are float64 (``v2d``): float32 would move a UTM northing near 4,200,000 m by up to 0.25 m. The
OpenEXR package writes them because OpenImageIO's Python binding cannot write a float64
attribute to EXR at all (it drops it; see ``benchmarks/exr.py``); OpenImageIO reads them, in
the same pass that reads the pixels (``tinfit.io.raster``). A hostile file's attributes are
checked (type, finiteness, positive spacing, the far corner finite) before anything uses them.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping

import numpy as np

from tinfit.errors import TinfitError
from tinfit.io.atomic import atomic_write
from tinfit.io.transform import Transform, check_grid

ORIGIN, PIXEL_SIZE, NODATA, EPSG = "tinfit:origin", "tinfit:pixelSize", "tinfit:nodata", "tinfit:epsg"
ATTRIBUTES = (ORIGIN, PIXEL_SIZE, NODATA, EPSG)

# OpenImageIO's names for the EXR attribute types each attribute may have.
_PAIR_TYPES = ("vector2d",)  # Imath V2d: two float64
_NUMBER_TYPES = ("float", "double", "int")


def georeference(path, attributes: Mapping[str, tuple[str, object]], shape: tuple[int, int]) -> tuple[Transform | None, float | None, int | None]:
    """(Transform or None, nodata or None, EPSG code or None) from an EXR's header attributes,
    given as {name: (OpenImageIO type name, value)} (others than tinfit's are ignored), checked
    for the H×W raster ``shape``. Anything malformed is a one-line TinfitError naming the file
    and the attribute."""

    def pair(name):
        typ, value = attributes[name]
        if typ not in _PAIR_TYPES or not isinstance(value, tuple) or len(value) != 2 or not all(_is_number(v) for v in value):
            raise TinfitError(f"{path}: EXR attribute {name}: expected two float64 numbers (v2d), got {typ} {_short(value)}")
        return float(value[0]), float(value[1])

    tf = None
    has = [name in attributes for name in (ORIGIN, PIXEL_SIZE)]
    if any(has) and not all(has):
        given, missing = (ORIGIN, PIXEL_SIZE) if has[0] else (PIXEL_SIZE, ORIGIN)
        raise TinfitError(f"{path}: EXR attribute {given} without {missing}: a georeference needs both")
    if all(has):
        (x0, y0), (dx, dy) = pair(ORIGIN), pair(PIXEL_SIZE)
        tf = Transform(x0, y0, dx, dy)
        check_grid(path, tf, shape, f"EXR attributes {ORIGIN} and {PIXEL_SIZE}")
    nodata = None
    if NODATA in attributes:
        typ, value = attributes[NODATA]
        if typ not in _NUMBER_TYPES or not _is_number(value) or not math.isfinite(value):
            raise TinfitError(f"{path}: EXR attribute {NODATA}: expected a finite number, got {typ} {_short(value)}")
        nodata = float(value)
    epsg = None
    if EPSG in attributes:
        typ, value = attributes[EPSG]
        if typ != "int" or isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 65535:
            raise TinfitError(f"{path}: EXR attribute {EPSG}: expected an EPSG code (an int from 1 to 65535), got {typ} {_short(value)}")
        epsg = int(value)
    return tf, nodata, epsg


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def write_exr(
    path: str | os.PathLike[str],
    z: np.ndarray,
    *,
    transform: Transform | None = None,
    nodata: float | None = None,
    epsg: int | None = None,
    channel: str = "Z",
    tile: int | None = None,
) -> str:
    """Writes an H×W array as a float32 EXR (one channel, ZIP; tiled ``tile``×``tile`` if
    given) with the georeference, nodata and EPSG code given recorded as tinfit's header
    attributes, so that ``tinfit.read`` gives them back. Atomic, as every tinfit output.
    A windowed ``transform`` is recorded for the window. Returns the path."""
    try:
        import OpenEXR
    except ImportError:
        raise TinfitError("writing EXR needs the OpenEXR package: pip install OpenEXR") from None
    path = os.fspath(path)
    z = np.asarray(z)
    if z.ndim != 2 or z.shape[0] < 1 or z.shape[1] < 1 or z.dtype.kind not in "iuf":
        raise TinfitError(f"{path}: expected an H×W array of numbers, got {z.dtype} of shape {z.shape}")
    header: dict[str, object] = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    if tile is not None:
        if isinstance(tile, bool) or not isinstance(tile, int) or tile < 1:
            raise TinfitError(f"tile: expected a whole number of samples above 0, got {tile!r}")
        tiles = OpenEXR.TileDescription()
        tiles.xSize = tiles.ySize = tile
        header.update(type=OpenEXR.tiledimage, tiles=tiles)
    if transform is not None:
        tf = Transform.parse(transform)
        x0, y0 = float(tf.x(0)), float(tf.y(0))
        check_grid(path, Transform(x0, y0, tf.dx, tf.dy), z.shape, "transform")
        header[ORIGIN] = np.array([x0, y0], dtype=np.float64)
        header[PIXEL_SIZE] = np.array([tf.dx, tf.dy], dtype=np.float64)
    if nodata is not None:
        value = float(nodata)
        if not math.isfinite(value) or float(np.float32(value)) != value:
            raise TinfitError(f"nodata: expected a finite number a float32 holds exactly, got {nodata!r}")
        header[NODATA] = value
    if epsg is not None:
        if isinstance(epsg, bool) or not isinstance(epsg, int) or not 1 <= epsg <= 65535:
            raise TinfitError(f"epsg: expected an EPSG code from 1 to 65535, got {epsg!r}")
        header[EPSG] = int(epsg)
    # OpenEXR writes to a path: a private temporary one, then copied into tinfit's atomic write.
    with tempfile.TemporaryDirectory(prefix="tinfit-exr-") as tmp:
        staged = os.path.join(tmp, "out.exr")
        try:
            OpenEXR.File(header, {channel: np.ascontiguousarray(z, dtype=np.float32)}).write(staged)
        except Exception as exc:  # noqa: BLE001 — the binding raises RuntimeError and others
            raise TinfitError(f"{path}: cannot write EXR ({' '.join(str(exc).split()) or type(exc).__name__})") from None
        with open(staged, "rb") as src, atomic_write(path, "wb") as f:
            while chunk := src.read(1 << 22):
                f.write(chunk)
    return path
