"""Exact Delaunay triangulations and Voronoi diagrams of point sets (paper, Sections 2 and 3).

Two engines, the same answer wherever the Delaunay triangulation is unique:

- ``"tribuild"``: incremental insertion in bin order with Lawson's swaps (Section 3.2);
- ``"divide-conquer"``: the O(N log N) merge of Section 3.1.

Predicates are exact (integer arithmetic for integer coordinates, adaptive arithmetic for
floats), so grids, cocircular and collinear sets are handled without epsilons.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tinfit import _core
from tinfit.errors import TinfitError

METHODS = ("tribuild", "divide-conquer")


def as_points(points: ArrayLike, name: str = "points") -> np.ndarray:
    """The one numpy contract of the core: a C-contiguous (N, 2) float64 array of finite values."""
    try:
        a = np.asarray(points)
    except Exception as exc:  # ragged lists and the like
        raise TinfitError(f"{name}: expected an (N, 2) array of numbers ({exc})") from None
    if a.dtype == object or a.dtype.kind not in "iuf":
        raise TinfitError(f"{name}: expected an (N, 2) array of numbers, got dtype {a.dtype}")
    if a.ndim != 2 or a.shape[1] != 2:
        raise TinfitError(f"{name}: expected an (N, 2) array, got shape {a.shape}")
    if a.dtype.kind in "iu" and a.size and np.abs(a.astype(np.float64)).max() > 2.0**53:
        raise TinfitError(f"{name}: integer coordinates above 2^53 cannot be represented exactly")
    a = np.ascontiguousarray(a, dtype=np.float64)
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        raise TinfitError(f"{name}: point {int(np.argmax(bad))} has a NaN or infinite coordinate")
    return a


@dataclass(frozen=True, eq=False, repr=False)
class Triangulation:
    """A Delaunay triangulation.

    ``points`` holds the input points followed, when a rectangle was given, by its four
    corners (indices N … N+3, counter-clockwise from (x0, y0)). ``triangles[t]`` are
    counter-clockwise vertex indices; ``neighbors[t, i]`` is the triangle across the edge
    opposite ``triangles[t, i]`` (−1 on the hull), as in scipy. ``duplicates`` lists the input
    indices skipped because they coincide with an earlier point.
    """

    points: np.ndarray
    triangles: np.ndarray
    neighbors: np.ndarray
    duplicates: np.ndarray
    method: str
    integer_kernel: bool
    star_offsets: np.ndarray
    star_triangles: np.ndarray
    on_hull: np.ndarray

    def __repr__(self) -> str:
        return f"<Triangulation {len(self.points)} points, {len(self.triangles)} triangles by {self.method}>"

    @property
    def n_duplicates(self) -> int:
        return int(self.duplicates.size)

    def star(self, v: int) -> np.ndarray:
        """The triangles around vertex ``v``, counter-clockwise (from the hull edge for hull vertices)."""
        return self.star_triangles[self.star_offsets[v] : self.star_offsets[v + 1]]


def delaunay(points: ArrayLike, *, method: str = "tribuild", rectangle: Sequence[float] | None = None, strict: bool = False) -> Triangulation:
    """Exact Delaunay triangulation of an (N, 2) array of points.

    Without ``rectangle`` the triangulation covers the points' convex hull. With
    ``rectangle=(x0, y0, x1, y1)`` it covers that rectangle, whose corners become the extra
    vertices N … N+3 (every point must lie in it). ``strict=True`` runs the invariant checker
    on the result (twins, orientation, exact local Delaunay test, Lemma 1 counts).
    """
    if method not in METHODS:
        raise TinfitError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    pts = as_points(points)
    rect = None
    if rectangle is not None:
        try:
            rect = tuple(float(v) for v in rectangle)
        except (TypeError, ValueError):
            raise TinfitError(f"rectangle: expected (x0, y0, x1, y1), got {rectangle!r}") from None
        if len(rect) != 4:
            raise TinfitError(f"rectangle: expected (x0, y0, x1, y1), got {rectangle!r}")
    out = _core.delaunay(pts, method=method, rectangle=rect, strict=bool(strict))
    if rect is not None:
        x0, y0, x1, y1 = rect
        pts = np.vstack([pts, [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]])
    return Triangulation(points=pts, method=method, **out)


def circumcentres(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Circumcentres of triangles (float64), computed relative to each triangle's first corner."""
    a = points[triangles[:, 0]]
    b = points[triangles[:, 1]] - a
    c = points[triangles[:, 2]] - a
    d = 2.0 * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])
    b2 = (b * b).sum(axis=1)
    c2 = (c * c).sum(axis=1)
    ux = (c[:, 1] * b2 - b[:, 1] * c2) / d
    uy = (b[:, 0] * c2 - c[:, 0] * b2) / d
    return a + np.column_stack([ux, uy])


@dataclass(frozen=True, eq=False, repr=False)
class Voronoi:
    """The Voronoi diagram, dual of the Delaunay triangulation (Section 2).

    ``vertices[t]`` is the circumcentre of Delaunay triangle ``t`` (cocircular points give
    coincident vertices). ``region(i)`` lists, counter-clockwise, the vertices of point i's cell.
    An unbounded cell (``unbounded[i]``, a hull point) is open at both ends: ``rays[i, 0]`` is
    the unit direction of the ray from its first vertex to infinity, ``rays[i, 1]`` the one from
    its last (NaN for bounded cells). Duplicate points have empty regions.
    """

    points: np.ndarray
    vertices: np.ndarray
    region_offsets: np.ndarray
    region_vertices: np.ndarray
    unbounded: np.ndarray
    rays: np.ndarray
    delaunay: Triangulation

    def __repr__(self) -> str:
        return f"<Voronoi {len(self.points)} cells, {len(self.vertices)} vertices, {int(self.unbounded.sum())} unbounded>"

    def region(self, i: int) -> np.ndarray:
        return self.region_vertices[self.region_offsets[i] : self.region_offsets[i + 1]]


def voronoi(points: ArrayLike, *, method: str = "tribuild") -> Voronoi:
    """Voronoi diagram of an (N, 2) array of points: one cell per input point."""
    tri = delaunay(points, method=method)
    pts, t = tri.points, tri.triangles
    vertices = circumcentres(pts, t)
    rays = np.full((len(pts), 2, 2), np.nan)
    hull = np.flatnonzero(tri.on_hull)
    for v in hull:
        star = tri.star(v)
        first, last = t[star[0]], t[star[-1]]
        # The hull edges at v: v→a starts the CCW run of triangles, c→v ends it. The outside
        # lies to the right of each; the rays point that way, perpendicular to the edge.
        a = first[(np.flatnonzero(first == v)[0] + 1) % 3]
        c = last[(np.flatnonzero(last == v)[0] + 2) % 3]
        for k, (p, q) in enumerate(((v, a), (c, v))):
            dx, dy = pts[q] - pts[p]
            n = np.array([dy, -dx])
            rays[v, k] = n / np.hypot(*n)
    return Voronoi(
        points=pts,
        vertices=vertices,
        region_offsets=tri.star_offsets,
        region_vertices=tri.star_triangles,
        unbounded=tri.on_hull.copy(),
        rays=rays,
        delaunay=tri,
    )
