"""The command line: the main job end to end, and every user error as one line, exit status 2,
no traceback, nothing left behind."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from data_synth import heightfields as hf
from error_oracle import max_error


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tinfit.cli", *map(str, args)], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def dem(tmp_path_factory):
    d = tmp_path_factory.mktemp("dem")
    p = d / "dem.exr"
    hf.write(hf.fbm(129, seed=1), str(p))
    return p


def test_fit_end_to_end(dem, tmp_path):
    import tinfit
    import trimesh

    out, rep = tmp_path / "tile.obj", tmp_path / "report.json"
    r = run(dem, "--tol", 2.0, "-o", out, "--report", rep)
    assert r.returncode == 0, r.stderr
    assert "vertices" in r.stderr and "max error" in r.stderr
    report = json.loads(rep.read_text())
    assert report["max_error"] <= 2.0 and report["stop_reason"] == "tolerance"
    m = trimesh.load(out, process=False, force="mesh", maintain_order=True)
    z = hf.fbm(129, seed=1)
    tin = tinfit.Tin(m.vertices, m.faces, None, None, tinfit.Transform.default(129))
    assert max_error(tin, z) <= 2.0
    assert len(m.vertices) == report["vertices"]


def test_config_presets_and_overrides(dem, tmp_path):
    cfg = tmp_path / "preset.toml"
    cfg.write_text('tol = 50.0\nmax-vertices = 40\n')
    out = tmp_path / "a.ply"
    r = run(dem, "--config", cfg, "-o", out, "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["vertices"] <= 40
    r = run(dem, "--config", cfg, "--max-vertices", 100, "-o", out, "--quiet")
    assert r.returncode == 0 and r.stderr == ""
    shipped = os.path.join(os.path.dirname(__file__), "..", "configs", "default.toml")
    r = run(dem, "--config", shipped, "-o", tmp_path / "d.glb")
    assert r.returncode == 0, r.stderr


def test_version_names_the_build():
    r = run("--version")
    assert r.returncode == 0 and ("release build" in r.stdout or "debug build" in r.stdout)


def _errors_cases(tmp, dem):
    truncated = tmp / "trunc.exr"
    truncated.write_bytes(dem.read_bytes()[:400])
    garbage = tmp / "garbage.tif"
    garbage.write_bytes(b"II*\x00" + b"\x07" * 300)
    text = tmp / "notes.txt"
    text.write_text("not an image at all")
    allnan = tmp / "nan.npy"
    np.save(allnan, np.full((8, 8), np.nan, dtype=np.float32))
    tiny = tmp / "tiny.npy"
    np.save(tiny, np.zeros((1, 9), dtype=np.float32))
    badcfg = tmp / "bad.toml"
    badcfg.write_text("tol = 1.0\ntolerance = 2\n")
    badlevel = tmp / "level.toml"
    badlevel.write_text('tol = 1.0\noptimize = "max"\n')
    return [
        ([tmp / "missing.exr", "--tol", 1], "no such file"),
        ([truncated, "--tol", 1], "trunc.exr"),
        ([garbage, "--tol", 1], "garbage.tif"),
        ([text, "--tol", 1], "not a heightfield"),
        ([allnan, "--tol", 1], "every sample is nodata"),
        ([tiny, "--tol", 1], "at least 2×2 samples, got 1×9"),
        ([dem, "--tol", 0], "tol: expected a positive number"),
        ([dem, "--tol", "nan"], "tol: expected a positive number"),
        ([dem, "--tol", -3], "tol: expected a positive number"),
        ([dem], "--tol"),
        ([dem, "--tol", 1, "--config", badcfg], "unknown config key 'tolerance'"),
        ([dem, "--tol", "abc"], "invalid float value"),
        ([dem, "--tol", 1, "--optimize", "max"], "--optimize"),
        ([dem, "--config", badlevel], "--optimize: expected one of none, remove, relocate, got 'max'"),
    ]


def test_user_errors_are_one_line_exit_2_and_leave_nothing(dem, tmp_path):
    cases = _errors_cases(tmp_path, dem)
    for args, message in cases:
        out = tmp_path / "out.obj"
        r = run(*args, "-o", out)
        assert r.returncode == 2, (args, r.stderr)
        assert message in r.stderr, (args, r.stderr)
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
        assert not out.exists()
    # Bad outputs: unknown suffix, missing directory.
    for out, message in [(tmp_path / "x.xyz", "unknown output format"), (tmp_path / "nope" / "x.obj", "does not exist")]:
        r = run(dem, "--tol", 1, "-o", out)
        assert r.returncode == 2 and message in r.stderr and r.stderr.count("\n") == 1, r.stderr
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".tinfit-")]
    assert leftovers == []


def test_a_failed_run_keeps_the_good_file(dem, tmp_path):
    out = tmp_path / "tile.obj"
    assert run(dem, "--tol", 5, "-o", out).returncode == 0
    good = out.read_bytes()
    r = run(tmp_path / "missing.exr", "--tol", 5, "-o", out)
    assert r.returncode == 2 and out.read_bytes() == good


def test_delaunay_subcommand(tmp_path):
    r = run("delaunay", "--uniform", 2000, "--strict", "-o", tmp_path / "t.npy")
    assert r.returncode == 0, r.stderr
    assert np.load(tmp_path / "t.npy").shape[1] == 3
    r = run("delaunay", tmp_path / "missing.npy")
    assert r.returncode == 2 and r.stderr.count("\n") == 1


def test_config_files_that_are_not_toml_or_not_utf8_or_mistyped(dem, tmp_path):
    cases = {
        "nontoml.toml": (b"tol = [1\n", "nontoml.toml: config file is not valid TOML"),
        "latin1.toml": (b"tol = 1.0\n# caf\xe9\n", "latin1.toml: config file is not UTF-8 text"),
        "string.toml": (b'tol = "abc"\n', "--tol: expected a number, got 'abc' (in "),
        "bool.toml": (b"tol = true\n", "--tol: expected a number, got True (in "),
        "infinite.toml": (b"tol = 1.0\nmax_vertices = 1e400\n", "--max-vertices: expected an integer of at least 4, got inf (in "),
        "table.toml": (b"tol = 1.0\n[fit]\ntol = 2\n", "table.toml: unknown config key 'fit'"),
        "strict.toml": (b'tol = 1.0\nstrict = "yes"\n', "--strict: expected true or false, got 'yes' (in "),
    }
    out = tmp_path / "out.obj"
    for name, (content, message) in cases.items():
        (tmp_path / name).write_bytes(content)
        for argv in ([dem, "--config", tmp_path / name, "-o", out], ["tiles", dem, "--config", tmp_path / name, "--tile-size", 32, "-o", tmp_path / "tiles"]):
            r = run(*argv)  # (max_vertices and strict are keys of a tiles preset too)
            assert r.returncode == 2 and message in r.stderr and name in r.stderr, (argv, r.stderr)
            assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
            assert not out.exists() and not (tmp_path / "tiles").exists()


def test_numbers_out_of_range_are_refused_or_harmless(dem, tmp_path):
    out = tmp_path / "out.obj"
    for args, message in [
        (["--max-vertices", 3], "--max-vertices: expected an integer of at least 4, got 3"),
        (["--max-triangles", 1], "--max-triangles: expected an integer of at least 2, got 1"),
        (["--z-scale", "inf"], "--z-scale: expected a finite number"),
        (["--pixel-size", "nan"], "--pixel-size: expected a positive number"),
        (["--origin", "inf", "0"], "--origin: expected a finite number"),
    ]:
        r = run(dem, "--tol", 1, *args, "-o", out)
        assert r.returncode == 2 and message in r.stderr and r.stderr.count("\n") == 1, (args, r.stderr)
        assert not out.exists()
    # A budget beyond the raster's samples never binds: the fit runs as without one.
    r = run(dem, "--tol", 1, "--max-vertices", 10**25, "--max-triangles", 10**30, "-o", out, "--report", tmp_path / "r.json")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "r.json").read_text())["stop_reason"] == "tolerance"


def test_world_coordinates_that_overflow_are_refused_before_writing(dem, tmp_path):
    good = tmp_path / "good.obj"
    assert run(dem, "--tol", 5, "-o", good).returncode == 0
    before = good.read_bytes()
    for args, message in [
        (["--pixel-size", "1e308"], "--pixel-size/--origin: world X"),
        (["--origin", "1.7e308", "0"], "--pixel-size/--origin: world X"),
        (["--origin", "0", "1e300"], "--pixel-size/--origin: world Y"),
        (["--z-scale", "1e308"], "--z-scale: heights × z-scale"),
    ]:
        for out in (good, tmp_path / "new.glb"):
            r = run(dem, "--tol", 5, *args, "-o", out)
            assert r.returncode == 2 and message in r.stderr and r.stderr.count("\n") == 1, (args, r.stderr)
    assert good.read_bytes() == before and not (tmp_path / "new.glb").exists()
    # Finite in float64, but beyond float32 relative to the local origin: not for PLY, STL, GLB.
    r = run(dem, "--tol", 5, "--pixel-size", "1e100", "-o", tmp_path / "far.ply")
    assert r.returncode == 2 and "beyond float32" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "far.ply").exists()
    r = run(dem, "--tol", 5, "--pixel-size", "1e100", "-o", tmp_path / "far.obj")  # OBJ holds float64
    assert r.returncode == 0, r.stderr
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".tinfit-")] == []


def test_no_output_may_be_another_output_or_an_input(dem, tmp_path):
    out = tmp_path / "mesh.obj"
    assert run(dem, "--tol", 5, "-o", out).returncode == 0
    before = out.read_bytes()
    (tmp_path / "link.json").symlink_to(out)
    os.link(out, tmp_path / "hard.json")
    cfg = tmp_path / "p.toml"
    cfg.write_text("tol = 5.0\n")
    for report, message in [
        (out, "the same file as -o"),
        (tmp_path / "." / "mesh.obj", "the same file as -o"),
        (tmp_path / "link.json", "the same file as -o"),
        (tmp_path / "hard.json", "the same file as -o"),
        (dem, "would overwrite the input"),
        (cfg, "would overwrite the config file"),
    ]:
        r = run(dem, "--tol", 5, "--config", cfg, "-o", out, "--report", report)
        assert r.returncode == 2 and message in r.stderr and r.stderr.count("\n") == 1, (report, r.stderr)
        assert out.read_bytes() == before and cfg.read_text() == "tol = 5.0\n"
    r = run("features", dem, "-o", tmp_path / "f.geojson", "--z-scale", 1)
    assert r.returncode == 0, r.stderr
    r = run("delaunay", tmp_path / "pts.npy", "-o", tmp_path / "pts.npy")
    assert r.returncode == 2 and "would overwrite the input" in r.stderr


def test_an_input_of_nodata_only_is_named(tmp_path):
    nan = tmp_path / "nan.npy"
    np.save(nan, np.full((9, 9), np.nan, dtype=np.float32))
    r = run(nan, "--tol", 1, "-o", tmp_path / "out.obj")
    assert r.returncode == 2 and f"{nan}: every sample is nodata" in r.stderr, r.stderr
