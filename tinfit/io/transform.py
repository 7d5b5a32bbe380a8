"""Where samples lie in the world: the ``Transform`` of a raster or window, the one the fit uses
(``world_transform``: the file's georeference, or DESIGN §2's default, with a pixel size and an
origin applied), the grid separate rasters share (``common_grid``), the check that world
coordinates stay finite (``check_world_range``), and the check of a file's georeference
(``check_grid``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from tinfit.errors import TinfitError


@dataclass(frozen=True)
class Transform:
    """Where samples lie in the world: (x0, y0) is the centre of the top-left sample of the whole
    raster, dx and dy the (positive) sample spacing, and (row0, col0) the position of a window in
    that raster (0, 0 for the whole). Sample (r, c) of the window lies at

        X = x0 + (col0 + c)·dx,   Y = y0 − (row0 + r)·dy,

    computed from the *global* sample index in this one order of float64 operations (``x``,
    ``y``), so a sample has bit-identical coordinates in every window that holds it: the seams
    of neighbouring tiles match exactly."""

    x0: float
    y0: float
    dx: float
    dy: float
    row0: int = 0
    col0: int = 0

    def __post_init__(self) -> None:
        for name in ("row0", "col0"):
            v = getattr(self, name)
            if isinstance(v, bool) or not float(v).is_integer():
                raise TinfitError(f"transform: {name} is a whole number of samples, got {v!r}")
            object.__setattr__(self, name, int(v))

    @staticmethod
    def default(height: int, dx: float = 1.0, dy: float = 1.0) -> Transform:
        """No georeference (DESIGN §2): the bottom-left sample at the world origin, Y northwards;
        with unit spacing y0 = H − 1, with a pixel size y0 = (H − 1)·dy."""
        return Transform(0.0, (height - 1) * float(dy), float(dx), float(dy))

    @staticmethod
    def parse(value: object) -> Transform:
        """A Transform, a 4-tuple (x0, y0, dx, dy), or a GDAL geotransform (6 numbers, no rotation,
        GDAL's origin being the top-left *corner*)."""
        if isinstance(value, Transform):
            return value
        try:
            v = [float(x) for x in value]
        except (TypeError, ValueError):
            raise TinfitError(f"transform: expected (x0, y0, dx, dy) or a GDAL 6-tuple, got {value!r}") from None
        if len(v) == 6:
            if v[2] != 0 or v[4] != 0:
                raise TinfitError("transform: rotated geotransforms are not supported")
            v = [v[0] + v[1] / 2, v[3] + v[5] / 2, v[1], -v[5]]
        if len(v) != 4 or not all(math.isfinite(x) for x in v) or v[2] <= 0 or v[3] <= 0:
            raise TinfitError(f"transform: expected finite (x0, y0, dx, dy) with dx, dy > 0, got {value!r}")
        return Transform(*v)

    def to_world(self, col: ArrayLike, row: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """World (X, Y) of the window's grid points (column, row), as float64; for whole samples
        the same bits as ``x`` and ``y``."""
        c, r = np.broadcast_arrays(np.asarray(col, dtype=np.float64), np.asarray(row, dtype=np.float64))
        grid = np.stack([c.ravel(), r.ravel()], axis=1)
        self.to_world_in_place(grid)
        return grid[:, 0].reshape(c.shape), grid[:, 1].reshape(r.shape)

    def window(self, row0: int, col0: int) -> Transform:
        """The transform of a window starting at (row0, col0) of this one's samples."""
        return replace(self, row0=self.row0 + int(row0), col0=self.col0 + int(col0))

    def to_world_in_place(self, grid: np.ndarray) -> None:
        """``to_world`` in place on the first two columns of an (N, K) float64 array of (column,
        row, …), without temporaries: X = x0 + (col0 + c)·dx, Y = y0 − (row0 + r)·dy."""
        x, y = grid[:, 0], grid[:, 1]
        x += self.col0
        x *= self.dx
        x += self.x0
        y += self.row0
        y *= self.dy
        np.subtract(self.y0, y, out=y)

    def x(self, col: ArrayLike) -> np.ndarray:
        """World X of the window's column(s) ``col`` (integers)."""
        return self.x0 + (self.col0 + np.asarray(col, dtype=np.int64)).astype(np.float64) * self.dx

    def y(self, row: ArrayLike) -> np.ndarray:
        """World Y of the window's row(s) ``row`` (integers)."""
        return self.y0 - (self.row0 + np.asarray(row, dtype=np.int64)).astype(np.float64) * self.dy

    def column(self, x: ArrayLike) -> np.ndarray:
        """The window column (a float) at world X: the inverse of ``x``."""
        return (np.asarray(x, dtype=np.float64) - self.x0) / self.dx - self.col0

    def row(self, y: ArrayLike) -> np.ndarray:
        """The window row (a float) at world Y: the inverse of ``y``."""
        return (self.y0 - np.asarray(y, dtype=np.float64)) / self.dy - self.row0

    def with_pixel_size(self, dx: float, dy: float) -> Transform:
        return replace(self, dx=float(dx), dy=float(dy))

    def with_origin(self, x0: float, y0: float) -> Transform:
        return replace(self, x0=float(x0), y0=float(y0))


def world_transform(
    georeference: object, full_height: int, *, offset: tuple[int, int] = (0, 0), pixel_size: object = None, origin: object = None
) -> Transform:
    """The transform a fit uses: the file's georeference (already placed at its window), or the
    default of DESIGN §2 for the whole raster shifted to the window at ``offset`` (row0, col0);
    then ``pixel_size`` (DX or (DX, DY)) and ``origin`` ((X, Y) of the whole raster's top-left
    sample) replace what they name. Without a georeference the pixel size scales the default,
    so the raster still sits on the origin with Y northwards: y0 = (H − 1)·DY."""
    ps_name, origin_name = "pixel_size", "origin"
    dx = dy = None
    if pixel_size is not None:
        ps = [pixel_size] if isinstance(pixel_size, (int, float)) else list(pixel_size)
        if len(ps) not in (1, 2):
            raise TinfitError(f"{ps_name}: expected DX or DX DY, got {pixel_size!r}")
        try:
            dx, dy = float(ps[0]), float(ps[-1])
        except (TypeError, ValueError):
            raise TinfitError(f"{ps_name}: expected numbers, got {pixel_size!r}") from None
        if not (math.isfinite(dx) and math.isfinite(dy) and dx > 0 and dy > 0):
            raise TinfitError(f"{ps_name}: expected positive sizes, got {pixel_size!r}")
    if georeference is not None:
        tf = Transform.parse(georeference)
        if dx is not None:
            tf = tf.with_pixel_size(dx, dy)
    else:
        tf = Transform.default(full_height, *((dx, dy) if dx is not None else ())).window(*offset)
    if origin is not None:
        try:
            ox, oy = (float(v) for v in origin)
        except (TypeError, ValueError):
            raise TinfitError(f"{origin_name}: expected X Y, got {origin!r}") from None
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise TinfitError(f"{origin_name}: expected finite X Y, got {origin!r}")
        tf = tf.with_origin(ox, oy)
    return tf


GRID_SLACK = 1e-6  # samples: origins this close to a whole number of samples apart are one grid


def common_grid(transforms: list[Transform | None]) -> list[Transform | None]:
    """The transforms of separate rasters (``None`` for one without a georeference), those that
    lie on one sample grid re-expressed on it: the same (x0, y0) for all (the westernmost and
    northernmost origins among them) and each raster's integer offset (row0, col0) in that grid.
    Rasters share a grid when their pixel sizes are equal and their top-left samples lie a whole
    number of samples apart (to ``GRID_SLACK`` of a sample, which absorbs the rounding of
    georeferences computed separately). A sample then has the same world coordinates in every
    raster that holds it, bit for bit, whatever the rounding of each file's own origin."""
    clusters: list[list[int]] = []
    present = [i for i, t in enumerate(transforms) if t is not None]
    for i in sorted(present, key=lambda i: (float(transforms[i].x(0)), -float(transforms[i].y(0)), i)):
        t = transforms[i]
        for members in clusters:
            ref = transforms[members[0]]
            if (t.dx, t.dy) == (ref.dx, ref.dy) and _whole((t.x(0) - ref.x(0)) / t.dx) and _whole((ref.y(0) - t.y(0)) / t.dy):
                members.append(i)
                break
        else:
            clusters.append([i])
    out = list(transforms)
    for members in clusters:
        if len(members) < 2:
            continue
        x0 = min(float(transforms[i].x(0)) for i in members)
        y0 = max(float(transforms[i].y(0)) for i in members)
        for i in members:
            t = transforms[i]
            col0, row0 = round((float(t.x(0)) - x0) / t.dx), round((y0 - float(t.y(0))) / t.dy)
            out[i] = Transform(x0, y0, t.dx, t.dy, row0, col0)
    return out


def _whole(samples) -> bool:
    return abs(float(samples) - round(float(samples))) <= GRID_SLACK


# The largest world extent along an axis: squares of coordinate differences (lengths, areas,
# normals, angles) stay finite in float64 below it.
WORLD_LIMIT = 1e150


def check_world_range(tf: Transform, z: np.ndarray, valid: np.ndarray, z_scale: float) -> None:
    """Refuses, before the fit, world coordinates that overflow: X and Y of the raster's corners
    (from ``transform``, ``pixel_size``, ``origin``) and Z = height × ``z_scale`` of the lowest and
    highest valid samples must be finite, and so must every length computed from them."""
    names = ("pixel_size/origin", "z_scale")
    h, w = z.shape
    with np.errstate(over="ignore", invalid="ignore"):
        xs, ys = tf.x([0, w - 1]), tf.y([0, h - 1])
        lo = float(np.min(z, where=valid, initial=np.inf))
        hi = float(np.max(z, where=valid, initial=-np.inf))
        zs = np.array([lo, hi]) * z_scale if lo <= hi else np.zeros(2)  # (no valid sample: no Z)
    for axis, pair, name in (("X", xs, names[0]), ("Y", ys, names[0]), ("Z", zs, names[1])):
        a, b = float(np.min(pair)), float(np.max(pair))
        if not (math.isfinite(a) and math.isfinite(b) and abs(a) < WORLD_LIMIT and abs(b) < WORLD_LIMIT):
            what = "heights × z-scale" if axis == "Z" else f"world {axis}"
            raise TinfitError(f"{name}: {what} from {a:.6g} to {b:.6g} overflow (beyond ±{WORLD_LIMIT:g})")


def check_grid(path, tf: Transform, shape, what: str) -> None:
    """A georeference every sample of an H×W raster can use: finite origin, positive finite
    spacing, finite far corner, and neighbouring samples at distinct float64 coordinates.
    ``what`` names where the numbers came from (the tags, the header keys)."""
    h, w = shape
    for name, v in (("origin x", tf.x0), ("origin y", tf.y0)):
        if not math.isfinite(v):
            raise TinfitError(f"{path}: {what}: {name} {v!r} is not finite")
    for name, v in (("pixel width", tf.dx), ("pixel height", tf.dy)):
        if not (math.isfinite(v) and v > 0):
            raise TinfitError(f"{path}: {what}: {name} {v!r} is not a positive size")
    # Python floats: an overflow is an inf to test, not a numpy warning.
    x1, y1 = tf.x0 + (w - 1) * tf.dx, tf.y0 - (h - 1) * tf.dy
    if not (math.isfinite(x1) and math.isfinite(y1)):
        raise TinfitError(f"{path}: {what}: the far corner of {h}×{w} samples lies at infinity")
    for name, step, ends in (("pixel width", tf.dx, (tf.x0, x1)), ("pixel height", tf.dy, (tf.y0, y1))):
        # Two ulps apart at the largest coordinate: consecutive samples never round together.
        if step < 2 * math.ulp(max(abs(e) for e in ends)):
            raise TinfitError(f"{path}: {what}: {name} {step!r} is below the float64 resolution of coordinates near {max(abs(e) for e in ends):g}")
