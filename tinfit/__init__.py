"""tinfit: terrain TINs with a guaranteed vertical error, on an exact Delaunay core.

The public API is this module: ``read`` a heightfield (or a ``Window`` of it), ``fit`` a TIN to
it, ``write`` the TIN (or ``Tin.write``); ``features`` and ``section44`` for Section 4.4's landforms; ``delaunay``
and ``voronoi`` for point sets. Every error is a ``TinfitError`` (a ``ValueError``); a file
that cannot be read at all is a ``TinfitFileError``, also an ``OSError``.

The package, one concept per module or sub-package, each importing only those above it in
this list (imports inside functions included; ``tests/test_layout.py`` checks it, and that no
module imports this facade):

    _core           the Rust extension (stubs in _core.pyi): refinement, Delaunay, borders,
                    Section 4.4's features
    errors          TinfitError, InternalError, TinfitFileError
    validate        checks of user values, messages naming the keyword
    triangulation   delaunay, voronoi: exact triangulations of point sets
    normals         area-weighted vertex normals, seam-exact partial sums
    io/             files in and out: window (a rectangle of samples, half-open, the one
                    convention), transform, nodata, raster (readers), exr (an EXR's
                    georeference attributes, an EXR writer), heights (the input contract of
                    fit and features), mesh/ (writers by suffix, a reader back), atomic
                    (temporary file, rename; run locks)
    landforms/      peaks, pits, ridge and valley lines; Section 4.4 seeds; GeoJSON
    fitting/        fit, Tin and Report, the seam-compatible border rule, feature seeding,
                    progress (one tqdm line per phase, its figure never decreasing)
    display/        what a mesh carries (normals, UVs, texture), textures, angle statistics,
                    the preview picture
    tiles/          plan, manifest, the resumable runner, executors, one task's work, the
                    two-phase seamed run, the tasks of tiles and batches
    cesium/         geodesy, the quantized-mesh encoder, the terrain pyramid (on tiles' runner)
    cli/            the ``tinfit`` command: options (every knob defined once, presets), one
                    module per command, main (global flags, exit statuses); it alone speaks in
                    flags (``--tile-size``), the library in keywords (``tile_size``)
"""

from tinfit._core import __version__, build_profile
from tinfit.errors import InternalError, TinfitError, TinfitFileError
from tinfit.fitting.fit import fit
from tinfit.fitting.tin import Report, Tin
from tinfit.io.mesh import export as write
from tinfit.io.raster import Raster, read
from tinfit.io.transform import Transform
from tinfit.io.window import Window
from tinfit.landforms.extract import Features
from tinfit.landforms.extract import extract as features
from tinfit.landforms.seeds import section44
from tinfit.triangulation import Triangulation, Voronoi, delaunay, voronoi

__all__ = [
    "__version__",
    "build_profile",
    "delaunay",
    "voronoi",
    "Triangulation",
    "Voronoi",
    "TinfitError",
    "TinfitFileError",
    "InternalError",
    "fit",
    "features",
    "Features",
    "section44",
    "Tin",
    "Report",
    "read",
    "write",
    "Raster",
    "Transform",
    "Window",
]
