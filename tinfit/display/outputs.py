"""Display outputs: which of vertex normals, UVs and a texture image a mesh carries, and how a
fitted window gets them.

- Normals: area-weighted (``tinfit.normals``); tiles and batch files combine the faces of
  every neighbour at a shared border vertex (``tinfit.tiles.seams``), so seams get no lighting step.
- UVs (``Tin.with_uv``): 0–1 across the whole raster (u = c/(W − 1), v = 1 − r/(H − 1)), so a
  tile's UVs continue its neighbour's — unless the mesh carries a texture, whose image the UVs
  then address: a generated texture (hillshade, elevation) covers exactly the fitted window,
  one pixel per sample; a user's PNG covers the whole raster, and a tile gets the crop of it
  around its window. For one whole raster all three coincide.
- Formats: OBJ and GLB carry all three, PLY normals and UVs, STL none (refused, not dropped).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass

import numpy as np

from tinfit.display import texture as tx
from tinfit.display.texture import pad_halo
from tinfit.errors import TinfitError
from tinfit.io.mesh import check_carries
from tinfit.io.nodata import filled
from tinfit.io.raster import read
from tinfit.io.window import Window

KINDS = ("hillshade", "elevation")


@dataclass(frozen=True)
class Display:
    normals: bool = False
    uv: bool = False
    texture: str | None = None  # "hillshade", "elevation", or the absolute path of a PNG

    @staticmethod
    def parse(*, normals=False, uv=False, texture=None) -> "Display":
        """Checks the options; ``texture`` implies ``uv``; a PNG must exist and decode."""
        for name, v in (("normals", normals), ("uv", uv)):
            if v is not None and not isinstance(v, (bool, np.bool_)):
                raise TinfitError(f"{name}: expected true or false, got {v!r}")
        if texture is not None:
            if not isinstance(texture, str) or not texture:
                raise TinfitError(f"texture: expected hillshade, elevation or a .png file, got {texture!r}")
            if texture not in KINDS:
                from tinfit.display.texture import load_png

                load_png(texture)
                texture = os.path.abspath(texture)
        return Display(bool(normals), bool(uv) or texture is not None, texture)

    @property
    def wanted(self) -> tuple[str, ...]:
        return tuple(k for k, on in (("normals", self.normals), ("uv", self.uv), ("texture", self.texture)) if on)

    @property
    def texture_file(self) -> str | None:
        return self.texture if self.texture is not None and self.texture not in KINDS else None

    def check_output(self, suffix: str, what: str) -> None:
        """Refuses a format that cannot carry what was asked for (``what`` names the file or
        the format option): ``tinfit.io.mesh.check_carries``."""

        check_carries(suffix, self.wanted, what)

    def record(self) -> dict:
        """The options as a manifest or report records them (a PNG by path and content)."""
        out = {k: True for k in ("normals", "uv") if getattr(self, k)}
        if self.texture is not None:
            out["texture"] = self.texture
        if self.texture_file:
            with open(self.texture_file, "rb") as f:
                out["texture_sha256"] = hashlib.sha256(f.read()).hexdigest()
        return out


def heights_with_halo(path: str, window: Window, full_shape, *, channel=None, nodata=None, halo: bool = True):
    """The heights of a window with a one-sample halo: read from the file where the raster
    extends beyond the window (if ``halo``), the edge replicated where it does not; nodata
    filled from the nearest valid sample (as the fit does). A halo that cannot be read (a
    corrupt block beyond the window, whose tile fails anyway) is replicated too. Returns
    (heights, whether the halo is as asked)."""
    with_halo = window.grow(1, within=full_shape) if halo else window
    have = tuple(m > 0 for m in with_halo.margins(window))
    try:
        raster = read(path, window=with_halo, channel=channel, nodata=nodata)
        complete = True
    except TinfitError:
        if not any(have):
            raise
        have, complete = (False,) * 4, False
        raster = read(path, window=window, channel=channel, nodata=nodata)
    return pad_halo(filled(raster.z, raster.nodata), have), complete


def make_texture(display: Display, halo: np.ndarray | None, window: Window, full_shape, *, transform, z_scale=1.0, elevation_range=None):
    """The texture of a window and the span of grid coordinates its image covers (for
    ``Tin.with_uv``). ``halo``: the window's heights with a one-sample halo (hillshade,
    elevation); ``elevation_range``: the (lo, hi) of the whole raster."""
    span = window.span
    if display.texture == "hillshade":
        return tx.encode(tx.hillshade(halo, dx=transform.dx, dy=transform.dy, z_scale=z_scale)), span
    if display.texture == "elevation":
        lo, hi = elevation_range
        return tx.encode(tx.elevation_colors(halo[1:-1, 1:-1], lo, hi)), span
    return tx.crop_for_window(tx.load_png(display.texture), window, full_shape)


def dress(tin, display: Display, *, full_shape, offset=(0, 0), span=None, normals=None):
    """The TIN with what ``display`` asks for: normals (area-weighted unless given) and UVs over
    ``span`` (default: the whole raster of ``full_shape``), its grid shifted by ``offset``."""
    if display.normals:
        tin = tin.with_normals(normals)
    if display.uv:
        tin = tin.with_uv(span if span is not None else Window.whole(full_shape).span, offset=offset)
    return tin


def sidecar_paths(path: str, display: Display) -> list[str]:
    """The files written beside a mesh: an OBJ with a texture gets STEM.mtl and STEM.png."""
    stem, suffix = os.path.splitext(path)
    if display.texture is not None and suffix.lower() == ".obj":
        return [stem + ".mtl", stem + ".png"]
    return []


def check_not_inputs(outputs, inputs) -> None:
    """Refuses to write a sidecar over an input (an OBJ's texture dem.png beside dem.obj, when dem.png is the input)."""
    for out in outputs:
        for inp in inputs:
            if inp and os.path.exists(out) and os.path.exists(inp) and os.path.samefile(out, inp):
                raise TinfitError(f"{out}: would overwrite the input {inp}; choose another output name")
