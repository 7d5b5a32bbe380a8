"""An independent exact checker for triangulations, in pure Python rationals.

It shares no code with the Rust core: every float coordinate becomes an exact `Fraction`, and
orientation and in-circle determinants are evaluated exactly. Slow, so for small point sets.
"""

from __future__ import annotations

from collections import Counter
from fractions import Fraction


def orient(a, b, c) -> int:
    d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (d > 0) - (d < 0)


def incircle(a, b, c, d) -> int:
    rows = []
    for p in (a, b, c):
        dx, dy = p[0] - d[0], p[1] - d[1]
        rows.append((dx, dy, dx * dx + dy * dy))
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = rows
    det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
    return (det > 0) - (det < 0)


def hull_size(pts) -> int:
    """Points on the convex hull, collinear boundary points included (Lemma 1's N_h)."""
    p = sorted(set(pts))
    if len(p) < 3:
        return len(p)

    def chain(seq):
        out = []
        for q in seq:
            while len(out) >= 2 and orient(out[-2], out[-1], q) < 0:
                out.pop()
            out.append(q)
        return out

    lower, upper = chain(p), chain(reversed(p))
    return len(set(lower[:-1] + upper[:-1]))


def check_delaunay(points, triangles, expect_vertices=None) -> None:
    """Asserts that `triangles` is a Delaunay triangulation of the distinct `points` it uses.

    Checks: CCW, each undirected edge shared by at most two triangles with opposite directions,
    every interior edge locally Delaunay (exactly), Lemma 1's count, and (optionally) that
    exactly `expect_vertices` are used.
    """
    P = [(Fraction(float(x)), Fraction(float(y))) for x, y in points]
    tris = [tuple(int(v) for v in t) for t in triangles]
    used = {v for t in tris for v in t}
    if expect_vertices is not None:
        assert used == set(expect_vertices), "vertex set differs"
    directed = {}
    for t in tris:
        a, b, c = (P[v] for v in t)
        assert orient(a, b, c) > 0, f"triangle {t} is not counter-clockwise"
        for i in range(3):
            e = (t[i], t[(i + 1) % 3])
            assert e not in directed, f"directed edge {e} used twice"
            directed[e] = t[(i + 2) % 3]
    for (u, v), w in directed.items():
        if (v, u) in directed:
            z = directed[(v, u)]
            assert incircle(P[u], P[v], P[w], P[z]) <= 0, f"edge {u}-{v} is not locally Delaunay"
    n = len(used)
    h = hull_size([P[v] for v in used])
    assert len(tris) == 2 * (n - 1) - h, f"Lemma 1: {len(tris)} triangles, {n} vertices, {h} on hull"
    # Boundary edges (no twin) must be exactly the hull's edges: count matches N_h.
    boundary = sum(1 for (u, v) in directed if (v, u) not in directed)
    assert boundary == h, f"{boundary} boundary edges for {h} hull points"
    assert Counter(len(set(t)) for t in tris) == Counter({3: len(tris)})


def canonical(triangles) -> list[tuple[int, int, int]]:
    """Triangles as a sorted list of rotations starting at their smallest index (orientation kept)."""
    out = []
    for t in triangles:
        t = [int(v) for v in t]
        i = t.index(min(t))
        out.append(tuple(t[i:] + t[:i]))
    return sorted(out)
