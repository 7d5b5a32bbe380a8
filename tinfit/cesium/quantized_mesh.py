"""Cesium quantized-mesh-1.0 tiles: the encoder (https://github.com/CesiumGS/quantized-mesh).

A tile is little-endian binary:

    header      ECEF centre (3 doubles), minimum and maximum height (2 floats), bounding sphere
                (4 doubles), horizon occlusion point in ellipsoid-scaled ECEF (3 doubles)
    vertices    count (uint32); u[], v[], height[] (uint16 each, 0…32767), every array the
                zig-zag encoding of the deltas from the previous value
    indices     padding to 2 (or 4) bytes; triangle count (uint32); indices (uint16, or uint32
                when there are more than 65536 vertices), high-water-mark encoded
    edges       west, south, east, north: count (uint32) and the indices of the vertices with
                u = 0, v = 0, u = 32767, v = 32767 (not encoded)
    extensions  id (uint8), length (uint32), data; here only 1 = oct-encoded vertex normals

The caller passes u and v already quantised (so that a vertex on a tile bound is exactly 0 or
32767, whatever float rounding would have done) and heights in metres; heights are quantised
here between the tile's float32 minimum and maximum (as CesiumJS reads them back), so a decoded
height is within (max − min) / 65534 of the true one. The high-water-mark code needs vertices
numbered by first use in the index list: they are renumbered so.

(The ``quantized-mesh-encoder`` package was not used: it casts longitudes and latitudes to
float32 and truncates when quantising, which moves border vertices off 0/32767, and its
oct-encoding wraps 1.0 to 0.)
"""

from __future__ import annotations

import numpy as np

from tinfit.cesium import geodesy
from tinfit.errors import TinfitError

MAX = 32767  # the largest quantised coordinate
OCT_VERTEX_NORMALS = 1  # extension id


def zigzag_deltas(values: np.ndarray) -> np.ndarray:
    """uint16 zig-zag codes of the deltas of `values` (0…32767) from their predecessors (the
    first from 0): a delta d becomes 2d for d ≥ 0 and −2d − 1 for d < 0."""
    d = np.diff(np.asarray(values, dtype=np.int32), prepend=0)
    return ((d << 1) ^ (d >> 31)).astype("<u2")


def high_water_mark(indices: np.ndarray) -> np.ndarray:
    """High-water-mark codes of a flat index list whose vertices are numbered by first use:
    each code is (the highest index so far + 1) − index, so a new vertex codes as 0."""
    idx = np.asarray(indices, dtype=np.int64)
    if idx.size == 0:
        return idx
    highest = np.concatenate([[0], np.maximum.accumulate(idx)[:-1] + 1])
    codes = highest - idx
    if codes.min() < 0:
        raise TinfitError("quantized-mesh: vertices are not numbered by first use")
    return codes


def first_use_order(n_vertices: int, triangles: np.ndarray) -> np.ndarray:
    """The vertex numbering by first appearance in the triangle list (unused vertices last)."""
    flat = triangles.ravel()
    first = np.full(n_vertices, flat.size, dtype=np.int64)
    np.minimum.at(first, flat, np.arange(flat.size))
    return np.argsort(first, kind="stable")


def oct_encode(normals: np.ndarray) -> np.ndarray:
    """(N, 2) uint8 oct-encoded unit vectors, as CesiumJS's AttributeCompression.octEncode
    (range 255, Math.round: halves round up)."""
    n = np.asarray(normals, dtype=np.float64)
    p = n[:, :2] / np.abs(n).sum(axis=1)[:, None]
    below = n[:, 2] < 0
    sign = np.where(p >= 0, 1.0, -1.0)  # signNotZero
    folded = (1.0 - np.abs(p[:, ::-1])) * sign
    p = np.where(below[:, None], folded, p)
    return np.floor((np.clip(p, -1.0, 1.0) * 0.5 + 0.5) * 255.0 + 0.5).astype(np.uint8)


def _float32_down(x: float) -> np.float32:
    f = np.float32(x)
    return np.nextafter(f, np.float32(-np.inf)) if float(f) > x else f


def _float32_up(x: float) -> np.float32:
    f = np.float32(x)
    return np.nextafter(f, np.float32(np.inf)) if float(f) < x else f


def quantize_heights(heights: np.ndarray) -> tuple[np.ndarray, np.float32, np.float32]:
    """Heights as 0…32767 between the float32 minimum and maximum (rounded outwards)."""
    h = np.asarray(heights, dtype=np.float64)
    lo, hi = _float32_down(float(h.min())), _float32_up(float(h.max()))
    span = float(hi) - float(lo)
    if span == 0:
        return np.zeros(h.size, dtype=np.int64), lo, hi
    q = np.floor((h - float(lo)) / span * MAX + 0.5).astype(np.int64)
    return np.clip(q, 0, MAX), lo, hi


def bounding_sphere(points: np.ndarray) -> tuple[np.ndarray, float]:
    """A sphere around the points: the centre of their bounding box, the farthest distance."""
    centre = (points.min(axis=0) + points.max(axis=0)) / 2.0
    return centre, float(np.sqrt(((points - centre) ** 2).sum(axis=1).max()))


def horizon_occlusion_point(points: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Cesium's horizon-culling point of `points` (ECEF) along `direction`, in ellipsoid-scaled
    space: if it is below the horizon, every point is.

    For each point, the scaled-space distance along the direction at which the point sits on the
    horizon cone (points under the ellipsoid count as on it); the farthest wins. A tile more than
    a quarter of the globe across has no such point: it gets a far one along the direction
    (hidden only from behind the globe, where the tile is hidden too).
    """
    d = direction / geodesy.RADII
    d = d / np.linalg.norm(d)
    p = points / geodesy.RADII
    m2 = (p * p).sum(axis=1)
    m = np.sqrt(m2)
    unit = p / m[:, None]
    m2, m = np.maximum(m2, 1.0), np.maximum(m, 1.0)
    cos_a = unit @ d
    sin_a = np.linalg.norm(np.cross(unit, d), axis=1)
    cos_b = 1.0 / m
    sin_b = np.sqrt(m2 - 1.0) * cos_b
    with np.errstate(divide="ignore"):
        magnitude = 1.0 / (cos_a * cos_b - sin_a * sin_b)
    if not np.all(np.isfinite(magnitude)) or magnitude.min() <= 0:
        return d * 1e6
    return d * magnitude.max()


def encode_tile(*, u, v, heights, triangles, lon, lat, normals=None) -> bytes:
    """One quantized-mesh tile.

    ``u``, ``v``: (N,) integers 0…32767 (west→east, south→north); ``heights``: (N,) metres above
    the ellipsoid; ``triangles``: (M, 3) counter-clockwise in (u, v); ``lon``, ``lat``: (N,)
    degrees of each vertex (for the ECEF header); ``normals``: (N, 3) unit ECEF vectors to write
    as the oct-encoded vertex normals extension, or None.
    """
    u, v = np.asarray(u, dtype=np.int64), np.asarray(v, dtype=np.int64)
    heights = np.asarray(heights, dtype=np.float64)
    tris = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    n = u.size
    if n == 0 or not (v.size == heights.size == n) or u.min() < 0 or u.max() > MAX or v.min() < 0 or v.max() > MAX:
        raise TinfitError("quantized-mesh: expected u, v in 0…32767 and one height per vertex")
    if tris.size and (tris.min() < 0 or tris.max() >= n):
        raise TinfitError("quantized-mesh: a triangle refers to a vertex that does not exist")
    lon, lat = np.asarray(lon, dtype=np.float64), np.asarray(lat, dtype=np.float64)
    if normals is not None:
        normals = np.asarray(normals, dtype=np.float64)

    order = first_use_order(n, tris)
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    tris = rank[tris]
    u, v, heights, lon, lat = u[order], v[order], heights[order], lon[order], lat[order]
    if normals is not None:
        normals = normals[order]
    if n == 65536:
        # CesiumJS reads 32-bit indices from 65536 vertices on, the spec from 65537: one unused
        # copy of an interior vertex, numbered last, makes both read the same tile.
        interior = np.flatnonzero((u > 0) & (u < MAX) & (v > 0) & (v < MAX))
        k = interior[0] if interior.size else 0
        u, v, heights, lon, lat = (np.append(a, a[k]) for a in (u, v, heights, lon, lat))
        if normals is not None:
            normals = np.vstack([normals, normals[k]])
        n += 1

    q, h_min, h_max = quantize_heights(heights)
    # The header bounds what CesiumJS draws: the vertices at their decoded heights.
    points = geodesy.ecef(lon, lat, float(h_min) + q / MAX * (float(h_max) - float(h_min)))
    mid_lon, mid_lat = (lon.min() + lon.max()) / 2.0, (lat.min() + lat.max()) / 2.0
    centre = geodesy.ecef(mid_lon, mid_lat, (float(h_min) + float(h_max)) / 2.0)
    sphere_centre, radius = bounding_sphere(points)
    occlusion = horizon_occlusion_point(points, sphere_centre)

    out = bytearray()
    out += np.asarray(centre, dtype="<f8").tobytes()
    out += np.array([h_min, h_max], dtype="<f4").tobytes()
    out += np.array([*sphere_centre, radius], dtype="<f8").tobytes()
    out += np.asarray(occlusion, dtype="<f8").tobytes()
    out += np.uint32(n).astype("<u4").tobytes()
    for values in (u, v, q):
        out += zigzag_deltas(values).tobytes()

    wide = n > 65536
    index_type = "<u4" if wide else "<u2"
    align = 4 if wide else 2
    out += b"\0" * (-len(out) % align)
    out += np.uint32(len(tris)).astype("<u4").tobytes()
    out += high_water_mark(tris.ravel()).astype(index_type).tobytes()
    for edge in (
        np.flatnonzero(u == 0)[np.argsort(v[u == 0], kind="stable")],  # west, south→north
        np.flatnonzero(v == 0)[np.argsort(u[v == 0], kind="stable")],  # south, west→east
        np.flatnonzero(u == MAX)[np.argsort(v[u == MAX], kind="stable")],  # east
        np.flatnonzero(v == MAX)[np.argsort(u[v == MAX], kind="stable")],  # north
    ):
        out += np.uint32(edge.size).astype("<u4").tobytes()
        out += edge.astype(index_type).tobytes()

    if normals is not None:
        data = oct_encode(normals).tobytes()
        out += np.uint8(OCT_VERTEX_NORMALS).tobytes() + np.uint32(len(data)).astype("<u4").tobytes() + data
    return bytes(out)
