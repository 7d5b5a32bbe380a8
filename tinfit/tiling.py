"""Tiling huge terrains: watertight seams, bounded memory, resumable runs.

A tiling of an H×W raster with tile size S: tile (i, j) covers rows [i·S, min((i+1)·S, H−1)] and
columns [j·S, min((j+1)·S, W−1)], inclusive, so neighbours share one row or column of samples.
Each tile is fitted with ``fixed_border=True`` and a halo of ``BORDER_BAND`` samples: the
vertices of a shared border depend on that border's samples, a band of samples on both sides
of it and the tolerance alone, so both neighbours emit the same ones, and interior refinement
never adds any. Each task reads only its window of the file (and the halo); tasks carry paths
and windows, never arrays, so they run the same on a local process pool or a Dask cluster.

The float32 formats (PLY, STL, GLB) store every tile of a run relative to one local origin
(``tinfit.io.mesh.origin.grid_origin``), so shared vertices decode identically in both tiles.

``OUTDIR/manifest.json`` lists every tile (file, row, column, window, the local origin, world
bounds, counts, achieved max error, size and SHA-256 of the file) and the run's options; a
re-run skips the tiles whose file matches its entry. Tile files are written atomically.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass

from tinfit.io.atomic import atomic_write
from tinfit.errors import TinfitError

FORMATS = ("obj", "ply", "stl", "glb")
MANIFEST = "manifest.json"
ENTRY_KEYS = ("file", "row", "col", "window", "local_origin")  # what a manifest entry copies from its task
# A task or manifest without an ``optimize`` key is greedy only: what every run did before the
# optimizer, so that their manifests still resume. Any other level is recorded (and compared).
UNOPTIMIZED = "none"


@dataclass(frozen=True)
class Tile:
    row: int
    col: int
    r0: int  # first row, inclusive
    r1: int  # last row, inclusive
    c0: int
    c1: int

    @property
    def window(self) -> tuple[int, int, int, int]:
        """Half-open (row0, row1, col0, col1), as ``tinfit.read`` takes it."""
        return (self.r0, self.r1 + 1, self.c0, self.c1 + 1)


def plan(height: int, width: int, size: int) -> list[Tile]:
    """The tiles of an H×W raster, row-major; each at least 2×2 samples."""
    if not isinstance(size, int) or size < 2:
        raise TinfitError(f"--tile-size: expected an integer of at least 2, got {size!r}")
    if height < 2 or width < 2:
        raise TinfitError(f"expected a raster of at least 2×2 samples, got {height}×{width}")
    n_rows, n_cols = -(-(height - 1) // size), -(-(width - 1) // size)
    return [
        Tile(i, j, i * size, min((i + 1) * size, height - 1), j * size, min((j + 1) * size, width - 1))
        for i in range(n_rows)
        for j in range(n_cols)
    ]


def tile_name(tile: Tile, fmt: str) -> str:
    return f"tile_r{tile.row:04d}_c{tile.col:04d}.{fmt}"


def sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def fit_window(task: dict):
    """Reads a task's window and fits it seam-compatibly: (raster, tin, window, full shape),
    the window inclusive (r0, r1, c0, c1) in the full raster. World coordinates come from the
    global sample index (``Transform``): the task's ``transform`` (a batch file placed on the
    grid it shares with the others), else the file's georeference or DESIGN §2's default for
    the whole raster, shifted to the window."""
    from tinfit.fitting.fit import fit
    from tinfit.io.raster import read
    from tinfit.io.transform import Transform

    win = task.get("window")
    # A tile reads a halo around its window too: the border rule's band (both neighbours read
    # the same samples around their shared border, so their border vertices agree).
    halo = tuple(task.get("halo") or (0, 0, 0, 0))
    read_window = None if win is None else (win[0] - halo[0], win[1] + 1 + halo[1], win[2] - halo[2], win[3] + 1 + halo[3])
    raster = read(task["input"], window=read_window, channel=task.get("channel"), nodata=task.get("nodata"))
    full = tuple(raster.shape_full or raster.shape)
    tf = Transform(**task["transform"]) if task.get("transform") else None
    # One thread per task: the parallelism is across tasks (and threads never change a TIN).
    tin = fit(
        raster, tol=task["tol"], z_scale=task.get("z_scale", 1.0), transform=tf, fixed_border=True, threads=1,
        features=task.get("features", "none"), optimize=task.get("optimize", UNOPTIMIZED), **({"halo": halo} if any(halo) else {}),
    )
    if any(halo):
        top, bottom, left, right = halo
        h, w = raster.shape
        raster = dataclasses.replace(raster, z=raster.z[top : h - bottom, left : w - right], offset=(raster.offset[0] + top, raster.offset[1] + left))
    window = tuple(win) if win is not None else (0, raster.shape[0] - 1, 0, raster.shape[1] - 1)
    return raster, tin, window, full


def write_display(task: dict, tin, window, full_shape, *, normals=None, elevation_range=None) -> tuple[list[str], dict]:
    """Gives the TIN what the task's display options ask for and writes it (with its texture
    and sidecars); returns the paths written, the mesh first, and what the manifest entry must
    note (a hillshade whose halo had to be replicated, to be redone on resume)."""
    from tinfit.display.outputs import Display, dress, heights_with_halo, make_texture
    from tinfit.io.mesh import export

    display = Display.parse(normals=task.get("normals", False), uv=task.get("uv", False), texture=task.get("texture"))
    texture = span = halo = None
    notes = {}
    if display.texture is not None:
        if display.texture_file is None:
            halo, complete = heights_with_halo(
                task["input"], window, full_shape, channel=task.get("channel"), nodata=task.get("nodata"), halo=display.texture == "hillshade"
            )
            if not complete:
                notes["texture_halo"] = "replicated"
        texture, span = make_texture(
            display, halo, window, full_shape, transform=tin.transform, z_scale=task.get("z_scale", 1.0), elevation_range=elevation_range
        )
    tin = dress(tin, display, full_shape=full_shape, offset=(window[0], window[2]), span=span, normals=normals)
    check_storable(tin.vertices, task["file"], task.get("local_origin"))
    return export(tin, os.path.join(task["outdir"], task["file"]), texture=texture, local_origin=task.get("local_origin")), notes


def check_storable(vertices, path: str, local_origin=None) -> None:
    """Refuses a float32 format (PLY, STL, GLB) for a mesh whose coordinates, relative to the
    local origin they are stored from, overflow float32 (OBJ stores float64 text)."""
    import numpy as np

    from tinfit.io.mesh.origin import FLOAT32_SUFFIXES
    from tinfit.io.mesh.origin import local_origin as own_origin

    if os.path.splitext(path)[1].lower() not in FLOAT32_SUFFIXES or len(vertices) == 0:
        return
    o = own_origin(vertices) if local_origin is None else np.asarray(local_origin, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        reach = float(np.max(np.abs(vertices - o)))
    if not reach < float(np.finfo(np.float32).max):
        raise TinfitError(
            f"{path}: coordinates reach {reach:.3g} from the local origin, beyond float32 (PLY, STL, GLB); "
            "write .obj, or check --pixel-size, --origin and --z-scale"
        )


def finished_entry(entry: dict, tin, paths: list[str]) -> dict:
    """The manifest entry of a written tile: bounds, counts, errors, and size and SHA-256 of
    the mesh and of each sidecar."""
    v = tin.vertices
    out = paths[0]
    entry.update(
        status="ok",
        bounds=[float(v[:, 0].min()), float(v[:, 1].min()), float(v[:, 0].max()), float(v[:, 1].max())],
        vertices=tin.report.vertices,
        triangles=tin.report.triangles,
        max_error=tin.report.max_error,
        rms_error=tin.report.rms_error,
        bytes=os.path.getsize(out),
        sha256=sha256(out),
    )
    if len(paths) > 1:
        entry["sidecars"] = [{"file": os.path.basename(p), "bytes": os.path.getsize(p), "sha256": sha256(p)} for p in paths[1:]]
    return entry


def fit_to_file(task: dict) -> dict:
    """One task: read a window, fit it seam-compatibly, write the mesh, return its manifest entry.

    Runs in a worker process (local pool or Dask): everything it needs is in ``task``. A user
    error (a corrupt block, say) comes back as an entry with ``status: "failed"``.
    """
    entry = {k: task[k] for k in ENTRY_KEYS if k in task}
    try:
        raster, tin, window, full = fit_window(task)
        paths, notes = write_display(task, tin, window, full)
        finished_entry(entry, tin, paths).update(notes)
    except TinfitError as exc:
        entry.update(status="failed", error=str(exc))
    return entry


def probe(path: str, *, channel=None, nodata=None):
    """Checks that a raster can be read, cheaply, before a run starts: its header, and the
    samples of its first and last corners (a truncated file usually fails on its last block).
    Returns its top-left 2×2 window, whose ``shape_full`` is the whole raster's (H, W)."""
    from tinfit.io.raster import read

    try:
        head = read(path, window=(0, 2, 0, 2), channel=channel, nodata=nodata)
    except TinfitError as exc:
        if str(exc).startswith(os.fspath(path)):
            raise
        # A raster of fewer than two rows or columns has no 2×2 window, and it is small: read
        # it whole for the reader's own message, which names the file and the shape.
        read(path, channel=channel, nodata=nodata)
        raise TinfitError(f"{path}: {exc}") from None
    h, w = head.shape_full
    read(path, window=(h - 2, h, w - 2, w), channel=channel, nodata=nodata)
    return head


def check_outdir(outdir: str) -> None:
    """Refuses, before anything is written, an output directory that cannot be created or
    written to."""
    path = os.path.abspath(outdir)
    if os.path.exists(path):
        if not os.path.isdir(path):
            raise TinfitError(f"{outdir}: cannot create output directory (a file of that name exists)")
        if not os.access(path, os.W_OK | os.X_OK):
            raise TinfitError(f"{outdir}: output directory is not writable")
        return
    parent = os.path.dirname(path)
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise TinfitError(f"{outdir}: cannot create output directory ({parent} is a file)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise TinfitError(f"{outdir}: cannot create output directory ({parent} is not writable)")


@contextlib.contextmanager
def run_folder(outdir: str):
    """The output directory of a run, held for the run: created if need be, locked (a second
    run into it is refused with one line), swept of the temporary files killed runs left. A
    directory this run created and left without a single file (every task failed) is removed."""
    from tinfit.io.atomic import locked_folder, sweep

    check_outdir(outdir)
    created = not os.path.isdir(outdir)
    prepare_outdir(outdir)
    with locked_folder(outdir):
        try:
            sweep(outdir, recursive=True)
            yield
        finally:
            if created:  # (only the holder tidies: a refused run leaves the holder's folder be)
                _remove_if_empty(outdir)


def _remove_if_empty(folder: str) -> None:
    """Removes ``folder`` if its tree holds no file (only empty directories)."""
    for root, dirs, files in os.walk(folder):
        if files:
            return
    for root, dirs, files in os.walk(folder, topdown=False):
        with contextlib.suppress(OSError):
            os.rmdir(root)


def load_manifest(outdir: str) -> dict | None:
    path = os.path.join(outdir, MANIFEST)
    if not os.path.exists(path):
        return None
    try:
        with open(path, "rb") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None  # a damaged manifest: redo everything


def is_complete(outdir: str, entry: dict) -> bool:
    """An ok entry whose mesh and sidecars are all on disk with their recorded size and hash
    (and whose texture did not have to make do without its neighbours' samples)."""

    def intact(e: dict) -> bool:
        path = os.path.join(outdir, e.get("file", ""))
        return os.path.isfile(path) and os.path.getsize(path) == e.get("bytes") and sha256(path) == e.get("sha256")

    sidecars = entry.get("sidecars", [])
    return entry.get("status") == "ok" and "texture_halo" not in entry and intact(entry) and all(intact(s) for s in sidecars)


def write_manifest(outdir: str, options: dict, entries: list[dict]) -> None:
    doc = {"options": options, "tiles": sorted(entries, key=lambda e: (e.get("row", 0), e.get("col", 0), e.get("file")))}
    with atomic_write(os.path.join(outdir, MANIFEST), "wb") as f:
        f.write(json.dumps(doc, indent=1, sort_keys=True).encode())


def prepare_outdir(outdir: str) -> None:
    try:
        os.makedirs(outdir, exist_ok=True)
    except OSError as exc:
        raise TinfitError(f"{outdir}: cannot create output directory ({exc.strerror})") from None
    if not os.access(outdir, os.W_OK | os.X_OK):
        raise TinfitError(f"{outdir}: output directory is not writable")


class ManifestWriter:
    """Keeps ``OUTDIR/manifest.json`` current as a run goes. A run whose options differ from
    the manifest's on disk (or that finds none) writes it only once one of its tasks has
    succeeded: a run that fails outright leaves an earlier run's manifest as it was."""

    def __init__(self, outdir: str, options: dict, previous: dict | None):
        self.outdir, self.options = outdir, options
        self.armed = bool(previous) and previous.get("options") == options

    def write(self, entries: list[dict]) -> None:
        if not self.armed:
            if not any(e.get("status") == "ok" for e in entries):
                return
            self.armed = True
        write_manifest(self.outdir, self.options, entries)


def completed(outdir: str, options: dict, tasks: list[dict] | None = None, previous: dict | None = None) -> dict[str, dict]:
    """The manifest entries of a previous run with the same options whose file is intact (and,
    given the ``tasks``, was written with its task's local origin: a tile stored relative to
    another origin would not meet its neighbours bit for bit). ``previous``: the manifest, if
    already loaded."""
    previous = load_manifest(outdir) if previous is None else previous
    origins = None if tasks is None else {t["file"]: t.get("local_origin") for t in tasks}
    done: dict[str, dict] = {}
    if previous and previous.get("options") == options:
        for e in previous.get("tiles", []):
            if is_complete(outdir, e) and (origins is None or origins.get(e["file"]) == e.get("local_origin")):
                done[e["file"]] = e
    return done


def run_tasks(tasks: list[dict], options: dict, outdir: str, executor, progress=None, work=fit_to_file) -> list[dict]:
    """Runs ``work`` on the tasks not already complete in the manifest; keeps the manifest
    current after every finished task, so a killed run resumes where it stopped. ``work`` writes
    the task's file and returns its manifest entry (``fit_to_file``, or the terrain writer).
    Display outputs that depend on neighbouring tiles (seam normals) run in two phases."""
    previous = load_manifest(outdir)
    done = completed(outdir, options, tasks, previous)
    manifest = ManifestWriter(outdir, options, previous)
    if work is fit_to_file and needs_neighbours(options):
        from tinfit.seams import run_seamed

        return run_seamed(tasks, options, outdir, executor, done, progress, save=manifest.write)
    todo = [t for t in tasks if t["file"] not in done]
    entries = dict(done)
    if progress:
        progress(len(done), len(tasks))
    for entry in executor.map_unordered(work, todo):
        entries[entry["file"]] = entry
        manifest.write(list(entries.values()))
        if progress:
            progress(len(entries), len(tasks))
    manifest.write(list(entries.values()))
    return sorted(entries.values(), key=lambda e: (e.get("row", 0), e.get("col", 0), e["file"]))


def needs_neighbours(options: dict) -> bool:
    """Whether a run writes tiles only once all are fitted (seam normals, one elevation range)."""
    return bool(options.get("normals")) or options.get("texture") == "elevation"


def _common_options(fmt: str, opts: dict) -> dict:
    """Checks the format and the display options; keeps the options that are set (they go
    into every task). A texture file is recorded by absolute path and content hash."""
    from tinfit.display.outputs import Display

    if fmt not in FORMATS:
        raise TinfitError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    from tinfit.fitting.seeding import FEATURE_MODES

    if opts.get("features") in ("none", None):
        opts.pop("features", None)  # the default: not recorded, so earlier runs still resume
    elif opts["features"] not in FEATURE_MODES:
        raise TinfitError(f"--features: expected one of {', '.join(FEATURE_MODES)}, got {opts['features']!r}")
    level = optimize_option(opts.pop("optimize", None))
    if level != UNOPTIMIZED:
        opts["optimize"] = level
    display = Display.parse(normals=opts.pop("normals", False), uv=opts.pop("uv", False), texture=opts.pop("texture", None))
    display.check_output("." + fmt, f"format {fmt}")
    return {**{k: v for k, v in opts.items() if v is not None}, **display.record()}


def optimize_option(level) -> str:
    """The optimizer level of a run: the fit's default (``tinfit.fitting.fit.DEFAULT_OPTIMIZE``) when
    none is given, else the given one; anything else is a one-line error naming --optimize."""
    from tinfit.fitting.fit import DEFAULT_OPTIMIZE, optimize_level

    if level is None:
        return DEFAULT_OPTIMIZE
    try:
        return optimize_level(level)
    except TinfitError as exc:
        raise TinfitError(f"--{exc}") from None


def tile_tasks(input_path: str, outdir: str, tol: float, size: int, fmt: str, **opts) -> tuple[list[dict], dict]:
    """The tasks of a tiled run, and the run's options as the manifest records them. Float32
    formats get one local origin for all tiles: the whole raster's middle sample, at height 0."""
    from tinfit.io.mesh.origin import grid_origin
    from tinfit.io.transform import world_transform

    opts = _common_options(fmt, opts)
    head = probe(input_path, channel=opts.get("channel"), nodata=opts.get("nodata"))
    h, w = head.shape_full
    tiles = plan(h, w, size)
    from tinfit.fitting.border import BORDER_BAND

    # Recorded so that a run made with the 1-D border rule (before the band) is not resumed
    # into this one: its tiles' borders would not meet these.
    options = {"input": os.path.abspath(input_path), "tol": tol, "tile_size": size, "format": fmt, "border_band": BORDER_BAND, **opts}
    if _float32(fmt):
        opts = {**opts, "local_origin": list(grid_origin(world_transform(head.transform, h), (0, h - 1), (0, w - 1)))}
    tasks = []
    for t in tiles:
        tasks.append(
            {
                "input": os.path.abspath(input_path),
                "outdir": os.path.abspath(outdir),
                "file": tile_name(t, fmt),
                "row": t.row,
                "col": t.col,
                "window": [t.r0, t.r1, t.c0, t.c1],
                "halo": [min(BORDER_BAND, t.r0), min(BORDER_BAND, h - 1 - t.r1), min(BORDER_BAND, t.c0), min(BORDER_BAND, w - 1 - t.c1)],
                "tol": tol,
                **opts,
            }
        )
    _spare_inputs(tasks, [input_path])
    return tasks, options


def batch_tasks(inputs: list[str], outdir: str, tol: float, fmt: str, **opts) -> tuple[list[dict], dict]:
    """One task per file, each fitted whole and seam-compatibly. Files that share a border row
    or column (like overlapping SRTM blocks) meet exactly: georeferenced files on one sample
    grid (``tinfit.io.transform.common_grid``) get their coordinates from that grid's global sample
    index, so a shared sample has the same coordinates in both, bit for bit."""
    opts = _common_options(fmt, opts)
    names = [os.path.splitext(os.path.basename(p))[0] + "." + fmt for p in inputs]
    if len(set(names)) != len(names):
        raise TinfitError("batch: two inputs have the same file name; outputs would collide")
    for p in inputs:
        if not os.path.isfile(p):
            raise TinfitError(f"{p}: no such file")
    options = {"inputs": [os.path.abspath(p) for p in inputs], "tol": tol, "format": fmt, **opts}
    own, placed, shapes = _shared_grid(inputs, opts)
    origins = _grid_origins(placed, shapes) if _float32(fmt) else [None] * len(inputs)
    tasks = [
        {"input": os.path.abspath(p), "outdir": os.path.abspath(outdir), "file": n, "window": None, "tol": tol, **opts}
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
    from tinfit.io.mesh.origin import FLOAT32_SUFFIXES

    return "." + fmt in FLOAT32_SUFFIXES


def _shared_grid(inputs: list[str], opts: dict) -> tuple[list, list, list]:
    """Each input's own transform (None without a georeference); its transform on the grid it
    shares with other inputs (its own where it shares none); and its (H, W). An input that
    cannot be read stops the run before it starts."""
    from tinfit.io.transform import common_grid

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

    from tinfit.io.mesh.origin import grid_origin

    grids: dict = {}
    for i, tf in enumerate(placed):
        if tf is not None:
            grids.setdefault(replace(tf, row0=0, col0=0), []).append(i)
    out = [None] * len(placed)
    for anchor, members in grids.items():
        if len(members) < 2:
            continue
        rows = (min(placed[i].row0 for i in members), max(placed[i].row0 + shapes[i][0] - 1 for i in members))
        cols = (min(placed[i].col0 for i in members), max(placed[i].col0 + shapes[i][1] - 1 for i in members))
        for i in members:
            out[i] = grid_origin(anchor, rows, cols)
    return out


def _spare_inputs(tasks: list[dict], inputs: list[str]) -> None:
    """No output (a mesh, or an OBJ's .mtl and .png) may land on an input file."""
    from tinfit.display.outputs import Display, check_not_inputs, sidecar_paths

    for t in tasks:
        out = os.path.join(t["outdir"], t["file"])
        check_not_inputs([out, *sidecar_paths(out, Display(texture=t.get("texture")))], inputs)
