"""Write a synthetic heightfield: python -m data_synth NAME SIZE -o dem.exr [--seed S] [--tile T]."""

import argparse
import sys

from data_synth.heightfields import HEIGHTFIELDS, write


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m data_synth", description=__doc__)
    p.add_argument("name", choices=sorted(HEIGHTFIELDS))
    p.add_argument("size", type=int, help="samples per side")
    p.add_argument("-o", "--output", required=True, help=".exr, .tif, .png or .npy")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--tile", type=int, help="write a tiled EXR/TIFF with this tile size")
    args = p.parse_args(argv)
    if args.size < 2:
        p.exit(2, "data_synth: size must be at least 2\n")
    z = HEIGHTFIELDS[args.name](args.size, seed=args.seed)
    try:
        write(z, args.output, tile=args.tile)
    except (OSError, ValueError) as exc:
        p.exit(2, f"data_synth: {exc}\n")
    print(f"{args.output}: {args.name} {z.shape[0]}×{z.shape[1]}, heights {float(z.min()):.6g}…{float(z.max()):.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
