"""``tinfit tiles``: one raster cut into watertight, independently fitted tiles (or, with
``--format terrain``, a Cesium quantized-mesh pyramid); and what ``tinfit batch`` shares with it:
running the tasks, the summary, the executor."""

from __future__ import annotations

import contextlib
import logging
import sys

from tinfit.cli.options import (
    TASK_OPTIONS,
    TERRAIN_KEYS,
    TILE_KEYS,
    USAGE_ERROR,
    add_knobs,
    add_preset_options,
    as_flags,
    check_placement,
    check_tol,
    elapsed,
    options,
)

log = logging.getLogger("tinfit.cli")

SUMMARY = "cut a raster into watertight, independently fitted tiles (or a Cesium terrain pyramid)"
EXAMPLES = """\
examples:
  $ tinfit tiles big.exr --tol 2 --tile-size 1024 -o tiles/ --format ply      # a local pool, one worker per core
  $ tinfit tiles big.exr --tol 2 --tile-size 1024 -o tiles/ --scheduler tcp://127.0.0.1:8786
  $ tinfit tiles big.tif --preset flightsim-glb --tol 2 --tile-size 1024 -o tiles/
  $ tinfit tiles N46E010.hgt -o terrain/ --preset cesium-terrain --max-zoom 12
  $ tinfit tiles dem.png --tol 1 --tile-size 512 --pixel-size 30 --max-vertices 20000 -o tiles/
  $ tinfit tiles alps.png --format terrain -o terrain/ --pixel-size 0.00025 --origin 10 46.5 --features ridges

Each tile meets --tol (or its --max-vertices / --max-triangles budget, per tile); shared borders
are identical in both neighbours. With --format terrain, --pixel-size and --origin are degrees
(longitude, latitude); both place a raster without a coordinate system on the globe.
OUTDIR/manifest.json lists the tiles; a re-run resumes."""

# Help that differs from the knob's own for a tiled run.
PER_TILE = {
    "tol": "maximum vertical error, in the heights' units (required, except with --format terrain: --tol-factor)",
    "max_vertices": "stop refining each tile at this many vertices (not for --format terrain)",
    "max_triangles": "stop refining each tile at this many triangles (not for --format terrain)",
    "pixel_size": "ground size of a sample, DX or DX DY (--format terrain: degrees)",
    "origin": "world position of the top-left sample (--format terrain: longitude latitude)",
    "features": "Section 4.4 seeding of each tile (features on tile borders are left out): extrema or ridges",
    "strict": "run the invariant checker on each tile",
    "fixed_border": "seam-compatible borders: on by default and always, for tiles and batch files (accepted, so that one preset serves fit and tiles)",
    "threads": "threads of each tile's fit (default: 1, the parallelism being --workers; the TIN is the same for any number)",
}


def add_parser(sub, parents) -> None:
    t = sub.add_parser("tiles", help=SUMMARY, description=SUMMARY[0].upper() + SUMMARY[1:] + ".", epilog=EXAMPLES, parents=parents)
    t.add_argument("input", help="heightfield file")
    t.add_argument("-o", "--output", required=True, help="output directory")
    add_knobs(t, [k for k in TILE_KEYS if k not in TERRAIN_KEYS], PER_TILE)
    add_preset_options(t, "configs/flightsim-glb.toml")
    g = t.add_argument_group("--format terrain (a Cesium quantized-mesh pyramid of a longitude/latitude raster)")
    add_knobs(g, TERRAIN_KEYS)
    t.set_defaults(run=run)


def task_options(opts: dict) -> dict:
    """The options every task of a run carries (None: not given)."""
    keys = ("channel", "nodata", "z_scale", *(k for k in TASK_OPTIONS if k not in ("tile_size", "format")))
    return {k: opts.get(k) for k in keys}


def executor(opts: dict):
    """The executor of a run, made before any output: a bad --workers or an unreachable
    --scheduler fails here."""
    from tinfit.tiles.executors import make_executor

    with as_flags("workers", "scheduler"):
        return make_executor(opts.get("workers"), opts.get("scheduler"))


def run_batch(args, tasks, run_options, make) -> int:
    """Runs the tasks into the output directory (created, locked and swept only now, every
    option and input having been checked) and reports how it went."""
    from tinfit.fitting.progress import Progress
    from tinfit.tiles.runner import run_folder
    from tinfit.tiles.tasks import run_tiles

    progress = None if args.quiet else Progress()
    show = progress.tasks() if progress is not None and progress.enabled else None
    with make:
        with run_folder(args.output):
            try:
                entries = run_tiles(tasks, run_options, args.output, make, show)
            except BaseException:
                make.close(abort=True)  # the workers stop (and clean up) before the folder is tidied
                raise
            finally:
                if show is not None:
                    show.close()
    if report_failures(args.output, entries, run_options, run_options.get("input") or "batch", "files" if "inputs" in run_options else "tiles"):
        return USAGE_ERROR
    if not args.quiet:
        ok = [e for e in entries if e.get("status") == "ok"]
        worst = max((e["max_error"] for e in ok), default=float("nan"))
        print(
            f"{args.output}: {len(ok)} of {len(entries)} done, {sum(e['vertices'] for e in ok)} vertices, "
            f"max error {worst:.6g}; manifest.json lists them; {elapsed():.2f} s in all",
            file=sys.stderr,
        )
    return 0


def report_failures(outdir: str, entries: list[dict], run_options: dict, subject: str, unit: str) -> bool:
    """One line on stderr if any task failed (the first failure, and how many); whether any did."""
    from tinfit.tiles.manifest import MANIFEST, load_manifest

    failed = [e for e in entries if e.get("status") != "ok"]
    if not failed:
        return False
    errors = {e.get("error") for e in failed}
    if len(failed) == len(entries) and len(errors) == 1:
        line = f"{subject}: all {len(entries)} {unit} failed: {failed[0].get('error')}"
    else:
        line = f"{outdir}: {len(failed)} of {len(entries)} {unit} failed, first {failed[0]['file']}: {failed[0].get('error')}"
    if (load_manifest(outdir) or {}).get("options") == run_options:  # (not an earlier run's, left alone)
        line += f" ({MANIFEST} lists them)"
    print(f"tinfit: {line}", file=sys.stderr)
    return True


def run(args) -> int:
    from tinfit.errors import TinfitError
    from tinfit.tiles.runner import check_outdir
    from tinfit.tiles.tasks import tile_tasks

    opts = options(args, TILE_KEYS)
    if any(getattr(args, k, None) is not None for k in ("tol", "tol_factor")):
        for k in ("tol", "tol_factor"):  # one tolerance rule: the command line's
            if getattr(args, k, None) is None:
                opts.pop(k, None)
    opts.setdefault("format", "obj")
    if opts["format"] == "terrain":
        return terrain(args, opts)
    for k in TERRAIN_KEYS:
        if k in opts:
            raise TinfitError(f"--{k.replace('_', '-')}: only for --format terrain")
    if opts.get("tile_size") is None:
        raise TinfitError("--tile-size: samples per tile side are required (e.g. --tile-size 1024), except with --format terrain")
    tol = check_tol(opts.get("tol"))
    check_outdir(args.output)
    with as_flags(*TASK_OPTIONS, paths=[args.input, args.output]):
        tasks, run_options = tile_tasks(args.input, args.output, tol, opts["tile_size"], opts["format"], **task_options(opts))
    log.info("%s: %d tiles of %d samples a side", args.input, len(tasks), opts["tile_size"])
    return run_batch(args, tasks, run_options, executor(opts))


def terrain(args, opts: dict) -> int:
    from tinfit.cesium.pyramid import GRID_SIZES, open_source, plan_zooms, pyramid_tasks, run_pyramid
    from tinfit.errors import TinfitError
    from tinfit.fitting.progress import Progress
    from tinfit.io.raster import probe
    from tinfit.tiles.manifest import optimize_option
    from tinfit.tiles.runner import check_outdir, run_folder

    if opts.get("uv") or opts.get("texture"):
        raise TinfitError("--uv/--texture: not for --format terrain (quantized-mesh carries heights and normals only)")
    if opts.get("tile_size") is not None:
        raise TinfitError("--tile-size: not used with --format terrain (each zoom's grid is chosen from the raster's resolution)")
    if opts.get("fixed_border") is False:
        raise TinfitError("--fixed-border: every tile of a pyramid is fitted seam-compatibly (that is how neighbours meet); it cannot be false")
    for k in ("max_vertices", "max_triangles"):
        if opts.get(k) is not None:
            side = GRID_SIZES[-1] + 1
            raise TinfitError(
                f"--{k.replace('_', '-')}: not for --format terrain: CesiumJS picks a zoom by the error it was planned with, so every tile "
                f"must meet its zoom's tolerance; coarsen with --tol-factor or --tol (a tile has at most {side}×{side} vertices anyway)"
            )
    with as_flags("optimize"):
        optimize = optimize_option(opts.get("optimize"))
    z_scale = 1.0 if opts.get("z_scale") is None else opts["z_scale"]
    normals = bool(opts.get("normals"))
    channel, nodata = opts.get("channel"), opts.get("nodata")
    knobs = {
        "normals": normals, "z_scale": z_scale, "optimize": optimize, "features": opts.get("features"), "strict": bool(opts.get("strict")),
        "pixel_size": opts.get("pixel_size"), "origin": opts.get("origin"), "threads": opts.get("threads"),
    }
    # Everything is checked before the output directory is touched: a refused input writes nothing.
    check_outdir(args.output)
    check_placement(opts)
    probe(args.input, channel=channel, nodata=nodata)
    with as_flags("pixel_size", "origin", paths=[args.input]):
        src = open_source(args.input, channel=channel, nodata=nodata, pixel_size=opts.get("pixel_size"), origin=opts.get("origin"))
    with as_flags("min_zoom", "max_zoom", "tol", "tol_factor", "z_scale"):
        zooms = plan_zooms(src, min_zoom=opts.get("min_zoom"), max_zoom=opts.get("max_zoom"), tol=opts.get("tol"), tol_factor=opts.get("tol_factor"), z_scale=z_scale)
    executor(opts).close()  # a bad --workers or an unreachable --scheduler fails here, before any output
    for zm in zooms:
        if zm.chord_exceeds_tol:
            log.warning(
                "zoom %d: flat triangles sink up to %.3g (height units) below the curved globe, more than half of --tol %g; "
                "the tolerance holds on the grid only", zm.zoom, zm.chord, zm.tol,
            )
    progress = None if args.quiet else Progress()
    show = progress.tasks() if progress is not None and progress.enabled else None
    with run_folder(args.output), contextlib.ExitStack() as executors:
        # One executor per phase (run_pyramid asks); all stop — and stop their workers — with the run.

        def new_executor():
            return executors.enter_context(executor(opts))

        try:
            entries = run_pyramid(src, zooms, args.output, **knobs, make_executor=new_executor, progress=show)
        finally:
            if show is not None:
                show.close()
    pyramid_options = pyramid_tasks(src, zooms, args.output, **knobs)[1]
    if report_failures(args.output, entries, pyramid_options, args.input, "tiles"):
        return USAGE_ERROR
    if not args.quiet:
        ok = [e for e in entries if e.get("status") == "ok"]
        print(
            f"{args.output}: {len(ok)} of {len(entries)} tiles, zooms {zooms[0].zoom}–{zooms[-1].zoom}, "
            f"{sum(e['vertices'] for e in ok)} vertices; layer.json written; {elapsed():.2f} s in all",
            file=sys.stderr,
        )
    return 0
