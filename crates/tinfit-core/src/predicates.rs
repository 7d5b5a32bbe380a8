//! Exact geometric predicates over an indexed point set.
//!
//! A [`Kernel`] owns the coordinates and answers orientation and in-circle questions about
//! points named by index, always exactly: no epsilons anywhere.
//!
//! * [`IntKernel`]: every coordinate is an integer of magnitude ≤ 2^28 (pixel grids, quantised
//!   data). Orientation is evaluated in `i64`, in-circle in `i128`; both are exact by range.
//! * [`FloatKernel`]: arbitrary finite `f64` coordinates, through the adaptive-precision
//!   predicates of the `robust` crate (Shewchuk's), which are exact for every finite input.
//!
//! Signs follow the usual convention: `orient(a, b, c) > 0` when a, b, c turn counter-clockwise;
//! `incircle(a, b, c, d) > 0` when d lies strictly inside the circle through the CCW triangle a, b, c.

use std::cmp::Ordering;

/// Largest coordinate magnitude the integer kernel accepts: differences stay below 2^29, the
/// lifted in-circle terms below 2^118, so the 3×3 determinant fits an `i128` with room to spare.
pub const INT_KERNEL_LIMIT: f64 = (1u64 << 28) as f64;

/// Exact predicates on points addressed by index.
pub trait Kernel: Sync {
    /// Number of points.
    fn len(&self) -> usize;
    /// Coordinates as `f64` (exact for both kernels), for binning and output.
    fn xy(&self, i: u32) -> [f64; 2];
    /// Sign (−1, 0, +1) of the orientation of a, b, c.
    fn orient(&self, a: u32, b: u32, c: u32) -> i32;
    /// Sign (−1, 0, +1) of the in-circle determinant: +1 when d is strictly inside the circle
    /// through the counter-clockwise triangle a, b, c.
    fn incircle(&self, a: u32, b: u32, c: u32, d: u32) -> i32;

    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The exact values of the orientation and in-circle determinants of a, b, c (and d), when
    /// the kernel can give them cheaply in `i128` with room for products of two (see
    /// [`crate::remove::delaunay_refill`]); `None` otherwise.
    fn exact_power(&self, _a: u32, _b: u32, _c: u32, _d: u32) -> Option<(i128, i128)> {
        None
    }
    /// Lexicographic order (x, then y).
    fn lex_cmp(&self, a: u32, b: u32) -> Ordering {
        let (p, q) = (self.xy(a), self.xy(b));
        p[0].total_cmp(&q[0]).then(p[1].total_cmp(&q[1]))
    }
    /// Same coordinates.
    fn same(&self, a: u32, b: u32) -> bool {
        self.xy(a) == self.xy(b)
    }
}

/// A borrowed kernel is a kernel: engines can own theirs or share one.
impl<K: Kernel + ?Sized> Kernel for &K {
    fn len(&self) -> usize {
        (**self).len()
    }
    #[inline(always)]
    fn xy(&self, i: u32) -> [f64; 2] {
        (**self).xy(i)
    }
    #[inline(always)]
    fn orient(&self, a: u32, b: u32, c: u32) -> i32 {
        (**self).orient(a, b, c)
    }
    #[inline(always)]
    fn incircle(&self, a: u32, b: u32, c: u32, d: u32) -> i32 {
        (**self).incircle(a, b, c, d)
    }
    fn lex_cmp(&self, a: u32, b: u32) -> Ordering {
        (**self).lex_cmp(a, b)
    }
    fn same(&self, a: u32, b: u32) -> bool {
        (**self).same(a, b)
    }
    fn exact_power(&self, a: u32, b: u32, c: u32, d: u32) -> Option<(i128, i128)> {
        (**self).exact_power(a, b, c, d)
    }
}

#[inline(always)]
fn sign_i64(v: i64) -> i32 {
    (v > 0) as i32 - (v < 0) as i32
}

#[inline(always)]
fn sign_i128(v: i128) -> i32 {
    (v > 0) as i32 - (v < 0) as i32
}

#[inline(always)]
fn sign_f64(v: f64) -> i32 {
    (v > 0.0) as i32 - (v < 0.0) as i32
}

/// The exact orientation of three float points: +1 counter-clockwise, −1 clockwise, 0 collinear
/// (Shewchuk's adaptive predicate, through `robust`).
#[inline(always)]
pub fn orient_xy(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> i32 {
    let at = |p: [f64; 2]| robust::Coord { x: p[0], y: p[1] };
    sign_f64(robust::orient2d(at(a), at(b), at(c)))
}

/// Integer coordinates with |x|, |y| ≤ 2^28.
#[derive(Clone, Debug)]
pub struct IntKernel {
    /// Stored as `i32` (the limit is 2^28), computed in `i64`/`i128`: half the memory per point.
    pts: Vec<[i32; 2]>,
    /// Every coordinate is within [0, SMALL_LIMIT): the in-circle determinant then fits an
    /// `i64` (differences < 2^14, lifted terms < 2^29, products < 2^58), which is cheaper.
    small: bool,
}

/// Bound for the cheaper in-circle evaluation (raster grids up to 8192 samples a side).
const SMALL_LIMIT: i64 = 1 << 13;

impl IntKernel {
    /// Returns `None` unless every coordinate is an integer within [`INT_KERNEL_LIMIT`].
    pub fn try_new(coords: &[[f64; 2]]) -> Option<Self> {
        let fits = |v: f64| v.fract() == 0.0 && v.abs() <= INT_KERNEL_LIMIT;
        if !coords.iter().all(|p| fits(p[0]) && fits(p[1])) {
            return None;
        }
        let pts: Vec<[i32; 2]> = coords.iter().map(|p| [p[0] as i32, p[1] as i32]).collect();
        let small = pts.iter().all(|p| Self::is_small([p[0] as i64, p[1] as i64]));
        Some(IntKernel { pts, small })
    }

    pub fn with_capacity(n: usize) -> Self {
        IntKernel { pts: Vec::with_capacity(n), small: true }
    }

    #[inline(always)]
    fn is_small(p: [i64; 2]) -> bool {
        (0..SMALL_LIMIT).contains(&p[0]) && (0..SMALL_LIMIT).contains(&p[1])
    }

    /// Removes the last point (one that turned out to duplicate a vertex).
    pub fn pop(&mut self) {
        self.pts.pop();
    }

    /// Appends a point (refinement inserts grid samples); the caller keeps it within range.
    pub fn push(&mut self, x: i64, y: i64) -> u32 {
        self.small &= Self::is_small([x, y]);
        debug_assert!(x.abs() <= 1 << 28 && y.abs() <= 1 << 28);
        self.pts.push([x as i32, y as i32]);
        (self.pts.len() - 1) as u32
    }

    #[inline(always)]
    pub fn get(&self, i: u32) -> [i64; 2] {
        let p = self.pts[i as usize];
        [p[0] as i64, p[1] as i64]
    }
}

impl Kernel for IntKernel {
    fn len(&self) -> usize {
        self.pts.len()
    }
    #[inline(always)]
    fn xy(&self, i: u32) -> [f64; 2] {
        let p = self.get(i);
        [p[0] as f64, p[1] as f64]
    }
    #[inline(always)]
    fn orient(&self, a: u32, b: u32, c: u32) -> i32 {
        let (a, b, c) = (self.get(a), self.get(b), self.get(c));
        sign_i64((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    }
    #[inline(always)]
    fn incircle(&self, a: u32, b: u32, c: u32, d: u32) -> i32 {
        let (a, b, c, d) = (self.get(a), self.get(b), self.get(c), self.get(d));
        let (adx, ady) = (a[0] - d[0], a[1] - d[1]);
        let (bdx, bdy) = (b[0] - d[0], b[1] - d[1]);
        let (cdx, cdy) = (c[0] - d[0], c[1] - d[1]);
        if self.small {
            let alift = adx * adx + ady * ady;
            let blift = bdx * bdx + bdy * bdy;
            let clift = cdx * cdx + cdy * cdy;
            return sign_i64(alift * (bdx * cdy - cdx * bdy) + blift * (cdx * ady - adx * cdy) + clift * (adx * bdy - bdx * ady));
        }
        let alift = (adx * adx + ady * ady) as i128;
        let blift = (bdx * bdx + bdy * bdy) as i128;
        let clift = (cdx * cdx + cdy * cdy) as i128;
        let ab = (adx * bdy - bdx * ady) as i128;
        let bc = (bdx * cdy - cdx * bdy) as i128;
        let ca = (cdx * ady - adx * cdy) as i128;
        sign_i128(alift * bc + blift * ca + clift * ab)
    }
    fn lex_cmp(&self, a: u32, b: u32) -> Ordering {
        self.get(a).cmp(&self.get(b))
    }
    fn same(&self, a: u32, b: u32) -> bool {
        self.get(a) == self.get(b)
    }
    /// Exact where the four points lie within 2^13 of d in each coordinate (a removed vertex's
    /// star, whatever the raster's size): differences below 2^14 keep the in-circle value below
    /// 2^61 and the orientation below 2^31 in `i64`, so products of one with the other fit an
    /// `i128`.
    fn exact_power(&self, a: u32, b: u32, c: u32, d: u32) -> Option<(i128, i128)> {
        let (pa, pb, pc, pd) = (self.get(a), self.get(b), self.get(c), self.get(d));
        let (adx, ady) = (pa[0] - pd[0], pa[1] - pd[1]);
        let (bdx, bdy) = (pb[0] - pd[0], pb[1] - pd[1]);
        let (cdx, cdy) = (pc[0] - pd[0], pc[1] - pd[1]);
        let near = |v: i64| v.abs() < SMALL_LIMIT;
        if !(near(adx) && near(ady) && near(bdx) && near(bdy) && near(cdx) && near(cdy)) {
            return None;
        }
        let orient = (bdx - adx) * (cdy - ady) - (bdy - ady) * (cdx - adx);
        let (alift, blift, clift) = (adx * adx + ady * ady, bdx * bdx + bdy * bdy, cdx * cdx + cdy * cdy);
        let incircle = alift * (bdx * cdy - cdx * bdy) + blift * (cdx * ady - adx * cdy) + clift * (adx * bdy - bdx * ady);
        Some((orient as i128, incircle as i128))
    }
}

/// Arbitrary finite `f64` coordinates, exact through adaptive arithmetic.
#[derive(Clone, Debug)]
pub struct FloatKernel {
    pts: Vec<[f64; 2]>,
}

impl FloatKernel {
    /// The caller guarantees finite coordinates (checked at the API boundary).
    pub fn new(coords: &[[f64; 2]]) -> Self {
        FloatKernel { pts: coords.to_vec() }
    }

    #[inline(always)]
    fn coord(&self, i: u32) -> robust::Coord<f64> {
        let p = self.pts[i as usize];
        robust::Coord { x: p[0], y: p[1] }
    }
}

impl Kernel for FloatKernel {
    fn len(&self) -> usize {
        self.pts.len()
    }
    #[inline(always)]
    fn xy(&self, i: u32) -> [f64; 2] {
        self.pts[i as usize]
    }
    #[inline(always)]
    fn orient(&self, a: u32, b: u32, c: u32) -> i32 {
        orient_xy(self.pts[a as usize], self.pts[b as usize], self.pts[c as usize])
    }
    #[inline(always)]
    fn incircle(&self, a: u32, b: u32, c: u32, d: u32) -> i32 {
        sign_f64(robust::incircle(self.coord(a), self.coord(b), self.coord(c), self.coord(d)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn both(coords: &[[f64; 2]]) -> (IntKernel, FloatKernel) {
        (IntKernel::try_new(coords).unwrap(), FloatKernel::new(coords))
    }

    #[test]
    fn orientation_signs_agree() {
        let pts = [[0.0, 0.0], [4.0, 0.0], [0.0, 3.0], [8.0, 0.0], [2.0, 2.0]];
        let (i, f) = both(&pts);
        for (a, b, c, want) in [(0, 1, 2, 1), (0, 2, 1, -1), (0, 1, 3, 0)] {
            assert_eq!(i.orient(a, b, c), want);
            assert_eq!(f.orient(a, b, c), want);
        }
    }

    #[test]
    fn unit_square_is_cocircular() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [2.0, 2.0]];
        let f = FloatKernel::new(&pts);
        let i = IntKernel::try_new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]).unwrap();
        assert_eq!(i.incircle(0, 1, 2, 3), 0);
        assert_eq!(f.incircle(0, 1, 2, 3), 0);
        assert_eq!(f.incircle(0, 1, 2, 4), 1);
        assert_eq!(f.incircle(0, 1, 2, 5), -1);
    }

    #[test]
    fn small_and_large_integer_paths_agree() {
        let mut s = 1u64;
        let mut next = |m: i64| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 33) as i64) % m
        };
        for _ in 0..20000 {
            let m = if next(2) == 0 { 4 } else { SMALL_LIMIT };
            let pts: Vec<[f64; 2]> = (0..4).map(|_| [next(m) as f64, next(m) as f64]).collect();
            let small = IntKernel::try_new(&pts).unwrap();
            assert!(small.small);
            let large = IntKernel { small: false, ..small.clone() };
            assert_eq!(small.incircle(0, 1, 2, 3), large.incircle(0, 1, 2, 3), "{pts:?}");
        }
        // At the bound itself the small path is exact: the extreme square is cocircular.
        let e = (SMALL_LIMIT - 1) as f64;
        let k = IntKernel::try_new(&[[0.0, 0.0], [e, 0.0], [e, e], [0.0, e]]).unwrap();
        assert!(k.small && k.incircle(0, 1, 2, 3) == 0);
    }

    #[test]
    fn integer_kernel_is_exact_at_its_limit() {
        let m = INT_KERNEL_LIMIT;
        // A huge cocircular quadruple: the corners of a square of side 2^29.
        let pts = [[-m, -m], [m, -m], [m, m], [-m, m]];
        let i = IntKernel::try_new(&pts).unwrap();
        assert_eq!(i.incircle(0, 1, 2, 3), 0);
        assert_eq!(i.orient(0, 1, 2), 1);
        assert!(IntKernel::try_new(&[[m * 2.0, 0.0]]).is_none());
        assert!(IntKernel::try_new(&[[0.5, 0.0]]).is_none());
    }
}
