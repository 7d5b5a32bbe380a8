"""tinfit: terrain TINs with a guaranteed vertical error, on an exact Delaunay core."""

from tinfit._core import __version__, build_profile
from tinfit.delaunay import Triangulation, Voronoi, delaunay, voronoi
from tinfit.errors import InternalError, TinfitError
from tinfit.features import Features, section44
from tinfit.features import extract as features
from tinfit.fit import Report, Tin, fit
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
