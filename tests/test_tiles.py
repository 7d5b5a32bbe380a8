"""Tiling and batch runs: watertight seams, the tolerance per tile, resume, executors, errors."""

import json
import logging
import os
import subprocess
import sys
from collections import Counter

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from error_oracle import max_error
from mesh_merge import merge_exact
from tinfit.tiles.plan import plan


def cli(*args):
    return subprocess.run([sys.executable, "-m", "tinfit.cli", *map(str, args)], capture_output=True, text=True)


def load_obj(path):
    v, f = [], []
    for line in open(path):
        if line.startswith("v "):
            v.append([float(t) for t in line.split()[1:]])
        elif line.startswith("f "):
            f.append([int(t) - 1 for t in line.split()[1:]])
    return np.array(v), np.array(f, dtype=np.int64)


def merged(outdir):
    """All tiles as one mesh, vertices merged by exact coordinates."""
    per_tile = {n: load_obj(os.path.join(outdir, n)) for n in sorted(os.listdir(outdir)) if n.endswith(".obj")}
    verts, faces, _ = merge_exact(per_tile)
    return verts, faces, per_tile


def check_watertight(verts, faces, x_range, y_range):
    edges = Counter()
    for a, b, c in faces:
        for u, w in ((a, b), (b, c), (c, a)):
            edges[(min(u, w), max(u, w))] += 1
    assert max(edges.values()) == 2, "an edge shared by more than two triangles"
    for (u, w), n in edges.items():
        if n == 1:  # a boundary edge must lie on the outer rectangle
            p, q = verts[u], verts[w]
            on_x = p[0] == q[0] and p[0] in x_range
            on_y = p[1] == q[1] and p[1] in y_range
            assert on_x or on_y, f"open edge inside the mosaic: {p} – {q} (a crack or T-junction)"


@pytest.mark.parametrize("h,w,size", [(97, 130, 32), (66, 66, 32), (40, 75, 16), (34, 34, 33)])
def test_tiles_are_watertight_and_within_tol(tmp_path, h, w, size):
    z = hf.fbm(max(h, w), seed=h + w)[:h, :w].copy()
    src = tmp_path / "dem.npy"
    np.save(src, z)
    out = tmp_path / "tiles"
    tol = 3.0
    r = cli("tiles", src, "--tol", tol, "--tile-size", size, "-o", out, "--workers", 2)
    assert r.returncode == 0, r.stderr
    tiles = plan(h, w, size)
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["tiles"]) == len(tiles)
    verts, faces, per_tile = merged(out)
    check_watertight(verts, faces, (0.0, float(w - 1)), (0.0, float(h - 1)))
    # Every tile is within tol of its own window, by the independent oracle.
    for t, e in zip(tiles, manifest["tiles"]):
        assert (e["row"], e["col"]) == (t.row, t.col) and e["status"] == "ok"
        v, f = per_tile[e["file"]]
        assert e["window"] == t.window.first_last()  # the manifest's record: first and last row and column
        win = z[t.window.slices]
        tf = tinfit.Transform(float(t.window.col0), float(h - 1 - t.window.row0), 1.0, 1.0)
        tin = tinfit.Tin(v, f, None, None, tf)
        assert max_error(tin, win) <= tol
        assert e["max_error"] <= tol
    # The whole mosaic is within tol too, and covers every sample.
    whole = tinfit.Tin(verts, faces, None, None, tinfit.Transform.default(h))
    assert max_error(whole, z) <= tol


def test_plan_shares_rows_and_handles_thin_last_tiles():
    tiles = plan(66, 10, 32)
    assert [(t.window.row0, t.window.row1) for t in tiles] == [(0, 33), (32, 65), (64, 66)]  # half-open, one row shared
    assert all((t.window.col0, t.window.col1) == (0, 10) for t in tiles)
    with pytest.raises(tinfit.TinfitError, match="at least 2"):
        plan(10, 10, 1)


def test_resume_skips_complete_tiles(tmp_path):
    src = tmp_path / "dem.npy"
    np.save(src, hf.fbm(65, seed=2))
    out = tmp_path / "t"
    assert cli("tiles", src, "--tol", 2, "--tile-size", 32, "-o", out).returncode == 0
    first = {p: os.stat(out / p).st_mtime_ns for p in os.listdir(out) if p.endswith(".obj")}
    victim = sorted(first)[1]
    os.unlink(out / victim)
    assert cli("tiles", src, "--tol", 2, "--tile-size", 32, "-o", out).returncode == 0
    again = {p: os.stat(out / p).st_mtime_ns for p in os.listdir(out) if p.endswith(".obj")}
    assert again.keys() == first.keys()
    assert [p for p in first if again[p] != first[p]] == [victim]


def test_worker_count_does_not_change_a_byte(tmp_path):
    src = tmp_path / "dem.npy"
    np.save(src, hf.fbm(80, seed=3))
    for n in (1, 2):
        assert cli("tiles", src, "--tol", 1.5, "--tile-size", 20, "-o", tmp_path / f"w{n}", "--workers", n).returncode == 0
    names = sorted(p for p in os.listdir(tmp_path / "w1"))
    assert names == sorted(os.listdir(tmp_path / "w2"))
    for n in names:
        assert (tmp_path / "w1" / n).read_bytes() == (tmp_path / "w2" / n).read_bytes(), n


def test_dask_cluster_gives_identical_tiles(tmp_path):
    distributed = pytest.importorskip("distributed")
    src = tmp_path / "dem.npy"
    np.save(src, hf.fbm(70, seed=4))
    assert cli("tiles", src, "--tol", 2, "--tile-size", 24, "-o", tmp_path / "local").returncode == 0
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
        dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
    ) as cluster:
        r = cli("tiles", src, "--tol", 2, "--tile-size", 24, "-o", tmp_path / "dask", "--scheduler", cluster.scheduler_address)
    assert r.returncode == 0, r.stderr
    for n in sorted(os.listdir(tmp_path / "local")):
        assert (tmp_path / "local" / n).read_bytes() == (tmp_path / "dask" / n).read_bytes(), n


def _geotiff(path, z, x0, y0, cell):
    import tifffile

    tifffile.imwrite(
        path, z,
        extratags=[(33550, "d", 3, (cell, cell, 0.0)), (33922, "d", 6, (0.0, 0.0, 0.0, x0, y0, 0.0))],
    )


def test_batch_files_sharing_a_column_meet_exactly(tmp_path):
    z = hf.fbm(101, seed=5)
    cell, x0, y0 = 30.0, 400000.0, 4500000.0  # top-left corner of the whole raster
    _geotiff(tmp_path / "west.tif", z[:, :51], x0, y0, cell)
    _geotiff(tmp_path / "east.tif", z[:, 50:], x0 + 50 * cell, y0, cell)
    r = cli("batch", tmp_path / "west.tif", tmp_path / "east.tif", "--tol", 2, "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    vw, _ = load_obj(tmp_path / "out" / "west.obj")
    ve, _ = load_obj(tmp_path / "out" / "east.obj")
    seam_x = x0 + cell / 2 + 50 * cell
    a = vw[vw[:, 0] == seam_x]
    b = ve[ve[:, 0] == seam_x]
    assert len(a) >= 2
    np.testing.assert_array_equal(a[np.argsort(a[:, 1])], b[np.argsort(b[:, 1])])
    verts, faces, _ = merged(tmp_path / "out")
    xs = (x0 + cell / 2, x0 + cell / 2 + 100 * cell)
    ys = (y0 - cell / 2 - 100 * cell, y0 - cell / 2)
    check_watertight(verts, faces, xs, ys)


def test_corrupt_block_fails_one_tile_only(tmp_path):
    import tifffile

    z = hf.fbm(200, seed=6)
    src = tmp_path / "c.tif"
    tifffile.imwrite(src, z, tile=(64, 64), compression="zlib")
    with tifffile.TiffFile(src) as t:
        off, cnt = t.pages[0].dataoffsets[5], t.pages[0].databytecounts[5]  # block row 1, col 1
    data = bytearray(src.read_bytes())
    data[off + 10 : off + cnt - 10] = bytes((b * 7 + 3) % 256 for b in data[off + 10 : off + cnt - 10])
    src.write_bytes(bytes(data))
    r = cli("tiles", src, "--tol", 5, "--tile-size", 64, "-o", tmp_path / "out")
    assert r.returncode == 2
    m = json.loads((tmp_path / "out" / "manifest.json").read_text())
    failed = [e for e in m["tiles"] if e["status"] != "ok"]
    assert failed and all("cannot read" in e["error"] for e in failed)
    assert len(failed) < len(m["tiles"])
    assert all((tmp_path / "out" / e["file"]).exists() for e in m["tiles"] if e["status"] == "ok")
    assert not any((tmp_path / "out" / e["file"]).exists() for e in failed)


def test_bad_arguments(tmp_path):
    src = tmp_path / "dem.npy"
    np.save(src, hf.fbm(20))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for args, message in [
        (["tiles", src, "--tol", 1, "--tile-size", 1, "-o", tmp_path / "a"], "--tile-size"),
        (["tiles", src, "--tol", 1, "--tile-size", 8, "-o", blocker / "sub"], "cannot create output directory"),
        (["tiles", src, "--tol", 0, "--tile-size", 8, "-o", tmp_path / "b"], "tol: expected a positive"),
        (["tiles", src, "--tol", 1, "--tile-size", 8, "--format", "xyz", "-o", tmp_path / "c"], "--format"),
        (["batch", tmp_path / "none.tif", "--tol", 1, "-o", tmp_path / "d"], "no such file"),
        (["tiles", src, "--tol", 1, "--tile-size", 8, "--optimize", "all", "-o", tmp_path / "e"], "--optimize"),
        (["batch", src, "--tol", 1, "--optimize", "all", "-o", tmp_path / "f"], "--optimize"),
    ]:
        r = cli(*args)
        assert r.returncode == 2 and message in r.stderr and r.stderr.count("\n") == 1, (args, r.stderr)


def test_unreachable_scheduler_fails_fast(tmp_path):
    import time

    pytest.importorskip("distributed")
    src = tmp_path / "dem.npy"
    np.save(src, hf.fbm(20))
    t0 = time.monotonic()
    r = cli("tiles", src, "--tol", 1, "--tile-size", 8, "-o", tmp_path / "x", "--scheduler", "tcp://127.0.0.1:9")
    assert r.returncode == 2 and "cannot reach" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert time.monotonic() - t0 < 30
    assert not (tmp_path / "x").exists()  # refused before the output directory is made


def test_batch_job_file(tmp_path):
    z = hf.fbm(41, seed=7)
    np.save(tmp_path / "a.npy", z[:, :21])
    np.save(tmp_path / "b.npy", z[:, 20:])
    job = tmp_path / "job.toml"
    job.write_text('inputs = ["a.npy", "b.npy"]\ntol = 3.0\n')
    r = cli("batch", job, "-o", tmp_path / "out", "--format", "ply")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert [e["file"] for e in m["tiles"]] == ["a.ply", "b.ply"] and m["options"]["tol"] == 3.0
    bad = tmp_path / "bad.toml"
    bad.write_text('inputs = ["a.npy"]\ntolerance = 1\n')
    r = cli("batch", bad, "-o", tmp_path / "out2")
    assert r.returncode == 2 and "unknown job key 'tolerance'" in r.stderr


def test_a_refused_run_leaves_no_folder_and_an_earlier_manifest_alone(tmp_path):
    src = tmp_path / "dem.npy"
    np.save(src, hf.fbm(65, seed=8))
    garbage = tmp_path / "garbage.tif"
    garbage.write_bytes(b"II*\x00" + b"\x07" * 300)
    strip = tmp_path / "strip.npy"
    np.save(strip, np.zeros((1, 9), dtype=np.float32))
    nan = tmp_path / "nan.npy"
    np.save(nan, np.full((65, 65), np.nan, dtype=np.float32))
    earlier = tmp_path / "earlier"
    assert cli("tiles", src, "--tol", 2, "--tile-size", 32, "-o", earlier).returncode == 0
    before = {p: (earlier / p).read_bytes() for p in os.listdir(earlier)}
    for args, message in [
        ([garbage, "--tol", 1, "--tile-size", 32], "garbage.tif: TIFF: the first IFD"),
        ([strip, "--tol", 1, "--tile-size", 32], "strip.npy: expected a raster of at least 2×2 samples, got 1×9"),
        ([nan, "--tol", 1, "--tile-size", 32], "nan.npy: all 4 tiles failed: heights: every sample is nodata"),
        ([src, "--tol", 1, "--tile-size", 32, "--workers", 0], "--workers"),
        ([src, "--tol", 1, "--tile-size", 32, "--min-zoom", 2], "--min-zoom: only for --format terrain"),
    ]:
        for out in (tmp_path / "fresh", earlier):
            r = cli("tiles", *args, "-o", out)
            assert r.returncode == 2 and message in r.stderr, (args, r.stderr)
            assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
        assert not (tmp_path / "fresh").exists(), args
        assert {p: (earlier / p).read_bytes() for p in os.listdir(earlier)} == before, args


def test_a_partly_failed_run_says_so_in_one_line(tmp_path):
    z = hf.fbm(65, seed=9)
    z[:33, :33] = np.nan  # the first tile is all nodata
    src = tmp_path / "holes.npy"
    np.save(src, z)
    r = cli("tiles", src, "--tol", 2, "--tile-size", 32, "-o", tmp_path / "out")
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "1 of 4 tiles failed, first tile_r0000_c0000.obj: heights: every sample is nodata (manifest.json lists them)" in r.stderr
    m = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert [e["status"] for e in m["tiles"]] == ["failed", "ok", "ok", "ok"]


def test_manifest_writes_are_throttled_but_the_last_is_always_written(tmp_path):
    """Thousands of tiles must not rewrite the whole manifest once per tile: a write waits for
    MIN_INTERVAL and for COST_FACTOR × its last duration; the final one always happens."""
    from tinfit.tiles.manifest import ManifestWriter, load_manifest

    now = [0.0]
    w = ManifestWriter(str(tmp_path), {"tol": 1.0}, None, clock=lambda: now[0])
    entries = []
    for i in range(1000):
        entries.append({"file": f"t{i}.obj", "status": "ok"})
        now[0] += 0.01  # a tile every 10 ms
        w.write(list(entries))
    assert 5 <= w.writes <= 11, w.writes  # 10 s of tiles: about one write a second
    w.write(list(entries), final=True)
    assert len(load_manifest(str(tmp_path))["tiles"]) == 1000
