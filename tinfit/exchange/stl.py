"""Binary STL through trimesh: float32 vertices relative to a local origin, which the
80-byte header records (STL has nowhere else to put it)."""

from tinfit.exchange.origin import origin_text, relative


def write_stl(tin, f, local_origin=None) -> None:
    """``local_origin``: (X, Y, Z) to store the vertices relative to, else the mesh's own."""
    import trimesh

    o, rel = relative(tin.vertices, local_origin)
    mesh = trimesh.Trimesh(vertices=rel, faces=tin.triangles, process=False)
    data = trimesh.exchange.stl.export_stl(mesh)
    header = origin_text(o).encode("ascii")[:80].ljust(80, b" ")
    f.write(header + data[80:])


WRITERS = {".stl": write_stl}
