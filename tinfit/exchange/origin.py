"""The local origin of float32 formats: coordinates are stored relative to it so that no
precision is lost to large world coordinates (UTM metres, say), and it is recorded in the file."""

import numpy as np


def local_origin(vertices: np.ndarray) -> np.ndarray:
    """The centre of the vertices' bounding box, in float64."""
    return (vertices.min(axis=0) + vertices.max(axis=0)) / 2.0


def relative(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    o = local_origin(vertices)
    return o, (vertices - o).astype(np.float32)


def origin_text(o: np.ndarray) -> str:
    return "tinfit_origin {!r} {!r} {!r}".format(*(float(v) for v in o))
