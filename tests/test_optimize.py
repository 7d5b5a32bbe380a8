"""The optimizer after the greedy fit (``optimize="remove"`` / ``"relocate"``), end to end.

Every level is checked by the independent oracles: the error oracle (tests/error_oracle.py: every
valid sample covered and within tol) and the exact in-circle check (tests/exact_oracle.py: every
interior edge locally Delaunay), on the synthetic fixtures, both real DEMs of matplotlib's sample
data and random small rasters full of ties; plus the vertex count against the greedy TIN, the
budgets, fixed borders, feature edges, thread counts, and the tiles / CLI / TOML paths.
"""

import json
import logging
import os
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import tinfit
from data_synth import heightfields as hf
from tinfit import _core
from error_oracle import errors, grid_coords, max_error, triangles_are_ccw
from exact_oracle import check_delaunay, incircle
from mesh_merge import merge_exact
from test_feature_fit import chain_breaks, vertex_set
from test_tiles import _geotiff, check_watertight, cli, load_obj
from tinfit.fitting.fit import DEFAULT_OPTIMIZE, OPTIMIZE_LEVELS
from tinfit.tiles.plan import plan

OPTIMIZED = ("remove", "relocate")


def sample_dem(name):
    import matplotlib.cbook

    with np.load(matplotlib.cbook.get_sample_data(name, asfileobj=False)) as d:
        return d["elevation"] if "elevation" in d else d["topo"]


# name -> (heights, nodata sentinel)
FIXTURES = {
    "fbm": lambda: (hf.fbm(97, seed=1), None),
    "ridged": lambda: (hf.ridged(97, seed=2), None),
    "plane": lambda: (hf.plane(65), None),
    "flat": lambda: (hf.flat(65), None),
    "spike": lambda: (hf.spike(65), None),
    "stairs": lambda: (hf.stairs(97), None),
    "strip": lambda: (hf.strip(129), None),
    "strip-vertical": lambda: (hf.strip(129, vertical=True), None),
    "nan-holes": lambda: (hf.nan_holes(97, seed=3), None),
    "nodata-corners": lambda: (hf.nodata_corners(97, seed=5), -9999.0),
    "white-noise": lambda: (hf.white_noise(65, seed=4), None),
}


def valid_of(z, nodata=None):
    v = np.isfinite(z)
    return v if nodata is None else v & (z != nodata)


def tol_for(z, valid, frac):
    zr = np.asarray(z, dtype=np.float64)[valid]
    return max(frac * float(zr.max() - zr.min()), 1e-3)


def non_delaunay_edges(tin, skip=()) -> list:
    """Interior edges (shared by two output triangles) whose opposite vertex lies strictly
    inside the other triangle's circumcircle: exact integer in-circle tests on the grid
    samples, (column, −row) so that the TIN's counter-clockwise triangles stay so. Edges in
    ``skip`` (constrained ones) are not tested."""
    pts = [(int(c), -int(r)) for c, r in grid_coords(tin).tolist()]
    opposite = {}
    for a, b, c in np.asarray(tin.triangles, dtype=np.int64).tolist():
        opposite[(a, b)], opposite[(b, c)], opposite[(c, a)] = c, a, b
    skip = {(min(u, v), max(u, v)) for u, v in skip}
    bad = []
    for (u, v), w in opposite.items():
        if u < v and (v, u) in opposite and (u, v) not in skip:
            if incircle(pts[u], pts[v], pts[w], pts[opposite[(v, u)]]) > 0:
                bad.append((u, v))
    return bad


def check_delaunay_tin(tin) -> None:
    """The full exact check of a TIN that covers its rectangle (no nodata): CCW, edges used
    once each way, every interior edge locally Delaunay, Lemma 1's counts, no unused vertex."""
    assert non_delaunay_edges(tin) == []
    cr = grid_coords(tin)
    check_delaunay(np.column_stack([cr[:, 0], -cr[:, 1]]), tin.triangles, expect_vertices=range(len(cr)))


def exact_worst(tin, z, valid, floor: float) -> Fraction:
    """The exact largest |z − TIN| (rational arithmetic) over the valid samples whose oracle
    error is at least ``floor``: the float64 oracle may round one sample an ulp up in one TIN
    and down in another, so comparing two TINs' worst errors needs the exact values."""
    err, covered = errors(tin, z, valid)
    assert covered[valid].all()
    cr = grid_coords(tin)
    p = cr[np.asarray(tin.triangles, dtype=np.int64)]  # (m, 3, 2)
    zv = tin.vertices[:, 2] / tin.z_scale
    best = Fraction(0)
    for r, c in zip(*np.nonzero(valid & (np.nan_to_num(err, nan=-1.0) >= floor))):
        w = [(p[:, j, 0] - p[:, i, 0]) * (r - p[:, i, 1]) - (p[:, j, 1] - p[:, i, 1]) * (c - p[:, i, 0]) for i, j in ((1, 2), (2, 0), (0, 1))]
        same_sign = ((w[0] >= 0) & (w[1] >= 0) & (w[2] >= 0)) | ((w[0] <= 0) & (w[1] <= 0) & (w[2] <= 0))
        inside = same_sign & (w[0] + w[1] + w[2] != 0)
        k = int(np.flatnonzero(inside)[0])  # any triangle holding the sample: exact values agree on edges
        corners = np.asarray(tin.triangles[k], dtype=np.int64)
        val = sum(int(wi[k]) * Fraction(float(zv[v])) for wi, v in zip(w, corners)) / sum(int(wi[k]) for wi in w)
        best = max(best, abs(Fraction(float(z[r, c])) - val))
    return best


def assert_greedy_count(report, greedy, shape, nodata=False) -> None:
    """The report's greedy vertex count against the greedy TIN's (``optimize="none"``). One
    refinement loop: equal. By blocks (a raster big enough for two), the count is the blocks'
    greedy fits before their optimizers, seam vertices included, which the greedy TIN's seam
    clean-up partly removes: within 2 % of it (jacksboro at tol 20 in blocks of 128²: 1.5 %); and
    removed = greedy − kept all the same."""
    if _core.fit_blocks(*shape) == _core.fit_blocks(*shape, optimize=report.optimize) == 1:
        assert report.greedy_vertices == len(greedy.vertices), (report.optimize, report.greedy_vertices)
        return
    assert abs(report.greedy_vertices - len(greedy.vertices)) <= 0.02 * len(greedy.vertices) + 8, report
    if not nodata and report.optimize != "none":
        assert report.removed == report.greedy_vertices - report.vertices, report


def assert_within_tol(tin, z, valid, tol) -> float:
    """Every valid sample covered and within ``tol`` (the oracle's worst error is returned).
    Where the float64 oracle reads a sample above tol, the exact error decides: a sample
    exactly tol away (integer heights, an inexact tol such as 0.1) can come out an ulp or
    three above it by the oracle's own rounding, as it does for the greedy TIN."""
    z = np.where(valid, z, 0)
    worst = max_error(tin, z, valid)
    if worst > tol:
        exact = exact_worst(tin, z, valid, tol)
        assert exact <= Fraction(tol), f"error {float(exact)} (exact) > tol {tol}"
    return worst


def border_set(tin, shape) -> set:
    h, w = shape
    return {(c, r) for c, r in vertex_set(tin) if c in (0, w - 1) or r in (0, h - 1)}


# --- the error guarantee and the Delaunay property -----------------------------------------


def test_the_delaunay_check_can_fail():
    # A kite on the grid: the diagonal A–C leaves D inside the circle through A, B, C.
    vertices = np.array([[0.0, 1, 0], [2, 2, 0], [4, 1, 0], [2, 0, 0]])  # A, B, C, D (world)
    tf = tinfit.Transform.default(3)
    wrong = tinfit.Tin(vertices, np.array([[0, 2, 1], [0, 3, 2]]), None, None, tf)
    right = tinfit.Tin(vertices, np.array([[0, 3, 1], [3, 2, 1]]), None, None, tf)
    assert triangles_are_ccw(wrong) and triangles_are_ccw(right)
    assert non_delaunay_edges(wrong) == [(0, 2)] and non_delaunay_edges(right) == []


@pytest.mark.parametrize("name", sorted(FIXTURES))
@pytest.mark.parametrize("frac", [0.002, 0.03])
def test_every_level_is_within_tol_and_delaunay_on_the_fixtures(name, frac):
    z, nodata = FIXTURES[name]()
    valid = valid_of(z, nodata)
    tol = tol_for(z, valid, frac)
    greedy = None
    for level in OPTIMIZE_LEVELS:
        tin = tinfit.fit(z, tol=tol, nodata=nodata, optimize=level, strict=True)
        r = tin.report
        if level == "none":
            greedy = tin
            assert r.greedy_vertices == r.vertices and r.removed == 0 and r.relocated == 0
        assert r.optimize == level and r.stop_reason == "tolerance"
        assert_greedy_count(r, greedy, z.shape, nodata=nodata is not None)
        assert len(tin.vertices) == r.vertices <= len(greedy.vertices) * (1 if _core.fit_blocks(*z.shape) == _core.fit_blocks(*z.shape, optimize=level) == 1 else 1.01), (name, level)
        assert r.removed == len(greedy.vertices) - len(tin.vertices), (name, level)
        assert set(r.phase_seconds) == {"greedy", "optimize", "measure"}
        worst = assert_within_tol(tin, z, valid, tol)  # also: every valid sample covered
        assert r.max_error <= tol and r.max_error == pytest.approx(worst, rel=1e-9, abs=1e-12)
        assert triangles_are_ccw(tin) and r.triangles == len(tin.triangles)
        assert non_delaunay_edges(tin) == [], (name, level)


def test_the_optimizer_removes_vertices_where_there_is_slack():
    # The checks above could pass with an optimizer that does nothing: here it must work.
    z = hf.fbm(97, seed=1)
    tol = tol_for(z, np.isfinite(z), 0.01)
    tins = {level: tinfit.fit(z, tol=tol, optimize=level) for level in OPTIMIZE_LEVELS}
    n = {level: len(tin.vertices) for level, tin in tins.items()}
    assert n["relocate"] <= n["remove"] < n["none"]
    r = tins["relocate"].report
    assert r.relocated > 0 and 1 <= r.optimize_rounds <= 8  # MAX_ROUNDS in the core
    assert tins["remove"].report.optimize_rounds == 0 and tins["remove"].report.relocated == 0


@pytest.mark.parametrize("name", ["fbm", "ridged", "stairs", "spike", "plane", "strip", "white-noise"])
@pytest.mark.parametrize("level", OPTIMIZED)
def test_exact_oracle_on_meshes_without_nodata(name, level):
    z, _ = FIXTURES[name]()
    tol = tol_for(z, np.isfinite(z), 0.03)
    check_delaunay_tin(tinfit.fit(z, tol=tol, optimize=level))


@pytest.mark.parametrize("name,tols", [("jacksboro_fault_dem.npz", [4.0, 20.0]), ("topobathy.npz", [1.0, 50.0])])
def test_real_dems_on_every_level(name, tols):
    z = sample_dem(name)
    for tol in tols:
        greedy = tinfit.fit(z, tol=tol, optimize="none")
        for level in OPTIMIZE_LEVELS:
            tin = greedy if level == "none" else tinfit.fit(z, tol=tol, optimize=level)
            assert_within_tol(tin, z, np.ones(z.shape, bool), tol)
            assert_greedy_count(tin.report, greedy, z.shape)
            assert len(tin.vertices) <= len(greedy.vertices)
            assert non_delaunay_edges(tin) == [], (name, tol, level)


def test_strict_checks_every_level_on_a_real_dem():
    z = sample_dem("topobathy.npz")
    for level in OPTIMIZE_LEVELS:
        tin = tinfit.fit(z, tol=5.0, optimize=level, strict=True)
        assert_within_tol(tin, z, np.ones(z.shape, bool), 5.0)


# --- random small rasters --------------------------------------------------------------------


@st.composite
def small_rasters(draw):
    """(heights, tol): integer heights full of ties, NaN holes, planes, one spike, 2×N / N×2."""
    kind = draw(st.sampled_from(["ties", "holes", "plane", "spike", "row-strip", "column-strip"]))
    if kind == "row-strip":
        shape = (2, draw(st.integers(2, 40)))
    elif kind == "column-strip":
        shape = (draw(st.integers(2, 40)), 2)
    else:
        shape = (draw(st.integers(2, 13)), draw(st.integers(2, 13)))
    if kind in ("ties", "row-strip", "column-strip"):
        z = draw(arrays(st.sampled_from([np.int16, np.float32, np.float64]), shape, elements=st.integers(0, 3)))
    elif kind == "holes":
        z = draw(arrays(np.float64, shape, elements=st.sampled_from([0.0, 1.0, 2.0, 3.0, 0.5, np.nan])))
        assume(np.isfinite(z).any())
    elif kind == "plane":
        gx, gy = draw(st.sampled_from([0.0, 0.5, 1.0, -2.0, 0.1])), draw(st.sampled_from([0.0, 0.25, -1.0, 0.7]))
        r, c = np.mgrid[0 : shape[0], 0 : shape[1]]
        z = 100.0 + gx * c + gy * r
    else:
        z = np.zeros(shape)
        z[draw(st.integers(0, shape[0] - 1)), draw(st.integers(0, shape[1] - 1))] = draw(st.sampled_from([1.0, 3.0, 500.0]))
    tol = draw(st.sampled_from([1e-3, 0.25, 0.5, 1.0, 2.0]))
    return z, tol


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_rasters())
@example((np.array([[np.nan, 0.0], [np.nan, np.nan]]), 1e-3))  # see the test below
def test_random_rasters_every_level_within_tol_and_no_more_vertices(case):
    z, tol = case
    valid = np.isfinite(z)
    greedy = tinfit.fit(z, tol=tol, strict=True, optimize="none")
    for level in OPTIMIZE_LEVELS:
        tin = greedy if level == "none" else tinfit.fit(z, tol=tol, optimize=level, strict=True)
        assert_within_tol(tin, z, valid, tol)
        assert_greedy_count(tin.report, greedy, z.shape)
        assert len(tin.vertices) <= len(greedy.vertices), level
        assert non_delaunay_edges(tin) == [], level


def test_greedy_vertices_is_the_vertex_count_of_the_greedy_tin_when_nodata_drops_a_corner():
    # One valid sample: the triangle over nodata alone is dropped, and with it a corner that
    # no other triangle holds. The greedy TIN (optimize="none") then has 3 vertices; its report
    # and every optimized report must say 3 greedy vertices too (and removed = greedy − kept).
    z = np.array([[np.nan, 0.0], [np.nan, np.nan]])
    greedy = tinfit.fit(z, tol=1e-3, optimize="none")
    assert len(greedy.vertices) == greedy.report.vertices == 3
    for level in OPTIMIZE_LEVELS:
        r = tinfit.fit(z, tol=1e-3, optimize=level).report
        assert r.greedy_vertices == len(greedy.vertices), (level, r.greedy_vertices)
        assert r.removed == r.greedy_vertices - r.vertices, level


# --- budgets, fixed borders, features --------------------------------------------------------


@pytest.mark.parametrize("budget", [{"max_vertices": 12}, {"max_vertices": 300}, {"max_vertices": 2000}, {"max_triangles": 500}])
def test_a_budget_is_kept_and_the_error_never_grows(budget):
    z = hf.fbm(129, seed=7)
    tol = 0.01  # far below what the budget allows
    greedy = tinfit.fit(z, tol=tol, **budget, optimize="none")
    assert greedy.report.stop_reason == next(iter(budget))
    valid = np.ones(z.shape, bool)
    greedy_error = max_error(greedy, z)
    for level in OPTIMIZED:
        tin = tinfit.fit(z, tol=tol, optimize=level, strict=True, **budget)
        assert len(tin.vertices) <= budget.get("max_vertices", len(greedy.vertices))
        assert len(tin.triangles) <= budget.get("max_triangles", len(greedy.triangles))
        assert len(tin.vertices) <= len(greedy.vertices)
        floor = min(greedy_error, max_error(tin, z)) * (1 - 1e-9)
        assert exact_worst(tin, z, valid, floor) <= exact_worst(greedy, z, valid, floor), (budget, level)
        assert non_delaunay_edges(tin) == []


@pytest.mark.parametrize("name", ["fbm", "ridged", "nan-holes", "nodata-corners", "stairs"])
def test_fixed_border_vertices_never_move(name):
    z, nodata = FIXTURES[name]()
    valid = valid_of(z, nodata)
    tol = tol_for(z, valid, 0.01)
    greedy = tinfit.fit(z, tol=tol, nodata=nodata, fixed_border=True, optimize="none")
    border = border_set(greedy, z.shape)
    assert len(border) >= 4
    for level in OPTIMIZED:
        tin = tinfit.fit(z, tol=tol, nodata=nodata, fixed_border=True, optimize=level, strict=True)
        assert border_set(tin, z.shape) == border, (name, level)
        assert_within_tol(tin, z, valid, tol)
        assert len(tin.vertices) <= len(greedy.vertices)
        assert non_delaunay_edges(tin) == []


@pytest.mark.parametrize("name,size,tol", [("pyramid", 129, 1.0), ("ridged", 161, 8.0), ("nan_holes", 129, 5.0)])
def test_features_stay_chains_of_edges_on_every_level(name, size, tol):
    from tinfit.landforms.extract import extract
    from tinfit.landforms.seeds import section44

    z = getattr(hf, name)(size)
    valid = np.isfinite(z)
    seeds, segments = section44(extract(z))
    pairs = [(seeds[i], seeds[j]) for i, j in segments.tolist()]
    if name != "nan_holes":
        assert pairs, "no ridge segments to keep"
    greedy = tinfit.fit(z, tol=tol, features="ridges", optimize="none")
    for level in OPTIMIZE_LEVELS:
        tin = tinfit.fit(z, tol=tol, features="ridges", optimize=level, strict=True)
        assert chain_breaks(tin, pairs) == [], level
        verts = vertex_set(tin)
        assert all(tuple(p) in verts for p in seeds.tolist()), "a feature seed was removed"
        assert_within_tol(tin, z, valid, tol)
        assert len(tin.vertices) <= len(greedy.vertices)
        constrained = tin.extras.get("constrained", np.zeros((0, 2), int))
        assert non_delaunay_edges(tin, skip=np.asarray(constrained).tolist()) == [], level


# --- determinism -------------------------------------------------------------------------------


@pytest.mark.parametrize("level", OPTIMIZE_LEVELS)
def test_thread_count_does_not_change_a_byte(level):
    for z, tol in [(hf.fbm(300, seed=12), 20.0), (hf.nan_holes(257, seed=9), 8.0), (sample_dem("jacksboro_fault_dem.npz"), 10.0)]:
        one = tinfit.fit(z, tol=tol, optimize=level, threads=1)
        two = tinfit.fit(z, tol=tol, optimize=level, threads=2)
        again = tinfit.fit(z, tol=tol, optimize=level, threads=2)
        for t in (two, again):
            assert one.vertices.tobytes() == t.vertices.tobytes(), level
            assert one.triangles.tobytes() == t.triangles.tobytes(), level
            assert (one.report.removed, one.report.relocated) == (t.report.removed, t.report.relocated)


# --- tiles and batches -------------------------------------------------------------------------


def tiles_dem(tmp_path):
    h, w = 97, 130
    z = hf.fbm(130, seed=21)[:h, :w].copy()
    z[40:47, 60:70] = np.nan  # a hole across a seam
    src = tmp_path / "dem.npy"
    np.save(src, z)
    return src, z


def tile_files(out) -> dict:
    return {n: (out / n).read_bytes() for n in sorted(os.listdir(out)) if n.endswith(".obj")}


def check_tiles(out, z, size, tol, level):
    h, w = z.shape
    valid = np.isfinite(z)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["options"].get("optimize", "none") == level
    per_tile = {n: load_obj(out / n) for n in tile_files(out)}
    verts, faces, _ = merge_exact(per_tile)
    check_watertight(verts, faces, (0.0, float(w - 1)), (0.0, float(h - 1)))
    for t, e in zip(plan(h, w, size), manifest["tiles"]):
        assert e["status"] == "ok" and e["max_error"] <= tol
        v, f = per_tile[e["file"]]
        win, ok = z[t.window.slices], valid[t.window.slices]
        tin = tinfit.Tin(v, f, None, None, tinfit.Transform(float(t.window.col0), float(h - 1 - t.window.row0), 1.0, 1.0))
        assert_within_tol(tin, win, ok, tol)
    whole = tinfit.Tin(verts, faces, None, None, tinfit.Transform.default(h))
    assert_within_tol(whole, z, valid, tol)
    return sum(e["vertices"] for e in manifest["tiles"])


def test_tiles_are_watertight_and_identical_across_workers_and_dask(tmp_path):
    distributed = pytest.importorskip("distributed")
    src, z = tiles_dem(tmp_path)
    size, tol = 32, 3.0
    assert cli("tiles", src, "--tol", tol, "--tile-size", size, "-o", tmp_path / "none", "--workers", 2, "--optimize", "none").returncode == 0
    greedy = check_tiles(tmp_path / "none", z, size, tol, "none")
    runs = {}
    for level in OPTIMIZED:
        for n in (1, 2):
            out = tmp_path / f"{level}{n}"
            r = cli("tiles", src, "--tol", tol, "--tile-size", size, "-o", out, "--workers", n, "--optimize", level, "--quiet")
            assert r.returncode == 0, r.stderr
            runs[level, n] = tile_files(out)
        assert runs[level, 1] == runs[level, 2], level
        assert check_tiles(tmp_path / f"{level}1", z, size, tol, level) < greedy
        assert runs[level, 1] != tile_files(tmp_path / "none")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
        dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
    ) as cluster:
        for level in OPTIMIZED:
            out = tmp_path / f"dask-{level}"
            r = cli("tiles", src, "--tol", tol, "--tile-size", size, "-o", out, "--optimize", level, "--scheduler", cluster.scheduler_address)
            assert r.returncode == 0, r.stderr
            assert tile_files(out) == runs[level, 1], level


def test_resume_never_reuses_tiles_of_another_level(tmp_path):
    src, _ = tiles_dem(tmp_path)
    out, fresh = tmp_path / "t", tmp_path / "fresh"
    base = ("tiles", src, "--tol", 3, "--tile-size", 32, "--workers", 1, "--quiet")
    assert cli(*base, "-o", fresh, "--optimize", "relocate").returncode == 0
    assert cli(*base, "-o", out, "--optimize", "none").returncode == 0  # greedy only: no optimize recorded
    assert "optimize" not in json.loads((out / "manifest.json").read_text())["options"]
    greedy = tile_files(out)
    assert cli(*base, "-o", tmp_path / "default").returncode == 0  # the default level is recorded
    assert json.loads((tmp_path / "default" / "manifest.json").read_text())["options"]["optimize"] == "remove"
    assert cli(*base, "-o", out, "--optimize", "relocate").returncode == 0
    assert tile_files(out) == tile_files(fresh) != greedy
    first = {n: os.stat(out / n).st_mtime_ns for n in greedy}
    assert cli(*base, "-o", out, "--optimize", "relocate").returncode == 0  # same level: all skipped
    assert {n: os.stat(out / n).st_mtime_ns for n in greedy} == first
    assert cli(*base, "-o", out, "--optimize", "none").returncode == 0  # back to greedy: rewritten
    assert tile_files(out) == greedy


def test_seamed_tiles_fit_the_same_optimized_tins(tmp_path):
    # Vertex normals run in two phases (seams.py): the tiles hold the same TINs as a plain run.
    src, _ = tiles_dem(tmp_path)
    base = ("tiles", src, "--tol", 3, "--tile-size", 32, "--workers", 2, "--optimize", "remove", "--quiet")
    assert cli(*base, "-o", tmp_path / "plain").returncode == 0
    assert cli(*base, "-o", tmp_path / "normals", "--normals").returncode == 0
    for name, data in tile_files(tmp_path / "plain").items():
        lines = (tmp_path / "normals" / name).read_text().splitlines()
        v = [ln for ln in lines if ln.startswith("v ")]
        assert v == [ln for ln in data.decode().splitlines() if ln.startswith("v ")], name
        assert any(ln.startswith("vn ") for ln in lines)


def test_batch_job_file_takes_optimize(tmp_path):
    # Two georeferenced files on one sample grid, sharing a column: they meet exactly.
    z = hf.fbm(61, seed=7)
    cell, x0, y0 = 30.0, 400000.0, 4500000.0
    _geotiff(tmp_path / "west.tif", z[:, :31], x0, y0, cell)
    _geotiff(tmp_path / "east.tif", z[:, 30:], x0 + 30 * cell, y0, cell)
    job = tmp_path / "job.toml"
    job.write_text('inputs = ["west.tif", "east.tif"]\ntol = 3.0\noptimize = "relocate"\n')
    r = cli("batch", job, "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert m["options"]["optimize"] == "relocate"
    flag = cli("batch", tmp_path / "west.tif", tmp_path / "east.tif", "--tol", 3, "--optimize", "relocate", "-o", tmp_path / "flag")
    assert flag.returncode == 0, flag.stderr
    assert tile_files(tmp_path / "out") == tile_files(tmp_path / "flag")
    plain = cli("batch", job, "--optimize", "none", "-o", tmp_path / "plain")  # the flag wins over the job
    assert plain.returncode == 0 and "optimize" not in json.loads((tmp_path / "plain" / "manifest.json").read_text())["options"]
    assert sum(e["vertices"] for e in m["tiles"]) < sum(len(load_obj(tmp_path / "plain" / n)[0]) for n in ("west.obj", "east.obj"))
    verts, faces, _ = merge_exact({n: load_obj(tmp_path / "out" / n) for n in ("west.obj", "east.obj")})
    xs = (x0 + cell / 2, x0 + cell / 2 + 60 * cell)
    ys = (y0 - cell / 2 - 60 * cell, y0 - cell / 2)
    check_watertight(verts, faces, xs, ys)
    bad = tmp_path / "bad.toml"
    bad.write_text('inputs = ["west.tif"]\ntol = 1\noptimize = "all"\n')
    r = cli("batch", bad, "-o", tmp_path / "out2")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "--optimize" in r.stderr and "none, remove, relocate" in r.stderr
    assert not (tmp_path / "out2").exists()


# --- the command line --------------------------------------------------------------------------


def test_cli_optimize_and_its_report(dem, tmp_path):
    z = np.load(dem)
    out, rep = tmp_path / "t.obj", tmp_path / "r.json"
    r = cli(dem, "--tol", 20, "-o", out, "--optimize", "remove", "--report", rep)
    assert r.returncode == 0, r.stderr
    assert "optimize remove" in r.stderr
    report = json.loads(rep.read_text())
    assert report["optimize"] == "remove" and report["options"]["optimize"] == "remove"
    assert set(report["phase_seconds"]) == {"greedy", "optimize", "measure"}
    greedy = tinfit.fit(z, tol=20.0, optimize="none")
    assert report["greedy_vertices"] > report["vertices"]
    assert_greedy_count(tinfit.fit(z, tol=20.0, optimize="remove").report, greedy, z.shape)
    assert report["removed"] == report["greedy_vertices"] - report["vertices"]
    v, f = load_obj(out)
    assert len(v) == report["vertices"]
    assert_within_tol(tinfit.Tin(v, f, None, None, tinfit.Transform.default(129)), z, np.ones(z.shape, bool), 20.0)
    # Without the flag, the report says the fit's default level, among the resolved options too
    # (and the options as given do not name it).
    r = cli(dem, "--tol", 20, "-o", tmp_path / "d.obj", "--report", tmp_path / "d.json", "--quiet")
    assert r.returncode == 0 and r.stderr == ""
    default = json.loads((tmp_path / "d.json").read_text())
    assert default["optimize"] == DEFAULT_OPTIMIZE and default["options"]["optimize"] == DEFAULT_OPTIMIZE
    assert "optimize" not in default["given"]


def test_cli_toml_optimize(dem, tmp_path):
    cfg = tmp_path / "preset.toml"
    cfg.write_text('tol = 20.0\noptimize = "relocate"\n')
    r = cli(dem, "--config", cfg, "-o", tmp_path / "a.obj", "--report", tmp_path / "a.json")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "a.json").read_text())["optimize"] == "relocate"
    r = cli(dem, "--config", cfg, "--optimize", "none", "-o", tmp_path / "b.obj", "--report", tmp_path / "b.json")
    assert r.returncode == 0 and json.loads((tmp_path / "b.json").read_text())["optimize"] == "none"  # the flag wins


def test_unknown_levels_are_one_line_exit_2_and_write_nothing(dem, tmp_path):
    bad_cfg = tmp_path / "bad.toml"
    bad_cfg.write_text('tol = 20.0\noptimize = "best"\n')
    number_cfg = tmp_path / "number.toml"
    number_cfg.write_text("tol = 20.0\noptimize = 2\n")
    out, rep = tmp_path / "x.obj", tmp_path / "x.json"
    cases = [
        [dem, "--tol", 1, "-o", out, "--report", rep, "--optimize", "best"],
        [dem, "--tol", 1, "-o", out, "--report", rep, "--optimize", ""],
        [dem, "--config", bad_cfg, "-o", out, "--report", rep],
        [dem, "--config", number_cfg, "-o", out, "--report", rep],
        ["tiles", dem, "--tol", 1, "--tile-size", 32, "-o", tmp_path / "tiles", "--optimize", "best"],
        ["tiles", dem, "--config", bad_cfg, "--tile-size", 32, "-o", tmp_path / "tiles"],
        ["batch", dem, "--tol", 1, "-o", tmp_path / "tiles", "--optimize", "Remove"],
        ["batch", dem, "--config", bad_cfg, "-o", tmp_path / "tiles"],
    ]
    for args in cases:
        r = cli(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr, r.stderr
        assert "--optimize" in r.stderr and all(v in r.stderr for v in OPTIMIZE_LEVELS), r.stderr
        assert not out.exists() and not rep.exists() and not (tmp_path / "tiles").exists(), args
    assert "bad.toml" in cli(dem, "--config", bad_cfg, "-o", out).stderr  # the file is named too


def test_library_names_the_keyword():
    with pytest.raises(tinfit.TinfitError, match=r"^optimize: expected one of none, remove, relocate, got 'best'$"):
        tinfit.fit(hf.flat(9), tol=1.0, optimize="best")
    from tinfit.tiles.tasks import tile_tasks

    with pytest.raises(tinfit.TinfitError, match="^optimize: expected one of"):
        tile_tasks("unused.npy", "out", 1.0, 32, "obj", optimize="best")
