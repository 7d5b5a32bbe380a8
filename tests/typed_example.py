"""A small script using tinfit's public API, fully typed: ``tests/test_typing.py`` runs it, and
runs ``mypy --strict`` on it against the package's annotations and ``tinfit/_core.pyi``.

    python tests/typed_example.py OUTDIR
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import numpy.typing as npt

import tinfit


def terrain(n: int) -> npt.NDArray[np.float64]:
    """A smooth hill with a ridge: something to fit."""
    y, x = np.mgrid[0:n, 0:n] / (n - 1)
    return np.asarray(100.0 * np.exp(-((x - 0.5) ** 2 + (y - 0.4) ** 2) * 8.0) + 20.0 * np.abs(np.sin(6.0 * x)), dtype=np.float64)


def main(outdir: Path) -> list[str]:
    z = terrain(65)
    np.save(outdir / "dem.npy", z)
    window: tinfit.Window = tinfit.Window(0, 65, 0, 65)
    raster: tinfit.Raster = tinfit.read(outdir / "dem.npy", window=window)
    assert raster.window == window.grow(1, within=(65, 65)) and raster.window.shape == (65, 65)
    assert tinfit.read(outdir / "dem.npy", window=(0, 65, 0, 65)).window.first_last() == [0, 64, 0, 64]
    tin: tinfit.Tin = tinfit.fit(raster, tol=0.5, max_vertices=2000, transform=(500.0, 900.0, 2.0, 2.0))
    report: tinfit.Report = tin.report
    assert report.max_error <= 0.5 and tin == tin and tin != tinfit.fit(z, tol=0.5)
    heights: npt.NDArray[np.float64] = tin.sample(np.array([510.0]), np.array([880.0]))
    lit: tinfit.Tin = tin.with_normals().with_uv()
    written: list[str] = lit.write(outdir / "tin.obj") + tinfit.write(tin, outdir / "tin.ply")
    found: tinfit.Features = tinfit.features(raster, sigma=1.5)
    seeds, segments = tinfit.section44(found)
    tri: tinfit.Triangulation = tinfit.delaunay(np.random.default_rng(1).random((50, 2)))
    cells: tinfit.Voronoi = tinfit.voronoi(tri.points[:20])
    tf: tinfit.Transform = tin.transform
    try:
        tinfit.read(outdir / "missing.npy")
    except OSError as exc:  # a TinfitFileError: an OSError too
        assert isinstance(exc, tinfit.TinfitFileError) and isinstance(exc, tinfit.TinfitError)
    version: str = tinfit.__version__ + " " + tinfit.build_profile()
    print(repr(raster), repr(tin), repr(found), repr(tri), repr(cells), tf.dx, float(heights[0]), len(seeds), len(segments), version)
    return written


if __name__ == "__main__":
    main(Path(sys.argv[1]))
