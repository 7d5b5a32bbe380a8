"""Tiled fitting of a huge raster: peak memory of the whole process tree and throughput.

    python benchmarks/tiles.py                       # 16385² float32 EXR (written tiled first, ~5 min)
    python benchmarks/tiles.py --size 4097 --tile-size 1024 --workers 2

Writes ``value-fbm`` as a tiled, zip-compressed EXR with data_synth (tile by tile, never whole),
then runs ``tinfit tiles`` on it in a subprocess while sampling the resident memory of that
process and all its children every 0.1 s (/proc), and reports the peak of their sum (goal:
≤ 1.5 GB at 16385²) and the throughput in samples per second. For comparison it fits one
4097² window of the same terrain whole with tinfit and with pydelatin in this process
(pydelatin has no tiling: the throughput of one big raster is the fair figure). The tiled run
and the whole-raster fits take turns ``--repeat`` times (default 3) and medians are reported, so
that this shared machine's slow spells fall on both sides of the ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
# The installed tinfit wins; a checkout without one falls back to its source tree (and data_synth).
sys.path.append(os.path.dirname(HERE))


def tree_rss(pid: int) -> int:
    """Resident bytes of `pid` and all its descendants."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                parts = f.read().rsplit(")", 1)[1].split()
            ppid, pages = int(parts[1]), int(parts[21])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(d))
        rss[int(d)] = pages * os.sysconf("SC_PAGE_SIZE")
    total, stack = 0, [pid]
    while stack:
        p = stack.pop()
        total += rss.get(p, 0)
        stack.extend(children.get(p, []))
    return total


def run_tiles(src, out, tol, tile_size, workers, fmt):
    cmd = [sys.executable, "-m", "tinfit.cli", "tiles", src, "--tol", str(tol), "--tile-size", str(tile_size),
           "-o", out, "--workers", str(workers), "--format", fmt, "--quiet"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, tree_rss(proc.pid))
        time.sleep(0.1)
    seconds = time.perf_counter() - t0
    err = proc.stderr.read()
    if proc.returncode != 0:
        raise SystemExit(f"tinfit tiles failed ({proc.returncode}): {err}")
    return seconds, peak


def fit_whole(z, tol):
    """Seconds of one whole-raster fit by tinfit (one thread, as pydelatin) and by pydelatin,
    and their vertex counts."""
    import tinfit
    from pydelatin import Delatin

    t0 = time.perf_counter()
    tin = tinfit.fit(z, tol=tol, threads=1)  # one core, as pydelatin (the default: all)
    t_tinfit = time.perf_counter() - t0
    t0 = time.perf_counter()
    d = Delatin(z, height=z.shape[0], width=z.shape[1], max_error=tol)
    t_delatin = time.perf_counter() - t0
    return t_tinfit, t_delatin, len(tin.vertices), len(d.vertices)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--size", type=int, default=16385)
    p.add_argument("--tile-size", type=int, default=1024)
    p.add_argument("--workers", type=int, default=os.cpu_count())
    p.add_argument("--tol", type=float, default=2.0)
    p.add_argument("--format", default="ply")
    p.add_argument("--workdir", default="/tmp/tinfit-bench-tiles")
    p.add_argument("--compare", type=int, default=4097, help="size of the whole-raster comparison (0: skip)")
    p.add_argument("--repeat", type=int, default=3, help="tiled runs (each followed by one whole-raster fit of each engine); medians reported")
    args = p.parse_args(argv)

    import json

    import tinfit
    from data_synth.heightfields import value_fbm_window, write_tiled_exr

    print(f"tinfit {tinfit.__version__} ({tinfit.build_profile()} build), {os.cpu_count()} CPUs")
    os.makedirs(args.workdir, exist_ok=True)
    src = os.path.join(args.workdir, f"value-fbm-{args.size}.exr")
    if not os.path.exists(src):
        t0 = time.perf_counter()
        write_tiled_exr(src, args.size, tile=256)
        print(f"wrote {src} ({os.path.getsize(src) / 1e6:.0f} MB) in {time.perf_counter() - t0:.0f} s")
    out = os.path.join(args.workdir, f"tiles-{args.size}-{args.tile_size}")
    samples = args.size * args.size
    n = args.compare
    z = value_fbm_window(0, n, 0, n) if n else None
    runs, whole = [], []
    # Tiled runs and whole-raster fits take turns, so that a slow spell of this shared machine
    # lands on both sides of the ratio; medians of --repeat each.
    for _ in range(args.repeat):
        if os.path.exists(os.path.join(out, "manifest.json")):
            os.unlink(os.path.join(out, "manifest.json"))  # measure a full run, not a resume
        runs.append(run_tiles(src, out, args.tol, args.tile_size, args.workers, args.format))
        if n:
            whole.append(fit_whole(z, args.tol))
    m = json.load(open(os.path.join(out, "manifest.json")))
    ok = [e for e in m["tiles"] if e["status"] == "ok"]
    seconds = statistics.median(r[0] for r in runs)
    peak = max(r[1] for r in runs)
    raster_mb = samples * 4 / 1e6
    print(f"\ntiles: {args.size}² ({raster_mb:.0f} MB as float32), tile size {args.tile_size}, {args.workers} workers, tol {args.tol}")
    print(f"  {len(ok)}/{len(m['tiles'])} tiles, {sum(e['vertices'] for e in ok):,} vertices, "
          f"max error {max(e['max_error'] for e in ok):.6g}")
    print(f"  wall {seconds:.1f} s (median of {len(runs)}: {', '.join(f'{r[0]:.1f}' for r in runs)}), "
          f"{samples / seconds / 1e6:.2f} M samples/s, peak RSS of the process tree {peak / 1e6:.0f} MB")
    print(f"  goal peak ≤ 1500 MB: {'PASS' if peak <= 1.5e9 else 'FAIL'}")

    if n:
        t_tinfit = statistics.median(w[0] for w in whole)
        t_delatin = statistics.median(w[1] for w in whole)
        vertices = whole[-1][2:]
        print(f"\nwhole {n}² raster, tol {args.tol}, one core each (tinfit threads=1, default optimize), medians of {len(whole)}:")
        print(f"  tinfit    {t_tinfit:7.2f} s  {n * n / t_tinfit / 1e6:6.2f} M samples/s  {vertices[0]:,} vertices")
        print(f"  pydelatin {t_delatin:7.2f} s  {n * n / t_delatin / 1e6:6.2f} M samples/s  {vertices[1]:,} vertices")
        ratios = [samples / r[0] / (n * n / w[1]) for r, w in zip(runs, whole)]
        print(f"  tiled run above: {samples / seconds / 1e6:.2f} M samples/s on {args.workers} workers "
              f"({samples / seconds / (n * n / t_delatin):.2f}× pydelatin's whole-raster throughput; "
              f"run by run {', '.join(f'{r:.2f}' for r in ratios)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
