"""Feature-seeded fitting against plain fitting, at the same tolerance: vertices, time and how
closely the TIN follows the ridge and valley lines.

Run from the repository root::

    python benchmarks/feature_fit.py                     # fBm 1025², ridged 1025², jacksboro, topobathy
    python benchmarks/feature_fit.py --cases jacksboro --tol-fraction 0.005

For each case, ``tinfit.fit`` runs with ``features="none"`` and ``features="ridges"`` (default
tolerance: 1 % of the elevation range). *Ridge fidelity* is the mean distance, in samples, from
points spaced one sample apart along every extracted ridge and valley segment to the nearest
TIN edge (the nearest edge to a point is an edge of the triangle holding it): 0 when every
segment is a chain of TIN edges, larger the more the TIN cuts across the crests. The max error
is re-measured by an oracle of this script's own (the same rasterisation as tests/, reimplemented).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
# The installed tinfit wins; a checkout without one falls back to its source tree (and data_synth).
sys.path.append(str(ROOT.parent))
sys.path.insert(0, str(ROOT))

import tinfit  # noqa: E402
from features import load  # noqa: E402
from timing import cpu_model, time_once  # noqa: E402

CASES = ["fbm1025", "ridged1025", "jacksboro", "topobathy"]


def grid_of(tin) -> np.ndarray:
    return np.asarray(tin.grid, dtype=np.float64)


def line_points(seeds: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Points one sample apart (ends included) along every segment, in (column, row)."""
    out = []
    for i, j in segments:
        a, b = seeds[i].astype(float), seeds[j].astype(float)
        n = max(1, int(np.ceil(np.hypot(*(b - a)))))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        out.append(a + t * (b - a))
    return np.vstack(out) if out else np.zeros((0, 2))


def fidelity(tin, points: np.ndarray) -> float:
    """Mean distance from `points` to the nearest edge of the TIN (grid units)."""
    from matplotlib.tri import Triangulation

    g = grid_of(tin)
    tri = Triangulation(g[:, 0], g[:, 1], np.asarray(tin.triangles, dtype=np.int64))
    t = tri.get_trifinder()(points[:, 0], points[:, 1])
    inside = t >= 0
    p, t = points[inside], t[inside]
    corners = g[np.asarray(tin.triangles, dtype=np.int64)[t]]  # (n, 3, 2)
    best = np.full(len(p), np.inf)
    for k in range(3):
        a, b = corners[:, k], corners[:, (k + 1) % 3]
        d = b - a
        s = np.clip(np.einsum("ij,ij->i", p - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(p - (a + s[:, None] * d)).T))
    return float(best.mean()) if len(best) else float("nan")


def oracle_max_error(tin, z: np.ndarray) -> float:
    g = np.asarray(tin.grid, dtype=np.int64)
    zv = z[g[:, 1], g[:, 0]].astype(np.float64)
    worst = 0.0
    for t in np.asarray(tin.triangles, dtype=np.int64):
        (x0, y0), (x1, y1), (x2, y2) = g[t]
        xs, ys = range(min(x0, x1, x2), max(x0, x1, x2) + 1), range(min(y0, y1, y2), max(y0, y1, y2) + 1)
        xx, yy = np.meshgrid(np.array(xs), np.array(ys))
        d = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
        w0 = (x1 - xx) * (y2 - yy) - (y1 - yy) * (x2 - xx)
        w1 = (x2 - xx) * (y0 - yy) - (y2 - yy) * (x0 - xx)
        w2 = d - w0 - w1
        inside = (np.sign(w0) * np.sign(d) >= 0) & (np.sign(w1) * np.sign(d) >= 0) & (np.sign(w2) * np.sign(d) >= 0)
        v = (w0 * zv[t[0]] + w1 * zv[t[1]] + w2 * zv[t[2]]) / d
        e = np.abs(z[yy, xx].astype(np.float64) - v)[inside]
        if e.size:
            worst = max(worst, float(e.max()))
    return worst


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default=",".join(CASES))
    p.add_argument("--tol-fraction", type=float, default=0.01, help="tolerance as a fraction of the elevation range")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--oracle", action="store_true", help="also re-measure the max error (slow on 1025²)")
    args = p.parse_args(argv)
    if tinfit.build_profile() != "release":
        print("benchmarks/feature_fit.py: time a release build of tinfit", file=sys.stderr)
    print(f"{tinfit.__version__} ({tinfit.build_profile()}), {cpu_model()}, median of {args.repeat}")
    print(f"{'case':12s} {'tol':>8s} {'features':>8s} {'vertices':>9s} {'ratio':>6s} {'wall s':>7s} {'ratio':>6s} {'fidelity':>9s} {'max err':>9s} {'segments':>8s}")
    for name in args.cases.split(","):
        z = load(name)
        tol = args.tol_fraction * float(np.nanmax(z) - np.nanmin(z))
        seeds, segments = tinfit.section44(tinfit.features(z))
        points = line_points(np.asarray(seeds), np.asarray(segments))
        base = None
        for mode in ("none", "ridges"):
            runs = [time_once(lambda: tinfit.fit(z, tol=tol, features=mode)) for _ in range(args.repeat)]
            wall = statistics.median(r[0] for r in runs)
            tin = runs[-1][2]
            fid = fidelity(tin, points)
            err = oracle_max_error(tin, z) if args.oracle else tin.report.max_error
            if base is None:
                base = (tin.report.vertices, wall)
            print(
                f"{name:12s} {tol:8.3g} {mode:>8s} {tin.report.vertices:9d} {tin.report.vertices / base[0]:6.3f} {wall:7.2f} "
                f"{wall / base[1]:6.2f} {fid:9.3f} {err:9.4g} {len(segments):8d}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
