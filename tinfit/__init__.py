"""tinfit: terrain TINs with a guaranteed vertical error, on an exact Delaunay core."""

from tinfit._core import __version__, build_profile
from tinfit.triangulation import Triangulation, Voronoi, delaunay, voronoi
from tinfit.errors import InternalError, TinfitError
from tinfit.landforms.extract import Features
from tinfit.landforms.seeds import section44
from tinfit.landforms.extract import extract as features
from tinfit.fitting.tin import Report, Tin
from tinfit.fitting.fit import fit
from tinfit.io.raster import Raster, read
from tinfit.io.transform import Transform

__all__ = [
    "__version__",
    "build_profile",
    "delaunay",
    "voronoi",
    "Triangulation",
    "Voronoi",
    "TinfitError",
    "InternalError",
    "fit",
    "features",
    "Features",
    "section44",
    "Tin",
    "Report",
    "read",
    "Raster",
    "Transform",
]
