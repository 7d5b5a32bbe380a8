"""Shape statistics of a triangulation: counts, angles, and the angle histogram beside Miles'
density for a Poisson–Delaunay triangulation.

Angles are measured in the plane (x, y), where the triangulation lives: they do not depend on
z_scale, and the paper's comparison is planar. Section 4.1 of Lee & Schachter (1980) quotes
Miles' density of an arbitrary angle α of a random (Poisson-seeded) Delaunay triangle; the
transcription garbles it, and ``../shared/seed/ERRATA.md`` gives it correctly:

    f(α) = 4/(3π) · [(π − α)·cos α + sin α] · sin α,   0 < α < π,

which integrates to 1; its distribution function (by parts) is

    F(α) = 1/3 + 4/(3π) · [α/2 − (π − α)·cos(2α)/4 − 3·sin(2α)/8].
"""

from __future__ import annotations

import math

import numpy as np

HISTOGRAM_BIN_DEG = 10.0


def triangle_angles(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(M, 3) interior angles in radians, in the plane; angle k is at corner triangles[:, k].

    atan2(|cross|, dot) is accurate for every angle, small or near π.
    """
    return _angles_and_doubled_area(vertices, triangles)[0]


def _angles_and_doubled_area(vertices, triangles) -> tuple[np.ndarray, np.ndarray]:
    """The (M, 3) angles and the (M,) doubled signed areas, corner by corner.

    The corners are taken relative to vertex 0, so large world coordinates lose no digits.
    Each coordinate of each corner is gathered into its own (M,) array: a gather of (M, 3, 2)
    and rolled copies of it made about ten times the mesh's size in temporaries, whose first
    touch (page faults) cost more than the arithmetic (1.5 M triangles: 0.24–1.8 s against
    0.10–0.15 s, the same bits)."""
    v = np.asarray(vertices, dtype=np.float64)[:, :2]
    v = v - v[0] if len(v) else v
    t = np.asarray(triangles).reshape(-1, 3)
    if t.dtype.kind not in "iu":  # (an integer array of any width indexes as it is: no copy)
        t = t.astype(np.int64)

    def edges(coordinate: np.ndarray) -> list[np.ndarray]:
        # Edge k runs from corner k to corner k+1; corner k's angle lies between edge k and
        # the reverse of edge k+2 (p[k+2] − p[k] = −(p[k] − p[k+2]) exactly in floating point).
        p = [coordinate[t[:, k]] for k in range(3)]
        return [p[(k + 1) % 3] - p[k] for k in range(3)]

    ex, ey = edges(np.ascontiguousarray(v[:, 0])), edges(np.ascontiguousarray(v[:, 1]))
    angles = np.empty((len(t), 3))
    for k in range(3):
        bx, by = -ex[k - 1], -ey[k - 1]
        cross = ex[k] * by - ey[k] * bx
        np.arctan2(np.abs(cross), ex[k] * bx + ey[k] * by, out=angles[:, k])
        if k == 0:
            doubled_area = cross  # edge 0 × the reverse of edge 2: twice the signed area
    return angles, doubled_area


def miles_density(alpha) -> np.ndarray:
    """Miles' density of an arbitrary angle of a Poisson–Delaunay triangle (ERRATA.md)."""
    a = np.asarray(alpha, dtype=np.float64)
    f = 4.0 / (3.0 * math.pi) * ((math.pi - a) * np.cos(a) + np.sin(a)) * np.sin(a)
    return np.where((a > 0) & (a < math.pi), f, 0.0)


def miles_cdf(alpha) -> np.ndarray:
    """The distribution function of ``miles_density``: 0 at 0, 1 at π."""
    a = np.clip(np.asarray(alpha, dtype=np.float64), 0.0, math.pi)
    return 1.0 / 3.0 + 4.0 / (3.0 * math.pi) * (a / 2 - (math.pi - a) * np.cos(2 * a) / 4 - 3 * np.sin(2 * a) / 8)


def mesh_stats(vertices: np.ndarray, triangles: np.ndarray, bin_deg: float = HISTOGRAM_BIN_DEG) -> dict:
    """Counts, angle figures (degrees) and the angle histogram (fraction of all angles per bin)
    beside Miles' probability of each bin. Zero-area triangles are counted, not measured."""
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    angles, doubled_area = _angles_and_doubled_area(vertices, t)
    good = doubled_area != 0
    deg = np.degrees(angles if good.all() else angles[good])
    edges = np.arange(0.0, 180.0 + bin_deg / 2, bin_deg)
    counts, _ = np.histogram(deg.ravel(), bins=edges)
    total = max(int(deg.size), 1)
    # (Column by column: numpy's reduction along a row of three is many times slower.)
    minima = np.minimum(np.minimum(deg[:, 0], deg[:, 1]), deg[:, 2])
    out = {
        "vertices": int(len(vertices)),
        "triangles": int(len(t)),
        "degenerate_triangles": int((~good).sum()),
        "min_angle_deg": float(minima.min()) if len(minima) else None,
        "max_angle_deg": float(deg.max()) if deg.size else None,
        "mean_min_angle_deg": float(minima.mean()) if len(minima) else None,
        "median_min_angle_deg": _median(minima) if len(minima) else None,
        "share_min_angle_below_20_deg": float((minima < 20).mean()) if len(minima) else None,
        "angle_histogram": {
            "bin_edges_deg": edges.tolist(),
            "mesh": (counts / total).tolist(),
            "miles": np.diff(miles_cdf(np.radians(edges))).tolist(),
        },
    }
    return out


def _median(x: np.ndarray) -> float:
    """np.median's value (the mean of the middle two when the count is even), without the
    25 ms import of numpy.ma that np.median makes to check for masked arrays."""
    lo, hi = (len(x) - 1) // 2, len(x) // 2
    middle = np.partition(x, [lo, hi])
    return float((middle[lo] + middle[hi]) / 2)


def format_stats(stats: dict, name: str) -> str:
    """The statistics as a text report, the histogram as bars with Miles' share marked."""
    lines = [f"{name}: {stats['vertices']} vertices, {stats['triangles']} triangles"]
    if stats["min_angle_deg"] is None:
        return "\n".join(lines + ["no triangles with area to measure"])
    lines.append(
        f"angles in the plane: min {stats['min_angle_deg']:.2f}°, max {stats['max_angle_deg']:.2f}°; each triangle's "
        f"smallest angle: mean {stats['mean_min_angle_deg']:.2f}°, median {stats['median_min_angle_deg']:.2f}°, "
        f"{100 * stats['share_min_angle_below_20_deg']:.1f}% below 20°"
    )
    if stats["degenerate_triangles"]:
        lines.append(f"{stats['degenerate_triangles']} zero-area triangles (not measured)")
    h = stats["angle_histogram"]
    lines.append("angle histogram (share of all angles) beside Miles' density for a Poisson–Delaunay triangulation")
    lines.append("(Lee & Schachter 1980, Sec. 4.1; f(α) = 4/(3π)·[(π−α)·cos α + sin α]·sin α, as corrected in ERRATA.md):")
    lines.append(f"{'degrees':>9} {'mesh':>7} {'Miles':>7}   (# mesh, | Miles)")
    width = 40
    scale = width / max(max(h["mesh"]), max(h["miles"]))
    edges = h["bin_edges_deg"]
    for lo, hi, m, p in zip(edges[:-1], edges[1:], h["mesh"], h["miles"]):
        bar = list("#" * int(round(m * scale)) + " " * (width + 1))
        bar[int(round(p * scale))] = "|"
        lines.append(f"{lo:4.0f}–{hi:<4.0f} {100 * m:6.2f}% {100 * p:6.2f}%   {''.join(bar).rstrip()}")
    return "\n".join(lines)
