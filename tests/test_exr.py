"""EXR in and out with a georeference: tinfit's header attributes (tinfit.io.exr) written by
data_synth and ``write_exr``, read back by ``tinfit.read``, and hostile values refused in one line."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

import tinfit
from data_synth import heightfields as hf
from tinfit.io.exr import write_exr
from tinfit.io.raster import coordinate_system

ROOT = Path(__file__).resolve().parent.parent
Z = hf.fbm(40, seed=3)[:, :33].copy()  # not square


def _data_synth(*args):
    env = {"PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "data_synth", *args], cwd=ROOT, env=env, capture_output=True, text=True, check=True)


def test_data_synth_exr_round_trips_the_georeference_and_fits_where_the_geotiff_does(tmp_path):
    exr, tif = tmp_path / "dem.exr", tmp_path / "dem.tif"
    for p in (exr, tif):
        _data_synth("terrain", "65", "--pixel-size", "2", "--origin", "551000.3", "4183000.7", "--epsg", "32611", "-o", str(p))
    r, g = tinfit.read(exr), tinfit.read(tif)
    np.testing.assert_array_equal(r.z, g.z)
    assert r.transform == g.transform == tinfit.Transform(551000.3, 4183000.7, 2.0, 2.0)
    assert coordinate_system(exr).epsg == coordinate_system(tif).epsg == 32611
    a, b = tinfit.fit(r, tol=1.0), tinfit.fit(g, tol=1.0)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.triangles, b.triangles)
    # World coordinates are the samples' own: X = x0 + c·dx, Y = y0 − r·dy, Z the height.
    col = np.rint((a.vertices[:, 0] - 551000.3) / 2.0).astype(int)
    row = np.rint((4183000.7 - a.vertices[:, 1]) / 2.0).astype(int)
    np.testing.assert_array_equal(a.vertices[:, 0], 551000.3 + col * 2.0)
    np.testing.assert_array_equal(a.vertices[:, 1], 4183000.7 - row * 2.0)
    np.testing.assert_array_equal(a.vertices[:, 2], r.z[row, col].astype(np.float64))


def test_data_synth_exr_records_nodata(tmp_path):
    p = tmp_path / "nd.exr"
    _data_synth("nodata-corners", "33", "-o", str(p))
    r = tinfit.read(p)
    assert r.nodata == -9999.0 and r.transform is None
    assert not r.valid[0, 0] and r.valid.sum() < r.z.size


def test_windows_and_overrides(tmp_path):
    p = tmp_path / "g.exr"
    write_exr(p, Z, transform=(1000.25, 2000.75, 0.5, 0.25), nodata=float(Z[3, 4]), tile=16)
    w = tinfit.read(p, window=(5, 20, 3, 30))
    np.testing.assert_array_equal(w.z, Z[5:20, 3:30])
    assert (w.transform.x(0), w.transform.y(0)) == (1000.25 + 3 * 0.5, 2000.75 - 5 * 0.25)
    assert tinfit.read(p, nodata=-1.0).nodata == -1.0  # an explicit nodata wins
    tin = tinfit.fit(tinfit.read(p), tol=5.0, pixel_size=3.0, origin=(10.0, 20.0))  # so do pixel size and origin
    assert tin.vertices[:, 0].min() == 10.0 and tin.vertices[:, 1].max() == 20.0


def test_exr_without_attributes_reads_as_before(tmp_path):
    p = tmp_path / "plain.exr"
    write_exr(p, Z)
    r = tinfit.read(p)
    assert r.transform is None and r.nodata is None
    assert coordinate_system(p).kind is None and coordinate_system(p).epsg is None
    np.testing.assert_array_equal(r.z, Z)


def test_epsg_4326_is_geographic(tmp_path):
    p = tmp_path / "ll.exr"
    write_exr(p, Z, transform=(-122.0, 38.0, 1 / 3600, 1 / 3600), epsg=4326)
    cs = coordinate_system(p)
    assert (cs.kind, cs.epsg, cs.angular_unit) == ("geographic", 4326, 9102)


V2F = np.array([1.0, 2.0], dtype=np.float32)
GOOD = {"tinfit:origin": np.array([500000.0, 4200000.0]), "tinfit:pixelSize": np.array([2.0, 2.0])}


@pytest.mark.parametrize(
    "attributes, expected",
    [
        ({"tinfit:origin": "500000 4200000", "tinfit:pixelSize": GOOD["tinfit:pixelSize"]}, r"tinfit:origin: expected two float64 numbers \(v2d\), got string"),
        ({"tinfit:origin": V2F, "tinfit:pixelSize": GOOD["tinfit:pixelSize"]}, r"tinfit:origin: expected two float64 .*got float2"),
        ({"tinfit:origin": np.array([np.nan, 1.0]), "tinfit:pixelSize": GOOD["tinfit:pixelSize"]}, r"origin x nan is not finite"),
        ({"tinfit:origin": GOOD["tinfit:origin"], "tinfit:pixelSize": np.array([0.0, 2.0])}, r"pixel width 0.0 is not a positive size"),
        ({"tinfit:origin": GOOD["tinfit:origin"], "tinfit:pixelSize": np.array([2.0, -2.0])}, r"pixel height -2.0 is not a positive size"),
        ({"tinfit:origin": GOOD["tinfit:origin"], "tinfit:pixelSize": np.array([np.inf, 2.0])}, r"pixel width inf is not a positive size"),
        ({"tinfit:origin": np.array([1.7e308, 0.0]), "tinfit:pixelSize": np.array([1e307, 1.0])}, r"far corner .* at infinity"),
        ({"tinfit:origin": np.array([1e15, 0.0]), "tinfit:pixelSize": np.array([1e-6, 1.0])}, r"below the float64 resolution"),
        ({"tinfit:origin": GOOD["tinfit:origin"]}, r"tinfit:origin without tinfit:pixelSize"),
        ({"tinfit:pixelSize": GOOD["tinfit:pixelSize"]}, r"tinfit:pixelSize without tinfit:origin"),
        ({"tinfit:nodata": "-9999"}, r"tinfit:nodata: expected a finite number, got string"),
        ({"tinfit:nodata": float("nan")}, r"tinfit:nodata: expected a finite number, got float nan"),
        ({"tinfit:nodata": V2F}, r"tinfit:nodata: expected a finite number"),
        ({"tinfit:epsg": 0}, r"tinfit:epsg: expected an EPSG code .* got int 0"),
        ({"tinfit:epsg": 32610.0}, r"tinfit:epsg: expected an EPSG code .* got float"),
        ({"tinfit:epsg": "EPSG:32610"}, r"tinfit:epsg: expected an EPSG code"),
    ],
    ids=lambda v: "" if isinstance(v, dict) else v[:40],
)
def test_bad_attributes_are_one_line_errors(tmp_path, attributes, expected):
    p = tmp_path / "bad.exr"
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, **attributes}, {"Z": Z}).write(str(p))
    with pytest.raises(tinfit.TinfitError, match=expected) as info:
        tinfit.read(p)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(p)), message
    if "epsg" in str(attributes):
        with pytest.raises(tinfit.TinfitError, match=expected):
            coordinate_system(p)


def test_bad_attribute_through_the_command_is_one_line_and_status_2(tmp_path):
    p = tmp_path / "bad.exr"
    OpenEXR.File({"tinfit:origin": GOOD["tinfit:origin"], "tinfit:pixelSize": np.array([-1.0, 1.0])}, {"Z": Z}).write(str(p))
    run = subprocess.run([sys.executable, "-m", "tinfit.cli", str(p), "--tol", "1", "-o", str(tmp_path / "m.obj")], cwd=ROOT,
                         env={"PYTHONPATH": str(ROOT)}, capture_output=True, text=True)
    assert run.returncode == 2, run
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr and "pixel width -1.0" in run.stderr, run.stderr
    assert not (tmp_path / "m.obj").exists()


def test_write_exr_refuses_bad_values(tmp_path):
    with pytest.raises(tinfit.TinfitError, match="nodata: expected a finite number a float32 holds exactly"):
        write_exr(tmp_path / "a.exr", Z, nodata=0.1)
    with pytest.raises(tinfit.TinfitError, match="epsg: expected an EPSG code"):
        write_exr(tmp_path / "a.exr", Z, epsg=70000)
    with pytest.raises(tinfit.TinfitError, match=r"transform: expected finite \(x0, y0, dx, dy\) with dx, dy > 0"):
        write_exr(tmp_path / "a.exr", Z, transform=(0.0, 0.0, -1.0, 1.0))
    assert not list(tmp_path.iterdir())  # nothing half-written


def test_residual_raster_of_a_fit_round_trips_as_exr(tmp_path):
    from tinfit.display.preview import write_residuals

    src = tmp_path / "dem.exr"
    write_exr(src, Z, transform=(551000.5, 4183000.5, 2.0, 2.0))
    raster = tinfit.read(src)
    tin = tinfit.fit(raster, tol=3.0, z_scale=2.0)
    out = tmp_path / "res.exr"
    assert write_residuals(tin, raster, out) == str(out)
    res = tinfit.read(out)
    assert res.transform == raster.transform
    assert np.nanmax(np.abs(res.z)) <= 3.0 and np.isfinite(res.z).all()
    vr = np.rint((4183000.5 - tin.vertices[:, 1]) / 2.0).astype(int)
    vc = np.rint((tin.vertices[:, 0] - 551000.5) / 2.0).astype(int)
    assert not res.z[vr, vc].any()  # a vertex is a sample: no residual there
    with pytest.raises(tinfit.TinfitError, match="does not cover"):
        write_residuals(tin, tinfit.read(src, window=(0, 10, 0, 10)), tmp_path / "x.exr")
