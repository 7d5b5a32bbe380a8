"""Delaunay triangulation: both engines, checked by the core's invariant checker (strict=True),
by an independent exact oracle, and against scipy and Triangle."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tinfit
from exact_oracle import canonical, check_delaunay

METHODS = ["tribuild", "divide-conquer"]


def tri(points, method, **kw):
    return tinfit.delaunay(points, method=method, strict=True, **kw)


def uniform(n, seed):
    return np.random.default_rng(seed).random((n, 2))


def grid(w, h):
    y, x = np.mgrid[0:h, 0:w]
    return np.column_stack([x.ravel(), y.ravel()]).astype(float)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("n,seed", [(3, 0), (4, 1), (50, 2), (1000, 3), (20000, 4)])
def test_matches_scipy_and_triangle_in_general_position(method, n, seed):
    import scipy.spatial
    import triangle

    pts = uniform(n, seed)
    ours = canonical(tri(pts, method).triangles)
    s = scipy.spatial.Delaunay(pts).simplices
    # scipy's simplices are not always CCW: orient them before comparing.
    a, b, c = pts[s[:, 0]], pts[s[:, 1]], pts[s[:, 2]]
    cw = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) < 0
    s[cw] = s[cw][:, [0, 2, 1]]
    assert ours == canonical(s)
    t = triangle.triangulate({"vertices": pts}, "Q")
    assert ours == canonical(t["triangles"])


@pytest.mark.parametrize("n,seed", [(30, 5), (400, 6)])
def test_exact_oracle_agrees(n, seed):
    pts = uniform(n, seed)
    for m in METHODS:
        check_delaunay(pts, tri(pts, m).triangles, expect_vertices=range(n))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(-6, 6), st.integers(-6, 6)), min_size=3, max_size=60))
def test_property_small_integer_sets_are_valid(raw):
    """Small integer coordinates: duplicates, collinear runs and cocircular sets galore."""
    pts = np.array(raw, dtype=float)
    distinct = {tuple(p) for p in raw}
    results = {}
    for m in METHODS:
        try:
            out = tri(pts, m)
        except tinfit.TinfitError as exc:
            results[m] = str(exc)
            continue
        keep = sorted({raw.index(p) for p in distinct})  # lowest index of each distinct point
        check_delaunay(pts, out.triangles, expect_vertices=keep)
        assert out.n_duplicates == len(raw) - len(distinct)
        results[m] = len(out.triangles)
    assert results["tribuild"] == results["divide-conquer"]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 300))
def test_property_random_float_sets_engines_agree(seed, n):
    pts = uniform(n, seed) * 1000.0 - 500.0
    a = canonical(tri(pts, "tribuild").triangles)
    b = canonical(tri(pts, "divide-conquer").triangles)
    assert a == b


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("w,h", [(2, 2), (2, 3), (17, 5), (100, 100), (1000, 1000)])
def test_integer_grids(method, w, h):
    out = tri(grid(w, h), method)
    assert out.integer_kernel
    assert len(out.triangles) == 2 * (w - 1) * (h - 1)
    if w * h <= 400:
        check_delaunay(grid(w, h), out.triangles)


@pytest.mark.parametrize("method", METHODS)
def test_collinear_runs_vertical_lines_and_cocircular_sets(method):
    t = np.arange(200.0)
    lines = np.vstack([np.column_stack([t, 2 * t]), np.column_stack([np.full(50, 3.0), t[:50]]), [[7.5, -1.0]]])
    check_delaunay(lines, tri(lines, method).triangles)
    # Exactly cocircular: integer points on x² + y² = 25² (Pythagorean triples).
    r = 25
    circle = sorted({(x, y) for x in range(-r, r + 1) for y in range(-r, r + 1) if x * x + y * y == r * r})
    pts = np.array(circle, dtype=float)
    out = tri(pts, method)
    assert len(out.triangles) == len(pts) - 2
    check_delaunay(pts, out.triangles)


@pytest.mark.parametrize("method", METHODS)
def test_duplicates_are_skipped_and_counted(method):
    pts = uniform(500, 7)
    dup = np.vstack([pts, pts[:100], pts[:10]])
    out = tri(dup, method)
    assert out.n_duplicates == 110
    assert out.triangles.max() < 500
    assert canonical(out.triangles) == canonical(tri(pts, method).triangles)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("exponent", [-9, -5, 0, 5, 9])
def test_rescaled_fixture(method, exponent):
    base = uniform(2000, 8)
    ref = canonical(tri(base, "tribuild").triangles)
    scaled = base * 10.0**exponent
    assert canonical(tri(scaled, method).triangles) == ref
    # A grid rescaled stays exactly degenerate: still valid, same count.
    g = grid(30, 20) * 10.0**exponent
    assert len(tri(g, method).triangles) == 2 * 29 * 19


def test_parabola_of_appendix_a():
    x = np.arange(3000.0)
    pts = np.column_stack([x, x * x / 2])
    a = tri(pts, "tribuild")
    b = tri(pts, "divide-conquer")
    assert canonical(a.triangles) == canonical(b.triangles)


@pytest.mark.parametrize("method", METHODS)
def test_rectangle_adds_corners(method):
    pts = uniform(300, 9) * [4.0, 2.0] + [1.0, 1.0]
    out = tri(pts, method, rectangle=(1.0, 1.0, 5.0, 3.0))
    assert out.points.shape == (304, 2)
    np.testing.assert_array_equal(out.points[300:], [[1, 1], [5, 1], [5, 3], [1, 3]])
    assert len(out.triangles) == 2 * (304 - 1) - 4
    check_delaunay(out.points, out.triangles)
    # Collinear points are fine inside a rectangle; a point on a corner is a duplicate.
    line = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    out = tri(line, method, rectangle=(0, 0, 4, 4))
    assert out.n_duplicates == 0 and len(out.triangles) == 2 * (7 - 1) - 4
    check_delaunay(out.points, out.triangles)
    on_corner = tri(np.array([[0.0, 0.0], [1.0, 2.0]]), method, rectangle=(0, 0, 4, 4))
    assert on_corner.n_duplicates == 1


def test_neighbors_are_consistent():
    out = tri(uniform(500, 10), "tribuild")
    t, nb = out.triangles, out.neighbors
    for i in range(len(t)):
        for k in range(3):
            j = nb[i, k]
            edge = {t[i, (k + 1) % 3], t[i, (k + 2) % 3]}
            if j < 0:
                continue
            assert i in nb[j]
            assert edge <= set(t[j])


@pytest.mark.parametrize(
    "bad,message",
    [
        (np.zeros((0, 2)), "at least 3 distinct points, got 0"),
        (np.ones((10, 2)), "at least 3 distinct points, got 1"),
        (np.array([[0, 0], [1, 1], [2, 2.0]]), "collinear"),
        (np.array([[0, 0], [1, np.nan], [2, 0.0]]), "point 1 has a NaN"),
        (np.array([[0, 0], [1, 1], [np.inf, 0.0]]), "point 2 has a NaN or infinite"),
        (np.zeros((5, 3)), "shape (5, 3)"),
        (np.zeros(6), "shape (6,)"),
        (np.array([["a", "b"]]), "dtype <U1"),
        (np.zeros((3, 2), dtype=complex), "dtype complex128"),
        ([[0, 0], [1]], "(N, 2) array"),
        (np.array([[2**60, 0], [0, 1], [1, 1]]), "above 2^53"),
    ],
)
@pytest.mark.parametrize("method", METHODS)
def test_bad_input_is_one_line_tinfit_error(bad, message, method):
    with pytest.raises(tinfit.TinfitError) as info:
        tinfit.delaunay(bad, method=method)
    text = str(info.value)
    assert message in text and "\n" not in text
    assert isinstance(info.value, ValueError)


def test_bad_options():
    pts = uniform(10, 0)
    for kw, message in [
        ({"method": "quickhull"}, "method: expected one of"),
        ({"rectangle": (0, 0, 1)}, "rectangle: expected"),
        ({"rectangle": (1, 0, 0, 1)}, "x0 < x1"),
        ({"rectangle": (0, 0, np.nan, 1)}, "x0 < x1"),
        ({"rectangle": (0, 0, 0.5, 0.5)}, "outside the rectangle"),
    ]:
        with pytest.raises(tinfit.TinfitError, match=message.replace("(", r"\(")):
            tinfit.delaunay(pts, **kw)


def test_errors_pickle():
    import pickle

    try:
        tinfit.delaunay(np.ones((4, 2)))
    except tinfit.TinfitError as exc:
        again = pickle.loads(pickle.dumps(exc))
        assert type(again) is tinfit.TinfitError and str(again) == str(exc)
    assert type(again).__module__ == "tinfit"


def test_deterministic():
    pts = uniform(5000, 11)
    a = tinfit.delaunay(pts)
    b = tinfit.delaunay(pts)
    np.testing.assert_array_equal(a.triangles, b.triangles)
    g = grid(60, 40)
    np.testing.assert_array_equal(tinfit.delaunay(g).triangles, tinfit.delaunay(g).triangles)


def test_voronoi_matches_scipy_in_general_position():
    import scipy.spatial

    pts = uniform(300, 12)
    vor = tinfit.voronoi(pts)
    ref = scipy.spatial.Voronoi(pts)
    # The same Voronoi vertices (one per Delaunay triangle; scipy merges none here).
    ours = np.sort(np.round(vor.vertices, 9).view("f8,f8").ravel())
    theirs = np.sort(np.round(ref.vertices, 9).view("f8,f8").ravel())
    assert len(ours) == len(theirs) and (ours == theirs).all()
    for i in range(len(pts)):
        region = ref.regions[ref.point_region[i]]
        assert vor.unbounded[i] == (-1 in region)
        cell = vor.vertices[vor.region(i)]
        # Every vertex of i's cell is equidistant from i and the nearest other points: it is a
        # circumcentre of a triangle at i, and no point is closer to it than i.
        d_i = np.hypot(*(cell - pts[i]).T)
        d_all = np.min(np.hypot(cell[:, None, 0] - pts[None, :, 0], cell[:, None, 1] - pts[None, :, 1]), axis=1)
        np.testing.assert_allclose(d_i, d_all, rtol=1e-9)
        assert len(cell) == len([v for v in region if v >= 0])
        if vor.unbounded[i]:
            assert np.isfinite(vor.rays[i]).all()
        else:
            # A bounded cell is convex and counter-clockwise around its point.
            a = np.roll(cell, -1, axis=0) - cell
            b = np.roll(cell, -2, axis=0) - np.roll(cell, -1, axis=0)
            assert (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] >= -1e-12).all()
