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
    /// A raster of at least one sample, small enough for `u32` indices even with a border of
    /// one sample around it (fewer than 2^32 − 1 samples, `NONE` apart).
    pub fn new(h: usize, w: usize) -> Result<Grid> {
        if h == 0 || w == 0 {
            return Err(Error::Raster(format!("expected a raster of at least 1×1 samples, got {h}×{w}")));
        }
        match (h + 2).checked_mul(w + 2) {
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

/// Connectivity of [`label`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Connectivity {
    Four,
    Eight,
}

/// Connected components of the samples where `mask` holds: labels 1, 2, … in the order of each
/// component's first sample (row-major, as `scipy.ndimage.label` numbers them), 0 elsewhere;
/// and the number of components. By runs of samples along rows, joined with union–find.
pub fn label(mask: &[bool], g: Grid, conn: Connectivity) -> (Vec<u32>, u32) {
    // Runs [start, end) of each row, as flat indices; `first[r]` is row r's first run.
    let mut runs: Vec<(u32, u32)> = Vec::new();
    let mut first = Vec::with_capacity(g.h + 1);
    for r in 0..g.h {
        first.push(runs.len());
        let row = &mask[r * g.w..(r + 1) * g.w];
        let mut c = 0;
        while c < g.w {
            match row[c..].iter().position(|&v| v) {
                None => break,
                Some(k) => c += k,
            }
            let e = row[c..].iter().position(|&v| !v).map_or(g.w, |k| c + k);
            runs.push(((r * g.w + c) as u32, (r * g.w + e) as u32));
            c = e;
        }
    }
    first.push(runs.len());
    let mut up: Vec<u32> = (0..runs.len() as u32).collect();
    fn find(up: &mut [u32], mut i: u32) -> u32 {
        while up[i as usize] != i {
            up[i as usize] = up[up[i as usize] as usize];
            i = up[i as usize];
        }
        i
    }
    let reach = match conn {
        Connectivity::Four => 0,
        Connectivity::Eight => 1,
    };
    for r in 1..g.h {
        let (prev, cur) = (first[r - 1]..first[r], first[r]..first[r + 1]);
        let mut j = prev.start;
        for i in cur {
            // Columns of run i, widened by the diagonal reach, against the previous row's runs.
            let (s, e) = ((runs[i].0 as usize - r * g.w) as isize - reach, (runs[i].1 as usize - r * g.w) as isize + reach);
            while j < prev.end && ((runs[j].1 as usize - (r - 1) * g.w) as isize) <= s {
                j += 1;
            }
            let mut k = j;
            while k < prev.end && ((runs[k].0 as usize - (r - 1) * g.w) as isize) < e {
                let (a, b) = (find(&mut up, i as u32), find(&mut up, k as u32));
                if a != b {
                    // The earlier run stays the representative.
                    let (lo, hi) = (a.min(b), a.max(b));
                    up[hi as usize] = lo;
                }
                k += 1;
            }
        }
    }
    // Runs in row-major order: a component's first run is its representative, so numbering the
    // representatives as they come numbers components by their first sample.
    let mut lab = vec![0u32; g.len()];
    let mut number = vec![0u32; runs.len()];
    let mut n = 0u32;
    for (i, &(s, e)) in runs.iter().enumerate() {
        let root = find(&mut up, i as u32) as usize;
        if number[root] == 0 {
            n += 1;
            number[root] = n;
        }
        lab[s as usize..e as usize].fill(number[root]);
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

/// Calls `f(args…)` — a function marked `#[inline(always)]`, so it is compiled into each caller
/// — through a copy built for AVX2 when the CPU has it (checked once, at run time), else
/// directly. Both copies do the same IEEE operations in the same order (no fused multiply–add:
/// Rust never contracts), only more of them at once: the same bits either way.
macro_rules! simd {
    ($f:ident($($arg:expr),* $(,)?)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            unsafe fn avx2<A, R>(f: impl FnOnce(A) -> R, a: A) -> R {
                f(a)
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2, checked just above.
                unsafe { avx2(|()| $f($($arg),*), ()) }
            } else {
                $f($($arg),*)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $f($($arg),*)
        }
    }};
}
pub(crate) use simd;

/// A fast, fixed (so deterministic) hash for integer keys (FxHash's multiply–rotate); the
/// code never depends on a map's iteration order anyway.
#[derive(Clone, Copy, Default)]
pub struct FastHasher(u64);

impl std::hash::Hasher for FastHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        bytes.iter().for_each(|&b| self.write_u64(b as u64));
    }
    #[inline]
    fn write_u32(&mut self, i: u32) {
        self.write_u64(i as u64);
    }
    #[inline]
    fn write_i64(&mut self, i: i64) {
        self.write_u64(i as u64);
    }
    #[inline]
    fn write_u64(&mut self, i: u64) {
        self.0 = (self.0.rotate_left(5) ^ i).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }
}

pub type FastMap<K, V> = std::collections::HashMap<K, V, std::hash::BuildHasherDefault<FastHasher>>;
pub type FastSet<K> = std::collections::HashSet<K, std::hash::BuildHasherDefault<FastHasher>>;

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
        let (l4, n4) = label(&m, g, Connectivity::Four);
        assert_eq!(n4, 3);
        assert_eq!(&l4[..8], &[1, 0, 0, 2, 0, 3, 0, 2]);
        let (l8, n8) = label(&m, g, Connectivity::Eight);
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
