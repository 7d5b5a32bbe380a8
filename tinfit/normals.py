"""Vertex normals of a TIN: area-weighted means of the incident faces' normals.

A face's cross product has length twice its area, so summing the raw cross products weights each
face by its area; the sum is normalised once per vertex. Triangles are counter-clockwise seen
from +Z (DESIGN §2), so normals point up.

Across tiles, a vertex on a shared border has faces in every tile that holds it. Each tile
publishes the partial sums of its own faces at its border vertices (``vertex_normal_sums``
restricted to them); ``shared_sums`` adds the partial sums of all tiles holding a vertex in one
agreed order, so every tile writes the bit-identical normal — the normal of the merged mesh.
The one engine of both seamed runs: ``tinfit.tiles.seams`` (tiles and batch files, keyed by
grid or world coordinates) and ``tinfit.cesium.pyramid`` (globe tiles, ECEF, keyed by their
zoom's global sample).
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


def normalize(sums: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """Unit vectors along `sums`; a vertex with no area around it gets its row of ``up``
    ((N, 3) unit vectors: the local vertical of a globe's vertices, say), by default +Z."""
    length = np.linalg.norm(sums, axis=1)
    if up is None:
        out = np.zeros_like(sums)
        out[:, 2] = 1.0
    else:
        out = np.array(up, dtype=np.float64)
    ok = length > 0
    out[ok] = sums[ok] / length[ok, None]
    return out


def vertex_normal_sums(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(N, 3) unnormalised area-weighted sums of the incident faces' normals."""
    return accumulate(len(vertices), triangles, face_cross(vertices, triangles))


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(N, 3) float64 unit area-weighted vertex normals of a TIN in world coordinates."""
    return normalize(vertex_normal_sums(vertices, triangles))


def _rows(keys: np.ndarray) -> np.ndarray:
    """(k, 2) float64 keys as one structured value per row (for exact set operations)."""
    k = np.ascontiguousarray(keys, dtype=np.float64).reshape(-1, 2)
    return k.view([("a", np.float64), ("b", np.float64)]).ravel()


def shared_sums(keys: np.ndarray, parts) -> np.ndarray:
    """(k, 3) sums, per key, of the partial sums of every part holding that key.

    ``keys`` (k, 2): distinct exact identifiers of shared vertices (grid or world coordinates).
    ``parts``: (part_keys (n, 2), part_sums (n, 3)) pairs, one per tile, in an order every tile
    agrees on; each key's sum is accumulated in that order, so it is the same bits in every
    tile whatever tile computes it.
    """
    total = np.zeros((len(keys), 3))
    mine = _rows(keys)
    for part_keys, part_sums in parts:
        _, i, j = np.intersect1d(mine, _rows(part_keys), assume_unique=True, return_indices=True)
        total[i] += np.asarray(part_sums, dtype=np.float64)[j]
    return total
