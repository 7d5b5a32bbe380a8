"""Reading every heightfield format (whole and by window) and writing every mesh format."""

import struct

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from tinfit.exchange import export

Z = hf.fbm(70, seed=3)[:, :61].copy()  # not square: catches transposes


def _oiio_write(path, data, fmt, channels=("Z",), tile=None):
    import OpenImageIO as oiio

    data = data.reshape(data.shape[0], data.shape[1], -1)
    spec = oiio.ImageSpec(data.shape[1], data.shape[0], data.shape[2], fmt)
    spec.channelnames = channels
    if tile:
        spec.tile_width = spec.tile_height = tile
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


def test_glb_round_trips_with_its_node_translation(tmp_path):
    import trimesh

    from tinfit.exchange.glb import Z_UP_TO_Y_UP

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
