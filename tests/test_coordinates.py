"""World coordinates (DESIGN §2, §5): seams exact with fractional pixel sizes, the default
transform with only a pixel size, and the permissions of written files."""

import json
import os
import stat
import subprocess
import sys
from contextlib import contextmanager

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from test_tiles import check_watertight, load_obj, merged
from tinfit.io.transform import Transform, common_grid

CORNER_X, CORNER_Y, CELL = 512345.67, 4412345.89, 0.1  # GeoTIFF tie point: the top-left *corner*


def cli(*args, umask=None):
    pre = (lambda: os.umask(umask)) if umask is not None else None
    return subprocess.run([sys.executable, "-m", "tinfit.cli", *map(str, args)], capture_output=True, text=True, preexec_fn=pre)


def write_geotiff(path, z, corner_x, corner_y, cell):
    """A PixelIsArea GeoTIFF (GDAL's default): the tie point is the top-left sample's corner."""
    import tifffile

    tifffile.imwrite(path, np.asarray(z, dtype=np.float32), extratags=[(33550, "d", 3, (cell, cell, 0.0)), (33922, "d", 6, (0.0, 0.0, 0.0, corner_x, corner_y, 0.0))])


def by_sample(vertices, tf: Transform) -> dict:
    """Each vertex keyed by its global (row, column), found by rounding (so that a vertex an
    ulp off still finds its sample and the comparison can fail)."""
    cols = np.rint((vertices[:, 0] - tf.x0) / tf.dx).astype(np.int64)
    rows = np.rint((tf.y0 - vertices[:, 1]) / tf.dy).astype(np.int64)
    return {(int(r), int(c)): tuple(v) for r, c, v in zip(rows, cols, vertices.tolist())}


def assert_seams_identical(tiles: dict, tf: Transform) -> int:
    """``tiles``: {(row, col): vertices}. Every vertex on a border shared by two tiles (edge or
    corner neighbours) has bit-identical X, Y, Z in both, and X, Y are the global formula's.
    Returns the number of shared vertices compared."""
    keyed = {k: by_sample(v, tf) for k, v in tiles.items()}
    compared = 0
    for (i, j), a in keyed.items():
        for di, dj in ((0, 1), (1, 0), (1, 1), (1, -1)):
            b = keyed.get((i + di, j + dj))
            if b is None:
                continue
            shared = set(a) & set(b)
            assert shared, f"tiles {(i, j)} and {(i + di, j + dj)} share no vertex"
            for key in sorted(shared):
                assert a[key] == b[key], f"sample {key}: {a[key]!r} in tile {(i, j)}, {b[key]!r} in {(i + di, j + dj)}"
                r, c = key
                assert a[key][:2] == (tf.x0 + c * tf.dx, tf.y0 - r * tf.dy), key
            compared += len(shared)
    return compared


# --- 1. seams are exact with fractional pixel sizes --------------------------------------------


@pytest.fixture(scope="module")
def geotiff_tiles(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("coords")
    z = hf.fbm(129, seed=21)[:97, :113]
    src = tmp / "dem.tif"
    write_geotiff(src, z, CORNER_X, CORNER_Y, CELL)
    out = tmp / "tiles"
    r = cli("tiles", src, "--tol", 1.0, "--tile-size", 16, "-o", out, "--workers", 2)
    assert r.returncode == 0, r.stderr
    return src, out, z


def test_tile_seams_are_bit_identical_with_a_fractional_pixel_size(geotiff_tiles):
    src, out, z = geotiff_tiles
    tf = tinfit.read(src).transform  # the whole raster's: (x0, y0) its top-left sample's centre
    assert (tf.x0, tf.y0, tf.dx, tf.dy) == (CORNER_X + CELL / 2, CORNER_Y - CELL / 2, CELL, CELL)
    manifest = json.loads((out / "manifest.json").read_text())
    tiles = {(e["row"], e["col"]): load_obj(out / e["file"])[0] for e in manifest["tiles"]}
    assert len(tiles) == 7 * 6
    # The case at hand: (x0 + c0·dx) + c·dx, a tile's origin plus its column, and x0 + (c0 + c)·dx
    # part by an ulp at some seams of this raster.
    assert any((tf.x0 + c0 * CELL) + 16 * CELL != tf.x0 + (c0 + 16) * CELL for c0 in range(0, 113, 16))
    assert assert_seams_identical(tiles, tf) > 200
    # Merged by exact coordinates, the mosaic is one watertight surface.
    verts, faces, _ = merged(out)
    h, w = z.shape
    check_watertight(verts, faces, (tf.x0, tf.x0 + (w - 1) * CELL), (tf.y0 - (h - 1) * CELL, tf.y0))


def test_preview_maps_a_georeferenced_tile_back_to_its_window(geotiff_tiles):
    pytest.importorskip("matplotlib")
    from tinfit.display.preview import preview

    src, out, _ = geotiff_tiles
    manifest = json.loads((out / "manifest.json").read_text())
    entry = next(e for e in manifest["tiles"] if (e["row"], e["col"]) == (3, 4))
    shown = preview(str(out / entry["file"]), str(src), str(out.parent / "p.png"))
    assert shown["window"].first_last() == entry["window"] == [48, 64, 64, 80]  # rows 48–64, columns 64–80
    assert shown["window"] == tinfit.Window.from_first_last(entry["window"]) == tinfit.Window(48, 65, 64, 81)


def test_a_window_fitted_alone_gets_the_whole_rasters_coordinates(tmp_path):
    """fit(read(file, window=...)) places the window where it lies in the file, with or without
    a georeference (the default transform is the whole raster's, not the window's)."""
    z = hf.fbm(65, seed=3)
    np.save(tmp_path / "dem.npy", z)
    write_geotiff(tmp_path / "dem.tif", z, CORNER_X, CORNER_Y, CELL)
    for name in ("dem.npy", "dem.tif"):
        whole = tinfit.read(tmp_path / name)
        tf = tinfit.fit(whole, tol=1e9).transform  # the whole raster's
        part = tinfit.fit(tinfit.read(tmp_path / name, window=(16, 49, 32, 65)), tol=0.5)
        rows, cols = part.grid[:, 1].astype(np.int64) + 16, part.grid[:, 0].astype(np.int64) + 32
        np.testing.assert_array_equal(part.vertices[:, 0], tf.x0 + cols * tf.dx)
        np.testing.assert_array_equal(part.vertices[:, 1], tf.y0 - rows * tf.dy)
        assert (part.transform.row0, part.transform.col0) == (16, 32)
    # Without a georeference: X = c, Y = 64 − r in the file's rows (not the window's).
    npy = tinfit.fit(tinfit.read(tmp_path / "dem.npy", window=(16, 49, 32, 65)), tol=0.5)
    assert (npy.vertices[:, 0].min(), npy.vertices[:, 1].min(), npy.vertices[:, 1].max()) == (32.0, 16.0, 48.0)


def _batch_mosaic(tmp_path, z, splits):
    """Three GeoTIFFs cut from ``z`` — north-west, north-east (sharing a column) and south-west
    (sharing a row) — each with its tie point as a decimal corner, the way a tiling tool that
    rounds its metadata writes them."""
    from decimal import Decimal

    col, row = splits
    parts = {"nw": (0, 0), "ne": (0, col), "sw": (row, 0)}
    files = []
    for name, (r0, c0) in parts.items():
        r1 = row + 1 if r0 == 0 else z.shape[0]
        c1 = col + 1 if c0 == 0 else z.shape[1]
        cx = float(Decimal(repr(CORNER_X)) + c0 * Decimal(repr(CELL)))
        cy = float(Decimal(repr(CORNER_Y)) - r0 * Decimal(repr(CELL)))
        path = tmp_path / f"{name}.tif"
        write_geotiff(path, z[r0:r1, c0:c1], cx, cy, CELL)
        files.append(path)
    return files


def test_batch_files_on_one_grid_meet_bit_identically_though_their_origins_round_apart(tmp_path):
    z = hf.fbm(129, seed=8)[:91, :103]
    col, row = 51, 49  # where this origin's rounding parts the files' own coordinates
    files = _batch_mosaic(tmp_path, z, (col, row))
    own = [tinfit.read(p, window=(0, 2, 0, 2)).transform for p in files]
    nw, ne, sw = own
    # Each file's own georeference puts the shared samples an ulp apart:
    assert nw.x0 + col * CELL != ne.x0 and nw.y0 - row * CELL != sw.y0
    r = cli("batch", *files, "--tol", 1.5, "-o", tmp_path / "out", "--workers", 2)
    assert r.returncode == 0, r.stderr
    tiles = {(0, 0): load_obj(tmp_path / "out" / "nw.obj")[0], (0, 1): load_obj(tmp_path / "out" / "ne.obj")[0]}
    # Promised: files on one grid take their coordinates from it, anchored at the north-west origin.
    grid = Transform(nw.x0, nw.y0, CELL, CELL)
    keyed = {k: by_sample(v, grid) for k, v in tiles.items()}
    sw_keyed = by_sample(load_obj(tmp_path / "out" / "sw.obj")[0], grid)
    for a, b, n_min in ((keyed[(0, 0)], keyed[(0, 1)], 2), (keyed[(0, 0)], sw_keyed, 2), (keyed[(0, 1)], sw_keyed, 1)):
        shared = set(a) & set(b)
        assert len(shared) >= n_min
        for key in shared:
            assert a[key] == b[key], key
            assert a[key][:2] == (grid.x0 + key[1] * CELL, grid.y0 - key[0] * CELL)
    assert keyed[(0, 0)][(row, col)] == sw_keyed[(row, col)] == keyed[(0, 1)][(row, col)]  # the three-way corner


def test_batch_seamless_normals_match_files_on_one_grid(tmp_path):
    """The normals' two-phase run matches batch files by world coordinates: on one grid they
    find each other, and the shared vertices get one normal."""
    z = hf.fbm(129, seed=8)[:91, :103]
    files = _batch_mosaic(tmp_path, z, (51, 49))
    r = cli("batch", *files, "--tol", 1.5, "-o", tmp_path / "out", "--normals", "--workers", 1)
    assert r.returncode == 0, r.stderr
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert {e["file"]: e["context"]["normals_from"] for e in manifest["tiles"]} == {
        "ne.obj": ["nw.obj", "sw.obj"], "nw.obj": ["ne.obj", "sw.obj"], "sw.obj": ["ne.obj", "nw.obj"],
    }


def test_common_grid_places_rasters_that_share_a_grid_and_leaves_others_alone():
    a = Transform(CORNER_X + 0.05, CORNER_Y - 0.05, CELL, CELL)
    b = Transform(float(np.nextafter(a.x0 + 51 * CELL, 0)), a.y0, CELL, CELL)  # an ulp west of a's column 51
    c = Transform(a.x0, float(np.nextafter(a.y0 - 49 * CELL, np.inf)), CELL, CELL)
    off = Transform(a.x0 + 0.5 * CELL, a.y0, CELL, CELL)  # half a sample off: a grid of its own
    coarse = Transform(a.x0, a.y0, 2 * CELL, 2 * CELL)  # another pixel size
    placed = common_grid([b, None, c, off, a, coarse])
    assert placed[0] == Transform(a.x0, a.y0, CELL, CELL, row0=0, col0=51)
    assert placed[2] == Transform(a.x0, a.y0, CELL, CELL, row0=49, col0=0)
    assert placed[4] == Transform(a.x0, a.y0, CELL, CELL)
    assert placed[1] is None and placed[3] == off and placed[5] == coarse
    # The input order does not matter.
    assert common_grid([a, coarse, off, c, b]) == [placed[4], placed[5], placed[3], placed[2], placed[0]]


def test_transform_api_stays_compatible():
    t = Transform(10.0, 20.0, 0.5, 0.25)
    assert (t.row0, t.col0) == (0, 0)
    assert Transform.parse((10.0, 20.0, 0.5, 0.25)) == t
    assert Transform.parse((9.75, 0.5, 0, 20.125, 0, -0.25)) == t  # GDAL: the corner, dy negative
    w = t.window(3, 4).window(1, 2)
    assert (w.x0, w.y0, w.row0, w.col0) == (10.0, 20.0, 4, 6)
    assert w.x(0) == 10.0 + 6 * 0.5 and w.y(np.arange(2)).tolist() == [20.0 - 4 * 0.25, 20.0 - 5 * 0.25]
    assert w.column(w.x(5)) == 5 and w.row(w.y(7)) == 7
    # to_world (GeoJSON features) places a window's samples where x and y (the TIN) do, bit for bit.
    u = Transform(500000.1, 4100000.3, 30.7, 25.3).window(17, 23)
    c, r = np.arange(40), np.arange(40)[::-1]
    x, y = u.to_world(c, r)
    assert np.array_equal(x, u.x(c)) and np.array_equal(y, u.y(r))
    with pytest.raises(tinfit.TinfitError, match="row0"):
        Transform(0.0, 0.0, 1.0, 1.0, row0=0.5)


# --- 3. a pixel size without a georeference ----------------------------------------------------


def test_cli_pixel_size_alone_keeps_the_raster_on_the_origin_with_y_northwards(tmp_path):
    z = hf.fbm(65, seed=2)[:41, :65]
    h, w = z.shape
    np.save(tmp_path / "dem.npy", z)
    for flags, (dx, dy) in (([30], (30.0, 30.0)), ([30, 20], (30.0, 20.0))):
        out = tmp_path / f"m{len(flags)}.obj"
        r = cli(tmp_path / "dem.npy", "--tol", 2, "--pixel-size", *flags, "-o", out, "--quiet")
        assert r.returncode == 0, r.stderr
        v = load_obj(out)[0]
        assert (v[:, 0].min(), v[:, 0].max()) == (0.0, (w - 1) * dx)
        assert (v[:, 1].min(), v[:, 1].max()) == (0.0, (h - 1) * dy)  # the bottom row at Y = 0, not −(H − 1)·(dy − 1)
    tin = tinfit.fit(z, tol=2.0, transform=(0.0, (h - 1) * 20.0, 30.0, 20.0))
    np.testing.assert_array_equal(v, tin.vertices)


def test_fit_pixel_size_and_origin_follow_the_same_rule():
    z = hf.fbm(65, seed=2)[:41, :65]
    h, w = z.shape
    assert Transform.default(h) == Transform(0.0, h - 1.0, 1.0, 1.0)
    assert Transform.default(h, 30.0, 20.0) == Transform(0.0, (h - 1) * 20.0, 30.0, 20.0)
    for ps, (dx, dy) in ((30.0, (30.0, 30.0)), ([30.0, 20.0], (30.0, 20.0))):
        tin = tinfit.fit(z, tol=2.0, pixel_size=ps)
        assert tin.transform == Transform(0.0, (h - 1) * dy, dx, dy)
        np.testing.assert_array_equal(tin.vertices[:, 1], (h - 1 - tin.grid[:, 1].astype(np.int64)) * dy)
        np.testing.assert_array_equal(tin.vertices[:, 0], tin.grid[:, 0].astype(np.int64) * dx)
    # origin puts the top-left sample there; with a georeference the pixel size keeps its origin.
    assert tinfit.fit(z, tol=2.0, pixel_size=30.0, origin=(1000.0, 5000.0)).transform == Transform(1000.0, 5000.0, 30.0, 30.0)
    assert tinfit.fit(z, tol=2.0, transform=(1000.0, 5000.0, 1.0, 1.0), pixel_size=30.0).transform == Transform(1000.0, 5000.0, 30.0, 30.0)


def test_bad_pixel_size_and_origin_are_one_line_errors(tmp_path):
    z = hf.fbm(17, seed=1)
    for kw, name in (({"pixel_size": -1}, "pixel_size"), ({"pixel_size": [1, 2, 3]}, "pixel_size"), ({"origin": (1.0,)}, "origin")):
        with pytest.raises(tinfit.TinfitError, match=name):
            tinfit.fit(z, tol=1.0, **kw)
    np.save(tmp_path / "dem.npy", z)
    r = cli(tmp_path / "dem.npy", "--tol", 1, "--pixel-size", 0, "-o", tmp_path / "m.obj")
    assert r.returncode == 2 and r.stderr.startswith("tinfit: --pixel-size:") and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "m.obj").exists()


# --- 2. permissions of written files -----------------------------------------------------------


@contextmanager
def umask(mask: int):
    old = os.umask(mask)
    try:
        yield
    finally:
        os.umask(old)


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.mark.parametrize("mask", [0o022, 0o027])
def test_written_files_get_the_umasks_mode_like_open(tmp_path, mask):
    from tinfit.io.atomic import atomic_write, atomic_write_all
    from tinfit.io.mesh import export

    with umask(mask):
        with atomic_write(tmp_path / "a.bin") as f:
            f.write(b"x")
        with atomic_write_all([tmp_path / "b.obj", tmp_path / "b.mtl"]) as (f, g):
            f.write(b"x")
            g.write(b"y")
        tin = tinfit.fit(hf.fbm(17, seed=1), tol=1.0)
        for suffix in (".obj", ".ply", ".stl", ".glb"):
            export(tin, tmp_path / f"m{suffix}")
        with open(tmp_path / "reference", "w"):
            pass
    expected = 0o666 & ~mask
    assert mode(tmp_path / "reference") == expected
    for name in ("a.bin", "b.obj", "b.mtl", "m.obj", "m.ply", "m.stl", "m.glb"):
        assert mode(tmp_path / name) == expected, name
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".part")]


def test_replacing_a_file_keeps_its_mode_as_open_would(tmp_path):
    from tinfit.io.atomic import atomic_write

    target = tmp_path / "t.bin"
    target.write_bytes(b"old")
    os.chmod(target, 0o640)
    with umask(0o077), atomic_write(target) as f:
        f.write(b"new")
    assert target.read_bytes() == b"new" and mode(target) == 0o640


def test_tiles_batch_and_terrain_outputs_are_servable(tmp_path):
    """Every file and folder a run writes gets 0666/0777 less the umask (a web server reads them)."""
    z = hf.fbm(33, seed=4)
    np.save(tmp_path / "dem.npy", z)
    np.save(tmp_path / "other.npy", z)
    from test_terrain import write_geotiff as write_geographic

    write_geographic(tmp_path / "geo.tif", z, 10.0, 46.0, 1.0 / 32)
    runs = [
        ("tiles", tmp_path / "dem.npy", "--tol", 2, "--tile-size", 16, "-o", tmp_path / "tiles", "--texture", "hillshade"),
        ("batch", tmp_path / "dem.npy", tmp_path / "other.npy", "--tol", 2, "-o", tmp_path / "batch", "--normals", "--format", "ply"),
        ("tiles", tmp_path / "geo.tif", "-o", tmp_path / "terrain", "--format", "terrain", "--max-zoom", 3),
    ]
    for args in runs:
        r = cli(*args, "--workers", 1, umask=0o022)
        assert r.returncode == 0, (args, r.stderr)
    seen = 0
    for top in ("tiles", "batch", "terrain"):
        assert mode(tmp_path / top) == 0o755
        for folder, dirs, files in os.walk(tmp_path / top):
            for d in dirs:
                assert mode(os.path.join(folder, d)) == 0o755, os.path.join(folder, d)
            for f in files:
                assert mode(os.path.join(folder, f)) == 0o644, os.path.join(folder, f)
                seen += 1
    assert seen >= 4 * 3 + 2 + 1 + 3  # tiles with .mtl/.png, the batch meshes, terrain tiles, manifests
