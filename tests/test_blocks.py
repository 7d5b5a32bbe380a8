"""Block-parallel refinement of one raster (crates/tinfit-core/src/blocks.rs).

A raster big enough for two blocks of ~256² is cut into a fixed grid of blocks, fitted apart on
all threads and stitched. Proven here against the independent oracles: every valid sample
within tol, the stitched TIN exactly Delaunay (and a closed triangulation of its rectangle), the
same bytes for any thread count, on seams full of ties, nodata across and over whole blocks,
planes, flats, spikes on a seam and thin strips; and the vertex count against the one-loop fit.
"""

from __future__ import annotations

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from error_oracle import max_error
from test_optimize import OPTIMIZE_LEVELS, check_delaunay_tin, non_delaunay_edges, tol_for
from tinfit import _core


def test_the_block_grid_depends_on_the_size_alone():
    assert _core.fit_blocks(1025, 1025) == 16
    assert _core.fit_blocks(344, 403) == 2  # jacksboro
    assert _core.fit_blocks(300, 300) == 1
    assert _core.fit_blocks(2000, 2) == 8
    assert _core.fit_blocks(2, 2) == 1
    with pytest.raises(tinfit.TinfitError):
        _core.fit_blocks(1, 5)


def _ties(shape, seed):
    """Integer heights (exact ties everywhere, on the seams too)."""
    z = hf.fbm(max(shape), seed=seed)[: shape[0], : shape[1]]
    return np.round(z / 40.0).astype(np.float32)


def _nodata(shape, seed):
    """NaN holes across seams, and the whole top-left block nodata."""
    z = hf.fbm(max(shape), seed=seed)[: shape[0], : shape[1]].copy()
    rng = np.random.default_rng(seed)
    for _ in range(12):
        r, c = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        z[max(r - 20, 0) : r + 20, max(c - 30, 0) : c + 30] = np.nan
    z[:200, :200] = np.nan
    z[255:258, :] = np.nan  # along a seam row
    return z


def _spike_on_seam(shape, seed):
    z = np.zeros(shape, np.float64)
    z[shape[0] // 2, 259] = 10.0  # near the vertical seam at column 259 of a 519-wide raster
    z[shape[0] // 3, 259] = -7.0  # on it
    return z


CASES = {
    "fbm": lambda: hf.fbm(520, seed=7)[:, :519],
    "ties": lambda: _ties((520, 519), 3),
    "nodata": lambda: _nodata((520, 519), 5),
    "plane": lambda: hf.plane(520)[:, :519],
    "flat": lambda: np.zeros((520, 519)),
    "spike-on-seam": lambda: _spike_on_seam((520, 519), 0),
    "row-strip": lambda: hf.fbm(1200, seed=2)[:2, :],
    "column-strip": lambda: hf.fbm(1200, seed=4)[:, :3].copy(),
}


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("level", OPTIMIZE_LEVELS)
def test_blocks_keep_the_guarantee_delaunay_and_the_bytes_for_any_thread_count(name, level):
    z = CASES[name]()
    assert _core.fit_blocks(*z.shape) > 1, "the case must be fitted by blocks"
    valid = np.isfinite(z)
    tol = tol_for(z, valid, 0.03)
    tins = [tinfit.fit(z, tol=tol, optimize=level, threads=n, strict=True) for n in (1, 2, 4)]
    for other in tins[1:]:
        np.testing.assert_array_equal(tins[0].vertices, other.vertices)
        np.testing.assert_array_equal(tins[0].triangles, other.triangles)
    tin = tins[0]
    assert max_error(tin, z, valid) <= tol
    assert tin.report.stop_reason == "tolerance"
    if valid.all():
        check_delaunay_tin(tin)
    else:
        assert non_delaunay_edges(tin) == []


def test_a_plane_and_a_flat_keep_their_corners_only():
    for z in (hf.plane(1025), np.zeros((1025, 700), np.float32)):
        assert _core.fit_blocks(*z.shape) > 1
        for level in OPTIMIZE_LEVELS:
            tin = tinfit.fit(z, tol=1e-3, optimize=level)
            assert len(tin.vertices) == 4 and len(tin.triangles) == 2, level


def _one_loop(z, tol, level):
    """The one-loop fit of the same raster (a budget it never reaches makes the core use one)."""
    out = _core.refine_grid(np.ascontiguousarray(z, np.float32), tol=tol, optimize=level, max_vertices=z.size + 10)
    return out["report"]["vertices"]


@pytest.mark.parametrize("level", OPTIMIZE_LEVELS)
def test_blocks_cost_at_most_a_fraction_of_a_percent_of_vertices(level):
    z = hf.fbm(769, seed=11).astype(np.float32)
    for frac in (0.005, 0.02):
        tol = tol_for(z, np.isfinite(z), frac)
        blocks = len(tinfit.fit(z, tol=tol, optimize=level).vertices)
        one = _one_loop(z, tol, level)
        assert blocks <= one * 1.005 + 8, (level, frac, blocks, one)
