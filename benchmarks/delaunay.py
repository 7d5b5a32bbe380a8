"""Delaunay benchmark: tinfit's two engines against scipy (Qhull) and Shewchuk's Triangle.

Run from the repository root, with the release extension built::

    python benchmarks/delaunay.py                 # 1e4, 1e5, 1e6 (several minutes)
    python benchmarks/delaunay.py --quick         # smoke run on small sizes (seconds)
    python benchmarks/delaunay.py --big           # also 4e6, when memory allows
    python benchmarks/delaunay.py --sizes 1e5 --repeat 5 --engines tribuild,dc,triangle
    python benchmarks/delaunay.py --bin-density   # TRIBUILD's points-per-bin sweep

Everything runs in one process. Each cell is the median of ``--repeat`` runs (default 3) of
the public call — ``tinfit.delaunay(pts, method=...)``, ``scipy.spatial.Delaunay(pts)``,
``triangle.triangulate({"vertices": pts}, "Q")`` (Triangle's divide-and-conquer) and ``"Qi"``
(Triangle's incremental insertion) — timed with ``time.perf_counter`` after a ``gc.collect()``.
A cell whose single run is predicted (from the smaller sizes) to exceed ``--budget`` seconds is
skipped; a cell whose first run exceeds ``budget / repeat`` is not repeated (marked ``*``).

Cases: uniform points in the unit square; the integer grid of round(√N)² points (cocircular
everywhere); Lee & Schachter's Appendix A parabola (x, x²/2), x = 0..N−1, in that order, the
worst case of insertion algorithms. Every engine must produce the same number of triangles
(Lemma 1: every triangulation of a point set has 2N − 2 − h triangles, h = points on the hull
boundary), so counts are compared, and checked against Lemma 1 with tinfit's hull.

Goals (from the issue), reported as PASS/FAIL at the end:

* 1e6 uniform: TRIBUILD ≤ 1.5× and divide-and-conquer ≤ 1.2× Triangle's time, both faster
  than scipy;
* 1e6 grid: both ≤ 1.5× Triangle's time;
* parabola: divide-and-conquer is O(N log N), t(2e5) < 2.5 · t(1e5).

``--bin-density`` instead times TRIBUILD (``tinfit._core.delaunay(..., points_per_bin=p)``)
on 1e6 uniform points and the 1000² grid for several points per bin, including the paper's
√N; the default points-per-bin (``DEFAULT_POINTS_PER_BIN`` in tribuild.rs) was chosen from it.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# The installed tinfit wins; a checkout without one falls back to its source tree (and data_synth).
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))

import numpy as np  # noqa: E402

import tinfit  # noqa: E402
from data_synth import points  # noqa: E402

SIZES = [1e4, 1e5, 1e6]
BIG_SIZE = 4e6
PARABOLA_SIZES = [5e4, 1e5, 2e5]
QUICK_SIZES = [1e3, 1e4]
QUICK_PARABOLA_SIZES = [5e3, 1e4, 2e4]
BYTES_PER_POINT_BIG = 1500  # rough peak memory per point of the hungriest engine (scipy)


# ----------------------------------------------------------------------------- engines


@dataclass(frozen=True)
class Engine:
    key: str
    label: str
    run: object  # pts -> result
    count: object  # result -> number of triangles


def _tinfit(method):
    return lambda pts: tinfit.delaunay(pts, method=method)


def _scipy(pts):
    from scipy.spatial import Delaunay

    return Delaunay(pts)


def _triangle(switches):
    import triangle

    return lambda pts: triangle.triangulate({"vertices": pts}, switches)


ENGINES = {
    e.key: e
    for e in [
        Engine("tribuild", "tribuild", _tinfit("tribuild"), lambda r: len(r.triangles)),
        Engine("dc", "d&c", _tinfit("divide-conquer"), lambda r: len(r.triangles)),
        Engine("scipy", "scipy", _scipy, lambda r: len(r.simplices)),
        Engine("triangle", "Triangle", _triangle("Q"), lambda r: len(r["triangles"])),
        Engine("triangle-qi", "Tri-Qi", _triangle("Qi"), lambda r: len(r["triangles"])),
    ]
}


# ----------------------------------------------------------------------------- timing


from timing import cpu_model, time_once  # noqa: E402  (benchmarks/ is on sys.path when run as a script)


@dataclass
class Cell:
    """The timings of one engine on one point set (or why there are none)."""

    times: list = field(default_factory=list)
    cpu: list = field(default_factory=list)  # CPU seconds of each run
    count: int | None = None
    note: str = ""  # "skip" / "ERR" / "" ; details go to the notes below the table
    reduced: bool = False

    @property
    def median(self):
        return statistics.median(self.times) if self.times else None

    @property
    def cpu_share(self):
        return sum(self.cpu) / sum(self.times) if self.times and sum(self.times) > 0 else 1.0

    @property
    def spread(self):
        return max(self.times) / min(self.times) if len(self.times) > 1 else 1.0


def run_once(engine, cell, pts, repeat, budget, notes, where):
    """One timed run of ``engine`` into ``cell``; False when the cell is finished."""
    try:
        dt, cpu, out = time_once(engine.run, pts)
    except Exception as exc:  # an engine bug must not kill the whole table
        cell.note = "ERR"
        notes.append(f"{where} {engine.label}: {type(exc).__name__}: {str(exc)[:160]}")
        return False
    cell.times.append(dt)
    cell.cpu.append(cpu)
    if cell.count is None:
        cell.count = engine.count(out)
    del out
    if dt > budget / repeat and len(cell.times) < repeat:
        cell.reduced = True
        notes.append(f"{where} {engine.label}: {len(cell.times)} run(s) only ({dt:.1f} s each > budget/repeat)")
        return False
    return True


def measure_row(engines, pts, repeat, budget, predicted, notes, where):
    """Cells of ``engines`` on ``pts``: ``repeat`` rounds, each running every engine once, so
    that a change of machine load affects all engines alike. An engine is skipped when its
    ``predicted`` single run exceeds ``budget`` and not repeated once a run exceeds
    ``budget / repeat``."""
    cells = {e.key: Cell() for e in engines}
    active = []
    for e in engines:
        if predicted[e.key] is not None and predicted[e.key] > budget:
            cells[e.key].note = "skip"
            notes.append(f"{where} {e.label}: skipped, predicted {predicted[e.key]:.0f} s > --budget {budget:.0f} s")
        else:
            active.append(e)
    for _ in range(repeat):
        active = [e for e in active if run_once(e, cells[e.key], pts, repeat, budget, notes, where)]
    return cells


def predict(history, n):
    """Single-run seconds at ``n`` extrapolated from the previous sizes of the same case."""
    done = [(m, c.median) for m, c in history if c.median]
    if not done:
        return None
    m1, t1 = done[-1]
    if len(done) >= 2:
        m0, t0 = done[-2]
        exponent = min(2.0, max(1.0, math.log(t1 / t0) / math.log(m1 / m0))) if t1 > 0 and t0 > 0 else 1.5
    else:
        exponent = 1.5
    return t1 * (n / m1) ** exponent


# ----------------------------------------------------------------------------- cases


def case_points(case, n):
    if case == "uniform":
        return points.uniform(n, seed=0)
    if case == "grid":
        side = int(round(math.sqrt(n)))
        return points.integer_grid(side, side)
    if case == "parabola":
        return points.parabola(n)
    raise ValueError(case)


@dataclass
class Row:
    case: str
    n: int
    cells: dict
    expected: int | None  # Lemma 1 count, from tinfit's hull


def lemma1_count(pts):
    """2N − 2 − h for the distinct points of ``pts`` (h: points on the hull boundary, by tinfit)."""
    tri = tinfit.delaunay(pts)
    n = len(pts) - tri.n_duplicates
    return 2 * n - 2 - int(np.count_nonzero(tri.on_hull))


def run_case(case, sizes, engines, args, notes):
    rows, history = [], {e.key: [] for e in engines}
    for n in sizes:
        pts = case_points(case, int(n))
        where = f"{case} {len(pts):,}"
        print(f"  {where} ...", end="", flush=True)
        predicted = {e.key: predict(history[e.key], len(pts)) for e in engines}
        cells = measure_row(engines, pts, args.repeat, args.budget, predicted, notes, where)
        for e in engines:
            history[e.key].append((len(pts), cells[e.key]))
            print(f" {e.label} {fmt_cell(cells[e.key]).strip()}", end="", flush=True)
        print()
        try:
            expected = lemma1_count(pts)
        except Exception as exc:
            expected = None
            notes.append(f"{where}: Lemma 1 count unavailable ({type(exc).__name__})")
        rows.append(Row(case, len(pts), cells, expected))
        del pts
    return rows


# ----------------------------------------------------------------------------- report


def fmt_cell(cell):
    if cell.median is None:
        return f"{cell.note or '-':>9}"
    return f"{cell.median:8.3f}{'*' if cell.reduced else ' '}"


def ratio(rows_cells, a, b):
    ca, cb = rows_cells.get(a), rows_cells.get(b)
    if not ca or not cb or ca.median is None or cb.median is None or cb.median == 0:
        return None
    return ca.median / cb.median


def fmt_ratio(r):
    return f"{r:9.2f}" if r is not None else f"{'-':>9}"


RATIOS = [("tb/Tri", "tribuild", "triangle"), ("dc/Tri", "dc", "triangle"),
          ("tb/scipy", "tribuild", "scipy"), ("dc/scipy", "dc", "scipy")]


def count_check(row):
    counts = {k: c.count for k, c in row.cells.items() if c.count is not None}
    values = set(counts.values())
    if row.expected is not None:
        values.add(row.expected)
    if len(values) <= 1:
        return f"{next(iter(values)) if values else '-':>10} ok"
    detail = ", ".join(f"{ENGINES[k].label}={v}" for k, v in counts.items())
    return f"MISMATCH: {detail}, Lemma 1={row.expected}"


def print_table(rows, engines):
    head = f"{'case':<9}{'N':>10} " + "".join(f"{e.label:>9}" for e in engines)
    head += "".join(f"{name:>9}" for name, _, _ in RATIOS) + f"{'triangles':>11} check"
    print(head)
    print("-" * len(head))
    for row in rows:
        line = f"{row.case:<9}{row.n:>10,} " + "".join(fmt_cell(row.cells[e.key]) for e in engines)
        line += "".join(fmt_ratio(ratio(row.cells, a, b)) for _, a, b in RATIOS)
        print(line + " " + count_check(row))
    print("(seconds, median; * = fewer runs; ratios < 1 mean tinfit is faster)")


def find(rows, case, n):
    return next((r for r in rows if r.case == case and r.n == n), None)


def print_parabola_growth(rows, engines):
    par = sorted((r for r in rows if r.case == "parabola"), key=lambda r: r.n)
    if len(par) < 2:
        return
    print("\nParabola growth, t(2N)/t(N) (O(N log N) ≈ 2.1; Θ(N²) = 4; goal for d&c < 2.5):")
    for e in engines:
        parts = []
        for lo, hi in zip(par, par[1:]):
            r = ratio({"hi": hi.cells[e.key], "lo": lo.cells[e.key]}, "hi", "lo")
            parts.append(f"{hi.n:,}/{lo.n:,} = {fmt_ratio(r).strip()}")
        print(f"  {e.label:<9} " + "   ".join(parts))


def goal(label, value, limit):
    if value is None:
        return f"  {label:<48} n/a (not measured)"
    return f"  {label:<48} {value:6.2f} (limit {limit}) {'PASS' if value <= limit else 'FAIL'}"


def print_goals(rows):
    u, g = find(rows, "uniform", 1_000_000), find(rows, "grid", 1_000_000)
    p1, p2 = find(rows, "parabola", 100_000), find(rows, "parabola", 200_000)
    uc, gc_ = (u.cells if u else {}), (g.cells if g else {})
    print("\nGoals:")
    print(goal("1e6 uniform: tribuild / Triangle", ratio(uc, "tribuild", "triangle"), 1.5))
    print(goal("1e6 uniform: d&c / Triangle", ratio(uc, "dc", "triangle"), 1.2))
    print(goal("1e6 uniform: tribuild / scipy", ratio(uc, "tribuild", "scipy"), 1.0))
    print(goal("1e6 uniform: d&c / scipy", ratio(uc, "dc", "scipy"), 1.0))
    print(goal("1e6 grid: tribuild / Triangle", ratio(gc_, "tribuild", "triangle"), 1.5))
    print(goal("1e6 grid: d&c / Triangle", ratio(gc_, "dc", "triangle"), 1.5))
    growth = ratio({"a": p2.cells["dc"], "b": p1.cells["dc"]}, "a", "b") if p1 and p2 and "dc" in p1.cells else None
    print(goal("parabola: d&c t(2e5) / t(1e5)", growth, 2.5))


def worst(items, k=5):
    """``"n cells; worst: a; b; ..."`` from (value, text) pairs, largest value first."""
    items = sorted(items, reverse=True)
    return f"{len(items)} cell(s); worst: " + "; ".join(text for _, text in items[:k])


def print_noise(rows, engines, load_start):
    cells = [(f"{r.case} {r.n:,} {e.label}", c) for r in rows for e in engines
             if (c := r.cells[e.key]).times and c.median > 0.05]
    noisy = [(c.spread, f"{name} {c.spread:.2f}x") for name, c in cells if c.spread > 1.25]
    starved = [(1 - c.cpu_share, f"{name} {c.cpu_share:.2f}") for name, c in cells if c.cpu_share < 0.9]
    wall = sum(sum(c.times) for _, c in cells)
    cpu = sum(sum(c.cpu) for _, c in cells)
    print(f"\nLoad average (1, 5, 15 min): start {fmt_load(load_start)}, end {fmt_load(os.getloadavg())}"
          f" on {os.cpu_count()} CPUs; CPU / wall time over the timed runs {cpu / wall if wall else 1:.2f}")
    if noisy:
        print("Noisy (max/min over runs > 1.25): " + worst(noisy))
    if starved:
        print("Starved (CPU / wall < 0.9): " + worst(starved))
    if starved or load_start[0] > 0.5:
        print("Warning: other processes were using the CPU: timings may be noisy.")


def fmt_load(load):
    return ", ".join(f"{x:.2f}" for x in load)


# ----------------------------------------------------------------------------- machine




def mem_available():
    """Available memory in bytes (Linux), or None."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def print_machine():
    import scipy

    try:
        import triangle

        tri_version = getattr(triangle, "__version__", "?")
    except ImportError:
        tri_version = "not installed"
    mem = mem_available()
    print(f"Machine: {platform.platform()}, {cpu_model()}, {os.cpu_count()} CPUs"
          + (f", {mem / 2**30:.1f} GiB available" if mem else ""))
    print(f"Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"triangle {tri_version}, tinfit {tinfit.__version__} ({tinfit.build_profile()} build)")


def check_profile(args):
    profile = tinfit.build_profile()
    print(f"tinfit build profile: {profile}")
    if profile != "release" and not args.allow_debug:
        print("Refusing to benchmark a debug build (many times slower): rebuild in release mode "
              "(pip install -e .) or pass --allow-debug.", file=sys.stderr)
        sys.exit(1)


def warm_up(engines):
    """One small untimed call of each engine (imports, first-touch allocations)."""
    pts = points.uniform(1000, seed=1)
    for e in engines:
        try:
            e.run(pts)
        except Exception:
            pass  # reported by the real runs


# ----------------------------------------------------------------------------- bin density


def bin_density(args):
    from tinfit import _core

    n = int(args.bin_n or (1e4 if args.quick else 1e6))
    side = int(round(math.sqrt(n)))
    sets = {"uniform": points.uniform(n, seed=0), f"grid {side}²": points.integer_grid(side, side)}
    sets = {name: np.ascontiguousarray(a, dtype=np.float64) for name, a in sets.items()}  # _core's contract
    per_bin = [0.5, 1, 2, 4, 8, 32, math.sqrt(n)]
    print(f"\nTRIBUILD time against points per bin, N = {n:,} ({args.repeat} runs each, "
          f"x best = median / best median; √N = {math.sqrt(n):.0f} is the paper's choice)")
    head = f"{'pts/bin':>9}{'bins':>10}" + "".join(f"{name + ' s':>14}{'min':>7}{'cpu':>7}{'x best':>8}" for name in sets)
    print(head)
    print("-" * len(head))
    times = {(p, name): [] for p in [None] + per_bin for name in sets}
    cpu_times = {key: [] for key in times}
    for _ in range(args.repeat):  # rounds over all settings, so load changes hit them alike
        for p, name in times:
            run = lambda a, p=p: _core.delaunay(a, method="tribuild", points_per_bin=p)  # noqa: E731
            wall, cpu, _ = time_once(run, sets[name])
            times[p, name].append(wall)
            cpu_times[p, name].append(cpu)
    table = {key: statistics.median(ts) for key, ts in times.items()}
    best = {name: min(table[p, name] for p in per_bin) for name in sets}
    for p in per_bin + [None]:
        label = "default" if p is None else (f"{p:g}" if p != math.sqrt(n) else f"√N={p:.0f}")
        bins = "" if p is None else f"{n / p:,.0f}"
        line = f"{label:>9}{bins:>10}"
        line += "".join(f"{table[p, name]:14.3f}{min(times[p, name]):7.3f}"
                        f"{statistics.median(cpu_times[p, name]):7.3f}{table[p, name] / best[name]:8.2f}"
                        for name in sets)
        print(line)
    shares = [c / w for key in times for c, w in zip(cpu_times[key], times[key])]
    print("(s: median wall seconds; min: fastest run; cpu: median CPU seconds of the process)")
    print(f"CPU / wall time of the runs: min {min(shares):.2f}, mean {statistics.mean(shares):.2f}"
          " (1 = the process had a CPU to itself)")


# ----------------------------------------------------------------------------- main


def parse_sizes(text):
    return [float(s) for s in text.split(",") if s.strip()]


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=parse_sizes, help="uniform / grid sizes, e.g. 1e4,1e5,1e6")
    ap.add_argument("--parabola-sizes", type=parse_sizes, help="parabola sizes (default 5e4,1e5,2e5)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per cell, median reported (default 3)")
    ap.add_argument("--quick", action="store_true", help="small sizes: a smoke run of a few seconds")
    ap.add_argument("--big", action="store_true", help=f"also N = {BIG_SIZE:.0e} (if memory allows)")
    ap.add_argument("--engines", default=",".join(ENGINES), help=f"subset of {','.join(ENGINES)}")
    ap.add_argument("--cases", default="uniform,grid,parabola", help="subset of uniform,grid,parabola")
    ap.add_argument("--budget", type=float, default=120.0,
                    help="seconds a single run may take; longer predicted runs are skipped (default 120)")
    ap.add_argument("--bin-density", action="store_true", help="TRIBUILD points-per-bin sweep instead")
    ap.add_argument("--bin-n", type=float, help="N of the points-per-bin sweep (default 1e6; 1e4 with --quick)")
    ap.add_argument("--allow-debug", action="store_true", help="run even on a debug build of tinfit")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be at least 1")
    unknown = set(args.engines.split(",")) - set(ENGINES)
    if unknown:
        ap.error(f"--engines: unknown {', '.join(sorted(unknown))}")
    return args


def main(argv=None):
    args = parse_args(argv)
    check_profile(args)
    print_machine()
    load_start, t_start = os.getloadavg(), time.perf_counter()
    if args.bin_density:
        bin_density(args)
        print(f"\nLoad average: start {fmt_load(load_start)}, end {fmt_load(os.getloadavg())}")
        return 0

    sizes = args.sizes or (QUICK_SIZES if args.quick else list(SIZES))
    if args.big:
        mem = mem_available()
        if mem is None or mem > BIG_SIZE * BYTES_PER_POINT_BIG:
            sizes.append(BIG_SIZE)
        else:
            print(f"--big: skipping N = {BIG_SIZE:.0e}, only {mem / 2**30:.1f} GiB available")
    par_sizes = args.parabola_sizes or (QUICK_PARABOLA_SIZES if args.quick else PARABOLA_SIZES)
    engines = [ENGINES[k] for k in args.engines.split(",")]
    cases = args.cases.split(",")
    print(f"Sizes {', '.join(f'{s:g}' for s in sizes)}; parabola {', '.join(f'{s:g}' for s in par_sizes)}; "
          f"repeat {args.repeat}; budget {args.budget:g} s per run\n")

    warm_up(engines)
    notes, rows = [], []
    for case in cases:
        rows += run_case(case, par_sizes if case == "parabola" else sizes, engines, args, notes)

    print()
    print_table(rows, engines)
    if notes:
        print("\nNotes:")
        for note in notes:
            print(f"  {note}")
    print_parabola_growth(rows, engines)
    print_goals(rows)
    print_noise(rows, engines, load_start)
    print(f"Total benchmark time {time.perf_counter() - t_start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
