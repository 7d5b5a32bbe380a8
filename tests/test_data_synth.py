"""data_synth: the quick start's ``terrain`` field (its knobs, its GeoTIFF read back by tinfit) and
the README's first command, run as written, keeping at most 10 % of the samples."""

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tifffile

import tinfit
from data_synth import heightfields as hf
from data_synth.__main__ import main as synth

README = Path(__file__).resolve().parent.parent / "README.md"


def spectral_slope(z, lo, hi):
    """The log-log slope of z's radially averaged power spectrum between lo and hi cycles/sample."""
    power = np.abs(np.fft.rfft2(z.astype(np.float64) - z.mean())) ** 2
    f = np.hypot(np.fft.rfftfreq(z.shape[1])[None, :], np.fft.fftfreq(z.shape[0])[:, None])
    edges = np.geomspace(lo, hi, 9)
    mids = [np.sqrt(a * b) for a, b in zip(edges[:-1], edges[1:])]
    means = [power[(f >= a) & (f < b)].mean() for a, b in zip(edges[:-1], edges[1:])]
    return np.polyfit(np.log(mids), np.log(means), 1)[0]


def test_terrain_is_deterministic_and_seeded(tmp_path):
    a, b = tmp_path / "a.tif", tmp_path / "b.tif"
    assert synth(["terrain", "65", "--seed", "4", "-o", str(a)]) == 0
    assert synth(["terrain", "65", "--seed", "4", "-o", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert hf.terrain(65, seed=4).tobytes() == hf.terrain(65, seed=4).tobytes()
    assert not np.array_equal(hf.terrain(65, seed=4), hf.terrain(65, seed=5))
    np.testing.assert_array_equal(tinfit.read(a).z, hf.terrain(65, seed=4))


def test_size_relief_and_spectrum_knobs(tmp_path):
    p = tmp_path / "z.npy"
    assert synth(["terrain", "97", "--relief", "180", "-o", str(p)]) == 0
    z = np.load(p)
    assert z.shape == (97, 97) and z.dtype == np.float32
    assert z.min() == 0 and z.max() == pytest.approx(180, rel=1e-6)
    z = hf.terrain(40, width=50, relief=300.0)
    assert z.shape == (40, 50) and z.max() == pytest.approx(300, rel=1e-6)
    # power ∝ f^-beta; the roll-off steepens it by 2 at wavelengths under L samples.
    assert spectral_slope(hf.terrain(513), 0.01, 0.1) == pytest.approx(-4.0, abs=0.3)
    assert spectral_slope(hf.terrain(513, beta=3.0), 0.01, 0.1) == pytest.approx(-3.0, abs=0.3)
    assert spectral_slope(hf.terrain(513, beta=3.0, rolloff=32.0), 0.1, 0.3) == pytest.approx(-5.0, abs=0.4)
    p = tmp_path / "r.npy"
    assert synth(["terrain", "129", "--beta", "3", "--rolloff", "32", "-o", str(p)]) == 0
    np.testing.assert_array_equal(np.load(p), hf.terrain(129, beta=3.0, rolloff=32.0))


def test_terrain_slopes_are_hill_country():
    z = hf.terrain(1025).astype(np.float64)
    gy, gx = np.gradient(z, hf.PIXEL_SIZE["terrain"])
    slope = np.degrees(np.arctan(np.hypot(gx, gy)))
    assert 2 < slope.mean() < 10 and slope.max() < 30


def test_geotiff_georeference_reads_back(tmp_path):
    p = tmp_path / "dem.tif"
    assert synth(["terrain", "65", "-o", str(p)]) == 0
    r = tinfit.read(p)
    assert r.transform == tinfit.Transform(500000.0, 4200000.0, 10.0, 10.0)
    geo = tifffile.TiffFile(p).pages.first.geotiff_tags
    assert int(geo["ProjectedCSTypeGeoKey"]) == 32610 and int(geo["GTModelTypeGeoKey"]) == 1
    # Chosen values, and a window: the transform keeps the raster's origin with the window's offset.
    p = tmp_path / "fine.tif"
    assert synth(["terrain", "65", "--pixel-size", "2", "--origin", "551000.5", "4183000.25", "--epsg", "32633", "-o", str(p)]) == 0
    r = tinfit.read(p, window=(10, 30, 5, 40))
    assert r.transform == tinfit.Transform(551000.5, 4183000.25, 2.0, 2.0, row0=10, col0=5)
    assert (r.transform.x(0), r.transform.y(0)) == (551010.5, 4182980.25)
    assert int(tifffile.TiffFile(p).pages.first.geotiff_tags["ProjectedCSTypeGeoKey"]) == 32633
    # Any field with a pixel size is a GeoTIFF; without one a plain TIFF, as before.
    p = tmp_path / "fbm.tif"
    assert synth(["fbm", "33", "--pixel-size", "30", "-o", str(p)]) == 0
    assert tinfit.read(p).transform == tinfit.Transform(500000.0, 4200000.0, 30.0, 30.0)
    assert synth(["fbm", "33", "-o", str(p)]) == 0
    r = tinfit.read(p)
    assert r.transform is None
    np.testing.assert_array_equal(r.z, hf.fbm(33))


def test_existing_command_lines_still_work(tmp_path):
    p = tmp_path / "dem.exr"
    assert synth(["fbm", "33", "-o", str(p)]) == 0
    np.testing.assert_array_equal(tinfit.read(p).z, hf.fbm(33))
    p = tmp_path / "big.exr"
    assert synth(["value-fbm", "40", "--tile", "16", "--seed", "2", "-o", str(p)]) == 0
    np.testing.assert_array_equal(tinfit.read(p).z, hf.value_fbm_window(0, 40, 0, 40, seed=2))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["ridged", "33", "--beta", "3"], "--beta does not apply to ridged (it takes --relief)"),
        (["flat", "33", "--relief", "3"], "--relief does not apply to flat (it takes no knob)"),
        (["terrain", "33", "--relief", "0"], "--relief must be a finite number above 0"),
        (["terrain", "33", "--rolloff", "nan"], "--rolloff must be a finite number above 0"),
        (["fbm", "33", "--epsg", "32610"], "--origin and --epsg need a pixel size"),
        (["terrain", "33", "--pixel-size", "-2"], "--pixel-size must be a finite number above 0"),
        (["terrain", "33", "--epsg", "70000"], "--epsg must be a code from 1 to 65535"),
        (["terrain", "1"], "size must be at least 2"),
    ],
)
def test_bad_knobs_are_one_line_errors(tmp_path, capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        synth([*argv, "-o", str(tmp_path / "z.npy")])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "z.npy").exists()


def test_help_shows_every_knob_with_its_default(capsys):
    with pytest.raises(SystemExit):
        synth(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    for text in ("--relief R", "terrain 250", "fbm 1000", "--beta B", "fbm 3; terrain 4", "--rolloff L", "terrain none",
                 "--pixel-size D", "terrain 10", "default 500000 4200000", "default 32610", "--seed SEED", "(default 0)"):
        assert text in out, text


def test_readme_quick_start_keeps_under_a_tenth_of_the_samples(tmp_path, monkeypatch):
    """The README's first command, as written (its data_synth and tinfit parts), on the full
    1025² field: a real fit, about a second."""
    quick_start = README.read_text(encoding="utf-8").split("## Quick start", 1)[1].split("\n## ", 1)[0]
    line = next(x for x in quick_start.splitlines() if "python -m data_synth" in x)
    synth_args = shlex.split(re.search(r"python -m data_synth ([^&|;)]*)", line).group(1))
    fit_args = shlex.split(re.search(r"&& tinfit ([^&|;)]*)", line).group(1))
    assert synth_args[:2] == ["terrain", "1025"] and "--report" in fit_args
    monkeypatch.chdir(tmp_path)  # the command's paths are relative
    assert synth(synth_args) == 0
    r = subprocess.run([sys.executable, "-m", "tinfit.cli", *fit_args], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    report = json.loads(Path(fit_args[fit_args.index("--report") + 1]).read_text())
    tol = float(fit_args[fit_args.index("--tol") + 1])
    assert 0.5 <= tol <= 2.0 and report["max_error"] <= tol
    assert report["valid_samples"] == 1025 * 1025
    assert report["vertices"] <= 0.10 * report["valid_samples"]
