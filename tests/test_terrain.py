"""Cesium quantized-mesh pyramids (`tinfit tiles --format terrain`), checked by a decoder that
shares no code with the encoder (tests/quantized_mesh_decoder.py): every tile decodes, edge
lists are exact, neighbours meet exactly, normals agree across seams, layer.json matches the
files, each tile is within its zoom's tolerance by the independent oracle, and the output does
not depend on the worker count."""

import json
import math
import os
import subprocess
import sys
import types

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from error_oracle import errors
from quantized_mesh_decoder import decode
from tinfit.cesium import pyramid as terrain

ROOT = os.path.join(os.path.dirname(__file__), "..")
WEST, NORTH, STEP, SIZE = 10.0, 46.0, 1.0 / 120.0, 121  # a 1°×1° raster, 30″ samples
MAX_ZOOM = 9  # two zooms past the raster's own (7): zooms with several tiles each
WGS84_A, WGS84_F = 6378137.0, 1.0 / 298.257223563


def cli(*args):
    return subprocess.run([sys.executable, "-m", "tinfit.cli", *map(str, args)], capture_output=True, text=True)


def write_geotiff(path, z, lon0, lat0, step, *, model=2, crs=4326, geokeys=True):
    """A GeoTIFF with PixelIsPoint georeference: sample (0, 0) at (lon0, lat0)."""
    import tifffile

    tags = [(33550, "d", 3, (step, step, 0.0)), (33922, "d", 6, (0.0, 0.0, 0.0, lon0, lat0, 0.0))]
    if geokeys:
        crs_key = 2048 if model == 2 else 3072  # GeographicTypeGeoKey / ProjectedCSTypeGeoKey
        keys = [1, 1, 0, 3, 1024, 0, 1, model, 1025, 0, 1, 2, crs_key, 0, 1, crs]
        tags.append((34735, "H", len(keys), keys))
    tifffile.imwrite(path, z, extratags=tags)


def dem():
    return hf.fbm(SIZE, seed=11, beta=2.2, relief=2500.0)


@pytest.fixture(scope="module")
def pyramid(tmp_path_factory):
    """The same pyramid twice: flags on 1 worker, the Cesium preset on 2 workers."""
    tmp = tmp_path_factory.mktemp("terrain")
    src = tmp / "alps.tif"
    write_geotiff(src, dem(), WEST, NORTH, STEP)
    one, two = tmp / "w1", tmp / "w2"
    r = cli("tiles", src, "-o", one, "--format", "terrain", "--normals", "--max-zoom", MAX_ZOOM, "--workers", 1)
    assert r.returncode == 0, r.stderr
    preset = os.path.join(ROOT, "configs", "cesium-terrain.toml")
    r = cli("tiles", src, "-o", two, "--config", preset, "--max-zoom", MAX_ZOOM, "--workers", 2)
    assert r.returncode == 0, r.stderr
    manifest = json.loads((one / "manifest.json").read_text())
    zooms = {zm["zoom"]: zm for zm in manifest["options"]["zooms"]}
    tiles = {}
    for e in manifest["tiles"]:
        tiles[(e["zoom"], e["x"], e["y"])] = decode((one / e["file"]).read_bytes())
    return types.SimpleNamespace(src=src, out=one, other=two, zooms=zooms, tiles=tiles, manifest=manifest)


def tile_rect(z, x, y):
    size = 180.0 / 2**z
    return -180 + x * size, -90 + y * size, -180 + (x + 1) * size, -90 + (y + 1) * size


def ecef(lon, lat, h):
    e2 = WGS84_F * (2 - WGS84_F)
    lon, lat = np.radians(lon), np.radians(lat)
    n = WGS84_A / np.sqrt(1 - e2 * np.sin(lat) ** 2)
    return np.column_stack([(n + h) * np.cos(lat) * np.cos(lon), (n + h) * np.cos(lat) * np.sin(lon), (n * (1 - e2) + h) * np.sin(lat)])


def reference_grid(z, x, y, n):
    """The tile's grid by the README's rule, computed here from the DEM array: sample (i, j) at
    lon −180 + (x·n + j)·step, lat −90 + ((y+1)·n − i)·step, bilinear, 0 outside the raster."""
    d = dem().astype(np.float64)
    step = 180.0 / 2**z / n
    lon = -180 + (x * n + np.arange(n + 1)) * step
    lat = -90 + ((y + 1) * n - np.arange(n + 1)) * step
    c, r = (lon - WEST) / STEP, (NORTH - lat) / STEP
    c_in, r_in = (c > -1e-9) & (c < SIZE - 1 + 1e-9), (r > -1e-9) & (r < SIZE - 1 + 1e-9)
    c, r = np.clip(c, 0, SIZE - 1), np.clip(r, 0, SIZE - 1)
    c0, r0 = np.minimum(c.astype(int), SIZE - 2), np.minimum(r.astype(int), SIZE - 2)
    fc, fr = (c - c0)[None, :], (r - r0)[:, None]
    R0, C0 = np.meshgrid(r0, c0, indexing="ij")
    top = d[R0, C0] * (1 - fc) + d[R0, C0 + 1] * fc
    bottom = d[R0 + 1, C0] * (1 - fc) + d[R0 + 1, C0 + 1] * fc
    return np.where(r_in[:, None] & c_in[None, :], top * (1 - fr) + bottom * fr, 0.0)


def test_every_tile_decodes_with_valid_ccw_triangles_and_header(pyramid):
    assert len(pyramid.tiles) >= 20
    for (z, x, y), t in pyramid.tiles.items():
        tri = t["triangles"]
        assert t["count"] > 0 and len(tri) > 0
        assert tri.min() >= 0 and tri.max() < t["count"], (z, x, y)
        u, v = t["u"].astype(float), t["v"].astype(float)
        cross = (u[tri[:, 1]] - u[tri[:, 0]]) * (v[tri[:, 2]] - v[tri[:, 0]]) - (v[tri[:, 1]] - v[tri[:, 0]]) * (u[tri[:, 2]] - u[tri[:, 0]])
        assert (cross > 0).all(), f"tile {z}/{x}/{y}: a triangle is not counter-clockwise in (u, v)"
        assert t["u"].min() >= 0 and t["u"].max() <= 32767 and t["v"].min() >= 0 and t["v"].max() <= 32767
        assert t["q"].min() == 0 or t["min_height"] == t["max_height"]
        assert t["index_bytes"] == 2
        # The header's bounding sphere holds every vertex (by this test's own ECEF).
        w, s, e, n = tile_rect(z, x, y)
        lon, lat = w + u / 32767 * (e - w), s + v / 32767 * (n - s)
        p = ecef(lon, lat, t["heights"])
        dist = np.linalg.norm(p - np.array(t["sphere_center"]), axis=1)
        assert dist.max() <= t["sphere_radius"] * (1 + 1e-9) + 1e-6
        assert np.all(np.isfinite(t["center"] + t["horizon_occlusion_point"]))
        # The horizon occlusion point lies along the sphere centre, outside the (scaled) globe.
        h = np.array(t["horizon_occlusion_point"])
        assert np.linalg.norm(h) > 1
        d = np.array(t["sphere_center"]) / np.array([WGS84_A, WGS84_A, WGS84_A * (1 - WGS84_F)])
        assert np.dot(h, d) / np.linalg.norm(h) / np.linalg.norm(d) > 1 - 1e-9


def test_edge_lists_are_exactly_the_vertices_on_the_tile_bounds(pyramid):
    for key, t in pyramid.tiles.items():
        u, v = t["u"], t["v"]
        expected = {"west": u == 0, "south": v == 0, "east": u == 32767, "north": v == 32767}
        for name, mask in expected.items():
            listed = t["edges"][name]
            assert len(set(listed.tolist())) == len(listed), (key, name, "a vertex listed twice")
            assert sorted(listed.tolist()) == np.flatnonzero(mask).tolist(), (key, name)
        # Each tile corner is a vertex, on two edge lists.
        for a, b in (("west", "south"), ("west", "north"), ("east", "south"), ("east", "north")):
            assert set(t["edges"][a].tolist()) & set(t["edges"][b].tolist()), (key, a, b)


def pairs(tiles):
    """(west tile, east tile) and (south tile, north tile) neighbours among the written tiles."""
    for z, x, y in tiles:
        if (z, x + 1, y) in tiles:
            yield "x", (z, x, y), (z, x + 1, y)
        if (z, x, y + 1) in tiles:
            yield "y", (z, x, y), (z, x, y + 1)


def shared_edge(tiles, axis, a, b):
    """Vertex indices of a's and b's common edge, matched by their position along it."""
    ta, tb = tiles[a], tiles[b]
    ea, eb, along = ("east", "west", "v") if axis == "x" else ("north", "south", "u")
    ia, ib = ta["edges"][ea], tb["edges"][eb]
    ia, ib = ia[np.argsort(ta[along][ia])], ib[np.argsort(tb[along][ib])]
    return ta, tb, ia, ib, along


def test_neighbours_edge_vertices_are_identical(pyramid):
    tiles = pyramid.tiles
    found = list(pairs(tiles))
    assert sum(1 for p in found if p[0] == "x") >= 6 and sum(1 for p in found if p[0] == "y") >= 6
    for axis, a, b in found:
        ta, tb, ia, ib, along = shared_edge(tiles, axis, a, b)
        assert len(ia) >= 2
        np.testing.assert_array_equal(ta[along][ia], tb[along][ib], err_msg=f"{a} / {b}: edge vertices differ")
        step = lambda t: (t["max_height"] - t["min_height"]) / 32767  # noqa: E731
        slack = (step(ta) + step(tb)) / 2 + 1e-3
        assert np.abs(ta["heights"][ia] - tb["heights"][ib]).max() <= slack, (a, b)
    # The unquantised heights, straight from the fits, are equal exactly.
    src = terrain.open_source(pyramid.src)
    zooms = [terrain.Zoom.from_dict(zm) for zm in pyramid.zooms.values()]
    tasks, _ = terrain.pyramid_tasks(src, zooms, str(pyramid.out), normals=False)
    by_key = {(t["zoom"], t["x"], t["y"]): t for t in tasks}
    for axis, a, b in found:
        ma, mb = terrain.fit_tile(by_key[a]), terrain.fit_tile(by_key[b])
        n = by_key[a]["n"]
        if axis == "x":
            sa, sb = ma.grid[:, 0] == n, mb.grid[:, 0] == 0
            ka, kb = ma.grid[sa, 1], mb.grid[sb, 1]
        else:
            sa, sb = ma.grid[:, 1] == 0, mb.grid[:, 1] == n
            ka, kb = ma.grid[sa, 0], mb.grid[sb, 0]
        np.testing.assert_array_equal(np.sort(ka), np.sort(kb))
        np.testing.assert_array_equal(ma.heights[sa][np.argsort(ka)], mb.heights[sb][np.argsort(kb)])


def test_normals_are_unit_upward_and_identical_across_seams(pyramid):
    tiles = pyramid.tiles
    for (z, x, y), t in tiles.items():
        normals = t["normals"]
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)
        w, s, e, n = tile_rect(z, x, y)
        lon = np.radians(w + t["u"] / 32767 * (e - w))
        lat = np.radians(s + t["v"] / 32767 * (n - s))
        up = np.column_stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
        dots = (normals * up).sum(axis=1)
        # Up everywhere (steepest at the raster's edge, where the terrain drops to the ellipsoid).
        assert (dots > 0).all() and np.median(dots) > 0.9, (z, x, y)
    for axis, a, b in pairs(tiles):
        ta, tb, ia, ib, _ = shared_edge(tiles, axis, a, b)
        np.testing.assert_array_equal(ta["oct"][ia], tb["oct"][ib], err_msg=f"{a} / {b}: a lighting seam")


def test_layer_json_is_valid_and_lists_exactly_the_files(pyramid):
    layer = json.loads((pyramid.out / "layer.json").read_text())
    assert layer["tilejson"] == "2.1.0" and layer["format"] == "quantized-mesh-1.0"
    assert layer["scheme"] == "tms" and layer["projection"] == "EPSG:4326"
    assert layer["tiles"] == ["{z}/{x}/{y}.terrain?v={version}"]
    assert layer["bounds"] == [WEST, NORTH - 1.0, WEST + 1.0, NORTH]
    assert (layer["minzoom"], layer["maxzoom"]) == (0, MAX_ZOOM)
    assert layer["extensions"] == ["octvertexnormals"]
    assert len(layer["available"]) == MAX_ZOOM + 1
    listed = set()
    for z, ranges in enumerate(layer["available"]):
        for rg in ranges:
            assert set(rg) == {"startX", "startY", "endX", "endY"}
            for x in range(rg["startX"], rg["endX"] + 1):
                for y in range(rg["startY"], rg["endY"] + 1):
                    assert (z, x, y) not in listed, "overlapping ranges"
                    listed.add((z, x, y))
    written = set()
    for dirpath, _, files in os.walk(pyramid.out):
        for f in files:
            if f.endswith(".terrain"):
                z, x = (int(p) for p in os.path.relpath(dirpath, pyramid.out).split(os.sep))
                written.add((z, x, int(f.split(".")[0])))
    assert listed == written
    assert {(0, 0, 0), (0, 1, 0)} <= written  # CesiumJS loads both root tiles
    # Every written tile touches the raster (or is a root tile), and tiles are TMS: y from the south.
    for z, x, y in written - {(0, 0, 0), (0, 1, 0)}:
        w, s, e, n = tile_rect(z, x, y)
        assert w < WEST + 1 and e > WEST and s < NORTH and n > NORTH - 1, (z, x, y)


def test_each_tile_is_within_its_zooms_tolerance(pyramid):
    src = terrain.open_source(pyramid.src)
    checked = 0
    for (z, x, y), t in pyramid.tiles.items():
        zm = pyramid.zooms[z]
        n, tol = zm["n"], zm["tol"]
        assert zm["fit_tol"] <= tol
        if z >= 7:  # the zooms where the raster fills tiles; coarser ones are compared below
            grid = reference_grid(z, x, y, n)
            np.testing.assert_allclose(terrain.tile_heights(src, z, x, y, n), grid, rtol=0, atol=1e-6)
        else:
            grid = terrain.tile_heights(src, z, x, y, n)
        k = 32767 // n
        assert (t["u"] % k == 0).all() and (t["v"] % k == 0).all(), "vertices off the tile's grid"
        c, r = t["u"] // k, n - t["v"] // k
        exact = grid[r, c]
        step = (t["max_height"] - t["min_height"]) / 32767
        assert np.abs(t["heights"] - exact).max() <= step / 2 + 1e-3, "decoded heights off their samples"
        tin = types.SimpleNamespace(
            vertices=np.column_stack([c, -r, exact]).astype(float), triangles=t["triangles"],
            transform=tinfit.Transform(0.0, 0.0, 1.0, 1.0), z_scale=1.0,
        )
        err, covered = errors(tin, grid)
        assert covered.all(), f"tile {z}/{x}/{y} leaves grid samples uncovered"
        assert np.nanmax(err) <= tol, f"tile {z}/{x}/{y}: error {np.nanmax(err)} > tol {tol}"
        # As CesiumJS decodes it: within tol plus half a height step.
        tin.vertices[:, 2] = t["heights"]
        assert np.nanmax(errors(tin, grid)[0]) <= tol + step / 2 + 1e-3
        checked += 1
    assert checked == len(pyramid.tiles)


def test_output_is_byte_identical_across_worker_counts_and_the_preset(pyramid):
    def files(root):
        return sorted(os.path.relpath(os.path.join(d, f), root) for d, _, fs in os.walk(root) for f in fs)

    names = files(pyramid.out)
    assert names == files(pyramid.other)
    for name in names:
        assert (pyramid.out / name).read_bytes() == (pyramid.other / name).read_bytes(), name


def test_resume_rewrites_only_a_missing_tile(pyramid, tmp_path):
    out = tmp_path / "resume"
    r = cli("tiles", pyramid.src, "-o", out, "--format", "terrain", "--normals", "--min-zoom", 8, "--max-zoom", MAX_ZOOM, "--workers", 1)
    assert r.returncode == 0, r.stderr
    tiles = sorted(str(p.relative_to(out)) for p in out.rglob("*.terrain"))
    first = {p: os.stat(out / p).st_mtime_ns for p in tiles}
    victim = "9/541/385.terrain"
    before = (out / victim).read_bytes()
    os.unlink(out / victim)
    os.unlink(out / "layer.json")
    r = cli("tiles", pyramid.src, "-o", out, "--format", "terrain", "--normals", "--min-zoom", 8, "--max-zoom", MAX_ZOOM, "--workers", 1)
    assert r.returncode == 0, r.stderr
    again = {p: os.stat(out / p).st_mtime_ns for p in tiles}
    assert [p for p in tiles if again[p] != first[p]] == [victim]
    assert (out / victim).read_bytes() == before == (pyramid.out / victim).read_bytes()
    layer = json.loads((out / "layer.json").read_text())
    assert layer["minzoom"] == 8 and layer["available"][:8] == [[]] * 8


@pytest.mark.parametrize(
    "kind, reason",
    [("projected", "projected (EPSG:32632)"), ("no-geokeys", "no coordinate system"), ("npy", "no coordinate system"), ("outside", "outside")],
)
def test_non_geographic_input_is_refused_with_one_line_and_nothing_written(tmp_path, kind, reason):
    z = hf.fbm(33, seed=3)
    if kind == "projected":
        src = tmp_path / "utm.tif"
        write_geotiff(src, z, 500000.0, 5000000.0, 30.0, model=1, crs=32632)
    elif kind == "no-geokeys":
        src = tmp_path / "bare.tif"
        write_geotiff(src, z, 10.0, 46.0, 0.01, geokeys=False)
    elif kind == "npy":
        src = tmp_path / "dem.npy"
        np.save(src, z)
    else:  # longitudes 0…360
        src = tmp_path / "east.tif"
        write_geotiff(src, z, 350.0, 46.0, 1.0)
    out = tmp_path / "out"
    r = cli("tiles", src, "-o", out, "--format", "terrain")
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and reason in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_bad_terrain_options(tmp_path):
    src = tmp_path / "geo.tif"
    write_geotiff(src, hf.fbm(33, seed=4), 10.0, 46.0, 1.0 / 32)
    for args, message in [
        (["--max-zoom", 30], "--max-zoom: expected an integer from 0 to 22"),
        (["--min-zoom", 5, "--max-zoom", 3], "--min-zoom: 5 is above --max-zoom 3"),
        (["--tol", 0], "tol: expected a positive"),
        (["--tol-factor", -1], "--tol-factor: expected a positive"),
        (["--tol", 1, "--tol-factor", 1], "give one or the other"),
        (["--tile-size", 64], "--tile-size: not used with --format terrain"),
        (["--max-zoom", 22], "choose a coarser one"),
        (["--optimize", "best"], "--optimize"),
    ]:
        r = cli("tiles", src, "-o", tmp_path / "out", "--format", "terrain", *args)
        assert r.returncode == 2 and message in r.stderr, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1
        assert not (tmp_path / "out").exists()


def test_plan_follows_the_raster_resolution():
    src = terrain.Source("x.tif", SIZE, SIZE, (WEST, NORTH, STEP, STEP))
    zooms = terrain.plan_zooms(src)
    assert zooms[0].zoom == 0 and zooms[-1].zoom == 7  # 180/2^7/217 = 0.0065° ≤ 1/120° < 180/2^6/217
    assert [zm.n for zm in zooms] == [217] * 8
    for zm in zooms:
        assert zm.n % zm.block == 0 and zm.chord <= zm.tol / 2 and zm.fit_tol == pytest.approx(zm.tol - zm.chord)
        metres = 6378137.0 * math.radians(180 / 2**zm.zoom / zm.n)
        assert zm.tol == pytest.approx(0.5 * metres)
    assert zooms[0].block < zooms[-1].block  # coarse zooms keep small triangles on the curved globe
    deeper = terrain.plan_zooms(src, min_zoom=7, max_zoom=10, tol=5.0)
    assert [zm.n for zm in deeper] == [217, 217, 217, 31]  # past the raster: no oversampled grids
    assert all(zm.tol == 5.0 for zm in deeper)


def test_available_ranges_cover_exactly_an_l_shape():
    tiles = {(3, x, y) for x in range(2, 6) for y in (1, 2)} | {(3, 2, 3), (3, 3, 3), (2, 1, 0)}
    levels = terrain.available_ranges(sorted(tiles), 3)
    assert levels[0] == [] and levels[1] == []
    assert levels[2] == [{"startX": 1, "startY": 0, "endX": 1, "endY": 0}]
    covered = {(3, x, y) for rg in levels[3] for x in range(rg["startX"], rg["endX"] + 1) for y in range(rg["startY"], rg["endY"] + 1)}
    assert covered == {t for t in tiles if t[0] == 3} and len(levels[3]) == 2


def test_encoder_index_width_and_oct_normals_by_the_independent_decoder():
    from tinfit.cesium.quantized_mesh import encode_tile

    def grid_mesh(nu, nv):
        c, r = np.meshgrid(np.arange(nu), np.arange(nv))
        c, r = c.ravel(), r.ravel()
        k = lambda i, j: j * nu + i  # noqa: E731
        quads = [(k(i, j), k(i + 1, j), k(i + 1, j + 1), k(i, j + 1)) for j in range(nv - 1) for i in range(nu - 1)]
        tris = [t for a, b, cc, d in quads for t in ((a, b, cc), (a, cc, d))]
        u = c * 32767 // (nu - 1)
        v = r * 32767 // (nv - 1)
        return u, v, np.array(tris)

    rng = np.random.default_rng(0)
    for nu, nv, width in [(5, 4, 2), (256, 256, 4), (257, 256, 4)]:  # 65536 vertices: 32-bit for CesiumJS and the spec alike
        u, v, tris = grid_mesh(nu, nv)
        h = rng.uniform(-50, 3000, u.size)
        normals = rng.normal(size=(u.size, 3))
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        data = encode_tile(u=u, v=v, heights=h, triangles=tris, lon=10 + u / 32767, lat=45 + v / 32767, normals=normals)
        t = decode(data)
        assert t["index_bytes"] == width and t["count"] >= u.size and t["count"] <= u.size + 1
        # Same triangles (as vertex positions), same heights within half a step, normals within the
        # oct-encoding's resolution.
        pos = {(a, b): i for i, (a, b) in enumerate(zip(u.tolist(), v.tolist()))}
        back = np.array([pos[(a, b)] for a, b in zip(t["u"].tolist(), t["v"].tolist())])
        assert sorted(map(tuple, np.sort(back[t["triangles"]], axis=1).tolist())) == sorted(map(tuple, np.sort(tris, axis=1).tolist()))
        step = (t["max_height"] - t["min_height"]) / 32767
        assert np.abs(t["heights"] - h[back]).max() <= step / 2 + 1e-6
        assert t["min_height"] <= h.min() and t["max_height"] >= h.max()
        assert np.degrees(np.arccos(np.clip((t["normals"] * normals[back]).sum(axis=1), -1, 1))).max() < 1.5
    # The axes and the poles of the octahedron encode as CesiumJS does.
    axes = np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0]], dtype=float)
    u, v, tris = grid_mesh(5, 1 + 1)  # 10 vertices; the first five carry the axes
    normals = np.vstack([axes, axes])
    t = decode(encode_tile(u=u, v=v, heights=np.zeros(10), triangles=tris, lon=u / 32767, lat=v / 32767, normals=normals))
    back = np.array([{(a, b): i for i, (a, b) in enumerate(zip(u.tolist(), v.tolist()))}[(a, b)] for a, b in zip(t["u"].tolist(), t["v"].tolist())])
    octs = {tuple(normals[i]): tuple(t["oct"][j]) for j, i in enumerate(back)}
    assert octs[(0.0, 0.0, 1.0)] == (128, 128) and octs[(0.0, 0.0, -1.0)] == (255, 255)
    assert octs[(1.0, 0.0, 0.0)] == (255, 128) and octs[(-1.0, 0.0, 0.0)] == (0, 128)
    np.testing.assert_allclose(t["normals"], normals[back], atol=1e-2)


def test_grid_heights_read_by_row_pairs_equal_one_window(tmp_path, monkeypatch):
    src_path = tmp_path / "geo.tif"
    write_geotiff(src_path, dem(), WEST, NORTH, STEP)
    src = terrain.open_source(src_path)
    whole = terrain.tile_heights(src, 5, 33, 24, 217)  # the tile spans 5.6°: the raster is a corner of it
    monkeypatch.setattr(terrain, "READ_LIMIT", 100)
    np.testing.assert_array_equal(terrain.tile_heights(src, 5, 33, 24, 217), whole)
    assert (whole != 0).sum() > 100 and (whole == 0).sum() > 100


def test_nodata_is_renormalised_around_holes_and_zero_inside(tmp_path):
    z = np.full((11, 11), 100.0, dtype=np.float32)
    z[3:8, 3:8] = np.nan
    src_path = tmp_path / "holes.tif"
    write_geotiff(src_path, z, 0.0, 10.0 * 0.5, 0.5)  # 0…5° E, 0…5° N
    src = terrain.open_source(src_path)
    h = terrain.tile_heights(src, 5, 64, 16, 31)  # tile 0…5.625° E, 0…5.625° N: the raster and a margin
    lon, lat = terrain.grid_lonlat(5, 64, 16, 31)
    c, r = (lon - 0.0) / 0.5, (5.0 - lat) / 0.5
    inside = (r[:, None] >= 0) & (r[:, None] <= 10) & (c[None, :] >= 0) & (c[None, :] <= 10)
    hole = (r[:, None] > 3) & (r[:, None] < 7) & (c[None, :] > 3) & (c[None, :] < 7)  # all four samples NaN
    assert np.isfinite(h).all()
    assert (h[~inside] == 0).all() and (h[hole] == 0).all()
    np.testing.assert_allclose(h[inside & ~hole], 100.0, rtol=0, atol=1e-9)  # valid neighbours only


def test_blocks_of_one_interval_are_the_full_grid():
    z = hf.fbm(32, seed=7)[:32, :32].astype(np.float64)
    mesh = terrain.fit_grid(z, 1e-6, 1)
    assert len(mesh.grid) == 32 * 32 and len(mesh.triangles) == 2 * 31 * 31
    tin = types.SimpleNamespace(
        vertices=np.column_stack([mesh.grid[:, 0], -mesh.grid[:, 1], mesh.heights]).astype(float),
        triangles=mesh.triangles, transform=tinfit.Transform(0.0, 0.0, 1.0, 1.0), z_scale=1.0,
    )
    err, covered = errors(tin, z)
    assert covered.all() and np.nanmax(err) == 0
    a, b, c = (tin.vertices[mesh.triangles[:, k], :2] for k in range(3))
    assert ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) > 0).all()


def test_optimized_pyramid_keeps_its_seams_and_tolerance(pyramid, tmp_path):
    """`--optimize` reaches every block fit of every tile: fewer vertices, the same border
    vertices (a fixed border never moves, so neighbours still meet), every grid sample within
    the zoom's tolerance; the manifest records the level, and a resumed run with another level
    rewrites every tile."""
    src = terrain.open_source(pyramid.src)
    zooms = terrain.plan_zooms(src, min_zoom=8, max_zoom=MAX_ZOOM)
    greedy_tasks, _ = terrain.pyramid_tasks(src, zooms, str(tmp_path), normals=False, optimize="none")
    tasks, options = terrain.pyramid_tasks(src, zooms, str(tmp_path), normals=False, optimize="relocate")
    assert options["optimize"] == "relocate" and all(t["optimize"] == "relocate" for t in tasks)
    fewer = 0
    for g, t in zip(greedy_tasks, tasks):
        mg, mo = terrain.fit_tile(g), terrain.fit_tile(t)
        n = t["n"]
        border = lambda m: {tuple(p) for p in m.grid[terrain._on_border(m, n)].tolist()}  # noqa: E731
        assert border(mo) == border(mg), t["file"]
        assert len(mo.grid) <= len(mg.grid)
        fewer += len(mo.grid) < len(mg.grid)
        grid = terrain.tile_heights(src, t["zoom"], t["x"], t["y"], n)
        tin = types.SimpleNamespace(
            vertices=np.column_stack([mo.grid[:, 0], -mo.grid[:, 1], mo.heights]).astype(float), triangles=mo.triangles,
            transform=tinfit.Transform(0.0, 0.0, 1.0, 1.0), z_scale=1.0,
        )
        err, covered = errors(tin, grid)
        assert covered.all() and np.nanmax(err) <= t["tol"], t["file"]
    assert fewer > 0, "the optimizer removed nothing anywhere"
    out = tmp_path / "opt"
    args = ("tiles", pyramid.src, "-o", out, "--format", "terrain", "--normals", "--min-zoom", 8, "--max-zoom", MAX_ZOOM, "--workers", 2)
    r = cli(*args, "--optimize", "relocate")
    assert r.returncode == 0, r.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["options"]["optimize"] == "relocate"
    tiles = {(e["zoom"], e["x"], e["y"]): decode((out / e["file"]).read_bytes()) for e in manifest["tiles"]}
    for axis, a, b in pairs(tiles):
        ta, tb, ia, ib, along = shared_edge(tiles, axis, a, b)
        np.testing.assert_array_equal(ta[along][ia], tb[along][ib], err_msg=f"{a} / {b}: edge vertices differ")
        np.testing.assert_array_equal(ta["oct"][ia], tb["oct"][ib], err_msg=f"{a} / {b}: a lighting seam")
    optimized = {e["file"]: (out / e["file"]).read_bytes() for e in manifest["tiles"]}
    r = cli(*args)  # no --optimize: the fit's default level, as the fixture's pyramid was made
    assert r.returncode == 0, r.stderr
    again = {e["file"]: (out / e["file"]).read_bytes() for e in json.loads((out / "manifest.json").read_text())["tiles"]}
    assert again == {f: (pyramid.out / f).read_bytes() for f in again}, "a tile of the other level was kept"
    from tinfit.fitting.fit import DEFAULT_OPTIMIZE

    assert DEFAULT_OPTIMIZE == "relocate" or any(again[f] != optimized[f] for f in again)


# --- the fit's knobs in a pyramid: flag, TOML and API, the same bytes -------------------------


KNOB_ZOOMS = (7, 8)  # one tile at zoom 7 (fitted in blocks of 31 intervals), four at zoom 8


def _files(root):
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _by_flag_toml_and_api(src, tmp_path, flags, toml, api, what="knob"):
    """The pyramid of zooms KNOB_ZOOMS with normals, made with the flags, with a TOML config
    holding the same keys, and with run_pyramid's keywords: the three folders' files."""
    zooms = ("--min-zoom", KNOB_ZOOMS[0], "--max-zoom", KNOB_ZOOMS[1])
    a, b, c = tmp_path / f"{what}-flag", tmp_path / f"{what}-toml", tmp_path / f"{what}-api"
    r = cli("tiles", src, "-o", a, "--format", "terrain", "--normals", *zooms, *flags, "--workers", 2)
    assert r.returncode == 0, r.stderr
    cfg = tmp_path / f"{what}.toml"
    cfg.write_text(f'format = "terrain"\nnormals = true\n{toml}\n')
    r = cli("tiles", src, "-o", b, "--config", cfg, *zooms, "--workers", 1)
    assert r.returncode == 0, r.stderr
    from tinfit.tiles.executors import LocalExecutor

    placing = {k: api[k] for k in ("pixel_size", "origin") if k in api}
    source = terrain.open_source(src, **placing)
    c.mkdir()
    entries = terrain.run_pyramid(
        source, terrain.plan_zooms(source, min_zoom=KNOB_ZOOMS[0], max_zoom=KNOB_ZOOMS[1]), str(c), normals=True,
        make_executor=lambda: LocalExecutor(1), **api,
    )
    assert all(e["status"] == "ok" for e in entries)
    files = _files(a)
    assert files == _files(b) == _files(c), "flag, TOML and API made different pyramids"
    return a, files


@pytest.fixture(scope="module")
def knob_src(tmp_path_factory):
    """The 1° raster as a geographic GeoTIFF, and its plain pyramid at zooms KNOB_ZOOMS."""
    tmp = tmp_path_factory.mktemp("knobs")
    src = tmp / "alps.tif"
    write_geotiff(src, dem(), WEST, NORTH, STEP)
    plain = tmp / "plain"
    r = cli("tiles", src, "-o", plain, "--format", "terrain", "--normals", "--min-zoom", KNOB_ZOOMS[0], "--max-zoom", KNOB_ZOOMS[1], "--workers", 2)
    assert r.returncode == 0, r.stderr
    return src, plain


def _check_seams_and_tolerance(out, src):
    """Neighbours meet with identical edge vertices and normals; each tile is within its zoom's
    tolerance on its grid, by the independent oracle."""
    manifest = json.loads((out / "manifest.json").read_text())
    tiles = {(e["zoom"], e["x"], e["y"]): decode((out / e["file"]).read_bytes()) for e in manifest["tiles"]}
    found = list(pairs(tiles))
    assert found, "no neighbours to compare"
    for axis, a, b in found:
        ta, tb, ia, ib, along = shared_edge(tiles, axis, a, b)
        np.testing.assert_array_equal(ta[along][ia], tb[along][ib], err_msg=f"{a} / {b}: edge vertices differ")
        np.testing.assert_array_equal(ta["oct"][ia], tb["oct"][ib], err_msg=f"{a} / {b}: a lighting seam")
    zooms = {zm["zoom"]: zm for zm in manifest["options"]["zooms"]}
    for (z, x, y), t in tiles.items():
        n, k = zooms[z]["n"], 32767 // zooms[z]["n"]
        grid = terrain.tile_heights(src, z, x, y, n)
        c, r = t["u"] // k, n - t["v"] // k
        tin = types.SimpleNamespace(
            vertices=np.column_stack([c, -r, grid[r, c]]).astype(float), triangles=t["triangles"],
            transform=tinfit.Transform(0.0, 0.0, 1.0, 1.0), z_scale=1.0,
        )
        err, covered = errors(tin, grid)
        assert covered.all() and np.nanmax(err) <= zooms[z]["tol"], (z, x, y)
    return manifest


def test_terrain_features_by_flag_toml_and_api(knob_src, tmp_path):
    """--features reaches every block fit of every tile: other vertices (ridges kept as edges
    inside the blocks), the same seams, every grid sample within its zoom's tolerance; the
    manifest records it, so a run without it is not resumed into this one."""
    src, plain = knob_src
    out, files = _by_flag_toml_and_api(src, tmp_path, ["--features", "ridges"], 'features = "ridges"', {"features": "ridges"}, "features")
    manifest = _check_seams_and_tolerance(out, terrain.open_source(src))
    assert manifest["options"]["features"] == "ridges"
    assert "features" not in json.loads((plain / "manifest.json").read_text())["options"]
    changed = [f for f in files if f.endswith(".terrain") and files[f] != (plain / f).read_bytes()]
    assert changed, "features changed no tile: the case tests nothing"


def test_terrain_strict_by_flag_toml_and_api(knob_src, tmp_path):
    """--strict runs the invariant checker on every block fit: the same tiles, recorded."""
    src, plain = knob_src
    out, files = _by_flag_toml_and_api(src, tmp_path, ["--strict"], "strict = true", {"strict": True}, "strict")
    assert json.loads((out / "manifest.json").read_text())["options"]["strict"] is True
    assert {f: b for f, b in files.items() if f != "manifest.json"} == {f: b for f, b in _files(plain).items() if f != "manifest.json"}


def test_terrain_threads_and_fixed_border_change_nothing(knob_src, tmp_path):
    """--threads (of every block fit) and --fixed-border (always on) give the same bytes as
    without, manifest included; fixed_border = false is refused in one line."""
    src, plain = knob_src
    _, files = _by_flag_toml_and_api(src, tmp_path, ["--threads", 2, "--fixed-border"], "threads = 2\nfixed_border = true", {"threads": 2}, "threads")
    assert files == _files(plain)
    cfg = tmp_path / "off.toml"
    cfg.write_text('format = "terrain"\nfixed_border = false\n')
    r = cli("tiles", src, "-o", tmp_path / "off", "--config", cfg)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--fixed-border: every tile of a pyramid is fitted seam-compatibly" in r.stderr
    assert not (tmp_path / "off").exists()


def test_terrain_origin_and_pixel_size_move_a_geographic_raster(knob_src, tmp_path):
    """In degrees: --origin LON LAT moves the raster's top-left sample, --pixel-size its spacing,
    as fit() replaces them in a raster's own units; layer.json's bounds follow."""
    src, _ = knob_src
    out, files = _by_flag_toml_and_api(src, tmp_path, ["--origin", 11, 47.5], "origin = [11.0, 47.5]", {"origin": (11.0, 47.5)}, "origin")
    layer = json.loads(files["layer.json"])
    assert layer["bounds"] == [11.0, 47.5 - (SIZE - 1) * STEP, 11.0 + (SIZE - 1) * STEP, 47.5]
    assert json.loads(files["manifest.json"])["options"]["origin"] == [11.0, 47.5]
    _check_seams_and_tolerance(out, terrain.open_source(src, origin=(11.0, 47.5)))
    out, files = _by_flag_toml_and_api(src, tmp_path, ["--pixel-size", STEP / 2], f"pixel_size = {STEP / 2!r}", {"pixel_size": STEP / 2}, "size")
    assert json.loads(files["layer.json"])["bounds"] == [WEST, NORTH - (SIZE - 1) * STEP / 2, WEST + (SIZE - 1) * STEP / 2, NORTH]


def test_terrain_pixel_size_and_origin_place_a_raster_without_coordinates(knob_src, tmp_path):
    """A bare .npy (no coordinate system) given --pixel-size and --origin in degrees makes the
    very pyramid of the GeoTIFF so georeferenced; one of the two alone is refused in one line."""
    src, plain = knob_src
    npy = tmp_path / "alps.npy"
    np.save(npy, tinfit.read(src).z)
    out, files = _by_flag_toml_and_api(
        npy, tmp_path, ["--pixel-size", STEP, "--origin", WEST, NORTH], f"pixel_size = {STEP!r}\norigin = [{WEST!r}, {NORTH!r}]",
        {"pixel_size": STEP, "origin": (WEST, NORTH)}, "placed",
    )
    assert {f: b for f, b in files.items() if f.endswith(".terrain")} == {f: b for f, b in _files(plain).items() if f.endswith(".terrain")}
    for flags in (["--pixel-size", STEP], ["--origin", WEST, NORTH]):
        r = cli("tiles", npy, "-o", tmp_path / "no", "--format", "terrain", *flags)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "no coordinate system" in r.stderr and "give --pixel-size and --origin in degrees" in r.stderr
        assert not (tmp_path / "no").exists()
    # A projected raster stays refused: its numbers are metres, not degrees.
    utm = tmp_path / "utm.tif"
    write_geotiff(utm, hf.fbm(33, seed=3), 500000.0, 5000000.0, 30.0, model=1, crs=32632)
    r = cli("tiles", utm, "-o", tmp_path / "no", "--format", "terrain", "--pixel-size", STEP, "--origin", WEST, NORTH)
    assert r.returncode == 2 and "reproject it to EPSG:4326" in r.stderr and r.stderr.count("\n") == 1


@pytest.mark.parametrize("knob, flags, toml", [("max_vertices", ["--max-vertices", 500], "max_vertices = 500"), ("max_triangles", ["--max-triangles", 900], "max-triangles = 900")])
def test_terrain_refuses_a_vertex_budget_in_one_line_saying_why(knob_src, tmp_path, knob, flags, toml):
    src, _ = knob_src
    cfg = tmp_path / "budget.toml"
    cfg.write_text(f'format = "terrain"\n{toml}\n')
    for args in (["--format", "terrain", *flags], ["--config", cfg]):
        r = cli("tiles", src, "-o", tmp_path / "out", *args)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        flag = "--" + knob.replace("_", "-")
        assert f"{flag}: not for --format terrain: CesiumJS picks a zoom by the error it was planned with" in r.stderr
        assert "218×218 vertices" in r.stderr
        assert not (tmp_path / "out").exists()
