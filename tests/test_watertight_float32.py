"""Watertight tiles in the float32 formats: PLY, STL and GLB tiles of one run store their
positions relative to one local origin, so a vertex shared by neighbouring tiles decodes to the
bit-identical world position in each (as OBJ's exact coordinates do), within float32 rounding
of the fitted float64 position.

The files are decoded here by hand, as any reader would (the recorded origin plus the stored
float32), sharing no code with ``tinfit.io.mesh``."""

import json
import re
import struct
import subprocess
import sys

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from tinfit.io.transform import Transform

CORNER_X, CORNER_Y, CELL = 512345.67, 4412345.89, 0.1  # GeoTIFF tie point: the top-left *corner*
TILE = 16
FLOAT32_FORMATS = ("ply", "stl", "glb")


def cli(*args):
    return subprocess.run([sys.executable, "-m", "tinfit.cli", *map(str, args)], capture_output=True, text=True)


def write_geotiff(path, z, corner_x, corner_y, cell):
    import tifffile

    tifffile.imwrite(path, np.asarray(z, dtype=np.float32), extratags=[(33550, "d", 3, (cell, cell, 0.0)), (33922, "d", 6, (0.0, 0.0, 0.0, corner_x, corner_y, 0.0))])


# --- decoders: (origin, stored float32 positions (N, 3) in Z-up axes) -------------------------

_ORIGIN = re.compile(rb"tinfit_origin (\S+) (\S+) (\S+)")
_PLY_TYPES = {"float": "f4", "double": "f8", "uchar": "u1", "char": "i1", "ushort": "u2", "short": "i2", "uint": "u4", "int": "i4"}


def _recorded_origin(header: bytes) -> np.ndarray:
    m = _ORIGIN.search(header)
    assert m, "no tinfit_origin recorded"
    return np.array([float(g) for g in m.groups()])


def decode_ply(data: bytes):
    head, _, body = data.partition(b"end_header\n")
    lines = head.decode("ascii").splitlines()
    assert "format binary_little_endian 1.0" in lines
    count, props, in_vertex = 0, [], False
    for ln in lines:
        words = ln.split()
        if words[:1] == ["element"]:
            in_vertex = words[1] == "vertex"
            count = int(words[2]) if in_vertex else count
        elif words[:1] == ["property"] and in_vertex:
            props.append((words[2], "<" + _PLY_TYPES[words[1]]))
    vertex = np.frombuffer(body, dtype=np.dtype(props), count=count)
    for axis in "xyz":
        assert vertex.dtype[axis] == np.dtype("<f4")
    return _recorded_origin(head), np.column_stack([vertex[a] for a in "xyz"])


def decode_stl(data: bytes):
    (n,) = struct.unpack("<I", data[80:84])
    tri = np.frombuffer(data[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")]), count=n)
    return _recorded_origin(data[:80]), tri["v"].reshape(-1, 3)


def decode_glb(data: bytes):
    magic, _, _ = struct.unpack("<4sII", data[:12])
    assert magic == b"glTF"
    n_json, kind = struct.unpack("<I4s", data[12:20])
    assert kind == b"JSON"
    doc = json.loads(data[20 : 20 + n_json])
    n_bin, kind = struct.unpack("<I4s", data[20 + n_json : 28 + n_json])
    assert kind == b"BIN\x00"
    blob = data[28 + n_json : 28 + n_json + n_bin]
    (node,) = doc["nodes"]
    assert not {"matrix", "rotation", "scale"} & node.keys()  # tinfit places the mesh by a pure shift
    accessor = doc["accessors"][doc["meshes"][node["mesh"]]["primitives"][0]["attributes"]["POSITION"]]
    assert (accessor["componentType"], accessor["type"]) == (5126, "VEC3")
    view = doc["bufferViews"][accessor["bufferView"]]
    assert view.get("byteStride", 12) == 12
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    stored = np.frombuffer(blob, dtype="<f4", count=3 * accessor["count"], offset=start).reshape(-1, 3)
    # glTF is +Y up: (X, Y, Z) of the terrain is (x, −z, y) in the file, its origin too.
    t = np.array(node["translation"], dtype=np.float64)
    origin = np.array([t[0], -t[2], t[1]])
    np.testing.assert_array_equal(origin, doc["scenes"][0]["extras"]["tinfit_origin"])  # the metadata agrees
    return origin, np.column_stack([stored[:, 0], -stored[:, 2], stored[:, 1]])


DECODERS = {"ply": decode_ply, "stl": decode_stl, "glb": decode_glb}


def decoded(path, fmt):
    """(world positions in float64 — the origin plus the stored float32 —, stored, origin)."""
    origin, stored = DECODERS[fmt](path.read_bytes())
    return origin + stored.astype(np.float64), stored, origin


def load_obj(path) -> np.ndarray:
    return np.array([[float(t) for t in ln.split()[1:4]] for ln in path.read_text().splitlines() if ln.startswith("v ")])


def by_sample(vertices, grid: Transform, stored=None) -> dict:
    """Each vertex keyed by its global (row, column) on ``grid``, found by rounding, so that a
    vertex an ulp off still finds its sample and the comparison can fail."""
    cols = np.rint((vertices[:, 0] - grid.x0) / grid.dx).astype(np.int64)
    rows = np.rint((grid.y0 - vertices[:, 1]) / grid.dy).astype(np.int64)
    extra = stored.tolist() if stored is not None else [None] * len(vertices)
    return {(int(r), int(c)): (tuple(v), s) for r, c, v, s in zip(rows, cols, vertices.tolist(), extra)}


def check_against_fitted(world: dict, exact: dict, origin) -> None:
    """The same vertices as the exact (OBJ) run, each within the float32 rounding of its
    offset from the origin: half an ulp of the stored value, plus the float64 sum's rounding."""
    assert world.keys() == exact.keys()
    for key, (w, s) in world.items():
        e = np.array(exact[key][0])
        bound = np.spacing(np.abs(np.float32(s))).astype(np.float64) / 2 + np.spacing(np.abs(e))
        assert np.all(np.abs(np.array(w) - e) <= bound), (key, w, tuple(e), s, tuple(origin))


def check_shared_identical(files: dict, pairs) -> int:
    """``files``: {name: {sample: (world, stored)}}; every sample held by both files of a pair
    decodes to bit-identical X, Y, Z. Returns the number of shared vertices compared."""
    compared = 0
    for a, b in pairs:
        shared = files[a].keys() & files[b].keys()
        assert shared, f"{a} and {b} share no vertex"
        for key in sorted(shared):
            assert files[a][key][0] == files[b][key][0], f"sample {key}: {files[a][key][0]!r} in {a}, {files[b][key][0]!r} in {b}"
        compared += len(shared)
    return compared


# --- tiles ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dem(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("f32")
    z = hf.fbm(65, seed=13)[:57, :49]  # heights 0…1000
    src = tmp / "dem.tif"
    write_geotiff(src, z, CORNER_X, CORNER_Y, CELL)
    out = tmp / "obj"
    r = cli("tiles", src, "--tol", 0.5, "--tile-size", TILE, "-o", out, "--workers", 1)
    assert r.returncode == 0, r.stderr
    grid = tinfit.read(src).transform
    exact = {e["file"].rsplit(".", 1)[0]: by_sample(load_obj(out / e["file"]), grid) for e in json.loads((out / "manifest.json").read_text())["tiles"]}
    return tmp, src, grid, exact


_RUNS: dict = {}


def tiles_run(dem, fmt, *flags):
    """The output folder of ``tinfit tiles`` on the DEM in ``fmt`` (each run made once)."""
    tmp, src, _, _ = dem
    out = tmp / f"{fmt}{''.join(flags)}"
    if out not in _RUNS:
        r = cli("tiles", src, "--tol", 0.5, "--tile-size", TILE, "-o", out, "--format", fmt, "--workers", 1, *flags)
        assert r.returncode == 0, r.stderr
        _RUNS[out] = True
    return out


def _neighbour_pairs(manifest: dict):
    at = {(e["row"], e["col"]): e["file"] for e in manifest["tiles"]}
    for (i, j), f in at.items():
        for di, dj in ((0, 1), (1, 0), (1, 1), (1, -1)):
            if (i + di, j + dj) in at:
                yield f, at[(i + di, j + dj)]


def _tiles(dem, fmt, *flags):
    _, _, grid, exact = dem
    out = tiles_run(dem, fmt, *flags)
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["tiles"]) == 4 * 3
    files, origins = {}, set()
    for e in manifest["tiles"]:
        world, stored, origin = decoded(out / e["file"], fmt)
        files[e["file"]] = by_sample(world, grid, stored)
        check_against_fitted(files[e["file"]], exact[e["file"].rsplit(".", 1)[0]], origin)
        origins.add(tuple(origin))
    return files, origins, manifest


@pytest.mark.parametrize("fmt", FLOAT32_FORMATS)
def test_float32_tile_seams_decode_bit_identically(dem, fmt):
    files, origins, manifest = _tiles(dem, fmt)
    assert check_shared_identical(files, _neighbour_pairs(manifest)) > 150
    # One origin for the run: the whole raster's middle sample, at height 0.
    _, src, grid, _ = dem
    h, w = tinfit.read(src).shape
    assert origins == {(float(grid.x((w - 1) // 2)), float(grid.y((h - 1) // 2)), 0.0)}
    assert all(tuple(e["local_origin"]) in origins for e in manifest["tiles"])  # the manifest records it too


@pytest.mark.parametrize("fmt", FLOAT32_FORMATS)
def test_tinfit_reads_the_tiles_back_as_decoded(dem, fmt):
    """``tinfit stats``/``preview``'s reader finds the same world positions, and its bound on
    the file's rounding of heights covers the rounding relative to a height-0 origin."""
    from tinfit.io.mesh.read import read_mesh

    _, _, grid, exact = dem
    out = tiles_run(dem, fmt)
    for name in ("tile_r0000_c0000", "tile_r0003_c0002"):
        world, _, origin = decoded(out / f"{name}.{fmt}", fmt)
        mesh = read_mesh(out / f"{name}.{fmt}")
        assert set(map(tuple, mesh.vertices.tolist())) == set(map(tuple, world.tolist()))
        fitted = np.array([exact[name][k][0] for k in sorted(exact[name])])
        back = by_sample(mesh.vertices, grid)
        got = np.array([back[k][0] for k in sorted(exact[name])])
        assert np.abs(got[:, 2] - fitted[:, 2]).max() <= mesh.z_rounding
        assert mesh.z_rounding == np.abs(mesh.vertices[:, 2] - origin[2]).max() * 2.0**-24


def test_seamed_runs_with_normals_and_uvs_share_the_origin_too(dem):
    """The two-phase run (seam normals) writes from the work directory: the same origin."""
    files, origins, manifest = _tiles(dem, "glb", "--normals", "--uv")
    assert check_shared_identical(files, _neighbour_pairs(manifest)) > 150
    assert len(origins) == 1


def test_resume_redoes_tiles_written_with_another_origin(dem):
    """A tile written relative to another origin (by an older run, say) would not meet its
    neighbours bit for bit: a resumed run rewrites it, and still skips the others."""
    import hashlib
    import shutil

    tmp, src, _, _ = dem
    out = tmp / "resume"
    shutil.copytree(tiles_run(dem, "ply"), out)
    path = out / "manifest.json"
    doc = json.loads(path.read_text())
    before = {e["file"]: e["sha256"] for e in doc["tiles"]}
    stand_in = b"another tile"  # recorded as intact: only the origin tells the two apart
    for e, origin in ((doc["tiles"][0], [0.0, 0.0, 0.0]), (doc["tiles"][1], doc["tiles"][1]["local_origin"])):
        (out / e["file"]).write_bytes(stand_in)
        e.update(local_origin=origin, bytes=len(stand_in), sha256=hashlib.sha256(stand_in).hexdigest())
    path.write_text(json.dumps(doc))
    assert cli("tiles", src, "--tol", 0.5, "--tile-size", TILE, "-o", out, "--format", "ply", "--workers", 1).returncode == 0
    after = {e["file"]: e for e in json.loads(path.read_text())["tiles"]}
    first, second = doc["tiles"][0]["file"], doc["tiles"][1]["file"]
    assert after[first]["sha256"] == before[first] and after[first]["local_origin"] == after[second]["local_origin"]
    assert (out / second).read_bytes() == stand_in  # same origin, intact: skipped
    assert all(after[f]["sha256"] == before[f] for f in before if f != second)


# --- batch ------------------------------------------------------------------------------------


SPLIT = 30  # the column west.tif and east.tif share


@pytest.fixture(scope="module")
def two_files(tmp_path_factory):
    """Two GeoTIFFs sharing a column of one grid, and their exact (OBJ) batch output."""
    from decimal import Decimal

    tmp = tmp_path_factory.mktemp("batch")
    z = hf.fbm(65, seed=17)[:41, :57]
    east_corner = float(Decimal(repr(CORNER_X)) + SPLIT * Decimal(repr(CELL)))  # as a tool writing decimals does
    write_geotiff(tmp / "west.tif", z[:, : SPLIT + 1], CORNER_X, CORNER_Y, CELL)
    write_geotiff(tmp / "east.tif", z[:, SPLIT:], east_corner, CORNER_Y, CELL)
    inputs = [tmp / "west.tif", tmp / "east.tif"]
    r = cli("batch", *inputs, "--tol", 0.5, "-o", tmp / "obj", "--workers", 1)
    assert r.returncode == 0, r.stderr
    return tmp, inputs


@pytest.mark.parametrize("fmt", FLOAT32_FORMATS)
def test_float32_batch_files_on_one_grid_decode_bit_identically(two_files, fmt):
    tmp, inputs = two_files
    exact_out, out = tmp / "obj", tmp / fmt
    r = cli("batch", *inputs, "--tol", 0.5, "-o", out, "--format", fmt, "--workers", 1)
    assert r.returncode == 0, r.stderr
    grid = tinfit.read(inputs[0]).transform  # west's top-left sample anchors the shared grid
    files, origins = {}, set()
    for name in ("west", "east"):
        world, stored, origin = decoded(out / f"{name}.{fmt}", fmt)
        files[name] = by_sample(world, grid, stored)
        check_against_fitted(files[name], by_sample(load_obj(exact_out / f"{name}.obj"), grid), origin)
        origins.add(tuple(origin))
    assert check_shared_identical(files, [("west", "east")]) >= 5
    assert origins == {(float(grid.x(56 // 2)), float(grid.y(40 // 2)), 0.0)}  # the grid's middle sample, height 0
    assert {k[1] for k in files["west"].keys() & files["east"].keys()} == {SPLIT}  # the shared column


# --- one mesh ---------------------------------------------------------------------------------


def test_export_takes_a_given_origin_and_keeps_its_own_by_default(tmp_path):
    from tinfit.io.mesh import export

    tin = tinfit.fit(hf.fbm(33, seed=2), tol=5.0, transform=(CORNER_X, CORNER_Y, CELL, CELL))
    v = tin.vertices
    export(tin, tmp_path / "own.ply")
    own, _ = decode_ply((tmp_path / "own.ply").read_bytes())
    np.testing.assert_array_equal(own, (v.min(axis=0) + v.max(axis=0)) / 2)  # the mesh's centre: best precision
    given = (512000.0, 4412000.0, 0.0)
    for fmt in FLOAT32_FORMATS:
        export(tin, tmp_path / f"given.{fmt}", local_origin=given)
        world, _, origin = decoded(tmp_path / f"given.{fmt}", fmt)
        assert tuple(origin) == given
        expected = v[tin.triangles].reshape(-1, 3) if fmt == "stl" else v  # STL: each triangle's corners
        assert np.abs(world - expected).max() < 1e-3
    export(tin, tmp_path / "given.obj", local_origin=given)  # OBJ is exact: nothing to be relative to
    np.testing.assert_array_equal(load_obj(tmp_path / "given.obj"), v)
    for bad in ((1.0, 2.0), (1.0, float("nan"), 0.0), "here"):
        with pytest.raises(tinfit.TinfitError, match="local_origin"):
            export(tin, tmp_path / "bad.ply", local_origin=bad)
    assert not (tmp_path / "bad.ply").exists()
