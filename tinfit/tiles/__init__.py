"""Tiles and batches: watertight seams, bounded memory, resumable runs, any executor.

- ``plan``: the tiles of a raster (neighbours share a row or column of samples);
- ``manifest``: ``OUTDIR/manifest.json``, what a re-run takes as done;
- ``runner``: the output directory held for a run, and the resumable loop over an executor
  (also the Cesium pyramid's);
- ``executors``: a local process pool or a Dask cluster, and how a run stops;
- ``work``: what one task does in a worker (read its window, fit, dress, write);
- ``seams``: the two-phase run of outputs that need the neighbours (seam normals, one
  elevation range);
- ``tasks``: the tasks of a tiled run or a batch, and ``run_tiles``.

Imports ``tinfit.display``, ``tinfit.fitting`` and ``tinfit.io`` below it.
"""
