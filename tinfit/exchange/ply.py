"""Binary PLY through trimesh: float32 vertices relative to a local origin, recorded in a
``comment tinfit_origin X Y Z`` header line."""

from tinfit.exchange.origin import origin_text, relative


def write_ply(tin, f) -> None:
    import trimesh

    o, rel = relative(tin.vertices)
    mesh = trimesh.Trimesh(vertices=rel, faces=tin.triangles, process=False)
    data = trimesh.exchange.ply.export_ply(mesh, encoding="binary")
    head, sep, rest = data.partition(b"\n")  # "ply" line first; comments may follow it
    f.write(head + sep + f"comment {origin_text(o)}\n".encode("ascii") + rest)


WRITERS = {".ply": write_ply}
