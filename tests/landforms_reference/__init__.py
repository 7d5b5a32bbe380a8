"""The numpy implementation of Section 4.4's feature extraction, as it was before the Rust core
took it over (tinfit 0.1.0, commit 6b4d8a0): kept as an independent oracle.

``extract`` and ``seeds.section44`` are the reference the tests compare ``tinfit.features`` and
``tinfit.section44`` with, array for array; ``flow``, ``extrema``, ``lines``, ``skeleton`` and
``surface`` are the steps, compared one by one. Only the input handling (``tinfit.io``,
``tinfit.validate``), the ``Features`` class and the errors come from tinfit itself. Do not
change these modules to follow tinfit: a difference is what they are here to find.
"""
