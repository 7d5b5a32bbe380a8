"""Cesium terrain: a longitude/latitude raster as a quantized-mesh-1.0 pyramid.

- ``geodesy``: the WGS84 ellipsoid, ECEF coordinates and the geodetic vertical;
- ``quantized_mesh``: the tile encoder;
- ``pyramid``: zooms, each tile's grid and fit, seam-exact normals, ``layer.json``, on the
  tiles' resumable runner.
"""
