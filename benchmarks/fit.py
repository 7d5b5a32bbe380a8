"""Terrain-fitting benchmark: tinfit.fit against pydelatin (Delatin) and pymartini (Martini).

Run from the repository root, with the release extension built::

    python benchmarks/fit.py                      # fBm 1025², 2049², jacksboro, topobathy (minutes)
    python benchmarks/fit.py --big                # also fBm 4097² (needs a few GiB and much longer)
    python benchmarks/fit.py --quick              # smoke run: fBm 257², the real DEMs, 1 % and 2 m
    python benchmarks/fit.py --sizes 1025 --repeat 5 --engines tinfit,pydelatin --json out.json

Everything but the memory probes runs in one process. For every case (a heightfield) and
tolerance, each engine meshes the raster from scratch:

* tinfit     ``tinfit.fit(z, tol=tol, optimize="none")`` (the greedy TIN), then ``tin.vertices`` /
  ``tin.triangles``; ``remove`` and ``relocate`` are the same call with ``optimize="remove"``
  and ``optimize="relocate"`` (the optimizer after the greedy fit), one column each;
* pydelatin  ``Delatin(z, max_error=tol)``, then ``.vertices`` / ``.triangles``;
* pymartini  ``Martini(size).create_tile(z)``, then ``tile.get_mesh(tol)``; the ``Martini(size)``
  precomputation depends on the size only and is reusable, so it is built once per size
  outside the timer (its time is printed in the notes). pymartini only meshes (2^k+1)²
  rasters: it is skipped on the others.

Wall time is the median of ``--repeat`` runs (default 5: shared 2-core machines swing by
±20 %; ``--repeat-large``, default 1, for fBm ≥ 2049²), each run after a ``gc.collect()``
with the collector off, timed with ``time.perf_counter``; the rounds interleave the engines so
that a change of machine load hits them alike. Every engine gets the same float32 raster
(exact for the int16 DEM).

The true max error of each mesh is measured by ONE oracle, written here and applied identically
to the three engines' meshes (it shares no code with any of them, and ignores the errors they
report): every vertex is mapped to its integer (column, row) sample, its height is read from the
raster in float64, every triangle is rasterised over its bounding box with exact integer edge
functions, and every sample inside (or on the boundary of) a triangle is compared with the
float64 barycentric interpolation. It also checks that every sample is covered. A mesh
"exceeds" its tolerance when the true max error is above ``tol`` by more than the oracle's own
rounding (a few float64 ulps of the heights). Known: pymartini overshoots (its error is that of
the midpoints of the hierarchy's edges, not of every sample); pydelatin can overshoot by its
float32 arithmetic; tinfit must never.

Tolerances: 0.1 %, 0.5 %, 1 % and 2 % of the case's elevation range, and 2.0 (m) absolute.
Cases: fBm (``data_synth.heightfields.fbm``, seed 0, heights 0…1000) at 1025², 2049² (and 4097²
with ``--big``), matplotlib's sample DEMs jacksboro_fault_dem (344×403 int16 m) and topobathy
(91×120 float32 m).

Peak memory: each engine meshes one case in a fresh subprocess (this script's hidden
``--memory-probe ENGINE CASE TOL`` mode), which loads the raster from a .npy file written by the
parent (so no generator transient), imports the engines, resets the peak (Linux
``/proc/self/clear_refs``; ``resource.getrusage`` ``ru_maxrss`` is recorded too), runs the engine
and prints the growth of the peak RSS above that baseline (raster included in the baseline) as
JSON: MB above the raster. Cases: fBm 2049² at 1 %, and with ``--big`` fBm 4097² at 0.1 %.

Goals (from the issues), measured and reported as PASS/FAIL at the end, never asserted:

* at equal tolerance, greedy tinfit's time ≤ pydelatin's and its vertices ≤ 1.02 × pydelatin's,
  on fBm 1025² at 1 % and on jacksboro at 2 m;
* fBm 4097² at 0.1 % (``--big``): tinfit's peak memory below pydelatin's;
* (the guarantee) every tinfit level's true max error ≤ tol in every cell;
* the optimizer, over the cells where the greedy TIN keeps under 40 % of the samples:
  ``remove`` ≤ 0.85 × pydelatin's vertices in every one, ``relocate`` ≤ 0.65 × in the median;
  and on fBm 1025² at 1 % and jacksboro at 1 %, ``remove``'s time ≤ 1.5 × pydelatin's and
  ``relocate``'s ≤ 5 ×. A second table lists every level per cell, as ratios to pydelatin.

The script refuses (exit 1) to time a debug build of tinfit unless ``--allow-debug``.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# The installed tinfit wins; a checkout without one falls back to its source tree (and data_synth).
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))

import numpy as np  # noqa: E402

import tinfit  # noqa: E402

FBM_SIZES = [1025, 2049]
BIG_SIZE = 4097
QUICK_FBM_SIZES = [257]
LARGE_FBM = 2049  # fBm at least this size runs --repeat-large times
REAL_CASES = ["jacksboro", "topobathy"]
TOL_FRACTIONS = [0.001, 0.005, 0.01, 0.02]  # of the elevation range
QUICK_TOL_FRACTIONS = [0.01]
ABS_TOL = 2.0  # metres
ENGINE_KEYS = ["tinfit", "tinfit-1t", "remove", "relocate", "pydelatin", "pymartini"]
OPTIMIZE_KEYS = {"tinfit": "none", "remove": "remove", "relocate": "relocate"}  # engine → optimize level
ORACLE_CHUNK = 1 << 20  # samples per vectorised oracle step (a few arrays of this many int64)
PROBE_TIMEOUT = 3600  # seconds


# ----------------------------------------------------------------------------- cases


def sample_data(name):
    import matplotlib

    return os.path.join(os.path.dirname(matplotlib.__file__), "mpl-data", "sample_data", name)


def load_case(name):
    """The raster of case ``name`` ("fbm1025", "jacksboro", "topobathy") as float32, row 0 at
    the top. float32 is exact for the int16 DEM and the fBm's own dtype."""
    if name.startswith("fbm"):
        from data_synth.heightfields import fbm

        return fbm(int(name[3:]), seed=0)
    if name == "jacksboro":
        with np.load(sample_data("jacksboro_fault_dem.npz")) as f:
            return f["elevation"].astype(np.float32)
    if name == "topobathy":
        with np.load(sample_data("topobathy.npz")) as f:
            key = "topo" if "topo" in f.files else f.files[0]
            return np.asarray(f[key], dtype=np.float32)
    raise ValueError(f"unknown case {name!r}")


def case_label(name):
    return f"fBm {name[3:]}²" if name.startswith("fbm") else name


def elevation_range(z):
    return float(np.nanmax(z)) - float(np.nanmin(z))


def tolerances(z, fractions):
    """(label, absolute tolerance) pairs: fractions of the elevation range, then 2 m."""
    span = elevation_range(z)
    out = [(f"{100 * f:g}%", span * f) for f in fractions]
    out.append((f"{ABS_TOL:g} m", ABS_TOL))
    return out


def parse_tol(text, z):
    """"1%" → 1 % of the range of ``z``; "2" or "2m" → 2.0."""
    text = text.strip()
    if text.endswith("%"):
        return elevation_range(z) * float(text[:-1]) / 100.0
    return float(text.rstrip("m"))


def is_martini_size(z):
    h, w = z.shape
    n = h - 1
    return h == w and n >= 1 and n & (n - 1) == 0


# ----------------------------------------------------------------------------- engines
#
# Each engine has ``run(z, tol, ctx)`` -> raw output (the timed part: the public call and
# fetching its vertex and triangle arrays) and ``mesh(raw, z)`` -> Mesh in the oracle's terms
# (untimed). ``ctx`` holds per-size state (pymartini's Martini instance).


@dataclass
class Mesh:
    """A mesh on the sample grid: integer (column, row) per vertex, triangle indices, and the
    heights the engine reports at its vertices (checked against the raster)."""

    cr: np.ndarray  # (N, 2) int64
    triangles: np.ndarray  # (M, 3) int64
    heights: np.ndarray | None  # (N,) float64, or None when the engine reports none


def to_grid(col, row):
    """Rounds float (col, row) to the int64 sample grid, failing if a vertex is off it."""
    cr = np.column_stack([col, row]).astype(np.float64)
    rounded = np.round(cr)
    if not np.all(np.abs(cr - rounded) < 1e-6):
        raise ValueError("vertices are not on the sample grid")
    return rounded.astype(np.int64)


def tinfit_runner(level, threads=None):
    def run(z, tol, ctx):
        tin = tinfit.fit(z, tol=tol, optimize=level, threads=threads)
        return tin.vertices, tin.triangles

    return run


run_tinfit = tinfit_runner("none")


def mesh_tinfit(raw, z):
    v, t = raw  # X = column, Y = H − 1 − row (no georeference), Z = height
    return Mesh(to_grid(v[:, 0], (z.shape[0] - 1) - v[:, 1]), np.asarray(t, np.int64), v[:, 2])


def run_pydelatin(z, tol, ctx):
    from pydelatin import Delatin

    d = Delatin(z, max_error=tol)
    return d.vertices, d.triangles


def mesh_pydelatin(raw, z):
    # Found by experiment (pydelatin 0.4): x = column, but y = H − 1 − row (y grows upwards,
    # like tinfit's Y), not the row; the heights then match z[row, col] exactly.
    v, t = raw
    return Mesh(to_grid(v[:, 0], (z.shape[0] - 1) - v[:, 1]), np.asarray(t, np.int64), v[:, 2])


def martini_for(size, ctx):
    """The size's Martini instance, built once (untimed) and cached in ``ctx``."""
    cache = ctx.setdefault("martini", {})
    if size not in cache:
        from pymartini import Martini

        t0 = time.perf_counter()
        cache[size] = Martini(size)
        ctx.setdefault("martini_setup", {})[size] = time.perf_counter() - t0
    return cache[size]


def run_pymartini(z, tol, ctx):
    tile = martini_for(z.shape[0], ctx).create_tile(z)
    return tile.get_mesh(tol)


def mesh_pymartini(raw, z):
    # (x, y) = (column, row): vertex (x, y) is terrain[y, x]. pymartini 0.6 returns (N, 2)
    # uint16; older versions a flat array of x, y pairs, hence the reshape. No heights.
    v, t = raw
    v = np.asarray(v).reshape(-1, 2)
    return Mesh(to_grid(v[:, 0], v[:, 1]), np.asarray(t, np.int64).reshape(-1, 3), None)


@dataclass(frozen=True)
class Engine:
    key: str
    label: str
    run: object
    mesh: object
    applies: object  # z -> None, or the reason it is skipped


ENGINES = {
    e.key: e
    for e in [
        Engine("tinfit", "tinfit", run_tinfit, mesh_tinfit, lambda z: None),
        Engine("tinfit-1t", "tinfit 1 thread", tinfit_runner("none", threads=1), mesh_tinfit, lambda z: None),
        Engine("remove", "remove", tinfit_runner("remove"), mesh_tinfit, lambda z: None),
        Engine("relocate", "relocate", tinfit_runner("relocate"), mesh_tinfit, lambda z: None),
        Engine("pydelatin", "pydelatin", run_pydelatin, mesh_pydelatin, lambda z: None),
        Engine("pymartini", "pymartini", run_pymartini, mesh_pymartini,
               lambda z: None if is_martini_size(z) else "needs a (2^k+1)² raster"),
    ]
}


# ----------------------------------------------------------------------------- the oracle


@dataclass
class Truth:
    max_error: float
    where: tuple  # (row, column) of the worst sample
    over: int  # samples whose error exceeds tol + slack
    uncovered: int  # samples no triangle covers
    slack: float  # the oracle's rounding allowance

    def exceeds(self, tol):
        return self.max_error > tol + self.slack


def work_items(p, chunk):
    """Splits every triangle's bounding box into row bands of at most ``chunk`` samples (one
    band for all but huge triangles): returns (triangle, first row, rows) per band."""
    cmin, cmax = p[:, :, 0].min(1), p[:, :, 0].max(1)
    rmin, rmax = p[:, :, 1].min(1), p[:, :, 1].max(1)
    bw, bh = cmax - cmin + 1, rmax - rmin + 1
    rows_per = np.maximum(1, chunk // bw)
    nb = -(-bh // rows_per)
    tri = np.repeat(np.arange(len(p)), nb)
    band = np.arange(nb.sum()) - np.repeat(np.cumsum(nb) - nb, nb)
    r0 = rmin[tri] + band * rows_per[tri]
    nrows = np.minimum(rows_per[tri], rmax[tri] + 1 - r0)
    return tri, r0, nrows, cmin, bw


def true_error(z, mesh, tol, chunk=ORACLE_CHUNK):
    """The true max |z − mesh| over every sample of ``z`` (see the module docstring)."""
    z = np.asarray(z, dtype=np.float64)
    h, w = z.shape
    cr, tris = mesh.cr, mesh.triangles
    if cr.min() < 0 or cr[:, 0].max() >= w or cr[:, 1].max() >= h:
        raise ValueError("vertices outside the raster")
    zf = z.ravel()
    zv = z[cr[:, 1], cr[:, 0]]
    if mesh.heights is not None and not np.array_equal(np.asarray(mesh.heights, np.float64), zv):
        diff = float(np.max(np.abs(np.asarray(mesh.heights, np.float64) - zv)))
        raise ValueError(f"the engine's vertex heights differ from the raster's (max {diff:g})")
    p = cr[tris]  # (M, 3, 2)
    tri, r0, nrows, cmin, bw = work_items(p, chunk)
    n = nrows * bw[tri]
    group = (np.cumsum(n) - n) // chunk  # consecutive bands, about ``chunk`` samples per group
    bounds = np.concatenate([[0], np.flatnonzero(np.diff(group)) + 1, [len(tri)]])
    slack = 8 * np.finfo(np.float64).eps * max(1.0, float(np.max(np.abs(z))))
    covered = np.zeros(h * w, bool)
    over = np.zeros(h * w, bool)
    best, best_idx = -1.0, -1
    for a, b in zip(bounds[:-1], bounds[1:]):
        e, idx = band_errors(p, zv, zf, w, tris, tri[a:b], r0[a:b], cmin, bw, n[a:b])
        covered[idx] = True
        over[idx[e > tol + slack]] = True
        if len(e):
            k = int(np.argmax(e))
            if e[k] > best:
                best, best_idx = float(e[k]), int(idx[k])
    return Truth(best, divmod(best_idx, w), int(over.sum()), int((~covered).sum()), slack)


def band_errors(p, zv, zf, w, tris, tri, r0, cmin, bw, n):
    """Errors at the samples inside the triangles of one group of bands, and their flat
    indices. Edge functions are exact in int64; interpolation is barycentric in float64."""
    owner = np.repeat(np.arange(len(tri)), n)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    t = tri[owner]
    bwo = bw[t]
    c = cmin[t] + k % bwo
    r = r0[owner] + k // bwo
    del k, bwo, owner
    pa, pb, pc = p[t, 0], p[t, 1], p[t, 2]

    def edge(u, v):  # twice the signed area of (u, v, sample)
        return (v[:, 0] - u[:, 0]) * (r - u[:, 1]) - (v[:, 1] - u[:, 1]) * (c - u[:, 0])

    w0, w1, w2 = edge(pb, pc), edge(pc, pa), edge(pa, pb)
    del pa, pb, pc
    area = w0 + w1 + w2
    inside = (((w0 >= 0) & (w1 >= 0) & (w2 >= 0)) | ((w0 <= 0) & (w1 <= 0) & (w2 <= 0))) & (area != 0)
    t, w0, w1, w2, area = t[inside], w0[inside], w1[inside], w2[inside], area[inside]
    idx = r[inside] * w + c[inside]
    zt = zv[tris[t]]
    val = (w0 * zt[:, 0] + w1 * zt[:, 1] + w2 * zt[:, 2]) / area
    return np.abs(zf[idx] - val), idx


# ----------------------------------------------------------------------------- timing


from timing import cpu_model, time_once  # noqa: E402  (benchmarks/ is on sys.path when run as a script)


@dataclass
class Cell:
    """One engine on one case at one tolerance."""

    times: list = field(default_factory=list)
    cpu: list = field(default_factory=list)
    vertices: int | None = None
    triangles: int | None = None
    max_error: float | None = None
    exceeds: bool | None = None
    over_samples: int | None = None
    uncovered: int | None = None
    where: tuple | None = None
    note: str = ""  # "skip" / "ERR"; the reason goes to the notes

    @property
    def median(self):
        return statistics.median(self.times) if self.times else None

    def as_dict(self):
        d = asdict(self)
        d["median"] = self.median
        return d


@dataclass
class Row:
    case: str
    tol_label: str
    tol: float
    repeat: int
    cells: dict


def first_run(engine, cell, z, tol, ctx):
    """The first timed run of ``engine``, then the oracle on its mesh (untimed)."""
    dt, cpu, raw = time_once(engine.run, z, tol, ctx)
    cell.times.append(dt)
    cell.cpu.append(cpu)
    mesh = engine.mesh(raw, z)
    del raw
    cell.vertices, cell.triangles = len(mesh.cr), len(mesh.triangles)
    truth = true_error(z, mesh, tol)
    cell.max_error, cell.exceeds = truth.max_error, bool(truth.exceeds(tol))
    cell.over_samples, cell.uncovered, cell.where = truth.over, truth.uncovered, truth.where


def measure_row(engines, z, tol, repeat, ctx, notes, where):
    """``repeat`` rounds, each running every applicable engine once; the oracle checks the
    first round's meshes, one mesh in memory at a time."""
    cells = {e.key: Cell() for e in engines}
    active = []
    for e in engines:
        reason = e.applies(z)
        if reason:
            cells[e.key].note = "skip"
            notes.add(f"{e.label} skipped on {where.split(' @')[0]}: {reason}")
        else:
            active.append(e)
    for i in range(repeat):
        for e in list(active):
            try:
                if i == 0:
                    first_run(e, cells[e.key], z, tol, ctx)
                else:
                    dt, cpu, raw = time_once(e.run, z, tol, ctx)
                    del raw
                    cells[e.key].times.append(dt)
                    cells[e.key].cpu.append(cpu)
            except Exception as exc:  # one engine's failure must not kill the table
                cells[e.key].note = "ERR"
                notes.add(f"{where} {e.label}: {type(exc).__name__}: {str(exc)[:200]}")
                active.remove(e)
    return cells


def run_case(name, engines, args, notes, samples):
    z = load_case(name)
    samples[case_label(name)] = z.size
    fractions = QUICK_TOL_FRACTIONS if args.quick else TOL_FRACTIONS
    large = name.startswith("fbm") and int(name[3:]) >= LARGE_FBM
    repeat = min(args.repeat, args.repeat_large) if large else args.repeat
    if large and repeat < args.repeat:
        notes.add(f"{case_label(name)}: {repeat} run(s) per cell (--repeat-large), not {args.repeat}")
    ctx = {}
    rows = []
    for label, tol in tolerances(z, fractions):
        where = f"{case_label(name)} @ {label}"
        print(f"  {where} (tol {tol:.6g}) ...", end="", flush=True)
        cells = measure_row(engines, z, tol, repeat, ctx, notes, where)
        for e in engines:
            c = cells[e.key]
            print(f" {e.label} {fmt_time(c).strip()}", end="", flush=True)
        print()
        rows.append(Row(case_label(name), label, tol, repeat, cells))
    for size, secs in ctx.get("martini_setup", {}).items():
        notes.add(f"pymartini Martini({size}) precomputation (untimed, once per size): {secs:.3f} s")
    del z
    gc.collect()
    return rows


# ----------------------------------------------------------------------------- memory probes


def rss_status():
    """(VmRSS, VmHWM) in bytes from /proc/self/status, or (None, None)."""
    out = {}
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(("VmRSS:", "VmHWM:")):
                out[line.split(":")[0]] = int(line.split()[1]) * 1024
    except OSError:
        return None, None
    return out.get("VmRSS"), out.get("VmHWM")


def reset_peak():
    """Resets the kernel's peak RSS of this process (Linux ≥ 4.0); False if impossible."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def maxrss_bytes():
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r if sys.platform == "darwin" else r * 1024


def memory_probe(engine_key, case, tol_text, raster_file):
    """The hidden child mode: loads the raster, runs one engine once, prints JSON."""
    import pydelatin  # noqa: F401  (imports counted in the baseline, not in the engine)

    if engine_key == "pymartini":
        import pymartini  # noqa: F401
    z = np.load(raster_file) if raster_file else load_case(case)
    tol = parse_tol(tol_text, z)
    engine = ENGINES[engine_key]
    reason = engine.applies(z)
    if reason:
        sys.exit(f"{engine_key} cannot mesh {case}: {reason}")
    gc.collect()
    ctx = {}
    rss0, _ = rss_status()
    was_reset = reset_peak()
    _, hwm0 = rss_status()
    max0 = maxrss_bytes()
    t0 = time.perf_counter()
    if engine_key == "pymartini":
        martini_for(z.shape[0], ctx)  # its precomputation is memory the mesh needs
    raw = engine.run(z, tol, ctx)
    seconds = time.perf_counter() - t0
    _, hwm1 = rss_status()
    max1 = maxrss_bytes()
    n_vertices = len(np.asarray(raw[0]).reshape(-1, 3 if engine_key != "pymartini" else 2))
    mb = 1 / 2**20
    out = {
        "engine": engine_key, "case": case, "tol": tol, "seconds": seconds, "vertices": n_vertices,
        "raster_mb": z.nbytes * mb, "baseline_rss_mb": (rss0 or 0) * mb,
        "ru_maxrss_before_mb": max0 * mb, "ru_maxrss_after_mb": max1 * mb,
        # ru_maxrss survives exec: a child starts with its parent's peak, so it only tells
        # the engine's peak when the engine raised it.
        "ru_maxrss_delta_mb": (max1 - (rss0 or max0)) * mb if max1 > max0 else None,
        "hwm_delta_mb": (hwm1 - hwm0) * mb if was_reset and hwm0 and hwm1 else None,
    }
    out["mb_above_raster"] = out["hwm_delta_mb"] if out["hwm_delta_mb"] is not None else out["ru_maxrss_delta_mb"]
    if out["mb_above_raster"] is None:
        raise RuntimeError("peak RSS not measurable: /proc/self/clear_refs unavailable and ru_maxrss "
                           "inherited from the parent is above the engine's peak")
    print(json.dumps(out))


def run_probe(engine_key, case, tol_label, raster_file, allow_debug):
    cmd = [sys.executable, str(Path(__file__).resolve()), "--memory-probe", engine_key, case, tol_label,
           "--raster", raster_file]
    if allow_debug:
        cmd.append("--allow-debug")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=PROBE_TIMEOUT, cwd=ROOT)
    if proc.returncode != 0:
        raise RuntimeError(f"probe exited {proc.returncode}: {proc.stderr.strip()[-300:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def memory_cases(args):
    if args.quick:
        return [(f"fbm{min(args.fbm_sizes)}", "1%")]
    cases = [("fbm2049", "1%")]
    if args.big:
        cases.append((f"fbm{BIG_SIZE}", "0.1%"))
    return cases


def run_memory(engines, args, notes):
    """Peak RSS above the raster of every engine on each memory case, one subprocess each."""
    results = []
    with tempfile.TemporaryDirectory(prefix="tinfit-bench-") as tmp:
        for case, tol_label in memory_cases(args):
            z = load_case(case)
            raster_file = os.path.join(tmp, f"{case}.npy")
            np.save(raster_file, z)
            print(f"  {case_label(case)} @ {tol_label} ...", end="", flush=True)
            for e in engines:
                reason = e.applies(z)
                if reason:
                    print(f" {e.label} skip", end="", flush=True)
                    continue
                try:
                    r = run_probe(e.key, case, tol_label, raster_file, args.allow_debug)
                    print(f" {e.label} {r['mb_above_raster']:.0f} MB", end="", flush=True)
                    results.append(r)
                except Exception as exc:
                    print(f" {e.label} ERR", end="", flush=True)
                    notes.add(f"memory {case_label(case)} {e.label}: {type(exc).__name__}: {str(exc)[:200]}")
            print()
            del z
            os.remove(raster_file)
    return results


# ----------------------------------------------------------------------------- report


def fmt_time(c):
    return f"{c.median:8.3f}" if c.median is not None else f"{c.note or '-':>8}"


def fmt_int(v, width):
    return f"{v:>{width},}" if v is not None else f"{'-':>{width}}"


def fmt_err(c):
    if c.max_error is None:
        return f"{'-':>12}"
    flag = "!" if c.exceeds or c.uncovered else " "
    return f"{c.max_error:11.7g}{flag}"


def ratio(a, b):
    return a / b if a is not None and b not in (None, 0) else None


def fmt_ratio(r, width=7):
    return f"{r:{width}.3f}" if r is not None else f"{'-':>{width}}"


def row_ratios(row):
    t, d = row.cells.get("tinfit"), row.cells.get("pydelatin")
    if not t or not d:
        return None, None
    return ratio(t.median, d.median), ratio(t.vertices, d.vertices)


def print_table(rows, engines):
    top = f"{'':<11}{'':<15}" + "".join(f"| {e.label:<39}" for e in engines) + "| tinfit/pydelatin"
    head = f"{'case':<11}{'tol':<15}" + "".join(
        f"|{'time s':>8}{'vertices':>10}{'triangles':>10}{'max err':>12}" for _ in engines
    ) + f"|{'time':>7}{'verts':>7}"
    print(top)
    print(head)
    print("-" * len(head))
    for row in rows:
        tol = f"{row.tol_label} ({row.tol:.4g})" if row.tol_label.endswith("%") else row.tol_label
        line = f"{row.case:<11}{tol:<15}"
        for e in engines:
            c = row.cells[e.key]
            line += f"|{fmt_time(c)}{fmt_int(c.vertices, 10)}{fmt_int(c.triangles, 10)}{fmt_err(c)}"
        rt, rv = row_ratios(row)
        print(line + f"|{fmt_ratio(rt)}{fmt_ratio(rv)}")
    print("(time: median wall seconds of the row's runs; max err: the true max |z − mesh| over all samples by"
          " the script's oracle; ! = above tol (or samples not covered); ratios < 1: tinfit faster / fewer"
          " vertices)")


def print_overshoot(rows, engines):
    lines = []
    for row in rows:
        for e in engines:
            c = row.cells[e.key]
            if c.exceeds or c.uncovered:
                excess = c.max_error - row.tol
                lines.append(f"  {row.case} @ {row.tol_label} {e.label}: max err {c.max_error:.6g} > tol "
                             f"{row.tol:.6g} by {excess:.3g} ({100 * excess / row.tol:.3g}%), "
                             f"{c.over_samples:,} samples over, {c.uncovered:,} uncovered, worst at (row, col) "
                             f"{c.where}")
    print("\nTolerance check (true max error vs tol):")
    print("\n".join(lines) if lines else "  every mesh is within its tolerance")


def print_memory(results):
    if not results:
        return
    print("\nPeak memory (fresh subprocess per engine; MB of peak RSS above the loaded raster):")
    print(f"  {'case':<12}{'tol':<8}{'engine':<11}{'MB above':>10}{'(ru_maxrss)':>13}{'raster MB':>11}"
          f"{'seconds':>9}{'vertices':>11}")
    for r in results:
        print(f"  {case_label(r['case']):<12}{r.get('tol_label', ''):<8}{r['engine']:<11}"
              f"{r['mb_above_raster']:10.1f}{fmt_opt(r['ru_maxrss_delta_mb'], 13)}{r['raster_mb']:11.1f}"
              f"{r['seconds']:9.2f}{r['vertices']:11,}")
    print("  (MB above: growth of the peak RSS VmHWM after resetting it via /proc/self/clear_refs, else of"
          " ru_maxrss; (ru_maxrss): its peak minus the baseline RSS, '-' when the engine stayed below the peak"
          " the child inherits from its parent across exec; pymartini includes its Martini(size)"
          " precomputation)")


def fmt_opt(v, width):
    return f"{v:{width}.1f}" if v is not None else f"{'-':>{width}}"


def print_load(rows, engines):
    """Warns when the timed runs did not have a CPU to themselves (every engine is single-threaded)."""
    cells = [(r, e, r.cells[e.key]) for r in rows for e in engines if r.cells[e.key].times]
    wall = sum(sum(c.times) for _, _, c in cells)
    cpu = sum(sum(c.cpu) for _, _, c in cells)
    starved = sorted((sum(c.cpu) / sum(c.times), f"{r.case} @ {r.tol_label} {e.label}") for r, e, c in cells
                     if sum(c.times) > 0.05 and sum(c.cpu) < 0.9 * sum(c.times))
    print(f"\nCPU / wall time over all timed runs: {cpu / wall if wall else 1:.2f}")
    if starved:
        worst = "; ".join(f"{where} ({share:.2f})" for share, where in starved[:5])
        print(f"Warning: other processes had the CPU in {len(starved)} of {len(cells)} cells (CPU / wall < 0.9):"
              f" timings are noisy. Worst: {worst}")


def find_row(rows, case, tol_label):
    return next((r for r in rows if r.case == case and r.tol_label == tol_label), None)


def goal_line(label, value, limit, strict=False):
    if value is None:
        return f"  {label:<56} n/a (not measured)", None
    ok = value < limit if strict else value <= limit
    op = "<" if strict else "≤"
    return f"  {label:<56} {value:8.3f} (goal {op} {limit}) {'PASS' if ok else 'FAIL'}", ok


def greedy_share(row, samples):
    """The share of the raster's samples the greedy TIN keeps as vertices (None if not run)."""
    t = row.cells.get("tinfit")
    return t.vertices / samples[row.case] if t and t.vertices and row.case in samples else None


def optimize_cells(rows, samples):
    """The rows where the greedy TIN keeps under 40 % of the samples (the optimizer's goal cells)."""
    return [r for r in rows if (greedy_share(r, samples) or 1.0) < 0.40]


def level_ratio(row, key, what):
    c, d = row.cells.get(key), row.cells.get("pydelatin")
    if not c or not d:
        return None
    return ratio(c.median, d.median) if what == "time" else ratio(c.vertices, d.vertices)


def print_levels(rows, samples):
    """One line per cell and optimize level: ratios to pydelatin and the true max error."""
    levels = [k for k in OPTIMIZE_KEYS if any(k in r.cells for r in rows)]
    if not levels or not any("pydelatin" in r.cells for r in rows):
        return
    print("\nOptimize levels (ratios to pydelatin; greedy %: the greedy TIN's share of the samples):")
    print(f"  {'case':<11}{'tol':<15}{'greedy %':>9}  {'level':<9}{'vertices':>10}{'× verts':>9}{'× time':>8}{'max err':>13}")
    for r in rows:
        tol = f"{r.tol_label} ({r.tol:.4g})" if r.tol_label.endswith("%") else r.tol_label
        share = greedy_share(r, samples)
        for k in levels:
            c = r.cells.get(k)
            if not c:
                continue
            pct = f"{100 * share:8.1f}%" if share is not None else f"{'-':>9}"
            print(f"  {r.case:<11}{tol:<15}{pct}  {OPTIMIZE_KEYS[k]:<9}{fmt_int(c.vertices, 10)}"
                  f"{fmt_ratio(level_ratio(r, k, 'verts'), 9)}{fmt_ratio(level_ratio(r, k, 'time'), 8)}{fmt_err(c):>13}")
            tol, share = "", None


def optimize_goals(rows, samples):
    out = []
    cells = optimize_cells(rows, samples)
    removes = [level_ratio(r, "remove", "verts") for r in cells]
    removes = [v for v in removes if v is not None]
    out.append(goal_line(f"remove / pydelatin vertices, worst of {len(removes)} cells < 40 %",
                         max(removes) if removes else None, 0.85))
    relocates = [level_ratio(r, "relocate", "verts") for r in cells]
    relocates = [v for v in relocates if v is not None]
    out.append(goal_line(f"relocate / pydelatin vertices, median of {len(relocates)} cells",
                         statistics.median(relocates) if relocates else None, 0.65))
    for case in ("fBm 1025²", case_label("jacksboro")):
        row = find_row(rows, case, "1%")
        out.append(goal_line(f"{case} @ 1%: time remove / pydelatin", level_ratio(row, "remove", "time") if row else None, 1.5))
        out.append(goal_line(f"{case} @ 1%: time relocate / pydelatin", level_ratio(row, "relocate", "time") if row else None, 5.0))
    return out


def speed_goals(rows):
    """Issue 13: twice pydelatin's speed on all cores (greedy), 1.25× on one, the default level
    no slower than pydelatin."""
    import inspect

    default_level = inspect.signature(tinfit.fit).parameters["optimize"].default
    out = []
    default = {v: k for k, v in OPTIMIZE_KEYS.items()}.get(default_level)
    for case, tol_label in [("fBm 1025²", "1%"), (f"fBm {BIG_SIZE}²", "0.1%"), (case_label("jacksboro"), f"{ABS_TOL:g} m")]:
        row = find_row(rows, case, tol_label)
        out.append(goal_line(f"{case} @ {tol_label}: time none / pydelatin, all cores",
                             level_ratio(row, "tinfit", "time") if row else None, 0.5))
        out.append(goal_line(f"{case} @ {tol_label}: time none / pydelatin, 1 thread",
                             level_ratio(row, "tinfit-1t", "time") if row else None, 0.8))
        out.append(goal_line(f"{case} @ {tol_label}: time {default_level} (default) / pydelatin",
                             level_ratio(row, default, "time") if row and default else None, 1.0))
    return out


def goals(rows, memory, samples=None):
    """(printed line, PASS/FAIL/None) per goal of the issue."""
    out = []
    for case, tol_label in [("fBm 1025²", "1%"), (case_label("jacksboro"), f"{ABS_TOL:g} m")]:
        row = find_row(rows, case, tol_label)
        rt, rv = row_ratios(row) if row else (None, None)
        out.append(goal_line(f"{case} @ {tol_label}: time tinfit / pydelatin", rt, 1.0))
        out.append(goal_line(f"{case} @ {tol_label}: vertices tinfit / pydelatin", rv, 1.02))
    mem = {r["engine"]: r["mb_above_raster"] for r in memory if r["case"] == f"fbm{BIG_SIZE}"}
    out.append(goal_line(f"fBm {BIG_SIZE}² @ 0.1%: peak MB tinfit / pydelatin",
                         ratio(mem.get("tinfit"), mem.get("pydelatin")), 1.0, strict=True))
    cells = [r.cells[k] for r in rows for k in OPTIMIZE_KEYS if k in r.cells and r.cells[k].max_error is not None]
    bad = sum(1 for c in cells if c.exceeds or c.uncovered)
    if cells:
        out.append((f"  {'tinfit (every level) true max error ≤ tol in every cell':<56} {bad} of {len(cells)} over "
                    f"{'PASS' if bad == 0 else 'FAIL'}", bad == 0))
    else:
        out.append((f"  {'tinfit true max error ≤ tol in every cell':<56} n/a (not measured)", None))
    out.extend(optimize_goals(rows, samples or {}))
    out.extend(speed_goals(rows))
    return out


def print_goals(rows, memory, samples=None):
    print("\nGoals (measured, not asserted):")
    result = goals(rows, memory, samples)
    for line, _ in result:
        print(line)
    return result


# ----------------------------------------------------------------------------- machine




def versions():
    out = {"python": platform.python_version(), "numpy": np.__version__, "tinfit": tinfit.__version__}
    for mod in ("pydelatin", "pymartini"):
        try:
            from importlib.metadata import version

            out[mod] = version(mod)
        except Exception:
            out[mod] = "not installed"
    return out


def print_machine():
    v = versions()
    print(f"tinfit build profile: {tinfit.build_profile()}, from {os.path.dirname(tinfit.__file__)}")
    print(f"Machine: {platform.platform()}, {cpu_model()}, {os.cpu_count()} CPUs, "
          f"load average {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print("Versions: " + ", ".join(f"{k} {val}" for k, val in v.items()))
    return v


def check_profile(args):
    if tinfit.build_profile() != "release" and not args.allow_debug:
        print("Refusing to benchmark a debug build of tinfit (many times slower): rebuild in release "
              "mode (pip install .), or pass --allow-debug.", file=sys.stderr)
        sys.exit(1)


# ----------------------------------------------------------------------------- main


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smoke run: fBm 257², the real DEMs, 1%% and 2 m, 1 run")
    ap.add_argument("--big", action="store_true", help=f"also fBm {BIG_SIZE}² (and its memory probe)")
    ap.add_argument("--sizes", help="comma-separated fBm sizes (default 1025,2049; quick 257)")
    ap.add_argument("--repeat", type=int, default=None, help="runs per cell, median reported (default 5; quick 1)")
    ap.add_argument("--repeat-large", type=int, default=1, help=f"runs per cell for fBm ≥ {LARGE_FBM}² (default 1)")
    ap.add_argument("--engines", default=",".join(ENGINE_KEYS), help="comma-separated subset of " + ",".join(ENGINE_KEYS))
    ap.add_argument("--cases", default=None, help="comma-separated subset of fbm,jacksboro,topobathy")
    ap.add_argument("--no-memory", action="store_true", help="skip the peak-memory probes")
    ap.add_argument("--json", metavar="FILE", help="also save the results as JSON")
    ap.add_argument("--allow-debug", action="store_true", help="time a debug build anyway")
    ap.add_argument("--memory-probe", nargs=3, metavar=("ENGINE", "CASE", "TOL"), help=argparse.SUPPRESS)
    ap.add_argument("--raster", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.repeat is None:
        args.repeat = 1 if args.quick else 5
    if args.repeat < 1 or args.repeat_large < 1:
        ap.error("--repeat and --repeat-large must be ≥ 1")
    if args.sizes:
        args.fbm_sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    else:
        args.fbm_sizes = list(QUICK_FBM_SIZES if args.quick else FBM_SIZES)
        if args.big and not args.quick:
            args.fbm_sizes.append(BIG_SIZE)
    unknown = set(args.engines.split(",")) - set(ENGINE_KEYS)
    if unknown:
        ap.error(f"unknown engine(s): {', '.join(sorted(unknown))}")
    return args


def case_names(args):
    wanted = set(args.cases.split(",")) if args.cases else {"fbm", *REAL_CASES}
    names = [f"fbm{s}" for s in args.fbm_sizes] if "fbm" in wanted else []
    return names + [c for c in REAL_CASES if c in wanted]


def save_json(path, machine, args, rows, memory, goal_results, notes):
    data = {
        "machine": {"platform": platform.platform(), "cpu": cpu_model(), "cpus": os.cpu_count(),
                    "build_profile": tinfit.build_profile(), **machine},
        "args": {k: v for k, v in vars(args).items() if k not in ("memory_probe", "raster")},
        "rows": [{"case": r.case, "tol_label": r.tol_label, "tol": r.tol, "repeat": r.repeat,
                  "cells": {k: c.as_dict() for k, c in r.cells.items()}} for r in rows],
        "memory": memory,
        "goals": [{"goal": line.strip(), "pass": ok} for line, ok in goal_results],
        "notes": sorted(notes),
    }
    Path(path).write_text(json.dumps(data, indent=1, default=str))
    print(f"\nResults saved to {path}")


def main(argv=None):
    args = parse_args(argv)
    check_profile(args)
    if args.memory_probe:
        memory_probe(*args.memory_probe, args.raster)
        return 0
    machine = print_machine()
    engines = [ENGINES[k] for k in args.engines.split(",")]
    notes = set()
    print(f"\nTiming ({'quick, ' if args.quick else ''}{args.repeat} run(s) per cell, median):")
    rows = []
    samples = {}  # case label → samples of its raster
    for name in case_names(args):
        rows.extend(run_case(name, engines, args, notes, samples))
    memory = []
    if not args.no_memory:
        print("\nMemory probes:")
        memory = run_memory(engines, args, notes)
        for r in memory:
            r["tol_label"] = r.get("tol_label") or next(t for c, t in memory_cases(args) if c == r["case"])
    print()
    print_table(rows, engines)
    print_levels(rows, samples)
    print_overshoot(rows, engines)
    print_memory(memory)
    goal_results = print_goals(rows, memory, samples)
    if notes:
        print("\nNotes:")
        for n in sorted(notes):
            print(f"  {n}")
    print_load(rows, engines)
    print(f"\nLoad average at the end: {', '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} CPUs")
    if args.json:
        save_json(args.json, machine, args, rows, memory, goal_results, notes)
    return 0


if __name__ == "__main__":
    sys.exit(main())
