"""Wavefront OBJ, written directly: coordinates, normals and UVs in shortest round-trip form
(repr), so the file reads back to the very same float64 values.

Vertex k has normal k and texture coordinate k (``f a/a/a``), so readers keep the vertex order.
``vt`` follows the OBJ convention: v = 0 on the image's bottom row. A textured mesh names its
material file (``mtllib STEM.mtl``), which names its image (``map_Kd STEM.png``).

Lines are formatted a block of rows at a time by one ``%`` over a repeated row pattern: ``%r``
of a float is its repr, so the text is that of a per-row f-string, about four times as fast
(measured in ``benchmarks/writers.py``), and a block bounds the memory of the text.
"""

import numpy as np

MATERIAL = "terrain"
ROWS_PER_BLOCK = 1 << 16


def _face_pattern(tin) -> tuple[str, int]:
    """The face row and how many times it repeats each corner's index (vertex/uv/normal)."""
    uv, normals = getattr(tin, "uv", None) is not None, getattr(tin, "normals", None) is not None
    if uv and normals:
        return "f %d/%d/%d %d/%d/%d %d/%d/%d\n", 3
    if uv:
        return "f %d/%d %d/%d %d/%d\n", 2
    if normals:
        return "f %d//%d %d//%d %d//%d\n", 2
    return "f %d %d %d\n", 1


def _write_rows(f, row: str, values: np.ndarray, repeat: int = 1) -> None:
    """Writes ``row`` % (the values of one row, each repeated ``repeat`` times) for every row."""
    for start in range(0, len(values), ROWS_PER_BLOCK):
        block = values[start : start + ROWS_PER_BLOCK]
        if repeat > 1:
            block = np.repeat(block, repeat, axis=1)
        f.write(((row * len(block)) % tuple(block.ravel().tolist())).encode("ascii"))


def write_obj(tin, f, material: str | None = None) -> None:
    """``material``: the file name of the .mtl beside the OBJ, or None."""
    head = [f"# tinfit TIN: {len(tin.vertices)} vertices, {len(tin.triangles)} triangles\n"]
    report = getattr(tin, "report", None)
    if report is not None:
        head.append(f"# tinfit_tol {report.tol!r}\n")
    if material:
        head.append(f"mtllib {material}\n")
    f.write("".join(head).encode("ascii"))
    _write_rows(f, "v %r %r %r\n", np.asarray(tin.vertices, dtype=np.float64))
    if getattr(tin, "uv", None) is not None:
        _write_rows(f, "vt %r %r\n", np.asarray(tin.uv, dtype=np.float64))
    if getattr(tin, "normals", None) is not None:
        _write_rows(f, "vn %r %r %r\n", np.asarray(tin.normals, dtype=np.float64))
    if material:
        f.write(f"usemtl {MATERIAL}\n".encode("ascii"))
    row, repeat = _face_pattern(tin)
    _write_rows(f, row, np.asarray(tin.triangles, dtype=np.int64) + 1, repeat)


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
