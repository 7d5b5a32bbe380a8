"""``tinfit preview``: a picture of a mesh over its DEM (hillshade and edges, error map, angles)."""

from __future__ import annotations

import sys

from tinfit.cli.options import add_knobs, as_flags, check_placement, check_tol, checked, distinct, elapsed, finite_z_scale, given, output_folders_exist, transform_of

SUMMARY = "picture of a mesh over its DEM: hillshade with edges, error map, angles (needs matplotlib)"
EXAMPLES = """\
examples:
  $ tinfit preview tile.glb --dem dem.tif -o preview.png
  $ tinfit preview tiles/tile_r0001_c0002.obj --dem big.exr -o tile.png --tol 2
"""


def add_parser(sub, parents) -> None:
    pv = sub.add_parser("preview", help=SUMMARY, description=SUMMARY[0].upper() + SUMMARY[1:] + ".", epilog=EXAMPLES, parents=parents)
    pv.add_argument("mesh", help="mesh: .obj .ply .stl .glb (a tile, or a whole fit)")
    pv.add_argument("--dem", required=True, help="the heightfield the mesh was fitted to (a tile's whole raster)")
    pv.add_argument("-o", "--output", required=True, help="preview image, .png (1800×600)")
    as_fit = "as used for the fit"
    add_knobs(pv, ("tol", "nodata", "channel", "z_scale", "pixel_size", "origin"), {
        "tol": "tolerance to mark (default: the one the mesh file records)", "z_scale": as_fit, "pixel_size": as_fit, "origin": as_fit,
    })
    pv.set_defaults(run=run)


def run(args) -> int:
    from tinfit.display.preview import preview

    if args.tol is not None:
        check_tol(args.tol)
    distinct([("-o", args.output)], [("mesh", args.mesh), ("--dem", args.dem)])
    output_folders_exist([args.output])
    opts = checked(given(args, ("pixel_size", "origin")))
    check_placement(opts)
    with as_flags("tol", "pixel_size", "origin", "z_scale", paths=[args.mesh, args.dem]):
        done = preview(
            args.mesh,
            args.dem,
            args.output,
            tol=args.tol,
            make_transform=lambda raster: transform_of(raster, opts),
            z_scale=finite_z_scale(args.z_scale),
            channel=args.channel,
            nodata=args.nodata,
        )
    if not args.quiet:
        print(f"{args.output}: {args.mesh} over {args.dem} {done['window'].describe()} (tol {done['tol']:g}); {elapsed():.2f} s", file=sys.stderr)
    return 0


