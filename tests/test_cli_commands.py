"""The command line as people use it: ``tinfit fit`` and the default command, global flags
anywhere on the line, every command's help with examples, one name per knob (its flag, its TOML
key and its ``fit()`` keyword give the same bytes), presets shipped with the package, the JSON
report's keys, and the progress line under a pseudo-terminal, whose figures never decrease."""

import json
import os
import pty
import re
import select
import subprocess
import sys
import time

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from inprocess import cli
from tinfit.cli.main import COMMANDS

ROOT = os.path.join(os.path.dirname(__file__), "..")
TOL = 8.0


def run(*args):
    """The command line in a subprocess (for what only a fresh process shows: tracebacks)."""
    return subprocess.run([sys.executable, "-m", "tinfit.cli", *map(str, args)], capture_output=True, text=True)


@pytest.fixture(scope="module")
def dem(tmp_path_factory):
    """A 65² fBm with a corner of -9999 sentinels (nodata only when asked)."""
    z = hf.fbm(65, seed=5)
    z[:4, :4] = -9999.0
    p = tmp_path_factory.mktemp("dem") / "dem.npy"
    np.save(p, z)
    return p


# --- help ------------------------------------------------------------------------------------


def test_help_lists_every_command_with_a_one_line_summary():
    r = cli("--help")
    assert r.returncode == 0
    for name in COMMANDS:
        assert re.search(rf"^    {name}\s+\w", r.stdout, re.MULTILINE), (name, r.stdout)
    assert "examples:" in r.stdout and "$ tinfit fit" in r.stdout
    assert "global flags" in r.stdout


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_command_help_has_examples_defaults_and_the_global_flags(command):
    r = cli(command, "--help")
    assert r.returncode == 0, r.stderr
    assert "examples:" in r.stdout and f"$ tinfit {command} " in r.stdout, r.stdout
    assert "global flags" in r.stdout and "--verbose" in r.stdout and "--debug" in r.stdout
    if command != "stats":  # (its one option, --json, has no default to show)
        assert "(default: " in r.stdout


def test_defaults_are_shown_where_they_apply():
    r = cli("fit", "--help")
    text = " ".join(r.stdout.split())
    assert "(default: remove)" in text and "(default: none)" in text and "(default: 1)" in text
    assert "--tol T maximum vertical error, in the heights' units (required)" in text
    assert "flightsim-glb" in text  # the presets shipped with the package are named


# --- commands and global flags ---------------------------------------------------------------


def test_tinfit_fit_is_the_explicit_form_of_the_default_command(dem, tmp_path):
    a, b = tmp_path / "a.obj", tmp_path / "b.obj"
    assert cli("fit", dem, "--tol", TOL, "-o", a).returncode == 0
    assert cli(dem, "--tol", TOL, "-o", b).returncode == 0
    assert a.read_bytes() == b.read_bytes()
    assert cli("--tol", TOL, dem, "-o", b).returncode == 0  # options first, as before
    assert a.read_bytes() == b.read_bytes()


def test_global_flags_anywhere(dem, tmp_path):
    mesh = tmp_path / "m.obj"
    assert cli("fit", dem, "--tol", TOL, "-o", mesh).returncode == 0
    for argv in (("--debug", "stats", mesh), ("stats", mesh, "--debug"), ("stats", "--debug", mesh), ("-q", "stats", mesh)):
        r = cli(*argv)
        assert r.returncode == 0 and "vertices" in r.stdout, (argv, r.stderr)  # not parsed as a fit
    # -q anywhere silences the summary; -v anywhere says what each phase did.
    for argv in (("fit", dem, "--tol", TOL, "-o", mesh, "-q"), ("-q", dem, "--tol", TOL, "-o", mesh), ("fit", "--quiet", dem, "--tol", TOL, "-o", mesh)):
        r = cli(*argv)
        assert r.returncode == 0 and r.stderr == "", (argv, r.stderr)
    r = cli("fit", dem, "--tol", TOL, "-o", mesh, "-v")
    assert r.returncode == 0 and re.search(r"^tinfit: read .*65×65", r.stderr, re.MULTILINE), r.stderr
    assert re.search(r"^tinfit: fit: greedy [\d.]+ s, optimize", r.stderr, re.MULTILINE), r.stderr
    r = cli("tiles", dem, "--tol", TOL, "--tile-size", 32, "-o", tmp_path / "tiles", "--workers", 1, "--quiet")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    r = cli("stats", mesh, "--version")
    assert r.returncode == 0 and r.stdout.startswith("tinfit ") and "build" in r.stdout
    # --debug after the command shows the traceback; without it, one line.
    r = run("fit", tmp_path / "missing.npy", "--tol", 1, "-o", tmp_path / "x.obj", "--debug")
    assert r.returncode != 0 and "Traceback" in r.stderr
    r = run("fit", tmp_path / "missing.npy", "--tol", 1, "-o", tmp_path / "x.obj")
    assert r.returncode == 2 and r.stderr.count("\n") == 1


def test_the_wall_time_is_printed_at_the_end(dem, tmp_path):
    r = cli("fit", dem, "--tol", TOL, "-o", tmp_path / "m.obj")
    assert re.search(r"fit [\d.]+ s, [\d.]+ s in all$", r.stderr.strip()), r.stderr
    r = cli("tiles", dem, "--tol", TOL, "--tile-size", 32, "-o", tmp_path / "t", "--workers", 1)
    assert re.search(r"[\d.]+ s in all$", r.stderr.strip()), r.stderr


# --- one name per knob: flag, TOML and API give the same bytes -------------------------------


def _write_exr(path, planes):
    import OpenImageIO as oiio

    h, w = planes[0].shape
    spec = oiio.ImageSpec(w, h, len(planes), "float")
    spec.channelnames = tuple("RGB"[: len(planes)])
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec)
    assert out.write_image(np.ascontiguousarray(np.stack(planes, axis=-1), dtype=np.float32))
    out.close()


# (knob, flags, TOML line, read() keywords, fit() keywords, what the Tin is given after)
KNOB_CASES = [
    ("tol", ["--tol", 5], "tol = 5.0", {}, {"tol": 5.0}, None),
    ("max_vertices", ["--max-vertices", 300], "max_vertices = 300", {}, {"max_vertices": 300}, None),
    ("max_triangles", ["--max-triangles", 500], "max-triangles = 500", {}, {"max_triangles": 500}, None),
    ("nodata", ["--nodata", -9999], "nodata = -9999", {"nodata": -9999.0}, {}, None),
    ("channel", ["--channel", "G"], 'channel = "G"', {"channel": "G"}, {}, None),
    ("z_scale", ["--z-scale", 0.5], "z_scale = 0.5", {}, {"z_scale": 0.5}, None),
    ("pixel_size", ["--pixel-size", 2, 3], "pixel_size = [2.0, 3.0]", {}, {"pixel_size": (2.0, 3.0)}, None),
    ("origin", ["--origin", 1000, 2000], "origin = [1000.0, 2000.0]", {}, {"origin": (1000.0, 2000.0)}, None),
    ("features", ["--features", "extrema"], 'features = "extrema"', {}, {"features": "extrema"}, None),
    ("optimize", ["--optimize", "relocate"], 'optimize = "relocate"', {}, {"optimize": "relocate"}, None),
    ("fixed_border", ["--fixed-border"], "fixed_border = true", {}, {"fixed_border": True}, None),
    ("lock_border", ["--lock-border"], "lock_border = true", {}, {"fixed_border": True}, None),  # the core's word, an alias
    ("threads", ["--threads", 1], "threads = 1", {}, {"threads": 1}, None),
    ("strict", ["--strict"], "strict = true", {}, {"strict": True}, None),
    ("normals", ["--normals"], "normals = true", {}, {}, "normals"),
    ("uv", ["--uv"], "uv = true", {}, {}, "uv"),
]


@pytest.mark.parametrize("knob, flags, toml, read_kw, fit_kw, dress", KNOB_CASES, ids=[c[0] for c in KNOB_CASES])
def test_every_knob_by_flag_toml_and_api_gives_the_same_tin(dem, tmp_path, knob, flags, toml, read_kw, fit_kw, dress):
    src = dem
    if knob == "channel":
        src = tmp_path / "rgb.exr"
        z = np.load(dem)
        _write_exr(src, [np.zeros_like(z), z, z * 0.5])
    base = [] if knob == "tol" else ["--tol", TOL]
    by_flag, by_toml, by_api = tmp_path / "flag.obj", tmp_path / "toml.obj", tmp_path / "api.obj"
    r = cli("fit", src, *base, *flags, "-o", by_flag)
    assert r.returncode == 0, r.stderr
    cfg = tmp_path / "knob.toml"
    cfg.write_text(toml + "\n")
    r = cli("fit", src, *base, "--config", cfg, "-o", by_toml)
    assert r.returncode == 0, r.stderr
    tin = tinfit.fit(tinfit.read(src, **read_kw), **{"tol": TOL, **fit_kw})
    if dress == "normals":
        tin = tin.with_normals()
    elif dress == "uv":
        tin = tin.with_uv()
    tin.write(by_api)
    assert by_flag.read_bytes() == by_toml.read_bytes() == by_api.read_bytes()
    plain = tmp_path / "plain.obj"
    if knob not in ("threads", "strict"):  # (these two never change a TIN; every other knob does)
        assert cli("fit", src, "--tol", TOL, "-o", plain).returncode == 0
        assert plain.read_bytes() != by_flag.read_bytes(), f"{knob} changed nothing: the case tests nothing"


TILE_CASES = [
    ("max_vertices", ["--max-vertices", 200], "max_vertices = 200"),
    ("max_triangles", ["--max-triangles", 300], "max_triangles = 300"),
    ("pixel_size", ["--pixel-size", 2.5], "pixel_size = 2.5"),
    ("origin", ["--origin", 500000, 4100000], "origin = [500000, 4100000]"),
    ("strict", ["--strict"], "strict = true"),
    ("workers", ["--workers", 2], "workers = 2"),
    ("threads", ["--threads", 2], "threads = 2"),
    ("fixed_border", ["--fixed-border"], "fixed_border = true"),
]


@pytest.mark.parametrize("knob, flags, toml", TILE_CASES, ids=[c[0] for c in TILE_CASES])
def test_tiles_take_the_fit_knobs_by_flag_and_toml(dem, tmp_path, knob, flags, toml):
    args = ("--tol", TOL, "--tile-size", 32)
    a, b = tmp_path / "flag", tmp_path / "toml"
    r = cli("tiles", dem, *args, *flags, "-o", a, *([] if knob == "workers" else ["--workers", 1]))
    assert r.returncode == 0, r.stderr
    cfg = tmp_path / "t.toml"
    cfg.write_text(toml + "\n")
    r = cli("tiles", dem, *args, "--config", cfg, "-o", b, *([] if knob == "workers" else ["--workers", 1]))
    assert r.returncode == 0, r.stderr
    names = sorted(n for n in os.listdir(a) if n.endswith(".obj"))
    assert len(names) == 4 and names == sorted(n for n in os.listdir(b) if n.endswith(".obj"))
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), n
    entries = json.loads((a / "manifest.json").read_text())["tiles"]
    if knob in ("max_vertices", "max_triangles"):
        # The budget binds each tile (beyond its border vertices, which the seam rule fixes).
        assert cli("tiles", dem, *args, "-o", tmp_path / "plain", "--workers", 1).returncode == 0
        plain = json.loads((tmp_path / "plain" / "manifest.json").read_text())["tiles"]
        assert sum(e["vertices"] for e in entries) < sum(e["vertices"] for e in plain)
    if knob in ("pixel_size", "origin"):
        # Each tile sits where the whole raster's fit with the same flag puts its samples.
        whole = tinfit.fit(np.load(dem), tol=TOL, **({"pixel_size": 2.5} if knob == "pixel_size" else {"origin": (500000, 4100000)}))
        dx, x0, y0 = whole.transform.dx, whole.transform.x0, whole.transform.y0
        for n in names:
            v = np.array([[float(t) for t in line.split()[1:3]] for line in open(a / n) if line.startswith("v ")])
            cols, rows = (v[:, 0] - x0) / dx, (y0 - v[:, 1]) / dx
            assert np.array_equal(cols, np.round(cols)) and np.array_equal(rows, np.round(rows)), n
            assert cols.min() >= 0 and cols.max() <= 64 and rows.min() >= 0 and rows.max() <= 64


def test_threads_and_fixed_border_change_no_tile_and_are_not_recorded(dem, tmp_path):
    """Tiles and batch files are always seam-compatible and one thread each by default: --threads
    (the TIN is the same for any number) and --fixed-border (always on) are accepted by flag,
    TOML and the library and change no byte, manifest included (a resumed run keeps its tiles);
    fixed_border = false is refused in one line."""
    from tinfit.tiles.executors import LocalExecutor
    from tinfit.tiles.tasks import batch_tasks, run_tiles, tile_tasks

    def files(d):
        return {n: (d / n).read_bytes() for n in sorted(os.listdir(d))}

    tiles, batch = ("tiles", dem, "--tol", TOL, "--tile-size", 32, "--workers", 1), ("batch", dem, "--tol", TOL, "--workers", 1)
    for name, args in (("tiles", tiles), ("batch", batch)):
        assert cli(*args, "-o", tmp_path / f"{name}-plain").returncode == 0
        plain = files(tmp_path / f"{name}-plain")
        for extra in (["--threads", 2], ["--fixed-border"], ["--lock-border", "--threads", 3]):
            out = tmp_path / f"{name}-{extra[0][2:]}-{len(extra)}"
            r = cli(*args, *extra, "-o", out)
            assert r.returncode == 0, r.stderr
            assert files(out) == plain, (name, extra)
        cfg = tmp_path / f"{name}.toml"
        cfg.write_text("threads = 2\nfixed_border = true\n")
        r = cli(*args, "--config", cfg, "-o", tmp_path / f"{name}-toml")
        assert r.returncode == 0, r.stderr
        assert files(tmp_path / f"{name}-toml") == plain
        cfg.write_text("fixed_border = false\n")
        r = cli(*args, "--config", cfg, "-o", tmp_path / f"{name}-off")
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "--fixed-border: tiles and batch files are always fitted seam-compatibly" in r.stderr
    for name, make in (("tiles", lambda out, **kw: tile_tasks(str(dem), out, TOL, 32, "obj", **kw)), ("batch", lambda out, **kw: batch_tasks([str(dem)], out, TOL, "obj", **kw))):
        out = tmp_path / f"{name}-api"
        out.mkdir()
        tasks, options = make(str(out), threads=2, fixed_border=True)
        assert all(t["threads"] == 2 for t in tasks) and "threads" not in options and "fixed_border" not in options
        assert all(e["status"] == "ok" for e in run_tiles(tasks, options, str(out), LocalExecutor(1)))
        assert files(out) == files(tmp_path / f"{name}-plain")
        with pytest.raises(tinfit.TinfitError, match="^fixed_border: tiles and batch files are always"):
            make(str(out), fixed_border=False)
        with pytest.raises(tinfit.TinfitError, match="^threads: expected a positive integer"):
            make(str(out), threads=0)


def test_a_batch_job_file_takes_the_options_as_keys(dem, tmp_path):
    job = tmp_path / "job.toml"
    job.write_text(f'inputs = ["{dem}"]\ntol = {TOL}\nmax_vertices = 500\nworkers = 1\n')
    r = cli("batch", job, "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["options"]["max_vertices"] == 500 and manifest["tiles"][0]["vertices"] <= 500
    r = cli("batch", dem, "--tol", TOL, "--max-vertices", 500, "--workers", 1, "-o", tmp_path / "flags")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "dem.obj").read_bytes() == (tmp_path / "flags" / "dem.obj").read_bytes()


def test_batch_takes_one_pixel_size_for_every_file_by_flag_toml_and_api(dem, tmp_path):
    """A folder of heightmaps without a georeference, one --pixel-size for all: each file as
    fit() with pixel_size (and the seam rule) makes it, the same by flag, config, job file and
    the library."""
    from tinfit.tiles.executors import LocalExecutor
    from tinfit.tiles.tasks import batch_tasks, run_tiles

    other = tmp_path / "other.npy"
    np.save(other, hf.fbm(40, seed=8))
    inputs = [dem, other]
    r = cli("batch", *inputs, "--tol", TOL, "--pixel-size", 2.5, 4, "--workers", 1, "-o", tmp_path / "flag")
    assert r.returncode == 0, r.stderr
    cfg = tmp_path / "c.toml"
    cfg.write_text("pixel_size = [2.5, 4.0]\n")
    r = cli("batch", *inputs, "--tol", TOL, "--config", cfg, "--workers", 1, "-o", tmp_path / "toml")
    assert r.returncode == 0, r.stderr
    job = tmp_path / "job.toml"
    job.write_text(f'inputs = ["{dem}", "{other}"]\ntol = {TOL}\npixel-size = [2.5, 4]\nworkers = 1\n')
    r = cli("batch", job, "-o", tmp_path / "job")
    assert r.returncode == 0, r.stderr
    (tmp_path / "api").mkdir()
    tasks, options = batch_tasks([str(p) for p in inputs], str(tmp_path / "api"), TOL, "obj", pixel_size=(2.5, 4.0))
    assert all(e["status"] == "ok" for e in run_tiles(tasks, options, str(tmp_path / "api"), LocalExecutor(1)))
    for p in inputs:
        name = os.path.splitext(os.path.basename(p))[0] + ".obj"
        alone = tmp_path / f"alone-{name}"
        tinfit.fit(np.load(p), tol=TOL, pixel_size=(2.5, 4.0), fixed_border=True).write(alone)
        got = {(tmp_path / d / name).read_bytes() for d in ("flag", "toml", "job", "api")}
        assert got == {alone.read_bytes()}, name
    assert json.loads((tmp_path / "flag" / "manifest.json").read_text())["options"]["pixel_size"] == [2.5, 4.0]
    r = cli("batch", *inputs, "--tol", TOL, "--workers", 1, "-o", tmp_path / "plain")
    assert (tmp_path / "plain" / "dem.obj").read_bytes() != (tmp_path / "flag" / "dem.obj").read_bytes()


def test_batch_pixel_size_keeps_files_on_one_grid_meeting(tmp_path):
    """Two georeferenced files sharing a column, scaled by one --pixel-size: scaled together
    about their grid's top-left sample, so the shared column's vertices are still identical (in
    a float32 format too, where both files store them from one local origin)."""
    import tifffile

    z = hf.fbm(65, seed=12)
    for name, part, x0 in (("w.tif", z[:, :33], 500000.0), ("e.tif", z[:, 32:], 500000.0 + 32 * 30.0)):
        tags = [(33550, "d", 3, (30.0, 30.0, 0.0)), (33922, "d", 6, (0.0, 0.0, 0.0, x0, 4100000.0, 0.0))]
        tifffile.imwrite(tmp_path / name, part.astype(np.float32), extratags=tags)
    for fmt in ("obj", "ply"):
        out = tmp_path / fmt
        r = cli("batch", tmp_path / "w.tif", tmp_path / "e.tif", "--tol", 2, "--pixel-size", 7.5, "--format", fmt, "--workers", 2, "-o", out)
        assert r.returncode == 0, r.stderr
        meshes = [mesh_vertices(out / f"{s}.{fmt}") for s in ("w", "e")]
        x0 = tinfit.read(tmp_path / "w.tif").transform.x0  # the west file's first sample (a pixel's centre)
        seam = x0 + 32 * 7.5  # the shared column, scaled about it
        on = [v[np.abs(v[:, 0] - seam) < 1e-3] for v in meshes]
        a, b = (m[np.lexsort((m[:, 1],))] for m in on)
        assert len(a) >= 2 and np.array_equal(a, b), fmt
        for v in meshes:
            assert v[:, 0].min() >= x0 - 1e-6 and v[:, 0].max() <= x0 + 64 * 7.5 + 1e-6


def mesh_vertices(path):
    from tinfit.io.mesh.read import read_mesh

    return read_mesh(path).vertices


def test_batch_origin_places_one_file_and_is_refused_for_several(dem, tmp_path):
    """One --origin for one file is fit()'s; for several it would stack every file's top-left
    sample on one point: refused in one line by flag, config, job file and the library."""
    from tinfit.tiles.tasks import batch_tasks

    r = cli("batch", dem, "--tol", TOL, "--origin", 1000, 2000, "--workers", 1, "-o", tmp_path / "one")
    assert r.returncode == 0, r.stderr
    alone = tmp_path / "alone.obj"
    tinfit.fit(np.load(dem), tol=TOL, origin=(1000.0, 2000.0), fixed_border=True).write(alone)
    assert (tmp_path / "one" / "dem.obj").read_bytes() == alone.read_bytes()
    other = tmp_path / "other.npy"
    np.save(other, hf.fbm(40, seed=8))
    cfg = tmp_path / "c.toml"
    cfg.write_text("origin = [1000.0, 2000.0]\n")
    job = tmp_path / "job.toml"
    job.write_text(f'inputs = ["{dem}", "{other}"]\ntol = {TOL}\norigin = [1000, 2000]\n')
    for args in ([dem, other, "--tol", TOL, "--origin", 1000, 2000], [dem, other, "--tol", TOL, "--config", cfg], [job]):
        r = cli("batch", *args, "-o", tmp_path / "out")
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "--origin: one point for 2 files would put the top-left sample of every one there" in r.stderr
        assert not (tmp_path / "out").exists()
    with pytest.raises(tinfit.TinfitError, match="^origin: one point for 2 files"):
        batch_tasks([str(dem), str(other)], str(tmp_path / "out"), TOL, "obj", origin=(1000.0, 2000.0))


# --- presets ------------------------------------------------------------------------------------


def test_presets_ship_with_the_package_and_match_the_files(dem, tmp_path):
    import importlib.resources

    shipped = importlib.resources.files("tinfit") / "presets" / "flightsim-glb.toml"
    assert shipped.is_file()
    a, b = tmp_path / "a.glb", tmp_path / "b.glb"
    assert cli("fit", dem, "--tol", TOL, "--preset", "flightsim-glb", "-o", a).returncode == 0
    assert cli("fit", dem, "--tol", TOL, "--config", os.path.join(ROOT, "configs", "flightsim-glb.toml"), "-o", b).returncode == 0
    assert a.read_bytes() == b.read_bytes()
    r = cli("fit", dem, "--tol", TOL, "--preset", "nope", "-o", tmp_path / "c.obj")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--preset: no preset 'nope'" in r.stderr and "flightsim-glb" in r.stderr
    # A flag overrides the preset, which a --config file overrides in turn.
    cfg = tmp_path / "over.toml"
    cfg.write_text("tol = 20.0\n")
    r = cli("fit", dem, "--preset", "default", "--config", cfg, "-o", tmp_path / "d.obj", "--report", tmp_path / "d.json")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "d.json").read_text())["options"]["tol"] == 20.0


# --- the report -------------------------------------------------------------------------------


def test_the_report_records_version_options_raster_and_phase_times(dem, tmp_path):
    from tinfit.cli.options import FIT_KEYS

    rep = tmp_path / "r.json"
    r = cli("fit", dem, "--tol", TOL, "--nodata", -9999, "--pixel-size", 2, "-o", tmp_path / "m.ply", "--report", rep)
    assert r.returncode == 0, r.stderr
    doc = json.loads(rep.read_text())
    assert doc["schema"] == 1
    assert doc["tinfit"] == {"version": tinfit.__version__, "build_profile": tinfit.build_profile()}
    assert set(doc["options"]) == set(FIT_KEYS) - {"format"}
    assert doc["options"]["tol"] == TOL and doc["options"]["optimize"] == "remove" and doc["options"]["pixel_size"] == [2.0, 2.0]
    assert doc["given"] == {"tol": TOL, "nodata": -9999.0, "pixel_size": [2.0]}
    raster = doc["raster"]
    assert raster["shape"] == [65, 65] and raster["dtype"] == "float32" and raster["nodata"] == -9999.0
    assert raster["georeferenced"] is False and raster["transform"] is None
    assert raster["world_transform"]["dx"] == 2.0 and raster["gdal_transform"] == [0.0, 2.0, 0.0, 128.0, 0.0, -2.0]
    t = doc["timings"]
    assert set(t) == {"read", "fit", "write", "total"} and set(t["fit"]) == {"total", "greedy", "optimize", "measure"}
    assert all(v >= 0 for v in (t["read"], t["write"], *t["fit"].values()))
    assert t["total"] >= t["read"] + t["fit"]["total"] + t["write"]
    assert t["fit"]["total"] == doc["seconds"]
    for key in ("vertices", "triangles", "max_error", "rms_error", "stop_reason", "valid_samples", "stats", "display", "files"):
        assert key in doc, key
    assert doc["valid_samples"] == 65 * 65 - 16

    # A georeferenced input records its transform.
    tif = tmp_path / "geo.tif"
    hf.write(hf.fbm(65, seed=5), str(tif), georeference=hf.Georeference(x0=500000.0, y0=4100000.0, dx=10.0, dy=10.0))
    assert cli("fit", tif, "--tol", TOL, "-o", tmp_path / "g.obj", "--report", rep).returncode == 0
    raster = json.loads(rep.read_text())["raster"]
    assert raster["georeferenced"] and raster["transform"]["dx"] == 10.0 and raster["transform"]["x0"] == 500000.0
    assert raster["nodata"] is None


# --- progress under a pseudo-terminal ------------------------------------------------------------


def _under_pty(argv, timeout=240.0):
    """Runs argv with a pseudo-terminal as its stdin, stdout and stderr: (status, output)."""
    master, slave = pty.openpty()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.abspath(ROOT), os.environ.get("PYTHONPATH", "")]))
    env.pop("COLUMNS", None)
    env.pop("LINES", None)
    p = subprocess.Popen([str(a) for a in argv], stdin=slave, stdout=slave, stderr=slave, env=env, close_fds=True)
    os.close(slave)
    chunks, deadline = [], time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.5)
            if ready:
                try:
                    data = os.read(master, 65536)
                except OSError:  # the child closed its side
                    break
                if not data:
                    break
                chunks.append(data)
            elif p.poll() is not None:
                break
    finally:
        if p.poll() is None:
            p.kill()
        p.wait()
        os.close(master)
    return p.returncode, b"".join(chunks).decode("utf-8", "replace")


def _frames(output: str) -> list[str]:
    return [f.strip() for f in re.split(r"[\r\n]", output) if f.strip()]


@pytest.fixture(scope="module")
def big_dem(tmp_path_factory):
    p = tmp_path_factory.mktemp("big") / "big.npy"
    np.save(p, hf.fbm(1025, seed=3))
    return p


@pytest.mark.parametrize("budget", [[], ["--max-vertices", 600000]], ids=["blocks", "one-block"])
def test_the_fit_progress_never_moves_backwards(big_dem, tmp_path, budget):
    status, out = _under_pty([sys.executable, "-m", "tinfit.cli", "fit", big_dem, "--tol", 1, "--optimize", "none", *budget, "-o", tmp_path / "m.obj"])
    assert status == 0, out
    frames = _frames(out)
    counts = [int(m.group(1)) for f in frames if (m := re.match(r"fit: (\d+) vertices", f))]
    assert len(counts) >= 3, frames[:20]
    assert counts == sorted(counts), "the fit's count moved backwards: " + repr(counts)
    assert counts[-1] > counts[0]
    # Elapsed time on every line of the fit; the read and write phases shown too.
    assert all(re.search(r"\[\d\d:\d\d", f) for f in frames if f.startswith("fit:"))
    assert any(f.startswith("read [") for f in frames) and any(f.startswith("write [") for f in frames), frames[-5:]
    assert re.search(r"\d+ vertices, \d+ triangles; max error", out)


def test_the_tiles_progress_never_moves_backwards(tmp_path):
    src = tmp_path / "dem.npy"
    np.save(src, hf.fbm(257, seed=2))
    status, out = _under_pty(
        [sys.executable, "-m", "tinfit.cli", "tiles", src, "--tol", 1, "--tile-size", 32, "--workers", 1, "--normals", "-o", tmp_path / "t"]
    )
    assert status == 0, out
    seen: dict[str, list[int]] = {}
    for f in _frames(out):
        if m := re.match(r"(\w+): +\d+%\|.*\| (\d+)/64 \[", f):
            seen.setdefault(m.group(1), []).append(int(m.group(2)))
    assert set(seen) >= {"fitting", "writing"}, seen  # the two phases of a seamed run
    for label, counts in seen.items():
        assert counts == sorted(counts) and len(counts) >= 2, (label, counts)


def test_the_wall_time_leaves_out_what_a_shell_did_before_exec(dem, tmp_path):
    """A shell's last command runs in the shell's own process (exec, no fork), whose start is
    the shell's: 3 s of sleep before it must not count as the command's time."""
    cmd = f"sleep 3; exec {sys.executable} -m tinfit.cli fit {dem} --tol {TOL} -o {tmp_path / 'm.obj'}"
    r = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=120, env={**os.environ, "PYTHONPATH": os.getcwd()})
    m = re.search(r"([\d.]+) s in all$", r.stderr.strip())
    assert r.returncode == 0 and m, r.stderr
    assert float(m.group(1)) < 2.9, r.stderr
