"""The independent error oracle: |z − TIN| at every sample, in numpy, sharing no code with the core.

It takes the TIN as a user sees it — world-coordinate vertices and triangles — maps the vertices
back to (column, row) with the transform, rasterises every triangle over its bounding box with
exact integer edge functions, and interpolates by barycentric weights in float64.
"""

from __future__ import annotations

import numpy as np


def grid_coords(tin) -> np.ndarray:
    tf = tin.transform  # (x0, y0): the whole raster's top-left sample; (row0, col0): the window's
    c = (tin.vertices[:, 0] - tf.x0) / tf.dx - getattr(tf, "col0", 0)
    r = (tf.y0 - tin.vertices[:, 1]) / tf.dy - getattr(tf, "row0", 0)
    cr = np.column_stack([c, r])
    rounded = np.round(cr)
    assert np.all(np.abs(cr - rounded) < 1e-6), "vertices are not on the sample grid"
    return rounded.astype(np.int64)


def errors(tin, z: np.ndarray, valid: np.ndarray | None = None, chunk: int = 20000, per_triangle=None):
    """Per-sample worst |z − TIN| (NaN where no triangle covers the sample) and the coverage.
    With ``per_triangle`` (a bool array, one per triangle), marks the triangles that cover at
    least one valid sample."""
    z = np.asarray(z, dtype=np.float64)
    h, w = z.shape
    cr = grid_coords(tin)
    zv = tin.vertices[:, 2] / tin.z_scale
    err = np.full(h * w, -1.0)
    tris = np.asarray(tin.triangles, dtype=np.int64)
    for s in range(0, len(tris), chunk):
        t = tris[s : s + chunk]
        p = cr[t]  # (m, 3, 2)
        cmin, cmax = p[:, :, 0].min(1), p[:, :, 0].max(1)
        rmin, rmax = p[:, :, 1].min(1), p[:, :, 1].max(1)
        bw, bh = cmax - cmin + 1, rmax - rmin + 1
        n = bw * bh
        owner = np.repeat(np.arange(len(t)), n)
        k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
        c = cmin[owner] + k % bw[owner]
        r = rmin[owner] + k // bw[owner]
        a, b, d = p[owner, 0], p[owner, 1], p[owner, 2]

        def edge(u, v):  # twice the signed area of (u, v, sample), exact in int64
            return (v[:, 0] - u[:, 0]) * (r - u[:, 1]) - (v[:, 1] - u[:, 1]) * (c - u[:, 0])

        w0, w1, w2 = edge(b, d), edge(d, a), edge(a, b)
        area = w0 + w1 + w2
        inside = ((w0 >= 0) & (w1 >= 0) & (w2 >= 0)) | ((w0 <= 0) & (w1 <= 0) & (w2 <= 0))
        inside &= area != 0
        zt = zv[t][owner]
        val = (w0 * zt[:, 0] + w1 * zt[:, 1] + w2 * zt[:, 2]) / np.where(area == 0, 1, area)
        idx = r * w + c
        e = np.abs(z.ravel()[idx] - val)
        np.fmax.at(err, idx[inside], e[inside])
        if per_triangle is not None:
            ok = inside & (np.ones(h * w, bool) if valid is None else valid.ravel())[idx]
            np.logical_or.at(per_triangle, s + owner[ok], True)
    covered = err >= 0
    err[~covered] = np.nan
    err = err.reshape(h, w)
    if valid is not None:
        err = np.where(valid, err, np.nan)
    return err, covered.reshape(h, w)


def max_error(tin, z, valid=None) -> float:
    """The largest error over valid samples; fails if a valid sample is not covered."""
    err, covered = errors(tin, z, valid)
    v = np.ones(z.shape, bool) if valid is None else valid
    assert covered[v].all(), f"{int((~covered[v]).sum())} valid samples lie outside every triangle"
    return float(np.nanmax(err[v]))


def triangles_are_ccw(tin) -> bool:
    v = tin.vertices
    t = np.asarray(tin.triangles, dtype=np.int64)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    return bool((cross > 0).all())
