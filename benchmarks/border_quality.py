"""Shape of the triangles along tile borders: the 5th percentile of the smallest angle of the
triangles touching a tile border against the interior's, with the 1-D border rule (each tile
alone, ``fixed_border=True``) and with the band rule (a halo of ``BORDER_BAND`` samples, as
``tinfit tiles`` and ``--format terrain`` fit), and what the band costs in vertices.

    python benchmarks/border_quality.py                  # fBm 1025² smooth and rough, jacksboro
    python benchmarks/border_quality.py --tile 128 --tols 0.5,2

Goal (issue 12): the ratio ≥ 0.5 on smooth and rough terrain, with seams identical (the tests
check the seams).
"""

import argparse
import os

import numpy as np

import tinfit
from data_synth import heightfields as hf
from tinfit.display.stats import triangle_angles
from tinfit.fitting.border import BORDER_BAND as BAND


def jacksboro():
    import matplotlib

    path = os.path.join(os.path.dirname(matplotlib.__file__), "mpl-data", "sample_data", "jacksboro_fault_dem.npz")
    with np.load(path) as d:
        return d["elevation"].astype(np.float32)


def smallest_angles(xy, triangles):
    """Each triangle's smallest angle, in degrees (the display statistics' own measure)."""
    return np.degrees(triangle_angles(xy, triangles).min(axis=1))


def tiled(z, size, tol, band):
    """(vertices, border angles, interior angles) of z cut into size² tiles."""
    h, w = z.shape
    vertices, border, interior = 0, [], []
    for r0 in range(0, h - 1, size):
        for c0 in range(0, w - 1, size):
            r1, c1 = min(r0 + size, h - 1), min(c0 + size, w - 1)
            if band:
                halo = (min(BAND, r0), min(BAND, h - 1 - r1), min(BAND, c0), min(BAND, w - 1 - c1))
                piece = z[r0 - halo[0] : r1 + 1 + halo[1], c0 - halo[2] : c1 + 1 + halo[3]]
                tin = tinfit.fit(piece, tol=tol, fixed_border=True, halo=halo, threads=1)
            else:
                tin = tinfit.fit(z[r0 : r1 + 1, c0 : c1 + 1], tol=tol, fixed_border=True, threads=1)
            vertices += len(tin.vertices)
            xy = tin.grid.astype(np.float64)
            t = np.asarray(tin.triangles, dtype=np.int64)
            on = (xy[:, 0] == 0) | (xy[:, 1] == 0) | (xy[:, 0] == c1 - c0) | (xy[:, 1] == r1 - r0)
            touch = on[t].any(1)
            a = smallest_angles(xy, t)
            border.append(a[touch])
            interior.append(a[~touch])
    return vertices, np.concatenate(border), np.concatenate(interior)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tile", type=int, default=256, help="samples per tile side (default 256)")
    ap.add_argument("--tols", default="0.3,1,3", help="tolerances in %% of the relief (default 0.3,1,3)")
    args = ap.parse_args()
    cases = {"smooth fBm 1025² (β 4.5)": hf.fbm(1025, seed=1, beta=4.5), "rough fBm 1025² (β 3)": hf.fbm(1025, seed=1, beta=3.0), "jacksboro 344×403": jacksboro()}
    print(f"tiles of {args.tile}², band {BAND}; p5 = 5th percentile of the smallest angle, ratio = border / interior")
    worst = 1.0
    for name, z in cases.items():
        relief = float(z.max() - z.min())
        for pct in (float(t) for t in args.tols.split(",")):
            tol = pct / 100 * relief
            n1, b1, i1 = tiled(z, args.tile, tol, band=False)
            n2, b2, i2 = tiled(z, args.tile, tol, band=True)
            p5 = lambda a: float(np.percentile(a, 5)) if len(a) else float("nan")  # noqa: E731
            r1, r2 = p5(b1) / p5(i1), p5(b2) / p5(i2)
            worst = min(worst, r2) if np.isfinite(r2) else worst
            print(f"  {name:26s} {pct:4.1f} %:  1-D rule ratio {r1:4.2f} ({n1} vertices)   band ratio {r2:4.2f} ({n2} vertices, {100 * (n2 / n1 - 1):+.1f} %)", flush=True)
    print(f"goal: band ratio ≥ 0.5 everywhere: {'PASS' if worst >= 0.5 else 'FAIL'} (lowest {worst:.2f})")


if __name__ == "__main__":
    main()
