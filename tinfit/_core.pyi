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

def fit_blocks(
    height: int, width: int, *, lock_border: bool = False, max_vertices: int | None = None, max_triangles: int | None = None, optimize: str = "none"
) -> int:
    """How many blocks a fit of a height × width raster with these options is cut into (1: one
    refinement loop; a fit with a locked border or a budget always uses one)."""

def obj_float_rows(tag: str, values: npt.NDArray[np.float64]) -> bytes:
    """``tag v0 v1 …`` lines of an (N, K) float64 array, shortest round-trip floats."""

def obj_face_rows(triangles: npt.NDArray[np.uint32], corner: str) -> bytes:
    """``f …`` lines of (M, 3) 0-based triangles, each corner ``corner`` with ``#`` → its 1-based index."""

def scan_kernel(kernel: str | None = None) -> str:
    """The scan kernel of every fit in the process ("scalar" or "avx2"); sets it when given
    ("auto": the fastest this CPU has). TINs are identical whichever runs."""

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
    transform: tuple[float, float, float, float, float, float] | None = None,  # (x0, y0, dx, dy, col0, row0)
    z_scale: float = 1.0,
) -> dict[str, Any]:
    """Greedy TIN refinement: points (N, 2) uint32 (column, row), vertices (N, 3) float64 (world
    X, Y by ``transform`` with Transform.to_world_in_place's operations, or column and row without
    one; height × z_scale), triangles (M, 3) uint32 CCW with Y northwards, constrained (C, 2)
    uint32, and the report dict."""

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

# Section 4.4's features (crates/tinfit-py/src/landforms.rs, tinfit_core::landforms). Rasters
# are (H, W); forests and index lists flat int64 (r·W + c); polylines come as (vertices (N, 2)
# int64 end to end, offsets (L + 1,) int64). tinfit.landforms wraps these.

Lines = tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]

def landform_trees(
    f: npt.NDArray[np.float64],  # (H, W)
    valid: npt.NDArray[np.bool_],  # (H, W)
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The steepest-ascent and steepest-descent forests: each sample's parent (H·W,)."""

def landform_roots(parent: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """The root of each sample of a forest (a cycle is a TinfitError)."""

def landform_depths(parent: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Steps from each sample of a forest to its root."""

def landform_accumulation(parent: npt.NDArray[np.int64], valid: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
    """Valid samples whose path passes through each sample, as float64 counts."""

def landform_summits(
    f: npt.NDArray[np.float64],  # (H, W)
    valid: npt.NDArray[np.bool_],  # (H, W)
    parent: npt.NDArray[np.int64],  # (H·W,)
    root: npt.NDArray[np.int64],  # (H·W,)
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """(valid roots (K,), their prominence (K,), merges (M, 3): lower root, its side, the other side)."""

def landform_breach(
    parent: npt.NDArray[np.int64],
    roots: npt.NDArray[np.int64],
    prominence: npt.NDArray[np.float64],
    merges: npt.NDArray[np.int64],  # (M, 3)
    threshold: float,
) -> npt.NDArray[np.int64]:
    """The forest with every root of prominence below threshold rerouted over its key saddle."""

def landform_interior(valid: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """Valid samples whose 8 neighbours are valid (H·W,)."""

def landform_select(
    z: npt.NDArray[np.float64],  # (H, W)
    valid: npt.NDArray[np.bool_],  # (H, W)
    root: npt.NDArray[np.int64],  # (H·W,)
    roots: npt.NDArray[np.int64],  # (K,)
    prominence: npt.NDArray[np.float64],  # (K,)
    *,
    min_prominence: float,
    separation: float,
    snap: int,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Peaks: ((P, 2) (column, row), heights (P,), prominence (P,)), most prominent first."""

def landform_network(
    parent: npt.NDArray[np.int64],
    eligible: npt.NDArray[np.bool_],  # (H, W)
    ridge: npt.NDArray[np.float64],  # (H, W)
    acc: npt.NDArray[np.float64],
    threshold: float,
    min_accumulation: float,
) -> npt.NDArray[np.int64]:
    """Children whose edge to their parent is a ridge edge, ascending."""

def landform_polylines(
    parent: npt.NDArray[np.int64],
    child: npt.NDArray[np.int64],
    height: npt.NDArray[np.float64],  # (H, W)
    eligible: npt.NDArray[np.bool_],  # (H, W)
    *,
    min_length: float,
    segment_tol: float,
) -> Lines:
    """The simplified (column, row) polylines of the ridge edges."""

def landform_fill_holes(mask: npt.NDArray[np.bool_], max_area: float) -> npt.NDArray[np.bool_]:
    """The (H, W) mask with its holes of at most max_area samples filled (H·W,)."""

def landform_thin(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """The (H, W) mask thinned to one-sample-wide curves (H·W,)."""

def landform_drop_small(skel: npt.NDArray[np.bool_], min_samples: int) -> npt.NDArray[np.bool_]:
    """The (H, W) skeleton without its 8-connected pieces of fewer than min_samples samples (H·W,)."""

def landform_trace(
    skel: npt.NDArray[np.bool_],  # (H, W)
    breaks: npt.NDArray[np.int64],
    rank: npt.NDArray[np.float64] | None = None,  # (H, W)
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The chains of a skeleton: (flat indices end to end, offsets)."""

def landform_prune(
    chains: npt.NDArray[np.int64],
    offsets: npt.NDArray[np.int64],
    width: int,
    min_length: float,
    keep_ends: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Chains pruned of spurs and short pieces: (flat indices end to end, offsets)."""

def landform_douglas_peucker(
    xy: npt.NDArray[np.float64],  # (N, 2)
    starts: npt.NDArray[np.int64],  # (L + 1,)
    tol: float,
) -> npt.NDArray[np.bool_]:
    """Mask (N,) of the vertices Douglas–Peucker keeps within tol."""

def landform_extract(
    f: npt.NDArray[np.float64],  # (H, W)
    z: npt.NDArray[np.float64],  # (H, W)
    valid: npt.NDArray[np.bool_],  # (H, W)
    *,
    prominence: float,
    separation: float,
    snap: int,
    ridge: npt.NDArray[np.float64] | None = None,  # (H, W)
    eligible: npt.NDArray[np.bool_] | None = None,  # (H, W)
    threshold: float = 0.0,
    min_accumulation: float = 0.0,
    min_length: float = 0.0,
    segment_tol: float = 0.0,
) -> dict[str, Any]:
    """Peaks, pits (P, 2), their heights and prominences, ridges and valleys (Lines) of f and −f."""

def landform_noise(z: npt.NDArray[np.float64], valid: npt.NDArray[np.bool_]) -> float:
    """Immerkær's white-noise σ of the (H, W) heights over the valid 3×3 windows."""

def landform_mean_slope(f: npt.NDArray[np.float64], valid: npt.NDArray[np.bool_]) -> float:
    """Mean |∇f| over the samples whose 8 neighbours are valid."""

def landform_quantize(f: npt.NDArray[np.float64], quantum: float) -> None:
    """f = np.round(f / quantum) * quantum, in place ((H, W), C-contiguous)."""

def landform_gaussian(
    x: npt.NDArray[np.float64],  # (H + 2r, W + 2r), or (H, W) with pad
    weights: npt.NDArray[np.float64],  # (2r + 1,)
    *,
    pad: bool = False,
    subtract_from: npt.NDArray[np.float64] | None = None,  # (H, W)
) -> npt.NDArray[np.float64]:
    """scipy.ndimage.gaussian_filter of the padded array for scipy's kernel, cropped: (H, W).
    pad: x is the raster itself, padded here as np.pad(x, r, "reflect", reflect_type="odd");
    subtract_from: the result is subtract_from − filtered."""

def section44(
    extrema: npt.NDArray[np.int64],  # (P, 2)
    vertices: npt.NDArray[np.int64],  # (N, 2)
    offsets: npt.NDArray[np.int64],  # (L + 1,)
    kinds: npt.NDArray[np.uint8],  # (L,) 0 ridge, 1 valley
) -> dict[str, Any]:
    """Section 4.4's seeds (S, 2), segments (K, 2), dropped and projections."""
