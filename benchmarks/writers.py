"""The path around the fit: read, fit, write and statistics of the quick start, per format.

    python benchmarks/writers.py                 # the quick start: fbm 1025², --tol 2.0
    python benchmarks/writers.py --size 257      # a smaller one, a few seconds
    python benchmarks/writers.py --alternatives  # also the OBJ text formatters measured for obj.py

Prints wall seconds of each step (and CPU seconds: CPU well below wall means another process had
the CPU), the ratio write/fit per format (a first write, with its imports, then a second), and, in fresh processes, what a writer costs to import
and whether it pulls in trimesh or scipy. Runs against the tinfit on sys.path (an installed one,
or the repo's with PYTHONPATH); data_synth comes from the repo root when not importable.
Timings run with the garbage collector on, as the command does.
"""

from __future__ import annotations

import argparse
import io
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import tinfit
from tinfit.io.mesh import export
from tinfit.display.stats import mesh_stats

try:
    from data_synth.heightfields import fbm, write
except ImportError:  # run from a checkout without the repo root on sys.path
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from data_synth.heightfields import fbm, write

FORMATS = ("obj", "ply", "stl", "glb")
HEAVY_MODULES = ("trimesh", "scipy")


def timed(fn, *args, **kwargs):
    """(wall seconds, CPU seconds, result) of one call."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - t0, time.process_time() - c0, out


def row(step: str, wall: float, cpu: float, extra: str = "") -> None:
    print(f"  {step:<22} {wall:7.2f} s wall {cpu:7.2f} s CPU  {extra}")


def writer_import_costs() -> None:
    """Per format, in a fresh process: seconds from `import tinfit` to a small mesh written,
    and which heavy modules that loaded (a spawned tile worker pays the same)."""
    code = (
        "import sys, time, io\n"
        "t0 = time.perf_counter()\n"
        "import numpy as np, tinfit\n"
        "from tinfit.io.mesh import WRITERS\n"
        "t1 = time.perf_counter()\n"
        "tin = tinfit.fit(np.arange(81, dtype=np.float32).reshape(9, 9) % 7, tol=0.5)\n"
        "WRITERS['.' + sys.argv[1]](tin, io.BytesIO())\n"
        "t2 = time.perf_counter()\n"
        f"heavy = [m for m in {HEAVY_MODULES!r} if m in sys.modules]\n"
        "print(f'{t1 - t0:.2f} {t2 - t1:.2f} ' + (','.join(heavy) or '-'))\n"
    )
    print("fresh process: import tinfit, then fit and write a 9×9 mesh")
    for fmt in FORMATS:
        out = subprocess.run([sys.executable, "-c", code, fmt], capture_output=True, text=True, check=True).stdout.split()
        print(f"  {fmt}: import {out[0]} s, fit+write {out[1]} s, heavy modules loaded: {out[2]}")


def obj_alternatives(vertices: np.ndarray) -> None:
    """The vertex lines of obj.py formatted four ways (the extension's is what obj.py uses);
    only exact round trips are candidates."""
    block = 1 << 16

    def per_row_fstrings():
        return "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in vertices.tolist())

    def percent_blocks():
        parts = []
        for s in range(0, len(vertices), block):
            b = vertices[s : s + block]
            parts.append(("v %r %r %r\n" * len(b)) % tuple(b.ravel().tolist()))
        return "".join(parts)

    def extension_rows():
        from tinfit import _core

        return "".join(_core.obj_float_rows("v", vertices[s : s + block]).decode("ascii") for s in range(0, len(vertices), block))

    def savetxt_17g():
        f = io.StringIO()
        np.savetxt(f, vertices, fmt="v %.17g %.17g %.17g")
        return f.getvalue()

    print(f"OBJ vertex lines, {len(vertices)} vertices (exact: every float64 parses back to its bits)")
    for fn in (per_row_fstrings, percent_blocks, extension_rows, savetxt_17g):
        wall, cpu, text = timed(fn)
        back = np.array(text.replace("v ", "").split(), dtype=np.float64).reshape(-1, 3)
        exact = back.view(np.uint64).tobytes() == vertices.view(np.uint64).tobytes()
        same = "" if fn is per_row_fstrings else f", the same text as repr: {text == reference}"
        if fn is per_row_fstrings:
            reference = text
        row(fn.__name__, wall, cpu, f"{len(text) / 1e6:.1f} MB, exact: {exact}{same}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--size", type=int, default=1025, help="samples per side of the fBm DEM (default 1025)")
    p.add_argument("--tol", type=float, default=2.0)
    p.add_argument("--alternatives", action="store_true", help="also time the OBJ formatters considered")
    args = p.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="tinfit-writers-") as tmp:
        dem = os.path.join(tmp, "dem.exr")
        write(fbm(args.size, seed=0), dem)
        print(f"tinfit {tinfit.__version__} from {os.path.dirname(tinfit.__file__)}; fbm {args.size}² seed 0, --tol {args.tol}")
        wall, cpu, raster = timed(tinfit.read, dem)
        row("read", wall, cpu)
        fit_wall, cpu, tin = timed(tinfit.fit, raster, tol=args.tol)
        row("fit", fit_wall, cpu, f"{len(tin.vertices)} vertices, {len(tin.triangles)} triangles")
        wall, cpu, _ = timed(mesh_stats, tin.vertices, tin.triangles)
        row("stats (--report)", wall, cpu, f"{wall / fit_wall:.2f} × fit")
        for fmt in FORMATS:
            path = os.path.join(tmp, "tile." + fmt)
            # The first write pays the writer's imports, as the command does; the second does not.
            cold, cpu, _ = timed(export, tin, path)
            warm, _, _ = timed(export, tin, path)
            row(f"write {fmt}", cold, cpu, f"{os.path.getsize(path) / 1e6:6.1f} MB, {cold / fit_wall:.2f} × fit; again {warm:.2f} s")
            os.unlink(path)
        if args.alternatives:
            obj_alternatives(np.asarray(tin.vertices, dtype=np.float64))
    writer_import_costs()
    return 0


if __name__ == "__main__":
    sys.exit(main())
