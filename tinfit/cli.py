"""The ``tinfit`` command line. Every user error is one line on stderr and exit status 2."""

from __future__ import annotations

import argparse
import sys
import time

USAGE_ERROR = 2
INTERNAL_ERROR = 1


def _version() -> str:
    import tinfit

    return f"tinfit {tinfit.__version__} ({tinfit.build_profile()} build)"


def _cmd_delaunay(args) -> int:
    import numpy as np

    import tinfit
    from tinfit.errors import TinfitError

    if args.input is not None:
        try:
            pts = np.load(args.input, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise TinfitError(f"{args.input}: cannot read points ({exc})") from None
    elif args.uniform is not None:
        if args.uniform < 3:
            raise TinfitError(f"--uniform: expected at least 3 points, got {args.uniform}")
        pts = np.random.default_rng(args.seed).random((args.uniform, 2))
    else:
        raise TinfitError("delaunay: give an INPUT .npy file of (N, 2) points or --uniform N")
    t0 = time.perf_counter()
    tri = tinfit.delaunay(pts, method=args.method, strict=args.strict)
    dt = time.perf_counter() - t0
    if args.output:
        from tinfit.atomic import atomic_write

        with atomic_write(args.output, "wb") as f:
            np.save(f, tri.triangles)
    if not args.quiet:
        checked = ", invariants checked" if args.strict else ""
        print(
            f"{len(pts)} points ({tri.n_duplicates} duplicates) -> {len(tri.triangles)} triangles "
            f"by {args.method} in {dt:.3f} s{checked}"
        )
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tinfit", description="Terrain TINs with a guaranteed vertical error.")
    p.add_argument("--version", action="version", version=_version())
    p.add_argument("--debug", action="store_true", help="show Python tracebacks")
    sub = p.add_subparsers(dest="command")
    d = sub.add_parser("delaunay", help="exact Delaunay triangulation of a point set")
    d.add_argument("input", nargs="?", help=".npy file holding an (N, 2) array")
    d.add_argument("--uniform", type=int, help="triangulate N uniform random points instead")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--method", choices=["tribuild", "divide-conquer"], default="tribuild")
    d.add_argument("--strict", action="store_true", help="run the invariant checker on the result")
    d.add_argument("-o", "--output", help="write the (M, 3) triangles as .npy")
    d.add_argument("--quiet", action="store_true")
    d.set_defaults(run=_cmd_delaunay)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_usage(sys.stderr)
        return USAGE_ERROR
    from tinfit.errors import InternalError, TinfitError

    try:
        return args.run(args)
    except InternalError as exc:
        if args.debug:
            raise
        print(f"tinfit: {exc}", file=sys.stderr)
        return INTERNAL_ERROR
    except TinfitError as exc:
        if args.debug:
            raise
        print(f"tinfit: {exc}", file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt:
        print("tinfit: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
