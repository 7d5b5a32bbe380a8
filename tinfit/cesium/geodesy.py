"""The WGS84 ellipsoid: geodetic longitude, latitude and height to Earth-centred, Earth-fixed
(ECEF) coordinates, and the ellipsoid's outward normal — what Cesium's quantized-mesh tiles
are expressed in."""

from __future__ import annotations

import numpy as np

A = 6378137.0  # semi-major axis, metres
F = 1.0 / 298.257223563  # flattening
B = A * (1.0 - F)  # semi-minor axis
E2 = F * (2.0 - F)  # first eccentricity squared
RADII = np.array([A, A, B])


def ecef(lon_deg, lat_deg, height) -> np.ndarray:
    """(N, 3) ECEF metres of geodetic points (degrees, metres above the ellipsoid)."""
    lon = np.radians(np.asarray(lon_deg, dtype=np.float64))
    lat = np.radians(np.asarray(lat_deg, dtype=np.float64))
    h = np.asarray(height, dtype=np.float64)
    sin_lat, cos_lat = np.sin(lat), np.cos(lat)
    n = A / np.sqrt(1.0 - E2 * sin_lat * sin_lat)  # prime-vertical radius of curvature
    out = np.empty(np.broadcast(lon, lat, h).shape + (3,))
    out[..., 0] = (n + h) * cos_lat * np.cos(lon)
    out[..., 1] = (n + h) * cos_lat * np.sin(lon)
    out[..., 2] = (n * (1.0 - E2) + h) * sin_lat
    return out


def up(lon_deg, lat_deg) -> np.ndarray:
    """(N, 3) unit outward normals of the ellipsoid (the geodetic vertical) at the points."""
    lon = np.radians(np.asarray(lon_deg, dtype=np.float64))
    lat = np.radians(np.asarray(lat_deg, dtype=np.float64))
    out = np.empty(np.broadcast(lon, lat).shape + (3,))
    out[..., 0] = np.cos(lat) * np.cos(lon)
    out[..., 1] = np.cos(lat) * np.sin(lon)
    out[..., 2] = np.sin(lat)
    return out
