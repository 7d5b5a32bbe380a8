"""Display outputs: vertex normals (exact on planes, seamless across tiles and batch files), UVs
(continuous across tiles), textures (hillshade by an independent formulation, elevation, a
user's PNG), every format that carries them, stats against Miles' density, the preview picture,
the flight-simulator preset, and the CLI's one-line errors."""

import io
import json
import math
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from tinfit.io.mesh import export
from tinfit.io.mesh.glb import Z_UP_TO_Y_UP
from tinfit.normals import vertex_normals
from inprocess import cli
from mesh_merge import merge_exact
from tinfit.tiles.plan import plan

ROOT = os.path.join(os.path.dirname(__file__), "..")


def run(*args):
    """The command line in a subprocess: exit status, stdout and stderr as a user sees them."""
    return subprocess.run([sys.executable, "-m", "tinfit.cli", *map(str, args)], capture_output=True, text=True)


def one_line_error(r, message):
    assert r.returncode == 2, r.stderr
    assert message in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr


def load_obj(path):
    """v, vt, vn and face indices of an OBJ, by a parser independent of tinfit's reader."""
    out = {"v": [], "vt": [], "vn": [], "f": [], "mtllib": None}
    for line in open(path):
        k = line.split()
        if not k:
            continue
        if k[0] in ("v", "vt", "vn"):
            out[k[0]].append([float(x) for x in k[1:]])
        elif k[0] == "f":
            corners = [tok.split("/") for tok in k[1:]]
            assert all(len(set(c) - {""}) == 1 for c in corners), "v, vt and vn indices differ"
            out["f"].append([int(c[0]) - 1 for c in corners])
        elif k[0] == "mtllib":
            out["mtllib"] = k[1]
    return {key: (np.array(v) if key != "mtllib" else v) for key, v in out.items()}


def png_pixels(data: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)))


@pytest.fixture(scope="module")
def dem65(tmp_path_factory):
    d = tmp_path_factory.mktemp("dem")
    np.save(d / "dem.npy", hf.fbm(65, seed=11))
    return d / "dem.npy"


# --- normals ---------------------------------------------------------------------------------


def test_normals_are_unit_and_point_up():
    tin = tinfit.fit(hf.fbm(65, seed=1), tol=3.0).with_normals()
    n = tin.normals
    assert n.shape == tin.vertices.shape
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=0, atol=1e-12)
    assert (n[:, 2] > 0).all()
    np.testing.assert_array_equal(n, vertex_normals(tin.vertices, tin.triangles))


def test_flat_is_plus_z_and_a_tilted_plane_gets_its_exact_normal():
    flat = tinfit.fit(hf.flat(17), tol=0.5).with_normals()
    np.testing.assert_array_equal(flat.normals, np.tile([0.0, 0.0, 1.0], (len(flat.vertices), 1)))
    gx, gy, dx, dy, zs = 0.75, -0.5, 30.0, 20.0, 3.0
    z = hf.plane(33, gx=gx, gy=gy)  # z = z0 + gx·c + gy·r
    tin = tinfit.fit(z, tol=0.01, transform=(500000.0, 4100000.0, dx, dy), z_scale=zs).with_normals()
    # Z = zs·z, X = x0 + c·dx, Y = y0 − r·dy: dZ/dX = zs·gx/dx, dZ/dY = −zs·gy/dy.
    expected = np.array([-zs * gx / dx, zs * gy / dy, 1.0])
    expected /= np.linalg.norm(expected)
    np.testing.assert_allclose(tin.normals, np.tile(expected, (len(tin.vertices), 1)), rtol=0, atol=1e-12)


def _check_seams(per_file, normals):
    """Normals at shared vertices are bit-identical across files and equal those of the merged
    mesh; returns how many vertex copies were shared."""
    verts, faces, maps = merge_exact(per_file)
    merged = vertex_normals(verts, faces)
    first, shared = {}, 0
    for name, idx in maps.items():
        for k, g in enumerate(idx):
            if g in first:
                shared += 1
                np.testing.assert_array_equal(normals[name][k], first[g], err_msg=f"seam normal differs in {name}")
            else:
                first[g] = normals[name][k]
        np.testing.assert_allclose(normals[name], merged[idx], rtol=0, atol=1e-12)
    return shared


def test_tile_seams_have_identical_normals_equal_to_the_merged_mesh(dem65, tmp_path):
    out = tmp_path / "t"
    r = cli("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", out, "--normals", "--workers", 2)
    assert r.returncode == 0, r.stderr
    objs = sorted(p for p in os.listdir(out) if p.endswith(".obj"))
    assert len(objs) == 4
    parsed = {n: load_obj(out / n) for n in objs}
    shared = _check_seams({n: (o["v"], o["f"]) for n, o in parsed.items()}, {n: o["vn"] for n, o in parsed.items()})
    assert shared >= 2 * 33  # both seams (and the corner, held by four tiles)
    assert not (out / ".fitted").exists()  # the work directory goes once every tile is done
    m = json.loads((out / "manifest.json").read_text())
    corner = next(e for e in m["tiles"] if e["file"] == "tile_r0000_c0000.obj")
    assert corner["context"]["normals_from"] == ["tile_r0000_c0001.obj", "tile_r0001_c0000.obj", "tile_r0001_c0001.obj"]
    # Same bytes with one worker (and so whatever the executor).
    r = cli("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", tmp_path / "one", "--normals", "--workers", 1)
    assert r.returncode == 0, r.stderr
    for n in objs + ["manifest.json"]:
        a, b = (out / n).read_bytes(), (tmp_path / "one" / n).read_bytes()
        assert a == b or n == "manifest.json" and json.loads(a)["tiles"] == json.loads(b)["tiles"], n


def test_seam_normals_resume_rewrites_only_what_changed(dem65, tmp_path):
    out = tmp_path / "t"
    args = ("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", out, "--normals", "--format", "ply", "--workers", 1)
    assert cli(*args).returncode == 0
    plys = sorted(p for p in os.listdir(out) if p.endswith(".ply"))
    before = {p: ((out / p).read_bytes(), os.stat(out / p).st_mtime_ns) for p in plys}
    # A lost tile is refitted with its neighbours' TINs, and only it is rewritten.
    os.unlink(out / plys[3])
    assert cli(*args).returncode == 0
    # A tile whose recorded context is stale (a neighbour that had failed, say) is rewritten.
    m = json.loads((out / "manifest.json").read_text())
    stale = next(e for e in m["tiles"] if e["file"] == plys[0])
    stale["context"]["normals_from"] = stale["context"]["normals_from"][:-1]
    (out / "manifest.json").write_text(json.dumps(m))
    assert cli(*args).returncode == 0
    for p in plys:
        data, mtime = before[p]
        assert (out / p).read_bytes() == data, p
        assert (os.stat(out / p).st_mtime_ns != mtime) == (p in (plys[0], plys[3])), p
    assert not (out / ".fitted").exists()


@pytest.mark.parametrize("normals", [True, False], ids=["seamed", "one-phase"])
def test_tiles_beside_a_failed_one_are_rewritten_once_it_succeeds(tmp_path, normals):
    import tifffile

    z = hf.fbm(97, seed=8)
    src = tmp_path / "c.tif"
    tifffile.imwrite(src, z, tile=(32, 32), compression="zlib")
    good = src.read_bytes()
    with tifffile.TiffFile(src) as t:
        off, cnt = t.pages[0].dataoffsets[4], t.pages[0].databytecounts[4]  # block row 1, col 0
    bad = bytearray(good)
    bad[off + 10 : off + cnt - 10] = bytes((b * 7 + 3) % 256 for b in bad[off + 10 : off + cnt - 10])
    src.write_bytes(bytes(bad))
    # Their normals need the failed tiles' faces. Tiles whose border band (BORDER_BAND = 32
    # samples around each border) reaches the bad block fail with it: columns 0–1 of the 3×3
    # tiles; column 2 succeeds.
    args = ("--tol", 5, "--tile-size", 32, "--texture", "hillshade", "--format", "glb", "--workers", 1) + (("--normals",) if normals else ())
    r = cli("tiles", src, *args, "-o", tmp_path / "t")
    assert r.returncode == 2 and "corrupt" in r.stderr
    m = json.loads((tmp_path / "t" / "manifest.json").read_text())
    assert sorted((e["row"], e["col"]) for e in m["tiles"] if e["status"] == "ok") == [(0, 2), (1, 2), (2, 2)]
    assert (tmp_path / "t" / ".fitted").is_dir() == normals
    src.write_bytes(good)  # repaired: the failed tiles succeed, their neighbours get their faces
    assert cli("tiles", src, *args, "-o", tmp_path / "t").returncode == 0
    assert cli("tiles", src, *args, "-o", tmp_path / "fresh").returncode == 0
    names = sorted(os.listdir(tmp_path / "fresh"))
    assert sorted(os.listdir(tmp_path / "t")) == names
    for n in names:
        if n != "manifest.json":
            assert (tmp_path / "t" / n).read_bytes() == (tmp_path / "fresh" / n).read_bytes(), n


def test_dask_cluster_gives_identical_seamed_tiles(dem65, tmp_path):
    import logging

    distributed = pytest.importorskip("distributed")
    assert cli("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", tmp_path / "local", "--normals", "--workers", 1).returncode == 0
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
        dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
    ) as cluster:
        r = cli("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", tmp_path / "dask", "--normals", "--scheduler", cluster.scheduler_address)
    assert r.returncode == 0, r.stderr
    for n in sorted(os.listdir(tmp_path / "local")):
        if n.endswith(".obj"):
            assert (tmp_path / "local" / n).read_bytes() == (tmp_path / "dask" / n).read_bytes(), n


def test_batch_files_sharing_a_column_get_seamless_normals(tmp_path):
    z = hf.fbm(41, seed=7)
    np.save(tmp_path / "a.npy", z[:, :21])
    np.save(tmp_path / "b.npy", z[:, 20:])
    # Both files without georeference would overlap; place them with GeoTIFF-free .asc headers.
    for name, part, x0 in (("a", z[:, :21], 0.0), ("b", z[:, 20:], 20.0)):
        header = f"ncols {part.shape[1]}\nnrows {part.shape[0]}\nxllcenter {x0}\nyllcenter 0.0\ncellsize 1.0\n"
        (tmp_path / f"{name}.asc").write_text(header + "\n".join(" ".join(repr(float(v)) for v in row) for row in part) + "\n")
    r = cli("batch", tmp_path / "a.asc", tmp_path / "b.asc", "--tol", 3, "-o", tmp_path / "out", "--normals", "--workers", 1)
    assert r.returncode == 0, r.stderr
    parsed = {n: load_obj(tmp_path / "out" / n) for n in ("a.obj", "b.obj")}
    shared = _check_seams({n: (o["v"], o["f"]) for n, o in parsed.items()}, {n: o["vn"] for n, o in parsed.items()})
    assert shared >= 2


# --- formats ---------------------------------------------------------------------------------


def test_obj_with_vn_vt_loads_in_trimesh_with_the_vertex_order_kept(dem65, tmp_path):
    import trimesh

    out = tmp_path / "m.obj"
    r = cli(dem65, "--tol", 3, "-o", out, "--normals", "--uv")
    assert r.returncode == 0, r.stderr
    tin = tinfit.fit(np.load(dem65), tol=3.0).with_normals().with_uv()
    m = trimesh.load(out, process=False, maintain_order=True)  # (force="mesh" would recompute normals)
    np.testing.assert_array_equal(m.vertices, tin.vertices)
    np.testing.assert_array_equal(m.faces, tin.triangles)
    np.testing.assert_array_equal(m.vertex_normals, tin.normals)
    np.testing.assert_array_equal(m.visual.uv, tin.uv)
    # u = c/(W − 1), v = 1 − r/(H − 1) (v = 0 on the image's bottom row, as OBJ has it).
    np.testing.assert_allclose(tin.uv, np.column_stack([tin.grid[:, 0] / 64, 1 - tin.grid[:, 1] / 64]), rtol=0, atol=1e-15)


def test_ply_normals_and_uvs_round_trip(tmp_path):
    import trimesh

    tin = tinfit.fit(hf.fbm(40, seed=2)[:, :33].copy(), tol=2.0).with_normals().with_uv()
    export(tin, tmp_path / "m.ply")
    head = (tmp_path / "m.ply").read_bytes().split(b"end_header")[0].decode()
    assert all(f"property float {p}\n" in head for p in ("nx", "ny", "nz", "s", "t"))
    m = trimesh.load(tmp_path / "m.ply", process=False)
    np.testing.assert_array_equal(m.faces, tin.triangles)
    np.testing.assert_array_equal(m.vertex_normals, tin.normals.astype(np.float32))
    np.testing.assert_array_equal(m.visual.uv, tin.uv.astype(np.float32))


def test_glb_loads_with_its_texture_normals_and_uvs(dem65, tmp_path):
    import trimesh

    out = tmp_path / "m.glb"
    r = cli(dem65, "--tol", 3, "-o", out, "--normals", "--texture", "hillshade")
    assert r.returncode == 0, r.stderr
    tin = tinfit.fit(np.load(dem65), tol=3.0).with_normals().with_uv()
    (g,) = trimesh.load(out, process=False).geometry.values()  # (to_geometry() would recompute normals)
    img = g.visual.material.baseColorTexture
    assert img is not None and img.size == (65, 65)
    uv = g.visual.uv
    assert uv.min() >= 0 and uv.max() <= 1
    np.testing.assert_array_equal(uv, tin.uv.astype(np.float32))  # trimesh undoes glTF's v flip
    np.testing.assert_allclose(g.vertex_normals @ Z_UP_TO_Y_UP.T, tin.normals, rtol=0, atol=1e-6)
    from tinfit.display.texture import hillshade, pad_halo

    np.testing.assert_array_equal(np.asarray(img.convert("L")), hillshade(pad_halo(np.load(dem65)), dx=1, dy=1))


def glb_json(path):
    """The JSON chunk of a GLB, its framing checked: header length, a 4-byte-aligned JSON chunk
    followed by the BIN chunk."""
    data = open(path, "rb").read()
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    json_length, json_type = struct.unpack_from("<I4s", data, 12)
    bin_length, bin_type = struct.unpack_from("<I4s", data, 20 + json_length)
    assert (magic, version, length, json_type, bin_type) == (b"glTF", 2, len(data), b"JSON", b"BIN\0")
    assert json_length % 4 == 0 and bin_length % 4 == 0 and 28 + json_length + bin_length == len(data)
    return json.loads(data[20 : 20 + json_length])


def glb_arrays(path):
    """The primitive's arrays of a GLB (decoded here, by its accessors), its node translation,
    scene extras and embedded image bytes."""
    data = open(path, "rb").read()
    tree = glb_json(path)
    binary = data[28 + struct.unpack_from("<I", data, 12)[0] :]

    def accessor(i):
        a = tree["accessors"][i]
        view = tree["bufferViews"][a["bufferView"]]
        assert view["byteOffset"] % 4 == 0 and a.get("byteOffset", 0) == 0
        dtype = {5126: "<f4", 5125: "<u4"}[a["componentType"]]
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[a["type"]]
        values = np.frombuffer(binary, dtype, a["count"] * width, view["byteOffset"]).reshape(a["count"], width)
        assert view["byteLength"] == values.nbytes
        np.testing.assert_array_equal(a["min"], values.min(axis=0))
        np.testing.assert_array_equal(a["max"], values.max(axis=0))
        return values

    (primitive,) = tree["meshes"][0]["primitives"]
    out = {name: accessor(i) for name, i in primitive["attributes"].items()}
    out["indices"] = accessor(primitive["indices"]).reshape(-1, 3)
    image = tree.get("images", [{}])[0].get("bufferView")
    png = None if image is None else binary[tree["bufferViews"][image]["byteOffset"] :][: tree["bufferViews"][image]["byteLength"]]
    return out, tree["nodes"][0]["translation"], tree["scenes"][0]["extras"], png


def test_glb_stores_the_tin_bit_for_bit_relative_to_its_origin(tmp_path):
    from tinfit.display.texture import encode, hillshade, pad_halo

    z = hf.fbm(65, seed=11)
    tin = tinfit.fit(z, tol=3.0, transform=(500000.0, 4100000.0, 30.0, 30.0), z_scale=2.0).with_normals().with_uv()
    texture = encode(hillshade(pad_halo(z), dx=30, dy=30))
    for origin in (None, (499000.0, 4101000.0, 0.0)):
        export(tin, tmp_path / "m.glb", texture=texture, local_origin=origin)
        arrays, translation, extras, png = glb_arrays(tmp_path / "m.glb")
        o = (tin.vertices.min(axis=0) + tin.vertices.max(axis=0)) / 2 if origin is None else np.array(origin)
        assert extras == {"tinfit_origin": list(o), "tinfit_tol": 3.0}
        assert translation == [o[0], o[2], -o[1]]  # glTF is +Y up: (X, Y, Z) -> (X, Z, -Y)
        rel = (tin.vertices - o).astype(np.float32)
        np.testing.assert_array_equal(arrays["POSITION"], np.column_stack([rel[:, 0], rel[:, 2], -rel[:, 1]]))
        n = tin.normals.astype(np.float32)
        np.testing.assert_array_equal(arrays["NORMAL"], np.column_stack([n[:, 0], n[:, 2], -n[:, 1]]))
        np.testing.assert_array_equal(arrays["TEXCOORD_0"], np.column_stack([tin.uv[:, 0], 1 - tin.uv[:, 1]]).astype(np.float32))
        np.testing.assert_array_equal(arrays["indices"], tin.triangles)
        assert png == texture.png  # embedded as it is
    # Writing a GLB needs no mesh library.
    code = "import sys, numpy as np, tinfit; tinfit.write(tinfit.fit(np.zeros((9, 9)), tol=1), sys.argv[1]); print(sorted(m for m in ('trimesh', 'scipy') if m in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path / "fresh.glb")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


def test_textured_glb_clamps_its_texture_to_the_edge_and_marks_its_buffer_views(dem65, tmp_path):
    # Without a sampler viewers REPEAT: bilinear filtering at a tile's edge then mixes in the
    # opposite edge's texels, a seam line along every tile border.
    out = tmp_path / "t"
    r = cli("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", out, "--texture", "hillshade", "--normals", "--format", "glb", "--workers", 1)
    assert r.returncode == 0, r.stderr
    names = sorted(n for n in os.listdir(out) if n.endswith(".glb"))
    assert len(names) == 4
    for name in names:
        tree = glb_json(out / name)
        assert tree["samplers"] == [{"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}]  # LINEAR, LINEAR_MIPMAP_LINEAR, CLAMP_TO_EDGE
        assert tree["textures"] == [{"source": 0, "sampler": 0}]
        views, accessors = tree["bufferViews"], tree["accessors"]
        (primitive,) = tree["meshes"][0]["primitives"]
        assert set(primitive["attributes"]) == {"POSITION", "NORMAL", "TEXCOORD_0"}
        assert {views[accessors[a]["bufferView"]].get("target") for a in primitive["attributes"].values()} == {34962}  # ARRAY_BUFFER
        assert views[accessors[primitive["indices"]]["bufferView"]].get("target") == 34963  # ELEMENT_ARRAY_BUFFER
        assert "target" not in views[tree["images"][0]["bufferView"]]
    # The same bytes from a second run, and trimesh still finds the image.
    again = tmp_path / "again"
    assert cli("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", again, "--texture", "hillshade", "--normals", "--format", "glb", "--workers", 1).returncode == 0
    assert all((out / n).read_bytes() == (again / n).read_bytes() for n in names)
    import trimesh

    (g,) = trimesh.load(out / names[0], process=False).geometry.values()
    assert g.visual.material.baseColorTexture.size == (34, 34)  # rows and columns 0…33, a pixel per sample


def test_untextured_glb_has_no_sampler(tmp_path):
    tin = tinfit.fit(hf.fbm(33, seed=2), tol=2.0)
    for name, mesh in (("plain", tin), ("uv", tin.with_uv())):
        export(mesh, tmp_path / f"{name}.glb")
        tree = glb_json(tmp_path / f"{name}.glb")
        assert "samplers" not in tree and "textures" not in tree
        assert all("target" in v for v in tree["bufferViews"])


def test_mtl_names_its_image_alone(dem65, tmp_path):
    # No `-clamp on` before the name: trimesh's and three.js's MTL readers take everything after
    # map_Kd as the file name (the texture would be lost); clamping is the OBJ viewer's setting.
    import trimesh

    r = cli(dem65, "--tol", 3, "-o", tmp_path / "m.obj", "--texture", "hillshade")
    assert r.returncode == 0, r.stderr
    (line,) = [x for x in (tmp_path / "m.mtl").read_text().splitlines() if x.startswith("map_Kd")]
    assert line == "map_Kd m.png"
    m = trimesh.load(tmp_path / "m.obj", process=False, maintain_order=True)
    assert m.visual.material.image.size == (65, 65)


def test_two_obj_tiles_in_one_folder_have_their_own_material_and_image(dem65, tmp_path):
    import trimesh

    out = tmp_path / "t"
    r = cli("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", out, "--texture", "hillshade", "--workers", 1)
    assert r.returncode == 0, r.stderr
    names = sorted(os.listdir(out))
    assert "material.mtl" not in names and "material_0.png" not in names
    stems = [n[:-4] for n in names if n.endswith(".obj")]
    assert len(stems) == 4 and all(f"{s}.mtl" in names and f"{s}.png" in names for s in stems)
    pngs = set()
    for s in stems:
        o = load_obj(out / f"{s}.obj")
        assert o["mtllib"] == f"{s}.mtl"
        assert f"map_Kd {s}.png" in (out / f"{s}.mtl").read_text()
        m = trimesh.load(out / f"{s}.obj", process=False, maintain_order=True)
        t = next(t for t in plan(65, 65, 33) if s == f"tile_r{t.row:04d}_c{t.col:04d}")
        assert m.visual.material.image.size == t.window.shape[::-1]  # its window, a pixel per sample
        # A tile's texture UVs span its own image: its window's corners are 0 and 1.
        assert m.visual.uv.min() == 0 and m.visual.uv.max() == 1
        pngs.add((out / f"{s}.png").read_bytes())
    assert len(pngs) == 4
    # The images of neighbours share their border column: the hillshade is continuous.
    west, east = png_pixels((out / "tile_r0000_c0000.png").read_bytes()), png_pixels((out / "tile_r0000_c0001.png").read_bytes())
    np.testing.assert_array_equal(west[:, -1], east[:, 0])


def test_uvs_continue_across_tiles(dem65, tmp_path):
    out = tmp_path / "t"
    assert cli("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", out, "--uv", "--workers", 1).returncode == 0
    per_tile = [load_obj(out / n) for n in sorted(p for p in os.listdir(out) if p.endswith(".obj"))]
    for o in per_tile:
        c, r = o["v"][:, 0], 64 - o["v"][:, 1]  # default transform: X = c, Y = H − 1 − r
        np.testing.assert_allclose(o["vt"], np.column_stack([c / 64, 1 - r / 64]), rtol=0, atol=1e-15)
    # A vertex shared by tiles has the very same UV in each.
    v = np.vstack([o["v"] for o in per_tile])
    vt = np.vstack([o["vt"] for o in per_tile])
    _, first, inverse = np.unique(v, axis=0, return_index=True, return_inverse=True)
    assert len(first) < len(v)
    np.testing.assert_array_equal(vt, vt[first][inverse.ravel()])


def test_elevation_tiles_share_one_colour_range(dem65, tmp_path):
    out = tmp_path / "t"
    r = cli("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", out, "--texture", "elevation", "--format", "glb", "--workers", 1)
    assert r.returncode == 0, r.stderr
    import trimesh

    from tinfit.display.texture import elevation_colors

    z = np.load(dem65)
    images = {}
    for n in sorted(p for p in os.listdir(out) if p.endswith(".glb")):
        img = trimesh.load(out / n, process=False).to_geometry().visual.material.baseColorTexture
        images[n] = np.asarray(img.convert("RGB"))
    full = elevation_colors(z, float(z.min()), float(z.max()))  # one range: the whole raster's
    for t in plan(65, 65, 33):
        np.testing.assert_array_equal(images[f"tile_r{t.row:04d}_c{t.col:04d}.glb"], full[t.window.slices])


def test_a_users_png_is_copied_whole_and_cropped_per_tile(dem65, tmp_path):
    from PIL import Image

    # 130×97 pixels (not the raster's 65×65): red = pixel column, green = pixel row / 2.
    cols, rows = np.meshgrid(np.arange(130), np.arange(97))
    rgb = np.stack([cols, rows // 2 * 2, np.zeros_like(cols)], axis=-1).astype(np.uint8)
    src = tmp_path / "ortho.png"
    Image.fromarray(rgb).save(src)
    whole = tmp_path / "whole.obj"
    assert cli(dem65, "--tol", 4, "-o", whole, "--texture", src).returncode == 0
    assert (tmp_path / "whole.png").read_bytes() == src.read_bytes()  # as given
    out = tmp_path / "t"
    assert cli("tiles", dem65, "--tol", 4, "--tile-size", 33, "-o", out, "--texture", src, "--workers", 1).returncode == 0
    for n in sorted(p for p in os.listdir(out) if p.endswith(".obj")):
        o = load_obj(out / n)
        crop = png_pixels((out / n.replace(".obj", ".png")).read_bytes())
        c, r = o["v"][:, 0], 64 - o["v"][:, 1]
        # The pixel each vertex's UV addresses in the crop is the pixel its raster UV
        # addresses in the whole image.
        h, w = crop.shape[:2]
        px = np.minimum((o["vt"][:, 0] * w).astype(int), w - 1)
        py = np.minimum(((1 - o["vt"][:, 1]) * h).astype(int), h - 1)
        want_x = np.minimum((c / 64 * 130 + 1e-9).astype(int), 129)
        want_y = np.minimum((r / 64 * 97 + 1e-9).astype(int), 96)
        np.testing.assert_array_equal(crop[py, px, 0], rgb[want_y, want_x, 0])
        np.testing.assert_array_equal(crop[py, px, 1], rgb[want_y, want_x, 1])


def test_hillshade_matches_the_sun_on_a_plane():
    from tinfit.display.texture import hillshade, pad_halo

    # Independent formulation: 255·max(0, L·n), n the plane's unit normal, L the unit vector
    # towards a sun at azimuth 315° (clockwise from north) and altitude 45°.
    for gx, gy in [(0.0, 0.0), (0.6, 0.0), (0.0, -0.8), (-0.7, 0.4), (3.0, 2.0)]:
        z = hf.plane(9, gx=gx, gy=gy)
        dx, dy, zs = 10.0, 5.0, 4.0
        n = np.array([-zs * gx / dx, zs * gy / dy, 1.0])
        n /= np.linalg.norm(n)
        az, alt = math.radians(315), math.radians(45)
        light = np.array([math.sin(az) * math.cos(alt), math.cos(az) * math.cos(alt), math.sin(alt)])
        want = round(255 * max(0.0, float(light @ n)))
        shade = hillshade(np.pad(z.astype(np.float64), 1, mode="reflect", reflect_type="odd"), dx=dx, dy=dy, z_scale=zs)
        assert np.all(np.abs(shade.astype(int) - want) <= 1), (gx, gy, shade[0, 0], want)
        assert hillshade(pad_halo(z), dx=dx, dy=dy, z_scale=zs)[4, 4] == shade[4, 4]


def test_a_textured_obj_is_written_as_a_set_or_not_at_all(tmp_path):
    from tinfit.display.texture import Texture, encode

    tin = tinfit.fit(hf.fbm(17, seed=4), tol=5.0).with_uv()
    export(tin, tmp_path / "m.obj", texture=encode(np.zeros((17, 17), np.uint8)))
    good = {p: (tmp_path / p).read_bytes() for p in ("m.obj", "m.mtl", "m.png")}
    with pytest.raises(TypeError):
        export(tin, tmp_path / "m.obj", texture=Texture(None, 17, 17))  # fails writing the image
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == good
    with pytest.raises(TypeError):
        export(tin, tmp_path / "n.obj", texture=Texture(None, 17, 17))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.mtl", "m.obj", "m.png"]


# --- stats and Miles' density ------------------------------------------------------------------


def test_stats_of_a_two_triangle_square(tmp_path):
    from tinfit.display.stats import mesh_stats

    v = np.array([[0, 0, 0], [2, 0, 1], [2, 2, 2], [0, 2, 1]], dtype=np.float64)
    t = np.array([[0, 1, 2], [0, 2, 3]])
    s = mesh_stats(v, t)
    assert (s["vertices"], s["triangles"]) == (4, 2)
    assert s["min_angle_deg"] == pytest.approx(45) and s["max_angle_deg"] == pytest.approx(90)
    assert s["mean_min_angle_deg"] == pytest.approx(45)
    h = s["angle_histogram"]
    assert h["mesh"][4] == pytest.approx(4 / 6) and h["mesh"][9] == pytest.approx(2 / 6)
    assert sum(h["mesh"]) == pytest.approx(1) and sum(h["miles"]) == pytest.approx(1)
    mesh = tinfit.Tin(v, t.astype(np.uint32), None, None, None)
    export(mesh, tmp_path / "sq.obj")
    r = cli("stats", tmp_path / "sq.obj")
    assert r.returncode == 0, r.stderr
    assert "4 vertices, 2 triangles" in r.stdout and "min 45.00°" in r.stdout and "Miles" in r.stdout
    r = cli("stats", tmp_path / "sq.obj", "--json")
    assert json.loads(r.stdout)["max_angle_deg"] == pytest.approx(90)
    export(mesh, tmp_path / "sq.stl")  # corners stored apart: merged back to 4 vertices
    assert "4 vertices, 2 triangles" in cli("stats", tmp_path / "sq.stl").stdout


@pytest.mark.parametrize("index_type", [np.uint32, np.int64, np.float64])
def test_angles_agree_with_a_corner_by_corner_reference(index_type):
    from tinfit.display.stats import _angles_and_doubled_area, mesh_stats

    rng = np.random.default_rng(5)
    # World coordinates far from the origin (UTM-like), some triangles slivers or flat.
    v = np.column_stack([5e5 + rng.integers(0, 50, 300) * 10.0, 4e6 + rng.integers(0, 50, 300) * 10.0, rng.random(300)])
    t = rng.integers(0, 300, (400, 3))
    t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])]
    t[:5, 2] = t[:5, 1]  # (two corners the same: zero area)
    angles, doubled = _angles_and_doubled_area(v, t.astype(index_type))
    o = v[0, :2]
    for (a, b, c), got, area in zip(t, angles, doubled):
        p = [(v[i, 0] - o[0], v[i, 1] - o[1]) for i in (a, b, c)]
        if len(set(p)) < 3:
            continue  # (an angle at a repeated corner is undefined: such triangles are not measured)
        want = []
        for k in range(3):
            (x0, y0), (x1, y1), (x2, y2) = p[k], p[(k + 1) % 3], p[(k + 2) % 3]
            ux, uy, wx, wy = x1 - x0, y1 - y0, x2 - x0, y2 - y0
            want.append(math.atan2(abs(ux * wy - uy * wx), ux * wx + uy * wy))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
        (x0, y0), (x1, y1), (x2, y2) = p
        assert np.sign(area) == np.sign((x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0))
    s = mesh_stats(v, t.astype(index_type))
    assert s["degenerate_triangles"] == int((doubled == 0).sum()) >= 5
    good = doubled != 0
    assert s["min_angle_deg"] == np.degrees(angles[good]).min()
    assert s["median_min_angle_deg"] == np.median(np.degrees(angles[good]).min(axis=1))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 11, 1000, 1001])
def test_median_of_the_smallest_angles_is_numpys_median(n):
    from tinfit.display.stats import _median

    rng = np.random.default_rng(n)
    for scale in (1.0, 1e-300, 1e300):
        x = rng.random(n) * scale
        x[: n // 3] = x[-1]  # ties
        assert _median(x) == np.median(x)


def test_miles_density_integrates_to_one_and_describes_poisson_delaunay():
    from scipy.integrate import quad

    from data_synth import points
    from tinfit.display.stats import mesh_stats, miles_cdf, miles_density

    total, _ = quad(lambda a: float(miles_density(a)), 0, math.pi)
    assert total == pytest.approx(1.0, abs=1e-12)
    for a in (0.2, 1.0, math.pi / 2, 2.5):
        assert miles_cdf(a) == pytest.approx(quad(lambda x: float(miles_density(x)), 0, a)[0], abs=1e-12)
    # The transcription's form, 4{(π − α)cos α + sin α}(sin α/α), is no density at all.
    garbled, _ = quad(lambda a: 4 * ((math.pi - a) * math.cos(a) + math.sin(a)) * math.sin(a) / a, 1e-12, math.pi)
    assert abs(garbled - 1) > 1
    # Angles of a Delaunay triangulation of Poisson points follow it (boundary aside).
    pts = points.uniform(40_000, seed=3)
    tri = tinfit.delaunay(pts)
    inner = np.all((pts[tri.triangles] > 0.05) & (pts[tri.triangles] < 0.95), axis=(1, 2))
    s = mesh_stats(np.column_stack([pts, np.zeros(len(pts))]), tri.triangles[inner])
    np.testing.assert_allclose(s["angle_histogram"]["mesh"], s["angle_histogram"]["miles"], atol=0.006)


def test_report_carries_display_and_stats(dem65, tmp_path):
    r = cli(dem65, "--tol", 3, "-o", tmp_path / "m.ply", "--normals", "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["display"] == {"normals": True}
    assert rep["stats"]["triangles"] == rep["triangles"] and 0 < rep["stats"]["min_angle_deg"] <= 45


# --- preview -----------------------------------------------------------------------------------


def test_preview_draws_a_png_of_the_documented_size(tmp_path):
    from PIL import Image

    from tinfit.display.preview import DPI, FIGSIZE, preview

    z = hf.fbm(97, seed=5)
    z[30:40, 50:70] = np.nan
    np.save(tmp_path / "dem.npy", z)
    tin = tinfit.fit(z, tol=5.0, pixel_size=30.0)  # what --pixel-size 30 means: Y from 0 to 96·30
    export(tin, tmp_path / "m.glb")
    export(tin, tmp_path / "m.obj")
    r = cli("preview", tmp_path / "m.obj", "--dem", tmp_path / "dem.npy", "--pixel-size", 30, "-o", tmp_path / "obj.png")
    assert r.returncode == 0, r.stderr
    preview(str(tmp_path / "m.glb"), str(tmp_path / "dem.npy"), str(tmp_path / "glb.png"), make_transform=lambda _: tin.transform)
    for name in ("obj.png", "glb.png"):
        img = Image.open(tmp_path / name)
        assert img.size == (int(FIGSIZE[0] * DPI), int(FIGSIZE[1] * DPI)) == (1800, 600)
        assert len(np.unique(np.asarray(img.convert("RGB")).reshape(-1, 3), axis=0)) > 1000  # a picture, not a blank
    # A tile is previewed against its whole raster (tol read from the tile's file).
    assert cli("tiles", tmp_path / "dem.npy", "--tol", 5, "--tile-size", 48, "-o", tmp_path / "t", "--workers", 1).returncode == 0
    shown = preview(str(tmp_path / "t" / "tile_r0001_c0000.obj"), str(tmp_path / "dem.npy"), str(tmp_path / "tile.png"))
    assert shown == {"tol": 5.0, "window": tinfit.Window(48, 97, 0, 49)}


def test_preview_error_map_agrees_with_the_oracle_and_finds_no_overshoot():
    from error_oracle import errors

    from tinfit.display.preview import EVAL_ROUNDING, error_map

    z = np.rint(hf.fbm(65, seed=6))  # integer heights: many samples sit exactly at tol
    tin = tinfit.fit(z, tol=4.0, transform=(100.0, 900.0, 10.0, 10.0), z_scale=0.5)
    err = error_map(tin.vertices, tin.triangles, z, np.ones(z.shape, bool), tin.transform, 0.5)
    want, _ = errors(tin, z)
    np.testing.assert_allclose(err, want, rtol=0, atol=1e-9)
    assert np.sum(np.abs(want - 4.0) < 1e-9) > 0 and err.max() <= 4.0 + EVAL_ROUNDING * np.abs(z).max()


def test_preview_fails_cleanly(tmp_path):
    z = hf.fbm(33, seed=6)
    np.save(tmp_path / "dem.npy", z)
    assert cli(tmp_path / "dem.npy", "--tol", 5, "-o", tmp_path / "m.obj", "--quiet").returncode == 0
    export(tinfit.fit(z, tol=5.0), tmp_path / "m.stl")
    np.save(tmp_path / "small.npy", z[:10, :10])
    out = tmp_path / "p.png"
    for args, message in [
        (["preview", tmp_path / "m.obj", "--dem", tmp_path / "missing.npy", "-o", out], "missing.npy: no such file"),
        (["preview", tmp_path / "nope.obj", "--dem", tmp_path / "dem.npy", "-o", out], "nope.obj: no such file"),
        (["preview", tmp_path / "m.obj", "--dem", tmp_path / "dem.npy", "-o", tmp_path / "p.jpg"], "name it .png"),
        (["preview", tmp_path / "m.obj", "--dem", tmp_path / "small.npy", "-o", out], "does not lie over"),
        (["preview", tmp_path / "m.stl", "--dem", tmp_path / "dem.npy", "-o", out], "give --tol"),
        (["preview", tmp_path / "m.obj", "-o", out], "--dem"),
    ]:
        one_line_error(cli(*args), message)
        assert not out.exists() and not (tmp_path / "p.jpg").exists()
    # Without matplotlib (an optional dependency): one line naming the extra, nothing written.
    code = "import sys; sys.modules['matplotlib'] = None; from tinfit.cli import main; sys.exit(main(sys.argv[1:]))"
    args = ["preview", tmp_path / "m.obj", "--dem", tmp_path / "dem.npy", "-o", out]
    r = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True)
    one_line_error(r, "tinfit[preview]")
    assert not out.exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".tinfit-")]


# --- preset and CLI errors ---------------------------------------------------------------------


def test_flightsim_preset_loads_for_one_mesh_and_for_tiles(dem65, tmp_path):
    import trimesh

    preset = os.path.join(ROOT, "configs", "flightsim-glb.toml")
    r = cli(dem65, "--config", preset, "--tol", 3, "-o", tmp_path / "m.glb", "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "r.json").read_text())["display"] == {"normals": True, "uv": True, "texture": "hillshade"}
    (g,) = trimesh.load(tmp_path / "m.glb", process=False).geometry.values()
    assert g.visual.material.baseColorTexture.size == (65, 65) and "vertex_normals" in g._cache
    one_line_error(cli(dem65, "--config", preset, "--tol", 3, "-o", tmp_path / "m.obj"), "the preset writes .glb")
    r = cli("tiles", dem65, "--config", preset, "--tol", 4, "--tile-size", 33, "-o", tmp_path / "t", "--workers", 1)
    assert r.returncode == 0, r.stderr
    assert sorted(p for p in os.listdir(tmp_path / "t") if p != "manifest.json") == [
        f"tile_r000{i}_c000{j}.glb" for i in (0, 1) for j in (0, 1)
    ]


def test_display_errors_are_one_line_and_leave_nothing(dem65, tmp_path):
    from PIL import Image

    png_dem = tmp_path / "dem.png"
    Image.fromarray((np.load(dem65) - np.load(dem65).min()).astype(np.uint16)).save(png_dem)
    (tmp_path / "notes.png").write_text("not a png")
    cfg = tmp_path / "bad.toml"
    cfg.write_text('normals = "yes"\n')
    cases = [
        ([dem65, "--tol", 3, "-o", tmp_path / "m.stl", "--normals"], "STL stores positions and triangles only (--normals needs"),
        ([dem65, "--tol", 3, "-o", tmp_path / "m.stl", "--uv"], "--uv needs .obj, .ply or .glb"),
        ([dem65, "--tol", 3, "-o", tmp_path / "m.ply", "--texture", "hillshade"], "--texture needs .obj or .glb"),
        ([dem65, "--tol", 3, "-o", tmp_path / "m.obj", "--texture", tmp_path / "none.png"], "none.png: no such file"),
        ([dem65, "--tol", 3, "-o", tmp_path / "m.obj", "--texture", tmp_path / "notes.png"], "notes.png: not a PNG"),
        ([dem65, "--tol", 3, "-o", tmp_path / "m.obj", "--config", cfg], "normals: expected true or false"),
        ([png_dem, "--tol", 3, "-o", tmp_path / "dem.obj", "--texture", "hillshade"], "would overwrite the input"),
        (["tiles", dem65, "--tol", 3, "--tile-size", 33, "-o", tmp_path / "t", "--normals", "--format", "stl"], "--format stl: STL"),
        (["tiles", dem65, "--tol", 3, "-o", tmp_path / "t"], "--tile-size"),
    ]
    before = sorted(os.listdir(tmp_path))
    for args, message in cases:
        one_line_error(run(*args), message)
    assert sorted(os.listdir(tmp_path)) == before
