"""Block-parallel refinement of one raster (crates/tinfit-core/src/blocks.rs).

A raster big enough for two blocks of ~128² is cut into a fixed grid of blocks, fitted apart on
all threads and stitched. Proven here against the independent oracles: every valid sample
within tol, the stitched TIN exactly Delaunay (and a closed triangulation of its rectangle), the
same bytes for any thread count, on seams full of ties, nodata across and over whole blocks,
planes, flats, spikes on a seam and thin strips; and the vertex count against the one-loop fit.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from error_oracle import grid_coords, max_error
from test_feature_fit import chain_breaks
from test_optimize import OPTIMIZE_LEVELS, check_delaunay_tin, non_delaunay_edges, tol_for
from tinfit import _core


def test_the_block_grid_depends_on_the_size_alone():
    assert _core.fit_blocks(1025, 1025) == 64
    # An odd grid takes one column or row more or fewer, whichever keeps blocks nearest 128²:
    # two cores then fit as many blocks each.
    assert _core.fit_blocks(344, 403) == 12  # jacksboro: 3 × 3 → 4 × 3 (blocks 100.5 × 114.3)
    assert _core.fit_blocks(385, 385) == 12  # 3 × 3 → 4 columns (the first of two equal choices)
    assert _core.fit_blocks(385, 129) == 4  # 1 × 3 → 1 × 4 (96 wide, not 192 or 64)
    assert _core.fit_blocks(129, 385) == 4
    assert _core.fit_blocks(257, 257) == 4  # even already
    assert _core.fit_blocks(150, 150) == 1
    assert _core.fit_blocks(300, 300) == 4
    assert _core.fit_blocks(2000, 2) == 16
    assert _core.fit_blocks(2, 2) == 1
    # Global options keep one loop; the report of a fit says what the core did.
    assert _core.fit_blocks(1025, 1025, lock_border=True) == 1
    assert _core.fit_blocks(1025, 1025, max_vertices=100) == _core.fit_blocks(1025, 1025, max_triangles=100) == 1
    z = hf.fbm(520, seed=7)[:, :519]
    assert tinfit.fit(z, tol=10.0).report.blocks == _core.fit_blocks(*z.shape) == 16
    # `relocate` takes blocks twice as wide (its seam pass loses vertices to dense seams).
    assert _core.fit_blocks(1025, 1025, optimize="relocate") == 16
    assert _core.fit_blocks(344, 403, optimize="relocate") == 2
    assert tinfit.fit(z, tol=10.0, optimize="relocate").report.blocks == _core.fit_blocks(*z.shape, optimize="relocate") == 4
    assert tinfit.fit(z, tol=10.0, fixed_border=True).report.blocks == 1
    with pytest.raises(tinfit.TinfitError):
        _core.fit_blocks(1, 5)
    with pytest.raises(tinfit.TinfitError, match="optimize"):
        _core.fit_blocks(5, 5, optimize="fast")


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
    assert _core.fit_blocks(*z.shape, optimize=level) > 1, "the case must be fitted by blocks"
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


# Section 4.4's seeds and segments go through the blocks too: seeds into every block that holds
# them, segments into the block that holds both ends, segments across seams into the stitched
# mesh. The plan of a 520×519 raster: seam columns 129, 259, 388, seam rows 129, 259, 389; the
# tests below put their features about the middle ones.
SEAM = 259


class _GridTin:
    """The core's raw output seen as the oracles see a TIN (DESIGN §2's default transform)."""

    def __init__(self, out, z):
        h = z.shape[0]
        g = np.asarray(out["points"], dtype=np.float64)
        self.grid = out["points"]
        self.vertices = np.column_stack([g[:, 0], (h - 1) - g[:, 1], z[out["points"][:, 1], out["points"][:, 0]]])
        self.triangles = out["triangles"]
        self.constrained = out["constrained"]
        self.transform = SimpleNamespace(x0=0.0, y0=float(h - 1), dx=1.0, dy=1.0)
        self.z_scale = 1.0


def _fit_seeded(z, tol, seeds, segments, level, threads):
    seeds = np.ascontiguousarray(seeds, dtype=np.uint32).reshape(-1, 2)
    segments = np.ascontiguousarray(segments, dtype=np.uint32).reshape(-1, 2)
    out = _core.refine_grid(np.ascontiguousarray(z, np.float32), tol=tol, seeds=seeds, segments=segments, optimize=level, threads=threads, strict=True)
    assert out["report"]["blocks"] == _core.fit_blocks(*z.shape, optimize=level) > 1, "the case must be fitted by blocks"
    return _GridTin(out, np.asarray(z, np.float32))


def _check_seeded(z, tol, seeds, segments, level):
    tins = [_fit_seeded(z, tol, seeds, segments, level, n) for n in (1, 2, 4)]
    for other in tins[1:]:
        np.testing.assert_array_equal(tins[0].grid, other.grid)
        np.testing.assert_array_equal(tins[0].triangles, other.triangles)
        np.testing.assert_array_equal(tins[0].constrained, other.constrained)
    tin = tins[0]
    assert max_error(tin, np.asarray(z, np.float32)) <= tol
    verts = {tuple(p) for p in grid_coords(tin).tolist()}
    assert all(tuple(p) in verts for p in np.asarray(seeds).tolist()), "a seed is not a vertex"
    pairs = [(seeds[i], seeds[j]) for i, j in np.asarray(segments).tolist()]
    assert chain_breaks(tin, pairs) == []
    # The constrained edges, found without the core: the TIN's edges that lie on a segment.
    along = _edges_along(tin, pairs)
    assert {tuple(sorted(e)) for e in tin.constrained.tolist()} == along
    assert non_delaunay_edges(tin, skip=sorted(along)) == []
    return tin


def _edges_along(tin, pairs) -> set:
    """The TIN's edges (u < v) whose two ends lie on one segment (exact integer tests): the
    lattice points of each closed segment a→b are a + k·(b − a)/g for k = 0 … g, with g the gcd
    of its coordinate differences, and every TIN vertex is a lattice point."""
    cr = grid_coords(tin)
    vertex = {p: i for i, p in enumerate(map(tuple, cr.tolist()))}
    t = np.asarray(tin.triangles, dtype=np.int64)
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    edges = set(map(tuple, e.tolist()))
    found = set()
    for a, b in pairs:
        (ax, ay), (bx, by) = (int(a[0]), int(a[1])), (int(b[0]), int(b[1]))
        g = math.gcd(bx - ax, by - ay)
        if g == 0:
            continue
        sx, sy = (bx - ax) // g, (by - ay) // g
        on = [vertex[p] for k in range(g + 1) if (p := (ax + k * sx, ay + k * sy)) in vertex]
        for i, u in enumerate(on):
            for v in on[i + 1 :]:
                if (min(u, v), max(u, v)) in edges:
                    found.add((min(u, v), max(u, v)))
    return found


def _crosses_a_seam(a, b):
    return (min(a[0], b[0]) < SEAM < max(a[0], b[0])) or (min(a[1], b[1]) < SEAM < max(a[1], b[1]))


@pytest.mark.parametrize("level", OPTIMIZE_LEVELS)
def test_ridge_features_by_blocks_keep_chains_cdt_guarantee_and_bytes(level):
    from tinfit.landforms.extract import extract
    from tinfit.landforms.seeds import section44

    z = hf.ridged(520, seed=3)[:, :519].astype(np.float32)
    assert _core.fit_blocks(*z.shape, optimize=level) == (4 if level == "relocate" else 16)
    tol = tol_for(z, np.isfinite(z), 0.02)
    seeds, segments = section44(extract(z))
    assert len(segments) > 20
    assert any(_crosses_a_seam(seeds[i], seeds[j]) for i, j in segments.tolist()), "no segment crosses a seam"
    _check_seeded(z, tol, seeds, segments, level)
    # Through the API as well (by blocks: the report says so): the blocks' TIN, the same for any thread count.
    tins = [tinfit.fit(z, tol=tol, features="ridges", optimize=level, threads=n) for n in (1, 2)]
    assert tins[0].report.blocks == _core.fit_blocks(*z.shape, optimize=level)
    np.testing.assert_array_equal(tins[0].triangles, tins[1].triangles)
    np.testing.assert_array_equal(tins[0].extras["constrained"], tins[1].extras["constrained"])


def _awkward_features():
    """Seeds on seams, on the block corner, duplicated, on the outer borders; segments along a
    seam row and a seam column (meeting at the block corner, a seed), along the outer border,
    across both seams away from their crossing, through the crossing exactly, and across a
    seam column between two of its samples. No two segments cross but at a seed."""
    seeds = [
        (100, SEAM), (380, SEAM),  # 0, 1: along the seam row, through the block corner
        (SEAM, SEAM),  # 2: the block corner
        (0, 30), (0, 480),  # 3, 4: along the outer border (west)
        (200, 20), (480, 300),  # 5, 6: across both seams, away from their crossing
        (240, 240), (280, 280),  # 7, 8: through the block corner exactly
        (250, 100), (270, 103),  # 9, 10: across the seam column between two samples
        (250, 100),  # 11: a duplicate of 9
        (SEAM, 150), (SEAM, 450),  # 12, 13: along the seam column, through the block corner
        (518, 10), (10, 519),  # 14, 15: on the raster's far borders
    ]
    segments = [(0, 1), (3, 4), (5, 6), (7, 8), (9, 10), (11, 10), (12, 13), (2, 15)]
    return np.array(seeds), np.array(segments)


@pytest.mark.parametrize("name", ["fbm", "ties", "nodata-free-plane"])
@pytest.mark.parametrize("level", OPTIMIZE_LEVELS)
def test_awkward_seeds_and_segments_on_seams_and_borders(name, level):
    z = {"fbm": lambda: hf.fbm(520, seed=7)[:, :519], "ties": lambda: _ties((520, 519), 3), "nodata-free-plane": lambda: hf.plane(520)[:, :519]}[name]()
    seeds, segments = _awkward_features()
    tol = tol_for(z, np.isfinite(z), 0.03)
    tin = _check_seeded(z, tol, seeds, segments, level)
    assert len(tin.constrained) >= len(segments) - 1  # (the duplicate seeds' segments coincide)


def test_seeds_and_segments_are_checked_as_one_loop_checks_them():
    z = hf.fbm(520, seed=7)[:, :519].astype(np.float32)
    with pytest.raises(tinfit.TinfitError, match="outside"):
        _core.refine_grid(z, tol=1.0, seeds=np.array([[519, 3]], np.uint32))
    with pytest.raises(tinfit.TinfitError, match="indices below 2"):
        _core.refine_grid(z, tol=1.0, seeds=np.array([[1, 3], [5, 5]], np.uint32), segments=np.array([[0, 2]], np.uint32))
