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
    # The normal of what readers will see, in float64, component by component: the values of
    # np.cross and np.linalg.norm, without their (M, 3) temporaries.
    corners = facets["corners"]
    x, y, z = (corners[:, :, i].astype(np.float64) for i in range(3))
    ux, uy, uz = x[:, 1] - x[:, 0], y[:, 1] - y[:, 0], z[:, 1] - z[:, 0]  # corner 0 → 1
    wx, wy, wz = x[:, 2] - x[:, 0], y[:, 2] - y[:, 0], z[:, 2] - z[:, 0]  # corner 0 → 2
    cross = (uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx)
    length = np.sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2])
    for i, c in enumerate(cross):
        facets["normal"][:, i] = np.divide(c, length, out=np.zeros_like(c), where=length > 0)
    f.write(origin_text(o).encode("ascii")[:80].ljust(80, b" "))
    f.write(np.uint32(len(facets)).astype("<u4").tobytes())
    f.write(facets)  # through the buffer protocol: no copy


WRITERS = {".stl": write_stl}
# What the format stores beside positions and triangles (vertex normals, UVs, a texture image).
CARRIES = {".stl": ()}
