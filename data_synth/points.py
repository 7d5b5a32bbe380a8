"""Seeded synthetic point sets for tests and benchmarks of the Delaunay engines.

Every generator returns a C-contiguous ``(N, 2)`` float64 array and is deterministic for a
given ``seed`` (``np.random.default_rng(seed)``). The degenerate sets are degenerate *exactly*,
not approximately, so that exact predicates really meet the ties:

- :func:`integer_grid`: every cell's four corners are cocircular, every row is collinear;
- :func:`on_lines`: integer points on a few lines (one horizontal, one vertical);
- :func:`on_circles`: integer points on circles ``x² + y² = r²`` (Gaussian integers);
- :func:`parabola`: Lee & Schachter's Appendix A, the worst case for insertion in input order.

``POINT_SETS`` maps a name to a ``callable(n, seed)`` producing about ``n`` points.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

__all__ = [
    "uniform",
    "gaussian_clusters",
    "integer_grid",
    "on_lines",
    "on_circles",
    "parabola",
    "poisson",
    "with_duplicates",
    "rescaled",
    "unique_rows",
    "POINT_SETS",
]

# Every integer up to 2^53 is a float64, so integer coordinates below it are exact.
_EXACT_INT = 2**53


def _as_points(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(-1, 2))


def unique_rows(points: np.ndarray) -> np.ndarray:
    """``points`` without repeated rows, keeping the first occurrence of each, in input order."""
    points = _as_points(points)
    if len(points) == 0:
        return points
    _, first = np.unique(points, axis=0, return_index=True)
    return points[np.sort(first)]


def uniform(n: int, seed: int = 0) -> np.ndarray:
    """``n`` points uniform in the unit square [0, 1)²."""
    return _as_points(np.random.default_rng(seed).random((int(n), 2)))


def gaussian_clusters(n: int, k: int = 8, seed: int = 0) -> np.ndarray:
    """``n`` points in ``k`` isotropic Gaussian clusters (centres uniform in the unit square,
    standard deviations between 0.005 and 0.05): strongly non-uniform density."""
    rng = np.random.default_rng(seed)
    centres = rng.random((k, 2))
    sigma = rng.uniform(0.005, 0.05, size=k)
    label = rng.integers(0, k, size=int(n))
    pts = centres[label] + sigma[label, None] * rng.standard_normal((int(n), 2))
    return _as_points(pts)


def integer_grid(w: int, h: int) -> np.ndarray:
    """All ``w × h`` integer points ``(x, y)``, ``0 ≤ x < w``, ``0 ≤ y < h``, row-major
    (``x`` varies fastest)."""
    y, x = np.divmod(np.arange(int(w) * int(h), dtype=np.int64), int(w))
    return _as_points(np.column_stack([x, y]))


# Directions of the lines of on_lines: the first two are horizontal and vertical.
_LINE_DIRECTIONS = [(1, 0), (0, 1), (1, 1), (2, -1), (1, 3), (3, 2), (-1, 2), (4, 1)]


def on_lines(n: int, lines: int = 4, seed: int = 0) -> np.ndarray:
    """``n`` distinct integer points on ``lines`` lines (``lines ≥ 2``), so long exactly
    collinear runs: line ``i`` is ``o_i + t·d_i`` for an integer origin ``o_i``, a small
    integer direction ``d_i`` (the first horizontal, the second vertical) and distinct
    integer parameters ``t``. Points where two lines cross are kept once; the result is
    shuffled."""
    if lines < 2:
        raise ValueError("on_lines: need at least 2 lines (one line is a 1-D set)")
    n = int(n)
    rng = np.random.default_rng(seed)
    span = max(16, 2 * n)  # parameters t in [-span, span]
    dirs = [_LINE_DIRECTIONS[i % len(_LINE_DIRECTIONS)] for i in range(lines)]
    origins = rng.integers(-span, span + 1, size=(lines, 2))
    per_line = np.full(lines, n // lines)
    per_line[: n % lines] += 1
    chunks = []
    for (dx, dy), o, m in zip(dirs, origins, per_line):
        # A few spare parameters per line make up for crossings shared with other lines.
        t = rng.choice(2 * span + 1, size=min(2 * span + 1, m + lines), replace=False) - span
        chunks.append(np.column_stack([o[0] + t * dx, o[1] + t * dy])[: m + lines])
    # Take each line's first m points, then spares, so that exactly n distinct points remain.
    main = np.vstack([c[:m] for c, m in zip(chunks, per_line)])
    spare = np.vstack([c[m:] for c, m in zip(chunks, per_line)])
    pts = unique_rows(np.vstack([main, spare]))[:n]
    if len(pts) < n:
        raise ValueError(f"on_lines: could only place {len(pts)} distinct points")
    return _as_points(pts[rng.permutation(len(pts))])


# Primes ≡ 1 (mod 4), each a sum of two squares a² + b².
_PYTHAGOREAN_PRIMES = [5, 13, 17, 29, 37, 41, 53, 61, 73, 89]


def _two_squares(p: int) -> tuple[int, int]:
    for a in range(1, math.isqrt(p) + 1):
        b = math.isqrt(p - a * a)
        if a * a + b * b == p:
            return a, b
    raise ValueError(p)


@lru_cache(maxsize=None)
def _circle_lattice(k: int) -> tuple[int, np.ndarray]:
    """Radius ``r`` = product of the first ``k`` Pythagorean primes and all ``4·3^k`` integer
    points on ``x² + y² = r²`` (int64), from the Gaussian factorisation
    ``r² = ∏ (a + bi)²(a − bi)²``: each prime contributes ``π²``, ``π·π̄ = p`` or ``π̄²``."""
    zs = np.array([[1, 0]], dtype=np.int64)
    r = 1
    for p in _PYTHAGOREAN_PRIMES[:k]:
        a, b = _two_squares(p)
        r *= p
        factors = [(a * a - b * b, 2 * a * b), (p, 0), (a * a - b * b, -2 * a * b)]
        zs = np.vstack([np.column_stack([zs[:, 0] * c - zs[:, 1] * d, zs[:, 0] * d + zs[:, 1] * c])
                        for c, d in factors])
    # The four units 1, i, -1, -i.
    zs = np.vstack([zs, np.column_stack([-zs[:, 1], zs[:, 0]]), -zs, np.column_stack([zs[:, 1], -zs[:, 0]])])
    return r, zs


def on_circles(n: int, circles: int = 3, seed: int = 0) -> np.ndarray:
    """``n`` distinct points, exactly cocircular in groups: integer points on ``circles``
    circles of one radius ``r`` (a product of primes ≡ 1 mod 4, so that ``x² + y² = r²`` has
    ``4·3^k`` integer solutions), centred at ``(i·(r+1), 0)`` so that neighbouring circles
    overlap. ``r`` is the smallest such radius with room for the points: small ``n`` give
    small coordinates (≤ 2^28, tinfit's integer kernel), larger ``n`` coordinates up to
    ~2^52 (still exact float64 integers). At most ``236196·circles`` points."""
    n, circles = int(n), int(circles)
    per_circle = -(-n // max(circles, 1))
    k = next((k for k in range(1, len(_PYTHAGOREAN_PRIMES) + 1) if 4 * 3**k >= per_circle), None)
    if circles < 1 or k is None:
        raise ValueError(f"on_circles: {n} points do not fit on {circles} circles")
    r, ring = _circle_lattice(k)
    if (circles + 1) * (r + 1) > _EXACT_INT:
        raise ValueError(f"on_circles: {circles} circles of radius {r} exceed 2^53")
    rng = np.random.default_rng(seed)
    rings = [ring + np.array([i * (r + 1), 0], dtype=np.int64) for i in range(circles)]
    # Drop lattice points shared by two circles, then draw per circle.
    everything = np.vstack(rings)
    _, first = np.unique(everything, axis=0, return_index=True)
    keep = np.zeros(len(everything), dtype=bool)
    keep[first] = True
    counts = np.full(circles, n // circles)
    counts[: n % circles] += 1
    chosen = []
    for i, m in enumerate(counts):
        own = rings[i][keep[i * len(ring) : (i + 1) * len(ring)]]
        chosen.append(own[rng.choice(len(own), size=m, replace=False)])
    pts = np.vstack(chosen)
    return _as_points(pts[rng.permutation(len(pts))])


def parabola(n: int) -> np.ndarray:
    """Lee & Schachter, Appendix A: ``(x, x²/2)`` for ``x = 0 … n−1`` in that order. Every
    point is on the convex hull and, inserted in this order, each new point's circle test
    fails against all earlier triangles: the Θ(N²) case of insertion algorithms. Exact for
    ``n ≤ 2^26``."""
    x = np.arange(int(n), dtype=np.float64)
    return _as_points(np.column_stack([x, x * x / 2.0]))


def poisson(intensity: float, width: float = 1.0, height: float = 1.0, seed: int = 0) -> np.ndarray:
    """A homogeneous Poisson process of ``intensity`` points per unit area on
    ``[0, width) × [0, height)``: a Poisson(``intensity·width·height``) number of uniform points."""
    rng = np.random.default_rng(seed)
    n = rng.poisson(intensity * width * height)
    return _as_points(rng.random((n, 2)) * np.array([width, height]))


def with_duplicates(points: np.ndarray, fraction: float = 0.1, seed: int = 0) -> np.ndarray:
    """``points`` followed by ``round(fraction·N)`` copies of randomly chosen points (with
    replacement, so a point may be repeated several times)."""
    points = _as_points(points)
    rng = np.random.default_rng(seed)
    m = int(round(fraction * len(points))) if len(points) else 0
    return _as_points(np.vstack([points, points[rng.integers(0, len(points), size=m)]]))


def rescaled(points: np.ndarray, scale: float) -> np.ndarray:
    """``points · scale``. A power-of-two ``scale`` is exact (barring under/overflow) and keeps
    every orientation and in-circle sign, hence the triangulation."""
    return _as_points(_as_points(points) * float(scale))


def _grid_about(n: int) -> np.ndarray:
    side = max(2, int(round(math.sqrt(n))))
    return integer_grid(side, side)


def _circles_for(n: int, seed: int) -> np.ndarray:
    return on_circles(n, circles=max(3, -(-int(n) // (4 * 3 ** len(_PYTHAGOREAN_PRIMES)))), seed=seed)


#: name -> callable(n, seed) giving about n points (exactly n unless noted).
POINT_SETS = {
    "uniform": lambda n, seed=0: uniform(n, seed=seed),
    "gaussian_clusters": lambda n, seed=0: gaussian_clusters(n, seed=seed),
    "integer_grid": lambda n, seed=0: _grid_about(n),  # round(√n)² points, seed unused
    "on_lines": lambda n, seed=0: on_lines(n, seed=seed),
    "on_circles": _circles_for,
    "parabola": lambda n, seed=0: parabola(n),  # seed unused
    "poisson": lambda n, seed=0: poisson(n, seed=seed),  # Poisson(n) points
    "uniform_duplicates": lambda n, seed=0: with_duplicates(uniform(n, seed=seed), 0.1, seed=seed),
    "grid_tiny": lambda n, seed=0: rescaled(_grid_about(n), 2.0**-40),  # exact, non-integer
}
