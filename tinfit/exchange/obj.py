"""Wavefront OBJ, written directly: coordinates, normals and UVs in shortest round-trip form
(repr), so the file reads back to the very same float64 values.

Vertex k has normal k and texture coordinate k (``f a/a/a``), so readers keep the vertex order.
``vt`` follows the OBJ convention: v = 0 on the image's bottom row. A textured mesh names its
material file (``mtllib STEM.mtl``), which names its image (``map_Kd STEM.png``).
"""

import numpy as np

MATERIAL = "terrain"


def _face_format(tin) -> str:
    uv, normals = getattr(tin, "uv", None) is not None, getattr(tin, "normals", None) is not None
    if uv and normals:
        return "f {0}/{0}/{0} {1}/{1}/{1} {2}/{2}/{2}\n"
    if uv:
        return "f {0}/{0} {1}/{1} {2}/{2}\n"
    if normals:
        return "f {0}//{0} {1}//{1} {2}//{2}\n"
    return "f {0} {1} {2}\n"


def write_obj(tin, f, material: str | None = None) -> None:
    """``material``: the file name of the .mtl beside the OBJ, or None."""
    out = [f"# tinfit TIN: {len(tin.vertices)} vertices, {len(tin.triangles)} triangles\n"]
    report = getattr(tin, "report", None)
    if report is not None:
        out.append(f"# tinfit_tol {report.tol!r}\n")
    if material:
        out.append(f"mtllib {material}\n")
    out.extend(f"v {x!r} {y!r} {z!r}\n" for x, y, z in tin.vertices.tolist())
    if getattr(tin, "uv", None) is not None:
        out.extend(f"vt {u!r} {v!r}\n" for u, v in np.asarray(tin.uv, dtype=np.float64).tolist())
    if getattr(tin, "normals", None) is not None:
        out.extend(f"vn {x!r} {y!r} {z!r}\n" for x, y, z in np.asarray(tin.normals, dtype=np.float64).tolist())
    if material:
        out.append(f"usemtl {MATERIAL}\n")
    faces = np.asarray(tin.triangles, dtype=np.int64) + 1
    line = _face_format(tin)
    out.extend(line.format(a, b, c) for a, b, c in faces.tolist())
    f.write("".join(out).encode("ascii"))


def write_mtl(f, image: str) -> None:
    """A matte material showing ``image`` (a file name beside the .mtl) unlit by specular.

    The image is named alone, without the MTL option ``-clamp on`` that would ask viewers not to
    wrap it: trimesh's and three.js's MTL readers take all of the line after ``map_Kd`` as the
    file name, and would lose the texture. (A GLB carries its CLAMP_TO_EDGE sampler.)"""
    f.write(
        f"# tinfit material\nnewmtl {MATERIAL}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nNs 0\nd 1\nillum 1\nmap_Kd {image}\n".encode("ascii")
    )


WRITERS = {".obj": write_obj}
