"""Tiles that need their neighbours: seam-exact vertex normals and one elevation colour range.

A vertex on a shared border has faces in every tile that holds it; each tile alone would
normalise only its own side, and adjacent tiles would light the seam differently. So such a
run has two phases, both plain tasks on the same executor:

1. fit every tile and keep its compact TIN in ``OUTDIR/.fitted/FILE.npz`` (written atomically,
   deterministic bytes) with the partial normal sums of its own faces at its border vertices,
   each keyed exactly: by its (row, column) in the full raster for tiles, by its world (X, Y)
   for batch files (whose shared borders have identical coordinates);
2. write each tile: its border vertices' sums are the sums of the partial sums of every tile
   holding them (itself and its up to eight neighbours), added in file-name order — so both
   sides of a seam write the bit-identical normal, the normal of the merged mesh.

The manifest entry of each tile records what it was written with (``context``: the neighbours
whose faces it includes, the elevation range); a resumed run rewrites exactly the tiles whose
context changed (a neighbour that failed before and now succeeds, say) besides the missing ones.
The work directory is removed once every tile is done.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import zipfile

import numpy as np

from tinfit.errors import TinfitError
from tinfit.fitting.tin import Report, Tin
from tinfit.io.atomic import atomic_write
from tinfit.io.nodata import valid_range
from tinfit.io.transform import Transform
from tinfit.io.window import Window
from tinfit.normals import normalize, shared_sums, vertex_normal_sums
from tinfit.tiles.manifest import ManifestWriter, completed, finished_entry, load_manifest, task_entry
from tinfit.tiles.work import fit_window, write_display

WORK_DIR = ".fitted"


def fingerprint(options: dict) -> str:
    """Identifies the run options a fitted TIN belongs to (a stale one is refitted)."""
    return hashlib.sha256(json.dumps(options, sort_keys=True).encode()).hexdigest()


def work_path(outdir: str, file: str) -> str:
    return os.path.join(outdir, WORK_DIR, file + ".npz")


def _save(path: str, arrays: dict) -> None:
    """An .npz numpy reads, with fixed zip timestamps so that the bytes are deterministic."""
    with atomic_write(path, "wb") as f, zipfile.ZipFile(f, "w", compression=zipfile.ZIP_STORED) as z:
        for name, a in arrays.items():
            buf = io.BytesIO()
            np.save(buf, np.asarray(a), allow_pickle=False)
            z.writestr(zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0)), buf.getvalue())


def _load(outdir: str, file: str, fp: str, names=None) -> dict | None:
    """The arrays of a fitted tile, or None if absent, damaged or from other options."""
    try:
        with np.load(work_path(outdir, file), allow_pickle=False) as z:
            if str(z["fingerprint"]) != fp:
                return None
            return {k: z[k] for k in (names or z.files)}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile):
        return None


def border_keys(tin, window: Window, by_world: bool):
    """Indices of the TIN's vertices on its window's border, and their exact keys: their world
    (X, Y), or their (row, column) in the full raster."""
    h, w = window.shape
    col, row = tin.grid[:, 0].astype(np.int64), tin.grid[:, 1].astype(np.int64)
    idx = np.flatnonzero((col == 0) | (col == w - 1) | (row == 0) | (row == h - 1))
    if by_world:
        keys = tin.vertices[idx, :2]
    else:
        keys = np.column_stack([row[idx] + window.row0, col[idx] + window.col0]).astype(np.float64)
    return idx, np.ascontiguousarray(keys)


def fit_to_work(task: dict) -> dict:
    """Phase 1: fit a tile and keep it, with its border partial sums, in the work directory."""
    summary = task_entry(task, ("file", "row", "col", "window"))
    try:
        raster, tin, window, full = fit_window(task)
        idx, keys = border_keys(tin, window, by_world=task.get("window") is None)
        sums = vertex_normal_sums(tin.vertices, tin.triangles)[idx]
        tf = tin.transform
        h, w = raster.shape
        extent = [float(tf.x(0)), float(tf.y(h - 1)), float(tf.x(w - 1)), float(tf.y(0))]  # the corner vertices' own
        z_range = valid_range(raster.z, raster.nodata)
        summary.update(status="ok", extent=extent, z_range=list(z_range))
        _save(
            work_path(task["outdir"], task["file"]),
            {
                "fingerprint": np.array(task["fingerprint"]),
                "vertices": tin.vertices,
                "triangles": tin.triangles,
                "grid": tin.grid,
                "report": np.array(json.dumps(tin.report.as_dict(), sort_keys=True)),
                "transform": np.array([tf.x0, tf.y0, tf.dx, tf.dy]),
                "transform_offset": np.array([tf.row0, tf.col0]),
                "z_scale": np.array(tin.z_scale),
                "shape": np.array(raster.shape),
                "full_shape": np.array(full),
                "seam_index": idx,
                "seam_keys": keys,
                "seam_sums": sums,
                "summary": np.array(json.dumps(summary, sort_keys=True)),
            },
        )
    except TinfitError as exc:
        summary.update(status="failed", error=str(exc))
    return summary


def _tin(a: dict):

    return Tin(
        vertices=a["vertices"],
        triangles=a["triangles"],
        report=Report(**json.loads(str(a["report"]))),
        grid=a["grid"],
        transform=Transform(*a["transform"].tolist(), *(int(v) for v in a.get("transform_offset", (0, 0)))),
        z_scale=float(a["z_scale"]),
        shape=tuple(int(v) for v in a["shape"]),
    )


def write_from_work(task: dict) -> dict:
    """Phase 2: write a fitted tile, its border normals summed over the neighbours' faces."""
    entry = task_entry(task)
    fp, outdir = task["fingerprint"], task["outdir"]
    try:
        own = _load(outdir, task["file"], fp)
        if own is None:
            raise TinfitError(f"{task['file']}: its fitted TIN is missing from {WORK_DIR}/ (rerun to refit it)")
        tin = _tin(own)
        context, normals = {}, None
        if task.get("normals"):
            sums = vertex_normal_sums(tin.vertices, tin.triangles)
            parts, used = [], []
            for name in sorted([task["file"], *task["neighbours"]]):
                part = own if name == task["file"] else _load(outdir, name, fp, ("seam_keys", "seam_sums"))
                if part is not None:
                    parts.append((part["seam_keys"], part["seam_sums"]))
                    used += [name] if name != task["file"] else []
            sums[own["seam_index"]] = shared_sums(own["seam_keys"], parts)
            normals = normalize(sums)
            context["normals_from"] = used
        if task.get("texture") == "elevation":
            context["elevation_range"] = list(task["elevation_range"])
        full = tuple(int(v) for v in own["full_shape"])
        window = task["window"] or Window.whole(full)  # a tile's, or a batch file's (all of it)
        paths, notes = write_display(task, tin, window, full, normals=normals, elevation_range=task.get("elevation_range"))
        finished_entry(entry, tin, paths)
        entry.update(context=context, extent=task["extent"], z_range=task["z_range"], **notes)
    except TinfitError as exc:
        entry.update(status="failed", error=str(exc))
    return entry


def _touch(a, b) -> bool:
    """Closed rectangles [xmin, ymin, xmax, ymax] that meet along an edge or at a corner
    without overlapping (files of one mosaic; two unrelated rasters at the same place overlap)."""
    ix = min(a[2], b[2]) - max(a[0], b[0])
    iy = min(a[3], b[3]) - max(a[1], b[1])
    return ix >= 0 and iy >= 0 and (ix == 0 or iy == 0)


def neighbours(tasks: list[dict], info: dict, ok: set) -> dict:
    """For each ok file, the ok files that may share border vertices with it, sorted: the
    eight around a tile, the batch files whose extents touch its own."""
    files = sorted(ok)
    out = {f: [] for f in files}
    by_file = {t["file"]: t for t in tasks}
    if all("row" in by_file[f] for f in files):
        at = {(by_file[f]["row"], by_file[f]["col"]): f for f in files}
        for f in files:
            r, c = by_file[f]["row"], by_file[f]["col"]
            out[f] = sorted(at[(r + i, c + j)] for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0) and (r + i, c + j) in at)
        return out
    for i, f in enumerate(files):
        for g in files[i + 1 :]:
            if _touch(info[f]["extent"], info[g]["extent"]):
                out[f].append(g)
                out[g].append(f)
    return {f: sorted(v) for f, v in out.items()}


def run_seamed(tasks: list[dict], options: dict, outdir: str, executor, progress=None) -> list[dict]:
    """Fits what is missing, then writes every tile that is missing or whose context changed,
    keeping the manifest current as ``tinfit.tiles.runner.run_tasks`` does."""
    previous = load_manifest(outdir)
    done = completed(outdir, options, tasks, previous)
    save = ManifestWriter(outdir, options, previous).write
    fp = fingerprint(options)
    by_file = {t["file"]: t for t in tasks}
    entries = dict(done)
    save(list(entries.values()), final=True)  # the work directory belongs to these options
    info = {f: {"extent": e.get("extent"), "z_range": e.get("z_range")} for f, e in done.items()}
    failed: dict[str, dict] = {}

    def ensure(files) -> None:
        """Fits the files that have no usable TIN in the work directory (those that have one,
        from a run that stopped before writing them, say, are taken as they are)."""
        todo = []
        for f in sorted(files):
            kept = _load(outdir, f, fp, ("summary",))
            if kept is None:
                todo.append(dict(by_file[f], fingerprint=fp))
            else:
                info[f] = json.loads(str(kept["summary"]))
        for k, s in enumerate(executor.map_unordered(fit_to_work, todo), 1):
            if s["status"] == "ok":
                info[s["file"]] = s
            else:
                failed[s["file"]] = s
            if progress:
                progress(k, len(todo), "fitting")

    os.makedirs(os.path.join(outdir, WORK_DIR), exist_ok=True)
    missing = [f for f in by_file if f not in done]
    ensure(missing)
    ok = set(info) - set(failed)
    near = neighbours(tasks, info, ok)
    elevation = None
    if options.get("texture") == "elevation" and ok:
        elevation = [min(info[f]["z_range"][0] for f in ok), max(info[f]["z_range"][1] for f in ok)]

    def context(f: str) -> dict:
        c = {}
        if options.get("normals"):
            c["normals_from"] = near[f]
        if elevation is not None:
            c["elevation_range"] = elevation
        return c

    stale = [f for f in sorted(done) if f in ok and done[f].get("context") != context(f)]
    rewrite = sorted({f for f in missing if f in ok} | set(stale))
    needed = set(rewrite)
    if options.get("normals"):
        needed |= {n for f in rewrite for n in near[f]}
    ensure(needed)
    for f, s in failed.items():
        if f not in done:
            entries[f] = {k: v for k, v in s.items() if k not in ("extent", "z_range")}
    save(list(entries.values()), final=True)
    jobs = [
        dict(by_file[f], fingerprint=fp, neighbours=near[f], elevation_range=elevation, extent=info[f]["extent"], z_range=info[f]["z_range"])
        for f in rewrite
        if f not in failed
    ]
    try:
        for k, entry in enumerate(executor.map_unordered(write_from_work, jobs), 1):
            entries[entry["file"]] = entry
            save(list(entries.values()))
            if progress:
                progress(k, len(jobs), "writing")
    finally:
        save(list(entries.values()), final=True)
    if all(entries.get(f, {}).get("status") == "ok" for f in by_file):
        shutil.rmtree(os.path.join(outdir, WORK_DIR), ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            os.rmdir(os.path.join(outdir, WORK_DIR))  # if empty: every fit failed
    return sorted(entries.values(), key=lambda e: (e.get("row", 0), e.get("col", 0), e["file"]))
