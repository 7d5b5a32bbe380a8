"""Features as GeoJSON: peaks and pits as Points, ridges and valleys as LineStrings.

Coordinates are world coordinates (``Transform.to_world``: X = x0 + (col0 + c)·dx,
Y = y0 − (row0 + r)·dy, the mapping the TIN's vertices use) with the sample's height ×
``z_scale`` as the third; each feature's properties name its ``kind`` and its grid samples (``col``/``row``), extrema also their
``prominence``. The collection carries the raster's ``shape`` and the resolved extraction
``options`` as foreign members. Floats are written by ``repr`` (they read back exactly), keys in a
fixed order: the same features give the same bytes.
"""

from __future__ import annotations

import json

import numpy as np

from tinfit.io.atomic import atomic_write
from tinfit.io.transform import Transform
from tinfit.validate import finite


def _xyz(tf: Transform, cr: np.ndarray, z, z_scale: float) -> list:
    x, y = tf.to_world(cr[:, 0], cr[:, 1])
    if z is None:
        return np.column_stack([x, y]).tolist()
    return np.column_stack([x, y, np.asarray(z, dtype=np.float64) * z_scale]).tolist()


def to_geojson(features, *, z_scale: float = 1.0) -> dict:
    z_scale = finite("z_scale", z_scale)
    tf = features.transform or Transform.default(features.shape[0])
    out = []
    for kind, pts, zs, prom in (
        ("peak", features.peaks, features.peak_heights, features.peak_prominence),
        ("pit", features.pits, features.pit_heights, features.pit_prominence),
    ):
        pts = np.asarray(pts, dtype=np.int64).reshape(-1, 2)
        coords = _xyz(tf, pts, zs, z_scale)
        for k, (c, r) in enumerate(pts.tolist()):
            props = {"kind": kind, "col": c, "row": r}
            if prom is not None:
                props["prominence"] = float(prom[k])
            out.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": coords[k]}, "properties": props})
    for kind, lines, zs in (("ridge", features.ridges, features.ridge_heights), ("valley", features.valleys, features.valley_heights)):
        for k, line in enumerate(lines):
            cr = np.asarray(line, dtype=np.int64).reshape(-1, 2)
            coords = _xyz(tf, cr, None if zs is None else zs[k], z_scale)
            props = {"kind": kind, "samples": cr.tolist()}
            out.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords}, "properties": props})
    doc = {"type": "FeatureCollection", "features": out, "shape": list(features.shape)}
    if features.options:
        doc["options"] = dict(features.options)
    return doc


def dumps(features, *, z_scale: float = 1.0) -> bytes:
    return (json.dumps(to_geojson(features, z_scale=z_scale), separators=(",", ":"), allow_nan=False) + "\n").encode()


def write_geojson(features, path, *, z_scale: float = 1.0) -> None:
    """Writes the features to ``path`` atomically (no partial file, a good one never replaced)."""
    data = dumps(features, z_scale=z_scale)
    with atomic_write(path, "wb") as f:
        f.write(data)
