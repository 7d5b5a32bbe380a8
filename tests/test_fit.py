"""Terrain fitting: the error guarantee by the independent oracle, on synthetic and real DEMs."""

import os

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from error_oracle import errors, max_error, triangles_are_ccw


def sample_dem(name):
    import matplotlib

    path = os.path.join(os.path.dirname(matplotlib.__file__), "mpl-data", "sample_data", name)
    with np.load(path) as d:
        return d["elevation"] if "elevation" in d else d["topo"]


FIXTURES = {
    "fbm": lambda: hf.fbm(129, seed=1),
    "ridged": lambda: hf.ridged(129, seed=2),
    "plane": lambda: hf.plane(65),
    "flat": lambda: hf.flat(65),
    "spike": lambda: hf.spike(65),
    "stairs": lambda: hf.stairs(97),
    "strip": lambda: hf.strip(200),
    "strip-vertical": lambda: hf.strip(200, vertical=True),
    "nan-holes": lambda: hf.nan_holes(129, seed=3),
    "white-noise": lambda: hf.white_noise(64, seed=4),
    # Tall thin noise: its triangles are scanned by columns (and its transpose by rows).
    "noise-tall": lambda: np.random.default_rng(5).integers(0, 50, (1500, 9)).astype(np.float32),
    "noise-wide": lambda: np.random.default_rng(5).integers(0, 50, (1500, 9)).astype(np.float32).T.copy(),
}


@pytest.mark.parametrize("name", sorted(FIXTURES))
@pytest.mark.parametrize("frac", [0.001, 0.01, 0.05])
def test_error_within_tolerance(name, frac):
    z = FIXTURES[name]()
    valid = np.isfinite(z)
    tol = max(frac * float(np.nanmax(z) - np.nanmin(z)), 1e-3)
    tin = tinfit.fit(z, tol=tol, strict=True)
    worst = max_error(tin, z, valid)
    assert worst <= tol
    assert tin.report.stop_reason == "tolerance"
    assert abs(tin.report.max_error - worst) <= 1e-9 * max(1.0, worst)
    assert triangles_are_ccw(tin)
    assert tin.report.triangles == len(tin.triangles)


@pytest.mark.parametrize("name,tols", [("jacksboro_fault_dem.npz", [0.5, 2.0, 10.0]), ("topobathy.npz", [1.0, 5.0, 50.0])])
def test_real_dems(name, tols):
    z = sample_dem(name)
    for tol in tols:
        tin = tinfit.fit(z, tol=tol)
        assert max_error(tin, z) <= tol
        assert len(tin.vertices) < z.size


def test_flat_stops_at_two_triangles_and_plane_at_its_corners():
    tin = tinfit.fit(hf.flat(100), tol=0.01)
    assert len(tin.triangles) == 2 and len(tin.vertices) == 4
    tin = tinfit.fit(hf.plane(100), tol=1e-9)
    assert len(tin.vertices) == 4


def test_tiny_tolerance_reproduces_every_sample():
    z = hf.white_noise(20, seed=9)
    tin = tinfit.fit(z, tol=1e-12)
    assert len(tin.vertices) == z.size
    assert max_error(tin, z) == 0.0


def test_nodata_sentinel_and_nan():
    z = hf.nodata_corners(101, seed=5)
    valid = z != -9999.0
    tin = tinfit.fit(z, tol=2.0, nodata=-9999.0)
    assert max_error(tin, z, valid) <= 2.0
    lo, hi = z[valid].min(), z[valid].max()
    assert tin.vertices[:, 2].min() >= lo and tin.vertices[:, 2].max() <= hi
    # No triangle lies wholly over nodata: each covers at least one valid sample.
    has_valid = np.zeros(len(tin.triangles), bool)
    errors(tin, z, valid, per_triangle=has_valid)
    assert has_valid.all()
    holes = hf.nan_holes(101, seed=6)
    tin = tinfit.fit(holes, tol=1.0)
    assert max_error(tin, holes, np.isfinite(holes)) <= 1.0
    assert np.isfinite(tin.vertices).all()


def test_all_nodata_is_an_error():
    with pytest.raises(tinfit.TinfitError, match="every sample is nodata"):
        tinfit.fit(np.full((10, 10), np.nan), tol=1.0)
    with pytest.raises(tinfit.TinfitError, match="every sample is nodata"):
        tinfit.fit(np.full((10, 10), -5.0), tol=1.0, nodata=-5)


def test_budgets_stop_the_refinement():
    z = hf.fbm(129, seed=7)
    tin = tinfit.fit(z, tol=0.01, max_vertices=500, optimize="none")
    assert tin.report.stop_reason == "max_vertices" and len(tin.vertices) == 500
    tin = tinfit.fit(z, tol=0.01, max_triangles=801, optimize="none")
    assert tin.report.stop_reason == "max_triangles" and len(tin.triangles) <= 801
    # The optimizer keeps the error the budget achieved and may end below the budget.
    tin = tinfit.fit(z, tol=0.01, max_vertices=500)
    assert tin.report.stop_reason == "max_vertices" and tin.report.greedy_vertices == 500 >= len(tin.vertices)


def test_world_coordinates_and_z_scale():
    z = hf.fbm(33, seed=8)
    tin = tinfit.fit(z, tol=5.0, transform=(1000.0, 2000.0, 30.0, 20.0), z_scale=2.0)
    assert tin.vertices[:, 0].min() == 1000.0 and tin.vertices[:, 0].max() == 1000.0 + 32 * 30
    assert tin.vertices[:, 1].max() == 2000.0 and tin.vertices[:, 1].min() == 2000.0 - 32 * 20
    assert max_error(tin, z) <= 5.0
    assert triangles_are_ccw(tin)
    d = tinfit.fit(z, tol=5.0)
    assert d.vertices[:, 1].max() == 32.0  # without georeference, y0 = H − 1


def test_vertices_are_the_transform_of_the_grid_bit_for_bit():
    # The core writes the world coordinates (with Transform.to_world_in_place's operations). Expected,
    # written out here from DESIGN §2: X = x0 + (col0 + c)·dx, Y = y0 − (row0 + r)·dy in float64
    # (a halo moves the window's first sample, no georeference puts y0 at H − 1), Z = height ×
    # z_scale of the raster's own sample.
    z = hf.fbm(65, seed=9)
    cases = [
        (dict(transform=(500.3, 900.7, 10.1, 5.3), z_scale=3.0), (500.3, 900.7, 10.1, 5.3), (0, 0)),
        (dict(transform=(0.1, 0.2, 0.3, 0.7), halo=(2, 3, 1, 4), fixed_border=True), (0.1, 0.2, 0.3, 0.7), (2, 1)),
        ({}, (0.0, 64.0, 1.0, 1.0), (0, 0)),
    ]
    for kw, (x0, y0, dx, dy), (top, left) in cases:
        tin = tinfit.fit(z, tol=2.0, **kw)
        c, r = tin.grid[:, 0].astype(np.float64), tin.grid[:, 1].astype(np.float64)
        np.testing.assert_array_equal(tin.vertices[:, 0], x0 + (left + c) * dx)
        np.testing.assert_array_equal(tin.vertices[:, 1], y0 - (top + r) * dy)
        rows, cols = tin.grid[:, 1].astype(np.int64) + top, tin.grid[:, 0].astype(np.int64) + left
        np.testing.assert_array_equal(tin.vertices[:, 2], z[rows, cols].astype(np.float64) * kw.get("z_scale", 1.0))
        assert triangles_are_ccw(tin)


def test_sample_interpolates_the_tin():
    z = hf.fbm(65, seed=10)
    tin = tinfit.fit(z, tol=3.0)
    r, c = np.mgrid[0:65, 0:65]
    s = tin.sample(c.ravel().astype(float), (64 - r).ravel().astype(float)).reshape(65, 65)
    assert np.nanmax(np.abs(s - z)) <= 3.0
    assert np.isnan(tin.sample(-1.0, 5.0))


def test_deterministic():
    z = hf.fbm(129, seed=11)
    a, b = tinfit.fit(z, tol=1.0), tinfit.fit(z, tol=1.0)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.triangles, b.triangles)


@pytest.mark.parametrize(
    "kw,message",
    [
        ({"tol": 0}, "tol: expected a positive number"),
        ({"tol": -1}, "tol: expected a positive number"),
        ({"tol": float("nan")}, "tol: expected a positive number"),
        ({"tol": "x"}, "tol: expected a number"),
        ({"tol": 1, "max_vertices": 3}, "max_vertices: expected at least 4"),
        ({"tol": 1, "max_triangles": 1}, "max_triangles: expected at least 2"),
        ({"tol": 1, "transform": (0, 0, -1, 1)}, "transform"),
    ],
)
def test_bad_options(kw, message):
    with pytest.raises(tinfit.TinfitError, match=message):
        tinfit.fit(hf.fbm(16), **kw)


@pytest.mark.parametrize(
    "z,message",
    [
        (np.zeros((1, 10)), "at least 2×2 samples, got 1×10"),
        (np.zeros(10), "2-D array"),
        (np.array([["a", "b"], ["c", "d"]]), "dtype"),
    ],
)
def test_bad_heights(z, message):
    with pytest.raises(tinfit.TinfitError, match=message):
        tinfit.fit(z, tol=1.0)


def test_integer_inputs_keep_their_values():
    z = sample_dem("jacksboro_fault_dem.npz")
    assert z.dtype == np.int16
    tin = tinfit.fit(z, tol=2.0)
    assert max_error(tin, z) <= 2.0


def test_exact_ties_are_within_tolerance_and_not_refined():
    """Regression: a blanket rounding margin refined every sample exactly tol away, which
    integer DEMs are full of (jacksboro at 2 m: 8 % more vertices than pydelatin)."""
    z = np.zeros((5, 5), dtype=np.int16)
    z[2, 2] = 2
    assert len(tinfit.fit(z, tol=2.0).vertices) == 4
    assert len(tinfit.fit(z, tol=np.nextafter(2.0, 0)).vertices) == 5
    x = np.arange(7.0)
    tilted = np.add.outer(x * 0.1, x * 0.7)  # 0.1 and 0.7 are inexact: rounding everywhere
    tilted[3, 3] += 0.3
    for tol in (0.3, np.nextafter(0.3, 0), np.nextafter(0.3, 1)):
        tin = tinfit.fit(tilted, tol=tol)
        assert max_error(tin, tilted) <= tol


def test_thread_count_does_not_change_the_tin():
    z = hf.fbm(300, seed=12)
    a = tinfit.fit(z, tol=0.5, threads=1)
    b = tinfit.fit(z, tol=0.5, threads=2)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.triangles, b.triangles)


def available_scan_kernels():
    from tinfit import _core

    active = _core.scan_kernel()
    found = []
    for name in ("scalar", "avx2"):
        try:
            found.append(_core.scan_kernel(name))
        except tinfit.TinfitError:
            pass
    _core.scan_kernel(active)
    return found


@pytest.mark.parametrize("case", ["jacksboro", "fbm", "nan-holes", "noise-tall", "noise-wide", "float64"])
def test_every_scan_kernel_gives_the_same_tin_within_tol(case):
    from tinfit import _core

    z, tol = {
        "jacksboro": lambda: (sample_dem("jacksboro_fault_dem.npz"), 2.0),
        "float64": lambda: (hf.fbm(257, seed=6).astype(np.float64) * 1.37, 3.0),
    }.get(case, lambda: (FIXTURES[case](), 1.0))()
    kernels = available_scan_kernels()
    assert "scalar" in kernels
    before = _core.scan_kernel()
    fits = {}
    try:
        for kernel in kernels:
            _core.scan_kernel(kernel)
            for optimize in ("none", "remove"):
                for threads in (1, 2, 4):
                    tin = tinfit.fit(z, tol=tol, optimize=optimize, threads=threads)
                    fits[kernel, optimize, threads] = (tin.vertices.tobytes(), tin.triangles.tobytes())
                    if threads == 1:
                        assert max_error(tin, z, np.isfinite(z)) <= tol, (kernel, optimize)
    finally:
        _core.scan_kernel(before)
    for (kernel, optimize, threads), fit in fits.items():
        assert fit == fits["scalar", optimize, 1], (kernel, optimize, threads)


def test_a_scan_kernel_is_named_or_refused():
    from tinfit import _core

    before = _core.scan_kernel()
    assert before in available_scan_kernels()
    with pytest.raises(tinfit.TinfitError, match="expected auto, scalar or avx2"):
        _core.scan_kernel("sse9")
    assert _core.scan_kernel() == before
    try:
        assert _core.scan_kernel("auto") == available_scan_kernels()[-1]
    finally:
        _core.scan_kernel(before)


def test_progress_draws_a_count_that_never_decreases_and_clears():
    # (It replaced a bar that drew the key of the triangle just split, which moves backwards.)
    import io
    import re
    import time

    from tinfit.fitting.progress import Progress

    counts = iter([100, 300, 200, 250, 900, 50, 1000])

    def poll():
        return next(counts, 1000), "max error 1.5"

    out = io.StringIO()
    shown = Progress(out, enabled=True, interval=0.02)
    with shown.phase("fit", unit="vertices") as phase:
        phase.watch(poll)
        time.sleep(0.3)
    text = out.getvalue()
    drawn = [int(n) for n in re.findall(r"fit: (\d+) vertices \[\d\d:\d\d", text)]
    assert drawn == sorted(drawn) and drawn[-1] == 1000 and 200 not in drawn[drawn.index(300):]
    assert "max error 1.5" in text and text.endswith("\r")  # the line is cleared at the end
    assert shown.seconds["fit"] >= 0.3
    # Off a terminal nothing is drawn.
    quiet = io.StringIO()
    with Progress(quiet).phase("read"):
        pass
    assert quiet.getvalue() == ""


@pytest.mark.parametrize("name", ["fbm", "nan-holes", "white-noise", "stairs", "nodata-corners"])
@pytest.mark.parametrize("frac", [0.0005, 0.02])
def test_report_max_and_rms_match_the_oracle(name, frac):
    # The core counts each sample once (by the triangle that owns it, small triangles by Pick's
    # theorem); the oracle rasterises every triangle on its own: the figures must agree.
    z = FIXTURES[name]() if name in FIXTURES else hf.nodata_corners(97, seed=5)
    nodata = -9999.0 if name == "nodata-corners" else None
    valid = np.isfinite(z) & (z != -9999.0)
    zr = z[valid]
    tol = frac * float(zr.max() - zr.min())
    tin = tinfit.fit(z, tol=tol, nodata=nodata)
    err, _ = errors(tin, np.where(valid, z, 0), valid)
    e = err[valid]
    assert tin.report.valid_samples == int(valid.sum())
    assert tin.report.max_error == pytest.approx(float(e.max()), rel=1e-12, abs=1e-12)
    assert tin.report.rms_error == pytest.approx(float(np.sqrt(np.mean(e * e))), rel=1e-9, abs=1e-12)


def test_progress_reports_the_stage_and_the_removals_live():
    """The core tells a progress display where a fit is (greedy → optimize → measure, never
    back) and how many removals the optimizer has kept, as it keeps them."""
    from tinfit import _core

    z = np.ascontiguousarray(hf.fbm(129, seed=3), np.float32)
    handle = _core.FitProgress()
    assert handle.stage() == ("greedy", 0)
    out = _core.refine_grid(z, tol=5.0, optimize="remove", progress=handle)
    stage, removed = handle.stage()
    assert stage == "measure" and removed == out["report"]["removed"] > 0
    vertices, _ = handle.read()
    assert vertices == out["report"]["greedy_vertices"]  # one loop: the count ends exact
    handle = _core.FitProgress()
    _core.refine_grid(z, tol=5.0, optimize="none", progress=handle)
    assert handle.stage() == ("measure", 0)
