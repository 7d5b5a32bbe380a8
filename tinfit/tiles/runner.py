"""Running tasks into an output directory: the directory held for the run (created, locked,
swept of what killed runs left), and the resumable loop that maps the tasks not yet done over
an executor and keeps the manifest current after each. Tiles, batches and Cesium pyramids all
run on it."""

from __future__ import annotations

import contextlib
import os

from tinfit.errors import TinfitError
from tinfit.io.atomic import locked_folder, sweep
from tinfit.tiles.manifest import ManifestWriter, completed, load_manifest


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


def prepare_outdir(outdir: str) -> None:
    try:
        os.makedirs(outdir, exist_ok=True)
    except OSError as exc:
        raise TinfitError(f"{outdir}: cannot create output directory ({exc.strerror})") from None
    if not os.access(outdir, os.W_OK | os.X_OK):
        raise TinfitError(f"{outdir}: output directory is not writable")


def run_tasks(tasks: list[dict], options: dict, outdir: str, executor, work, progress=None) -> list[dict]:
    """Runs ``work`` on the tasks not already complete in the manifest; keeps the manifest
    current after every finished task, so a killed run resumes where it stopped. ``work``
    writes the task's file and returns its manifest entry (``tinfit.tiles.work.fit_to_file``,
    or a pyramid's tile writer). ``progress(done, total)``, if given, hears of each."""
    previous = load_manifest(outdir)
    done = completed(outdir, options, tasks, previous)
    manifest = ManifestWriter(outdir, options, previous)
    todo = [t for t in tasks if t["file"] not in done]
    entries = dict(done)
    if progress:
        progress(len(done), len(tasks))
    try:
        for entry in executor.map_unordered(work, todo):
            entries[entry["file"]] = entry
            manifest.write(list(entries.values()))
            if progress:
                progress(len(entries), len(tasks))
    finally:
        # (Also when a worker or Ctrl-C ends the run: what finished stays recorded.)
        manifest.write(list(entries.values()), final=True)
    return sorted(entries.values(), key=lambda e: (e.get("row", 0), e.get("col", 0), e["file"]))
