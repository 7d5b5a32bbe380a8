"""``tinfit delaunay``: the exact Delaunay triangulation of a point set."""

from __future__ import annotations

import os
import time

from tinfit.cli.options import distinct, elapsed, output_folders_exist

SUMMARY = "exact Delaunay triangulation of a point set (.npy, or N uniform random points)"
EXAMPLES = """\
examples:
  $ tinfit delaunay points.npy -o triangles.npy       # (N, 2) points in, (M, 3) vertex indices out
  $ tinfit delaunay --uniform 1000000 --method divide-conquer --strict
"""


def add_parser(sub, parents) -> None:
    d = sub.add_parser("delaunay", help=SUMMARY, description=SUMMARY[0].upper() + SUMMARY[1:] + ".", epilog=EXAMPLES, parents=parents)
    d.add_argument("input", nargs="?", help=".npy file holding an (N, 2) array")
    d.add_argument("--uniform", type=int, metavar="N", help="triangulate N uniform random points instead")
    d.add_argument("--seed", type=int, default=0, help="seed of --uniform")
    d.add_argument("--method", choices=["tribuild", "divide-conquer"], default="tribuild", help="the engine")
    d.add_argument("--strict", action="store_true", help="run the invariant checker on the result")
    d.add_argument("-o", "--output", help="write the (M, 3) triangles as .npy")
    d.set_defaults(run=run)


def run(args) -> int:
    import numpy as np

    from tinfit.errors import TinfitError
    from tinfit.triangulation import delaunay

    if args.output:
        if os.path.splitext(args.output)[1].lower() != ".npy":
            raise TinfitError(f"{args.output}: the triangles are written as .npy; name the output accordingly")
        distinct([("-o", args.output)], [("input", args.input)])
        output_folders_exist([args.output])
    if args.seed < 0:
        raise TinfitError(f"--seed: expected a non-negative integer, got {args.seed}")
    if args.input is not None:
        try:
            pts = np.load(args.input, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise TinfitError(f"{args.input}: cannot read points ({' '.join(str(exc).split())})") from None
    elif args.uniform is not None:
        if not 3 <= args.uniform < 2**31:
            raise TinfitError(f"--uniform: expected from 3 to 2^31 − 1 points, got {args.uniform}")
        pts = np.random.default_rng(args.seed).random((args.uniform, 2))
    else:
        raise TinfitError("delaunay: give an INPUT .npy file of (N, 2) points or --uniform N")
    t0 = time.perf_counter()
    tri = delaunay(pts, method=args.method, strict=args.strict)
    dt = time.perf_counter() - t0
    if args.output:
        from tinfit.io.atomic import atomic_write

        with atomic_write(args.output, "wb") as f:
            np.save(f, tri.triangles)
    if not args.quiet:
        checked = ", invariants checked" if args.strict else ""
        print(
            f"{len(pts)} points ({tri.n_duplicates} duplicates) -> {len(tri.triangles)} triangles "
            f"by {args.method} in {dt:.3f} s{checked}; {elapsed():.2f} s in all"
        )
    return 0


