"""Mesh writers, one module per format, merged into one registry keyed by file suffix.

Every writer takes a ``Tin`` and a binary file object; the float32 ones (PLY, STL, GLB) also
a ``local_origin`` to store the positions relative to (``tinfit.io.mesh.origin``). ``export``
picks the writer by suffix and writes atomically (temporary file, then rename), so a failed run
leaves nothing behind. A textured OBJ is a set — STEM.obj, STEM.mtl, STEM.png — written and renamed together.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Protocol

import numpy as np

from tinfit.errors import TinfitError
from tinfit.io.atomic import atomic_write, atomic_write_all
from tinfit.io.mesh import glb, obj, ply, stl
from tinfit.io.mesh.origin import FLOAT32_SUFFIXES, checked_origin


class MeshLike(Protocol):
    """What a writer needs of a mesh (a ``tinfit.Tin``): (N, 3) vertices and (M, 3) triangles;
    ``normals``, ``uv`` and ``report`` are written when the mesh has them."""
    @property
    def vertices(self) -> np.ndarray: ...
    @property
    def triangles(self) -> np.ndarray: ...


class Image(Protocol):
    """What a writer needs of a texture (a ``tinfit.display.texture.Texture``): PNG bytes."""
    @property
    def png(self) -> bytes: ...
    def image(self) -> Any: ...


WRITERS = {**obj.WRITERS, **ply.WRITERS, **stl.WRITERS, **glb.WRITERS}
CARRIES = {**obj.CARRIES, **ply.CARRIES, **stl.CARRIES, **glb.CARRIES}
ATTRIBUTES = ("normals", "uv", "texture")


def check_carries(suffix: str, wanted: Iterable[str], what: str) -> None:
    """Refuses a format that cannot store what is asked for (``wanted``: some of ``normals``,
    ``uv``, ``texture``), in one line naming ``what`` (the file, or the format option) —
    refused, not dropped."""
    carries = CARRIES.get(suffix.lower(), ATTRIBUTES)
    missing = [k for k in wanted if k not in carries]
    if not missing:
        return
    fmt = suffix.lstrip(".").upper()
    if "texture" not in missing:  # (a texture implies UVs: name what was asked for)
        raise TinfitError(f"{what}: {fmt} stores positions and triangles only ({missing[0]} needs .obj, .ply or .glb)")
    raise TinfitError(f"{what}: texture needs .obj or .glb ({fmt} has no material to hold an image)")


def writer_for(path: str | os.PathLike[str]) -> Callable[..., None]:
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    try:
        return WRITERS[suffix]
    except KeyError:
        known = ", ".join(sorted(WRITERS))
        raise TinfitError(f"{path}: unknown output format {suffix or '(no suffix)'!r}; expected one of {known}") from None


def export(tin: MeshLike, path: str | os.PathLike[str], *, texture: Image | None = None, local_origin: Sequence[float] | None = None) -> list[str]:
    """Writes ``tin`` (with the normals and UVs it carries) and, if given, its ``texture``
    (a ``tinfit.display.texture.Texture``: PNG bytes and their size): beside an OBJ as STEM.mtl + STEM.png, inside a GLB.
    ``local_origin``: the (X, Y, Z) a PLY, STL or GLB stores positions relative to and records —
    one for all the tiles of a run, so that their seams decode identically; by default the
    mesh's own centre. OBJ stores exact coordinates and needs none.
    Returns the paths written, the mesh first."""
    path = os.fspath(path)
    write = writer_for(path)
    suffix = os.path.splitext(path)[1].lower()
    carried = {"normals": getattr(tin, "normals", None) is not None, "uv": getattr(tin, "uv", None) is not None, "texture": texture is not None}
    check_carries(suffix, [k for k in ATTRIBUTES if carried[k]], path)
    if texture is not None and getattr(tin, "uv", None) is None:
        raise TinfitError(f"{path}: a texture needs UVs (Tin.with_uv)")
    local_origin = checked_origin(local_origin)
    placed = {"local_origin": local_origin} if suffix in FLOAT32_SUFFIXES else {}
    if texture is None:
        with atomic_write(path, "wb") as f:
            write(tin, f, **placed)
        return [path]
    if suffix == ".glb":
        with atomic_write(path, "wb") as f:
            write(tin, f, texture=texture, **placed)
        return [path]
    # An OBJ (check_output refused the formats that hold no image).
    stem = os.path.splitext(path)[0]
    paths = [path, stem + ".mtl", stem + ".png"]
    with atomic_write_all(paths, "wb") as (f_obj, f_mtl, f_png):
        write(tin, f_obj, material=os.path.basename(paths[1]))
        obj.write_mtl(f_mtl, os.path.basename(paths[2]))
        f_png.write(texture.png)
    return paths
