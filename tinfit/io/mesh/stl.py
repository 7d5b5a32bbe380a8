"""Binary STL, written with a numpy record layout (no mesh library to import): float32
vertices relative to a local origin, which the 80-byte header records (STL has nowhere else to
put it). Each facet's normal is the unit normal of its stored corners (zero for a zero-area one)."""

import numpy as np

from tinfit.io.mesh.origin import origin_text, relative

FACET = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attributes", "<u2")])


def write_stl(tin, f, local_origin=None) -> None:
    """``local_origin``: (X, Y, Z) to store the vertices relative to, else the mesh's own."""
    o, rel = relative(tin.vertices, local_origin)
    facets = np.zeros(len(tin.triangles), dtype=FACET)
    facets["corners"] = rel[tin.triangles]
    corners = facets["corners"]  # the normal of what readers will see, in float64
    first = corners[:, 0].astype(np.float64)
    cross = np.cross(corners[:, 1] - first, corners[:, 2] - first)
    length = np.linalg.norm(cross, axis=1, keepdims=True)
    facets["normal"] = np.divide(cross, length, out=np.zeros_like(cross), where=length > 0)
    f.write(origin_text(o).encode("ascii")[:80].ljust(80, b" "))
    f.write(np.uint32(len(facets)).astype("<u4").tobytes())
    f.write(facets)  # through the buffer protocol: no copy


WRITERS = {".stl": write_stl}
# What the format stores beside positions and triangles (vertex normals, UVs, a texture image).
CARRIES = {".stl": ()}
