"""Seeded synthetic heightfields, the degenerate beside the pretty, and a writer for them.

Every generator returns an (H, W) float32 array, row 0 at the top, deterministic for its
arguments. ``python -m data_synth NAME SIZE -o dem.tif`` writes one as .tif (a GeoTIFF when the
field has a pixel size: ``terrain``, or ``--pixel-size``), .exr (the same georeference in
tinfit's header attributes), .png or .npy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _spectral(h: int, w: int, seed: int, amplitude) -> np.ndarray:
    """An (h, w) float64 random field by spectral synthesis, scaled to 0…1: each Fourier coefficient
    is a Gaussian times ``amplitude(f)`` (f the radial frequency in cycles per sample) with a
    uniform random phase; the mean is dropped."""
    rng = np.random.default_rng(seed)
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.fft.rfftfreq(w)[None, :]
    f = np.hypot(fx, fy)
    f[0, 0] = 1.0
    amp = amplitude(f)
    amp[0, 0] = 0.0
    phase = rng.uniform(0, 2 * np.pi, amp.shape)
    spectrum = amp * (rng.standard_normal(amp.shape) + 0j) * np.exp(1j * phase)
    z = np.fft.irfft2(spectrum, s=(h, w))
    return (z - z.min()) / (np.ptp(z) or 1.0)


def fbm(size: int, seed: int = 0, beta: float = 3.0, relief: float = 1000.0, width: int | None = None) -> np.ndarray:
    """Fractional Brownian surface by spectral synthesis: power ∝ f^−beta, heights 0…relief."""
    z = _spectral(size, width or size, seed, lambda f: f ** (-beta / 2.0))
    return (z * relief).astype(np.float32)


def terrain(size: int, seed: int = 0, beta: float = 4.0, relief: float = 250.0, rolloff: float | None = None, width: int | None = None) -> np.ndarray:
    """Hill country, the quick start's field: fBm with power ∝ f^−beta — smoother at short range
    than Brownian ``fbm`` (beta 3), as real DEMs are — times 1/(1 + (f·rolloff)²) when ``rolloff``
    is given (a further f^−2 at wavelengths under ``rolloff`` samples), heights 0…relief.
    Meant to be read at ``PIXEL_SIZE["terrain"]`` (10 m): 1025² samples are then 10 km of
    rolling hills, relief 250 m, slopes of 4–6° on average and at most 15–22° (seeds 0–7)."""

    def amplitude(f):
        a = f ** (-beta / 2.0)
        return a if rolloff is None else a / np.sqrt(1.0 + (f * rolloff) ** 2)

    return (_spectral(size, width or size, seed, amplitude) * relief).astype(np.float32)


def ridged(size: int, seed: int = 0, relief: float = 1000.0) -> np.ndarray:
    """Ridged surface: sharp crests where an fBm field crosses its median."""
    base = fbm(size, seed, beta=2.6, relief=2.0).astype(np.float64) - 1.0
    z = 1.0 - np.abs(base - np.median(base))
    z = (z - z.min()) / (np.ptp(z) or 1.0)
    return (z**2 * relief).astype(np.float32)


def plane(size: int, seed: int = 0, gx: float = 0.75, gy: float = -0.5, z0: float = 100.0) -> np.ndarray:
    r, c = np.mgrid[0:size, 0:size]
    return (z0 + gx * c + gy * r).astype(np.float32)


def flat(size: int, seed: int = 0, z0: float = 42.0) -> np.ndarray:
    return np.full((size, size), z0, dtype=np.float32)


def spike(size: int, seed: int = 0, height: float = 500.0) -> np.ndarray:
    z = np.zeros((size, size), dtype=np.float32)
    z[size // 3, (2 * size) // 3] = height
    return z


def stairs(size: int, seed: int = 0, steps: int = 7, rise: float = 10.0) -> np.ndarray:
    """Terraces: vertical cliffs between flat treads, diagonal to the grid."""
    r, c = np.mgrid[0:size, 0:size]
    return (np.floor((r + c) * steps / (2 * size)) * rise).astype(np.float32)


def strip(size: int, seed: int = 0, vertical: bool = False) -> np.ndarray:
    """A 2×N strip (N×2 with ``vertical``): the thinnest raster there is."""
    z = fbm(max(size, 8), seed)[:2, :size]
    return np.ascontiguousarray(z.T if vertical else z)


def nan_holes(size: int, seed: int = 0, holes: int = 6) -> np.ndarray:
    """fBm with round NaN holes (nodata)."""
    z = fbm(size, seed)
    rng = np.random.default_rng(seed + 1)
    r, c = np.mgrid[0:size, 0:size]
    for _ in range(holes):
        cy, cx = rng.uniform(0, size, 2)
        rad = rng.uniform(size / 30, size / 8)
        z[(r - cy) ** 2 + (c - cx) ** 2 < rad**2] = np.nan
    return z


def nodata_corners(size: int, seed: int = 0, sentinel: float = -9999.0) -> np.ndarray:
    """fBm whose four corner regions are nodata, marked with a sentinel (not NaN)."""
    z = fbm(size, seed)
    k = max(size // 5, 1)
    for rs in (slice(0, k), slice(size - k, size)):
        for cs in (slice(0, k), slice(size - k, size)):
            z[rs, cs] = sentinel
    return z


def white_noise(size: int, seed: int = 0, relief: float = 10.0) -> np.ndarray:
    return (np.random.default_rng(seed).random((size, size)) * relief).astype(np.float32)


def pyramid(size: int, seed: int = 0, height: float = 300.0) -> np.ndarray:
    r, c = np.mgrid[0:size, 0:size]
    m = (size - 1) / 2
    return (height * (1 - np.maximum(np.abs(r - m), np.abs(c - m)) / m)).astype(np.float32)


def cone(size: int, seed: int = 0, height: float = 300.0) -> np.ndarray:
    r, c = np.mgrid[0:size, 0:size]
    m = (size - 1) / 2
    return (height * np.clip(1 - np.hypot(r - m, c - m) / m, 0, None)).astype(np.float32)


HEIGHTFIELDS = {
    "fbm": fbm,
    "terrain": terrain,
    "ridged": ridged,
    "plane": plane,
    "flat": flat,
    "spike": spike,
    "stairs": stairs,
    "strip": strip,
    "strip-vertical": lambda size, seed=0: strip(size, seed, vertical=True),
    "nan-holes": nan_holes,
    "nodata-corners": nodata_corners,
    "white-noise": white_noise,
    "pyramid": pyramid,
    "cone": cone,
}


# The sample spacing (metres) a field is meant to be read at; ``python -m data_synth`` writes it
# as the GeoTIFF georeference. Fields not listed have none unless ``--pixel-size`` gives one.
PIXEL_SIZE = {"terrain": 10.0}


@dataclass(frozen=True)
class Georeference:
    """Where the samples lie, in tinfit's convention (``tinfit.Transform``): (x0, y0) is the centre
    of the top-left sample, dx and dy the spacing (metres, positive, Y northwards), in the
    projected CRS ``epsg`` (default UTM zone 10N on WGS 84)."""

    x0: float = 500000.0
    y0: float = 4200000.0
    dx: float = 10.0
    dy: float = 10.0
    epsg: int = 32610

    def geotiff_tags(self) -> list:
        """tifffile ``extratags``: ModelPixelScale, one ModelTiepoint (the top-left sample's
        corner, the raster being PixelIsArea) and the GeoKeys of a projected CRS in metres."""
        keys = (1, 1, 0, 4,  # GeoKeyDirectory version 1.1.0, 4 keys: (key, location 0 = inline, count, value)
                1024, 0, 1, 1,  # GTModelTypeGeoKey: projected
                1025, 0, 1, 1,  # GTRasterTypeGeoKey: PixelIsArea
                3072, 0, 1, self.epsg,  # ProjectedCSTypeGeoKey
                3076, 0, 1, 9001)  # ProjLinearUnitsGeoKey: metre
        corner = (self.x0 - self.dx / 2, self.y0 + self.dy / 2)
        return [(33550, "d", 3, (self.dx, self.dy, 0.0)),
                (33922, "d", 6, (0.0, 0.0, 0.0, corner[0], corner[1], 0.0)),
                (34735, "H", len(keys), keys)]


# The nodata sentinel a field fills some samples with; written as GDAL_NODATA (.tif) or
# tinfit:nodata (.exr).
NODATA = {"nodata-corners": -9999.0}


def write(z: np.ndarray, path: str, *, tile: int | None = None, georeference: Georeference | None = None, nodata: float | None = None) -> None:
    """Writes heights as .npy, .exr (float32, channel Z; tiled with ``tile``), .tif (float32,
    tiled with ``tile``) or .png (16-bit: heights must be integers in 0…65535). ``georeference``
    and ``nodata`` are recorded in a .tif (GeoTIFF tags, GDAL_NODATA) and an .exr (tinfit's
    header attributes, through ``tinfit.io.exr``); .npy and .png record neither."""
    import os

    suffix = os.path.splitext(path)[1].lower()
    if suffix == ".npy":
        np.save(path, z)
        return
    if suffix in (".tif", ".tiff"):
        import tifffile

        tags = georeference.geotiff_tags() if georeference else []
        if nodata is not None:
            tags.append((42113, "s", 0, f"{nodata:.17g}"))  # GDAL_NODATA
        tifffile.imwrite(path, z.astype(np.float32), photometric="minisblack", metadata=None,
                         tile=(tile, tile) if tile else None, extratags=tags)
        return
    if suffix == ".exr":
        from tinfit.io.exr import write_exr
        from tinfit.io.transform import Transform

        geo = georeference
        write_exr(path, z, transform=Transform(geo.x0, geo.y0, geo.dx, geo.dy) if geo else None,
                  nodata=nodata, epsg=geo.epsg if geo else None, tile=tile)
        return
    if suffix != ".png":
        raise ValueError(f"{path}: write .npy, .exr, .tif or .png")
    import OpenImageIO as oiio

    if np.isnan(z).any() or z.min() < 0 or z.max() > 65535 or (np.round(z) != z).any():
        raise ValueError("16-bit PNG holds integers 0…65535: round or rescale the heights first")
    spec = oiio.ImageSpec(z.shape[1], z.shape[0], 1, "uint16")
    spec.channelnames = ("Z",)
    if tile:
        spec.tile_width = spec.tile_height = tile
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, spec) or not out.write_image(z.astype(np.uint16)[..., None]) or not out.close():
        raise OSError(f"{path}: {oiio.geterror()}")


def _lattice(ix: np.ndarray, iy: np.ndarray, octave: int, seed: int) -> np.ndarray:
    """A fixed pseudo-random value in [0, 1) per integer lattice point (an integer hash)."""
    h = (ix.astype(np.uint64) * np.uint64(0x9E3779B1) + iy.astype(np.uint64) * np.uint64(0x85EBCA77)
         + np.uint64((octave * 0x27D4EB2F + seed * 0x165667B1) & 0xFFFFFFFF))
    h ^= h >> np.uint64(15)
    h *= np.uint64(0x2C1B3C6D)
    h ^= h >> np.uint64(12)
    h *= np.uint64(0x297A2D39)
    h ^= h >> np.uint64(15)
    return (h & np.uint64(0xFFFFFF)).astype(np.float32) / np.float32(1 << 24)


def value_fbm_window(r0: int, r1: int, c0: int, c1: int, seed: int = 0, base: int = 2048, octaves: int = 10, relief: float = 1000.0) -> np.ndarray:
    """Rows r0…r1−1, columns c0…c1−1 of an unbounded fBm made of value-noise octaves (lattice
    spacing ``base`` samples, halving per octave). Any window is computed on its own, so a huge
    raster can be written tile by tile in bounded memory."""
    r = np.arange(r0, r1, dtype=np.float64)[:, None]
    c = np.arange(c0, c1, dtype=np.float64)[None, :]
    z = np.zeros((r1 - r0, c1 - c0), dtype=np.float32)
    amp, spacing, total = 1.0, float(base), 0.0
    for o in range(octaves):
        fy, fx = r / spacing, c / spacing
        iy, ix = np.floor(fy), np.floor(fx)
        ty, tx = (fy - iy).astype(np.float32), (fx - ix).astype(np.float32)
        ty, tx = ty * ty * (3 - 2 * ty), tx * tx * (3 - 2 * tx)  # smoothstep
        iy, ix = iy.astype(np.int64) + (1 << 20), ix.astype(np.int64) + (1 << 20)
        v00, v01 = _lattice(ix, iy, o, seed), _lattice(ix + 1, iy, o, seed)
        v10, v11 = _lattice(ix, iy + 1, o, seed), _lattice(ix + 1, iy + 1, o, seed)
        top = v00 + (v01 - v00) * tx
        bottom = v10 + (v11 - v10) * tx
        z += np.float32(amp) * (top + (bottom - top) * ty)
        total += amp
        amp *= 0.5
        spacing /= 2.0
    return z * np.float32(relief / total)


def write_tiled_exr(path: str, size: int, *, tile: int = 256, seed: int = 0, relief: float = 1000.0) -> None:
    """Writes a size×size float32 EXR of ``value_fbm_window`` tile by tile (memory: one row of
    tiles). Through OpenImageIO, whose binding writes one tile at a time; the OpenEXR
    package's (``write`` above) takes whole images only. The field has no georeference."""
    import OpenImageIO as oiio

    spec = oiio.ImageSpec(size, size, 1, "float")
    spec.channelnames = ("Z",)
    spec.tile_width = spec.tile_height = tile
    spec.attribute("compression", "zip")
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, spec):
        raise OSError(f"{path}: {oiio.geterror()}")
    for y in range(0, size, tile):
        y1 = min(y + tile, size)
        band = value_fbm_window(y, y1, 0, size, seed=seed, relief=relief)
        for x in range(0, size, tile):
            x1 = min(x + tile, size)
            block = np.zeros((tile, tile, 1), dtype=np.float32)
            block[: y1 - y, : x1 - x, 0] = band[:, x:x1]
            if not out.write_tile(x, y, 0, block):
                raise OSError(f"{path}: {oiio.geterror()}")
    if not out.close():
        raise OSError(f"{path}: {oiio.geterror()}")


HEIGHTFIELDS["value-fbm"] = lambda size, seed=0, relief=1000.0: value_fbm_window(0, size, 0, size, seed=seed, relief=relief)
