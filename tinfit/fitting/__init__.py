"""Fitting a TIN to a heightfield with a guaranteed vertical error.

- ``fit``: ``fit(heights, tol=...)``, the one entry point: the input normalised, the core's
  greedy refinement and optimizer run with the GIL released, the TIN in world coordinates;
- ``tin``: ``Tin`` and ``Report``, what a fit returns;
- ``border``: the seam rule of ``fixed_border=True`` (a tile's border vertices from its border
  samples, a band beside them and the tolerance alone);
- ``seeding``: Section 4.4's feature seeding (``features=``), from ``tinfit.landforms``;
- ``progress``: the progress on a terminal: one line per phase (read, fit, write; tiles), a
  figure that never decreases, elapsed time.

Imports ``tinfit.io`` and ``tinfit.landforms`` below it; nothing that displays or tiles.
"""
