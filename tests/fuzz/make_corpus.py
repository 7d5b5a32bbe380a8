"""Writes the fuzzing seeds into ``corpus/``: small valid files of every format ``tinfit.read``
takes, each exercising a different branch of its reader (scanline and tiled EXR, half and
float, with tinfit's georeference attributes; strip, tiled, deflate, LZMA, LZW and BigTIFF GeoTIFF with each way of
georeferencing; 16-bit PNG; SRTM .hgt; ESRI ASCII grid with corner and centre origins; .npy
in both orders). Small files keep
mutations close to the headers, where the readers decide what to trust.

Run ``python tests/fuzz/make_corpus.py`` to rewrite them; the committed seeds are the corpus
(encoders may change their bytes between versions).
"""

from __future__ import annotations

import os

import numpy as np

CORPUS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def heights(h: int = 24, w: int = 19, seed: int = 0) -> np.ndarray:
    """A smooth bump with noise, not square (a transpose shows), in metres."""
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:h, 0:w]
    z = 300 + 80 * np.sin(r / 5.0) * np.cos(c / 4.0) + rng.normal(0, 2, (h, w))
    return z.astype(np.float32)


def _oiio_write(path, data, fmt, *, channels=("Z",), tile=None, compression=None):
    import OpenImageIO as oiio

    data = data.reshape(data.shape[0], data.shape[1], -1)
    spec = oiio.ImageSpec(data.shape[1], data.shape[0], data.shape[2], fmt)
    spec.channelnames = channels
    if tile:
        spec.tile_width = spec.tile_height = tile
    if compression:
        spec.attribute("compression", compression)
    out = oiio.ImageOutput.create(path)
    if not (out.open(path, spec) and out.write_image(data) and out.close()):
        raise RuntimeError(oiio.geterror())


def write_corpus(folder: str = CORPUS) -> list[str]:
    import tifffile

    os.makedirs(folder, exist_ok=True)
    z = heights()
    paths = []

    def at(name):
        paths.append(os.path.join(folder, name))
        return paths[-1]

    _oiio_write(at("scanline-zip.exr"), z, "float", compression="zip")
    _oiio_write(at("tiled-half-piz.exr"), np.stack([z, z / 2], axis=-1), "half", channels=("R", "G"), tile=8, compression="piz")
    _oiio_write(at("scanline-none.exr"), z[:9, :7], "float", compression="none")
    from tinfit.io.exr import write_exr  # tinfit's georeference and nodata attributes

    write_exr(at("georef-attributes.exr"), z[:9, :7], transform=(551000.5, 4183000.5, 2.0, 2.0), nodata=-9999.0, epsg=32610)

    geo = [
        (33550, "d", 3, (30.0, 30.0, 0.0)),  # ModelPixelScaleTag
        (33922, "d", 6, (0.0, 0.0, 0.0, 500000.0, 4100000.0, 0.0)),  # ModelTiepointTag
        (34735, "H", 16, (1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32610)),  # GeoKeyDirectoryTag
        (42113, "s", 0, "-9999", True),  # GDAL_NODATA
    ]
    zi = z.copy()
    zi[0, 0] = -9999
    tifffile.imwrite(at("geo-strips-float32.tif"), zi, extratags=geo, rowsperstrip=5)
    tifffile.imwrite(at("geo-tiled-int16.tif"), zi.astype(np.int16), extratags=geo, tile=(16, 16))
    tifffile.imwrite(at("geo-deflate.tif"), zi, extratags=geo, compression="zlib")
    # PixelIsPoint with a ModelTransformationTag in geographic degrees, big-endian.
    matrix = (1 / 3600, 0, 0, -122.0, 0, -1 / 3600, 0, 38.0, 0, 0, 0, 0, 0, 0, 0, 1)
    keys = (1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 2, 2048, 0, 1, 4326)
    tifffile.imwrite(at("geo-matrix-bigendian.tif"), z, byteorder=">", extratags=[(34264, "d", 16, matrix), (34735, "H", 16, keys)])

    # Codecs: LZMA (which OpenImageIO's libtiff lacks: tifffile decodes it), LZW with a
    # predictor; a BigTIFF.
    tifffile.imwrite(at("geo-lzma.tif"), zi, extratags=geo, compression="lzma", rowsperstrip=8)
    _oiio_write(at("lzw-predictor.tif"), z, "float", compression="lzw")
    tifffile.imwrite(at("bigtiff-int16.tif"), zi.astype(np.int16), bigtiff=True, extratags=geo, rowsperstrip=7)

    _oiio_write(at("u16.png"), (z * 100).astype(np.uint16), "uint16")
    _oiio_write(at("u16-small.png"), (z[:5, :6] * 100).astype(np.uint16), "uint16")

    n = 21
    zh = (heights(n, n, seed=1) - 250).astype(">i2")
    zh[3, 4] = -32768
    with open(at("N37W122.hgt"), "wb") as f:
        f.write(zh.tobytes())

    za = np.round(z[:8, :6].astype(np.float64), 2)
    za[1, 1] = -9999
    rows = [" ".join(f"{v:.2f}" for v in row) for row in za]
    with open(at("corner.asc"), "w") as f:
        f.write("\n".join(["ncols 6", "nrows 8", "xllcorner 100", "yllcorner 200", "cellsize 10", "NODATA_value -9999", *rows]) + "\n")
    with open(at("center.asc"), "w") as f:
        f.write("\n".join(["NCOLS 6", "NROWS 8", "XLLCENTER 105.5", "YLLCENTER 205", "CELLSIZE 0.5", *rows]) + "\n")

    np.save(at("c-order.npy"), z[:10, :9])
    np.save(at("fortran-int16.npy"), np.asfortranarray(z[:7, :8].astype(">i2")))
    return paths


if __name__ == "__main__":
    for p in write_corpus():
        print(p, os.path.getsize(p))
