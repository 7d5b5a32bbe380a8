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
  honest figure for the (data-dependent) Wiener filter too.
"""

from __future__ import annotations

import math

import numpy as np

from tinfit.errors import TinfitError
from tinfit.io.nodata import fill_nodata

FILTERS = ("gaussian", "wiener", "none")
RIDGE_SCALE = 3.0  # ridge-ness compares the surface with its mean at RIDGE_SCALE·sigma
_MAD = 1.482602218505602  # σ / median|x| of a normal variable


def wiener_window(sigma: float) -> int:
    """The odd box width whose variance matches a Gaussian of ``sigma``: √(12σ² + 1), at least 3."""
    w = int(round(math.sqrt(12.0 * sigma * sigma + 1.0)))
    w += 1 - w % 2
    return max(w, 3)


def _pad(a: np.ndarray, width: int) -> np.ndarray:
    return np.pad(a, width, mode="reflect", reflect_type="odd") if width else a


def gaussian(z: np.ndarray, valid: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing where nodata has no weight; planes stay planes up to the raster's edge."""
    from scipy import ndimage


    r = int(4.0 * sigma + 0.5)  # scipy's kernel radius for truncate=4
    full = bool(valid.all())
    # Odd reflection needs a height at every edge sample: nodata takes its nearest valid one
    # (with zero weight below, so the value only shapes the reflection).
    zp = _pad(fill_nodata(z, valid), r)
    if full:
        out = ndimage.gaussian_filter(zp, sigma, mode="nearest")
    else:
        wp = np.pad(valid.astype(np.float64), r, mode="reflect")  # a mask pads evenly
        num = ndimage.gaussian_filter(zp * wp, sigma, mode="nearest")
        den = ndimage.gaussian_filter(wp, sigma, mode="nearest")
        with np.errstate(invalid="ignore", divide="ignore"):
            out = num / den
    if r:
        out = out[r : out.shape[0] - r, r : out.shape[1] - r]
    return out if full else np.where(valid, out, np.nan)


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
    return f - gaussian(np.where(valid, f, 0.0), valid, RIDGE_SCALE * sigma)


def noise_sigma(z: np.ndarray, valid: np.ndarray) -> float:
    """Standard deviation of the white noise in ``z`` (Immerkær 1996, median form)."""
    from scipy import ndimage

    if min(z.shape) < 3:
        return 0.0
    m = np.array([[1.0, -2.0, 1.0], [-2.0, 4.0, -2.0], [1.0, -2.0, 1.0]])  # ‖m‖ = 6
    zf = np.where(valid, z, 0.0)
    resp = ndimage.correlate(zf, m, mode="nearest")[1:-1, 1:-1]
    whole = ndimage.minimum_filter(valid, size=3, mode="constant", cval=False)[1:-1, 1:-1]
    resp = np.abs(resp[whole])
    if resp.size == 0:
        return 0.0
    return float(_MAD * np.median(resp) / 6.0)


def noise_gain(filter: str, sigma: float) -> tuple[float, float]:
    """(σ of the filtered surface, σ of its ridge-ness) per unit of white noise in the input."""
    rng = np.random.default_rng(20240604)
    n = min(max(96, int(24 * RIDGE_SCALE * sigma)), 512)
    z = rng.standard_normal((n, n))
    valid = np.ones(z.shape, bool)
    f = smooth(z, valid, filter, sigma, 1.0)
    t = ridge_ness(f, valid, sigma)
    core = (slice(n // 4, n - n // 4),) * 2  # away from the padded edge
    return float(np.std(f[core])), float(np.std(t[core]))
