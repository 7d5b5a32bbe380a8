"""Refinement time against the raster's aspect ratio: uniform noise with the same number of
samples as a tall strip, a wide strip and a square, each fitted to the same vertex count, with
pydelatin on the same rasters for scale.

    python benchmarks/aspect.py                 # 131,081×13, 13×131,081, 1,309×1,309, 30,000 vertices
    python benchmarks/aspect.py --long 32768 --vertices 7500

tinfit stops at ``max_vertices`` with a tolerance below every error (noise in [0, 1));
pydelatin has no vertex budget, so it gets the error at which tinfit stopped (its vertex
count differs: compare its tall and wide times with each other, not with tinfit's). A row walk of
the tall strip's triangles (tall, a few samples wide) once made it 30× slower than its
transpose; triangles taller than wide are now scanned by columns. Both strips stay about 2×
the square: a Delaunay triangulation of points in a strip has bigger cavities (thin triangles
with wide circumcircles), so each insertion rescans more triangles.
"""

import argparse
import statistics

import numpy as np

import tinfit
from timing import time_once


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--long", type=int, default=131081, help="samples along the strips (default 131081)")
    ap.add_argument("--short", type=int, default=13, help="samples across the strips (default 13)")
    ap.add_argument("--vertices", type=int, default=30000, help="vertex budget (default 30000)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per case, median reported (default 3)")
    args = ap.parse_args()
    try:
        from pydelatin import Delatin
    except ImportError:
        Delatin = None
    side = round((args.long * args.short) ** 0.5)
    rng = np.random.default_rng(0)
    cases = {
        f"tall {args.long}×{args.short}": rng.random((args.long, args.short), dtype=np.float32),
        f"wide {args.short}×{args.long}": rng.random((args.short, args.long), dtype=np.float32),
        f"square {side}×{side}": rng.random((side, side), dtype=np.float32),
    }
    print(f"tinfit {tinfit.__version__}, {args.vertices} vertices, median of {args.repeat}")
    times = {}
    for name, z in cases.items():
        runs = [time_once(lambda: tinfit.fit(z, tol=1e-9, max_vertices=args.vertices, optimize="none")) for _ in range(args.repeat)]
        t = statistics.median(r[0] for r in runs)
        tin = runs[-1][2]
        times[name] = t
        line = f"  {name:24s} tinfit {t:7.2f} s  ({tin.report.vertices} vertices, max error {tin.report.max_error:.4f})"
        if Delatin is not None:
            tol = float(tin.report.max_error)
            druns = [time_once(lambda: len(Delatin(z, max_error=tol).vertices)) for _ in range(args.repeat)]
            td = statistics.median(r[0] for r in druns)
            line += f"  pydelatin {td:7.2f} s ({druns[-1][2]} vertices)"
        print(line, flush=True)
    square = times[f"square {side}×{side}"]
    for name, t in times.items():
        print(f"  {name:24s} {t / square:5.2f}× the square")


if __name__ == "__main__":
    main()
