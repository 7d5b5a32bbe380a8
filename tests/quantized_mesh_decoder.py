"""A quantized-mesh-1.0 reader written from the specification alone
(https://github.com/CesiumGS/quantized-mesh), sharing no code with tinfit's encoder: the tests
decode every tile with it.

It follows the spec's own pseudo-code step by step, in plain Python loops where the spec gives
one (zig-zag delta decoding, high-water-mark decoding, oct decoding as CesiumJS does it).
"""

from __future__ import annotations

import math
import struct

import numpy as np

HEADER = struct.Struct("<3d2f4d3d")  # centre, min/max height, bounding sphere, horizon occlusion point


def _zigzag_delta_decode(codes):
    out, value = [], 0
    for code in codes:
        value += (code >> 1) ^ (-(code & 1))
        out.append(value)
    return out


def _high_water_mark_decode(codes):
    out, highest = [], 0
    for code in codes:
        out.append(highest - code)
        if code == 0:
            highest += 1
    return out


def _oct_decode(x: int, y: int) -> tuple[float, float, float]:
    fx, fy = x / 255.0 * 2.0 - 1.0, y / 255.0 * 2.0 - 1.0
    fz = 1.0 - (abs(fx) + abs(fy))
    if fz < 0.0:
        old_x = fx
        fx = (1.0 - abs(fy)) * (1.0 if old_x >= 0.0 else -1.0)
        fy = (1.0 - abs(old_x)) * (1.0 if fy >= 0.0 else -1.0)
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    return (fx / n, fy / n, fz / n)


def decode(data: bytes) -> dict:
    """The tile's fields: header values, u, v, height (0…32767), decoded heights (metres),
    triangles (M, 3), the four edge index lists, raw extensions and decoded normals."""
    pos = 0
    h = HEADER.unpack_from(data, pos)
    pos += HEADER.size
    tile = {
        "center": h[0:3],
        "min_height": h[3],
        "max_height": h[4],
        "sphere_center": h[5:8],
        "sphere_radius": h[8],
        "horizon_occlusion_point": h[9:12],
    }
    (count,) = struct.unpack_from("<I", data, pos)
    pos += 4
    arrays = []
    for _ in range(3):
        arrays.append(_zigzag_delta_decode(struct.unpack_from(f"<{count}H", data, pos)))
        pos += 2 * count
    u, v, q = (np.array(a, dtype=np.int64) for a in arrays)
    wide = count > 65536
    size, code = (4, "I") if wide else (2, "H")
    if pos % size:
        pos += size - pos % size
    (n_triangles,) = struct.unpack_from("<I", data, pos)
    pos += 4
    indices = _high_water_mark_decode(struct.unpack_from(f"<{3 * n_triangles}{code}", data, pos))
    pos += 3 * n_triangles * size
    edges = {}
    for name in ("west", "south", "east", "north"):
        (k,) = struct.unpack_from("<I", data, pos)
        pos += 4
        edges[name] = np.array(struct.unpack_from(f"<{k}{code}", data, pos), dtype=np.int64)
        pos += k * size
    extensions = {}
    while pos < len(data):
        (ext_id,) = struct.unpack_from("<B", data, pos)
        (length,) = struct.unpack_from("<I", data, pos + 1)
        pos += 5
        extensions[ext_id] = data[pos : pos + length]
        pos += length
    assert pos == len(data), "trailing bytes after the last extension"
    lo, hi = tile["min_height"], tile["max_height"]
    tile.update(
        count=count,
        u=u,
        v=v,
        q=q,
        heights=lo + q / 32767.0 * (hi - lo),
        triangles=np.array(indices, dtype=np.int64).reshape(-1, 3),
        edges=edges,
        extensions=extensions,
        index_bytes=size,
    )
    if 1 in extensions:
        raw = extensions[1]
        assert len(raw) == 2 * count
        tile["oct"] = np.frombuffer(raw, dtype=np.uint8).reshape(-1, 2)
        tile["normals"] = np.array([_oct_decode(int(a), int(b)) for a, b in tile["oct"]])
    return tile
