//! The figures of the surface the features' defaults are derived from, computed as the numpy
//! implementation computed them (the same operations in the same order, so the same bits):
//!
//! - [`noise_sigma`]: Immerkær's estimate of white noise (the 3×3 difference of Laplacians,
//!   blind to planes), robust by the median, over the 3×3 windows of valid samples only;
//! - [`quantize`]: heights rounded to a multiple of a quantum (half to even);
//! - [`mean_slope`]: the mean gradient magnitude (central differences) over the samples whose
//!   8 neighbours are valid;
//! - [`gaussian`]: `scipy.ndimage.gaussian_filter` of a padded raster, cropped: the same
//!   symmetric correlation (centre, then the pairs of samples from the farthest in), down the
//!   columns and then along the rows, row by row on all threads.

use super::grid::{interior, pairwise_sum, Grid};

/// σ / median|x| of a normal variable.
const MAD: f64 = 1.482602218505602;

/// Standard deviation of the white noise in `z` (Immerkær 1996, median form); `z` holds 0 (or
/// anything finite) on nodata. 0 on rasters narrower than 3 samples or without a valid window.
pub fn noise_sigma(z: &[f64], valid: &[bool], g: Grid) -> f64 {
    if g.h < 3 || g.w < 3 {
        return 0.0;
    }
    const M: [[f64; 3]; 3] = [[1.0, -2.0, 1.0], [-2.0, 4.0, -2.0], [1.0, -2.0, 1.0]]; // ‖M‖ = 6
    let whole = interior(valid, g);
    let mut resp: Vec<f64> = Vec::new();
    for r in 1..g.h - 1 {
        for c in 1..g.w - 1 {
            if !whole[r * g.w + c] {
                continue;
            }
            // scipy.ndimage.correlate: the weights in row-major order, summed from 0.
            let mut t = 0.0;
            for (i, row) in M.iter().enumerate() {
                for (j, &m) in row.iter().enumerate() {
                    t += z[(r + i - 1) * g.w + c + j - 1] * m;
                }
            }
            resp.push(t.abs());
        }
    }
    if resp.is_empty() {
        return 0.0;
    }
    MAD * median(&mut resp) / 6.0
}

/// np.median: the middle value, or the mean of the two middle ones.
fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    let cmp = |a: &f64, b: &f64| a.total_cmp(b);
    let (_, &mut hi, _) = v.select_nth_unstable_by(n / 2, cmp);
    if n % 2 == 1 {
        return hi;
    }
    let lo = v[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo + hi) / 2.0
}

/// `np.round(f / quantum) * quantum` (round half to even).
pub fn quantize(f: &mut [f64], quantum: f64) {
    f.iter_mut().for_each(|v| *v = (*v / quantum).round_ties_even() * quantum);
}

/// Mean of |∇f| (central differences of f, 0 on nodata) over the valid samples whose 8
/// neighbours are valid; 0 if there are none.
pub fn mean_slope(f: &[f64], valid: &[bool], g: Grid) -> f64 {
    let inner = interior(valid, g);
    let at = |i: usize| if valid[i] { f[i] } else { 0.0 };
    let mut s = Vec::new();
    for (i, _) in inner.iter().enumerate().filter(|&(_, &v)| v) {
        let gy = (at(i + g.w) - at(i - g.w)) / 2.0;
        let gx = (at(i + 1) - at(i - 1)) / 2.0;
        s.push(gx.hypot(gy));
    }
    if s.is_empty() {
        0.0
    } else {
        pairwise_sum(&s) / s.len() as f64
    }
}

/// The Gaussian filter of `x` (`ph × pw`, padded by r = `weights.len() / 2` on every side)
/// with the symmetric kernel `weights` along both axes, cropped to the `(ph − 2r) × (pw − 2r)`
/// inside: what `scipy.ndimage.gaussian_filter(x, sigma)[r:-r, r:-r]` gives for the kernel
/// scipy builds for `sigma` (the crop never sees scipy's edge mode), to the last bit.
pub fn gaussian(x: &[f64], ph: usize, pw: usize, weights: &[f64]) -> Vec<f64> {
    use rayon::prelude::*;
    let r = weights.len() / 2;
    let (h, w) = (ph.saturating_sub(2 * r), pw.saturating_sub(2 * r));
    let mut out = vec![0.0; h * w];
    if h == 0 || w == 0 || x.len() != ph * pw {
        return out;
    }
    out.par_chunks_mut(w).enumerate().for_each_init(
        || vec![0.0; pw],
        |col, (i, row)| {
            // Down the columns: output row i is padded row i + r.
            let centre = &x[(i + r) * pw..(i + r + 1) * pw];
            col.iter_mut().zip(centre).for_each(|(c, &v)| *c = v * weights[r]);
            for t in (1..=r).rev() {
                let (above, below) = (&x[(i + r - t) * pw..][..pw], &x[(i + r + t) * pw..][..pw]);
                let wt = weights[r - t];
                for ((c, &a), &b) in col.iter_mut().zip(above).zip(below) {
                    *c += (a + b) * wt;
                }
            }
            // Along the row.
            row.iter_mut().zip(&col[r..r + w]).for_each(|(o, &v)| *o = v * weights[r]);
            for t in (1..=r).rev() {
                let (left, right) = (&col[r - t..r - t + w], &col[r + t..r + t + w]);
                let wt = weights[r - t];
                for ((o, &a), &b) in row.iter_mut().zip(left).zip(right) {
                    *o += (a + b) * wt;
                }
            }
        },
    );
    out
}
