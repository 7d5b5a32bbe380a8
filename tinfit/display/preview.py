"""A picture of a fitted mesh over its DEM (``tinfit preview``).

Three panels, drawn with matplotlib's Agg canvas (no pyplot, no display needed):

1. the DEM's hillshade (``tinfit.display.texture.hillshade``) with the mesh's triangle edges over it;
2. the error map |z − TIN| per sample, in the heights' units, with the tolerance marked on the
   colour bar and every sample over it painted red; samples the mesh does not cover are grey;
3. the histogram of the triangles' angles beside Miles' Poisson–Delaunay density.

The part of the DEM under the mesh is read by window, so a tile is previewed against the whole
raster it came from. TIN heights come from ``Tin.sample`` (the core's point location). The
signed residuals z − TIN can also be written as a georeferenced EXR (``write_residuals``).
"""

from __future__ import annotations

import io
import math
import os

import numpy as np

from tinfit.display.stats import mesh_stats, miles_density
from tinfit.display.texture import hillshade, pad_halo
from tinfit.errors import TinfitError
from tinfit.fitting.tin import Tin
from tinfit.io.atomic import atomic_write
from tinfit.io.exr import write_exr
from tinfit.io.mesh.read import read_mesh
from tinfit.io.nodata import fill_nodata, valid_mask
from tinfit.io.raster import Raster, read
from tinfit.io.transform import Transform
from tinfit.io.window import Window

FIGSIZE = (18.0, 6.0)  # inches
DPI = 100  # so the PNG is 1800×600 pixels
MAX_EDGES = 600_000  # more would be a solid smear at this size anyway


def _matplotlib():
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise TinfitError('tinfit preview needs matplotlib: pip install "tinfit[preview]" (or matplotlib)') from None
    return Figure, FigureCanvasAgg


def dem_window(vertices: np.ndarray, transform, full_shape, mesh_name: str, dem_name: str) -> Window:
    """The window of DEM samples under the mesh's bounding box (at least 2×2 of them)."""
    H, W = full_shape
    lo, hi = vertices[:, :2].min(axis=0), vertices[:, :2].max(axis=0)
    c = transform.column([lo[0], hi[0]])
    r = transform.row([hi[1], lo[1]])
    slack = 1e-6 * max(H, W)
    if c[0] < -slack or r[0] < -slack or c[1] > W - 1 + slack or r[1] > H - 1 + slack:
        raise TinfitError(
            f"{mesh_name}: the mesh (x {lo[0]:.6g}..{hi[0]:.6g}, y {lo[1]:.6g}..{hi[1]:.6g}) does not lie over {dem_name}; "
            "give the pixel_size, origin and z_scale the mesh was fitted with"
        )
    # The first and the last sample under the box on each axis; two at least, inside the raster.
    first_col, last_col = min(max(math.floor(c[0] + slack), 0), W - 2), min(math.ceil(c[1] - slack), W - 1)
    first_row, last_row = min(max(math.floor(r[0] + slack), 0), H - 2), min(math.ceil(r[1] - slack), H - 1)
    return Window(first_row, max(last_row, first_row + 1) + 1, first_col, max(last_col, first_col + 1) + 1)


def error_map(vertices, triangles, z, valid, transform, z_scale: float) -> np.ndarray:
    """|z − TIN/z_scale| at every sample of ``z`` (the window ``transform`` places); NaN where
    the sample is nodata or the mesh does not cover it (``residuals``, unsigned)."""
    return np.abs(residuals(vertices, triangles, z, valid, transform, z_scale))


def residuals(vertices, triangles, z, valid, transform, z_scale: float) -> np.ndarray:
    """z − TIN/z_scale at every sample of ``z`` (the window ``transform`` places), in the
    heights' units: positive where the terrain lies above the mesh; NaN where the sample is
    nodata or the mesh does not cover it.

    The TIN is evaluated in sample coordinates (vertices within 1e-6 of a sample snapped to
    it, which undoes a float32 file's rounding of x and y), so the only rounding left is that
    of the float64 interpolation itself (``EVAL_ROUNDING``) and of the stored heights."""
    h, w = z.shape
    v = np.asarray(vertices, dtype=np.float64)
    cr = np.column_stack([transform.column(v[:, 0]), transform.row(v[:, 1])])
    snapped = np.rint(cr)
    cr = np.where(np.abs(cr - snapped) < 1e-6, snapped, cr)
    # (column, −row) keeps the triangles counter-clockwise, as they are in world coordinates.
    plane = np.column_stack([cr[:, 0], -cr[:, 1], v[:, 2] / z_scale])
    tin = Tin(plane, np.asarray(triangles, dtype=np.uint32), None, None, None)
    cols, rows = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    res = np.asarray(z, dtype=np.float64) - tin.sample(cols, -rows)
    res[~valid] = np.nan
    return res


def write_residuals(tin: Tin, raster: Raster, path: str | os.PathLike[str]) -> str:
    """Writes the residual raster of a fit, z − TIN at every sample of ``raster`` (the raster,
    or window, ``tin`` was fitted to; NaN over nodata), as a float32 EXR georeferenced as the
    TIN is (``tinfit.io.exr``'s attributes): ``tinfit.read`` or a GIS places it under the mesh.
    Atomic. Returns the path."""
    z = np.asarray(raster.z)
    tf = tin.transform
    h, w = z.shape
    v = np.asarray(tin.vertices, dtype=np.float64)
    c, r = tf.column(v[:, 0]), tf.row(v[:, 1])
    if len(v) == 0 or c.min() < -1e-6 or r.min() < -1e-6 or c.max() > w - 1 + 1e-6 or r.max() > h - 1 + 1e-6:
        raise TinfitError(f"{os.fspath(path)}: the TIN does not cover the {h}×{w} raster given: pass the raster (or window) it was fitted to")
    res = residuals(tin.vertices, tin.triangles, z, raster.valid, tf, tin.z_scale)
    return write_exr(path, res.astype(np.float32), transform=tf)


EVAL_ROUNDING = 1e-12  # relative to the largest height: float64 interpolation is well within it


def render(mesh, z, valid, transform, *, z_scale: float, tol: float, title: str) -> bytes:
    """The preview as PNG bytes. ``z``, ``valid``: the DEM window under the mesh, which
    ``transform`` places."""
    Figure, FigureCanvas = _matplotlib()
    from matplotlib.colors import ListedColormap


    err = error_map(mesh.vertices, mesh.triangles, z, valid, transform, z_scale)
    covered = np.isfinite(err)
    n_valid, n_covered = int(valid.sum()), int(covered.sum())
    e = err[covered]
    max_err = float(e.max()) if e.size else float("nan")
    rms = float(np.sqrt(np.mean(e**2))) if e.size else float("nan")
    # Over tol beyond rounding: the evaluation's, and a float32 file's storage of heights.
    zmax = float(np.nanmax(np.abs(np.where(valid, z, np.nan)))) if valid.any() else 0.0
    margin = EVAL_ROUNDING * max(zmax, tol) + mesh.z_rounding / abs(z_scale)
    over = covered & (err > tol + margin)
    n_over = int(over.sum())

    h, w = z.shape
    dx, dy = transform.dx, transform.dy
    left, top = float(transform.x(0)), float(transform.y(0))
    extent = (left - dx / 2, left + (w - 0.5) * dx, top - (h - 0.5) * dy, top + dy / 2)
    fig = Figure(figsize=FIGSIZE, dpi=DPI, layout="constrained")
    FigureCanvas(fig)
    ax_dem, ax_err, ax_ang = fig.subplots(1, 3, width_ratios=[1.0, 1.18, 0.9])

    heights = fill_nodata(np.asarray(z, dtype=np.float64), valid)
    shade = hillshade(pad_halo(heights), dx=dx, dy=dy, z_scale=z_scale)
    gray = _colormap("gray").with_extremes(bad="#d0d0d0")  # nodata: flat grey, not the fill's streaks
    ax_dem.imshow(np.where(valid, shade, np.nan), cmap=gray, vmin=0, vmax=255, extent=extent, interpolation="nearest")
    t = np.asarray(mesh.triangles, dtype=np.int64)
    edges = np.unique(np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1), axis=0)
    if len(edges) <= MAX_EDGES:
        # Thin, translucent lines where triangles are a few pixels across, bolder when large.
        pixels_per_sample = 0.3 * FIGSIZE[0] * DPI / max(w, h)
        mean_edge_px = math.sqrt(2.0 * w * h / max(len(t), 1)) * pixels_per_sample
        width = float(np.clip(mean_edge_px / 14.0, 0.06, 0.8))
        alpha = float(np.clip(mean_edge_px / 8.0, 0.3, 0.9))
        # One polyline broken by NaNs draws fast (a collection of 10^5 paths does not).
        xy = np.full((len(edges), 3, 2), np.nan)
        xy[:, :2] = mesh.vertices[:, :2][edges]
        ax_dem.plot(xy[:, :, 0].ravel(), xy[:, :, 1].ravel(), color="#ff7f0e", linewidth=width, alpha=alpha)
        edge_note = f"{len(edges):,} edges"
    else:
        edge_note = f"{len(edges):,} edges: too many to draw"
    ax_dem.set_xlim(extent[0], extent[1])
    ax_dem.set_ylim(extent[2], extent[3])
    ax_dem.set_title(f"hillshade of the DEM with the triangle edges ({edge_note})", fontsize=10)
    ax_dem.set_aspect("equal")

    vmax = max(tol, max_err if math.isfinite(max_err) else tol) * 1.05
    cmap = _colormap("viridis").with_extremes(bad="#b0b0b0")
    im = ax_err.imshow(np.where(covered, err, np.nan), cmap=cmap, vmin=0.0, vmax=vmax, extent=extent, interpolation="nearest")
    if n_over:
        ax_err.imshow(np.where(over, 1.0, np.nan), cmap=ListedColormap(["#e00000"]), vmin=0, vmax=1, extent=extent, interpolation="nearest")
    ax_err.set_aspect("equal")
    ax_err.set_title(f"|DEM − TIN| per sample ({n_over:,} over tol in red, uncovered or nodata in grey)", fontsize=10)
    bar = fig.colorbar(im, ax=ax_err, shrink=0.9)
    bar.ax.axhline(tol, color="#e00000", linewidth=2)
    ticks = [v for v in bar.get_ticks() if 0 <= v <= vmax and abs(v - tol) > 0.07 * vmax]
    bar.set_ticks(ticks + [tol], labels=[f"{v:g}" for v in ticks] + [f"tol {tol:g}"])
    bar.ax.get_yticklabels()[-1].set_color("#e00000")
    bar.set_label("vertical error (height units)")

    stats = mesh_stats(mesh.vertices, mesh.triangles)
    hist = stats["angle_histogram"]
    edges_deg = np.array(hist["bin_edges_deg"])
    widths = np.diff(edges_deg)
    ax_ang.bar(edges_deg[:-1], np.array(hist["mesh"]) / widths, width=widths, align="edge", color="#4c72b0", alpha=0.8, label="this mesh")
    a = np.linspace(0.0, 180.0, 361)
    ax_ang.plot(a, miles_density(np.radians(a)) * math.pi / 180.0, color="#dd8452", linewidth=2, label="Miles: Poisson–Delaunay")
    ax_ang.set_xlim(0, 180)
    ax_ang.set_xticks(range(0, 181, 30))
    ax_ang.set_xlabel("triangle angle (degrees, in the plane)")
    ax_ang.set_ylabel("density per degree")
    ax_ang.legend(fontsize=9)
    ax_ang.set_title(f"angles: min {stats['min_angle_deg']:.1f}°, mean smallest {stats['mean_min_angle_deg']:.1f}°", fontsize=10)

    uncovered = n_valid - n_covered
    fig.suptitle(
        f"{title}: {len(mesh.vertices):,} vertices, {len(mesh.triangles):,} triangles — max error {max_err:.6g} "
        f"(tol {tol:g}), RMS {rms:.4g} over {n_covered:,} samples; {n_over:,} over tol"
        + (f" (beyond the file's float32 rounding, {mesh.z_rounding:.1g})" if mesh.z_rounding else "")
        + (f"; {uncovered:,} valid samples not covered" if uncovered else ""),
        fontsize=12,
    )
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return buf.getvalue()


def _colormap(name: str):
    from matplotlib import colormaps

    return colormaps[name]


def preview(mesh_path: str, dem_path: str, out_path: str, *, tol=None, make_transform=None, z_scale=1.0, channel=None, nodata=None) -> dict:
    """Reads the mesh and the DEM window under it, writes the preview PNG atomically.

    ``tol``: default, the tolerance the mesh file records. ``make_transform(raster)``: the
    world transform of the whole DEM as the fit used it (default: the file's georeference, or
    DESIGN §2's default). Returns the tolerance used and the DEM ``Window`` shown."""
    if os.path.splitext(out_path)[1].lower() != ".png":
        raise TinfitError(f"{out_path}: the preview is a PNG; name it .png")
    mesh = read_mesh(mesh_path)
    tol = tol if tol is not None else mesh.tol
    if tol is None:
        raise TinfitError(f"{mesh_path}: the file records no tolerance; give tol")
    head = read(dem_path, window=Window(0, 2, 0, 2), channel=channel, nodata=nodata)
    _matplotlib()
    full = head.shape_full or head.shape
    tf = make_transform(head) if make_transform else (head.transform or Transform.default(full[0]))
    window = dem_window(mesh.vertices, tf, full, mesh_path, dem_path)
    raster = read(dem_path, window=window, channel=channel, nodata=nodata)
    valid = valid_mask(raster.z, raster.nodata)
    png = render(mesh, raster.z, valid, tf.window(*window.offset), z_scale=z_scale, tol=float(tol), title=os.path.basename(mesh_path))
    with atomic_write(out_path, "wb") as f:
        f.write(png)
    return {"tol": float(tol), "window": window}
