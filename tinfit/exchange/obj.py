"""Wavefront OBJ, written directly: coordinates in shortest round-trip form (repr), so the
file reads back to the very same float64 vertices."""

import numpy as np


def write_obj(tin, f) -> None:
    out = [f"# tinfit TIN: {len(tin.vertices)} vertices, {len(tin.triangles)} triangles\n"]
    out.extend(f"v {x!r} {y!r} {z!r}\n" for x, y, z in tin.vertices.tolist())
    faces = np.asarray(tin.triangles, dtype=np.int64) + 1
    out.extend(f"f {a} {b} {c}\n" for a, b, c in faces.tolist())
    f.write("".join(out).encode("ascii"))


WRITERS = {".obj": write_obj}
