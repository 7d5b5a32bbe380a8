"""Reading every heightfield format (whole and by window), refusing damaged and hostile files with one
line, and writing every mesh format."""

import os
import re
import struct

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from tinfit.io.mesh import export

Z = hf.fbm(70, seed=3)[:, :61].copy()  # not square: catches transposes


def _oiio_write(path, data, fmt, channels=("Z",), tile=None, compression=None):
    import OpenImageIO as oiio

    data = data.reshape(data.shape[0], data.shape[1], -1)
    spec = oiio.ImageSpec(data.shape[1], data.shape[0], data.shape[2], fmt)
    spec.channelnames = channels
    if tile:
        spec.tile_width = spec.tile_height = tile
    if compression:
        spec.attribute("compression", compression)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec) and out.write_image(data) and out.close(), oiio.geterror()


@pytest.mark.parametrize("window", [None, (5, 40, 7, 50)])
def test_float_exr_scanline_and_tiled(tmp_path, window):
    sl = slice(None) if window is None else (slice(window[0], window[1]), slice(window[2], window[3]))
    for tile in (None, 16):
        p = tmp_path / f"z{tile}.exr"
        _oiio_write(p, Z, "float", tile=tile)
        r = tinfit.read(p, window=window)
        np.testing.assert_array_equal(r.z, Z[sl])


def test_half_exr_and_channel_choice(tmp_path):
    p = tmp_path / "rgb.exr"
    data = np.stack([Z, Z * 2, Z * 3], axis=-1).astype(np.float16)
    _oiio_write(p, data, "half", channels=("R", "G", "B"))
    r = tinfit.read(p)
    assert r.z.dtype == np.float32
    np.testing.assert_array_equal(r.z, Z.astype(np.float16).astype(np.float32))
    np.testing.assert_array_equal(tinfit.read(p, channel="G").z, (Z * 2).astype(np.float16).astype(np.float32))
    with pytest.raises(tinfit.TinfitError, match="no channel 'Q'"):
        tinfit.read(p, channel="Q")


def test_png_8_and_16_bit_keep_integer_values(tmp_path):
    for dtype, fmt in ((np.uint8, "uint8"), (np.uint16, "uint16")):
        z = (np.arange(12 * 9).reshape(12, 9) * (3 if dtype == np.uint8 else 600)).astype(dtype)
        p = tmp_path / f"z{fmt}.png"
        _oiio_write(p, z, fmt)
        r = tinfit.read(p)
        assert r.z.dtype == dtype
        np.testing.assert_array_equal(r.z, z)
        np.testing.assert_array_equal(tinfit.read(p, window=(2, 8, 1, 5)).z, z[2:8, 1:5])


def test_geotiff_tags(tmp_path):
    import tifffile

    p = tmp_path / "geo.tif"
    # 30 m pixels, top-left corner at (500000, 4100000), PixelIsArea, nodata −9999.
    z = Z.copy()
    z[0, 0] = -9999
    tifffile.imwrite(
        p,
        z,
        extratags=[
            (33550, "d", 3, (30.0, 30.0, 0.0)),
            (33922, "d", 6, (0.0, 0.0, 0.0, 500000.0, 4100000.0, 0.0)),
            (42113, "s", 0, "-9999", True),
        ],
    )
    r = tinfit.read(p)
    np.testing.assert_array_equal(r.z, z)
    assert r.transform == tinfit.Transform(500015.0, 4099985.0, 30.0, 30.0)
    assert r.nodata == -9999.0
    w = tinfit.read(p, window=(10, 20, 4, 9))
    # A window's transform is the file's with the window's offset: its first sample is (10, 4).
    assert w.transform == tinfit.Transform(500015.0, 4099985.0, 30.0, 30.0, row0=10, col0=4)
    assert (w.transform.x(0), w.transform.y(0)) == (500015.0 + 4 * 30, 4099985.0 - 10 * 30)
    tin = tinfit.fit(r, tol=5.0)
    assert tin.vertices[:, 0].min() == 500015.0


def test_hgt(tmp_path):
    n = 31
    z = (np.arange(n * n).reshape(n, n) % 500).astype(">i2")
    z[3, 4] = -32768
    p = tmp_path / "N37W122.hgt"
    p.write_bytes(z.tobytes())
    r = tinfit.read(p)
    np.testing.assert_array_equal(r.z, z.astype(np.int16))
    assert r.nodata == -32768
    assert r.transform == tinfit.Transform(-122.0, 38.0, 1 / 30, 1 / 30)
    np.testing.assert_array_equal(tinfit.read(p, window=(1, 5, 2, 9)).z, z[1:5, 2:9])
    (tmp_path / "bad.hgt").write_bytes(b"\0" * 101)
    with pytest.raises(tinfit.TinfitError, match="n×n big-endian int16"):
        tinfit.read(tmp_path / "bad.hgt")


def test_ascii_grid(tmp_path):
    z = np.round(Z[:6, :5].astype(np.float64), 2)
    z[1, 1] = -9999
    lines = ["ncols 5", "nrows 6", "xllcorner 100", "yllcorner 200", "cellsize 10", "NODATA_value -9999"]
    lines += [" ".join(f"{v:.2f}" for v in row) for row in z]
    p = tmp_path / "z.asc"
    p.write_text("\n".join(lines) + "\n")
    r = tinfit.read(p)
    np.testing.assert_array_equal(r.z, z)
    assert r.nodata == -9999
    assert r.transform == tinfit.Transform(105.0, 200 + 60 - 5.0, 10.0, 10.0)
    np.testing.assert_array_equal(tinfit.read(p, window=(2, 5, 1, 3)).z, z[2:5, 1:3])
    p.write_text("\n".join(lines[:-2]) + "\n")
    with pytest.raises(tinfit.TinfitError, match="truncated"):
        tinfit.read(p)


def test_npy_window_and_content_sniffing(tmp_path):
    p = tmp_path / "heights.dat"  # no telling suffix: the magic bytes decide
    with open(p, "wb") as f:
        np.save(f, Z)
    np.testing.assert_array_equal(tinfit.read(p).z, Z)
    np.testing.assert_array_equal(tinfit.read(p, window=(0, 3, 0, 2)).z, Z[:3, :2])
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(tinfit.TinfitError, match="not a heightfield"):
        tinfit.read(tmp_path / "x.txt")
    with pytest.raises(tinfit.TinfitError, match="outside"):
        tinfit.read(p, window=(0, 100, 0, 2))


# --- hostile input: readers check before they trust ------------------------------------------------

CORPUS = os.path.join(os.path.dirname(__file__), "fuzz", "corpus")
_TIFF_CODES = {1: "B", 3: "H", 4: "I", 9: "i", 11: "f", 12: "d", 16: "Q"}


def tiff_bytes(z, *, tags=(), drop=(), compression=1, encode=None, order="<", rows_per_strip=None):
    """A classic TIFF of float32 ``z`` written by hand, so that tags can have any type and count:
    ``tags`` are (tag, type, values) entries, added or replacing the image's own (an ASCII value
    is a str), ``drop`` tags to leave out. The strips follow the IFD and its values."""
    h, w = z.shape
    rows = rows_per_strip or h
    strips = [z[r : r + rows].astype(order + "f4").tobytes() for r in range(0, h, rows)]
    if encode is not None:
        strips = [encode(b) for b in strips]
    entries = {256: (4, [w]), 257: (4, [h]), 258: (3, [32]), 259: (3, [compression]), 262: (3, [1]), 277: (3, [1])}
    entries |= {278: (4, [rows]), 279: (4, [len(b) for b in strips]), 339: (3, [3]), 273: (4, [0] * len(strips))}
    entries |= {tag: (typ, values) for tag, typ, values in tags}
    given_offsets = any(tag == 273 for tag, _, _ in tags)
    for tag in drop:
        entries.pop(tag, None)

    def encode_file(strip_offsets):
        e = dict(entries)
        if 273 in e and not given_offsets:
            e[273] = (4, strip_offsets)
        ifd = bytearray(struct.pack(order + "H", len(e)))
        extra = bytearray()
        values_at = 8 + 2 + 12 * len(e) + 4
        for tag in sorted(e):
            typ, values = e[tag]
            raw = values.encode() + b"\0" if typ == 2 else struct.pack(order + _TIFF_CODES[typ] * len(values), *values)
            count = len(raw) if typ == 2 else len(values)
            if len(raw) <= 4:
                ifd += struct.pack(order + "HHI", tag, typ, count) + raw.ljust(4, b"\0")
            else:
                ifd += struct.pack(order + "HHII", tag, typ, count, values_at + len(extra))
                extra += raw + b"\0" * (len(raw) % 2)
        ifd += struct.pack(order + "I", 0)
        return (b"II" if order == "<" else b"MM") + struct.pack(order + "HI", 42, 8) + bytes(ifd) + bytes(extra)

    offsets, at = [], len(encode_file([0] * len(strips)))
    for b in strips:
        offsets.append(at)
        at += len(b)
    return encode_file(offsets) + b"".join(strips)


GEO = [(33550, 12, (30.0, 30.0, 0.0)), (33922, 12, (0.0, 0.0, 0.0, 500000.0, 4100000.0, 0.0))]
SMALL = Z[:12, :9].astype(np.float32)


def _read_error(tmp_path, name, data):
    """The one-line message of the TinfitError that reading ``data`` as ``name`` raises."""
    p = tmp_path / name
    p.write_bytes(data)
    with pytest.raises(tinfit.TinfitError) as info:
        tinfit.read(p)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(p)), message
    return message


def _corpus(name):
    with open(os.path.join(CORPUS, name), "rb") as f:
        return f.read()


def test_hand_written_tiff_reads_as_written(tmp_path):
    p = tmp_path / "ok.tif"
    p.write_bytes(tiff_bytes(SMALL, tags=GEO, rows_per_strip=5))
    r = tinfit.read(p)
    np.testing.assert_array_equal(r.z, SMALL)
    assert r.transform == tinfit.Transform(500015.0, 4099985.0, 30.0, 30.0)


@pytest.mark.parametrize(
    "tags, drop, expected",
    [
        ([(256, 12, (9.0,))], (), r"ImageWidth \(256\) has type DOUBLE, expected an integer type$"),
        ([(256, 3, (0,))], (), r"image of 0×12 samples"),
        ([(257, 4, (12, 12))], (), r"ImageLength \(257\) has 2 values, expected 1"),
        ([(258, 3, (12,))], (), r"12-bit float samples"),
        ([(258, 3, (32, 32))], (), r"BitsPerSample \(258\) has 2 values for 1 samples per pixel"),
        ([(339, 3, (7,))], (), r"SampleFormat 7"),
        ([(262, 3, (3,))], (), r"PhotometricInterpretation 3"),
        ([(33550, 3, (30, 30, 0))], (), r"ModelPixelScaleTag \(33550\) has type SHORT, expected FLOAT or DOUBLE"),
        ([(33550, 12, (30.0, 30.0))], (), r"ModelPixelScaleTag \(33550\) has 2 values, expected 3"),
        ([(33922, 12, (0.0, 0.0, 0.0, 500000.0, 4100000.0))], (), r"ModelTiepointTag \(33922\) has 5 values, expected a multiple of 6"),
        ([(34735, 3, (1, 1, 0, 2, 1024, 0, 1, 1))], (), r"damaged GeoKeyDirectoryTag \(version 1, 8 values for 2 keys\)"),
        ([(34735, 4, (1, 1, 0, 0))], (), r"GeoKeyDirectoryTag \(34735\) has type LONG, expected SHORT"),
        ([(34735, 3, (1, 1, 0, 1, 1025, 0, 1, 9))], (), r"GTRasterTypeGeoKey 9 is neither"),
        ([(34735, 3, (1, 1, 0, 1, 1025, 34736, 1, 0))], (), r"GTRasterTypeGeoKey is not a code stored in the GeoKeyDirectoryTag"),
        ([(42113, 2, "nodata!")], (), r"GDAL_NODATA 'nodata!' is not a number"),
        ([(273, 4, (8, 16))], (), r"StripOffsets \(273\) has 2 values, the 12×9 image needs 1"),
        ([(279, 4, (40,))], (), r"uncompressed strip 0 holds 40 bytes, the header claims 432"),
        ([(273, 4, (1 << 30,))], (), r"strip 0 \(432 bytes at 1073741824\) lies outside"),
        ([(273, 9, (-400,))], (), r"strip 0 \(432 bytes at -400\) lies outside"),
        ([], (273,), r"lacks the StripOffsets tag"),
        ([(322, 3, (20,)), (323, 3, (16,)), (324, 4, (8,)), (325, 4, (8,))], (), r"tiles of 20×16 samples"),
        ([(317, 3, (3,)), (339, 3, (1,)), (258, 3, (16,))], (), r"Predictor 3 does not fit"),
        ([(32997, 4, (4,))], (), r"volumes"),
    ],
)
def test_tiff_tags_of_unexpected_type_count_or_range(tmp_path, tags, drop, expected):
    message = _read_error(tmp_path, "bad.tif", tiff_bytes(SMALL, tags=tags, drop=drop))
    assert re.search(expected, message), message


def test_tiff_integer_fields_of_any_integer_type_read_as_libtiff_reads_them(tmp_path):
    """SHORT where LONG is usual and the reverse, as sloppy writers do: the same raster."""
    p = tmp_path / "types.tif"
    p.write_bytes(tiff_bytes(SMALL, tags=GEO + [(256, 3, (9,)), (257, 3, (12,)), (258, 4, (32,)), (259, 4, (1,)), (339, 4, (3,)), (278, 3, (5,))], rows_per_strip=5))
    r = tinfit.read(p)
    np.testing.assert_array_equal(r.z, SMALL)
    assert r.transform == tinfit.Transform(500015.0, 4099985.0, 30.0, 30.0)


def test_tiff_tag_values_beyond_the_file_and_duplicate_tags(tmp_path):
    good = tiff_bytes(SMALL, tags=GEO)
    n = struct.unpack("<H", good[8:10])[0]
    tags = [struct.unpack("<H", good[10 + 12 * k : 12 + 12 * k])[0] for k in range(n)]
    entry = 10 + 12 * tags.index(33550)

    def patched(at, raw):
        data = bytearray(good)
        data[at : at + len(raw)] = raw
        return bytes(data)

    beyond = patched(entry + 8, struct.pack("<I", len(good) - 4))  # its three doubles run off the end
    assert "ModelPixelScaleTag (33550): its 3 values at offset" in _read_error(tmp_path, "a.tif", beyond)
    twice = patched(entry + 12, struct.pack("<H", 33550))  # the next entry (the tiepoint) renamed
    assert "ModelPixelScaleTag (33550) appears twice" in _read_error(tmp_path, "b.tif", twice)
    many = patched(entry + 4, struct.pack("<I", 0x7FFFFFFF))
    assert "ModelPixelScaleTag (33550) has 2147483647 values, expected 3" in _read_error(tmp_path, "c.tif", many)
    tiepoints = 10 + 12 * tags.index(33922)
    many = patched(tiepoints + 4, struct.pack("<I", 0x7FFFFFFF))  # any number of tiepoints is allowed, not beyond the file
    assert "ModelTiepointTag (33922) has 2147483647 values, more than the file holds" in _read_error(tmp_path, "d.tif", many)


@pytest.mark.parametrize("cut", [2, 5, 8, 9, 10, 40, 100, 150, -300, -1])
def test_truncated_tiff_headers(tmp_path, cut):
    _read_error(tmp_path, "cut.tif", tiff_bytes(SMALL, tags=GEO)[:cut])


def test_tiff_version_must_be_42_or_43(tmp_path):
    data = tiff_bytes(SMALL)
    assert "not a TIFF (version 44" in _read_error(tmp_path, "v.tif", data[:2] + struct.pack("<H", 44) + data[4:])


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("name", sorted(os.listdir(CORPUS)))
def test_every_truncation_of_every_seed_is_a_tinfit_error_or_a_raster(tmp_path, name):
    """Each corpus file cut at every 3rd byte of its first 300 and at 20 points after: each read
    is a one-line TinfitError or a raster, quickly (warnings are errors here)."""
    import time

    data = _corpus(name)
    cuts = sorted(set(range(0, min(300, len(data)), 3)) | set(np.linspace(0, len(data) - 1, 20).astype(int).tolist()))
    p = tmp_path / name
    errors = 0
    for cut in cuts:
        p.write_bytes(data[:cut])
        t0 = time.perf_counter()
        try:
            assert tinfit.read(p).z.ndim == 2
        except tinfit.TinfitError as exc:
            assert "\n" not in str(exc)
            errors += 1
        assert time.perf_counter() - t0 < 2.0, cut
    assert errors >= len(cuts) // 2  # most cuts lose data the header promised


def test_a_tall_thin_tiff_claim_is_refused_before_decoding(tmp_path):
    """The hostile 131,081×13 case: a small TIFF whose ImageLength says 131081 rows."""
    import time
    import zlib

    z = Z[:12, :13].astype(np.float32)
    t0 = time.perf_counter()
    message = _read_error(tmp_path, "thin.tif", tiff_bytes(z, tags=[(257, 4, (131081,))]))
    assert "StripOffsets (273) has 1 values, the 131081×13 image needs 10924" in message, message
    # One deflate strip for all the rows: the claim is bounded by what deflate can expand to.
    message = _read_error(tmp_path, "thin-deflate.tif", tiff_bytes(z, compression=8, encode=zlib.compress, tags=[(257, 4, (131081,)), (278, 4, (131081,))]))
    assert "damaged header: 131081×13×1 samples of 32 bits would take 6,816,212 bytes" in message, message
    assert time.perf_counter() - t0 < 1.0


def _npy(header: str, body=b"\0" * 64, version=(1, 0)) -> bytes:
    text = header.encode("latin-1")
    text += b" " * (64 - (10 + len(text) + 1) % 64) + b"\n"
    return b"\x93NUMPY" + bytes(version) + struct.pack("<H", len(text)) + text + body


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize(
    "header, expected",
    [
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (4, 4)}", None),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (4, 4), }", None),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (400, 4), }", "truncated: a 400×4 float32 array needs 6,400 bytes"),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (2**62, 4), }", "not a dictionary literal"),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (4611686018427387904, 4), }", "truncated"),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (-1, 4), }", "is not a tuple of sizes"),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (4,), }", "expected a 2-D array"),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 4), }", "at least 2×2 samples, got 1×4"),
        ("{'descr': '<c16', 'fortran_order': False, 'shape': (2, 2), }", "expected numeric heights"),
        ("{'descr': '|O', 'fortran_order': False, 'shape': (2, 2), }", "expected numeric heights"),
        ("{'descr': 'xx', 'fortran_order': False, 'shape': (2, 2), }", "descr 'xx' is not a dtype"),
        ("{'descr': ' True,  True, >i2', 'fortran_order': False, 'shape': (2, 2), }", "is not a dtype"),  # numpy: SyntaxError
        ("{'descr': '<f4', 'fortran_order': 1, 'shape': (2, 2), }", "fortran_order 1 is not True or False"),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), 'x': 1}", "exactly the keys"),
        ("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2", "not a dictionary literal"),
        ("{'descr': '<f4\", 'fortran_order': False, 'shape': (2, 2), }", "not a dictionary literal"),
        ("{'descr\\: '<f4', 'fortran_order': False, 'shape': (2, 2), }", "not a dictionary literal"),
        ("[" * 3000 + "]" * 3000, "not a dictionary literal"),
    ],
)
def test_npy_headers_that_lie(tmp_path, header, expected):
    p = tmp_path / "h.npy"
    p.write_bytes(_npy(header))
    if expected is None:
        assert tinfit.read(p).z.shape == (4, 4)
    else:
        with pytest.raises(tinfit.TinfitError, match=re.escape(expected)):
            tinfit.read(p)


def test_npy_version_and_header_length(tmp_path):
    p = tmp_path / "v.npy"
    p.write_bytes(_npy("{'descr': '<f4', 'fortran_order': False, 'shape': (4, 4), }", version=(9, 0)))
    with pytest.raises(tinfit.TinfitError, match=r"unknown .npy format version 9.0"):
        tinfit.read(p)
    p.write_bytes(b"\x93NUMPY\x01\x00\xff\xff{")
    with pytest.raises(tinfit.TinfitError, match="longer than the file"):
        tinfit.read(p)


def test_npy_of_any_byte_order_and_layout_comes_back_native(tmp_path):
    for order in ("C", "F"):
        for dtype in (">i2", "<f8", ">f4", "u1"):
            a = np.array(Z[:6, :5] * 10, dtype=dtype, order=order)
            p = tmp_path / f"a{order}{dtype.strip('<>|')}.npy"
            np.save(p, a)
            r = tinfit.read(p)
            assert r.z.dtype.isnative and r.z.dtype == a.dtype.newbyteorder("=")
            np.testing.assert_array_equal(r.z, a)
            np.testing.assert_array_equal(tinfit.read(p, window=(1, 4, 2, 5)).z, a[1:4, 2:5])


def test_fifo_and_devices_are_refused_at_once_with_one_line(tmp_path):
    import subprocess
    import sys

    from tinfit.io.mesh.read import read_mesh

    fifo = tmp_path / "dem.asc"
    os.mkfifo(fifo)
    with pytest.raises(tinfit.TinfitError, match="dem.asc: is a FIFO, not a regular file"):
        tinfit.read(fifo)  # opening it would block until a writer came
    r = subprocess.run([sys.executable, "-m", "tinfit.cli", str(fifo), "--tol", "1", "-o", str(tmp_path / "x.obj")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "is a FIFO" in r.stderr, r.stderr
    with pytest.raises(tinfit.TinfitError, match="/dev/null: is a device, not a regular file"):
        tinfit.read("/dev/null")
    mesh_fifo = tmp_path / "m.obj"
    os.mkfifo(mesh_fifo)
    with pytest.raises(tinfit.TinfitError, match="m.obj: is a FIFO, not a regular file"):
        read_mesh(mesh_fifo)


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize(
    "tags, expected",
    [
        ([(33550, 12, (0.0, 30.0, 0.0))], r"pixel size 0.0 × 30.0 is not positive"),
        ([(33550, 12, (30.0, -30.0, 0.0))], r"pixel size 30.0 × -30.0 is not positive"),
        ([(33550, 12, (float("nan"), 30.0, 0.0))], r"ModelPixelScaleTag holds a value that is not finite"),
        ([(33922, 12, (0.0, 0.0, 0.0, float("inf"), 4100000.0, 0.0))], r"ModelTiepointTag holds a value that is not finite"),
        ([(33550, 12, (1e308, 30.0, 0.0))], r"the far corner of 12×9 samples lies at infinity"),
        ([(33550, 12, (1e-12, 1e-12, 0.0))], r"pixel width 1e-12 is below the float64 resolution"),
    ],
)
def test_geotiff_georeference_must_be_finite_and_positive(tmp_path, tags, expected):
    tags = list({tag: (tag, typ, v) for tag, typ, v in GEO + tags}.values())
    message = _read_error(tmp_path, "geo.tif", tiff_bytes(SMALL, tags=tags))
    assert re.search(expected, message), message


@pytest.mark.filterwarnings("error")
def test_geotiff_transformation_matrix_checks(tmp_path):
    north_up = [30.0, 0, 0, 500000.0, 0, -30.0, 0, 4100000.0, 0, 0, 0, 0, 0, 0, 0, 1]

    def with_matrix(**changes):
        m = list(north_up)
        for k, v in changes.items():
            m[int(k[1:])] = v
        return tiff_bytes(SMALL, tags=[(34264, 12, m)])

    p = tmp_path / "m.tif"
    p.write_bytes(with_matrix())
    assert tinfit.read(p).transform == tinfit.Transform(500015.0, 4099985.0, 30.0, 30.0)
    assert "rotated or sheared" in _read_error(tmp_path, "r.tif", with_matrix(m1=0.5))
    assert "north-up rasters only" in _read_error(tmp_path, "s.tif", with_matrix(m5=30.0))
    assert "not finite" in _read_error(tmp_path, "n.tif", with_matrix(m7=float("nan")))


def test_geokeys_agree_with_tifffile():
    """tinfit reads its GeoKeys from the raw GeoKeyDirectoryTag; on every corpus GeoTIFF they are
    what tifffile's GeoTIFF parsing gives for the same keys."""
    import tifffile

    from tinfit.io.raster import _GEOKEYS, _geotiff, _tiff_layout

    checked = 0
    for name in sorted(os.listdir(CORPUS)):
        path = os.path.join(CORPUS, name)
        if name.endswith(".tif"):
            with tifffile.TiffFile(path) as tif:
                geo = tif.pages.first.geotiff_tags or {}
            expected = {k: int(v) for k, v in geo.items() if k in _GEOKEYS.values()}
            _, _, keys = _geotiff(path, _tiff_layout(path))
            assert keys == expected
            checked += bool(geo)
    assert checked >= 5


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize(
    "header, expected",
    [
        ({"cellsize": "0"}, "cellsize 0.0 is not a positive size"),
        ({"cellsize": "-10"}, "cellsize -10.0 is not a positive size"),
        ({"cellsize": "nan"}, "cellsize nan is not a positive size"),
        ({"cellsize": "inf"}, "cellsize inf is not a positive size"),
        ({"xllcorner": "inf"}, "xllcorner inf is not finite"),
        ({"yllcorner": "-inf"}, "yllcorner -inf is not finite"),
        ({"yllcorner": "nan"}, "yllcorner nan is not finite"),
        ({"cellsize": "1e308"}, "origin y inf is not finite"),
        ({"xllcorner": "1e300", "cellsize": "1e-300"}, "below the float64 resolution"),
        ({"cellsize": "ten"}, "cellsize 'ten' is not a number"),
        ({"nrows": "1e3"}, "nrows '1e3' is not a whole number"),
        ({"nrows": "99999999999999999999"}, "cannot fit in the"),
        ({"ncols": "0"}, "at least 2×2 samples, got 6×0"),
        ({"bogus": "1"}, "unknown key 'bogus'"),
        ({"nodata_value": "none"}, "nodata_value 'none' is not a number"),
    ],
)
def test_ascii_grid_header_checks(tmp_path, header, expected):
    values = {"ncols": "5", "nrows": "6", "xllcorner": "100", "yllcorner": "200", "cellsize": "10"} | header
    rows = [" ".join(["1.5"] * 5)] * 6
    p = tmp_path / "z.asc"
    p.write_text("\n".join(f"{k} {v}" for k, v in values.items()) + "\n" + "\n".join(rows) + "\n")
    with pytest.raises(tinfit.TinfitError, match=re.escape(expected)):
        tinfit.read(p)


def test_ascii_grid_dx_dy_duplicates_and_bad_values(tmp_path):
    rows = "\n".join(" ".join(str(r * 10 + c) for c in range(5)) for r in range(6))
    p = tmp_path / "z.asc"
    p.write_text("ncols 5\nnrows 6\nxllcorner 100\nyllcorner 200\ndx 10\ndy 20\n" + rows + "\n")
    assert tinfit.read(p).transform == tinfit.Transform(105.0, 200 + 6 * 20 - 10.0, 10.0, 20.0)
    p.write_text("ncols 5\nnrows 6\ncellsize 10\nCELLSIZE 10\n" + rows + "\n")
    with pytest.raises(tinfit.TinfitError, match="CELLSIZE given twice"):
        tinfit.read(p)
    p.write_text("ncols 5\nnrows 6\ncellsize 10\n" + rows.replace("23", "2x3") + "\n")
    with pytest.raises(tinfit.TinfitError, match="row 2 holds a value that is not a number"):
        tinfit.read(p)


def test_hgt_named_off_the_globe(tmp_path):
    p = tmp_path / "N95E000.hgt"
    p.write_bytes(np.zeros((11, 11), ">i2").tobytes())
    with pytest.raises(tinfit.TinfitError, match="latitude 95, longitude 0, outside the globe"):
        tinfit.read(p)


def _zstd_raw_frame(data: bytes) -> bytes:
    """A valid Zstandard frame of raw (stored) blocks: Python 3.11 has no zstd encoder, and the
    format lets a frame carry its bytes as they are."""
    out = struct.pack("<IBI", 0xFD2FB528, 0xA0, len(data))  # single segment, 4-byte content size
    blocks = [data[i : i + 65536] for i in range(0, len(data), 65536)] or [b""]
    for k, block in enumerate(blocks):
        out += (int(k == len(blocks) - 1) | len(block) << 3).to_bytes(3, "little") + block  # block type 0: raw
    return out


def test_codec_openimageio_lacks_is_decoded_or_named(tmp_path):
    """OpenImageIO's libtiff is built without zstd and lzma: tifffile decodes those, zstd with
    the imagecodecs package (and without it the message names the codec and the package),
    lzma with Python's own module."""
    import importlib.util
    import lzma

    p = tmp_path / "zstd.tif"
    p.write_bytes(tiff_bytes(SMALL, compression=50000, encode=_zstd_raw_frame))
    if importlib.util.find_spec("imagecodecs") is not None:
        np.testing.assert_array_equal(tinfit.read(p).z, SMALL)
    else:
        with pytest.raises(tinfit.TinfitError, match=r"zstd.tif: the TIFF is ZSTD-compressed; decoding it needs the imagecodecs package: pip install imagecodecs$"):
            tinfit.read(p)
    p = tmp_path / "lzma.tif"
    p.write_bytes(tiff_bytes(SMALL, tags=GEO, compression=34925, encode=lzma.compress, rows_per_strip=5))
    r = tinfit.read(p, window=(2, 9, 1, 6))
    np.testing.assert_array_equal(r.z, SMALL[2:9, 1:6])
    assert r.transform == tinfit.Transform(500015.0, 4099985.0, 30.0, 30.0, row0=2, col0=1)
    damaged = tiff_bytes(SMALL, compression=34925, encode=lambda b: lzma.compress(b)[:12] + b"\xff" * 20 + lzma.compress(b)[32:])
    assert "cannot decode its LZMA data (LZMAError: " in _read_error(tmp_path, "bad-lzma.tif", damaged)


def _png_with_chunk(data: bytes, kind: bytes, body: bytes) -> bytes:
    """``data`` with a chunk inserted right after IHDR, its CRC right."""
    import zlib

    chunk = struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    return data[:33] + chunk + data[33:]


def test_libpng_prints_nothing_beside_our_one_line(tmp_path, capfd):
    import subprocess
    import sys

    good = _corpus("u16.png")
    p = tmp_path / "broken.png"
    p.write_bytes(good[:12] + b"IHDX" + good[16:])  # no IHDR first: libpng prints its error itself
    with pytest.raises(tinfit.TinfitError, match="broken.png: cannot read"):
        tinfit.read(p)
    warned = tmp_path / "warned.png"
    warned.write_bytes(_png_with_chunk(good, b"iCCP", b"bogus\x00\x00not zlib"))  # a warning, then a good image
    assert tinfit.read(warned).z.shape == (24, 19)
    assert capfd.readouterr() == ("", "")
    r = subprocess.run([sys.executable, "-m", "tinfit.cli", str(p), "--tol", "1", "-o", str(tmp_path / "x.obj")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith(f"tinfit: {p}: cannot read"), r.stderr
    assert "libpng error" not in r.stderr


def test_tifffile_logger_is_quiet_during_a_read_and_restored_after(tmp_path, capfd):
    import logging

    logger = logging.getLogger("tifffile")
    before = logger.level
    # A GeoKey stored in a GeoDoubleParamsTag the file lacks: tifffile logs it and goes on.
    p = tmp_path / "geo.tif"
    p.write_bytes(tiff_bytes(SMALL, tags=GEO + [(34735, 3, (1, 1, 0, 1, 3073, 34736, 1, 0))]))
    assert tinfit.read(p).transform == tinfit.Transform(500015.0, 4099985.0, 30.0, 30.0)
    assert capfd.readouterr() == ("", "")
    assert logger.level == before


@pytest.mark.filterwarnings("error")
def test_no_numpy_warning_for_a_sentinel_beyond_the_dtype():
    from tinfit.io.nodata import valid_mask

    z = np.array([[1, 2], [np.inf, 65504]], dtype=np.float16)
    np.testing.assert_array_equal(valid_mask(z, -1e10), [[True, True], [False, True]])
    np.testing.assert_array_equal(valid_mask(z, 2.0), [[True, False], [False, True]])


def test_flat_rasters_of_every_codec_are_not_taken_for_damage(tmp_path):
    """A constant raster compresses as far as a codec goes: each still reads (the size bounds
    are each codec's worst case, not a guess at real DEMs)."""
    import tifffile

    flat = np.full((600, 700), 7, np.uint16)
    p = tmp_path / "flat.png"
    _oiio_write(p, flat, "uint16")
    assert os.path.getsize(p) * 300 < flat.nbytes
    np.testing.assert_array_equal(tinfit.read(p).z, flat)
    for compression in ("none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab"):
        for fmt in ("half", "float"):
            p = tmp_path / f"flat-{compression}-{fmt}.exr"
            _oiio_write(p, flat.astype(np.float32), fmt, compression=compression)
            np.testing.assert_array_equal(tinfit.read(p).z, flat.astype(np.float32), err_msg=p.name)
    for compression in ("lzw", "packbits", "zip"):
        p = tmp_path / f"flat-{compression}.tif"
        _oiio_write(p, flat, "uint16", compression=compression)
        np.testing.assert_array_equal(tinfit.read(p).z, flat, err_msg=p.name)
    for compression in ("zlib", "lzma"):
        p = tmp_path / f"flat-tifffile-{compression}.tif"
        tifffile.imwrite(p, flat.astype(np.float32), compression=compression)
        np.testing.assert_array_equal(tinfit.read(p).z, flat, err_msg=p.name)


def test_oversized_exr_and_png_claims_are_refused(tmp_path):
    """An uncompressed EXR whose data window grows to 30,000 rows and a PNG whose IHDR says
    100,000 × 100,000 samples: each refused, the PNG by its size against the file."""
    import zlib

    exr = bytearray(_corpus("scanline-none.exr"))
    at = exr.index(b"dataWindow\x00box2i\x00") + len(b"dataWindow\x00box2i\x00") + 4
    x0, y0, x1, _ = struct.unpack("<4i", exr[at : at + 16])
    exr[at : at + 16] = struct.pack("<4i", x0, y0, x1, y0 + 30000)
    _read_error(tmp_path, "big.exr", bytes(exr))
    png = bytearray(_corpus("u16-small.png"))
    png[16:24] = struct.pack(">II", 100000, 100000)
    png[29:33] = struct.pack(">I", zlib.crc32(bytes(png[12:29])))
    message = _read_error(tmp_path, "big.png", bytes(png))
    # OpenImageIO has this check for PNG already; ours (the same for every format) is behind it.
    assert re.search(r"damaged header: 100000×100000×1 samples would take 20,000,000,000 bytes|png header claims a 19073 MB image from a 253 byte file", message), message


# --- writers ---------------------------------------------------------------------------------

TIN = tinfit.fit(hf.fbm(65, seed=4), tol=4.0, transform=(654321.5, 4321987.25, 30.0, 30.0))


def _origin_from_comment(text: str) -> np.ndarray:
    i = text.index("tinfit_origin")
    return np.array([float(v) for v in text[i:].split()[1:4]])


def test_obj_round_trips_exactly(tmp_path):
    import trimesh

    export(TIN, tmp_path / "m.obj")
    m = trimesh.load(tmp_path / "m.obj", process=False, force="mesh", maintain_order=True)
    np.testing.assert_array_equal(m.vertices, TIN.vertices)
    np.testing.assert_array_equal(m.faces, TIN.triangles)


def test_ply_round_trips_through_its_local_origin(tmp_path):
    import trimesh

    export(TIN, tmp_path / "m.ply")
    data = (tmp_path / "m.ply").read_bytes()
    o = _origin_from_comment(data[: data.index(b"end_header")].decode())
    m = trimesh.load(tmp_path / "m.ply", process=False)
    np.testing.assert_array_equal(m.faces, TIN.triangles)
    rel = (TIN.vertices - o).astype(np.float32).astype(np.float64)
    np.testing.assert_array_equal(m.vertices, rel)
    assert np.abs(m.vertices + o - TIN.vertices).max() < 1e-3


def test_stl_round_trips_through_its_local_origin(tmp_path):
    import trimesh

    export(TIN, tmp_path / "m.stl")
    data = (tmp_path / "m.stl").read_bytes()
    o = _origin_from_comment(data[:80].decode())
    assert struct.unpack("<I", data[80:84])[0] == len(TIN.triangles)
    m = trimesh.load(tmp_path / "m.stl", process=False)
    corners = (TIN.vertices[TIN.triangles] - o).astype(np.float32).astype(np.float64)
    np.testing.assert_array_equal(m.vertices.reshape(-1, 3, 3), corners)


def test_stl_normals_are_the_unit_normals_of_the_stored_corners(tmp_path):
    # A sliver, a flat (collinear) facet and the fixture's TIN, far from the origin.
    v = np.array([[5e5, 4e6, 10.0], [5e5 + 30, 4e6, 12.5], [5e5 + 30, 4e6 + 0.001, 11.0], [5e5 + 60, 4e6, 15.0]])
    sliver = tinfit.Tin(v, np.array([[0, 1, 2], [0, 1, 3]], dtype=np.uint32), None, None, None)
    for k, tin in enumerate([sliver, TIN]):
        export(tin, tmp_path / f"n{k}.stl")
        data = (tmp_path / f"n{k}.stl").read_bytes()
        facets = np.frombuffer(data[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
        c = facets["v"].astype(np.float64)
        cross = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
        length = np.linalg.norm(cross, axis=1, keepdims=True)
        want = np.divide(cross, length, out=np.zeros_like(cross), where=length > 0).astype(np.float32)
        np.testing.assert_array_equal(facets["n"], want)
        assert (length > 0).all() if k else (length[1] == 0 and length[0] > 0)


def test_glb_round_trips_with_its_node_translation(tmp_path):
    import trimesh

    from tinfit.io.mesh.glb import Z_UP_TO_Y_UP

    export(TIN, tmp_path / "m.glb")
    scene = trimesh.load(tmp_path / "m.glb", process=False)
    m = scene.to_geometry()
    np.testing.assert_array_equal(m.faces, TIN.triangles)
    back = m.vertices @ Z_UP_TO_Y_UP.T
    assert np.abs(back - TIN.vertices).max() < 1e-3


def test_unknown_suffix_and_atomic_failure(tmp_path):
    good = tmp_path / "m.obj"
    export(TIN, good)
    before = good.read_bytes()
    with pytest.raises(tinfit.TinfitError, match="unknown output format '.xyz'"):
        export(TIN, tmp_path / "m.xyz")

    class Broken:
        vertices = TIN.vertices
        triangles = None  # makes the writer fail midway

    with pytest.raises(Exception):
        export(Broken(), good)
    assert good.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.obj"]
