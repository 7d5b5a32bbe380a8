"""Vertex normals of a TIN: area-weighted means of the incident faces' normals.

A face's cross product has length twice its area, so summing the raw cross products weights each
face by its area; the sum is normalised once per vertex. Triangles are counter-clockwise seen
from +Z (DESIGN §2), so normals point up.
"""

from __future__ import annotations

import numpy as np


def face_cross(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(M, 3) cross products (b − a) × (c − a): the face normal scaled by twice the face area.

    Coordinates are taken relative to the first vertex so that large world offsets (UTM metres,
    say) do not cost precision in the differences.
    """
    v = np.asarray(vertices, dtype=np.float64)
    v = v - v[0] if len(v) else v
    t = np.asarray(triangles, dtype=np.int64)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    return np.cross(b - a, c - a)


def accumulate(n_vertices: int, triangles: np.ndarray, cross: np.ndarray) -> np.ndarray:
    """(N, 3) sums of the face vectors `cross` over the faces incident to each vertex."""
    t = np.asarray(triangles, dtype=np.int64)
    out = np.zeros((n_vertices, 3))
    for k in range(3):
        out[:, k] = sum(np.bincount(t[:, j], weights=cross[:, k], minlength=n_vertices) for j in range(3))
    return out


def normalize(sums: np.ndarray) -> np.ndarray:
    """Unit vectors along `sums`; a vertex with no area around it gets +Z."""
    length = np.linalg.norm(sums, axis=1)
    out = np.zeros_like(sums)
    out[:, 2] = 1.0
    ok = length > 0
    out[ok] = sums[ok] / length[ok, None]
    return out


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(N, 3) float64 unit area-weighted vertex normals of a TIN in world coordinates."""
    cross = face_cross(vertices, triangles)
    return normalize(accumulate(len(vertices), triangles, cross))
