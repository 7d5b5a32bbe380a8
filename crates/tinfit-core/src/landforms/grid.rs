//! The raster's shape, its neighbourhoods and connected components, and numpy's summation.

use crate::error::{Error, Result};

/// "No sample" in `u32` index arrays.
pub const NONE: u32 = u32::MAX;

/// An `h × w` raster: sample `(r, c)` is flat index `r·w + c`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid {
    pub w: usize,
    pub h: usize,
}

impl Grid {
    /// A raster of at least one sample and fewer than 2^32 − 1 (indices are `u32`, `NONE` apart).
    pub fn new(h: usize, w: usize) -> Result<Grid> {
        if h == 0 || w == 0 {
            return Err(Error::Raster(format!("expected a raster of at least 1×1 samples, got {h}×{w}")));
        }
        match h.checked_mul(w) {
            Some(n) if n < NONE as usize => Ok(Grid { w, h }),
            _ => Err(Error::Raster(format!("expected fewer than 2^32 − 1 samples, got {h}×{w}"))),
        }
    }

    #[inline(always)]
    pub fn len(&self) -> usize {
        self.w * self.h
    }

    #[inline(always)]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks that `n` values (named `name`) cover the raster.
    pub fn check(&self, name: &str, n: usize) -> Result<()> {
        if n == self.len() {
            Ok(())
        } else {
            Err(Error::Parameter(format!("{name}: expected {} values for a {}×{} raster, got {n}", self.len(), self.h, self.w)))
        }
    }

    /// The sample at `(r + dr, c + dc)` if it lies in the raster.
    #[inline(always)]
    pub fn step(&self, r: usize, c: usize, dr: isize, dc: isize) -> Option<usize> {
        let rr = r.checked_add_signed(dr)?;
        let cc = c.checked_add_signed(dc)?;
        (rr < self.h && cc < self.w).then_some(rr * self.w + cc)
    }
}

/// The 4 neighbours.
pub const FOUR: [(isize, isize); 4] = [(-1, 0), (0, -1), (0, 1), (1, 0)];
/// The 8 neighbours.
pub const EIGHT: [(isize, isize); 8] = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)];

/// Connected components of the samples where `mask` holds: labels 1, 2, … in the order of each
/// component's first sample (row-major, as `scipy.ndimage.label` numbers them), 0 elsewhere;
/// and the number of components. `nbrs`: [`FOUR`] or [`EIGHT`].
pub fn label(mask: &[bool], g: Grid, nbrs: &[(isize, isize)]) -> (Vec<u32>, u32) {
    let mut lab = vec![0u32; g.len()];
    let mut n = 0u32;
    let mut stack = Vec::new();
    for s in 0..g.len() {
        if !mask[s] || lab[s] != 0 {
            continue;
        }
        n += 1;
        lab[s] = n;
        stack.push(s);
        while let Some(v) = stack.pop() {
            let (r, c) = (v / g.w, v % g.w);
            for &(dr, dc) in nbrs {
                if let Some(u) = g.step(r, c, dr, dc) {
                    if mask[u] && lab[u] == 0 {
                        lab[u] = n;
                        stack.push(u);
                    }
                }
            }
        }
    }
    (lab, n)
}

/// Valid samples whose 8 neighbours all exist and are valid (`minimum_filter(valid, 3)` with a
/// nodata border).
pub fn interior(valid: &[bool], g: Grid) -> Vec<bool> {
    let mut out = vec![false; g.len()];
    if g.h < 3 || g.w < 3 {
        return out;
    }
    for r in 1..g.h - 1 {
        for c in 1..g.w - 1 {
            let i = r * g.w + c;
            out[i] = valid[i - g.w - 1..=i - g.w + 1].iter().chain(&valid[i - 1..=i + 1]).chain(&valid[i + g.w - 1..=i + g.w + 1]).all(|&v| v);
        }
    }
    out
}

/// The sum numpy's `np.add.reduce` computes over a contiguous float64 array (pairwise, with
/// eight accumulators in blocks of at most 128): the same value to the last bit, so that means
/// and lengths compare as the numpy implementation's did.
pub fn pairwise_sum(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        let mut res = 0.0;
        for &x in a {
            res += x;
        }
        res
    } else if n <= 128 {
        let mut r = [a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]];
        let mut i = 8;
        while i < n - n % 8 {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for &x in &a[i..] {
            res += x;
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        pairwise_sum(&a[..n2]) + pairwise_sum(&a[n2..])
    }
}

/// `np.add.reduceat` over one segment: its first element plus the pairwise sum of the rest.
pub fn reduceat_sum(a: &[f64]) -> f64 {
    match a.split_first() {
        Some((first, rest)) if !rest.is_empty() => *first + pairwise_sum(rest),
        Some((first, _)) => *first,
        None => 0.0,
    }
}

/// Orders floats as numpy's sorts do: ascending, NaN last, −0 equal to +0.
#[inline]
pub fn numpy_order(a: f64, b: f64) -> std::cmp::Ordering {
    use std::cmp::Ordering::*;
    match (a.is_nan(), b.is_nan()) {
        (true, true) => Equal,
        (true, false) => Greater,
        (false, true) => Less,
        _ => a.partial_cmp(&b).unwrap_or(Equal),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_number_components_in_row_major_order() {
        let g = Grid::new(3, 4).unwrap();
        #[rustfmt::skip]
        let m = [true, false, false, true,
                 false, true, false, true,
                 false, false, false, false];
        let (l4, n4) = label(&m, g, &FOUR);
        assert_eq!(n4, 3);
        assert_eq!(&l4[..8], &[1, 0, 0, 2, 0, 3, 0, 2]);
        let (l8, n8) = label(&m, g, &EIGHT);
        assert_eq!(n8, 2);
        assert_eq!(l8[5], 1);
    }

    #[test]
    fn pairwise_sum_is_exact_on_integers_and_splits_like_numpy() {
        let a: Vec<f64> = (0..1000).map(|i| i as f64).collect();
        assert_eq!(pairwise_sum(&a), 499500.0);
        assert_eq!(reduceat_sum(&[1.0]), 1.0);
        // 1e16 + 1 + … loses the ones one at a time, not when they are summed first.
        let mut b = vec![1.0; 16];
        b[0] = 1e16;
        assert_eq!(pairwise_sum(&b), 1e16 + 8.0 + 6.0);
    }

    #[test]
    fn grids_too_large_or_empty_are_errors() {
        assert!(Grid::new(0, 5).is_err());
        assert!(Grid::new(1 << 16, 1 << 16).is_err());
        assert!(Grid::new(1, 1).is_ok());
    }
}
