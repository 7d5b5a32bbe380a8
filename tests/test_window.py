"""``tinfit.Window``, the one window convention: rows row0 … row1 − 1 and columns col0 … col1 − 1
(half-open, like slices). Its edges, its conversions, what ``read`` makes of it, and the one-line
errors for windows that hold no sample or lie outside the raster."""

import itertools
import os
import subprocess
import sys

import numpy as np
import pytest

import tinfit
from inprocess import cli
from tinfit import Window
from tinfit.tiles.plan import plan


def test_a_window_is_half_open_like_a_slice():
    w = Window(2, 5, 1, 4)
    z = np.arange(60).reshape(6, 10)
    assert w.shape == (3, 3) == z[w.slices].shape
    assert z[w.slices][0, 0] == z[2, 1] and z[w.slices][-1, -1] == z[4, 3]
    assert w.offset == (2, 1)
    assert w.span == (2.0, 4.0, 1.0, 3.0)  # the grid coordinates its samples cover
    assert w.first_last() == [2, 4, 1, 3]  # the manifest's record: first and last row and column
    assert Window.from_first_last(w.first_last()) == w
    assert Window.whole((6, 10)) == Window(0, 6, 0, 10) == Window.at((0, 0), (6, 10))
    assert Window.at((2, 1), (3, 3)) == w
    # One sample is a window; a window is a value: equal, hashable, immutable.
    assert Window(4, 5, 9, 10).shape == (1, 1)
    assert {Window(0, 2, 0, 2), Window(0, 2, 0, 2)} == {Window(0, 2, 0, 2)}
    with pytest.raises(AttributeError):
        w.row0 = 0


def test_the_repr_and_the_description_say_which_samples():
    w = Window(48, 97, 0, 49)
    assert repr(w) == "<Window rows 48:97, cols 0:49 (49×49 samples)>"
    assert w.describe() == "rows 48–96, columns 0–48"


@pytest.mark.parametrize(
    "value",
    [(0, 2, 0, 2), [0, 2, 0, 2], np.array([0, 2, 0, 2]), (np.int64(0), np.int32(2), 0, 2), (0.0, 2.0, 0, 2)],
)
def test_of_takes_a_half_open_tuple_list_or_array(value):
    assert Window.of(value) == Window(0, 2, 0, 2)
    w = Window(1, 3, 1, 3)
    assert Window.of(w) is w


@pytest.mark.parametrize(
    "value, message",
    [
        ((5, 5, 0, 2), "holds no samples"),
        ((0, 2, 3, 3), "holds no samples"),
        ((4, 2, 0, 2), "holds no samples"),
        ((-1, 2, 0, 2), "starts before the raster's first sample"),
        ((0, 2, -3, 2), "starts before the raster's first sample"),
        ((0, 2.5, 0, 2), "row1 is a whole number of samples, got 2.5"),
        ((0, 2, "a", 2), "col0 is a whole number of samples"),
        ((True, 2, 0, 2), "row0 is a whole number of samples, got True"),
        ((0, 2, 0, float("nan")), "col1 is a whole number of samples"),
        ((0, 2, 0), r"expected a Window or \(row0, row1, col0, col1\)"),
        ((0, 2, 0, 2, 4), r"expected a Window or \(row0, row1, col0, col1\)"),
        ("0202", r"expected a Window or \(row0, row1, col0, col1\)"),
        (None, r"expected a Window or \(row0, row1, col0, col1\)"),
        (7, r"expected a Window or \(row0, row1, col0, col1\)"),
    ],
)
def test_invalid_windows_are_one_line_errors_naming_window(value, message):
    with pytest.raises(tinfit.TinfitError, match=f"^window: {message}") as info:
        Window.of(value)
    assert "\n" not in str(info.value)


def test_grow_gives_a_halo_and_margins_tell_it_back():
    w = Window(10, 20, 30, 40)
    assert w.grow(2) == Window(8, 22, 28, 42)
    assert w.grow(1, 2, 3, 4) == Window(9, 22, 27, 44)
    assert w.grow(1, 2, 3, 4).margins(w) == (1, 2, 3, 4)
    assert w.grow(0) == w
    # Within a raster, the halo stops at its edges (the border rule's band at a raster's edge).
    assert Window(0, 5, 3, 8).grow(4, within=(6, 9)) == Window(0, 6, 0, 9)
    assert Window(0, 5, 3, 8).grow(4, within=(6, 9)).margins(Window(0, 5, 3, 8)) == (0, 1, 3, 1)
    with pytest.raises(tinfit.TinfitError, match="starts before the raster's first sample"):
        Window(0, 5, 3, 8).grow(1)
    with pytest.raises(tinfit.TinfitError, match="grow takes one number, or four"):
        w.grow(1, 2)
    # A negative halo shrinks; one that leaves nothing is the empty-window error.
    assert w.grow(-1) == Window(11, 19, 31, 39)
    with pytest.raises(tinfit.TinfitError, match="holds no samples"):
        w.grow(-5)
    with pytest.raises(tinfit.TinfitError, match="does not lie inside"):
        w.margins(w.grow(1))


def test_contains_fits_and_relative_to():
    w = Window(10, 20, 30, 40)
    assert w.contains(w) and w.contains(Window(10, 11, 39, 40)) and not w.contains(Window(9, 11, 30, 31))
    assert w.contains((10, 30)) and w.contains((19, 39)) and not w.contains((20, 39)) and not w.contains((19, 40))
    assert w.fits((20, 40)) and not w.fits((19, 40)) and not w.fits((20, 39))
    with pytest.raises(tinfit.TinfitError, match=r"contains takes a Window or a sample \(row, column\)"):
        w.contains((10, 20, 30, 40))  # a window is a Window: a plain 4-tuple would be ambiguous here
    inner = Window(12, 15, 31, 33)
    assert inner.relative_to(w) == Window(2, 5, 1, 3)
    z = np.arange(50 * 50).reshape(50, 50)
    np.testing.assert_array_equal(z[w.slices][inner.relative_to(w).slices], z[inner.slices])
    with pytest.raises(tinfit.TinfitError, match="does not lie inside"):
        w.relative_to(inner)


def test_conversions_agree_on_every_small_window():
    h, w = 5, 4
    z = np.arange(h * w).reshape(h, w)
    for r0, r1, c0, c1 in itertools.product(range(h + 1), range(h + 1), range(w + 1), range(w + 1)):
        if r1 <= r0 or c1 <= c0:
            with pytest.raises(tinfit.TinfitError):
                Window(r0, r1, c0, c1)
            continue
        win = Window(r0, r1, c0, c1)
        assert z[win.slices].shape == win.shape
        assert Window.from_first_last(win.first_last()) == win == Window.at(win.offset, win.shape)
        first_row, last_row, first_col, last_col = win.first_last()
        assert z[first_row, first_col] == z[win.slices][0, 0] and z[last_row, last_col] == z[win.slices][-1, -1]
        assert all(win.contains((r, c)) == (r0 <= r < r1 and c0 <= c < c1) for r in range(h + 1) for c in range(w + 1))
        grown = win.grow(1, within=(h, w))
        assert grown.contains(win) and grown.fits((h, w))
        assert grown.margins(win) == (min(1, r0), min(1, h - r1), min(1, c0), min(1, w - c1))


@pytest.mark.parametrize("h, w, size", [(66, 10, 32), (2, 2, 2), (33, 65, 32), (97, 130, 7)])
def test_tile_windows_cover_the_raster_and_share_one_row_or_column(h, w, size):
    tiles = plan(h, w, size)
    count = np.zeros((h, w), dtype=int)
    for t in tiles:
        assert t.window.fits((h, w)) and min(t.window.shape) >= 2
        count[t.window.slices] += 1
    assert count.min() == 1  # every sample in some tile
    by_pos = {(t.row, t.col): t.window for t in tiles}
    for (i, j), win in by_pos.items():
        if (i + 1, j) in by_pos:
            assert by_pos[(i + 1, j)].row0 == win.row1 - 1  # the shared row
        if (i, j + 1) in by_pos:
            assert by_pos[(i, j + 1)].col0 == win.col1 - 1  # the shared column


# --- read() -------------------------------------------------------------------------------------


@pytest.fixture
def dem(tmp_path):
    z = np.arange(7 * 9, dtype=np.float32).reshape(7, 9)
    p = tmp_path / "dem.npy"
    np.save(p, z)
    return p, z


def test_read_takes_a_window_or_the_same_half_open_tuple(dem):
    p, z = dem
    a = tinfit.read(p, window=Window(2, 5, 1, 8))
    b = tinfit.read(p, window=(2, 5, 1, 8))
    np.testing.assert_array_equal(a.z, z[2:5, 1:8])
    np.testing.assert_array_equal(a.z, b.z)
    assert a.window == b.window == Window(2, 5, 1, 8)
    assert a.offset == (2, 1) and a.shape_full == (7, 9)
    assert tinfit.read(p).window == Window.whole((7, 9))
    assert tinfit.read(p, window=Window.whole((7, 9))).z.shape == (7, 9)


@pytest.mark.parametrize(
    "window, message",
    [
        ((0, 8, 0, 2), "dem.npy: window rows 0–7, columns 0–1 lies outside its 7×9 samples"),
        (Window(6, 8, 0, 2), "dem.npy: window rows 6–7, columns 0–1 lies outside its 7×9 samples"),
        ((0, 2, 8, 10), "lies outside its 7×9 samples"),
        ((3, 3, 0, 2), "^window: holds no samples"),
        ((0, 2, 0, 2.5), "^window: col1 is a whole number of samples"),
        ((0, 2, 0), "^window: expected a Window or"),
    ],
)
def test_read_refuses_a_window_it_cannot_read_in_one_line(dem, window, message):
    p, _ = dem
    with pytest.raises(tinfit.TinfitError, match=message) as info:
        tinfit.read(p, window=window)
    assert "\n" not in str(info.value)


def test_a_one_sample_window_reads_and_then_fails_as_too_small(dem):
    p, _ = dem
    with pytest.raises(tinfit.TinfitError, match="expected a raster of at least 2×2 samples, got 1×1"):
        tinfit.read(p, window=Window(3, 4, 3, 4))


def test_a_bad_window_from_a_script_is_one_line_not_a_traceback(dem):
    """The library's errors are one line; a script that lets one escape shows Python's traceback,
    the CLI never does: ``tinfit preview`` computes its window and reads it without one."""
    p, _ = dem
    code = "import sys, tinfit\ntry:\n    tinfit.read(sys.argv[1], window=(5, 5, 0, 2))\nexcept tinfit.TinfitError as e:\n    print(e)\n"
    r = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True, env={**os.environ})
    assert r.returncode == 0 and r.stdout.strip() == "window: holds no samples (rows 5:5, cols 0:2; row1 > row0 and col1 > col0, half-open)"


def test_preview_of_a_mesh_along_the_dems_last_row_and_column_reads_two_samples_inside(tmp_path):
    """The window under a mesh holds two samples a side at least, inside the DEM, even for a
    sliver of a mesh on its last row and column (it used to reach past the raster there)."""
    pytest.importorskip("matplotlib")
    z = np.arange(8 * 6, dtype=np.float64).reshape(8, 6)
    np.save(tmp_path / "dem.npy", z)
    # Sample (r, c) lies at x = c, y = 7 − r: a thin triangle at the bottom-right corner.
    mesh = tmp_path / "m.obj"
    mesh.write_text("# tinfit_tol 1\nv 5 0 47\nv 5 1e-9 47\nv 5.0000001 0 47\nf 1 3 2\n")
    r = cli("preview", mesh, "--dem", tmp_path / "dem.npy", "--tol", 1, "-o", tmp_path / "p.png")
    assert r.returncode == 0, r.stderr
    assert "rows 6–7, columns 4–5" in r.stderr
