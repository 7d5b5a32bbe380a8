# Stubs of the Rust extension (crates/tinfit-py/src/lib.rs): bindings only — numpy in and out,
# the GIL released around long calls, errors mapped to TinfitError. Arrays are C-contiguous;
# shapes are in the comments. tests/test_typing.py checks that these names are the module's.

from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str
BORDER_BAND: int

class TinfitError(ValueError):
    """Base class of every tinfit error."""

class InternalError(TinfitError):
    """A bug in tinfit: please report it."""

class FitProgress:
    """Live progress of a running fit, readable from another Python thread."""

    def __init__(self) -> None: ...
    def read(self) -> tuple[int, float]:
        """(vertices inserted so far, never decreasing; current worst error, NaN before the first report)."""
    def stage(self) -> tuple[str, int]:
        """("greedy", "optimize" or "measure": the furthest stage any of the fit's loops has
        reached; removals the optimizer has kept so far)."""
    def cancel(self) -> None:
        """Asks the running fit to stop: it raises KeyboardInterrupt within one refinement step."""

def build_profile() -> str:
    """The build profile, "release" or "debug" (a debug extension is many times slower)."""

def fit_blocks(height: int, width: int) -> int:
    """How many blocks a fit of a height × width raster is cut into (1: one refinement loop; a
    fit with a locked border or a budget always uses one)."""

def obj_float_rows(tag: str, values: npt.NDArray[np.float64]) -> bytes:
    """``tag v0 v1 …`` lines of an (N, K) float64 array, shortest round-trip floats."""

def obj_face_rows(triangles: npt.NDArray[np.uint32], corner: str) -> bytes:
    """``f …`` lines of (M, 3) 0-based triangles, each corner ``corner`` with ``#`` → its 1-based index."""

def delaunay(
    points: npt.NDArray[np.float64],  # (N, 2)
    *,
    method: str,  # "tribuild" or "divide-conquer"
    rectangle: tuple[float, float, float, float] | None = None,
    strict: bool = False,
    points_per_bin: float | None = None,
) -> dict[str, Any]:
    """Exact Delaunay triangulation: triangles (M, 3) int32, neighbors (M, 3), duplicates,
    star_offsets, star_triangles, on_hull, integer_kernel."""

def refine_grid(
    heights: npt.NDArray[np.float32] | npt.NDArray[np.float64],  # (H, W)
    *,
    tol: float,
    valid: npt.NDArray[np.uint8] | None = None,  # (H, W), 0 = nodata
    max_vertices: int | None = None,
    max_triangles: int | None = None,
    lock_border: bool = False,
    seeds: npt.NDArray[np.uint32] | None = None,  # (S, 2) (column, row)
    segments: npt.NDArray[np.uint32] | None = None,  # (K, 2) indices into seeds
    strict: bool = False,
    progress: FitProgress | None = None,
    threads: int | None = None,
    optimize: str = "none",  # "none", "remove" or "relocate"
) -> dict[str, Any]:
    """Greedy TIN refinement: points (N, 2) uint32 (column, row), triangles (M, 3) uint32 CCW
    with Y northwards, constrained (C, 2) uint32, and the report dict."""

def sample_tin(
    xy: npt.NDArray[np.float64],  # (N, 2)
    z: npt.NDArray[np.float64],  # (N,)
    triangles: npt.NDArray[np.uint32],  # (M, 3), CCW
    queries: npt.NDArray[np.float64],  # (Q, 2)
) -> npt.NDArray[np.float64]:
    """Heights of a TIN at the query points (Q,); NaN outside."""

def simplify_profile(
    z: npt.NDArray[np.float64],  # (N,)
    valid: npt.NDArray[np.uint8],  # (N,)
    tol: float,
) -> npt.NDArray[np.int64]:
    """Indices of the samples of a 1-D border profile to keep as vertices (both ends always)."""

def band_border(
    band: npt.NDArray[np.float64],  # (R, N)
    valid: npt.NDArray[np.uint8],  # (R, N)
    mid: int,
    tol: float,
) -> npt.NDArray[np.int64]:
    """Indices of the samples of row ``mid`` of a band around a tile border to keep as vertices."""
