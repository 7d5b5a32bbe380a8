"""Write a synthetic heightfield: python -m data_synth NAME SIZE -o dem.exr [--seed S] [--tile T]."""

import argparse
import sys

from data_synth.heightfields import HEIGHTFIELDS, write, write_tiled_exr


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
    if args.name == "value-fbm" and args.tile and args.output.lower().endswith(".exr"):
        # Huge rasters: computed and written tile by tile, never whole in memory.
        write_tiled_exr(args.output, args.size, tile=args.tile, seed=args.seed)
        print(f"{args.output}: value-fbm {args.size}×{args.size}, tiled {args.tile}×{args.tile}")
        return 0
    z = HEIGHTFIELDS[args.name](args.size, seed=args.seed)
    try:
        write(z, args.output, tile=args.tile)
    except (OSError, ValueError) as exc:
        p.exit(2, f"data_synth: {exc}\n")
    print(f"{args.output}: {args.name} {z.shape[0]}×{z.shape[1]}, heights {float(z.min()):.6g}…{float(z.max()):.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
