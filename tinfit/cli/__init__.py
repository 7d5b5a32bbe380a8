"""The ``tinfit`` command line: it alone speaks in flags (``--tile-size``); the library speaks in
keywords (``tile_size``), which ``options.as_flags`` translates in its messages.

    options     the knobs, defined once (name = fit() keyword = TOML key = --flag), their
                checks, presets (files, or shipped in tinfit/presets/), output checks
    fit, tiles, batch, features, stats, preview, delaunay
                one module per command: its parser (summary, flags, examples) and its run
    main        global flags anywhere on the line, the commands, exit statuses
"""

from tinfit.cli.main import main

__all__ = ["main"]
