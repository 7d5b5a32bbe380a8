"""Terrain features (Section 4.4): peaks, pits, ridges and valleys on terrains with known answers,
noise, nodata, the seeds and segments of Section 4.4 checked in exact integer arithmetic, GeoJSON
and the ``tinfit features`` command."""

import json
import os
import subprocess
import sys
from fractions import Fraction
from math import floor, gcd

import numpy as np
import pytest
from scipy import ndimage

import tinfit
from data_synth import heightfields as hf
from tinfit.landforms import flow, lines, skeleton


def sample_dem(name):
    import matplotlib

    path = os.path.join(os.path.dirname(matplotlib.__file__), "mpl-data", "sample_data", name)
    with np.load(path) as d:
        return d["elevation"] if "elevation" in d else d["topo"]


def raster_samples(polylines):
    """Every grid sample the straight segments of the polylines pass over (rounded)."""
    pts = []
    for p in polylines:
        for (x0, y0), (x1, y1) in zip(p[:-1], p[1:]):
            k = int(max(abs(x1 - x0), abs(y1 - y0)))
            t = np.arange(k + 1) / max(k, 1)
            pts.append(np.column_stack([np.rint(x0 + t * (x1 - x0)), np.rint(y0 + t * (y1 - y0))]).astype(int))
    return np.vstack(pts) if pts else np.zeros((0, 2), int)


# --- known answers -----------------------------------------------------------------------------


@pytest.mark.parametrize("filter", ["gaussian", "wiener", "none"])
def test_the_apex_of_a_pyramid_and_a_cone_is_a_peak_exactly(filter):
    for z in (hf.pyramid(129), hf.cone(129)):
        f = tinfit.features(z, filter=filter)
        assert f.peaks.dtype == np.int64 and f.peaks.shape[1] == 2
        assert f.peaks.tolist() == [[64, 64]]
        assert f.peak_heights[0] == z[64, 64] == z.max()
        assert len(f.pits) == 0
    # Off centre, in a larger raster: the apex is found, not the middle of the raster.
    z = np.pad(hf.pyramid(65), ((10, 40), (30, 5)))
    f = tinfit.features(z)
    assert [32 + 30, 32 + 10] in f.peaks.tolist()


def test_the_pits_of_an_inverted_cone():
    z = -hf.cone(129)
    f = tinfit.features(z)
    assert f.pits.tolist() == [[64, 64]]
    assert f.pit_heights[0] == z.min()
    assert len(f.peaks) == 0  # the flat rim's top is on the raster's edge: no summit


def test_pyramid_ridges_are_its_four_diagonal_crests():
    n = 129
    m = (n - 1) / 2
    f = tinfit.features(hf.pyramid(n))
    assert len(f.ridges) == 4 and len(f.valleys) == 0
    quadrants = set()
    for p in f.ridges:
        s = raster_samples([p])
        # Distance to the nearer diagonal |r − m| = |c − m|.
        d = np.minimum(np.abs((s[:, 1] - m) - (s[:, 0] - m)), np.abs((s[:, 1] - m) + (s[:, 0] - m))) / np.sqrt(2)
        assert d.max() <= 1.0, p
        ends = sorted(p[[0, -1]].tolist(), key=lambda v: abs(v[0] - m) + abs(v[1] - m))
        assert ends[0] == [64, 64]  # from the apex ...
        far = np.array(ends[1])
        assert np.hypot(*(far - m)) >= 0.85 * m * np.sqrt(2)  # ... nearly to a corner
        quadrants.add((bool(far[0] > m), bool(far[1] > m)))
    assert len(quadrants) == 4


def test_ridged_terrain_ridges_run_along_its_crests():
    """The ridged surface is (1 − |b − median b|)² for an fBm b: its crests are where b crosses
    its median. Ridge samples lie on them; valley samples do not."""
    n = 257
    f = tinfit.features(hf.ridged(n))
    b = hf.fbm(n, 0, beta=2.6, relief=2.0).astype(np.float64) - 1.0
    s = np.sign(b - np.median(b))
    crest = np.zeros(s.shape, bool)
    for a, c in ((np.s_[:, 1:], np.s_[:, :-1]), (np.s_[1:, :], np.s_[:-1, :])):
        change = s[a] != s[c]
        crest[a] |= change
        crest[c] |= change
    near = ndimage.distance_transform_edt(~crest) <= 1.0
    ridge, valley = raster_samples(f.ridges), raster_samples(f.valleys)
    assert len(f.ridges) >= 20
    on_ridge = near[ridge[:, 1], ridge[:, 0]].mean()
    assert on_ridge >= 0.8
    assert on_ridge >= 1.5 * near.mean()  # far better than chance
    assert near[valley[:, 1], valley[:, 0]].mean() <= 0.1


@pytest.mark.parametrize("name,share", [("jacksboro_fault_dem.npz", 0.95), ("topobathy.npz", 0.8)])
def test_real_dems_give_networks_of_ridges_and_valleys(name, share):
    z = sample_dem(name)
    f = tinfit.features(z)
    c = f.counts()
    assert min(c.values()) >= 5, c
    # Ridges stand above their surroundings, valleys below: heights along the segments against
    # the 9×9 mean (topobathy, 91×120 samples, has broad ridges that straight segments cut).
    mean = ndimage.uniform_filter(z.astype(np.float64), 9)
    r, v = raster_samples(f.ridges), raster_samples(f.valleys)
    assert np.mean(z[r[:, 1], r[:, 0]] > mean[r[:, 1], r[:, 0]]) >= share
    assert np.mean(z[v[:, 1], v[:, 0]] < mean[v[:, 1], v[:, 0]]) >= share


# --- noise, degenerate input, nodata ------------------------------------------------------------


@pytest.mark.parametrize("filter", ["gaussian", "wiener", "none"])
def test_white_noise_gives_a_bounded_number_of_features(filter):
    """The default prominence is at least 12 σ of the filtered noise (the filtered noise of 10⁶
    samples spans about ±5 σ) and ridge-ness must reach 4 σ of the noise's: noise alone gives
    (close to) nothing, here at most a dozen features on 257²."""
    for seed in range(3):
        f = tinfit.features(hf.white_noise(257, seed=seed), filter=filter)
        assert sum(f.counts().values()) <= 12, f.counts()


def test_degenerate_rasters():
    holed_flat, holed_plane = hf.flat(65), hf.plane(65)
    holed_flat[20:30, 20:35] = holed_plane[20:30, 20:35] = np.nan  # the filter's rounding makes no extrema
    for z in (hf.flat(65), holed_flat, hf.plane(65), holed_plane, np.zeros((2, 2)), hf.strip(50), hf.strip(50, vertical=True)):
        assert sum(tinfit.features(z).counts().values()) == 0
    assert tinfit.features(hf.spike(33)).peaks.tolist() == [[22, 11]]
    with pytest.raises(tinfit.TinfitError, match="every sample is nodata"):
        tinfit.features(np.full((5, 5), np.nan))
    with pytest.raises(tinfit.TinfitError, match="at least 2×2"):
        tinfit.features(np.zeros((1, 9)))
    for bad, message in [
        (dict(sigma=0), "sigma"),
        (dict(filter="median"), "filter"),
        (dict(prominence=-1), "prominence"),
        (dict(min_length=float("nan")), "min_length"),
        (dict(separation="far"), "separation"),
        (dict(segment_tol=-0.5), "segment_tol"),
        (dict(transform=(0, 0, -1, 1)), "transform"),
    ]:
        with pytest.raises(tinfit.TinfitError, match=message):
            tinfit.features(hf.fbm(33), **bad)


def _check_over_valid_data(f, valid):
    inner = ndimage.minimum_filter(valid, size=3, mode="constant", cval=False)
    for pts in (f.peaks, f.pits):
        assert inner[pts[:, 1], pts[:, 0]].all()  # not in a hole, not on its edge
    for p in f.ridges + f.valleys:
        assert valid[p[:, 1], p[:, 0]].all()
    s = raster_samples(f.ridges + f.valleys)
    assert valid[s[:, 1], s[:, 0]].all()  # the segments pass over valid data only


def test_nodata_never_yields_features_in_holes():
    z = hf.nan_holes(257, seed=3)
    f = tinfit.features(z)
    assert min(f.counts().values()) >= 10
    _check_over_valid_data(f, np.isfinite(z))
    # A sentinel, from the option or from a Raster: the same features.
    z = hf.nodata_corners(257, seed=1)
    f = tinfit.features(z, nodata=-9999.0)
    _check_over_valid_data(f, z != -9999.0)
    g = tinfit.features(tinfit.Raster(z, nodata=-9999.0))
    assert f.geojson_bytes() == g.geojson_bytes()


# --- the building blocks -------------------------------------------------------------------------


def _brute_prominence(f, valid, p):
    """Height of root p above the highest level at which its superlevel component holds a
    higher sample (or above its region's lowest sample)."""
    fl = f.ravel()
    eight = np.ones((3, 3), bool)
    higher = (fl > fl[p]) | ((fl == fl[p]) & (np.arange(fl.size) < p))
    for t in np.unique(fl[valid.ravel() & (fl <= fl[p])])[::-1]:
        lab, _ = ndimage.label(valid & (f >= t), eight)
        if (higher & (lab.ravel() == lab.ravel()[p])).any():
            return fl[p] - t
    lab, _ = ndimage.label(valid, eight)
    return fl[p] - fl[lab.ravel() == lab.ravel()[p]].min()


def test_steepest_ascent_and_descent_forests_match_a_scalar_reference():
    rng = np.random.default_rng(11)
    for _ in range(40):
        h, w = (int(v) for v in rng.integers(2, 10, 2))
        f = rng.integers(0, 4, (h, w)).astype(float)
        valid = rng.random((h, w)) > 0.2
        up, down = flow.trees(f, valid)
        for sign, tree in ((1.0, up), (-1.0, down)):
            g = sign * f
            for i in range(h * w):
                r, c = divmod(i, w)
                best, parent = -1.0, i
                for dr, dc in flow.OFFSETS:
                    rr, cc = r + dr, c + dc
                    j = rr * w + cc
                    if valid[r, c] and 0 <= rr < h and 0 <= cc < w and valid[rr, cc]:
                        if g[rr, cc] > g[r, c] or (g[rr, cc] == g[r, c] and j < i):  # higher
                            slope = (g[rr, cc] - g[r, c]) / np.hypot(dr, dc)
                            if slope > best:
                                best, parent = slope, j
                assert tree[i] == parent


def test_prominence_accumulation_and_breaching_against_brute_force():
    rng = np.random.default_rng(7)
    for trial in range(60):
        h, w = (int(v) for v in rng.integers(2, 11, 2))
        f = rng.integers(0, 5, (h, w)).astype(float)  # many ties: plateaus
        valid = rng.random((h, w)) > 0.15 if trial % 2 else np.ones((h, w), bool)
        up = flow.trees(f, valid)[0]
        root = flow.roots(up)
        s = flow.summits(f, valid, up, root)
        assert np.allclose(s.prominence, [_brute_prominence(f, valid, p) for p in s.roots])
        acc = flow.accumulation(up, valid)
        brute = np.zeros(h * w)
        for i in np.flatnonzero(valid.ravel()):
            while True:
                brute[i] += 1
                if up[i] == i:
                    break
                i = up[i]
        assert np.array_equal(acc, brute)
        # Breaching leaves a forest of 8-neighbour edges whose roots are the prominent ones.
        thr = float(rng.integers(0, 4))
        b = flow.breach(up, s, thr)
        moved = np.flatnonzero(b != np.arange(b.size))
        assert np.all(np.maximum(np.abs(moved // w - b[moved] // w), np.abs(moved % w - b[moved] % w)) == 1)
        assert valid.ravel()[b[moved]].all()
        assert flow.depths(b).max() < b.size  # no cycle
        never_merged = set(s.roots.tolist()) - {m[0] for m in s.merges}
        kept = set(s.roots[(s.prominence >= thr) & (s.prominence > 0)].tolist()) | never_merged
        assert set(np.flatnonzero((b == np.arange(b.size)) & valid.ravel()).tolist()) == kept


def test_thinning_keeps_connectivity_and_collapses_bands():
    eight = np.ones((3, 3), bool)
    band = np.abs(np.subtract.outer(np.arange(40), np.arange(40))) <= 3  # a diagonal band
    rect = np.zeros((20, 40), bool)
    rect[5:12, 3:37] = True
    ring = np.zeros((30, 30), bool)
    rr, cc = np.mgrid[:30, :30]
    ring[(np.hypot(rr - 15, cc - 15) > 6) & (np.hypot(rr - 15, cc - 15) < 10)] = True
    for m in (band, rect, ring):
        t = skeleton.thin(m)
        assert not (t & ~m).any()
        assert ndimage.label(t, eight)[1] == ndimage.label(m, eight)[1]
        assert ndimage.label(~np.pad(t, 1))[1] == ndimage.label(~np.pad(m, 1))[1]  # holes kept (the ring's)
        # One sample wide: no 2×2 block.
        assert not (t[1:, 1:] & t[:-1, 1:] & t[1:, :-1] & t[:-1, :-1]).any()
    # The band thins to its diagonal (a lattice of spurs was a bug of subfield thinning).
    r, c = np.nonzero(skeleton.thin(band))
    assert np.abs(r - c).max() <= 1 and len(r) >= 30


def _dp_reference(xy, tol):
    def rec(i, j):
        if j <= i + 1:
            return []
        a, b = xy[i].astype(float), xy[j].astype(float)
        d = b - a
        n = np.hypot(*d)
        q = xy[i + 1 : j] - a
        dist = np.abs(d[0] * q[:, 1] - d[1] * q[:, 0]) / n if n > 0 else np.hypot(q[:, 0], q[:, 1])
        k = int(np.argmax(dist))
        if dist[k] <= tol:
            return []
        m = i + 1 + k
        return rec(i, m) + [m] + rec(m, j)

    return [0] + rec(0, len(xy) - 1) + [len(xy) - 1]


def test_douglas_peucker_all_polylines_at_once_matches_one_at_a_time():
    rng = np.random.default_rng(3)
    polys = [np.cumsum(rng.integers(-1, 2, (int(n), 2)), axis=0) for n in rng.integers(2, 60, 40)]
    polys.append(np.array([[0, 0], [3, 1], [0, 0]]))  # closed
    xy = np.vstack(polys)
    starts = np.r_[0, np.cumsum([len(p) for p in polys])]
    for tol in (0.0, 0.7, 1.0, 2.5):
        keep = lines.douglas_peucker(xy, starts, tol)
        for p, s, e in zip(polys, starts[:-1], starts[1:]):
            assert np.flatnonzero(keep[s:e]).tolist() == _dp_reference(p, tol)


# --- Section 4.4, verified in exact integer arithmetic --------------------------------------------


def _orient(a, b, c):
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _on_open_segment(p, a, b):
    """p lies on segment a–b, strictly between its end points."""
    if _orient(a, b, p) != 0:
        return False
    return (p[0] - a[0]) * (b[0] - a[0]) + (p[1] - a[1]) * (b[1] - a[1]) > 0 and (p[0] - b[0]) * (a[0] - b[0]) + (p[1] - b[1]) * (a[1] - b[1]) > 0


def _meet_badly(a, b, c, d):
    """Segments a–b and c–d have a common point other than a shared end point."""
    shared = {a, b} & {c, d}
    if shared:
        if len(shared) == 2:
            return True  # the same segment twice
        s = shared.pop()
        u, v = (b if a == s else a), (d if c == s else c)
        # Only a collinear overlap can meet elsewhere: same direction from the shared point.
        return _orient(s, u, v) == 0 and (u[0] - s[0]) * (v[0] - s[0]) + (u[1] - s[1]) * (v[1] - s[1]) > 0
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    # Any other common point (a touch, a collinear overlap) puts an end point on the other.
    return any(_on_open_segment(p, x, y) for p, x, y in ((c, a, b), (d, a, b), (a, c, d), (b, c, d)))


def _snap(q, a, b):
    """Section 4.4's projection of q onto a–b, moved to the nearest lattice point of the segment
    (half up), by rational arithmetic: the lattice index k of a + k·(b − a)/g."""
    g = gcd(abs(b[0] - a[0]), abs(b[1] - a[1]))
    t = Fraction((q[0] - a[0]) * (b[0] - a[0]) + (q[1] - a[1]) * (b[1] - a[1]), (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2)
    return floor(t * g + Fraction(1, 2)), g


def check_section44(features, seeding):
    """Every guarantee of ``section44``, re-derived with Python integers."""
    seeds, segments = seeding
    assert seeds.dtype == np.int64 and seeds.ndim == 2 and seeds.shape[1] == 2
    assert segments.dtype == np.int64 and segments.ndim == 2 and segments.shape[1] == 2
    pts = [tuple(map(int, p)) for p in seeds]
    assert len(set(pts)) == len(pts) and pts == sorted(pts, key=lambda p: (p[1], p[0]))
    segs = [tuple(map(int, s)) for s in segments]
    assert len(set(segs)) == len(segs)
    for i, j in segs:
        assert 0 <= i < j < len(pts)  # valid, non-zero length (distinct seeds)
    extrema = {tuple(map(int, p)) for p in np.vstack([features.peaks.reshape(-1, 2), features.pits.reshape(-1, 2)])}
    assert extrema <= set(pts)
    # No seed inside a segment; two segments meet at shared end points only.
    boxes = np.array([[min(pts[i][0], pts[j][0]), max(pts[i][0], pts[j][0]), min(pts[i][1], pts[j][1]), max(pts[i][1], pts[j][1])] for i, j in segs]).reshape(-1, 4)
    for n, (i, j) in enumerate(segs):
        a, b = pts[i], pts[j]
        inside = (seeds[:, 0] >= boxes[n, 0]) & (seeds[:, 0] <= boxes[n, 1]) & (seeds[:, 1] >= boxes[n, 2]) & (seeds[:, 1] <= boxes[n, 3])
        assert not any(_on_open_segment(pts[k], a, b) for k in np.flatnonzero(inside))
        near = np.flatnonzero((boxes[:, 0] <= boxes[n, 1]) & (boxes[:, 1] >= boxes[n, 0]) & (boxes[:, 2] <= boxes[n, 3]) & (boxes[:, 3] >= boxes[n, 2]))
        for m in near[near > n]:
            c, d = pts[segs[m][0]], pts[segs[m][1]]
            assert not _meet_badly(a, b, c, d), (a, b, c, d)
    # Each original segment is either dropped or covered exactly by output segments, split at
    # the snapped projections of the elements of L ∪ E inside its diametral circle.
    out = {(pts[i], pts[j]) for i, j in segs} | {(pts[j], pts[i]) for i, j in segs}
    originals = []
    for p in features.ridges + features.valleys:
        for u, v in zip(p[:-1].tolist(), p[1:].tolist()):
            if u != v:
                originals.append((tuple(u), tuple(v)))
    originals = list(dict.fromkeys(tuple(sorted(s, key=lambda q: (q[1], q[0]))) for s in originals))
    kept = []
    for a, b in originals:
        g = gcd(abs(b[0] - a[0]), abs(b[1] - a[1]))
        step = ((b[0] - a[0]) // g, (b[1] - a[1]) // g)
        lattice = [(a[0] + k * step[0], a[1] + k * step[1]) for k in range(g + 1)]
        stops = [q for q in lattice if q in set(pts)]
        if a in set(pts) and b in set(pts) and all(s in out for s in zip(stops[:-1], stops[1:])):
            kept.append((a, b, [lattice.index(s) for s in stops], g))
    assert len(originals) - len(kept) == seeding.dropped
    # ... and the output is exactly those pieces: every P lies on its segment.
    pieces = set()
    for a, b, ks, g in kept:
        step = ((b[0] - a[0]) // g, (b[1] - a[1]) // g)
        at = [(a[0] + k * step[0], a[1] + k * step[1]) for k in ks]
        pieces |= {tuple(sorted(s, key=lambda q: (q[1], q[0]))) for s in zip(at[:-1], at[1:])}
    assert pieces == {tuple(sorted((pts[i], pts[j]), key=lambda q: (q[1], q[0]))) for i, j in segs}
    assert set(pts) == extrema | {q for s in pieces for q in s}  # L ∪ E ∪ P, nothing else
    e = extrema | {a for a, _, _, _ in kept} | {b for _, b, _, _ in kept}
    projections = 0
    for a, b, ks, g in kept:
        expect = {0, g}
        for q in e:
            if (2 * q[0] - a[0] - b[0]) ** 2 + (2 * q[1] - a[1] - b[1]) ** 2 < (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2:
                k, _ = _snap(q, a, b)
                if 0 < k < g:
                    projections += 1
                    expect.add(k)
        assert sorted(expect) == ks, (a, b)
    assert projections == seeding.projections


def _hand(peaks=(), pits=(), ridges=(), valleys=()):
    arr = lambda v: np.array(v, dtype=np.int64).reshape(-1, 2)  # noqa: E731
    return tinfit.Features(arr(peaks), arr(pits), [arr(p) for p in ridges], [arr(p) for p in valleys], None, (64, 64))


def test_section44_on_hand_made_cases():
    # A ridge and a valley crossing: the shorter (the valley) is dropped.
    s = tinfit.section44(_hand(ridges=[[(0, 0), (10, 10)]], valleys=[[(0, 10), (6, 4)]]))
    assert s.dropped == 1 and s.seeds.tolist() == [[0, 0], [10, 10]] and s.segments.tolist() == [[0, 1]]
    # An end point on another segment (a T) splits it there; so does a peak exactly on one.
    f = _hand(peaks=[(20, 3)], ridges=[[(0, 20), (10, 20)], [(20, 0), (20, 8)]], valleys=[[(5, 25), (5, 20)]])
    s = tinfit.section44(f)
    check_section44(f, s)
    assert s.dropped == 0
    got = {tuple(map(tuple, s.seeds[list(p)].tolist())) for p in s.segments}
    assert got == {((20, 0), (20, 3)), ((20, 3), (20, 8)), ((0, 20), (5, 20)), ((5, 20), (10, 20)), ((5, 20), (5, 25))}
    # Collinear overlap: equal lengths, the first in (row, column) order stays.
    s = tinfit.section44(_hand(ridges=[[(30, 0), (40, 0)], [(35, 0), (45, 0)]]))
    assert s.dropped == 1 and s.seeds.tolist() == [[30, 0], [40, 0]]
    # A peak near a diagonal segment: its foot (2.5 lattice steps along) rounds up to step 3.
    f = _hand(peaks=[(52, 3)], ridges=[[(50, 0), (56, 6)]])
    s = tinfit.section44(f)
    check_section44(f, s)
    assert [53, 3] in s.seeds.tolist() and s.projections == 1 and len(s.segments) == 2
    # Nothing: empty arrays of the right shapes.
    s = tinfit.section44(_hand())
    assert s.seeds.shape == (0, 2) and s.segments.shape == (0, 2)
    with pytest.raises(tinfit.TinfitError, match="at least 2 vertices"):
        tinfit.section44(_hand(ridges=[[(1, 1)]]))


def test_section44_invariants_on_random_tangles():
    """Random polylines on a small grid: crossings, overlaps, T-junctions, points on segments."""
    rng = np.random.default_rng(5)
    dropped = 0
    for _ in range(40):
        def polyline():
            return [tuple(int(v) for v in rng.integers(0, 24, 2)) for _ in range(int(rng.integers(2, 5)))]

        f = _hand(
            peaks=[tuple(int(v) for v in rng.integers(0, 24, 2)) for _ in range(int(rng.integers(0, 6)))],
            ridges=[polyline() for _ in range(int(rng.integers(1, 6)))],
            valleys=[polyline() for _ in range(int(rng.integers(0, 6)))],
        )
        s = tinfit.section44(f)
        check_section44(f, s)
        dropped += s.dropped
    assert dropped > 20  # the tangles do cross


@pytest.mark.parametrize("case", ["fbm", "jacksboro", "stairs", "segment_tol_3"])
def test_section44_invariants_on_extracted_features(case):
    z, kw = {
        "fbm": (hf.fbm(129, seed=5), {}),
        "jacksboro": (sample_dem("jacksboro_fault_dem.npz")[:160, :200], {}),
        "stairs": (hf.stairs(129), {}),
        "segment_tol_3": (hf.ridged(129, seed=2), {"segment_tol": 3.0}),
    }[case]
    f = tinfit.features(z, **kw)
    s = tinfit.section44(f)
    assert len(s.segments) >= 20
    check_section44(f, s)


# --- GeoJSON, CLI, determinism ---------------------------------------------------------------------


def test_geojson_is_in_world_coordinates_and_round_trips(tmp_path):
    z = sample_dem("jacksboro_fault_dem.npz")[:120, :150].astype(np.float32)
    tf = tinfit.Transform(500000.0, 4100000.0, 30.0, 25.0)
    f = tinfit.features(z, transform=tf)
    path = tmp_path / "f.geojson"
    f.write_geojson(path, z_scale=0.5)
    doc = json.loads(path.read_text())
    assert doc["type"] == "FeatureCollection" and doc["shape"] == [120, 150]
    kinds = [g["properties"]["kind"] for g in doc["features"]]
    assert kinds.count("peak") == len(f.peaks) and kinds.count("pit") == len(f.pits)
    assert kinds.count("ridge") == len(f.ridges) and kinds.count("valley") == len(f.valleys)
    for g in doc["features"]:
        geom, props = g["geometry"], g["properties"]
        cr = [[props["col"], props["row"]]] if geom["type"] == "Point" else props["samples"]
        xyz = [geom["coordinates"]] if geom["type"] == "Point" else geom["coordinates"]
        assert geom["type"] == ("Point" if props["kind"] in ("peak", "pit") else "LineString")
        for (c, r), (x, y, zz) in zip(cr, xyz):
            assert x == 500000.0 + c * 30.0 and y == 4100000.0 - r * 25.0  # exactly
            assert zz == float(z[r, c]) * 0.5
    # The same mapping as the TIN's vertices.
    tin = tinfit.fit(z, tol=20.0, transform=tf)
    x, y = tf.to_world(tin.grid[:, 0], tin.grid[:, 1])
    assert np.array_equal(x, tin.vertices[:, 0]) and np.array_equal(y, tin.vertices[:, 1])
    # Without georeference: Y = H − 1 − row.
    g = tinfit.features(z).to_geojson()
    p = next(q for q in g["features"] if q["geometry"]["type"] == "Point")
    assert p["geometry"]["coordinates"][:2] == [p["properties"]["col"], 119 - p["properties"]["row"]]


def test_the_same_input_gives_the_same_bytes():
    z = sample_dem("jacksboro_fault_dem.npz")
    a = tinfit.features(z).geojson_bytes()
    b = tinfit.features(z.copy()).geojson_bytes()
    assert a == b
    s1, s2 = tinfit.section44(tinfit.features(z)), tinfit.section44(tinfit.features(z))
    assert np.array_equal(s1.seeds, s2.seeds) and np.array_equal(s1.segments, s2.segments)


def run(*args):
    return subprocess.run([sys.executable, "-m", "tinfit.cli", *map(str, args)], capture_output=True, text=True)


def test_cli_features_writes_geojson_deterministically(dem, tmp_path):
    out1, out2 = tmp_path / "a.geojson", tmp_path / "b.geojson"
    r = run("features", dem, "-o", out1, "--pixel-size", 30, "--origin", 1000, 2000, "--z-scale", 2)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("\n") == 1 and "peaks" in r.stderr and "segments" in r.stderr
    r = run("features", dem, "-o", out2, "--pixel-size", 30, "--origin", 1000, 2000, "--z-scale", 2, "--quiet")
    assert r.returncode == 0 and r.stderr == "" and r.stdout == ""
    assert out1.read_bytes() == out2.read_bytes()
    # The file holds what the API gives for the same options.
    f = tinfit.features(hf.fbm(129, seed=1), transform=(1000, 2000, 30, 30))
    assert out1.read_bytes() == f.geojson_bytes(z_scale=2.0)
    r = run("features", dem, "-o", out2, "--filter", "wiener", "--sigma", 2, "--prominence", 50, "--separation", 8, "--segment-tol", 2, "--min-length", 15, "--quiet")
    assert r.returncode == 0, r.stderr
    doc = json.loads(out2.read_text())
    assert doc["options"]["filter"] == "wiener" and doc["options"]["prominence"] == 50.0
    assert doc["options"]["min_length"] == 15.0


def test_cli_features_pixel_size_places_features_where_fit_puts_the_tin(dem, tmp_path):
    # No georeference: --pixel-size keeps the raster on the world origin (y0 = (H − 1)·DY), as for `tinfit fit`.
    out = tmp_path / "f.geojson"
    assert run("features", dem, "-o", out, "--pixel-size", 30, 20, "--quiet").returncode == 0
    points = [g for g in json.loads(out.read_text())["features"] if g["geometry"]["type"] == "Point"]
    assert points
    for g in points:
        c, r = g["properties"]["col"], g["properties"]["row"]
        assert g["geometry"]["coordinates"][:2] == [c * 30.0, (128 - r) * 20.0]


def test_cli_features_errors_are_one_line_exit_2_and_leave_nothing(dem, tmp_path):
    nan = tmp_path / "nan.npy"
    np.save(nan, np.full((8, 8), np.nan, dtype=np.float32))
    garbage = tmp_path / "garbage.tif"
    garbage.write_bytes(b"II*\x00" + b"\x07" * 300)
    out = tmp_path / "out.geojson"
    cases = [
        ([tmp_path / "missing.npy", "-o", out], "no such file"),
        ([garbage, "-o", out], "garbage.tif"),
        ([nan, "-o", out], "every sample is nodata"),
        ([dem, "-o", tmp_path / "out.obj"], "GeoJSON"),
        ([dem, "-o", tmp_path / "nope" / "f.geojson"], "does not exist"),
        ([dem, "-o", out, "--sigma", 0], "sigma"),
        ([dem, "-o", out, "--prominence", -2], "prominence"),
        ([dem, "-o", out, "--filter", "median"], "invalid choice"),
        ([dem, "-o", out, "--pixel-size", -1], "--pixel-size"),
        ([dem, "-o", out, "--min-length", "abc"], "invalid float value"),
    ]
    for args, message in cases:
        r = run("features", *args)
        assert r.returncode == 2, (args, r.stderr)
        assert message in r.stderr and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, (args, r.stderr)
        assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".tinfit-")] == []
    # A failed run keeps a good file.
    assert run("features", dem, "-o", out, "--quiet").returncode == 0
    good = out.read_bytes()
    assert run("features", nan, "-o", out).returncode == 2 and out.read_bytes() == good
