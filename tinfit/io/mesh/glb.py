"""Binary glTF (GLB), written with numpy and json (no mesh library to import: trimesh's import
took 0.6 s of every fit to .glb, and of every worker of a tiles run).

float32 positions relative to a local origin, placed by the node's translation (JSON numbers,
full double precision), the origin and the tolerance also in the scene's extras. glTF is +Y up:
the TIN's (X east, Y north, Z up) becomes glTF (X, Z, −Y), normals alike. UVs become TEXCOORD_0
in glTF's convention (v = 0 on the image's top row: OBJ's v flipped), a texture the embedded
base-colour image (its PNG bytes as they are) of a matte PBR material, sampled with
CLAMP_TO_EDGE: without a sampler viewers wrap with REPEAT, and bilinear filtering then blends a
tile's edge texels with the opposite edge's, a seam line along every tile border. Vertex data
and indices have their buffer-view targets, as glTF asks for GPU data. glTF-Validator finds no
error, warning or hint in the result (``tests/test_clients.py``); trimesh reads it back
(``tinfit.io.mesh.read``)."""

import json
import struct

import numpy as np

from tinfit._core import __version__
from tinfit.io.mesh.origin import relative

# Columns of a Z-up point in Y-up glTF axes: (x, y, z) -> (x, z, -y).
Z_UP_TO_Y_UP = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64)

# glTF enums (the WebGL constants): sampler filters and wrapping, buffer-view targets,
# component types, the triangle-list mode.
LINEAR, LINEAR_MIPMAP_LINEAR, CLAMP_TO_EDGE = 9729, 9987, 33071
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
UNSIGNED_INT, FLOAT = 5125, 5126
TRIANGLES = 4
CLAMPED_SAMPLER = {"magFilter": LINEAR, "minFilter": LINEAR_MIPMAP_LINEAR, "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE}
MATTE = {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}


def to_gltf_axes(v: np.ndarray) -> np.ndarray:
    return v @ Z_UP_TO_Y_UP


class _Buffer:
    """The BIN chunk being laid out: its pieces (written as they are, through the buffer
    protocol) and the JSON's buffer views and accessors that address them."""

    def __init__(self):
        self.pieces: list = []
        self.length = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, data, target=None) -> int:
        """Appends ``data`` (bytes or a C-contiguous array) at a 4-byte boundary; returns its
        buffer view."""
        pad = -self.length % 4
        if pad:
            self.pieces.append(b"\0" * pad)
            self.length += pad
        size = memoryview(data).nbytes
        view = {"buffer": 0, "byteOffset": self.length, "byteLength": size}
        if target is not None:
            view["target"] = target
        self.pieces.append(data)
        self.length += size
        self.views.append(view)
        return len(self.views) - 1

    def accessor(self, values: np.ndarray, kind: str, target: int) -> int:
        """An accessor of (N, k) float32 or (N,) uint32 ``values`` in a view of its own; min and
        max are the stored values' own (glTF-Validator checks them exactly)."""
        values = np.ascontiguousarray(values)
        component = FLOAT if values.dtype == np.float32 else UNSIGNED_INT
        lo, hi = values.min(axis=0), values.max(axis=0)
        cast = float if component == FLOAT else int
        self.accessors.append(
            {
                "bufferView": self.view(values, target),
                "componentType": component,
                "count": len(values),
                "type": kind,
                "min": [cast(v) for v in np.atleast_1d(lo)],
                "max": [cast(v) for v in np.atleast_1d(hi)],
            }
        )
        return len(self.accessors) - 1


def write_glb(tin, f, texture=None, local_origin=None) -> None:
    """``texture``: a ``Texture`` (``tinfit.display.texture``: PNG bytes and size) to embed (needs ``tin.uv``), or None;
    ``local_origin``: (X, Y, Z) to store the positions relative to, else the mesh's own."""
    o, rel = relative(tin.vertices, local_origin)
    buf = _Buffer()
    indices = buf.accessor(np.asarray(tin.triangles, dtype=np.uint32).reshape(-1), "SCALAR", ELEMENT_ARRAY_BUFFER)
    attributes = {"POSITION": buf.accessor(to_gltf_axes(rel.astype(np.float64)).astype(np.float32), "VEC3", ARRAY_BUFFER)}
    normals = getattr(tin, "normals", None)
    if normals is not None:
        attributes["NORMAL"] = buf.accessor(to_gltf_axes(np.asarray(normals, dtype=np.float64)).astype(np.float32), "VEC3", ARRAY_BUFFER)
    uv = getattr(tin, "uv", None)
    if uv is not None:
        st = np.asarray(uv, dtype=np.float64)
        attributes["TEXCOORD_0"] = buf.accessor(np.column_stack([st[:, 0], 1.0 - st[:, 1]]).astype(np.float32), "VEC2", ARRAY_BUFFER)
    primitive = {"attributes": attributes, "indices": indices, "mode": TRIANGLES}
    extras = {"tinfit_origin": [float(v) for v in o]}
    report = getattr(tin, "report", None)
    if report is not None:
        extras["tinfit_tol"] = float(report.tol)
    tree = {
        "asset": {"version": "2.0", "generator": f"tinfit {__version__}"},
        "scene": 0,
        "scenes": [{"nodes": [0], "extras": extras}],
        # (+ 0.0: a translation of −0.0 is written as 0.0.)
        "nodes": [{"name": "tin", "mesh": 0, "translation": [float(v) + 0.0 for v in to_gltf_axes(o)]}],
        "meshes": [{"name": "tin", "primitives": [primitive]}],
    }
    if uv is not None or texture is not None:
        material = {"name": "terrain", "pbrMetallicRoughness": dict(MATTE)}
        if texture is not None:
            tree["images"] = [{"bufferView": buf.view(texture.png), "mimeType": "image/png"}]
            tree["samplers"] = [dict(CLAMPED_SAMPLER)]
            tree["textures"] = [{"source": 0, "sampler": 0}]
            material["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
        tree["materials"] = [material]
        primitive["material"] = 0
    tree["accessors"], tree["bufferViews"] = buf.accessors, buf.views
    tree["buffers"] = [{"byteLength": buf.length}]
    text = json.dumps(tree, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 4)  # the JSON chunk is padded with spaces, the BIN chunk with zeros
    tail = -buf.length % 4
    f.write(struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + 8 + buf.length + tail))
    f.write(struct.pack("<I4s", len(text), b"JSON") + text)
    f.write(struct.pack("<I4s", buf.length + tail, b"BIN\0"))
    for piece in buf.pieces:
        f.write(piece)
    f.write(b"\0" * tail)


WRITERS = {".glb": write_glb}
# What the format stores beside positions and triangles (vertex normals, UVs, a texture image).
CARRIES = {".glb": ("normals", "uv", "texture")}
