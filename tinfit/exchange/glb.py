"""Binary glTF (GLB) through trimesh: float32 positions relative to a local origin, placed by
the node's translation (JSON numbers, full double precision). glTF is +Y up: the TIN's
(X east, Y north, Z up) becomes glTF (X, Z, −Y)."""

import numpy as np

from tinfit.exchange.origin import relative

# Columns of a Z-up point in Y-up glTF axes: (x, y, z) -> (x, z, -y).
Z_UP_TO_Y_UP = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64)


def to_gltf_axes(v: np.ndarray) -> np.ndarray:
    return v @ Z_UP_TO_Y_UP


def write_glb(tin, f) -> None:
    import trimesh

    o, rel = relative(tin.vertices)
    mesh = trimesh.Trimesh(vertices=to_gltf_axes(rel.astype(np.float64)).astype(np.float32), faces=tin.triangles, process=False)
    scene = trimesh.Scene()
    placement = np.eye(4)
    placement[:3, 3] = to_gltf_axes(o)
    scene.add_geometry(mesh, node_name="tin", geom_name="tin", transform=placement)
    scene.metadata["tinfit_origin"] = [float(v) for v in o]
    f.write(trimesh.exchange.gltf.export_glb(scene))


WRITERS = {".glb": write_glb}
