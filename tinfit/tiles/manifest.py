"""``OUTDIR/manifest.json``: every task's entry (file, position, counts, achieved max error, size
and SHA-256 of the file and its sidecars) and the run's options. A re-run with the same options
takes the entries whose files are intact as done; the manifest is kept current (atomically)
after every finished task, so a killed run resumes where it stopped."""

from __future__ import annotations

import hashlib
import json
import time
import os

from tinfit.fitting.fit import DEFAULT_OPTIMIZE, optimize_level
from tinfit.io.atomic import atomic_write

MANIFEST = "manifest.json"

ENTRY_KEYS = ("file", "row", "col", "window", "local_origin")  # what a manifest entry copies from its task

# A task or manifest without an ``optimize`` key is greedy only: what every run did before the
# optimizer, so that their manifests still resume. Any other level is recorded (and compared).
UNOPTIMIZED = "none"


def sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def task_entry(task: dict, keys=ENTRY_KEYS) -> dict:
    """The start of a task's manifest entry: what it copies from the task (``keys``), a tile's
    ``Window`` as the manifest has always recorded it, [first row, last row, first column, last
    column] (``Window.first_last``); a batch file's window is null (the whole file)."""
    entry = {k: task[k] for k in keys if k in task}
    if entry.get("window") is not None:
        entry["window"] = entry["window"].first_last()
    return entry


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


class ManifestWriter:
    """Keeps ``OUTDIR/manifest.json`` current as a run goes. A run whose options differ from
    the manifest's on disk (or that finds none) writes it only once one of its tasks has
    succeeded: a run that fails outright leaves an earlier run's manifest as it was.

    The whole file is rewritten (atomically), so a write costs the manifest's size: with
    thousands of tiles, once after every tile would cost more than the tiles. It is written
    after a task only when the last write is older than ``MIN_INTERVAL`` seconds and than
    ``COST_FACTOR`` times its own duration (writes then take at most about 1/COST_FACTOR of
    the run), and always at the end. A killed run loses at most that much of its record: the
    next run redoes those tiles, byte for byte the same."""

    MIN_INTERVAL = 1.0
    COST_FACTOR = 20.0

    def __init__(self, outdir: str, options: dict, previous: dict | None, clock=time.monotonic):
        self.outdir, self.options, self.clock = outdir, options, clock
        self.armed = bool(previous) and previous.get("options") == options
        self.last_write, self.last_cost = None, 0.0
        self.writes = 0

    def write(self, entries: list[dict], final: bool = False) -> None:
        if not self.armed:
            if not any(e.get("status") == "ok" for e in entries):
                return
            self.armed = True
        now = self.clock()
        if not final and self.last_write is not None:
            if now - self.last_write < max(self.MIN_INTERVAL, self.COST_FACTOR * self.last_cost):
                return
        write_manifest(self.outdir, self.options, entries)
        self.last_write = self.clock()
        self.last_cost = self.last_write - now
        self.writes += 1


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


def optimize_option(level) -> str:
    """The optimizer level of a run: the fit's default (``tinfit.fitting.fit.DEFAULT_OPTIMIZE``)
    when none is given, else the given one, checked (a one-line error naming ``optimize``)."""
    return DEFAULT_OPTIMIZE if level is None else optimize_level(level)
