"""The Rust feature extraction against the numpy implementation it replaced
(``tests/landforms_reference/``, an independent oracle): every array of ``tinfit.features`` and
``tinfit.section44`` equal — values, dtypes, shapes, order — and the GeoJSON bytes, on the
synthetic terrains, the real DEMs, nodata, flat and tiny rasters, integer ties and random small
rasters; then step by step (forest, prominence, breaching, thinning, tracing, pruning, the
filters); then what only the core promises: the same bytes on any number of threads, and
errors, never a panic or a hang, on bad input to its entry points."""

import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tinfit
from data_synth import heightfields as hf
from landforms_reference import extract as ref_extract
from landforms_reference import extrema as ref_extrema
from landforms_reference import flow as ref_flow
from landforms_reference import lines as ref_lines
from landforms_reference import seeds as ref_seeds
from landforms_reference import skeleton as ref_skeleton
from landforms_reference import surface as ref_surface
from tinfit import _core
from tinfit.landforms import extrema, flow, lines, skeleton, surface

ARRAYS = ("peaks", "pits", "peak_heights", "pit_heights", "peak_prominence", "pit_prominence")
LISTS = ("ridges", "valleys", "ridge_heights", "valley_heights")


def sample_dem(name):
    import matplotlib

    path = os.path.join(os.path.dirname(matplotlib.__file__), "mpl-data", "sample_data", name)
    with np.load(path) as d:
        return d["elevation"] if "elevation" in d else d["topo"]


def same_array(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")


def assert_same_features(got, want):
    for name in ARRAYS:
        assert same_array(getattr(got, name), getattr(want, name)), name
    for name in LISTS:
        g, w = getattr(got, name), getattr(want, name)
        assert len(g) == len(w), name
        for k, (a, b) in enumerate(zip(g, w)):
            assert same_array(a, b), f"{name}[{k}]"
    assert got.options == want.options
    assert got.shape == want.shape and got.transform == want.transform
    assert got.geojson_bytes() == want.geojson_bytes()


def assert_same_seeding(got, want):
    assert same_array(got.seeds, want.seeds) and same_array(got.segments, want.segments)
    assert (got.dropped, got.projections) == (want.dropped, want.projections)


def check(z, **kw):
    want = ref_extract.extract(z, **kw)
    got = tinfit.features(z, **kw)
    assert_same_features(got, want)
    assert_same_seeding(tinfit.section44(got), ref_seeds.section44(want))
    return got


# --- whole features ------------------------------------------------------------------------------


TERRAINS = {
    "pyramid": lambda: hf.pyramid(129),
    "pyramid_off_centre": lambda: np.pad(hf.pyramid(65), ((10, 40), (30, 5))),
    "cone": lambda: hf.cone(129),
    "inverted_cone": lambda: -hf.cone(129),
    "ridged": lambda: hf.ridged(257, seed=2),
    "ridged_513": lambda: hf.ridged(513, seed=0),
    "fbm": lambda: hf.fbm(257, seed=5),
    "fbm_513": lambda: hf.fbm(513, seed=0),
    "stairs": lambda: hf.stairs(129),
    "terrain": lambda: hf.terrain(257, seed=3),
    "spike": lambda: hf.spike(33),
    "white_noise": lambda: hf.white_noise(129, seed=1),
    "plane": lambda: hf.plane(65),
    "flat": lambda: hf.flat(65),
    "strip": lambda: hf.strip(50),
    "strip_vertical": lambda: hf.strip(50, vertical=True),
    "nan_holes": lambda: hf.nan_holes(257, seed=3),
    "jacksboro": lambda: sample_dem("jacksboro_fault_dem.npz"),
    "topobathy": lambda: sample_dem("topobathy.npz"),
    "jacksboro_float32": lambda: sample_dem("jacksboro_fault_dem.npz").astype(np.float32),
}


@pytest.mark.parametrize("name", sorted(TERRAINS))
def test_features_equal_the_numpy_reference(name):
    check(TERRAINS[name]())


def test_a_sentinel_and_a_window_give_the_reference_features():
    z = hf.nodata_corners(257, seed=1)
    check(z, nodata=-9999.0)
    r = tinfit.Raster(z, nodata=-9999.0)
    assert_same_features(tinfit.features(r), ref_extract.extract(r))
    tf = tinfit.Transform(500000.0, 4100000.0, 30.0, 25.0)
    check(sample_dem("jacksboro_fault_dem.npz")[:120, :150], transform=tf)


@pytest.mark.parametrize(
    "options",
    [
        dict(filter="wiener"),
        dict(filter="none"),
        dict(sigma=3.0),
        dict(sigma=0.1),
        dict(prominence=0.0),
        dict(prominence=50.0, separation=0.0),
        dict(separation=12.5),
        dict(separation=2.0),
        dict(segment_tol=0.0),
        dict(segment_tol=3.0),
        dict(min_length=0.0),
        dict(min_length=40.0),
        dict(min_accumulation=0.0),
        dict(ridge_strength=0.0),
        dict(ridge_strength=1e9),
        dict(lines=False),
    ],
    ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()),
)
def test_every_option_gives_the_reference_features(options):
    check(hf.fbm(129, seed=7), **options)
    check(hf.nan_holes(129, seed=2), **options)


@pytest.mark.parametrize("shape", [(2, 2), (2, 9), (9, 2), (3, 3), (2, 40), (4, 5)])
def test_tiny_rasters(shape):
    rng = np.random.default_rng(sum(shape))
    for z in (np.zeros(shape), rng.normal(size=shape), rng.integers(0, 3, shape).astype(float)):
        check(z)
    z = rng.normal(size=shape)
    z[0, 0] = np.nan
    check(z)


def test_a_raster_of_one_sample_is_refused_as_before():
    for impl in (tinfit.features, ref_extract.extract):
        with pytest.raises(tinfit.TinfitError, match="at least 2×2"):
            impl(np.zeros((1, 1)))
        with pytest.raises(tinfit.TinfitError, match="every sample is nodata"):
            impl(np.full((4, 4), np.nan))


def test_integer_ties_and_plateaus():
    rng = np.random.default_rng(1)
    for _ in range(12):
        h, w = (int(v) for v in rng.integers(8, 40, 2))
        z = rng.integers(0, 4, (h, w)).astype(np.int16)
        check(z, prominence=1.0, min_length=3.0, min_accumulation=2.0, ridge_strength=0.0, sigma=0.5)
        check(z.astype(np.float64), filter="none", prominence=0.5, min_length=2.0, separation=1.5)


@st.composite
def rasters(draw):
    h = draw(st.integers(2, 14))
    w = draw(st.integers(2, 14))
    levels = draw(st.integers(1, 6))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    z = rng.integers(0, levels, (h, w)).astype(np.float64)
    if draw(st.booleans()):
        z[rng.random((h, w)) < draw(st.floats(0.0, 0.5))] = np.nan
    if np.isnan(z).all():
        z[0, 0] = 1.0
    return z


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    z=rasters(),
    filter=st.sampled_from(["gaussian", "none", "wiener"]),
    sigma=st.sampled_from([0.3, 0.8, 1.5]),
    prominence=st.sampled_from([None, 0.0, 0.5, 1.0, 2.0]),
    separation=st.sampled_from([0.0, 1.0, 1.5, 2.0, 5.0]),
    min_length=st.sampled_from([0.0, 1.0, 2.0, 3.5]),
    segment_tol=st.sampled_from([0.0, 0.5, 1.0]),
    ridge_strength=st.sampled_from([None, 0.0, 0.1]),
    min_accumulation=st.sampled_from([None, 0.0, 1.0, 3.0]),
)
def test_random_small_rasters(z, filter, sigma, prominence, separation, min_length, segment_tol, ridge_strength, min_accumulation):
    check(
        z,
        filter=filter,
        sigma=sigma,
        prominence=prominence,
        separation=separation,
        min_length=min_length,
        segment_tol=segment_tol,
        ridge_strength=ridge_strength,
        min_accumulation=min_accumulation,
    )


# --- step by step ---------------------------------------------------------------------------------


def _surfaces():
    """(f, valid) pairs: filtered terrains with and without holes, and integer rasters with ties."""
    rng = np.random.default_rng(4)
    out = []
    for z in (hf.fbm(129, seed=3), hf.nan_holes(129, seed=1), hf.stairs(65)):
        valid = np.isfinite(z)
        out.append((ref_surface.gaussian(np.where(valid, z, 0.0).astype(np.float64), valid, 1.5), valid))
    for _ in range(6):
        h, w = (int(v) for v in rng.integers(2, 30, 2))
        f = rng.integers(0, 4, (h, w)).astype(float)
        valid = rng.random((h, w)) > 0.2
        out.append((np.where(valid, f, np.nan), valid))
    return out


SURFACES = _surfaces()


@pytest.mark.parametrize("k", range(len(SURFACES)))
def test_the_forest_prominence_and_breaching_steps(k):
    f, valid = SURFACES[k]
    up, down = flow.trees(f, valid)
    rup, rdown = ref_flow.trees(f, valid)
    assert same_array(up, rup) and same_array(down, rdown)
    for sign, parent in ((1.0, up), (-1.0, down)):
        g = sign * f
        root = flow.roots(parent)
        assert same_array(root, ref_flow.roots(parent))
        assert same_array(flow.depths(parent), ref_flow.depths(parent))
        s, rs = flow.summits(g, valid, parent, root), ref_flow.summits(g, valid, parent, root)
        assert same_array(s.roots, rs.roots) and same_array(s.prominence, rs.prominence)
        assert same_array(s.merges, np.asarray(rs.merges, dtype=np.int64).reshape(-1, 3))
        for threshold in (0.0, 0.5, 1.0, 3.0, np.inf):
            b = flow.breach(parent, s, threshold)
            assert same_array(b, ref_flow.breach(parent, rs, threshold))
            assert same_array(flow.accumulation(b, valid), ref_flow.accumulation(b, valid))
        for prominence, separation, snap in ((0.0, 0.0, 1), (1.0, 5.0, 2), (0.5, 1.5, 3)):
            got = extrema.select(g, valid, root, s, prominence=prominence, separation=separation, snap=snap)
            want = ref_extrema.select(g, valid, root, rs, prominence=prominence, separation=separation, snap=snap)
            assert all(same_array(a, b) for a, b in zip(got, want))
    assert same_array(extrema.interior(valid), ref_extrema.interior(valid))


@pytest.mark.parametrize("k", range(3))
def test_the_line_steps(k):
    f, valid = SURFACES[k]
    t = ref_surface.ridge_ness(f, valid, 1.5)
    eligible = valid & extrema.interior(valid)
    for sign, parent in zip((1.0, -1.0), flow.trees(f, valid)):
        g = sign * f
        s = flow.summits(g, valid, parent, flow.roots(parent))
        b = flow.breach(parent, s, 1.0)
        acc = flow.accumulation(b, valid)
        child = lines.network(b, eligible, sign * t, acc, threshold=0.5, min_accumulation=10.0)
        assert same_array(child, ref_lines.network(b, eligible, sign * t, acc, threshold=0.5, min_accumulation=10.0))
        mask = np.zeros(f.size, bool)
        mask[child] = True
        mask[b[child]] = True
        mask = mask.reshape(f.shape)
        for area in (0.0, 4.0, 25.0, 1e9):
            assert same_array(skeleton.fill_holes(mask, area), ref_skeleton.fill_holes(mask, area))
        thin = skeleton.thin(mask)
        assert same_array(thin, ref_skeleton.thin(mask))
        for n in (0, 1, 8, 30):
            assert same_array(skeleton.drop_small(thin, n), ref_skeleton.drop_small(thin, n))
        tops = np.unique(b[child])
        tops = tops[b[tops] == tops].tolist()
        chains = skeleton.trace(thin, breaks=tops, rank=g)
        assert chains == ref_skeleton.trace(thin, breaks=tops, rank=g)
        assert skeleton.trace(thin) == ref_skeleton.trace(thin)
        for min_length in (0.0, 5.0, 10.0, 40.0):
            assert lines.prune(chains, f.shape[1], min_length, set(tops)) == ref_lines.prune(chains, f.shape[1], min_length, set(tops))
        for min_length, tol in ((10.0, 1.0), (3.0, 0.0), (20.0, 2.5)):
            got = lines.polylines(b, child, g, eligible, min_length=min_length, segment_tol=tol)
            want = ref_lines.polylines(b, child, g, eligible, min_length=min_length, segment_tol=tol)
            assert len(got) == len(want) and all(same_array(p, q) for p, q in zip(got, want))


def test_thinning_and_tracing_shapes():
    band = np.abs(np.subtract.outer(np.arange(40), np.arange(40))) <= 3
    rect = np.zeros((20, 40), bool)
    rect[5:12, 3:37] = True
    rr, cc = np.mgrid[:30, :30]
    ring = (np.hypot(rr - 15, cc - 15) > 6) & (np.hypot(rr - 15, cc - 15) < 10)
    cross = np.zeros((21, 21), bool)
    cross[10, :] = cross[:, 10] = True
    cross[9:12, 9:12] = True
    rng = np.random.default_rng(0)
    noise = rng.random((60, 60)) < 0.45
    for m in (band, rect, ring, cross, noise, np.ones((5, 5), bool), np.zeros((3, 3), bool)):
        t = skeleton.thin(m)
        assert same_array(t, ref_skeleton.thin(m))
        assert skeleton.trace(t) == ref_skeleton.trace(t)
        assert skeleton.trace(t, breaks=[int(i) for i in np.flatnonzero(t)[::7]]) == ref_skeleton.trace(t, breaks=[int(i) for i in np.flatnonzero(t)[::7]])
        for area in (1.0, 30.0):
            assert same_array(skeleton.fill_holes(m, area), ref_skeleton.fill_holes(m, area))


def test_douglas_peucker_equals_the_reference():
    rng = np.random.default_rng(3)
    polys = [np.cumsum(rng.integers(-3, 4, (int(n), 2)), axis=0) for n in rng.integers(2, 80, 60)]
    polys.append(np.array([[0, 0], [3, 1], [0, 0]]))
    xy = np.vstack(polys)
    starts = np.r_[0, np.cumsum([len(p) for p in polys])]
    for tol in (0.0, 0.5, 1.0, 2.5, 10.0):
        assert same_array(lines.douglas_peucker(xy, starts, tol), ref_lines.douglas_peucker(xy, starts, tol))


def test_filters_noise_and_rounding_are_scipys_and_numpys_to_the_bit():
    rng = np.random.default_rng(8)
    # Heights in float64, as extract() passes them (numpy's float32 arithmetic is not copied).
    cases = [hf.fbm(257, seed=2), hf.nan_holes(129, seed=4), rng.normal(size=(7, 3)) * 1e6, rng.normal(size=(2, 2))]
    for z in (np.asarray(c, dtype=np.float64) for c in cases):
        valid = np.isfinite(z)
        z0 = np.where(valid, z, 0.0)
        assert surface.noise_sigma(z, valid) == ref_surface.noise_sigma(z0, valid)
        for sigma in (0.1, 0.7, 1.5, 4.5):
            assert same_array(surface.gaussian(z0, valid, sigma), ref_surface.gaussian(z0, valid, sigma))
            for name in surface.FILTERS:
                assert same_array(surface.smooth(z, valid, name, sigma, 0.5), ref_surface.smooth(z, valid, name, sigma, 0.5))
        f = ref_surface.gaussian(z0, valid, 1.5)
        assert same_array(surface.ridge_ness(f, valid, 1.5), ref_surface.ridge_ness(f, valid, 1.5))
        gy, gx = np.gradient(np.where(valid, f, 0.0))
        inner = ref_extrema.interior(valid)
        assert surface.mean_slope(f, valid) == (float(np.mean(np.hypot(gx, gy)[inner])) if inner.any() else 0.0)
        for q in (1e-9, 1e-3, 0.5, 3.0):
            assert same_array(surface.quantize(f.copy(), q), np.round(f / q) * q)
    assert surface.noise_gain("gaussian", 1.5) == ref_surface.noise_gain("gaussian", 1.5)
    ties = np.array([[-2.5, -1.5, -0.5, 0.5, 1.5, 2.5, -0.2, 0.2, 2.0**53, -(2.0**52) - 1, np.inf, np.nan]])
    assert same_array(surface.quantize(ties.copy(), 1.0), np.round(ties))


# --- Section 4.4 ------------------------------------------------------------------------------------


def _hand(peaks=(), pits=(), ridges=(), valleys=()):
    arr = lambda v: np.array(v, dtype=np.int64).reshape(-1, 2)  # noqa: E731
    return tinfit.Features(arr(peaks), arr(pits), [arr(p) for p in ridges], [arr(p) for p in valleys], None, (64, 64))


def test_section44_equals_the_reference_on_tangles():
    rng = np.random.default_rng(11)
    for trial in range(150):
        n = 8 if trial % 3 else 40

        def polyline():
            return [tuple(int(v) for v in rng.integers(0, n, 2)) for _ in range(int(rng.integers(2, 6)))]

        f = _hand(
            peaks=[tuple(int(v) for v in rng.integers(0, n, 2)) for _ in range(int(rng.integers(0, 8)))],
            pits=[tuple(int(v) for v in rng.integers(0, n, 2)) for _ in range(int(rng.integers(0, 3)))],
            ridges=[polyline() for _ in range(int(rng.integers(0, 7)))],
            valleys=[polyline() for _ in range(int(rng.integers(0, 7)))],
        )
        assert_same_seeding(tinfit.section44(f), ref_seeds.section44(f))
    # Long segments, coordinates near the limit, integer dtypes other than int64.
    big = 2**30 - 1
    f = _hand(peaks=[(big, 0), (5, 5)], ridges=[[(0, 0), (big, big)], [(0, big), (big, 0)]], valleys=[[(3, 3), (big - 7, big - 9)]])
    assert_same_seeding(tinfit.section44(f), ref_seeds.section44(f))
    f = tinfit.Features(np.array([[3, 4]], np.int32), np.zeros((0, 2), np.uint16), [np.array([[0, 0], [9, 6]], np.uint8)], [], None, (16, 16))
    assert_same_seeding(tinfit.section44(f), ref_seeds.section44(f))


@pytest.mark.parametrize(
    "features, message",
    [
        (_hand(ridges=[[(1, 1)]]), "at least 2 vertices"),
        (tinfit.Features(np.zeros((0, 2), np.int64), np.zeros((0, 2), np.int64), [np.array([[0.5, 1.0], [2.0, 3.0]])], [], None, (8, 8)), "integer"),
        (_hand(peaks=[(-1, 0)]), "0 … 2\\^30"),
        (_hand(ridges=[[(0, 0), (2**30, 5)]]), "0 … 2\\^30"),
        (tinfit.Features(np.zeros((3,), np.int64), np.zeros((0, 2), np.int64), [], [], None, (8, 8)), "peaks"),
    ],
)
def test_section44_refuses_what_the_reference_refused(features, message):
    for impl in (tinfit.section44, ref_seeds.section44):
        with pytest.raises(tinfit.TinfitError, match=message):
            impl(features)


# --- what only the core promises ------------------------------------------------------------------


def test_the_same_bytes_on_any_number_of_threads(tmp_path):
    code = (
        "import sys, numpy as np, tinfit; from data_synth import heightfields as hf; "
        "f = tinfit.features(hf.nan_holes(257, seed=5)); s = tinfit.section44(f); "
        "sys.stdout.buffer.write(f.geojson_bytes() + s.seeds.tobytes() + s.segments.tobytes())"
    )
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    outs = set()
    for n in ("1", "2", "3"):
        env = dict(os.environ, RAYON_NUM_THREADS=n, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
        r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, cwd=root)
        assert r.returncode == 0, r.stderr.decode()
        outs.add(r.stdout)
    assert len(outs) == 1


def test_bad_input_to_the_core_is_an_error_not_a_panic_or_a_hang():
    cycle = np.array([1, 2, 0, 3], np.int64)
    for fn, args in [
        (_core.landform_roots, (cycle,)),
        (_core.landform_depths, (cycle,)),
        (_core.landform_accumulation, (cycle, np.ones(4, bool))),
        (_core.landform_roots, (np.array([0, 7], np.int64),)),
        (_core.landform_roots, (np.array([0, -1], np.int64),)),
        (_core.landform_accumulation, (np.arange(3), np.ones(2, bool))),
        (_core.landform_breach, (np.arange(4), np.array([3]), np.array([0.0]), np.array([[3, 0, 9]]), 1.0)),
        (_core.landform_trees, (np.zeros((3, 3)), np.ones((2, 3), bool))),
        (_core.landform_gaussian, (np.zeros((3, 3)), np.ones(7) / 7)),
        (_core.landform_gaussian, (np.zeros((9, 9)), np.ones(2) / 2)),
        (_core.landform_douglas_peucker, (np.zeros((4, 2)), np.array([0, 5]), 1.0)),
        (_core.landform_prune, (np.array([0, 1]), np.array([0, 3]), 4, 1.0, np.zeros(0, np.int64))),
        (_core.landform_prune, (np.array([0, 1]), np.array([0, 2]), 0, 1.0, np.zeros(0, np.int64))),
        (_core.section44, (np.zeros((0, 2), np.int64), np.zeros((2, 2), np.int64), np.array([0, 3]), np.zeros(1, np.uint8))),
        (_core.section44, (np.zeros((0, 2), np.int64), np.zeros((2, 2), np.int64), np.array([0, 2]), np.zeros(2, np.uint8))),
    ]:
        with pytest.raises(tinfit.TinfitError):
            fn(*args)
    with pytest.raises(tinfit.TinfitError):
        flow.breach(cycle, flow.Summits(np.array([3]), np.array([0.0]), np.array([[3, 0, 1]])), 1.0)
    with pytest.raises(tinfit.TinfitError, match="C-contiguous"):
        _core.landform_trees(np.zeros((4, 4))[:, ::2], np.ones((4, 2), bool))
    # A per-sample array of the wrong length names itself and both lengths.
    f, valid, ok = np.zeros((4, 5)), np.ones((4, 5), bool), np.zeros(20, np.int64)
    for fn, args, name in [
        (_core.landform_summits, (f, valid, ok[:19], ok), "parent"),
        (_core.landform_summits, (f, valid, ok, ok[:3]), "root"),
        (_core.landform_network, (ok, valid, f, np.zeros(7), 0.5, 1.0), "acc"),
        (_core.landform_polylines, (ok[:5], ok[:0], f, valid), "parent"),
    ]:
        kw = {"min_length": 1.0, "segment_tol": 0.5} if fn is _core.landform_polylines else {}
        with pytest.raises(tinfit.TinfitError, match=rf"^{name}: expected one value per sample \(20\), got \d+$"):
            fn(*args, **kw)


def test_every_binding_releases_the_gil_and_catches_panics():
    """Each #[pyfunction] of the features' bindings runs its work through `detached` (the GIL
    released, a panic turned into InternalError): read from the source the extension is built
    from."""
    import re
    from pathlib import Path

    src = (Path(__file__).resolve().parent.parent / "crates" / "tinfit-py" / "src" / "landforms.rs").read_text()
    bodies = src.split("#[pyfunction]")[1:]
    assert len(bodies) >= 20
    for body in bodies:
        name = re.search(r"fn (\w+)", body).group(1)
        assert "detached(py, " in body.split("\n}\n")[0], name
