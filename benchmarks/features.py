"""Feature-extraction benchmark: time and counts of ``tinfit.features`` and ``tinfit.section44``.

Run from the repository root::

    python benchmarks/features.py                 # fBm 1025², ridged 1025², jacksboro, topobathy
    python benchmarks/features.py --repeat 5 --json out.json

Each case is extracted ``--repeat`` times (default 3) in this process with the default options;
the table shows the median wall and CPU seconds of ``features`` (CPU well below wall means
another process had the CPU) and of ``section44`` on its result, the counts, the number of
straight segments and the resolved defaults (prominence, ridge strength) and the seeds and
segments Section 4.4 makes of them.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
# The installed tinfit wins; a checkout without one falls back to its source tree (and data_synth).
sys.path.append(str(ROOT.parent))
sys.path.insert(0, str(ROOT))

import tinfit  # noqa: E402
from fit import load_case  # noqa: E402
from timing import cpu_model, time_once  # noqa: E402

CASES = ["fbm1025", "ridged1025", "jacksboro", "topobathy"]


def load(name):
    if name.startswith("ridged"):
        from data_synth.heightfields import ridged

        return ridged(int(name[6:]), seed=0)
    return load_case(name)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default=",".join(CASES))
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", help="write the rows as JSON")
    args = p.parse_args(argv)
    if tinfit.build_profile() != "release":
        print("benchmarks/features.py: time a release build of tinfit", file=sys.stderr)
    print(f"{tinfit.__version__} ({tinfit.build_profile()}), {cpu_model()}, median of {args.repeat}")
    head = f"{'case':12s} {'size':>9s} {'wall s':>7s} {'cpu s':>6s} {'peaks':>6s} {'pits':>5s} {'ridges':>6s} {'valleys':>7s} {'segm.':>6s} {'prom.':>7s} {'ridge':>6s} {'s44 s':>6s} {'seeds':>6s} {'constr.':>7s} {'dropped':>7s}"
    print(head)
    rows = []
    for name in args.cases.split(","):
        z = load(name)
        runs = [time_once(tinfit.features, z) for _ in range(args.repeat)]
        wall = statistics.median(r[0] for r in runs)
        cpu = statistics.median(r[1] for r in runs)
        f = runs[-1][2]
        s44 = [time_once(tinfit.section44, f) for _ in range(args.repeat)]
        seeding = s44[-1][2]
        c = f.counts()
        row = dict(
            case=name,
            shape=list(z.shape),
            wall=wall,
            cpu=cpu,
            **c,
            segments=sum(len(q) - 1 for q in f.ridges + f.valleys),
            prominence=f.options["prominence"],
            ridge_strength=f.options["ridge_strength"],
            section44_wall=statistics.median(r[0] for r in s44),
            seeds=len(seeding.seeds),
            constrained=len(seeding.segments),
            dropped=seeding.dropped,
        )
        rows.append(row)
        print(
            f"{name:12s} {'×'.join(map(str, z.shape)):>9s} {wall:7.2f} {cpu:6.2f} {c['peaks']:6d} {c['pits']:5d} {c['ridges']:6d} "
            f"{c['valleys']:7d} {row['segments']:6d} {row['prominence']:7.3g} {row['ridge_strength']:6.3g} "
            f"{row['section44_wall']:6.2f} {row['seeds']:6d} {row['constrained']:7d} {row['dropped']:7d}"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
