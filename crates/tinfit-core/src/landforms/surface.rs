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

use super::grid::{pairwise_sum, Grid};

/// σ / median|x| of a normal variable.
const MAD: f64 = 1.482602218505602;

/// Per row r of the raster's inside (1 ≤ r < h − 1), the samples c whose 3×3 window is all
/// valid: `f(r, whole, out)` pushes row r's values (`whole[c]`: the window around (r, c) is
/// valid; None: all of the row's are), in row-major order; the rows' lists, computed on all
/// threads.
fn over_whole_windows(valid: &[bool], g: Grid, f: impl Fn(usize, Option<&[bool]>, &mut Vec<f64>) + Sync) -> Vec<Vec<f64>> {
    use rayon::prelude::*;
    if g.h < 3 || g.w < 3 {
        return Vec::new();
    }
    let everywhere = valid.iter().all(|&v| v);
    (1..g.h - 1)
        .into_par_iter()
        .map(|r| {
            let mut out = Vec::with_capacity(g.w - 2);
            if everywhere {
                f(r, None, &mut out);
            } else {
                let v = |rr: usize, c: usize| valid[rr * g.w + c];
                let col: Vec<bool> = (0..g.w).map(|c| v(r - 1, c) && v(r, c) && v(r + 1, c)).collect();
                let whole: Vec<bool> = (0..g.w).map(|c| c > 0 && c + 1 < g.w && col[c - 1] && col[c] && col[c + 1]).collect();
                f(r, Some(&whole), &mut out);
            }
            out
        })
        .collect()
}

/// Standard deviation of the white noise in `z` (Immerkær 1996, median form); heights of
/// nodata samples are never read. 0 on rasters narrower than 3 samples or without a valid window.
pub fn noise_sigma(z: &[f64], valid: &[bool], g: Grid) -> f64 {
    let rows = over_whole_windows(valid, g, |r, whole, out| super::grid::simd!(noise_row(z, g.w, r, whole, out)));
    match median(&rows) {
        Some(m) => MAD * m / 6.0,
        None => 0.0,
    }
}

/// |response| of [`noise_sigma`]'s kernel along row r, where the window is valid.
#[inline(always)]
fn noise_row(z: &[f64], w: usize, r: usize, whole: Option<&[bool]>, out: &mut Vec<f64>) {
    const M: [[f64; 3]; 3] = [[1.0, -2.0, 1.0], [-2.0, 4.0, -2.0], [1.0, -2.0, 1.0]]; // ‖M‖ = 6
                                                                                      // scipy.ndimage.correlate: the weights in row-major order, summed from 0, for the whole
                                                                                      // row at once (so it vectorises), then kept where the window is valid.
    let mut t = vec![0.0f64; w - 2];
    for (i, mrow) in M.iter().enumerate() {
        let zr = &z[(r + i - 1) * w..(r + i) * w];
        for (j, &m) in mrow.iter().enumerate() {
            for (tc, &v) in t.iter_mut().zip(&zr[j..j + w - 2]) {
                *tc += v * m;
            }
        }
    }
    match whole {
        None => out.extend(t.iter().map(|v| v.abs())),
        Some(whole) => out.extend(t.iter().zip(&whole[1..w - 1]).filter(|&(_, &ok)| ok).map(|(v, _)| v.abs())),
    }
}

/// np.median of values ≥ 0 given in parts (NaN makes it NaN; None if there are none): the
/// middle value, or the mean of the two middle ones. Non-negative floats order as their bits
/// do, so a histogram of the top 16 bits finds the buckets of the middle ones, and only those
/// are sorted.
fn median(parts: &[Vec<f64>]) -> Option<f64> {
    use rayon::prelude::*;
    let n: usize = parts.iter().map(Vec::len).sum();
    if n == 0 {
        return None;
    }
    if parts.par_iter().any(|p| p.iter().any(|x| x.is_nan())) {
        return Some(f64::NAN);
    }
    const SHIFT: u32 = 48;
    let hist = parts
        .par_iter()
        .fold(
            || vec![0usize; 1 << 16],
            |mut h, p| {
                p.iter().for_each(|x| h[(x.to_bits() >> SHIFT) as usize] += 1);
                h
            },
        )
        .reduce(
            || vec![0usize; 1 << 16],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                a
            },
        );
    // The k-th smallest (0-based): its bucket and its rank within the bucket.
    let locate = |k: usize| {
        let mut below = 0;
        for (b, &c) in hist.iter().enumerate() {
            if below + c > k {
                return (b as u64, k - below);
            }
            below += c;
        }
        (hist.len() as u64 - 1, 0)
    };
    let kth = |k: usize| {
        let (bucket, rank) = locate(k);
        let mut v: Vec<u64> = parts.iter().flatten().map(|x| x.to_bits()).filter(|&b| b >> SHIFT == bucket).collect();
        let (_, &mut x, _) = v.select_nth_unstable(rank);
        f64::from_bits(x)
    };
    let hi = kth(n / 2);
    if n % 2 == 1 {
        return Some(hi);
    }
    Some((kth(n / 2 - 1) + hi) / 2.0)
}

/// `np.round(f / quantum) * quantum` (round half to even: below 2^52, adding and taking away
/// 2^52 rounds |x| so; rint is odd, and larger floats are integers already).
pub fn quantize(f: &mut [f64], quantum: f64) {
    use rayon::prelude::*;
    const BIG: f64 = 4503599627370496.0; // 2^52
    f.par_chunks_mut(1 << 14).for_each(|part| {
        for v in part.iter_mut() {
            let x = *v / quantum;
            let a = x.abs();
            let r = if a < BIG { ((a + BIG) - BIG).copysign(x) } else { x };
            *v = r * quantum;
        }
    });
}

/// Mean of |∇f| (central differences of f) over the valid samples whose 8 neighbours are
/// valid; 0 if there are none.
pub fn mean_slope(f: &[f64], valid: &[bool], g: Grid) -> f64 {
    use rayon::prelude::*;
    if g.h < 3 || g.w < 3 {
        return 0.0;
    }
    let w = g.w;
    let slope = |i: usize| {
        let gy = (f[i + w] - f[i - w]) / 2.0;
        let gx = (f[i + 1] - f[i - 1]) / 2.0;
        gx.hypot(gy)
    };
    let s = if valid.iter().all(|&v| v) {
        // Every inside sample counts: each row's slopes go straight to their place.
        let mut s = vec![0.0; (g.h - 2) * (w - 2)];
        s.par_chunks_mut(w - 2).enumerate().for_each(|(k, out)| {
            let r = k + 1;
            out.iter_mut().enumerate().for_each(|(j, o)| *o = slope(r * w + j + 1));
        });
        s
    } else {
        let rows = over_whole_windows(valid, g, |r, whole, out| {
            out.extend((1..w - 1).filter(|&c| whole.is_none_or(|v| v[c])).map(|c| slope(r * w + c)));
        });
        rows.concat()
    };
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
    gaussian_from(x, ph, pw, weights, None)
}

/// [`gaussian`], or with `from` (of the output's size), `from − gaussian` (the subtraction
/// numpy did after it).
pub fn gaussian_from(x: &[f64], ph: usize, pw: usize, weights: &[f64], from: Option<&[f64]>) -> Vec<f64> {
    use rayon::prelude::*;
    let r = weights.len() / 2;
    let (h, w) = (ph.saturating_sub(2 * r), pw.saturating_sub(2 * r));
    let mut out = vec![0.0; h * w];
    if h == 0 || w == 0 || x.len() != ph * pw || from.is_some_and(|f| f.len() != h * w) {
        return out;
    }
    out.par_chunks_mut(w).enumerate().for_each_init(
        || vec![0.0; pw],
        |col, (i, row)| {
            super::grid::simd!(gaussian_row(x, pw, weights, i, col, row));
            if let Some(f) = from {
                row.iter_mut().zip(&f[i * w..(i + 1) * w]).for_each(|(o, &v)| *o = v - *o);
            }
        },
    );
    out
}

/// `np.pad(x, r, mode="reflect", reflect_type="odd")` of an `h × w` raster, for r < h and
/// r < w (one reflection; numpy reflects again for wider pads): down the columns first, then
/// along the rows of the result, each padded sample 2·edge − mirror, as numpy computes it.
pub fn odd_pad(x: &[f64], h: usize, w: usize, r: usize) -> Option<Vec<f64>> {
    use rayon::prelude::*;
    if r >= h || r >= w || x.len() != h * w {
        return None;
    }
    let pw = w + 2 * r;
    let mut p = vec![0.0; pw * (h + 2 * r)];
    p.par_chunks_mut(pw).enumerate().for_each(|(pr, row)| {
        // Padded row pr holds raster row pr − r, or its odd reflection about the edge row.
        let mid = &mut row[r..r + w];
        if pr < r {
            let (edge, mirror) = (&x[..w], &x[(r - pr) * w..(r - pr + 1) * w]);
            mid.iter_mut().zip(edge.iter().zip(mirror)).for_each(|(o, (&e, &m))| *o = 2.0 * e - m);
        } else if pr >= r + h {
            let k = pr - (r + h - 1);
            let (edge, mirror) = (&x[(h - 1) * w..h * w], &x[(h - 1 - k) * w..(h - k) * w]);
            mid.iter_mut().zip(edge.iter().zip(mirror)).for_each(|(o, (&e, &m))| *o = 2.0 * e - m);
        } else {
            mid.copy_from_slice(&x[(pr - r) * w..(pr - r + 1) * w]);
        }
        for k in 1..=r {
            row[r - k] = 2.0 * row[r] - row[r + k];
            row[r + w - 1 + k] = 2.0 * row[r + w - 1] - row[r + w - 1 - k];
        }
    });
    Some(p)
}

/// Output row `i` of [`gaussian`]: down the columns into `col` (padded row i + r and the pairs
/// around it, the farthest first), then along it into `row`.
#[inline(always)]
fn gaussian_row(x: &[f64], pw: usize, weights: &[f64], i: usize, col: &mut [f64], row: &mut [f64]) {
    let r = weights.len() / 2;
    let w = row.len();
    let centre = &x[(i + r) * pw..(i + r + 1) * pw];
    col.iter_mut().zip(centre).for_each(|(c, &v)| *c = v * weights[r]);
    for t in (1..=r).rev() {
        let (above, below) = (&x[(i + r - t) * pw..][..pw], &x[(i + r + t) * pw..][..pw]);
        let wt = weights[r - t];
        for ((c, &a), &b) in col.iter_mut().zip(above).zip(below) {
            *c += (a + b) * wt;
        }
    }
    row.iter_mut().zip(&col[r..r + w]).for_each(|(o, &v)| *o = v * weights[r]);
    for t in (1..=r).rev() {
        let (left, right) = (&col[r - t..r - t + w], &col[r + t..r + t + w]);
        let wt = weights[r - t];
        for ((o, &a), &b) in row.iter_mut().zip(left).zip(right) {
            *o += (a + b) * wt;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kernel(sigma: f64, r: usize) -> Vec<f64> {
        let phi: Vec<f64> = (0..=2 * r).map(|k| (-0.5 / (sigma * sigma) * ((k as f64 - r as f64).powi(2))).exp()).collect();
        let sum: f64 = phi.iter().sum();
        phi.iter().map(|p| p / sum).collect()
    }

    #[test]
    fn odd_padding_continues_planes_and_the_filter_keeps_them() {
        let (h, w) = (9, 11);
        let plane: Vec<f64> = (0..h * w).map(|i| 3.0 * (i / w) as f64 - 2.0 * (i % w) as f64 + 0.5).collect();
        let r = 4;
        let p = odd_pad(&plane, h, w, r).unwrap();
        let pw = w + 2 * r;
        for pr in 0..h + 2 * r {
            for pc in 0..pw {
                assert_eq!(p[pr * pw + pc], 3.0 * (pr as f64 - r as f64) - 2.0 * (pc as f64 - r as f64) + 0.5);
            }
        }
        assert!(odd_pad(&plane, h, w, 9).is_none());
        let out = gaussian(&p, h + 2 * r, pw, &kernel(1.0, r));
        for (o, v) in out.iter().zip(&plane) {
            assert!((o - v).abs() < 1e-9);
        }
    }

    #[test]
    fn the_avx2_copy_and_the_plain_one_filter_alike() {
        let (ph, pw) = (30, 41);
        let x: Vec<f64> = (0..ph * pw).map(|i| ((i * 7919) % 1013) as f64 * 0.37 - 100.0).collect();
        let weights = kernel(1.7, 7);
        let out = gaussian(&x, ph, pw, &weights);
        let w = pw - 14;
        let mut col = vec![0.0; pw];
        for i in 0..ph - 14 {
            let mut row = vec![0.0; w];
            gaussian_row(&x, pw, &weights, i, &mut col, &mut row);
            assert_eq!(&out[i * w..(i + 1) * w], &row[..]);
        }
    }

    #[test]
    fn rounding_is_half_to_even_and_keeps_the_sign_of_zero() {
        let mut v = vec![-2.5, -1.5, -0.5, 0.5, 1.5, 2.5, -0.2, 4503599627370497.0, f64::INFINITY];
        quantize(&mut v, 1.0);
        assert_eq!(v[..7], [-2.0, -2.0, -0.0, 0.0, 2.0, 2.0, -0.0]);
        assert!(v[6].is_sign_negative());
        assert_eq!(v[7], 4503599627370497.0);
        assert_eq!(v[8], f64::INFINITY);
    }

    #[test]
    fn the_median_of_parts_is_numpys() {
        assert_eq!(median(&[vec![3.0, 1.0], vec![2.0]]), Some(2.0));
        assert_eq!(median(&[vec![4.0, 1.0], vec![], vec![2.0, 3.0]]), Some(2.5));
        assert_eq!(median(&[vec![], vec![]]), None);
        assert!(median(&[vec![1.0, f64::NAN]]).unwrap().is_nan());
        // Many values in one bucket of the histogram.
        let v: Vec<f64> = (0..1001).map(|i| 1.0 + i as f64 * 1e-12).collect();
        assert_eq!(median(std::slice::from_ref(&v)), Some(v[500]));
    }
}
