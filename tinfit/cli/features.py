"""``tinfit features``: peaks, pits, ridge and valley lines of a heightfield, as GeoJSON."""

from __future__ import annotations

import math
import os
import sys
import time

from tinfit.cli.options import add_knobs, check_placement, checked, distinct, elapsed, given, output_folders_exist, placed_heights

SUMMARY = "peaks, pits, ridge and valley lines of a heightfield, as GeoJSON"
EXAMPLES = """\
examples:
  $ tinfit features dem.tif -o features.geojson
  $ tinfit features dem.tif -o features.geojson --sigma 3 --min-length 20 --filter wiener
"""


def run(args) -> int:
    from tinfit.errors import TinfitError
    from tinfit.io.raster import read
    from tinfit.landforms.extract import extract as extract_features

    if os.path.splitext(args.output)[1].lower() not in (".geojson", ".json"):
        raise TinfitError(f"{args.output}: features are written as GeoJSON: use a .geojson (or .json) output")
    distinct([("-o", args.output)], [("input", args.input)])
    output_folders_exist([args.output])
    placed = checked(given(args, ("z_scale", "pixel_size", "origin")))
    check_placement(placed)
    z_scale = placed.get("z_scale", 1.0)
    options = {k: getattr(args, k) for k in FEATURE_KEYS if getattr(args, k) is not None}
    for k, v in options.items():
        if k != "filter" and not math.isfinite(v):
            raise TinfitError(f"--{k.replace('_', '-')}: expected a finite number, got {v!r}")
    raster = read(args.input, channel=args.channel, nodata=args.nodata)
    tf = placed_heights(raster, placed, args.input, z_scale)  # as `tinfit fit` places the TIN
    # The Gaussian reaches 4σ samples each way (and pads the raster by as much): no further
    # than the raster's larger side, which it then averages whole.
    widest = max(raster.shape) / 4
    if options.get("sigma", 0) > widest:
        raise TinfitError(f"--sigma: expected at most a quarter of the raster's larger side ({widest:g} samples), got {options['sigma']!r}")
    t0 = time.perf_counter()
    features = extract_features(raster, transform=tf, **options)
    features.write_geojson(args.output, z_scale=z_scale)
    if not args.quiet:
        c = features.counts()
        segments = sum(len(p) - 1 for p in features.ridges + features.valleys)
        print(
            f"{args.output}: {c['peaks']} peaks, {c['pits']} pits, {c['ridges']} ridges, {c['valleys']} valleys, "
            f"{segments} segments; {time.perf_counter() - t0:.2f} s, {elapsed():.2f} s in all",
            file=sys.stderr,
        )
    return 0


FEATURE_KEYS = ("filter", "sigma", "prominence", "separation", "segment_tol", "min_length", "ridge_strength", "min_accumulation")


def add_parser(sub, parents) -> None:
    f = sub.add_parser("features", help=SUMMARY, description=SUMMARY[0].upper() + SUMMARY[1:] + ".", epilog=EXAMPLES, parents=parents)
    f.add_argument("input", help="heightfield: .exr .tif .png .hgt .asc .npy")
    f.add_argument("-o", "--output", required=True, help="GeoJSON file (.geojson)")
    add_knobs(f, ("nodata", "channel", "pixel_size", "origin", "z_scale"))
    f.add_argument("--filter", choices=["gaussian", "wiener", "none"], help="smoothing before extraction (default gaussian)")
    f.add_argument("--sigma", type=float, help="feature scale in samples (default 1.5)")
    f.add_argument("--prominence", type=float, help="minimum prominence of a peak / depth of a pit (default: from the data)")
    f.add_argument("--separation", type=float, help="minimum distance between two peaks or two pits, in samples (default 5)")
    f.add_argument("--segment-tol", dest="segment_tol", type=float, help="polyline simplification tolerance, in samples (default 1)")
    f.add_argument("--min-length", dest="min_length", type=float, help="shortest ridge or valley, in samples (default 10)")
    f.add_argument("--ridge-strength", dest="ridge_strength", type=float, help="minimum ridge-ness, in height units (default: from the data)")
    f.add_argument("--min-accumulation", dest="min_accumulation", type=float, help="samples that must climb through a ridge sample")
    f.set_defaults(run=run)


