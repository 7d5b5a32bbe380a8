"""The border rule with a halo: seams identical between neighbours, the guarantee kept, and the
triangles along tile borders nearly as well shaped as inside."""

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from error_oracle import grid_coords, max_error
from tinfit.display.stats import triangle_angles
from tinfit.fitting.border import BORDER_BAND as BAND


def tile_fit(z, window, tol, **kw):
    """Fits window (r0, r1, c0, c1) (inclusive) of z as the tile runner does: with a halo of
    BORDER_BAND samples on each side, or what the raster has."""
    r0, r1, c0, c1 = window
    h, w = z.shape
    halo = (min(BAND, r0), min(BAND, h - 1 - r1), min(BAND, c0), min(BAND, w - 1 - c1))
    piece = z[r0 - halo[0] : r1 + 1 + halo[1], c0 - halo[2] : c1 + 1 + halo[3]]
    return tinfit.fit(piece, tol=tol, fixed_border=True, halo=halo, **kw)


def tiles(z, size):
    h, w = z.shape
    return [(r0, min(r0 + size, h - 1), c0, min(c0 + size, w - 1)) for r0 in range(0, h - 1, size) for c0 in range(0, w - 1, size)]


def global_vertices(tin, window):
    """The tile's vertices as global (row, column) samples."""
    cr = tin.grid.astype(np.int64)
    return {(int(r) + window[0], int(c) + window[2]) for c, r in cr}


def smallest_angles(tin):
    """Each triangle's smallest angle in degrees, on the sample grid (``display.stats``'s own
    angle measure, tested in test_display)."""
    xy = grid_coords(tin).astype(np.float64)
    return np.degrees(triangle_angles(xy, tin.triangles).min(axis=1))


def border_and_interior_angles(z, size, tol, **kw):
    border, interior = [], []
    for win in tiles(z, size):
        tin = tile_fit(z, win, tol, **kw)
        cr = grid_coords(tin)
        h, w = win[1] - win[0], win[3] - win[2]
        on = (cr[:, 0] == 0) | (cr[:, 1] == 0) | (cr[:, 0] == w) | (cr[:, 1] == h)
        touch = on[np.asarray(tin.triangles, dtype=np.int64)].any(1)
        a = smallest_angles(tin)
        border.append(a[touch])
        interior.append(a[~touch])
    return np.concatenate(border), np.concatenate(interior)


@pytest.mark.parametrize("optimize", ["none", "remove", "relocate"])
def test_neighbours_share_border_vertices_and_keep_the_guarantee(optimize):
    z = hf.fbm(257, seed=3, beta=3.0)
    z[100:120, 120:140] = np.nan  # nodata across the shared column 128 and inside the band
    tol = 0.02 * float(np.nanmax(z) - np.nanmin(z))
    wins = tiles(z, 128)
    fits = {win: tile_fit(z, win, tol, optimize=optimize) for win in wins}
    valid = np.isfinite(z)
    for win, tin in fits.items():
        r0, r1, c0, c1 = win
        assert max_error(tin, z[r0 : r1 + 1, c0 : c1 + 1], valid[r0 : r1 + 1, c0 : c1 + 1]) <= tol
    verts = {win: global_vertices(tin, win) for win, tin in fits.items()}
    shared = 0
    for a in wins:
        for b in wins:
            if a < b:
                rows = range(max(a[0], b[0]), min(a[1], b[1]) + 1)
                cols = range(max(a[2], b[2]), min(a[3], b[3]) + 1)
                line = {(r, c) for r in rows for c in cols}
                if line:
                    assert verts[a] & line == verts[b] & line
                    shared += 1
    assert shared == 6  # four edges, and the two diagonal pairs that share the centre sample


def test_the_band_adds_border_vertices_where_the_terrain_curves_across():
    # A valley along row 64 of a 129×129 raster, nearly straight along it.
    y, x = np.mgrid[0:129, 0:257].astype(np.float64)
    z = 0.05 * (y - 64) ** 2 + 0.001 * x**2
    tol = 0.5
    plain = tinfit.fit(z[64:, :], tol=tol, fixed_border=True, optimize="none")
    banded = tinfit.fit(z, tol=tol, fixed_border=True, halo=(64, 0, 0, 0), optimize="none")
    on_top = lambda tin: int((tin.grid[:, 1] == 0).sum())  # noqa: E731
    assert on_top(banded) > on_top(plain) + 2
    assert max_error(banded, z[64:, :]) <= tol
    assert banded.vertices.shape[1] == 3 and banded.grid[:, 1].max() == 64


@pytest.mark.parametrize("beta,frac", [(4.5, 0.01), (3.0, 0.03)])  # smooth and rough fBm
def test_border_triangles_are_nearly_as_well_shaped_as_the_interior(beta, frac):
    z = hf.fbm(513, seed=1, beta=beta)
    tol = frac * float(z.max() - z.min())
    border, interior = border_and_interior_angles(z, 128, tol)
    assert np.percentile(border, 5) >= 0.5 * np.percentile(interior, 5)


@pytest.mark.parametrize("halo", [(1, 2, 3), (1, 1, -1, 0), (1.5, 0, 0, 0), "ab", (100, 100, 0, 0)])
def test_bad_halo_is_one_error(halo):
    z = hf.fbm(65, seed=1)
    with pytest.raises(tinfit.TinfitError, match="^halo: "):
        tinfit.fit(z, tol=1.0, fixed_border=True, halo=halo)


def test_halo_needs_the_fixed_border():
    with pytest.raises(tinfit.TinfitError, match="^halo: only with fixed_border"):
        tinfit.fit(hf.fbm(65, seed=1), tol=1.0, halo=(1, 1, 1, 1))
