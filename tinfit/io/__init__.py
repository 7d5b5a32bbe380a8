"""Files in and out: what tinfit reads and writes, and nothing it computes.

- ``window``: a rectangle of samples (``Window``, half-open), the one way every module names one;
- ``transform``: where samples lie in the world (``Transform``, ``world_transform``);
- ``nodata``: valid samples and stand-in heights for the others;
- ``raster``: heightfield readers (``read``, ``Raster``), whole or by window;
- ``exr``: an EXR's georeference and nodata as header attributes (checked), and ``write_exr``;
- ``heights``: the one heights contract of ``fit`` and ``features`` (an array or a ``Raster``);
- ``mesh``: mesh writers, one module per format, a registry keyed by suffix, and a reader back;
- ``atomic``: output written to a temporary file and renamed into place; run locks.

Imports only ``tinfit.errors`` and ``tinfit.validate`` from the rest of tinfit.
"""
