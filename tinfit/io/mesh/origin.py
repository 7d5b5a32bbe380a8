"""The local origin of float32 formats: coordinates are stored relative to it so that no
precision is lost to large world coordinates (UTM metres, say), and it is recorded in the file.

One mesh gets its own origin (the centre of its bounding box: the best precision). The tiles
of one run share one (``grid_origin``): a seam vertex has the same float64 position in both
tiles, so with the same origin it is stored as the same float32 and decodes to the same point —
a per-tile origin would round it differently on each side of the seam."""

import math
import os

import numpy as np

from tinfit.errors import TinfitError
from tinfit.io.window import Window

FLOAT32_SUFFIXES = (".ply", ".stl", ".glb")


def local_origin(vertices: np.ndarray) -> np.ndarray:
    """The centre of the vertices' bounding box, in float64."""
    return (vertices.min(axis=0) + vertices.max(axis=0)) / 2.0


def grid_origin(transform, samples: Window) -> tuple[float, float, float]:
    """The origin shared by the tiles of one run: the middle sample of the run's samples — the
    window ``samples`` of the grid whose top-left sample ``transform`` places — at height 0
    (of an even count, the one before the middle). Halfway across, the stored offsets are at
    most half the run's extent; height 0 because no run knows its height range before every
    tile is fitted."""
    from dataclasses import replace

    whole = replace(transform, row0=0, col0=0)
    middle_row, middle_col = (samples.row0 + samples.row1 - 1) // 2, (samples.col0 + samples.col1 - 1) // 2
    return (float(whole.x(middle_col)), float(whole.y(middle_row)), 0.0)


def checked_origin(origin) -> np.ndarray | None:
    """``origin`` as three finite float64 (X, Y, Z), or None (the mesh's own)."""
    if origin is None:
        return None
    try:
        o = [float(v) for v in origin]
    except (TypeError, ValueError):
        raise TinfitError(f"local_origin: expected X Y Z, got {origin!r}") from None
    if len(o) != 3 or not all(math.isfinite(v) for v in o):
        raise TinfitError(f"local_origin: expected three finite numbers X Y Z, got {origin!r}")
    return np.array(o, dtype=np.float64)


def relative(vertices: np.ndarray, origin=None) -> tuple[np.ndarray, np.ndarray]:
    """(origin, float32 vertices − origin): the given origin, else the vertices' own."""
    o = local_origin(vertices) if origin is None else checked_origin(origin)
    return o, (vertices - o).astype(np.float32)


def origin_text(o: np.ndarray) -> str:
    return "tinfit_origin {!r} {!r} {!r}".format(*(float(v) for v in o))


def check_storable(vertices: np.ndarray, path: str, origin=None) -> None:
    """Refuses a float32 format (PLY, STL, GLB) for a mesh whose coordinates, relative to the
    local origin they are stored from (``origin``, else the mesh's own), overflow float32 (OBJ
    stores float64 text)."""
    if os.path.splitext(path)[1].lower() not in FLOAT32_SUFFIXES or len(vertices) == 0:
        return
    o = local_origin(vertices) if origin is None else np.asarray(origin, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        reach = float(np.max(np.abs(vertices - o)))
    if not reach < float(np.finfo(np.float32).max):
        raise TinfitError(
            f"{path}: coordinates reach {reach:.3g} from their local_origin, beyond float32 (PLY, STL, GLB); "
            "write .obj, or check pixel_size, origin and z_scale"
        )
