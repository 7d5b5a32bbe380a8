"""Wavefront OBJ, written directly: coordinates, normals and UVs in shortest round-trip form
(spelt as repr spells it), so the file reads back to the very same float64 values.

Vertex k has normal k and texture coordinate k (``f a/a/a``), so readers keep the vertex order.
``vt`` follows the OBJ convention: v = 0 on the image's bottom row. A textured mesh names its
material file (``mtllib STEM.mtl``), which names its image (``map_Kd STEM.png``).

The rows are formatted by the extension on all cores (``_core.obj_float_rows`` and
``obj_face_rows``), a block of rows at a time so that a block bounds the memory of the text:
several times faster than Python's own formatting (``benchmarks/writers.py``).
"""

import numpy as np

from tinfit import _core

MATERIAL = "terrain"
ROWS_PER_BLOCK = 1 << 18


def _corner_pattern(tin) -> str:
    """How a face writes each corner (``#``: its 1-based index): vertex/uv/normal."""
    uv, normals = getattr(tin, "uv", None) is not None, getattr(tin, "normals", None) is not None
    if uv and normals:
        return "#/#/#"
    if uv:
        return "#/#"
    if normals:
        return "#//#"
    return "#"


def _write_floats(f, tag: str, values: np.ndarray) -> None:
    for start in range(0, len(values), ROWS_PER_BLOCK):
        f.write(_core.obj_float_rows(tag, values[start : start + ROWS_PER_BLOCK]))


def write_obj(tin, f, material: str | None = None) -> None:
    """``material``: the file name of the .mtl beside the OBJ, or None."""
    head = [f"# tinfit TIN: {len(tin.vertices)} vertices, {len(tin.triangles)} triangles\n"]
    report = getattr(tin, "report", None)
    if report is not None:
        head.append(f"# tinfit_tol {report.tol!r}\n")
    if material:
        head.append(f"mtllib {material}\n")
    f.write("".join(head).encode("ascii"))
    _write_floats(f, "v", np.asarray(tin.vertices, dtype=np.float64))
    if getattr(tin, "uv", None) is not None:
        _write_floats(f, "vt", np.asarray(tin.uv, dtype=np.float64))
    if getattr(tin, "normals", None) is not None:
        _write_floats(f, "vn", np.asarray(tin.normals, dtype=np.float64))
    if material:
        f.write(f"usemtl {MATERIAL}\n".encode("ascii"))
    corner = _corner_pattern(tin)
    triangles = np.asarray(tin.triangles, dtype=np.uint32)
    for start in range(0, len(triangles), ROWS_PER_BLOCK):
        f.write(_core.obj_face_rows(triangles[start : start + ROWS_PER_BLOCK], corner))


def write_mtl(f, image: str) -> None:
    """A matte material showing ``image`` (a file name beside the .mtl) unlit by specular.

    The image is named alone, without the MTL option ``-clamp on`` that would ask viewers not to
    wrap it: trimesh's and three.js's MTL readers take all of the line after ``map_Kd`` as the
    file name, and would lose the texture. (A GLB carries its CLAMP_TO_EDGE sampler.)"""
    f.write(
        f"# tinfit material\nnewmtl {MATERIAL}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nNs 0\nd 1\nillum 1\nmap_Kd {image}\n".encode("ascii")
    )


WRITERS = {".obj": write_obj}
# What the format stores beside positions and triangles (vertex normals, UVs, a texture image).
CARRIES = {".obj": ("normals", "uv", "texture")}
