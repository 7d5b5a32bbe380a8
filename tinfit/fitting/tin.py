"""What a fit returns: a ``Tin`` (vertices, triangles, the report, display attributes) and its
``Report`` (counts, errors, why it stopped, the optimizer's moves and time)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from tinfit import _core
from tinfit.errors import TinfitError
from tinfit.io.mesh import Image, export
from tinfit.io.transform import Transform
from tinfit.io.window import Window
from tinfit.normals import vertex_normals


@dataclass(frozen=True)
class Report:
    """What a fit achieved: counts, errors over all valid samples (float64), why it stopped."""

    vertices: int
    triangles: int
    max_error: float
    rms_error: float
    stop_reason: str
    seconds: float
    tol: float
    valid_samples: int
    # The optimizer (``optimize``): its level, the greedy TIN's vertex count before it, the
    # moves it kept, its relocation rounds, and the seconds of each phase (greedy, optimize,
    # measure) in the core.
    optimize: str = "none"
    greedy_vertices: int = 0
    removed: int = 0
    relocated: int = 0
    optimize_rounds: int = 0
    # The blocks the core fitted the raster by, on all threads (1: one greedy loop).
    blocks: int = 1
    phase_seconds: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False, repr=False)
class Tin:
    """A triangulated irregular network.

    ``vertices`` (N, 3) float64 world coordinates; ``triangles`` (M, 3) uint32,
    counter-clockwise seen from +Z; ``grid`` (N, 2) the (column, row) sample of each vertex;
    ``shape`` the (H, W) of the heights it was fitted to.

    Display attributes are absent (None) until asked for, and every writer that can carry them
    writes them when present: ``normals`` (N, 3) unit vertex normals in world axes
    (``with_normals``), ``uv`` (N, 2) texture coordinates in [0, 1], u eastwards and v
    northwards — the OBJ/PLY convention, v = 0 on the image's bottom row (``with_uv``).

    ``write(path)`` writes it (the format from the suffix). Two TINs are equal only if they are
    the same object (compare ``vertices`` and ``triangles`` for equal meshes); the repr shows
    counts, not arrays.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    report: Report
    grid: np.ndarray
    transform: Transform
    z_scale: float = 1.0
    extras: dict[str, Any] = field(default_factory=dict)
    shape: tuple[int, int] | None = None
    normals: np.ndarray | None = None
    uv: np.ndarray | None = None

    def __repr__(self) -> str:
        parts = [f"{len(self.vertices)} vertices", f"{len(self.triangles)} triangles"]
        if self.report is not None:
            parts.append(f"max_error {self.report.max_error:.4g}")
        carried = [k for k in ("normals", "uv") if getattr(self, k) is not None]
        return f"<Tin {', '.join(parts)}{'; with ' + ' and '.join(carried) if carried else ''}>"

    def write(self, path: str | os.PathLike[str], *, texture: Image | None = None, local_origin: Sequence[float] | None = None) -> list[str]:
        """Writes this TIN to ``path`` in the format of its suffix (.obj, .ply, .stl, .glb),
        atomically, with the normals and UVs it carries; ``texture`` (an OBJ's or GLB's image)
        and ``local_origin`` (float32 formats) as ``tinfit.write`` takes them. Returns the paths
        written, the mesh first."""
        return export(self, path, texture=texture, local_origin=local_origin)

    def with_normals(self, normals: ArrayLike | None = None) -> Tin:
        """This TIN with vertex normals: area-weighted (``tinfit.normals``) unless given."""
        n = vertex_normals(self.vertices, self.triangles) if normals is None else np.asarray(normals, dtype=np.float64)
        if n.shape != (len(self.vertices), 3):
            raise TinfitError(f"normals: expected shape ({len(self.vertices)}, 3), got {n.shape}")
        return replace(self, normals=n)

    def with_uv(self, span: Window | Sequence[float] | None = None, *, offset: tuple[int, int] = (0, 0)) -> Tin:
        """This TIN with texture coordinates from its vertices' samples.

        A vertex at sample (r, c) of the full raster — its ``grid`` plus ``offset`` (row0, col0),
        the position of the fitted window in the raster — gets u = (c − c0)/(c1 − c0) and
        v = (r1 − r)/(r1 − r0), where ``span`` = (r0, r1, c0, c1) is the rectangle of grid
        coordinates [r0, r1] × [c0, c1] (numbers, fractional if need be) that the [0, 1]² square
        covers, or a ``Window``, whose samples' rectangle that is (``Window.span``): by default
        the whole raster fitted, [0, H − 1] × [0, W − 1], so u = c/(W − 1) and v = 1 − r/(H − 1).
        """
        if span is None:
            if self.shape is None:
                raise TinfitError("uv: this TIN does not know its raster's shape; give span (a Window, or grid coordinates r0, r1, c0, c1)")
            span = Window.whole(self.shape)
        if isinstance(span, Window):
            span = span.span
        if self.grid is None:
            raise TinfitError("uv: this TIN has no sample grid (Tin.grid) to take texture coordinates from")
        r0, r1, c0, c1 = (float(v) for v in span)
        if not (r1 > r0 and c1 > c0):
            raise TinfitError(f"uv: expected a span (r0, r1, c0, c1) with r1 > r0 and c1 > c0, got {span}")
        col = np.asarray(self.grid[:, 0], dtype=np.float64) + offset[1]
        row = np.asarray(self.grid[:, 1], dtype=np.float64) + offset[0]
        uv = np.column_stack([(col - c0) / (c1 - c0), (r1 - row) / (r1 - r0)])
        return replace(self, uv=uv)

    def sample(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """Heights of the TIN at world coordinates (x, y) by linear interpolation inside the
        triangle that contains each point (Section 4.2); NaN outside the TIN."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        shape = np.broadcast_shapes(x.shape, y.shape)
        q = np.column_stack([np.broadcast_to(x, shape).ravel(), np.broadcast_to(y, shape).ravel()])
        xy = np.ascontiguousarray(self.vertices[:, :2])
        z = np.ascontiguousarray(self.vertices[:, 2])
        tris = np.ascontiguousarray(self.triangles, dtype=np.uint32)
        return _core.sample_tin(xy, z, tris, np.ascontiguousarray(q)).reshape(shape)
