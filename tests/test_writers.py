"""The mesh writers on their own: OBJ's exact text, PLY's and STL's binary layouts, and what
writing them imports."""

import dataclasses
import io
import json
import subprocess
import sys

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from tinfit.io.mesh import obj, ply, stl

# Awkward float64 values: the extremes of the exponent range, a subnormal, negative zero (a
# height of -0.0 times z_scale stays -0.0), a value with no short decimal form, integers, and
# UTM-sized coordinates whose last bits a 9- or 15-digit format would lose.
AWKWARD = [1e-300, 1e300, 5e-324, -0.0, 0.0, 0.1, 1 / 3, 2.0, -7.0, 2.0**53 + 2, 500000.123456789, 4100000.000000001, -1e-17]


def awkward_mesh(*, normals=False, uv=False):
    rng = np.random.default_rng(5)
    v = rng.choice(np.array(AWKWARD), size=(40, 3))
    v[: len(AWKWARD), 0] = AWKWARD  # every value at least once
    v[: len(AWKWARD), 2] = AWKWARD[::-1]
    corners = np.concatenate([np.arange(len(v)), rng.integers(0, len(v), size=210 - len(v))])  # every vertex used
    t = rng.permutation(corners).reshape(70, 3).astype(np.uint32)
    mesh = tinfit.Tin(v, t, None, None, None)
    if normals:
        n = rng.normal(size=(len(v), 3))
        mesh = dataclasses.replace(mesh, normals=n / np.linalg.norm(n, axis=1, keepdims=True))
    if uv:
        mesh = dataclasses.replace(mesh, uv=rng.random((len(v), 2)))
    return mesh


def obj_bytes(mesh, **kw) -> bytes:
    f = io.BytesIO()
    obj.write_obj(mesh, f, **kw)
    return f.getvalue()


def parse_obj(data: bytes) -> dict:
    """Each record kind's rows: floats parsed by Python's float(), faces as written."""
    rows = {"v": [], "vt": [], "vn": [], "f": []}
    for line in data.decode("ascii").splitlines():
        kind, *fields = line.split()
        if kind in ("v", "vt", "vn"):
            rows[kind].append([float(x) for x in fields])
        elif kind == "f":
            rows[kind].append(fields)
    return rows


def same_bits(a, b) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and a.view(np.uint64).tobytes() == b.view(np.uint64).tobytes()


@pytest.mark.parametrize("normals, uv", [(False, False), (True, False), (False, True), (True, True)])
def test_obj_reads_back_to_the_same_float64_bits(normals, uv):
    mesh = awkward_mesh(normals=normals, uv=uv)
    rows = parse_obj(obj_bytes(mesh))
    assert same_bits(rows["v"], mesh.vertices)
    assert np.signbit(np.array(rows["v"])).sum() == np.signbit(mesh.vertices).sum()  # -0.0 kept
    assert same_bits(rows["vn"], mesh.normals) if normals else not rows["vn"]
    assert same_bits(rows["vt"], mesh.uv) if uv else not rows["vt"]
    # Vertex k carries normal k and texture coordinate k.
    per_corner = {(False, False): "{0}", (True, False): "{0}//{0}", (False, True): "{0}/{0}", (True, True): "{0}/{0}/{0}"}[(normals, uv)]
    expected = [[per_corner.format(int(i) + 1) for i in tri] for tri in mesh.triangles]
    assert rows["f"] == expected


def _significant_digits(token: str) -> str:
    mantissa = token.lstrip("-").split("e")[0].replace(".", "")
    return mantissa.strip("0") or "0"


def test_obj_text_is_shortest_round_trip_per_value_whatever_the_block_size(monkeypatch):
    """Each value is written in a shortest form that reads back to its bits (as many
    significant digits as repr's), spelt as repr spells it, so the bytes do not depend on how
    the writer cuts the rows into blocks."""
    mesh = awkward_mesh(normals=True, uv=True)
    reference = obj_bytes(mesh, material="m.mtl")
    lines = reference.decode("ascii").splitlines()
    assert lines[: len(mesh.vertices) + 2][2:] == [f"v {x!r} {y!r} {z!r}" for x, y, z in mesh.vertices.tolist()]
    # A fit's float32 heights: ties between two shortest forms (…3125) are common there.
    tin = tinfit.fit(hf.fbm(129, seed=0), tol=2.0)
    text = obj_bytes(tin).decode("ascii").splitlines()
    tokens = [t for line in text if line.startswith("v ") for t in line.split()[1:]]
    values = tin.vertices.ravel().tolist()
    assert len(tokens) == len(values)
    for token, value in zip(tokens, values):
        assert np.float64(token).tobytes() == np.float64(value).tobytes(), (token, value)
        assert len(_significant_digits(token)) == len(_significant_digits(repr(value))), (token, value)
        assert ("e" in token) == ("e" in repr(value)), (token, value)
    assert lines[1] == "mtllib m.mtl" and "usemtl terrain" in lines
    for rows_per_block in (1, 7, len(mesh.vertices), len(mesh.triangles) + 1):
        monkeypatch.setattr(obj, "ROWS_PER_BLOCK", rows_per_block)
        assert obj_bytes(mesh, material="m.mtl") == reference, rows_per_block


def test_obj_of_a_fit_is_byte_identical_run_to_run_and_reads_back_exactly(tmp_path):
    from data_synth import heightfields as hf
    from tinfit.io.mesh import export

    tf = tinfit.Transform(x0=500000.25, y0=4100000.75, dx=0.1, dy=0.1)
    z = hf.fbm(65, seed=2)
    tins = [tinfit.fit(z, tol=1.0, transform=tf, z_scale=1 / 3) for _ in range(2)]
    for k, tin in enumerate(tins):
        export(tin, tmp_path / f"m{k}.obj")
    a, b = ((tmp_path / f"m{k}.obj").read_bytes() for k in range(2))
    assert a == b
    assert same_bits(parse_obj(a)["v"], tins[0].vertices)
    assert b"# tinfit_tol 1.0\n" in a


def decode_ply(data: bytes):
    """A reader of exactly the layout PLY writers agree on, without trimesh."""
    head, sep, body = data.partition(b"end_header\n")
    assert sep
    lines = head.decode("ascii").splitlines()
    assert lines[:2] == ["ply", "format binary_little_endian 1.0"]  # the order the spec asks for
    elements, current = {}, None
    for line in lines[2:]:
        words = line.split()
        if words[0] == "element":
            current = elements.setdefault(words[1], {"count": int(words[2]), "props": []})
        elif words[0] == "property":
            current["props"].append(words[1:])
    vertex_dtype = np.dtype([(p[1], "<f4") for p in elements["vertex"]["props"]])
    assert all(p[0] == "float" for p in elements["vertex"]["props"])
    assert elements["face"]["props"] == [["list", "uchar", "int", "vertex_indices"]]
    nv, nf = elements["vertex"]["count"], elements["face"]["count"]
    vertex = np.frombuffer(body, dtype=vertex_dtype, count=nv)
    faces = np.frombuffer(body, dtype=ply.FACE, count=nf, offset=nv * vertex_dtype.itemsize)
    assert len(body) == nv * vertex_dtype.itemsize + nf * ply.FACE.itemsize
    assert (faces["count"] == 3).all()
    comments = [ln.split()[1:] for ln in lines if ln.startswith("comment ")]
    return vertex, faces["corners"], comments


@pytest.mark.parametrize("normals, uv", [(False, False), (True, True), (False, True)])
def test_ply_layout_and_values(normals, uv):
    import trimesh

    mesh = awkward_mesh(normals=normals, uv=uv)
    mesh = dataclasses.replace(mesh, vertices=np.random.default_rng(1).random((40, 3)) * 1000 + [500000.0, 4100000.0, 0.0])
    origin = (500500.0, 4100500.0, 0.0)
    f = io.BytesIO()
    ply.write_ply(mesh, f, local_origin=origin)
    vertex, corners, comments = decode_ply(f.getvalue())
    assert ["tinfit_origin", *map(repr, origin)] in comments
    names = list(vertex.dtype.names)
    assert names == ["x", "y", "z"] + ["nx", "ny", "nz"] * normals + ["s", "t"] * uv
    stored = np.column_stack([vertex[a] for a in "xyz"])
    np.testing.assert_array_equal(stored, (mesh.vertices - origin).astype(np.float32))
    np.testing.assert_array_equal(corners, mesh.triangles)
    if normals:
        np.testing.assert_array_equal(np.column_stack([vertex[a] for a in ("nx", "ny", "nz")]), mesh.normals.astype(np.float32))
    if uv:
        np.testing.assert_array_equal(np.column_stack([vertex["s"], vertex["t"]]), mesh.uv.astype(np.float32))
    # A mesh library reads the same mesh.
    m = trimesh.load(io.BytesIO(f.getvalue()), file_type="ply", process=False)
    np.testing.assert_array_equal(m.vertices, stored)
    np.testing.assert_array_equal(m.faces, mesh.triangles)


def test_stl_facets_carry_their_corners_and_unit_normals():
    v = np.array([[0, 0, 0], [4, 0, 0], [0, 3, 0], [4, 3, 12], [1, 0, 0], [2, 0, 0]], dtype=np.float64) + [1e6, 2e6, 0]
    t = np.array([[0, 1, 2], [1, 3, 2], [0, 4, 5]], dtype=np.uint32)  # the last one has no area
    mesh = tinfit.Tin(v, t, None, None, None)
    f = io.BytesIO()
    stl.write_stl(mesh, f, local_origin=(1e6, 2e6, 0.0))
    data = f.getvalue()
    assert data[:80].decode("ascii").split() == ["tinfit_origin", "1000000.0", "2000000.0", "0.0"]
    assert int.from_bytes(data[80:84], "little") == 3 and len(data) == 84 + 3 * stl.FACET.itemsize
    facets = np.frombuffer(data, dtype=stl.FACET, offset=84)
    np.testing.assert_array_equal(facets["corners"], (v - [1e6, 2e6, 0]).astype(np.float32)[t])
    np.testing.assert_array_equal(facets["normal"][0], [0, 0, 1])  # counter-clockwise seen from +Z
    # The second, from its first corner (4, 0, 0): edges (0, 3, 12) and (−4, 3, 0), crossed and made unit.
    expected = np.cross([0.0, 3, 12], [-4.0, 3, 0])
    np.testing.assert_allclose(facets["normal"][1], expected / np.linalg.norm(expected), rtol=1e-6)
    np.testing.assert_array_equal(facets["normal"][2], [0, 0, 0])
    assert (facets["attributes"] == 0).all()


def test_writing_obj_ply_stl_imports_neither_trimesh_nor_scipy(tmp_path):
    code = (
        "import json, sys\n"
        "import numpy as np, tinfit\n"
        "from tinfit.io.mesh import export\n"
        "tin = tinfit.fit(np.arange(81, dtype=np.float32).reshape(9, 9) % 7, tol=0.5).with_normals().with_uv()\n"
        f"for suffix in ('obj', 'ply'):\n"
        f"    export(tin, {str(tmp_path)!r} + '/m.' + suffix)\n"
        f"export(tinfit.fit(np.arange(81, dtype=np.float32).reshape(9, 9) % 7, tol=0.5), {str(tmp_path)!r} + '/m.stl')\n"
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} & {'trimesh', 'scipy'})))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.obj", "m.ply", "m.stl"]
