"""Display: what a fitted mesh carries besides its geometry, and pictures and figures of it.

- ``outputs``: which of vertex normals, UVs and a texture a mesh carries (``Display``), and how a
  fitted window gets them (``dress``, ``make_texture``);
- ``texture``: hillshade, elevation colours, a user's PNG;
- ``stats``: triangle counts and angles beside Miles' Poisson–Delaunay density;
- ``preview``: a picture of a mesh over its DEM (``tinfit preview``).

Vertex normals themselves are ``tinfit.normals`` (below ``fitting``: ``Tin.with_normals``).
Imports ``tinfit.fitting`` and ``tinfit.io`` below it; nothing that tiles.
"""
