"""Texture images for display meshes: a hillshade, an elevation colour ramp, or a user's PNG.

Generated images have one pixel per sample of the window they cover, row 0 at the top (north).
``hillshade`` is the standard Horn / ESRI formula; it takes heights with a one-sample halo
around the window so that tiles shade their shared border exactly as their neighbours do.
Images are PNG bytes (``Texture``), encoded by Pillow, the same bytes for the same pixels.
"""

from __future__ import annotations

import io
import math
import os
from dataclasses import dataclass

import numpy as np

from tinfit.errors import TinfitError, TinfitFileError
from tinfit.io.window import Window

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# A hypsometric tint, low to high: (fraction of the height range, RGB in 0–1).
ELEVATION_RAMP = (
    (0.00, (0.16, 0.40, 0.22)),
    (0.25, (0.47, 0.66, 0.33)),
    (0.50, (0.86, 0.81, 0.55)),
    (0.75, (0.62, 0.47, 0.33)),
    (1.00, (0.97, 0.97, 0.97)),
)


@dataclass(frozen=True)
class Texture:
    """An encoded PNG image, written beside an OBJ or embedded in a GLB as it is."""

    png: bytes
    width: int
    height: int

    def image(self):
        """The image as a loaded ``PIL.Image`` (to crop it for a tile)."""
        Image = _pillow()
        img = Image.open(io.BytesIO(self.png))
        img.load()
        return img


def _pillow():
    try:
        from PIL import Image
    except ImportError:
        raise TinfitError("textures need Pillow: pip install pillow") from None
    return Image


def hillshade(z_halo: np.ndarray, *, dx: float, dy: float, z_scale: float = 1.0, azimuth: float = 315.0, altitude: float = 45.0) -> np.ndarray:
    """(h, w) uint8 hillshade of the interior of an (h + 2, w + 2) array of heights.

    Horn's 3×3 gradient and ESRI's shading: with the neighbours a b c / d e f / g h i,
    dz/dx = ((c + 2f + i) − (a + 2d + g)) / (8·dx), dz/dy = ((g + 2h + i) − (a + 2b + c)) / (8·dy)
    (heights times ``z_scale``, so in world units like dx and dy), slope = atan(|∇z|),
    aspect = atan2(dz/dy, −dz/dx), and 255·(cos zenith·cos slope + sin zenith·sin slope·
    cos(azimuth_math − aspect)) clipped at 0, with zenith = 90° − altitude and
    azimuth_math = 360° − azimuth + 90°. Azimuth 315° is light from the north-west.
    """
    z = np.asarray(z_halo, dtype=np.float64) * z_scale
    a, b, c = z[:-2, :-2], z[:-2, 1:-1], z[:-2, 2:]
    d, f = z[1:-1, :-2], z[1:-1, 2:]
    g, h, i = z[2:, :-2], z[2:, 1:-1], z[2:, 2:]
    dzdx = ((c + 2 * f + i) - (a + 2 * d + g)) / (8.0 * dx)
    dzdy = ((g + 2 * h + i) - (a + 2 * b + c)) / (8.0 * dy)
    slope = np.arctan(np.hypot(dzdx, dzdy))
    aspect = np.arctan2(dzdy, -dzdx)
    zenith = math.radians(90.0 - altitude)
    azimuth_math = math.radians((360.0 - azimuth + 90.0) % 360.0)
    shade = math.cos(zenith) * np.cos(slope) + math.sin(zenith) * np.sin(slope) * np.cos(azimuth_math - aspect)
    return np.rint(np.clip(shade, 0.0, 1.0) * 255.0).astype(np.uint8)


def pad_halo(z: np.ndarray, have=(False, False, False, False)) -> np.ndarray:
    """Gives ``z`` a one-sample halo, replicating its edge on each side (top, bottom, left,
    right) that has no real halo yet (``have`` says which sides already carry one)."""
    top, bottom, left, right = (0 if h else 1 for h in have)
    return np.pad(np.asarray(z, dtype=np.float64), ((top, bottom), (left, right)), mode="edge")


def elevation_colors(z: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """(h, w, 3) uint8 colours of heights on ``ELEVATION_RAMP`` from ``lo`` (dark green) to ``hi``
    (snow); one range for a whole raster keeps its tiles' colours continuous."""
    span = hi - lo
    t = np.zeros(z.shape) if not span > 0 else np.clip((np.asarray(z, dtype=np.float64) - lo) / span, 0.0, 1.0)
    stops = np.array([s for s, _ in ELEVATION_RAMP])
    rgb = np.array([c for _, c in ELEVATION_RAMP])
    out = np.stack([np.interp(t, stops, rgb[:, k]) for k in range(3)], axis=-1)
    return np.rint(out * 255.0).astype(np.uint8)


def encode(pixels: np.ndarray) -> Texture:
    """A Texture of (h, w) grey or (h, w, 3) RGB uint8 pixels."""
    Image = _pillow()
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(pixels)).save(buf, format="PNG")
    return Texture(buf.getvalue(), pixels.shape[1], pixels.shape[0])


def load_png(path: str) -> Texture:
    """A user's PNG, checked to decode, kept as its own bytes."""
    if not os.path.isfile(path):
        raise TinfitFileError(f"texture: {path}: no such file (expected hillshade, elevation or a .png)", path)
    with open(path, "rb") as f:
        data = f.read()
    if not data.startswith(PNG_MAGIC):
        raise TinfitError(f"texture: {path}: not a PNG image")
    Image = _pillow()
    try:
        img = Image.open(io.BytesIO(data))
        img.load()
    except (OSError, ValueError, SyntaxError) as exc:
        raise TinfitError(f"texture: {path}: cannot read PNG ({' '.join(str(exc).split())})") from None
    return Texture(data, img.width, img.height)


def crop_for_window(texture: Texture, window: Window, full_shape) -> tuple[Texture, tuple[float, float, float, float]]:
    """The part of a whole-raster image that covers a window, and the span of grid coordinates
    it covers.

    The image is taken to cover the raster as the raster UVs do (column c at x = c/(W − 1) of
    its width, row r at y = r/(H − 1) of its height, from the top); the crop is the smallest
    whole-pixel box around the window's samples (grid coordinates ``window.span``), and the
    returned span (top, bottom, left, right), in fractional grid coordinates, is what its
    [0, 1]² covers — so the tile's UVs address the crop exactly. The whole raster's window
    returns the image untouched.
    """
    whole = Window.whole(full_shape)
    if window == whole:
        return texture, whole.span
    H, W = full_shape
    r0, r1, c0, c1 = window.span
    wi, hi = texture.width, texture.height
    x0 = min(math.floor(c0 / (W - 1) * wi), wi - 1)
    x1 = max(math.ceil(c1 / (W - 1) * wi), x0 + 1)
    y0 = min(math.floor(r0 / (H - 1) * hi), hi - 1)
    y1 = max(math.ceil(r1 / (H - 1) * hi), y0 + 1)
    img = texture.image().crop((x0, y0, x1, y1))
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    span = (y0 * (H - 1) / hi, y1 * (H - 1) / hi, x0 * (W - 1) / wi, x1 * (W - 1) / wi)
    return Texture(buf.getvalue(), x1 - x0, y1 - y0), span
