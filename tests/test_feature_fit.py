"""Feature-seeded fitting (Section 4.4): known peaks are vertices, every extracted ridge and
valley segment is a chain of TIN edges, and the tolerance still holds (independent oracle).

The chain check is independent of the core: it takes the TIN's vertices lying exactly on a
segment (integer orientation tests on grid coordinates), sorts them along it, and requires each
consecutive pair to be an edge of some output triangle.
"""

import numpy as np
import pytest

import tinfit
from data_synth import heightfields as hf
from error_oracle import grid_coords, max_error
from tinfit.errors import TinfitError
from tinfit.landforms.extract import extract
from tinfit.landforms.seeds import section44


def edge_set(tin) -> set:
    t = np.asarray(tin.triangles, dtype=np.int64)
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    e.sort(axis=1)
    return set(map(tuple, e.tolist()))


def chain_breaks(tin, segments_xy) -> list:
    """The segments (pairs of grid points) that are not chains of TIN edges."""
    cr = grid_coords(tin)
    edges = edge_set(tin)
    index = {tuple(p): i for i, p in enumerate(cr.tolist())}
    broken = []
    for a, b in segments_xy:
        a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
        d = b - a
        rel = cr - a
        on = (d[0] * rel[:, 1] - d[1] * rel[:, 0] == 0)
        along = rel @ d
        on &= (along >= 0) & (along <= d @ d)
        ids = np.flatnonzero(on)[np.argsort(along[on], kind="stable")]
        ok = tuple(a) in index and tuple(b) in index and len(ids) >= 2
        ok = ok and all((min(u, v), max(u, v)) in edges for u, v in zip(ids[:-1].tolist(), ids[1:].tolist()))
        if not ok:
            broken.append((tuple(a), tuple(b)))
    return broken


def vertex_set(tin) -> set:
    return set(map(tuple, grid_coords(tin).tolist()))


@pytest.mark.parametrize("name,size,tol", [("pyramid", 129, 1.0), ("cone", 129, 2.0), ("ridged", 161, 8.0)])
def test_peaks_are_vertices_and_segments_are_chains_of_edges(name, size, tol):
    z = hf.HEIGHTFIELDS[name](size)
    tin = tinfit.fit(z, tol=tol, features="ridges", strict=True)
    found = extract(z)
    seeds, segments = section44(found)
    assert len(segments) > 0, "no ridge segments found on a surface with known crests"
    verts = vertex_set(tin)
    assert all(tuple(p) in verts for p in found.peaks.tolist()), "a peak is not a vertex"
    assert all(tuple(p) in verts for p in found.pits.tolist()), "a pit is not a vertex"
    if name in ("pyramid", "cone"):
        m = (size - 1) // 2
        assert (m, m) in verts, "the apex is not a vertex"
    pairs = [(seeds[i], seeds[j]) for i, j in segments.tolist()]
    assert chain_breaks(tin, pairs) == []
    assert max_error(tin, z) <= tol
    # The constrained edges the core reports cover every segment.
    assert len(tin.extras["constrained"]) >= len(segments)


def test_without_features_the_segments_are_not_all_kept():
    # The check above can fail: the plain greedy fit does not hold the ridge segments.
    z = hf.ridged(161)
    seeds, segments = section44(extract(z))
    plain = tinfit.fit(z, tol=8.0)
    assert chain_breaks(plain, [(seeds[i], seeds[j]) for i, j in segments.tolist()])


def test_extrema_mode_seeds_the_extrema_only():
    z = hf.cone(129)
    tin = tinfit.fit(z, tol=2.0, features="extrema")
    assert (64, 64) in vertex_set(tin)
    assert "constrained" not in tin.extras
    assert max_error(tin, z) <= 2.0


@pytest.mark.parametrize("name", ["white_noise", "nan_holes", "fbm"])
def test_the_tolerance_holds_with_ridges_on_noise_and_nodata(name):
    z = getattr(hf, name)(129)
    tol = 0.5 if name == "white_noise" else 5.0
    tin = tinfit.fit(z, tol=tol, features="ridges", strict=True)
    valid = np.isfinite(z)
    assert max_error(tin, z, valid) <= tol


def test_fixed_border_leaves_border_features_out_and_keeps_the_seam_rule():
    z = hf.ridged(129)
    a = tinfit.fit(z, tol=8.0, fixed_border=True)
    b = tinfit.fit(z, tol=8.0, fixed_border=True, features="ridges")
    border = lambda tin: {p for p in vertex_set(tin) if 0 in p or 128 in p}  # noqa: E731
    assert border(a) == border(b)
    assert max_error(b, z) <= 8.0


def test_unknown_feature_mode_is_one_clear_error():
    with pytest.raises(TinfitError, match="features: expected one of"):
        tinfit.fit(hf.flat(9), tol=1.0, features="peaks")


def test_cli_features_flag(tmp_path):
    import subprocess
    import sys

    dem = tmp_path / "dem.npy"
    np.save(dem, hf.pyramid(65))
    out = tmp_path / "tin.obj"
    run = lambda *a: subprocess.run([sys.executable, "-m", "tinfit.cli", *a], capture_output=True, text=True)  # noqa: E731
    ok = run(str(dem), "--tol", "1", "-o", str(out), "--features", "ridges", "--quiet")
    assert ok.returncode == 0, ok.stderr
    assert out.exists()
    bad = run(str(dem), "--tol", "1", "-o", str(tmp_path / "x.obj"), "--features", "peaks")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert not (tmp_path / "x.obj").exists()


def test_features_of_a_window_lie_on_the_tin_of_that_window(tmp_path):
    # A window of a raster without georeference: features and TIN share the world transform.
    z = hf.pyramid(129)
    path = tmp_path / "p.npy"
    np.save(path, z)
    window = (20, 129, 30, 129)
    raster = tinfit.read(str(path), window=window)
    found = extract(raster)
    tin = tinfit.fit(raster, tol=1.0, features="extrema")
    points = [f["geometry"]["coordinates"][:2] for f in found.to_geojson()["features"] if f["properties"]["kind"] == "peak"]
    assert points, "the pyramid's apex is in the window"
    xy = set(map(tuple, tin.vertices[:, :2].tolist()))
    for X, Y in points:
        assert (X, Y) in xy, f"peak at ({X}, {Y}) is not a TIN vertex"


def test_tiles_with_features_stay_watertight_and_within_tol(tmp_path):
    import json
    import subprocess
    import sys

    from test_tiles import check_watertight, merged

    h, w, size, tol = 97, 130, 48, 8.0
    z = hf.ridged(130)[:h, :w].copy()
    src = tmp_path / "dem.npy"
    np.save(src, z)
    run = lambda *a: subprocess.run([sys.executable, "-m", "tinfit.cli", *map(str, a)], capture_output=True, text=True)  # noqa: E731
    out = tmp_path / "tiles"
    r = run("tiles", src, "--tol", tol, "--tile-size", size, "-o", out, "--workers", 2, "--features", "ridges", "--quiet")
    assert r.returncode == 0, r.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["options"]["features"] == "ridges"
    assert all(e["status"] == "ok" and e["max_error"] <= tol for e in manifest["tiles"])
    verts, faces, _ = merged(out)
    check_watertight(verts, faces, (0.0, float(w - 1)), (0.0, float(h - 1)))
    bad = run("tiles", src, "--tol", tol, "--tile-size", size, "-o", tmp_path / "bad", "--features", "peaks")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert not (tmp_path / "bad").exists()
