"""Landforms (the paper's terrain features, Section 4.4): peaks, pits, ridge and valley lines.

- ``extract``: ``extract(heights, ...)`` → ``Features``; the method, step by step, and why this
  ridge detector, in its docstring;
- ``surface`` (the filtered surface, ridge-ness, noise) → ``flow`` (steepest-ascent forest,
  basins, prominence) → ``extrema`` (peaks and pits) and ``lines``/``skeleton`` (ridge lines);
- ``seeds``: Section 4.4's seeds and segments of a feature-fitted TIN (``section44``);
- ``geojson``: the features as GeoJSON, written atomically.

The steps run in the Rust core (``tinfit_core::landforms``, bound in ``tinfit._core``): the
modules here check and convert, and ``extract`` hands the filtered surface to one core call that
works on f and −f at once. The numpy implementation they replaced is kept in
``tests/landforms_reference/`` as the oracle the tests compare with, array for array.

Imports ``tinfit.io`` (heights, transform, nodata, atomic) below it; nothing that fits.
"""
