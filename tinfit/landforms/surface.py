"""The filtered surface the features are read from, its ridge-ness, and the noise they must beat.

- ``smooth``: Gaussian by normalised convolution (nodata samples carry no weight, so they never
  bleed into their neighbours) or Wiener (``scipy.signal.wiener``, after filling nodata with the
  nearest valid height). The raster's edge is padded by odd reflection (2·z_edge − z_inside),
  which continues planes exactly: a slope that runs into the edge is not bent into a false crest.
- ``ridge_ness``: the height of the filtered surface above its own Gaussian mean at scale
  ``3·sigma`` (a difference of Gaussians, the topographic position index): positive on crests,
  negative in valleys, zero on planes.
- ``noise_sigma``: Immerkær's estimate of white noise (the 3×3 difference of Laplacians, blind to
  planes), robust by the median, over the 3×3 windows of valid samples only.
- ``noise_gain``: the standard deviation an operator leaves of unit white noise, measured by
  running the very same operator over a fixed white-noise patch — exact for the Gaussian, and the
  honest figure for the (data-dependent) Wiener filter too;
- ``mean_slope``, ``quantize``: the mean gradient the default ridge strength scales with, and the
  rounding that keeps a flat a plateau.

The Gaussian, the noise estimate, the mean slope and the rounding run in the Rust core
(``tinfit_core::landforms::surface``), computed as scipy and numpy computed them — the same
kernel (built here, by numpy, as scipy builds it), the same sums in the same order — so the
features are the same to the last bit (the numpy implementation is kept in
``tests/landforms_reference/``). The padding is numpy's; the Wiener filter is scipy's.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from tinfit import _core
from tinfit.errors import TinfitError
from tinfit.io.nodata import fill_nodata

FILTERS = ("gaussian", "wiener", "none")
RIDGE_SCALE = 3.0  # ridge-ness compares the surface with its mean at RIDGE_SCALE·sigma


def wiener_window(sigma: float) -> int:
    """The odd box width whose variance matches a Gaussian of ``sigma``: √(12σ² + 1), at least 3."""
    w = int(round(math.sqrt(12.0 * sigma * sigma + 1.0)))
    w += 1 - w % 2
    return max(w, 3)


def _pad(a: np.ndarray, width: int) -> np.ndarray:
    return np.pad(a, width, mode="reflect", reflect_type="odd") if width else a


def kernel(sigma: float, radius: int) -> np.ndarray:
    """The 1-D Gaussian weights scipy's ``gaussian_filter`` uses for ``sigma`` and ``radius``
    (``scipy.ndimage._filters._gaussian_kernel1d``, order 0), computed the same way."""
    x = np.arange(-radius, radius + 1)
    phi = np.exp(-0.5 / (sigma * sigma) * x**2)
    return phi / phi.sum()


def _filter(zp: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``ndimage.gaussian_filter(zp, sigma, mode="nearest")[r:-r, r:-r]`` for scipy's weights."""
    return _core.landform_gaussian(np.ascontiguousarray(zp, dtype=np.float64), weights)


def gaussian(z: np.ndarray, valid: np.ndarray, sigma: float, *, subtract_from: np.ndarray | None = None) -> np.ndarray:
    """Gaussian smoothing where nodata has no weight; planes stay planes up to the raster's edge.
    With ``subtract_from``: ``subtract_from − smoothed`` (in the filter's own pass when every
    sample is valid)."""
    r = int(4.0 * sigma + 0.5)  # scipy's kernel radius for truncate=4
    weights = kernel(sigma, r)
    full = bool(valid.all())
    # Odd reflection needs a height at every edge sample: nodata takes its nearest valid one
    # (with zero weight below, so the value only shapes the reflection).
    zf = fill_nodata(z, valid)
    if full:
        kw = {} if subtract_from is None else {"subtract_from": np.ascontiguousarray(subtract_from, dtype=np.float64)}
        if r < min(zf.shape):  # one reflection: padded in the core, as numpy pads
            return _core.landform_gaussian(np.ascontiguousarray(zf, dtype=np.float64), weights, pad=True, **kw)
        return _core.landform_gaussian(np.ascontiguousarray(_pad(zf, r), dtype=np.float64), weights, **kw)
    zp = _pad(zf, r)
    wp = np.pad(valid.astype(np.float64), r, mode="reflect")  # a mask pads evenly
    num = _filter(zp * wp, weights)
    den = _filter(wp, weights)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = num / den
    out = np.where(valid, out, np.nan)
    return out if subtract_from is None else subtract_from - out


def wiener(z: np.ndarray, valid: np.ndarray, sigma: float, noise: float) -> np.ndarray:
    """``scipy.signal.wiener`` with a window matching ``sigma`` and the estimated noise power."""
    from scipy import signal


    size = wiener_window(sigma)
    zf = fill_nodata(z, valid)
    offset = float(np.mean(zf))  # local variances from E[z²] − E[z]² lose digits far from 0
    r = size // 2
    # A zero noise power would divide 0 by 0 on flat windows; the floor is far below any data.
    power = max(noise * noise, (1e-9 * (float(np.ptp(zf)) or 1.0)) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = signal.wiener(_pad(zf - offset, r), size, power)[r:-r, r:-r] + offset
    return np.where(valid, out, np.nan)


def smooth(z: np.ndarray, valid: np.ndarray, filter: str, sigma: float, noise: float) -> np.ndarray:
    """The filtered surface (float64, NaN on nodata)."""
    if filter == "gaussian":
        return gaussian(z, valid, sigma)
    if filter == "wiener":
        return wiener(z, valid, sigma, noise)
    if filter == "none":
        return np.where(valid, z, np.nan)
    raise TinfitError(f"filter: expected one of {', '.join(FILTERS)}, got {filter!r}")


def ridge_ness(f: np.ndarray, valid: np.ndarray, sigma: float) -> np.ndarray:
    """Height above the Gaussian mean at scale RIDGE_SCALE·sigma (NaN on nodata)."""
    if valid.all():
        return gaussian(f, valid, RIDGE_SCALE * sigma, subtract_from=f)
    return f - gaussian(np.where(valid, f, 0.0), valid, RIDGE_SCALE * sigma)


def noise_sigma(z: np.ndarray, valid: np.ndarray) -> float:
    """Standard deviation of the white noise in ``z`` (Immerkær 1996, median form): the 3×3
    difference of Laplacians (‖·‖ = 6) over the windows of valid samples, |·|'s median × 1.4826 / 6.
    Nodata heights are never read; the heights are taken as float64."""
    return float(_core.landform_noise(_f64(z), _bool(valid)))


def mean_slope(f: np.ndarray, valid: np.ndarray) -> float:
    """Mean |∇f| (central differences) over the valid samples whose 8 neighbours are valid, 0
    if there are none."""
    return float(_core.landform_mean_slope(_f64(f), _bool(valid)))


def quantize(f: np.ndarray, quantum: float) -> np.ndarray:
    """``np.round(f / quantum) * quantum`` (half to even), written into ``f`` when it is a
    C-contiguous float64 array (else into a copy); returns the result."""
    out = f if f.dtype == np.float64 and f.flags.c_contiguous and f.flags.writeable else np.ascontiguousarray(f, dtype=np.float64).copy()
    _core.landform_quantize(out, float(quantum))
    return out


def _f64(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _bool(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=bool)


@functools.lru_cache(maxsize=64)
def noise_gain(filter: str, sigma: float) -> tuple[float, float]:
    """(σ of the filtered surface, σ of its ridge-ness) per unit of white noise in the input
    (a fixed patch: the same figures every time, so they are kept)."""
    rng = np.random.default_rng(20240604)
    n = min(max(96, int(24 * RIDGE_SCALE * sigma)), 512)
    z = rng.standard_normal((n, n))
    valid = np.ones(z.shape, bool)
    f = smooth(z, valid, filter, sigma, 1.0)
    t = ridge_ness(f, valid, sigma)
    core = (slice(n // 4, n - n // 4),) * 2  # away from the padded edge
    return float(np.std(f[core])), float(np.std(t[core]))
