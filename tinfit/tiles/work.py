"""What one tile or batch task does, in a worker process (local pool or Dask): read its window of
the file (with the halo the border rule reads), fit it seam-compatibly, give it its display
outputs and write it. Everything a task needs is in its dict: paths and windows, never arrays."""

from __future__ import annotations

import dataclasses
import os

from tinfit.display.outputs import Display, dress, heights_with_halo, make_texture
from tinfit.errors import TinfitError
from tinfit.fitting.fit import fit
from tinfit.io.mesh import export
from tinfit.io.mesh.origin import check_storable
from tinfit.io.raster import read
from tinfit.io.transform import Transform
from tinfit.io.window import Window
from tinfit.tiles.manifest import UNOPTIMIZED, finished_entry, task_entry


def fit_window(task: dict) -> tuple:
    """Reads a task's window and fits it seam-compatibly: (raster, tin, window, full shape),
    the ``Window`` of the fitted samples in the full raster (a batch file: all of it). World
    coordinates come from the global sample index (``Transform``): the task's ``transform`` (a
    batch file placed on the grid it shares with the others), else the file's georeference or
    DESIGN §2's default for the whole raster, shifted to the window."""
    win: Window | None = task.get("window")
    # A tile reads a halo around its window too: the border rule's band (both neighbours read
    # the same samples around their shared border, so their border vertices agree).
    halo = tuple(task.get("halo") or (0, 0, 0, 0))
    read_window = None if win is None else win.grow(*halo)
    raster = read(task["input"], window=read_window, channel=task.get("channel"), nodata=task.get("nodata"))
    full = tuple(raster.shape_full or raster.shape)
    tf = Transform(**task["transform"]) if task.get("transform") else None
    # One thread per task unless asked: the parallelism is across tasks (threads never change a TIN).
    tin = fit(
        raster, tol=task["tol"], z_scale=task.get("z_scale", 1.0), transform=tf, fixed_border=True, threads=task.get("threads", 1),
        features=task.get("features", "none"), optimize=task.get("optimize", UNOPTIMIZED), **({"halo": halo} if any(halo) else {}),
        max_vertices=task.get("max_vertices"), max_triangles=task.get("max_triangles"), strict=bool(task.get("strict", False)),
        pixel_size=task.get("pixel_size"), origin=task.get("origin"),
    )
    if win is not None and read_window != win:
        raster = dataclasses.replace(raster, z=raster.z[win.relative_to(read_window).slices], offset=win.offset)
    return raster, tin, raster.window, full


def write_display(task: dict, tin, window: Window, full_shape, *, normals=None, elevation_range=None) -> tuple[list[str], dict]:
    """Gives the TIN what the task's display options ask for and writes it (with its texture
    and sidecars); returns the paths written, the mesh first, and what the manifest entry must
    note (a hillshade whose halo had to be replicated, to be redone on resume)."""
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
    tin = dress(tin, display, full_shape=full_shape, offset=window.offset, span=span, normals=normals)
    check_storable(tin.vertices, task["file"], task.get("local_origin"))
    return export(tin, os.path.join(task["outdir"], task["file"]), texture=texture, local_origin=task.get("local_origin")), notes


def fit_to_file(task: dict) -> dict:
    """One task: read a window, fit it seam-compatibly, write the mesh, return its manifest entry.

    Runs in a worker process (local pool or Dask): everything it needs is in ``task``. A user
    error (a corrupt block, say) comes back as an entry with ``status: "failed"``.
    """
    entry = task_entry(task)
    try:
        raster, tin, window, full = fit_window(task)
        paths, notes = write_display(task, tin, window, full)
        finished_entry(entry, tin, paths).update(notes)
    except TinfitError as exc:
        entry.update(status="failed", error=str(exc))
    return entry
