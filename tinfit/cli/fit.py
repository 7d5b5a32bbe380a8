"""``tinfit fit``: one heightfield to one mesh (also what ``tinfit IN --tol T -o OUT`` runs)."""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import sys
import time

from tinfit.cli.options import (
    DISPLAY_OPTIONS,
    FIT_KEYS,
    add_knobs,
    add_preset_options,
    as_flags,
    check_placement,
    check_tol,
    distinct,
    elapsed,
    options,
    output_folders_exist,
    placed_heights,
)

log = logging.getLogger("tinfit.cli")

SUMMARY = "fit a TIN to one heightfield, every valid sample within --tol (the default command)"
EXAMPLES = """\
examples:
  $ tinfit fit dem.tif --tol 1.0 -o tile.obj --report report.json
  $ tinfit dem.tif --tol 1.0 -o tile.obj                    # the same: fit is the default command
  $ tinfit fit dem.exr --tol 0.5 --max-vertices 200000 --nodata -9999 -o tile.ply
  $ tinfit fit dem.png --tol 3 --pixel-size 30 --origin 500000 4100000 --z-scale 0.1 -o tile.stl
  $ tinfit fit dem.tif --preset flightsim-glb --tol 2 -o tile.glb
  $ tinfit fit dem.tif --config my.toml -o tile.obj         # TOML keys = these flags = fit() keywords

The report (--report) is JSON: "schema", tinfit's version and build, the resolved options, the
raster (shape, transform, nodata), the fit's counts and errors, and "timings" (seconds of read,
fit with the core's greedy/optimize/measure, write, and total)."""

# The report's layout: raised when a key changes meaning or goes away (new keys keep it).
REPORT_SCHEMA = 1


def add_parser(sub, parents) -> None:
    p = sub.add_parser("fit", help=SUMMARY, description=SUMMARY[0].upper() + SUMMARY[1:] + ".", epilog=EXAMPLES, parents=parents)
    p.add_argument("input", help="heightfield: .exr .tif .png .hgt .asc .npy")
    p.add_argument("-o", "--output", required=True, help="mesh: .obj .ply .stl .glb")
    add_knobs(p, [k for k in FIT_KEYS if k != "format"])
    add_preset_options(p, "configs/flightsim-glb.toml")
    p.add_argument("--report", metavar="FILE.json", help="write the fit report (options, raster, counts, errors, timings, mesh statistics) as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    from tinfit._core import __version__, build_profile
    from tinfit.display.outputs import Display, dress, make_texture, sidecar_paths
    from tinfit.display.stats import mesh_stats
    from tinfit.display.texture import pad_halo
    from tinfit.errors import TinfitError
    from tinfit.fitting.fit import DEFAULT_OPTIMIZE, fit
    from tinfit.fitting.progress import Progress
    from tinfit.io.atomic import atomic_write, sweep, together
    from tinfit.io.mesh import export, writer_for
    from tinfit.io.mesh.origin import check_storable
    from tinfit.io.nodata import filled, valid_range
    from tinfit.io.raster import read

    # Everything is checked before the input is read, and the input before anything is written.
    opts = options(args, FIT_KEYS, [k for k in FIT_KEYS if k != "format"])
    opts["tol"] = check_tol(opts.get("tol"))
    writer_for(args.output)  # an unknown suffix fails before any work
    suffix = os.path.splitext(args.output)[1].lower()
    if "format" in opts and "." + str(opts["format"]).lower() != suffix:
        raise TinfitError(f"{args.output}: the preset writes .{opts['format']}; name the output accordingly")
    with as_flags(*DISPLAY_OPTIONS, paths=[args.output]):
        display = Display.parse(normals=opts.get("normals", False), uv=opts.get("uv", False), texture=opts.get("texture"))
        display.check_output(suffix, args.output)
    outputs = [("-o", args.output), *(("sidecar", p) for p in sidecar_paths(args.output, display)), *([("--report", args.report)] if args.report else [])]
    distinct(outputs, [("input", args.input), ("config file", args.config), ("texture", display.texture_file)])
    output_folders_exist(p for _, p in outputs)
    check_placement(opts)
    progress = Progress(enabled=False) if args.quiet else Progress()
    with progress.phase("read"):
        raster = read(args.input, channel=opts.get("channel"), nodata=opts.get("nodata"))
    h, w = raster.shape
    log.info("read %s: %d×%d %s, nodata %s, %s", args.input, h, w, raster.z.dtype, raster.nodata, "georeferenced" if raster.transform else "no georeference")
    z_scale = opts.get("z_scale", 1.0)
    tf = placed_heights(raster, opts, args.input, z_scale)
    with as_flags("threads", "fixed_border"):
        tin = fit(
            raster,
            tol=opts["tol"],
            max_vertices=opts.get("max_vertices"),
            max_triangles=opts.get("max_triangles"),
            z_scale=z_scale,
            transform=tf,
            strict=bool(opts.get("strict", False)),
            progress=progress,
            fixed_border=bool(opts.get("fixed_border", False)),
            threads=opts.get("threads"),
            features=opts.get("features") or "none",
            **({"optimize": opts["optimize"]} if "optimize" in opts else {}),
        )
    r = tin.report
    log.info("fit: greedy %.3f s, optimize %.3f s, measure %.3f s", *(r.phase_seconds.get(k, 0.0) for k in ("greedy", "optimize", "measure")))
    texture = span = None
    with progress.phase("write") as writing:
        if display.texture is not None:
            halo = None if display.texture_file else pad_halo(filled(raster.z, raster.nodata))
            texture, span = make_texture(display, halo, raster.window, (h, w), transform=tf, z_scale=z_scale, elevation_range=valid_range(raster.z, raster.nodata))
        tin = dress(tin, display, full_shape=(h, w), span=span)
        check_storable(tin.vertices, args.output)
        for folder in {os.path.dirname(os.path.abspath(p)) for _, p in outputs}:
            sweep(folder)  # what killed runs left
        with together():  # the mesh, its sidecars and its report appear together, or none of them
            written = export(tin, args.output, texture=texture)
            write_seconds = time.perf_counter() - writing.started  # the mesh and its sidecars
            if args.report:
                resolved = {
                    "tol": r.tol, "max_vertices": opts.get("max_vertices"), "max_triangles": opts.get("max_triangles"),
                    "nodata": raster.nodata, "channel": opts.get("channel"), "z_scale": z_scale,
                    "pixel_size": [tf.dx, tf.dy], "origin": [tf.x0, tf.y0],
                    "features": opts.get("features") or "none", "optimize": opts.get("optimize", DEFAULT_OPTIMIZE),
                    "fixed_border": bool(opts.get("fixed_border", False)), "threads": opts.get("threads"),
                    "strict": bool(opts.get("strict", False)), **{k: opts.get(k) for k in DISPLAY_OPTIONS},
                }
                doc = {
                    "schema": REPORT_SCHEMA,
                    "tinfit": {"version": __version__, "build_profile": build_profile()},
                    "input": args.input,
                    "output": args.output,
                    "files": written,
                    "options": resolved,
                    "given": opts,
                    "raster": _raster_record(raster, tf),
                    **r.as_dict(),
                    "display": display.record(),
                    "stats": mesh_stats(tin.vertices, tin.triangles),
                }
                doc["timings"] = _timings(progress.seconds, r, write_seconds)
                with atomic_write(args.report, "wb") as f:
                    f.write(json.dumps(_plain(doc), indent=2).encode())
    if not args.quiet:
        moves = ""
        if r.optimize != "none":
            moves = f"; optimize {r.optimize}: {r.greedy_vertices} greedy vertices, {r.removed} removed, {r.relocated} relocated"
        print(
            f"{args.output}: {r.vertices} vertices, {r.triangles} triangles; max error {r.max_error:.6g} "
            f"(tol {r.tol:g}), rms {r.rms_error:.4g}; stopped by {r.stop_reason}{moves}; "
            f"fit {r.seconds:.2f} s, {elapsed():.2f} s in all",
            file=sys.stderr,
        )
    return 0


def _raster_record(raster, tf) -> dict:
    """The raster as the report records it: shape, dtype, its own georeference (None without
    one), the world transform the TIN is placed with, and nodata."""
    own = raster.transform
    return {
        "path": raster.path,
        "shape": list(raster.shape),
        "dtype": str(raster.z.dtype),
        "georeferenced": own is not None,
        "transform": None if own is None else dataclasses.asdict(own),
        "world_transform": dataclasses.asdict(tf),
        "gdal_transform": [tf.x0, tf.dx, 0.0, tf.y0, 0.0, -tf.dy],
        "nodata": raster.nodata,
    }


def _timings(phases: dict, r, write: float) -> dict:
    """Seconds of each phase: read, fit (the core's greedy, optimize, measure inside it), write
    (the mesh and its sidecars, up to the report) and total (the command so far)."""
    fit = {"total": r.seconds, **{k: float(v) for k, v in r.phase_seconds.items()}}
    return {"read": phases.get("read"), "fit": fit, "write": write, "total": elapsed()}


def _plain(value):
    """JSON-ready: NaN and infinities as null (JSON has none), tuples as lists."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
