"""Write a synthetic heightfield, deterministic for its arguments.

examples:
  python -m data_synth terrain 1025 -o dem.tif      # the quick start's field: hill country, 10 m samples, a GeoTIFF in EPSG:32610
  python -m data_synth terrain 513 --seed 7 --relief 300 --beta 3 --rolloff 32 -o dem.tif
  python -m data_synth terrain 1025 --pixel-size 2 --origin 551000 4183000 -o dem.tif
  python -m data_synth terrain 1025 -o dem.exr      # the same georeference, as EXR header attributes
  python -m data_synth fbm 1025 -o dem.exr          # Brownian and steep: the tests' and benchmarks' field
  python -m data_synth value-fbm 16385 --tile 256 -o big.exr   # written tile by tile
"""

import argparse
import inspect
import math
import os
import sys

import numpy as np

from data_synth.heightfields import HEIGHTFIELDS, NODATA, PIXEL_SIZE, Georeference, write, write_tiled_exr

# The fields' own keyword arguments that are flags here; each field takes those in its signature.
KNOBS = {
    "relief": "heights span 0…R",
    "beta": "spectral exponent: power ∝ f^-B (3 is Brownian; larger is smoother at short range)",
    "rolloff": "a further f^-2 at wavelengths under L samples",
}


def knobs(name: str) -> dict:
    """{knob: default} of the knobs field ``name`` takes."""
    params = inspect.signature(HEIGHTFIELDS[name]).parameters
    return {k: params[k].default for k in KNOBS if k in params}


def _defaults(knob: str) -> str:
    taken = {name: knobs(name)[knob] for name in sorted(HEIGHTFIELDS) if knob in knobs(name)}
    return "; ".join(f"{name} {'none' if v is None else f'{v:g}'}" for name, v in taken.items())


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m data_synth", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", choices=sorted(HEIGHTFIELDS), metavar="NAME", help=f"the field: {', '.join(sorted(HEIGHTFIELDS))}")
    p.add_argument("size", type=int, metavar="SIZE", help="samples per side (at least 2)")
    p.add_argument("-o", "--output", required=True, help=".tif, .exr, .png or .npy (.tif and .exr record the georeference and nodata)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    for knob, what in KNOBS.items():
        p.add_argument(f"--{knob}", type=float, metavar=knob[0].upper() if knob != "rolloff" else "L", help=f"{what} (default: {_defaults(knob)})")
    geo = Georeference()
    sizes = ", ".join(f"{name} {d:g}" for name, d in sorted(PIXEL_SIZE.items()))
    p.add_argument("--pixel-size", type=float, metavar="D", help=f"sample spacing in metres; with one the .tif is a GeoTIFF, the .exr georeferenced (default: {sizes}; none for the others)")
    p.add_argument("--origin", type=float, nargs=2, metavar=("X", "Y"), help=f"world position of the top-left sample's centre, as tinfit's --origin (default {geo.x0:.12g} {geo.y0:.12g})")
    p.add_argument("--epsg", type=int, help=f"EPSG code of the projected CRS, in metres (default {geo.epsg}: WGS 84 / UTM zone 10N)")
    p.add_argument("--tile", type=int, help="write a tiled EXR/TIFF with this tile size (value-fbm as .exr: computed tile by tile)")
    return p


def _check(p, args) -> Georeference | None:
    """Refuses bad values and knobs the field does not take; the georeference, if any."""
    if args.size < 2:
        p.exit(2, "data_synth: size must be at least 2\n")
    taken = knobs(args.name)
    for knob in KNOBS:
        value = getattr(args, knob)
        if value is None:
            continue
        if knob not in taken:
            has = " ".join(f"--{k}" for k in taken) or "no knob"
            p.exit(2, f"data_synth: --{knob} does not apply to {args.name} (it takes {has})\n")
        if not math.isfinite(value) or (knob != "beta" and value <= 0):
            p.exit(2, f"data_synth: --{knob} must be a finite number{'' if knob == 'beta' else ' above 0'}, got {value:g}\n")
    pixel = args.pixel_size if args.pixel_size is not None else PIXEL_SIZE.get(args.name)
    if pixel is None:
        if args.origin is not None or args.epsg is not None:
            p.exit(2, "data_synth: --origin and --epsg need a pixel size: give --pixel-size\n")
        return None
    if not (math.isfinite(pixel) and pixel > 0):
        p.exit(2, f"data_synth: --pixel-size must be a finite number above 0, got {pixel:g}\n")
    geo = Georeference(dx=pixel, dy=pixel)
    x0, y0 = args.origin if args.origin is not None else (geo.x0, geo.y0)
    if not (math.isfinite(x0) and math.isfinite(y0)):
        p.exit(2, "data_synth: --origin must be finite\n")
    epsg = args.epsg if args.epsg is not None else geo.epsg
    if not 1 <= epsg <= 65535:
        p.exit(2, f"data_synth: --epsg must be a code from 1 to 65535, got {epsg}\n")
    return Georeference(x0, y0, pixel, pixel, epsg)


def _mean_slope(z: np.ndarray, spacing: float) -> float:
    gy, gx = np.gradient(z.astype(np.float64), spacing)
    return float(np.degrees(np.arctan(np.hypot(gx, gy))).mean())


def main(argv=None) -> int:
    p = _parser()
    args = p.parse_args(argv)
    geo = _check(p, args)
    kwargs = {k: getattr(args, k) for k in KNOBS if getattr(args, k) is not None}
    georeferenced = os.path.splitext(args.output)[1].lower() in (".tif", ".tiff", ".exr")  # formats that record one
    if geo is not None and not georeferenced:
        print(f"data_synth: note: {args.output} records no georeference; tinfit places it with "
              f"--pixel-size {geo.dx:g} --origin {geo.x0:.12g} {geo.y0:.12g}", file=sys.stderr)
    if args.name == "value-fbm" and args.tile and args.output.lower().endswith(".exr"):
        # Huge rasters: computed and written tile by tile, never whole in memory.
        write_tiled_exr(args.output, args.size, tile=args.tile, seed=args.seed, **kwargs)
        print(f"{args.output}: value-fbm {args.size}×{args.size}, tiled {args.tile}×{args.tile}")
        return 0
    z = HEIGHTFIELDS[args.name](args.size, seed=args.seed, **kwargs)
    try:
        write(z, args.output, tile=args.tile, georeference=geo if georeferenced else None, nodata=NODATA.get(args.name))
    except (OSError, ValueError) as exc:  # TinfitError (an EXR's) is a ValueError
        p.exit(2, f"data_synth: {exc}\n")
    line = f"{args.output}: {args.name} {z.shape[0]}×{z.shape[1]}, heights {float(z.min()):.6g}…{float(z.max()):.6g}"
    if geo is not None:
        line += f", {geo.dx:g} m samples (mean slope {_mean_slope(z, geo.dx):.1f}°)"
        if georeferenced:
            line += f", top-left sample at {geo.x0:.12g} {geo.y0:.12g} in EPSG:{geo.epsg}"
    print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
