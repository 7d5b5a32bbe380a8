"""Reading meshes back (for ``tinfit stats`` and ``tinfit preview``): world coordinates in
float64, whatever format tinfit wrote.

OBJ is parsed here, so its shortest round-trip coordinates come back exactly; PLY, STL and
GLB go through trimesh (``process=False``), with the local origin each records (PLY comment,
STL header, GLB node translation) added back and GLB's Y-up axes turned back to Z-up. STL
stores each triangle's corners apart; equal corners are merged into one vertex.
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass

import numpy as np

from tinfit.errors import TinfitError, TinfitFileError
from tinfit.io.mesh.glb import Z_UP_TO_Y_UP

_ORIGIN = re.compile(r"tinfit_origin (\S+) (\S+) (\S+)")
_TOL = re.compile(r"tinfit_tol (\S+)")
_SLASHES = re.compile(r"/\S*")  # "a/b/c" -> "a": the vertex index of a face corner


@dataclass(frozen=True)
class Mesh:
    vertices: np.ndarray  # (N, 3) float64 world coordinates
    triangles: np.ndarray  # (M, 3) int64
    tol: float | None = None  # the tolerance the file records (tinfit writes it), if any
    z_rounding: float = 0.0  # bound on the file's own rounding of heights (float32 formats)


def read_mesh(path) -> Mesh:
    path = os.fspath(path)
    if not os.path.exists(path):
        raise TinfitFileError(f"{path}: no such file", path)
    if not os.path.isfile(path):  # a FIFO would block the parsers forever: refused before opening
        kind = "a directory" if os.path.isdir(path) else "a FIFO" if stat.S_ISFIFO(os.stat(path).st_mode) else "not a file"
        raise TinfitFileError(f"{path}: is {kind}, not a regular file: meshes are read from files", path)
    suffix = os.path.splitext(path)[1].lower()
    readers = {".obj": _read_obj, ".ply": _read_ply, ".stl": _read_stl, ".glb": _read_glb}
    if suffix not in readers:
        raise TinfitError(f"{path}: unknown mesh format {suffix or '(no suffix)'!r}; expected one of {', '.join(sorted(readers))}")
    try:
        mesh = readers[suffix](path)
    except TinfitError:
        raise
    except Exception as exc:  # trimesh and parsers raise many types on a damaged file
        raise TinfitError(f"{path}: cannot read mesh ({type(exc).__name__}: {' '.join(str(exc).split())})") from None
    if len(mesh.triangles) == 0:
        raise TinfitError(f"{path}: the mesh has no triangles")
    return mesh


def _float32_mesh(vertices, triangles, tol, origin) -> Mesh:
    """A float32 file's mesh: ``vertices`` stored relative to ``origin``, decoded. Each stored
    height is rounded by at most half an ulp, ≤ 2^-24 of its magnitude |Z − origin Z|."""
    z = vertices[:, 2] - origin[2] if len(vertices) else np.zeros(1)
    return Mesh(vertices, triangles, tol, float(np.abs(z).max()) * 2.0**-24)


def _read_obj(path: str) -> Mesh:
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        lines = f.read().splitlines()
    v_lines = [ln[2:] for ln in lines if ln.startswith("v ")]
    f_lines = [_SLASHES.sub("", ln[2:]).split() for ln in lines if ln.startswith("f ")]
    v = np.array(" ".join(v_lines).split(), dtype=np.float64)
    if v.size != 3 * len(v_lines):  # "v x y z w" or colours: take x, y, z line by line
        v = np.array([ln.split()[:3] for ln in v_lines], dtype=np.float64)
    v = v.reshape(-1, 3)
    if all(len(p) == 3 for p in f_lines):
        t = np.array(f_lines, dtype=np.int64).reshape(-1, 3)
    else:  # polygons: fans
        t = np.array([[p[0], p[k], p[k + 1]] for p in f_lines for k in range(1, len(p) - 1)], dtype=np.int64).reshape(-1, 3)
    t = np.where(t > 0, t - 1, len(v) + t)  # OBJ indices are 1-based; negative ones count back
    if len(t) and (t.min() < 0 or t.max() >= len(v)):
        raise TinfitError(f"{path}: a face refers to a vertex that does not exist")
    tol = next((float(m.group(1)) for ln in lines if ln.startswith("#") for m in [_TOL.search(ln)] if m), None)
    return Mesh(v, t, tol)


def _origin(text: str) -> np.ndarray:
    m = _ORIGIN.search(text)
    return np.array([float(g) for g in m.groups()]) if m else np.zeros(3)


def _read_ply(path: str) -> Mesh:
    import trimesh

    with open(path, "rb") as f:
        head = f.read(4096).split(b"end_header")[0].decode("ascii", errors="replace")
    m = trimesh.load(path, process=False, force="mesh")
    tol = _TOL.search(head)
    o = _origin(head)
    return _float32_mesh(np.asarray(m.vertices, dtype=np.float64) + o, np.asarray(m.faces, dtype=np.int64), float(tol.group(1)) if tol else None, o)


def _read_stl(path: str) -> Mesh:
    import trimesh

    with open(path, "rb") as f:
        head = f.read(80).decode("ascii", errors="replace")
    m = trimesh.load(path, process=False, force="mesh")
    corners = np.asarray(m.vertices, dtype=np.float64)[np.asarray(m.faces)].reshape(-1, 3)
    unique, inverse = np.unique(corners, axis=0, return_inverse=True)
    o = _origin(head)
    return _float32_mesh(unique + o, inverse.reshape(-1, 3).astype(np.int64), None, o)


def _read_glb(path: str) -> Mesh:
    import trimesh


    scene = trimesh.load(path, process=False, force="scene")
    m = scene.to_geometry()
    vertices = np.asarray(m.vertices, dtype=np.float64) @ Z_UP_TO_Y_UP.T
    tol = scene.metadata.get("tinfit_tol")
    o = np.asarray(scene.metadata.get("tinfit_origin", (0.0, 0.0, 0.0)), dtype=np.float64)  # the node's translation
    return _float32_mesh(vertices, np.asarray(m.faces, dtype=np.int64), float(tol) if tol is not None else None, o)
