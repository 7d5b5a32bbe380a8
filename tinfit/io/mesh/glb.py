"""Binary glTF (GLB) through trimesh: float32 positions relative to a local origin, placed by
the node's translation (JSON numbers, full double precision). glTF is +Y up: the TIN's
(X east, Y north, Z up) becomes glTF (X, Z, −Y), normals alike. UVs become TEXCOORD_0 in glTF's
convention (v = 0 on the image's top row: trimesh flips OBJ's v), a texture the embedded
base-colour image of a matte PBR material, sampled with CLAMP_TO_EDGE: without a sampler viewers
wrap with REPEAT, and bilinear filtering then blends a tile's edge texels with the opposite edge's,
a seam line along every tile border. trimesh writes neither samplers nor buffer-view targets, so
``finish_tree`` adds them to the glTF JSON before trimesh serialises it (and pads it to 4 bytes).
glTF-Validator finds no error, warning or hint in the result (``tests/test_clients.py``)."""

import numpy as np

from tinfit.io.mesh.origin import relative

# Columns of a Z-up point in Y-up glTF axes: (x, y, z) -> (x, z, -y).
Z_UP_TO_Y_UP = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64)

# glTF enums (the WebGL constants): sampler filters and wrapping, buffer-view targets.
LINEAR, LINEAR_MIPMAP_LINEAR, CLAMP_TO_EDGE = 9729, 9987, 33071
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
CLAMPED_SAMPLER = {"magFilter": LINEAR, "minFilter": LINEAR_MIPMAP_LINEAR, "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE}


def add_clamped_sampler(tree: dict) -> None:
    """Gives every texture of a glTF JSON tree (in place) the one ``CLAMPED_SAMPLER``."""
    textures = tree.get("textures") or []
    if not textures:
        return
    tree["samplers"] = [dict(CLAMPED_SAMPLER)]
    for texture in textures:
        texture["sampler"] = 0


def add_buffer_view_targets(tree: dict) -> None:
    """Marks (in place) the buffer views of vertex attributes ARRAY_BUFFER and those of indices
    ELEMENT_ARRAY_BUFFER, as glTF asks for GPU data (an image's view gets none)."""
    views, accessors = tree.get("bufferViews") or [], tree.get("accessors") or []
    for mesh in tree.get("meshes") or []:
        for primitive in mesh["primitives"]:
            for accessor in primitive["attributes"].values():
                views[accessors[accessor]["bufferView"]]["target"] = ARRAY_BUFFER
            if "indices" in primitive:
                views[accessors[primitive["indices"]]["bufferView"]]["target"] = ELEMENT_ARRAY_BUFFER


def finish_tree(tree: dict) -> None:
    """What trimesh leaves out of the glTF JSON (its ``tree_postprocessor``)."""
    add_clamped_sampler(tree)
    add_buffer_view_targets(tree)


def to_gltf_axes(v: np.ndarray) -> np.ndarray:
    return v @ Z_UP_TO_Y_UP


def write_glb(tin, f, texture=None, local_origin=None) -> None:
    """``texture``: a ``Texture`` (``tinfit.display.texture``: PNG bytes and size) to embed (needs ``tin.uv``), or None;
    ``local_origin``: (X, Y, Z) to store the positions relative to, else the mesh's own."""
    import trimesh

    o, rel = relative(tin.vertices, local_origin)
    mesh = trimesh.Trimesh(vertices=to_gltf_axes(rel.astype(np.float64)).astype(np.float32), faces=tin.triangles, process=False)
    uv = getattr(tin, "uv", None)
    if uv is not None or texture is not None:
        material = trimesh.visual.material.PBRMaterial(
            name="terrain",
            baseColorFactor=[255, 255, 255, 255],
            baseColorTexture=texture.image() if texture is not None else None,
            metallicFactor=0.0,
            roughnessFactor=1.0,
        )
        mesh.visual = trimesh.visual.TextureVisuals(uv=uv, material=material)
    normals = getattr(tin, "normals", None)
    if normals is not None:
        mesh.vertex_normals = to_gltf_axes(np.asarray(normals, dtype=np.float64))
    scene = trimesh.Scene()
    placement = np.eye(4)
    placement[:3, 3] = to_gltf_axes(o)
    scene.add_geometry(mesh, node_name="tin", geom_name="tin", transform=placement)
    scene.metadata["tinfit_origin"] = [float(v) for v in o]
    report = getattr(tin, "report", None)
    if report is not None:
        scene.metadata["tinfit_tol"] = float(report.tol)
    f.write(trimesh.exchange.gltf.export_glb(scene, include_normals=normals is not None, tree_postprocessor=finish_tree))


WRITERS = {".glb": write_glb}
# What the format stores beside positions and triangles (vertex normals, UVs, a texture image).
CARRIES = {".glb": ("normals", "uv", "texture")}
