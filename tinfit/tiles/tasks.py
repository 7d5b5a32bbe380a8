"""The tasks of a tiled run (``tile_tasks``: one per tile of one raster) or of a batch
(``batch_tasks``: one per file), and running them (``run_tiles``).

Each tile is fitted with ``fixed_border=True`` and a halo of ``BORDER_BAND`` samples: the
vertices of a shared border depend on that border's samples, a band of samples on both sides
of it and the tolerance alone, so both neighbours emit the same ones, and interior refinement
never adds any. Each task reads only its window of the file (and the halo); tasks carry paths
and windows, never arrays, so they run the same on a local process pool or a Dask cluster.

The float32 formats (PLY, STL, GLB) store every tile of a run relative to one local origin
(``tinfit.io.mesh.origin.grid_origin``), so shared vertices decode identically in both tiles.
Batch files that lie on one sample grid get their coordinates from that grid's global sample
index (``tinfit.io.transform.common_grid``), so a shared sample is the same point in both.
"""

from __future__ import annotations

import dataclasses
import os

from tinfit.display.outputs import Display, check_not_inputs, sidecar_paths
from tinfit.errors import TinfitError
from tinfit.fitting.border import BORDER_BAND
from tinfit.fitting.seeding import FEATURE_MODES
from tinfit.io.mesh.origin import FLOAT32_SUFFIXES, grid_origin
from tinfit.io.raster import probe
from tinfit.io.transform import common_grid, world_transform
from tinfit.io.window import Window
from tinfit.tiles.manifest import UNOPTIMIZED, optimize_option
from tinfit.tiles.plan import plan, tile_name
from tinfit.tiles.runner import run_tasks
from tinfit.tiles.seams import run_seamed
from tinfit.tiles.work import fit_to_file
from tinfit.validate import positive_int

FORMATS = ("obj", "ply", "stl", "glb")


def needs_neighbours(options: dict) -> bool:
    """Whether a run writes tiles only once all are fitted (seam normals, one elevation range)."""
    return bool(options.get("normals")) or options.get("texture") == "elevation"


def run_tiles(tasks: list[dict], options: dict, outdir: str, executor, progress=None) -> list[dict]:
    """Runs the tasks of ``tile_tasks`` or ``batch_tasks`` into ``outdir`` (held by
    ``tinfit.tiles.runner.run_folder``), resuming from its manifest: in one phase, or in two
    (``tinfit.tiles.seams``) when the display outputs depend on neighbouring tiles."""
    if needs_neighbours(options):
        return run_seamed(tasks, options, outdir, executor, progress)
    return run_tasks(tasks, options, outdir, executor, fit_to_file, progress)


def _task_only(opts: dict) -> dict:
    """Takes out of ``opts`` the knobs that never change a tile's bytes, so the manifest does
    not record them (a resumed run keeps its tiles): ``threads``, of each task's fit (default 1:
    the parallelism is across tasks). ``fixed_border`` is always on for tiles and batch files;
    true is accepted (one preset serves ``fit`` and ``tiles``), false refused."""
    if opts.pop("fixed_border", None) is False:
        raise TinfitError("fixed_border: tiles and batch files are always fitted seam-compatibly (that is how neighbours meet); it cannot be false")
    threads = opts.pop("threads", None)
    return {} if threads is None else {"threads": positive_int("threads", threads)}


def _common_options(fmt: str, opts: dict) -> dict:
    """Checks the format and the display options; keeps the options that are set (they go
    into every task). A texture file is recorded by absolute path and content hash."""
    if fmt not in FORMATS:
        raise TinfitError(f"format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    if opts.get("features") in ("none", None):
        opts.pop("features", None)  # the default: not recorded, so earlier runs still resume
    elif opts["features"] not in FEATURE_MODES:
        raise TinfitError(f"features: expected one of {', '.join(FEATURE_MODES)}, got {opts['features']!r}")
    level = optimize_option(opts.pop("optimize", None))
    if level != UNOPTIMIZED:
        opts["optimize"] = level
    display = Display.parse(normals=opts.pop("normals", False), uv=opts.pop("uv", False), texture=opts.pop("texture", None))
    display.check_output("." + fmt, f"format {fmt}")
    world_transform(None, 2, pixel_size=opts.get("pixel_size"), origin=opts.get("origin"))  # checked before any file is read
    return {**{k: v for k, v in opts.items() if v is not None}, **display.record()}


def tile_tasks(input_path: str, outdir: str, tol: float, size: int, fmt: str, **opts) -> tuple[list[dict], dict]:
    """The tasks of a tiled run, and the run's options as the manifest records them. Float32
    formats get one local origin for all tiles: the whole raster's middle sample, at height 0."""
    unrecorded = _task_only(opts)
    opts = _common_options(fmt, opts)
    head = probe(input_path, channel=opts.get("channel"), nodata=opts.get("nodata"))
    h, w = head.shape_full
    tiles = plan(h, w, size)
    # Recorded so that a run made with the 1-D border rule (before the band) is not resumed
    # into this one: its tiles' borders would not meet these.
    options = {"input": os.path.abspath(input_path), "tol": tol, "tile_size": size, "format": fmt, "border_band": BORDER_BAND, **opts}
    if _float32(fmt):
        placed = world_transform(head.transform, h, pixel_size=opts.get("pixel_size"), origin=opts.get("origin"))
        opts = {**opts, "local_origin": list(grid_origin(placed, Window.whole((h, w))))}
    tasks = []
    for t in tiles:
        tasks.append(
            {
                "input": os.path.abspath(input_path),
                "outdir": os.path.abspath(outdir),
                "file": tile_name(t, fmt),
                "row": t.row,
                "col": t.col,
                "window": t.window,
                # The samples around it that the border rule reads (as far as the raster goes).
                "halo": list(t.window.grow(BORDER_BAND, within=(h, w)).margins(t.window)),
                "tol": tol,
                **opts,
                **unrecorded,
            }
        )
    _spare_inputs(tasks, [input_path])
    return tasks, options


def batch_tasks(inputs: list[str], outdir: str, tol: float, fmt: str, **opts) -> tuple[list[dict], dict]:
    """One task per file, each fitted whole and seam-compatibly. Files that share a border row
    or column (like overlapping SRTM blocks) meet exactly: georeferenced files on one sample
    grid (``tinfit.io.transform.common_grid``) get their coordinates from that grid's global sample
    index, so a shared sample has the same coordinates in both, bit for bit.

    ``pixel_size`` applies to every file as ``fit`` applies it to one (a folder of heightmaps
    without a georeference, say); files on one grid are scaled together about its top-left
    sample, so they still meet. ``origin`` places one file only: given for several, it would
    put every file's top-left sample at that one point, and it is refused."""
    unrecorded = _task_only(opts)
    opts = _common_options(fmt, opts)
    if opts.get("origin") is not None and len(inputs) > 1:
        raise TinfitError(
            f"origin: one point for {len(inputs)} files would put the top-left sample of every one there, all on top of each other; "
            "batch files keep their own georeference (fit a file alone to move it)"
        )
    names = [os.path.splitext(os.path.basename(p))[0] + "." + fmt for p in inputs]
    if len(set(names)) != len(names):
        raise TinfitError("batch: two inputs have the same file name; outputs would collide")
    for p in inputs:
        if not os.path.isfile(p):
            raise TinfitError(f"{p}: no such file")
    options = {"inputs": [os.path.abspath(p) for p in inputs], "tol": tol, "format": fmt, **opts}
    own, placed, shapes = _shared_grid(inputs, opts)
    # The local origins lie where the fits put the files: with the pixel size given, if any.
    scaled = [None if tf is None else world_transform(tf, h, pixel_size=opts.get("pixel_size")) for tf, (h, _) in zip(placed, shapes)]
    origins = _grid_origins(scaled, shapes) if _float32(fmt) else [None] * len(inputs)
    tasks = [
        {"input": os.path.abspath(p), "outdir": os.path.abspath(outdir), "file": n, "window": None, "tol": tol, **opts, **unrecorded}
        for p, n in zip(inputs, names)
    ]
    for task, tf, t, origin in zip(tasks, placed, own, origins):
        if tf != t:
            task["transform"] = dataclasses.asdict(tf)
        if origin is not None:
            task["local_origin"] = list(origin)
    _spare_inputs(tasks, inputs)
    return tasks, options


def _float32(fmt: str) -> bool:
    return "." + fmt in FLOAT32_SUFFIXES


def _shared_grid(inputs: list[str], opts: dict) -> tuple[list, list, list]:
    """Each input's own transform (None without a georeference); its transform on the grid it
    shares with other inputs (its own where it shares none); and its (H, W). An input that
    cannot be read stops the run before it starts."""
    own, shapes = [], []
    for p in inputs:
        head = probe(p, channel=opts.get("channel"), nodata=opts.get("nodata"))
        own.append(head.transform)
        shapes.append(tuple(head.shape_full))
    return own, common_grid(own), shapes


def _grid_origins(placed: list, shapes: list) -> list:
    """The local origin of each batch file on a grid shared with others (``placed``: from
    ``common_grid``): the middle sample of the rectangle of grid samples its files cover, at
    height 0 — one for all files of the grid. None for a file on no shared grid (it keeps its
    own, as one mesh does)."""
    from dataclasses import replace

    grids: dict = {}
    for i, tf in enumerate(placed):
        if tf is not None:
            grids.setdefault(replace(tf, row0=0, col0=0), []).append(i)
    out = [None] * len(placed)
    for anchor, members in grids.items():
        if len(members) < 2:
            continue
        covered = Window(
            min(placed[i].row0 for i in members),
            max(placed[i].row0 + shapes[i][0] for i in members),
            min(placed[i].col0 for i in members),
            max(placed[i].col0 + shapes[i][1] for i in members),
        )
        for i in members:
            out[i] = grid_origin(anchor, covered)
    return out


def _spare_inputs(tasks: list[dict], inputs: list[str]) -> None:
    """No output (a mesh, or an OBJ's .mtl and .png) may land on an input file."""
    for t in tasks:
        out = os.path.join(t["outdir"], t["file"])
        check_not_inputs([out, *sidecar_paths(out, Display(texture=t.get("texture")))], inputs)
