"""Binary little-endian PLY, written with numpy record layouts (no mesh library to import):
float32 vertices relative to a local origin, recorded in a ``comment tinfit_origin X Y Z``
header line. Vertex normals are ``nx ny nz``, UVs ``s t`` (float32, v = 0 on the image's
bottom row, as in OBJ). Faces are ``list uchar int vertex_indices``, as most readers expect."""

import numpy as np

from tinfit.io.mesh.origin import origin_text, relative

FACE = np.dtype([("count", "u1"), ("corners", "<i4", (3,))])


def write_ply(tin, f, local_origin=None) -> None:
    """``local_origin``: (X, Y, Z) to store the vertices relative to, else the mesh's own."""
    o, rel = relative(tin.vertices, local_origin)
    columns = [("x", "y", "z", rel)]
    normals = getattr(tin, "normals", None)
    uv = getattr(tin, "uv", None)
    if normals is not None:
        columns.append(("nx", "ny", "nz", normals))
    if uv is not None:
        columns.append(("s", "t", uv))
    names = [n for *group, _ in columns for n in group]
    vertex = np.empty(len(rel), dtype=np.dtype([(n, "<f4") for n in names]))
    for *group, values in columns:
        values = np.asarray(values)
        for k, n in enumerate(group):
            vertex[n] = values[:, k]
    faces = np.empty(len(tin.triangles), dtype=FACE)
    faces["count"] = 3
    faces["corners"] = tin.triangles
    head = ["ply", "format binary_little_endian 1.0", f"comment {origin_text(o)}"]
    report = getattr(tin, "report", None)
    if report is not None:
        head.append(f"comment tinfit_tol {report.tol!r}")
    head.append(f"element vertex {len(vertex)}")
    head.extend(f"property float {n}" for n in names)
    head += [f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header\n"]
    f.write("\n".join(head).encode("ascii"))
    f.write(vertex)  # through the buffer protocol: no copy
    f.write(faces)


WRITERS = {".ply": write_ply}
# What the format stores beside positions and triangles (vertex normals, UVs, a texture image).
CARRIES = {".ply": ("normals", "uv")}
