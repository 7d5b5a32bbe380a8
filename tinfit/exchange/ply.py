"""Binary PLY through trimesh: float32 vertices relative to a local origin, recorded in a
``comment tinfit_origin X Y Z`` header line. Vertex normals are ``nx ny nz``, UVs ``s t``
(float32, v = 0 on the image's bottom row, as in OBJ)."""

import numpy as np

from tinfit.exchange.origin import origin_text, relative


def write_ply(tin, f, local_origin=None) -> None:
    """``local_origin``: (X, Y, Z) to store the vertices relative to, else the mesh's own."""
    import trimesh

    o, rel = relative(tin.vertices, local_origin)
    mesh = trimesh.Trimesh(vertices=rel, faces=tin.triangles, process=False)
    normals = getattr(tin, "normals", None)
    uv = getattr(tin, "uv", None)
    if normals is not None:
        mesh.vertex_normals = np.asarray(normals, dtype=np.float64)
    if uv is not None:
        mesh.vertex_attributes["s"] = np.asarray(uv[:, 0], dtype=np.float32)
        mesh.vertex_attributes["t"] = np.asarray(uv[:, 1], dtype=np.float32)
    data = trimesh.exchange.ply.export_ply(mesh, encoding="binary", vertex_normal=normals is not None)
    comments = f"comment {origin_text(o)}\n"
    report = getattr(tin, "report", None)
    if report is not None:
        comments += f"comment tinfit_tol {report.tol!r}\n"
    head, sep, rest = data.partition(b"\n")  # "ply" line first; comments may follow it
    f.write(head + sep + comments.encode("ascii") + rest)


WRITERS = {".ply": write_ply}
