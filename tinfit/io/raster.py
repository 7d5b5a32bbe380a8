"""Heightfield rasters: reading every common DEM format without GDAL, whole or by window.

A ``Raster`` is an H×W array of heights (row 0 at the top), its nodata sentinel and its
georeference. ``read(path, window=...)`` picks the format by content (magic bytes), then by
suffix:

- OpenEXR (half or float; channel Z, Y, R, … or ``channel=``) and PNG (8/16-bit), and TIFF
  pixels, through OpenImageIO — windows are read as scanline ranges or aligned tiles; an EXR's
  georeference, nodata and EPSG code from tinfit's header attributes (``tinfit.io.exr``);
- TIFF/GeoTIFF: the GeoKeys tinfit reads, the model tags (pixel scale, tiepoint,
  transformation) and GDAL_NODATA from the checked IFD (``_geotiff`` says why);
- SRTM ``.hgt`` (big-endian int16, size from the file length, −32768 = nodata), memory-mapped;
- ESRI ASCII grid ``.asc`` (header with NODATA_value), rows of a window parsed alone;
- ``.npy``, memory-mapped.

A window is a ``tinfit.io.window.Window`` (rows row0 … row1 − 1, columns col0 … col1 − 1), or the
same four numbers as a plain half-open tuple ``(row0, row1, col0, col1)``.
"""

from __future__ import annotations

import math
import os
import re
import stat
import struct
import sys
import tempfile
import threading
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from tinfit.errors import TinfitError, TinfitFileError
from tinfit.io import exr
from tinfit.io.nodata import valid_mask
from tinfit.io.transform import Transform
from tinfit.io.transform import check_grid as _check_grid
from tinfit.io.window import Window


@dataclass(frozen=True, eq=False, repr=False)
class Raster:
    """Heights read from a file (or a window of it): ``z`` (H, W), row 0 at the top; its
    georeference (``transform``, None without one), nodata sentinel and path; the whole file's
    (H, W) and the window's (row0, col0) in it. Equal only to itself; the repr shows the shape."""

    z: np.ndarray
    transform: Transform | None = None
    nodata: float | None = None
    path: str | None = None
    shape_full: tuple[int, int] | None = None  # the whole file's (H, W) when z is a window
    offset: tuple[int, int] = (0, 0)  # (row0, col0) of the window in the whole file

    @property
    def window(self) -> Window:
        """The samples ``z`` holds, as a window of the whole file."""
        return Window.at(self.offset, self.shape)

    def __repr__(self) -> str:
        h, w = self.shape
        parts = [f"{h}×{w} {self.z.dtype}"]
        if self.shape_full is not None and tuple(self.shape_full) != (h, w):
            parts.append(f"window at {tuple(self.offset)} of {self.shape_full[0]}×{self.shape_full[1]}")
        if self.nodata is not None:
            parts.append(f"nodata {self.nodata:g}")
        parts.append("georeferenced" if self.transform is not None else "no georeference")
        where = f" from {os.path.basename(self.path)}" if self.path else ""
        return f"<Raster {', '.join(parts)}{where}>"

    @property
    def shape(self) -> tuple[int, int]:
        h, w = self.z.shape
        return (h, w)

    @property
    def valid(self) -> np.ndarray:
        """The mask of valid samples: finite and not the nodata sentinel."""
        return valid_mask(self.z, self.nodata)


# --- what a file may claim ----------------------------------------------------------------------
#
# Readers trust nothing a header says until it is checked: types, counts, ranges, finiteness,
# and sizes against the file's length, before anything is allocated, mapped or decoded. A
# compressed image cannot decode to more than its codec's largest expansion of the bytes
# stored; a header claiming more is damaged (a flipped bit in ImageLength, say), and decoding
# it would only spin over garbage.

# Decoded bytes per stored byte, at most (each codec's worst case, rounded up): packbits turns
# 2 bytes into 128, deflate expands at most ~1032-fold, an LZW code of 9–12 bits stands for at
# most ~3,800 bytes, EXR's RLE turns 2 bytes into 128, B44 stores 32 bytes of flat halfs in 3.
MAX_EXPANSION = {"none": 1, "packbits": 64, "deflate": 1100, "lzw": 4096, "rle": 128, "pxr24": 1500, "b44": 16}
UNBOUNDED_EXPANSION = 1 << 15  # codecs without a small bound (zstd, lzma, JPEG, PIZ, DWA…)


def _check_decoded_size(path, what: str, decoded: int, stored: int, codec: str) -> None:
    limit = stored * MAX_EXPANSION.get(codec, UNBOUNDED_EXPANSION)
    if decoded > limit:
        raise TinfitError(f"{path}: damaged header: {what} would take {decoded:,} bytes, more than {stored:,} stored bytes can hold ({codec})")


def _regular_file_size(path: str) -> int:
    """The size of the file at ``path``, refusing at once (without opening it, which blocks on a
    FIFO) anything but a regular file."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise TinfitFileError(f"{path}: no such file", path) from None
    except OSError as exc:
        raise TinfitFileError(f"{path}: cannot read ({exc.strerror or exc})", path) from None
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        raise TinfitFileError(f"{path}: is a directory, not a heightfield", path)
    if not stat.S_ISREG(mode):
        kind = "a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode) else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a file"
        raise TinfitFileError(f"{path}: is {kind}, not a regular file: heightfields are read from files", path)
    return st.st_size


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
    _regular_file_size(path)
    kind = _magic(path)
    if kind is None:
        kind = SUFFIXES.get(os.path.splitext(path)[1].lower())
    if kind is None:
        raise TinfitError(f"{path}: not a heightfield this tool reads (EXR, TIFF, PNG, .hgt, .asc, .npy)")
    return kind


def read(
    path: str | os.PathLike[str], *, window: Window | Sequence[int] | None = None, channel: str | None = None, nodata: float | None = None
) -> Raster:
    """Reads a heightfield (or a window of it) with its georeference and nodata value.

    ``window``: a ``Window``, or a half-open ``(row0, row1, col0, col1)`` (rows row0 … row1 − 1,
    columns col0 … col1 − 1); the Raster then holds those samples, and knows where they lie in
    the file (``Raster.window``, ``Raster.shape_full``). Whatever is wrong with the file is a
    one-line ``TinfitError`` naming it; the libraries underneath print nothing (their messages,
    if any, end up in that one line)."""
    path = os.fspath(path)
    window = None if window is None else Window.of(window)
    if nodata is not None:
        try:
            nodata = float(nodata)
        except (TypeError, ValueError):
            raise TinfitError(f"nodata: expected a number, got {nodata!r}") from None
    try:
        kind = detect_format(path)
        reader = {"exr": _read_exr, "tiff": _read_tiff, "png": _read_png, "npy": _read_npy, "asc": _read_asc, "hgt": _read_hgt}[kind]
        with _quiet_tifffile():
            r = reader(path, window, channel)
    except TinfitError:
        raise
    except MemoryError:
        raise TinfitError(f"{path}: not enough memory to read it") from None
    except OSError as exc:  # the system refused (permissions, an I/O error): also an OSError
        raise TinfitFileError(f"{path}: cannot read ({_one_line(exc)})", path) from None
    except (ValueError, EOFError, IndexError, KeyError, RuntimeError) as exc:
        raise TinfitError(f"{path}: cannot read ({_one_line(exc)})") from None
    if nodata is not None:
        r = replace(r, nodata=nodata)
    if r.z.ndim != 2 or r.z.shape[0] < 2 or r.z.shape[1] < 2:
        raise TinfitError(f"{path}: expected a raster of at least 2×2 samples, got {'×'.join(map(str, r.z.shape))}")
    return r


def probe(path: str | os.PathLike[str], *, channel: str | None = None, nodata: float | None = None) -> Raster:
    """Checks that a raster can be read, cheaply, before a run starts: its header, and the
    samples of its first and last corners (a truncated file usually fails on its last block).
    Returns its top-left 2×2 window, whose ``shape_full`` is the whole raster's (H, W)."""
    try:
        head = read(path, window=Window(0, 2, 0, 2), channel=channel, nodata=nodata)
    except TinfitError as exc:
        if str(exc).startswith(os.fspath(path)):
            raise
        # A raster of fewer than two rows or columns has no 2×2 window, and it is small: read
        # it whole for the reader's own message, which names the file and the shape.
        read(path, channel=channel, nodata=nodata)
        raise TinfitError(f"{path}: {exc}") from None
    h, w = head.shape_full
    read(path, window=Window(h - 2, h, w - 2, w), channel=channel, nodata=nodata)
    return head


def _one_line(exc) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _window(path, shape, window: Window | None) -> Window:
    """The window to read of an (H, W) file: all of it by default; one outside is an error."""
    if window is None:
        return Window.whole(shape)
    if not window.fits(shape):
        h, w = shape
        raise TinfitError(f"{path}: window {window.describe()} lies outside its {h}×{w} samples")
    return window


def _check_shape(path, h: int, w: int) -> None:
    """Before anything is allocated: the 2×2 samples a fit needs at least."""
    if h < 2 or w < 2:
        raise TinfitError(f"{path}: expected a raster of at least 2×2 samples, got {h}×{w}")


def _finish(path, z, full_shape, win: Window, transform, nodata):
    tf = transform.window(*win.offset) if transform is not None else None
    z = np.ascontiguousarray(z)
    if not z.dtype.isnative:
        z = z.astype(z.dtype.newbyteorder("="))
    return Raster(z, tf, nodata, path, full_shape, win.offset)


def _check_heights_dtype(path, dtype: np.dtype) -> None:
    if dtype.kind not in "iuf" or dtype.itemsize > 8 or dtype.fields is not None or dtype.subdtype is not None:
        raise TinfitError(f"{path}: expected numeric heights (integers or floats of up to 64 bits), got dtype {dtype}")


# --- .npy ------------------------------------------------------------------------------------------

NPY_MAX_HEADER = 10000  # numpy's own limit on the header it will parse


def _read_npy(path, window, channel):
    size = _regular_file_size(path)
    with open(path, "rb") as f:
        head = f.read(12)
        if len(head) < 10 or not head.startswith(b"\x93NUMPY"):
            raise TinfitError(f"{path}: truncated .npy header")
        major = head[6]
        if major not in (1, 2, 3):
            raise TinfitError(f"{path}: unknown .npy format version {major}.{head[7]}")
        if major == 1:
            header_len, start = int.from_bytes(head[8:10], "little"), 10
        else:
            if len(head) < 12:
                raise TinfitError(f"{path}: truncated .npy header")
            header_len, start = int.from_bytes(head[8:12], "little"), 12
        if header_len > NPY_MAX_HEADER or start + header_len > size:
            raise TinfitError(f"{path}: .npy header of {header_len} bytes is longer than {'the file' if start + header_len > size else 'any array needs'}")
        f.seek(start)
        raw = f.read(header_len)
    offset = start + header_len
    header = _npy_header(path, raw, "utf-8" if major == 3 else "latin-1")
    dtype, fortran, shape = header
    if len(shape) != 2:
        raise TinfitError(f"{path}: expected a 2-D array, got shape {shape}")
    h, w = shape
    _check_shape(path, h, w)
    nbytes = h * w * dtype.itemsize
    if offset + nbytes > size:
        raise TinfitError(f"{path}: truncated: a {h}×{w} {dtype} array needs {nbytes:,} bytes after its header, the file holds {size - offset:,}")
    win = _window(path, (h, w), window)
    a = np.memmap(path, dtype=dtype, mode="r", offset=offset, shape=(h, w), order="F" if fortran else "C")
    return _finish(path, np.array(a[win.slices]), (h, w), win, None, None)


def _npy_header(path, raw: bytes, encoding: str):
    """(dtype, fortran_order, shape) from a .npy header, checked key by key. Only literals of the
    three keys np.save writes are accepted: a header that is not one is damaged."""
    import ast

    try:
        text = raw.decode(encoding)
    except UnicodeDecodeError:
        raise TinfitError(f"{path}: .npy header is not text") from None
    # np.save writes no backslash; refusing them keeps the literal parser from warning about
    # escape sequences.
    if "\\" in text or "\x00" in text:
        raise TinfitError(f"{path}: .npy header is not a dictionary literal")
    try:
        d = ast.literal_eval(text)
    except Exception:  # noqa: BLE001 — SyntaxError, ValueError, MemoryError, RecursionError…: all mean damage
        raise TinfitError(f"{path}: .npy header is not a dictionary literal") from None
    if not isinstance(d, dict) or set(d) != {"descr", "fortran_order", "shape"}:
        raise TinfitError(f"{path}: .npy header needs exactly the keys descr, fortran_order and shape")
    descr, fortran, shape = d["descr"], d["fortran_order"], d["shape"]
    if not isinstance(descr, str):
        raise TinfitError(f"{path}: expected numeric heights, got dtype {descr!r}")
    try:
        dtype = np.dtype(descr)
    except Exception:  # noqa: BLE001 — numpy parses the string with ast too: SyntaxError and more
        raise TinfitError(f"{path}: .npy descr {descr!r} is not a dtype") from None
    _check_heights_dtype(path, dtype)
    if not isinstance(fortran, bool):
        raise TinfitError(f"{path}: .npy fortran_order {fortran!r} is not True or False")
    if not isinstance(shape, tuple) or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in shape):
        raise TinfitError(f"{path}: .npy shape {shape!r} is not a tuple of sizes")
    return dtype, fortran, shape


# --- SRTM .hgt --------------------------------------------------------------------------------------

_HGT_NAME = re.compile(r"([NS])(\d{2})([EW])(\d{3})", re.IGNORECASE)


def _hgt_corner(path):
    """(longitude, latitude) of the south-west corner an .hgt file's name gives, if it names
    a valid one (N00–N89/S01–S90, E000–E179/W001–W180)."""
    m = _HGT_NAME.search(os.path.basename(path))
    if not m:
        return None
    lat = int(m.group(2)) * (1 if m.group(1).upper() == "N" else -1)
    lon = int(m.group(4)) * (1 if m.group(3).upper() == "E" else -1)
    if not (-90 <= lat < 90 and -180 <= lon < 180):
        raise TinfitError(f"{path}: the file name puts the tile's corner at latitude {lat}, longitude {lon}, outside the globe")
    return lon, lat


def _read_hgt(path, window, channel):
    size = _regular_file_size(path)
    n = math.isqrt(size // 2)
    if n < 2 or 2 * n * n != size:
        raise TinfitError(f"{path}: an .hgt file holds n×n big-endian int16 samples; {size} bytes is not that")
    corner = _hgt_corner(path)
    win = _window(path, (n, n), window)
    tf = None
    if corner is not None:
        lon, lat = corner
        step = 1.0 / (n - 1)
        tf = Transform(float(lon), float(lat + 1), step, step)
        _check_grid(path, tf, (n, n), "the file name and size")
    a = np.memmap(path, dtype=">i2", mode="r", shape=(n, n))
    z = np.asarray(a[win.slices]).astype(np.int16)
    return _finish(path, z, (n, n), win, tf, -32768.0)


# --- ESRI ASCII grid --------------------------------------------------------------------------------

_ASC_KEYS = ("ncols", "nrows", "xllcorner", "xllcenter", "yllcorner", "yllcenter", "cellsize", "dx", "dy", "nodata_value")


def _read_asc(path, window, channel):
    size = _regular_file_size(path)
    header = {}
    with open(path, "r", encoding="ascii", errors="replace") as f:
        while len(header) <= len(_ASC_KEYS):
            pos = f.tell()
            line = f.readline(4096)
            parts = line.split()
            if len(parts) == 2 and re.match(r"[a-zA-Z_]+$", parts[0]):
                key = parts[0].lower()
                if key not in _ASC_KEYS:
                    raise TinfitError(f"{path}: ESRI ASCII grid header: unknown key {parts[0]!r} (known: {', '.join(_ASC_KEYS)})")
                if key in header:
                    raise TinfitError(f"{path}: ESRI ASCII grid header: {parts[0]} given twice")
                header[key] = parts[1]
            else:
                f.seek(pos)
                break
        h, w = _asc_size(path, header, "nrows"), _asc_size(path, header, "ncols")
        _check_shape(path, h, w)
        # Every value takes a character and a separator: a header claiming more is damaged.
        if 2 * h * w - 1 > size - f.tell():
            raise TinfitError(f"{path}: truncated: {h}×{w} values cannot fit in the {size - f.tell():,} bytes after the header")
        tf, nodata = _asc_georeference(path, header, h, w)
        win = _window(path, (h, w), window)
        rows = []
        for i, line in enumerate(f):
            if i >= win.row1:
                break
            if i >= win.row0:
                try:
                    vals = np.array(line.split(), dtype=np.float64)
                except ValueError:
                    raise TinfitError(f"{path}: row {i} holds a value that is not a number") from None
                if vals.size != w:
                    raise TinfitError(f"{path}: row {i} has {vals.size} values, expected {w}")
                rows.append(vals[win.slices[1]])
    if len(rows) != win.shape[0]:
        raise TinfitError(f"{path}: truncated: expected {h} rows")
    return _finish(path, np.vstack(rows), (h, w), win, tf, nodata)


def _asc_size(path, header, key) -> int:
    text = header.get(key)
    if text is None:
        raise TinfitError(f"{path}: ESRI ASCII grid header lacks {key}")
    if not text.isdigit() or not text.isascii():
        raise TinfitError(f"{path}: ESRI ASCII grid header: {key} {text!r} is not a whole number")
    return int(text)


def _asc_number(path, header, key) -> float | None:
    text = header.get(key)
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        raise TinfitError(f"{path}: ESRI ASCII grid header: {key} {text!r} is not a number") from None


def _asc_georeference(path, header, h, w):
    cell = _asc_number(path, header, "cellsize")
    dx, dy = _asc_number(path, header, "dx"), _asc_number(path, header, "dy")
    if cell is not None and (dx is not None or dy is not None):
        raise TinfitError(f"{path}: ESRI ASCII grid header: give cellsize or dx and dy, not both")
    if cell is None:
        if dx is None or dy is None:
            raise TinfitError(f"{path}: ESRI ASCII grid header lacks cellsize (or dx and dy)")
    else:
        dx = dy = cell
    for key, v in (("cellsize" if cell is not None else "dx", dx), ("cellsize" if cell is not None else "dy", dy)):
        if not (math.isfinite(v) and v > 0):
            raise TinfitError(f"{path}: ESRI ASCII grid header: {key} {v!r} is not a positive size")
    for axis in "xy":
        if f"{axis}llcenter" in header and f"{axis}llcorner" in header:
            raise TinfitError(f"{path}: ESRI ASCII grid header: give {axis}llcorner or {axis}llcenter, not both")
        for key in (f"{axis}llcenter", f"{axis}llcorner"):
            v = _asc_number(path, header, key)
            if v is not None and not math.isfinite(v):
                raise TinfitError(f"{path}: ESRI ASCII grid header: {key} {v!r} is not finite")
    if "xllcenter" in header:
        x0 = _asc_number(path, header, "xllcenter")
    else:
        x0 = (_asc_number(path, header, "xllcorner") or 0.0) + dx / 2
    if "yllcenter" in header:
        y0 = _asc_number(path, header, "yllcenter") + (h - 1) * dy
    else:
        y0 = (_asc_number(path, header, "yllcorner") or 0.0) + h * dy - dy / 2
    tf = Transform(x0, y0, dx, dy)
    _check_grid(path, tf, (h, w), "ESRI ASCII grid header")
    return tf, _asc_number(path, header, "nodata_value")


# --- EXR and PNG (and TIFF pixels) through OpenImageIO -----------------------------------------------


def _oiio():
    try:
        import OpenImageIO as oiio
    except ImportError:
        raise TinfitError("reading EXR, PNG and TIFF needs OpenImageIO: pip install openimageio") from None
    return oiio


_STDERR_LOCK = threading.Lock()


class _CapturedStderr:
    """File descriptor 2 pointed at a temporary file while C libraries run, so what they print
    (libpng writes its warnings and errors there itself) reaches no terminal; ``text`` holds it
    afterwards, for a message that has nothing better. One capture at a time (a lock): another
    thread's stderr output during a read is swallowed with it."""

    def __init__(self):
        self.text = ""
        self._saved = self._sink = None

    def __enter__(self):
        _STDERR_LOCK.acquire()
        try:
            try:
                sys.stderr.flush()
            except (AttributeError, OSError, ValueError):
                pass
            try:
                self._saved = os.dup(2)
            except OSError:  # no fd 2: nothing can reach a terminal either
                return self
            self._sink = tempfile.TemporaryFile()
            os.dup2(self._sink.fileno(), 2)
        except BaseException:
            self._restore()
            _STDERR_LOCK.release()
            raise
        return self

    def __exit__(self, *exc):
        try:
            self._restore()
        finally:
            _STDERR_LOCK.release()
        return False

    def _restore(self):
        if self._saved is not None:
            os.dup2(self._saved, 2)
            os.close(self._saved)
            self._saved = None
        if self._sink is not None:
            self._sink.seek(0)
            self.text = " ".join(self._sink.read(2000).decode("utf-8", errors="replace").split())
            self._sink.close()
            self._sink = None


class _quiet_tifffile:
    """tifffile logs damage (as warnings) besides raising: for one read, its logger is silenced,
    and restored after."""

    def __enter__(self):
        import logging

        self._logger = logging.getLogger("tifffile")
        self._level = self._logger.level
        self._logger.setLevel(logging.CRITICAL + 1)
        return self

    def __exit__(self, *exc):
        self._logger.setLevel(self._level)
        return False


def _pick_channel(path, names, channel):
    if channel is not None:
        if channel not in names:
            raise TinfitError(f"{path}: no channel {channel!r} (channels: {', '.join(names)})")
        return names.index(channel)
    for want in ("Z", "Y", "R", "elevation", "height"):
        if want in names:
            return names.index(want)
    return 0


# An EXR's compression as OpenImageIO names it → its bound on expansion (MAX_EXPANSION keys;
# the others, PIZ, DWAA, DWAB, HTJ2K, have no small one).
_EXR_CODECS = {"none": "none", "rle": "rle", "zip": "deflate", "zips": "deflate", "pxr24": "pxr24", "b44": "b44", "b44a": "b44"}
_BYTES = {"uint8": 1, "int8": 1, "uint16": 2, "int16": 2, "half": 2, "uint32": 4, "int32": 4, "float": 4, "uint64": 8, "int64": 8, "double": 8}


def _read_exr(path, window, channel):
    return _read_oiio(path, window, channel, codec="exr")


def _exr_header(path) -> tuple[Transform | None, float | None, int | None]:
    """(Transform, nodata, EPSG code) from an EXR's header attributes, each None if absent."""
    oiio = _oiio()
    _regular_file_size(path)
    with _CapturedStderr() as printed:
        inp = oiio.ImageInput.open(path)
        if inp is None:
            why = _oiio_error(oiio)
        else:
            try:
                spec = inp.spec()
                _check_shape(path, spec.height, spec.width)
                return exr.georeference(path, _exr_tinfit_attributes(path, spec), (spec.height, spec.width))
            finally:
                inp.close()
    raise TinfitError(f"{path}: cannot read (corrupt data: {why or printed.text or 'no reason given'})")


def _exr_tinfit_attributes(path, spec) -> dict:
    """{name: (OpenImageIO type name, value)} of tinfit's EXR header attributes (``tinfit.io.exr``)."""
    found = {}
    for attribute in spec.extra_attribs:
        if attribute.name in exr.ATTRIBUTES:
            try:
                found[attribute.name] = (str(attribute.type), attribute.value)
            except Exception:  # noqa: BLE001 — the binding on a type it cannot convert: any type
                raise TinfitError(f"{path}: EXR attribute {attribute.name}: unreadable value of type {attribute.type}") from None
    return found


def _read_png(path, window, channel):
    return _read_oiio(path, window, channel, codec="deflate")


def _read_oiio(path, window, channel, transform=None, nodata=None, *, codec=None):
    """Pixels through OpenImageIO. ``codec``: the size bound to check ("exr": the file's own
    compression, or a MAX_EXPANSION key), None when the caller checked it already."""
    oiio = _oiio()
    size = _regular_file_size(path)
    with _CapturedStderr() as printed:
        try:
            z, full, win, georef = _oiio_pixels(oiio, path, window, channel, size, codec)
        except _OiioFailure as failure:
            z, where, why = None, failure.where, failure.why
    if z is None:
        raise TinfitError(f"{path}: cannot read{where} (corrupt data: {why or printed.text or 'no reason given'})")
    if georef is not None:  # an EXR's own georeference and nodata, checked before the pixels were read
        transform, nodata, _ = georef
    return _finish(path, z, full, win, transform, nodata)


class _OiioFailure(Exception):
    """OpenImageIO returned nothing; ``why`` is what it said (maybe nothing), ``where`` the
    rows and columns it failed on, if it got that far."""

    def __init__(self, why, where=""):
        self.why, self.where = why, where


def _oiio_error(oiio, inp=None) -> str:
    """The errors OpenImageIO holds (the reader's, then the global ones), each once."""
    mine = " ".join((inp.geterror() if inp is not None else "").split())
    others = " ".join(oiio.geterror().split())
    if others in mine:
        return mine
    if mine in others:
        return others
    return f"{mine}; {others}"


def _oiio_pixels(oiio, path, window, channel, size, codec):
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise _OiioFailure(_oiio_error(oiio))
    try:
        spec = inp.spec()
        if spec.deep:
            raise TinfitError(f"{path}: a deep image, not a heightfield")
        h, w, nch = spec.height, spec.width, spec.nchannels
        if nch < 1:
            raise TinfitError(f"{path}: an image without channels")
        _check_shape(path, h, w)
        fmt = spec.format
        if codec is not None:
            if codec == "exr":
                named = spec.get_string_attribute("compression").lower()
                codec = _EXR_CODECS.get(named, named or "unknown")
            _check_decoded_size(path, f"{h}×{w}×{nch} samples", h * w * nch * _BYTES.get(str(fmt), 8), size, codec)
        full = (h, w)
        # An EXR's georeference and nodata (tinfit's header attributes), checked before decoding.
        georef = exr.georeference(path, _exr_tinfit_attributes(path, spec), full) if inp.format_name() == "openexr" else None
        win = _window(path, full, window)
        r0, r1, c0, c1 = win.row0, win.row1, win.col0, win.col1
        ch = _pick_channel(path, list(spec.channelnames), channel)
        if spec.tile_width > 0:
            tw, th = spec.tile_width, max(spec.tile_height, 1)
            ax0, ay0 = (c0 // tw) * tw, (r0 // th) * th
            ax1, ay1 = min(-(-c1 // tw) * tw, w), min(-(-r1 // th) * th, h)
            a = inp.read_tiles(0, 0, spec.x + ax0, spec.x + ax1, spec.y + ay0, spec.y + ay1, 0, 1, ch, ch + 1, fmt)
            off = (r0 - ay0, c0 - ax0)
        else:
            a = inp.read_scanlines(0, 0, spec.y + r0, spec.y + r1, 0, ch, ch + 1, fmt)
            off = (0, c0)
        where = f" {win.describe()}"
        if a is None or not hasattr(a, "shape") or a.size == 0:
            raise _OiioFailure(_oiio_error(oiio, inp), where)
        a = np.asarray(a)
        a = a.reshape(a.shape[0], a.shape[1], -1)[..., 0]
        z = a[Window.at(off, win.shape).slices]
        if z.shape != win.shape:
            raise TinfitError(f"{path}: truncated: read {z.shape}, expected {win.shape}")
        if z.dtype == np.float16:
            z = z.astype(np.float32)
        err = _oiio_error(oiio, inp)
        if err:
            raise _OiioFailure(err, where)
        return z, full, win, georef
    finally:
        inp.close()


# --- TIFF: the first IFD checked by hand (GeoKeys, model tags, nodata), OpenImageIO for pixels ------

# TIFF field types: name, struct code, bytes per value.
_TIFF_TYPES = {
    1: ("BYTE", "B", 1), 2: ("ASCII", "s", 1), 3: ("SHORT", "H", 2), 4: ("LONG", "I", 4), 5: ("RATIONAL", "I", 8),
    6: ("SBYTE", "b", 1), 7: ("UNDEFINED", "B", 1), 8: ("SSHORT", "h", 2), 9: ("SLONG", "i", 4), 10: ("SRATIONAL", "i", 8),
    11: ("FLOAT", "f", 4), 12: ("DOUBLE", "d", 8), 13: ("IFD", "I", 4), 16: ("LONG8", "Q", 8), 17: ("SLONG8", "q", 8), 18: ("IFD8", "Q", 8),
}  # fmt: skip
# libtiff reads an integer field stored as any integer type whose value fits, and writers rely
# on it: so does this check (the ranges are checked after). A float, a rational or text where a
# count of samples belongs is refused. GeoTIFF's own tags have the types its specification gives.
_INTEGER, _REAL, _SHORT, _ASCII = (1, 3, 4, 6, 8, 9, 16, 17), (11, 12), (3,), (2,)
_NUMPY_CODES = {1: "u1", 3: "u2", 4: "u4", 6: "i1", 8: "i2", 9: "i4", 16: "u8", 17: "i8", 11: "f4", 12: "f8"}

# The tags tinfit, tifffile or libtiff act on, each with its allowed types and count rule: an
# int, "spp" (one or SamplesPerPixel), "segments" (one per strip or tile), or None (any).
_TIFF_TAGS = {
    256: ("ImageWidth", _INTEGER, 1), 257: ("ImageLength", _INTEGER, 1), 258: ("BitsPerSample", _INTEGER, "spp"),
    259: ("Compression", _INTEGER, 1), 262: ("PhotometricInterpretation", _INTEGER, 1), 273: ("StripOffsets", _INTEGER, "segments"),
    277: ("SamplesPerPixel", _INTEGER, 1), 278: ("RowsPerStrip", _INTEGER, 1), 279: ("StripByteCounts", _INTEGER, "segments"),
    284: ("PlanarConfiguration", _INTEGER, 1), 317: ("Predictor", _INTEGER, 1), 320: ("ColorMap", _INTEGER, None),
    322: ("TileWidth", _INTEGER, 1), 323: ("TileLength", _INTEGER, 1), 324: ("TileOffsets", _INTEGER, "segments"),
    325: ("TileByteCounts", _INTEGER, "segments"), 338: ("ExtraSamples", _INTEGER, None), 339: ("SampleFormat", _INTEGER, "spp"),
    530: ("YCbCrSubSampling", _INTEGER, 2), 32997: ("ImageDepth", _INTEGER, 1), 32998: ("TileDepth", _INTEGER, 1),
    33550: ("ModelPixelScaleTag", _REAL, 3), 33922: ("ModelTiepointTag", _REAL, None), 34264: ("ModelTransformationTag", _REAL, 16),
    34735: ("GeoKeyDirectoryTag", _SHORT, None), 34736: ("GeoDoubleParamsTag", _REAL, None), 34737: ("GeoAsciiParamsTag", _ASCII, None),
    42113: ("GDAL_NODATA", _ASCII, None),
}  # fmt: skip
_TIFF_CODECS = {1: "none", 5: "lzw", 8: "deflate", 32946: "deflate", 32773: "packbits", 7: "JPEG", 34925: "LZMA", 50000: "ZSTD", 50001: "WebP", 34887: "LERC", 50002: "JPEG XL", 34712: "JPEG 2000"}
_MAX_IFD_ENTRIES = 4096


@dataclass(frozen=True)
class _TiffLayout:
    """The first image of a TIFF, as its checked IFD describes it."""

    height: int
    width: int
    samples: int
    bits: int
    sample_format: int  # 1 unsigned, 2 signed, 3 float
    compression: int
    values: dict  # tag → tuple of values (str for ASCII), for the tags of _TIFF_TAGS present

    @property
    def codec(self) -> str:
        return _TIFF_CODECS.get(self.compression, f"compression {self.compression}")


def _tiff_layout(path) -> _TiffLayout:
    """Reads and checks the first IFD: every tag tinfit, tifffile or libtiff acts on has an
    allowed type and count, a value inside the file and in range, and the strips or tiles lie
    inside the file and can hold the image the header claims."""
    size = _regular_file_size(path)
    with open(path, "rb") as f:
        head = f.read(16)
        e = {b"II": "<", b"MM": ">"}.get(head[:2])
        if e is None or len(head) < 8:
            raise TinfitError(f"{path}: truncated TIFF header")
        version = struct.unpack(e + "H", head[2:4])[0]
        if version not in (42, 43):
            raise TinfitError(f"{path}: not a TIFF (version {version}, expected 42, or 43 for BigTIFF)")
        big = version == 43
        if big:
            if len(head) < 16 or struct.unpack(e + "HH", head[4:8]) != (8, 0):
                raise TinfitError(f"{path}: damaged BigTIFF header")
            ifd = struct.unpack(e + "Q", head[8:16])[0]
        else:
            ifd = struct.unpack(e + "I", head[4:8])[0]
        count_size, entry_size, inline = (8, 20, 8) if big else (2, 12, 4)
        if not (8 <= ifd <= size - count_size):
            raise TinfitError(f"{path}: TIFF: the first IFD's offset {ifd} lies outside the {size}-byte file")
        f.seek(ifd)
        n = struct.unpack(e + ("Q" if big else "H"), f.read(count_size))[0]
        if n < 1 or n > _MAX_IFD_ENTRIES or ifd + count_size + n * entry_size > size:
            raise TinfitError(f"{path}: TIFF: the first IFD's {n} entries do not fit in the file")
        table = f.read(n * entry_size)
        values = {}
        for k in range(n):
            raw = table[k * entry_size : (k + 1) * entry_size]
            tag, typ = struct.unpack(e + "HH", raw[:4])
            count = struct.unpack(e + ("Q" if big else "I"), raw[4 : entry_size - inline])[0]
            if tag not in _TIFF_TAGS:
                continue
            name, types, _ = _TIFF_TAGS[tag]
            if tag in values:
                raise TinfitError(f"{path}: TIFF tag {name} ({tag}) appears twice")
            if typ not in types:
                got = _TIFF_TYPES.get(typ, (f"type {typ}",))[0]
                want = "an integer type" if types == _INTEGER else " or ".join(_TIFF_TYPES[t][0] for t in types)
                raise TinfitError(f"{path}: TIFF tag {name} ({tag}) has type {got}, expected {want}")
            expected = _TIFF_TAGS[tag][2]
            if isinstance(expected, int) and count != expected:
                raise TinfitError(f"{path}: TIFF tag {name} ({tag}) has {count} values, expected {expected}")
            nbytes = count * _TIFF_TYPES[typ][2]
            if count < 1 or nbytes > size:
                raise TinfitError(f"{path}: TIFF tag {name} ({tag}) has {count} values, more than the file holds" if count else f"{path}: TIFF tag {name} ({tag}) has no value")
            field = raw[entry_size - inline :]  # the value itself, or its offset
            if nbytes <= inline:
                data = field[:nbytes]
            else:
                at = struct.unpack(e + ("Q" if big else "I"), field)[0]
                if at + nbytes > size:
                    raise TinfitError(f"{path}: TIFF tag {name} ({tag}): its {count} values at offset {at} lie beyond the {size}-byte file")
                f.seek(at)
                data = f.read(nbytes)
            if typ == 2:
                values[tag] = data.split(b"\x00", 1)[0].decode("latin-1")
            else:
                number = int if typ in _INTEGER else float
                values[tag] = tuple(number(v) for v in np.frombuffer(data, dtype=e + _NUMPY_CODES[typ]))
    return _tiff_check_image(path, values, size)


def _tiff_one(path, values, tag, default=None):
    if tag not in values:
        if default is None:
            raise TinfitError(f"{path}: TIFF lacks the {_TIFF_TAGS[tag][0]} tag")
        return default
    v = values[tag]
    if len(v) != 1:
        raise TinfitError(f"{path}: TIFF tag {_TIFF_TAGS[tag][0]} ({tag}) has {len(v)} values, expected 1")
    return v[0]


def _tiff_check_image(path, values, size) -> _TiffLayout:
    w, h = _tiff_one(path, values, 256), _tiff_one(path, values, 257)
    if not (1 <= w < 2**31 and 1 <= h < 2**31):
        raise TinfitError(f"{path}: TIFF: image of {w}×{h} samples")
    _check_shape(path, h, w)
    spp = _tiff_one(path, values, 277, 1)
    if not 1 <= spp <= 64:
        raise TinfitError(f"{path}: TIFF: SamplesPerPixel {spp}")
    per_sample = {}
    for tag, default in ((258, 1), (339, 1)):
        v = values.get(tag, (default,))
        if len(v) not in (1, spp):
            raise TinfitError(f"{path}: TIFF tag {_TIFF_TAGS[tag][0]} ({tag}) has {len(v)} values for {spp} samples per pixel")
        if len(set(v)) != 1:
            raise TinfitError(f"{path}: TIFF: samples of different {_TIFF_TAGS[tag][0]} {v} are not supported")
        per_sample[tag] = v[0]
    bits, sample_format = per_sample[258], per_sample[339]
    allowed = {1: (8, 16, 32, 64), 2: (8, 16, 32, 64), 3: (16, 32, 64)}
    if sample_format not in allowed or bits not in allowed[sample_format]:
        kind = {1: "unsigned", 2: "signed", 3: "float"}.get(sample_format, f"SampleFormat {sample_format}")
        raise TinfitError(f"{path}: TIFF: {bits}-bit {kind} samples are not heights this tool reads")
    photometric = _tiff_one(path, values, 262, 1)
    if photometric not in (0, 1, 2):
        raise TinfitError(f"{path}: TIFF: PhotometricInterpretation {photometric} (a palette, mask or colour space) is not a heightfield")
    planar = _tiff_one(path, values, 284, 1)
    if planar not in (1, 2):
        raise TinfitError(f"{path}: TIFF: PlanarConfiguration {planar} is neither 1 nor 2")
    predictor = _tiff_one(path, values, 317, 1)
    if predictor not in (1, 2, 3) or (predictor == 3 and sample_format != 3):
        raise TinfitError(f"{path}: TIFF: Predictor {predictor} does not fit {bits}-bit samples of SampleFormat {sample_format}")
    for tag in (32997, 32998):
        if _tiff_one(path, values, tag, 1) != 1:
            raise TinfitError(f"{path}: TIFF: volumes ({_TIFF_TAGS[tag][0]} > 1) are not heightfields")
    if len(values.get(338, ())) >= spp:
        raise TinfitError(f"{path}: TIFF: {len(values[338])} ExtraSamples for {spp} samples per pixel")
    compression = _tiff_one(path, values, 259, 1)
    planes = spp if planar == 2 else 1
    plane_bytes_per_row = w * (1 if planar == 2 else spp) * bits // 8
    tiled = 322 in values or 323 in values or 324 in values or 325 in values
    if tiled:
        tw, th = _tiff_one(path, values, 322), _tiff_one(path, values, 323)
        if not (1 <= tw <= 65536 and 1 <= th <= 65536) or tw % 16 or th % 16:
            raise TinfitError(f"{path}: TIFF: tiles of {tw}×{th} samples (TIFF wants multiples of 16)")
        offsets_tag, counts_tag = 324, 325
        segments = -(-w // tw) * -(-h // th) * planes
        segment_bytes = lambda k: th * tw * (1 if planar == 2 else spp) * bits // 8  # noqa: E731
    else:
        rows = min(_tiff_one(path, values, 278, 2**32 - 1), h)
        if rows < 1:
            raise TinfitError(f"{path}: TIFF: RowsPerStrip {rows}")
        offsets_tag, counts_tag = 273, 279
        per_plane = -(-h // rows)
        segments = per_plane * planes
        segment_bytes = lambda k: min(rows, h - (k % per_plane) * rows) * plane_bytes_per_row  # noqa: E731
    offsets, counts = values.get(offsets_tag), values.get(counts_tag)
    for tag, v in ((offsets_tag, offsets), (counts_tag, counts)):
        if v is None:
            raise TinfitError(f"{path}: TIFF lacks the {_TIFF_TAGS[tag][0]} tag")
        if len(v) != segments:
            raise TinfitError(f"{path}: TIFF tag {_TIFF_TAGS[tag][0]} ({tag}) has {len(v)} values, the {h}×{w} image needs {segments}")
    for k, (at, n) in enumerate(zip(offsets, counts)):
        if at < 0 or n < 0 or at + n > size:
            raise TinfitError(f"{path}: TIFF: {'tile' if tiled else 'strip'} {k} ({n} bytes at {at}) lies outside the {size}-byte file")
        if compression == 1 and n < segment_bytes(k):
            raise TinfitError(f"{path}: TIFF: uncompressed {'tile' if tiled else 'strip'} {k} holds {n} bytes, the header claims {segment_bytes(k)}")
    layout = _TiffLayout(h, w, spp, bits, sample_format, compression, values)
    _check_decoded_size(path, f"{h}×{w}×{spp} samples of {bits} bits", h * w * spp * bits // 8, sum(counts), layout.codec)
    return layout


# The GeoKeys tinfit reads. Each holds a code: a SHORT stored in the GeoKeyDirectoryTag itself
# (its TIFFTagLocation 0; GeoTIFF 1.1, 7.1.4).
_GEOKEYS = {1024: "GTModelTypeGeoKey", 1025: "GTRasterTypeGeoKey", 2048: "GeographicTypeGeoKey", 2054: "GeogAngularUnitsGeoKey", 3072: "ProjectedCSTypeGeoKey"}


def _geotiff(path, layout: _TiffLayout):
    """(Transform or None, nodata or None, GeoKeys {name: code}) of a checked TIFF, all from the
    checked IFD.

    - The GeoKeys are those of ``_GEOKEYS``, read from the directory's entries; one stored
      elsewhere (in GeoDoubleParams or GeoAsciiParams) maps to None, which ``_geokey_code``
      refuses. tifffile parses the same keys (``test_geokeys_agree_with_tifffile`` compares them
      on every corpus file), but its parse imports its EPSG tables: 35 ms, a tenth of a quick-start
      command, on every read of a GeoTIFF.
    - The model tags come from the IFD because tifffile's ``geotiff_tags`` is None unless a
      GeoKeyDirectoryTag is present, so a pixel scale and a tiepoint alone — a georeference GDAL
      reads, and every GEO fixture of tests/test_io.py — would be lost.
    - tifffile's ``TiffPage.nodata`` is 0 when GDAL_NODATA is absent (indistinguishable from a
      sentinel of 0) and is reset to 0 when the value does not fit the samples' dtype."""
    v = layout.values
    keys = {}
    if 34735 in v:
        d = v[34735]
        if len(d) < 4 or d[0] != 1 or len(d) < 4 + 4 * d[3]:
            raise TinfitError(f"{path}: TIFF: damaged GeoKeyDirectoryTag (version {d[0]}, {len(d)} values for {d[3] if len(d) > 3 else '?'} keys)")
        for k in range(4, 4 + 4 * d[3], 4):
            key, location, count, value = d[k : k + 4]
            if key in _GEOKEYS:
                keys[_GEOKEYS[key]] = value if location == 0 and count == 1 else None
    if 33922 in v and len(v[33922]) % 6:
        raise TinfitError(f"{path}: TIFF tag ModelTiepointTag (33922) has {len(v[33922])} values, expected a multiple of 6")
    scale, tie, matrix = v.get(33550), v.get(33922), v.get(34264)
    tf = None
    raster_type = _geokey_code(path, keys, "GTRasterTypeGeoKey")
    if raster_type not in (None, 1, 2):
        raise TinfitError(f"{path}: GeoTIFF: GTRasterTypeGeoKey {raster_type} is neither PixelIsArea (1) nor PixelIsPoint (2)")
    half = 0.0 if raster_type == 2 else 0.5
    if scale is not None and tie is not None:
        sx, sy = scale[0], scale[1]
        i, j, x, y = tie[0], tie[1], tie[3], tie[4]  # the first tiepoint
        for name, value in (("ModelPixelScaleTag", (sx, sy)), ("ModelTiepointTag", (i, j, x, y))):
            if not all(math.isfinite(c) for c in value):
                raise TinfitError(f"{path}: GeoTIFF: {name} holds a value that is not finite")
        if not (sx > 0 and sy > 0):
            raise TinfitError(f"{path}: GeoTIFF: ModelPixelScaleTag: pixel size {sx!r} × {sy!r} is not positive")
        tf = Transform(x + (half - i) * sx, y - (half - j) * sy, sx, sy)
    elif matrix is not None:
        m = matrix
        if not all(math.isfinite(c) for c in m):
            raise TinfitError(f"{path}: GeoTIFF: ModelTransformationTag holds a value that is not finite")
        if m[1] != 0 or m[4] != 0:
            raise TinfitError(f"{path}: GeoTIFF: a rotated or sheared ModelTransformationTag is not supported")
        sx, sy = m[0], -m[5]
        if not (sx > 0 and sy > 0):
            raise TinfitError(f"{path}: GeoTIFF: ModelTransformationTag: pixel size {sx!r} × {sy!r} is not positive (north-up rasters only)")
        tf = Transform(m[3] + half * sx, m[7] - half * sy, sx, sy)
    if tf is not None:
        _check_grid(path, tf, (layout.height, layout.width), "GeoTIFF tags")
    nodata = None
    if 42113 in v:
        text = v[42113].strip()
        try:
            nodata = float(text)
        except ValueError:
            raise TinfitError(f"{path}: GDAL_NODATA {text!r} is not a number") from None
    return tf, nodata, keys


def _geokey_code(path, keys, name):
    """A GeoKey that holds a code (a SHORT stored in the directory), as an int, or None."""
    if name not in keys:
        return None
    if keys[name] is None:
        raise TinfitError(f"{path}: GeoTIFF: {name} is not a code stored in the GeoKeyDirectoryTag")
    return int(keys[name])


def geotiff_tags(path):
    """(Transform or None, nodata or None) from a GeoTIFF's tags, checked."""
    path = os.fspath(path)
    with _quiet_tifffile():
        tf, nodata, _ = _geotiff(path, _tiff_layout(path))
    return tf, nodata


def _read_tiff(path, window, channel):
    layout = _tiff_layout(path)
    tf, nodata, _ = _geotiff(path, layout)
    try:
        # The size bound is checked on the strips or tiles already (a tighter one than the file).
        return _read_oiio(path, window, channel, tf, nodata)
    except TinfitError as exc:
        if layout.compression in (1, 5, 8, 32946, 32773) or "not configured" not in str(exc):
            raise
    # OpenImageIO's libtiff lacks this codec (zstd, lzma, webp…): tifffile may have it.
    return _read_tifffile(path, window, channel, layout, tf, nodata)


def _read_tifffile(path, window, channel, layout: _TiffLayout, tf, nodata):
    import tifffile

    try:
        with tifffile.TiffFile(path) as tif:
            a = tif.pages.first.asarray(maxworkers=1)
    except MemoryError:
        raise
    except Exception as exc:  # noqa: BLE001 — a codec on damaged data raises its own types (LZMAError…)
        if isinstance(exc, ImportError) or "imagecodecs" in str(exc):
            raise TinfitError(f"{path}: the TIFF is {layout.codec}-compressed; decoding it needs the imagecodecs package: pip install imagecodecs") from None
        raise TinfitError(f"{path}: cannot decode its {layout.codec} data ({type(exc).__name__}: {_one_line(exc)})") from None
    planar = layout.values.get(284, (1,))[0] == 2 and layout.samples > 1
    a = a.reshape((layout.samples, layout.height, layout.width) if planar else (layout.height, layout.width, layout.samples))
    names = ["Y"] if layout.samples == 1 else list("RGBA"[: layout.samples]) if layout.samples <= 4 else [f"channel{k}" for k in range(layout.samples)]
    ch = _pick_channel(path, names, channel)
    z = a[ch] if planar else a[..., ch]
    full = (layout.height, layout.width)
    win = _window(path, full, window)
    return _finish(path, np.array(z[win.slices]), full, win, tf, nodata)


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


def coordinate_system(path: str | os.PathLike[str]) -> CoordinateSystem:
    """The coordinate system of a heightfield file: GeoTIFF GeoKeys (GTModelTypeGeoKey,
    GeographicTypeGeoKey, ProjectedCSTypeGeoKey, GeogAngularUnitsGeoKey), WGS84 longitude and
    latitude for an SRTM ``.hgt`` file named after its corner (N37W122.hgt), or an EXR's
    ``tinfit:epsg`` attribute (its kind known only for EPSG:4326)."""
    path = os.fspath(path)
    kind = detect_format(path)
    if kind == "hgt":
        return CoordinateSystem("geographic", 4326, 9102) if _hgt_corner(path) else CoordinateSystem(None)
    if kind == "exr":
        # An EXR names only an EPSG code (tinfit:epsg); whether it is geographic needs a CRS
        # database, except for the one code everyone knows.
        _, _, epsg = _exr_header(path)
        return CoordinateSystem("geographic", 4326, 9102) if epsg == 4326 else CoordinateSystem(None, epsg)
    if kind != "tiff":
        return CoordinateSystem(None)
    try:
        with _quiet_tifffile():
            _, _, keys = _geotiff(path, _tiff_layout(path))
    except TinfitError:
        raise
    except OSError as exc:
        raise TinfitFileError(f"{path}: cannot read ({_one_line(exc)})", path) from None
    except (ValueError, EOFError, IndexError, KeyError, RuntimeError) as exc:
        raise TinfitError(f"{path}: cannot read ({_one_line(exc)})") from None
    model = _MODEL_TYPES.get(_geokey_code(path, keys, "GTModelTypeGeoKey"))
    if model == "geographic":
        return CoordinateSystem(model, _geokey_code(path, keys, "GeographicTypeGeoKey"), _geokey_code(path, keys, "GeogAngularUnitsGeoKey"))
    if model == "projected":
        return CoordinateSystem(model, _geokey_code(path, keys, "ProjectedCSTypeGeoKey"))
    return CoordinateSystem(model)
