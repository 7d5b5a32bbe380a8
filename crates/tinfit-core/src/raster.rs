//! The heightfield seen by the refinement, and the raster scan of one triangle.
//!
//! Sample `z[r * width + c]` is the grid point (x = c, y = r). Vertices sit on samples, so every
//! triangle has integer corners and the scan decides exactly, with integer edge functions,
//! which samples it covers; only the interpolated height is floating point.

use crate::error::{Error, Result};
#[cfg(target_arch = "x86_64")]
use crate::lanes::Avx2;
use crate::lanes::{self, Lanes, Scalar, ScanKernel, LANES};

pub use crate::height::Height;

/// A heightfield: `width × height` samples, row-major, with an optional validity mask (nodata
/// samples are 0). Nodata samples must hold a finite stand-in height (the caller fills them
/// from the nearest valid sample): vertices placed there take it, errors never count them.
pub struct Raster<'a, Z: Height> {
    pub z: &'a [Z],
    pub valid: Option<&'a [u8]>,
    pub width: usize,
    pub height: usize,
}

impl<'a, Z: Height> Raster<'a, Z> {
    pub fn new(z: &'a [Z], valid: Option<&'a [u8]>, width: usize, height: usize) -> Result<Self> {
        if width < 2 || height < 2 {
            return Err(Error::Raster(format!("expected a raster of at least 2×2 samples, got {height}×{width}")));
        }
        // Twice a triangle's area must stay below 2^53 (exact weights in f64).
        if width > (1 << 26) || height > (1 << 26) {
            return Err(Error::Raster(format!("expected at most 2^26 samples a side, got {height}×{width}")));
        }
        if z.len() != width * height || valid.is_some_and(|v| v.len() != z.len()) {
            return Err(Error::Raster(format!("{} heights for a {height}×{width} raster", z.len())));
        }
        // Beyond 2^500 the exact products of the tolerance test could overflow.
        // Negated on purpose: NaN fails the bound too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if let Some(i) = z.iter().position(|v| !(v.to_f64().abs() < 3.2e150)) {
            return Err(Error::Raster(format!(
                "sample (row {}, column {}) is not a finite height of plausible size: nodata must be masked and filled",
                i / width,
                i % width
            )));
        }
        Ok(Raster { z, valid, width, height })
    }

    #[inline(always)]
    pub fn at(&self, x: i64, y: i64) -> f64 {
        self.z[y as usize * self.width + x as usize].to_f64()
    }

    #[inline(always)]
    pub fn is_valid(&self, i: usize) -> bool {
        self.valid.is_none_or(|v| v[i] != 0)
    }
}

/// The worst sample of a triangle, as found by [`scan`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Worst {
    /// Largest |z − TIN| over the covered valid samples that are not corners (−1 if none).
    pub error: f64,
    /// Its sample index (r · width + c).
    pub sample: usize,
}

impl Worst {
    pub const NONE: Worst = Worst { error: -1.0, sample: usize::MAX };
}

/// Visits every sample (closed: edges included) of the CCW triangle `p` whose corners are grid
/// points, calling `visit(sample index, x, y, interpolated height, sample height, weights)`
/// (the three edge functions at the sample, exact integers; 0 on an edge). Rows are cut
/// exactly by the three integer edge functions; heights are barycentric in `f64`.
/// Tall triangles are walked by columns (see [`for_each_sample_in_columns`]), others by rows.
#[inline]
pub fn for_each_sample<Z: Height>(r: &Raster<Z>, p: [[i64; 2]; 3], visit: impl FnMut(usize, i64, i64, f64, f64, [f64; 3])) {
    if is_tall(p) {
        for_each_sample_in_columns::<Z, false>(r, p, corner_heights(r, p), (i64::MIN, i64::MAX), visit)
    } else {
        for_each_sample_in_rows(r, p, corner_heights(r, p), (i64::MIN, i64::MAX), visit)
    }
}

/// Whether triangle `p`'s bounding box is more than [`TALL`] times taller than wide.
#[inline(always)]
fn is_tall(p: [[i64; 2]; 3]) -> bool {
    let [xmin, xmax, ymin, ymax] = bbox(p);
    ymax - ymin > TALL * (xmax - xmin + 1)
}

/// The bounding box of triangle `p`: [xmin, xmax, ymin, ymax].
#[inline(always)]
pub fn bbox(p: [[i64; 2]; 3]) -> [i64; 4] {
    [p[0][0].min(p[1][0]).min(p[2][0]), p[0][0].max(p[1][0]).max(p[2][0]), p[0][1].min(p[1][1]).min(p[2][1]), p[0][1].max(p[1][1]).max(p[2][1])]
}

/// The heights at the three corners of `p`.
#[inline(always)]
pub fn corner_heights<Z: Height>(r: &Raster<Z>, p: [[i64; 2]; 3]) -> [f64; 3] {
    [r.at(p[0][0], p[0][1]), r.at(p[1][0], p[1][1]), r.at(p[2][0], p[2][1])]
}

/// The walks' view of a CCW lattice triangle: the edge function of the edge opposite corner i,
/// w_i(x, y) = a_i·x + b_i·y + c_i (twice the area of the sub-triangle facing corner i), 1/d
/// for d = w_0 + w_1 + w_2 (twice the area), and the bounding box.
#[derive(Clone, Copy)]
struct Edges {
    a: [i64; 3],
    b: [i64; 3],
    c: [i64; 3],
    inv_d: f64,
    bbox: [i64; 4],
}

impl Edges {
    /// `None` for a degenerate or clockwise triangle: it covers nothing.
    #[inline(always)]
    fn of(p: [[i64; 2]; 3]) -> Option<Edges> {
        let (mut a, mut b, mut c) = ([0i64; 3], [0i64; 3], [0i64; 3]);
        for i in 0..3 {
            let (s, t) = (p[(i + 1) % 3], p[(i + 2) % 3]);
            a[i] = s[1] - t[1];
            b[i] = t[0] - s[0];
            c[i] = s[0] * t[1] - s[1] * t[0];
        }
        let d = a[0] * p[0][0] + b[0] * p[0][1] + c[0];
        (d > 0).then(|| Edges { a, b, c, inv_d: 1.0 / d as f64, bbox: bbox(p) })
    }

    /// The exact weights at grid point (x, y) (integers below 2^53: exact in f64, and so is
    /// every step of them by a or b).
    #[inline(always)]
    fn at(&self, x: i64, y: i64) -> [f64; 3] {
        let (a, b, c) = (self.a, self.b, self.c);
        [(a[0] * x + b[0] * y + c[0]) as f64, (a[1] * x + b[1] * y + c[1]) as f64, (a[2] * x + b[2] * y + c[2]) as f64]
    }

    /// The interpolated height for weights `w` (or its change for a step of the weights).
    #[inline(always)]
    fn height(&self, w: [f64; 3], zc: [f64; 3]) -> f64 {
        (w[0] * zc[0] + w[1] * zc[1] + w[2] * zc[2]) * self.inv_d
    }

    /// The steps of the weights along a row (x + 1) and down a column (y + 1).
    #[inline(always)]
    fn steps(&self) -> ([f64; 3], [f64; 3]) {
        (self.a.map(|v| v as f64), self.b.map(|v| v as f64))
    }

    /// The exact intervals of x where all three weights are ≥ 0, row by row from row `y`.
    #[inline(always)]
    fn row_spans(&self, y: i64) -> Spans {
        Spans::new(self.a, self.b, self.c, self.bbox[0], self.bbox[1], y)
    }

    /// The exact intervals of y where all three weights are ≥ 0, column by column from `x`.
    #[inline(always)]
    fn column_spans(&self, x: i64) -> Spans {
        Spans::new(self.b, self.a, self.c, self.bbox[2], self.bbox[3], x)
    }
}

/// The exact interval of u in [lo, hi] where every u_i·u + v_i·v + c_i ≥ 0, on consecutive
/// lines v = at, at + 1, …: one division per edge for the first line, then each line steps
/// the quotients exactly (the divisions per edge and line showed in the scan's profile; fBm
/// 1025² at 1 % fits in 0.985× the time without them).
///
/// Per edge with u_i ≠ 0 it keeps q = ⌊k/|u_i|⌋ and the remainder r ∈ [0, |u_i|) of
/// k = v_i·v + c_i, which a step of v adds v_i to: the bound is u ≥ −q (u_i > 0) or u ≤ q
/// (u_i < 0). An edge with u_i = 0 keeps k itself: the line is empty while k < 0.
struct Spans {
    q: [i64; 3],
    r: [i64; 3],
    /// |u_i| (0 for an edge parallel to the lines), and the step of (q, r) per line.
    m: [i64; 3],
    dq: [i64; 3],
    dr: [i64; 3],
    sign: [i64; 3],
    lo: i64,
    hi: i64,
}

impl Spans {
    #[inline(always)]
    fn new(u: [i64; 3], v: [i64; 3], c: [i64; 3], lo: i64, hi: i64, at: i64) -> Spans {
        let mut s = Spans { q: [0; 3], r: [0; 3], m: [0; 3], dq: [0; 3], dr: [0; 3], sign: [0; 3], lo, hi };
        for i in 0..3 {
            let k = v[i] * at + c[i];
            s.sign[i] = u[i].signum();
            if u[i] == 0 {
                (s.q[i], s.dq[i]) = (k, v[i]);
                continue;
            }
            let m = u[i].abs();
            s.m[i] = m;
            (s.q[i], s.r[i]) = (div_floor(k, m), k.rem_euclid(m));
            (s.dq[i], s.dr[i]) = (div_floor(v[i], m), v[i].rem_euclid(m));
        }
        s
    }

    /// The current line's interval (`None`: empty), and on to the next line.
    #[inline(always)]
    fn next_line(&mut self) -> Option<(i64, i64)> {
        let (mut lo, mut hi, mut empty) = (self.lo, self.hi, false);
        for i in 0..3 {
            match self.sign[i] {
                1 => lo = lo.max(-self.q[i]),
                -1 => hi = hi.min(self.q[i]),
                _ => empty |= self.q[i] < 0,
            }
            self.q[i] += self.dq[i];
            self.r[i] += self.dr[i];
            let carry = (self.m[i] != 0) & (self.r[i] >= self.m[i]);
            self.q[i] += carry as i64;
            self.r[i] -= if carry { self.m[i] } else { 0 };
        }
        (!empty && lo <= hi).then_some((lo, hi))
    }
}

/// [`for_each_sample`] restricted to the rows `rows.0 ..= rows.1`, with the corner heights `zc`
/// already read: the measuring walk, with exact weights and unstepped heights (exact on integer
/// heights more often). The scan walks rows with [`candidates_in_rows`] instead, whose heights
/// along a row are stepped as v₀ + k·Δv (two operations a sample instead of five): their
/// rounding stays within a few ulps of Σ|z_i| (k·Δv = Σ (w_i(x) − w_i(x₀))·z_i/d, each
/// |w_i(x) − w_i(x₀)| ≤ d), well inside [`rounding_margin`], so the scan's decisions stay exact.
#[inline(always)]
fn for_each_sample_in_rows<Z: Height>(
    r: &Raster<Z>,
    p: [[i64; 2]; 3],
    zc: [f64; 3],
    rows: (i64, i64),
    mut visit: impl FnMut(usize, i64, i64, f64, f64, [f64; 3]),
) {
    let Some(t) = Edges::of(p) else { return };
    let [xmin, xmax, ymin, ymax] = t.bbox;
    let (y0, y1) = (ymin.max(rows.0), ymax.min(rows.1));
    let (step, _) = t.steps();
    let narrow = xmax - xmin < NARROW;
    // (Narrow rows test their whole bounding-box row: no spans, no divisions.)
    let mut spans = (!narrow).then(|| t.row_spans(y0));
    for y in y0..y1 + 1 {
        let row = y as usize * r.width;
        if narrow {
            // A small triangle: test each sample of the bounding-box row (no divisions).
            let mut w = t.at(xmin, y);
            // One bounds check per row: the heights come from the row's slice.
            let heights = &r.z[row + xmin as usize..=row + xmax as usize];
            for (x, z) in (xmin..xmax + 1).zip(heights) {
                if w[0] >= 0.0 && w[1] >= 0.0 && w[2] >= 0.0 {
                    visit(row + x as usize, x, y, t.height(w, zc), z.to_f64(), w);
                }
                w[0] += step[0];
                w[1] += step[1];
                w[2] += step[2];
            }
            continue;
        }
        // A wide one: on this row each w_i(x) = a_i·x + k_i ≥ 0 is an exact interval of x.
        let Some((lo, hi)) = spans.as_mut().and_then(Spans::next_line) else { continue };
        let mut w = t.at(lo, y);
        let heights = &r.z[row + lo as usize..=row + hi as usize];
        for (x, z) in (lo..hi + 1).zip(heights) {
            visit(row + x as usize, x, y, t.height(w, zc), z.to_f64(), w);
            w[0] += step[0];
            w[1] += step[1];
            w[2] += step[2];
        }
    }
}

/// The scan's walk of a tall triangle: column by column, each column's covered rows an exact
/// interval of y (as the wide rows' are of x), restricted to `rows`. A row walk of a triangle
/// much taller than wide pays a row's setup for a sample or two, or tests its whole bounding
/// box: on a 13-wide strip that made the refinement 12× slower than on its transpose.
/// Heights step down the column as v₀ + k·Δv (see [`for_each_sample_in_rows`]), anchored at
/// the column's first covered row of the whole triangle, so a band sees the values the whole
/// scan would. Visits columns in order, not row-major: the caller breaks ties by index.
#[inline(always)]
fn for_each_sample_in_columns<Z: Height, const STEPPED: bool>(
    r: &Raster<Z>,
    p: [[i64; 2]; 3],
    zc: [f64; 3],
    rows: (i64, i64),
    mut visit: impl FnMut(usize, i64, i64, f64, f64, [f64; 3]),
) {
    let Some(t) = Edges::of(p) else { return };
    let [xmin, xmax, _, _] = t.bbox;
    let (_, step) = t.steps();
    let dv = t.height(step, zc);
    let mut spans = t.column_spans(xmin);
    for x in xmin..xmax + 1 {
        let Some((lo, hi)) = spans.next_line() else { continue };
        let (y0, y1) = (lo.max(rows.0), hi.min(rows.1));
        if y0 > y1 {
            continue;
        }
        let mut i = y0 as usize * r.width + x as usize;
        if STEPPED {
            let v0 = t.height(t.at(x, lo), zc);
            for y in y0..y1 + 1 {
                visit(i, x, y, v0 + (y - lo) as f64 * dv, r.z[i].to_f64(), [0.0; 3]); // (weights unused by the scan)
                i += r.width;
            }
            continue;
        }
        // Exact weights, heights as a row walk computes them.
        let mut w = t.at(x, y0);
        for y in y0..y1 + 1 {
            visit(i, x, y, t.height(w, zc), r.z[i].to_f64(), w);
            w[0] += step[0];
            w[1] += step[1];
            w[2] += step[2];
            i += r.width;
        }
    }
}

/// A triangle whose bounding box is more than this many times taller than wide is scanned by
/// columns (on square rasters such triangles are rare, and the row walk stays the fast path).
const TALL: i64 = 4;

/// Bounding boxes narrower than this are scanned sample by sample; wider ones by exact spans
/// (two divisions a row). Chosen by wall time, not instruction count: the sample-by-sample rows
/// are branch-free in the scan, but compute heights outside the triangle too.
const NARROW: i64 = 8;

#[inline(always)]
fn div_floor(n: i64, d: i64) -> i64 {
    let q = n / d;
    if (n % d != 0) && ((n < 0) != (d < 0)) {
        q - 1
    } else {
        q
    }
}

/// What a scan tests each sample against: the tolerance, and the largest height magnitude in
/// the raster (which bounds the rounding of a computed error, see [`rounding_margin`]).
#[derive(Clone, Copy, Debug)]
pub struct Test {
    pub tol: f64,
    pub zmax: f64,
    /// Never pick a sample of these outer rows and columns (fixed tile borders, a block's seams).
    pub locked: Sides,
    /// Never pick this sample (`usize::MAX`: none): the optimizer's relocation looks for the
    /// worst sample other than the removed vertex's own.
    pub exclude: usize,
}

impl Test {
    /// A test with all four sides locked, or none.
    pub fn new(tol: f64, zmax: f64, skip_border: bool) -> Self {
        Test { tol, zmax, locked: Sides::all(skip_border), exclude: usize::MAX }
    }
}

/// Which outer sides of a raster are locked: left (x = 0), right (x = w − 1), top (y = 0) and
/// bottom (y = h − 1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Sides {
    pub left: bool,
    pub right: bool,
    pub top: bool,
    pub bottom: bool,
}

impl Sides {
    pub const NONE: Sides = Sides { left: false, right: false, top: false, bottom: false };

    pub fn all(on: bool) -> Self {
        Sides { left: on, right: on, top: on, bottom: on }
    }

    pub fn any(self) -> bool {
        self.left | self.right | self.top | self.bottom
    }

    /// Whether grid point (x, y) of a raster with last column `w1` and last row `h1` lies on a
    /// locked side.
    #[inline(always)]
    pub fn holds(self, x: i64, y: i64, w1: i64, h1: i64) -> bool {
        (self.left & (x == 0)) | (self.right & (x == w1)) | (self.top & (y == 0)) | (self.bottom & (y == h1))
    }
}

/// The worst sample of triangle `p` that fails the tolerance: its computed float64 error
/// exceeds `tol`, or (within the rounding margin below `tol`) its exact error does. Corners,
/// nodata and samples of locked sides are never candidates. `Worst::NONE` when
/// every sample passes.
pub fn scan<Z: Height>(r: &Raster<Z>, p: [[i64; 2]; 3], test: Test) -> Worst {
    scan_rows(r, p, test, (i64::MIN, i64::MAX))
}

/// The rows of a triangle's bounding box, and its sample count bound (bounding-box area).
pub fn extent(p: [[i64; 2]; 3]) -> (i64, i64, i64) {
    let [x0, x1, y0, y1] = bbox(p);
    (y0, y1, (y1 - y0 + 1) * (x1 - x0 + 1))
}

impl Worst {
    /// The worse of two candidates; of equal errors the lower sample index (row-major order),
    /// which is what a single sequential scan picks, so banded scans agree with it exactly.
    pub fn worse(self, other: Worst) -> Worst {
        if other.error > self.error || (other.error == self.error && other.sample < self.sample) {
            other
        } else {
            self
        }
    }
}

/// [`scan`] over the rows `rows.0 ..= rows.1` only, with the [`lanes::active`] kernel.
pub fn scan_rows<Z: Height>(r: &Raster<Z>, p: [[i64; 2]; 3], test: Test, rows: (i64, i64)) -> Worst {
    match lanes::active() {
        // SAFETY: `active` picks AVX2 only on a CPU that has it.
        #[cfg(target_arch = "x86_64")]
        ScanKernel::Avx2 => unsafe { scan_rows_avx2(r, p, test, rows) },
        _ => scan_rows_with::<Z, Scalar>(r, p, test, rows),
    }
}

/// [`scan_rows`] compiled for AVX2, with its kernel.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn scan_rows_avx2<Z: Height>(r: &Raster<Z>, p: [[i64; 2]; 3], test: Test, rows: (i64, i64)) -> Worst {
    scan_rows_with::<Z, Avx2>(r, p, test, rows)
}

/// [`scan_rows`] with the kernel `L`.
#[inline(always)]
fn scan_rows_with<Z: Height, L: Lanes>(r: &Raster<Z>, p: [[i64; 2]; 3], test: Test, rows: (i64, i64)) -> Worst {
    // By Pick's theorem a lattice triangle of doubled area 1 covers its three corners and no
    // other sample: nothing to test (common once the TIN nears full resolution).
    if doubled_area(p) == 1 {
        return Worst::NONE;
    }
    let (w1, h1) = (r.width as i64 - 1, r.height as i64 - 1);
    let zc = corner_heights(r, p);
    // Below `threshold` a computed error passes outright, above `certain` it fails; within the
    // rounding margin around `tol`, rounding could decide, so those samples are settled
    // exactly: neither an exact tie (common with integer heights) is refined needlessly nor a
    // rounding-hidden overshoot left in.
    let margin = rounding_margin(zc, test.zmax);
    let (threshold, certain) = (test.tol - margin, test.tol + margin);
    let fails = |i: usize, x: i64, y: i64, e: f64| {
        if test.locked.holds(x, y, w1, h1) {
            return false;
        }
        if e > certain {
            return true; // never a corner: a corner's computed error is a few ulps, < margin
        }
        if p.contains(&[x, y]) {
            return false;
        }
        let (w, d) = weights(p, x, y);
        !crate::exact::within(r.z[i].to_f64(), w, zc, d, test.tol)
    };
    // Only a sample that would become the worst (e > bar) gets past the first compare; of
    // equal errors the first in row-major order stays. Without locked borders, an error above
    // `certain` fails outright (the common case, decided inline).
    let mut worst = Worst::NONE;
    let mut bar = threshold;
    let fails_outright = if test.locked.any() { f64::INFINITY } else { certain };
    if let Some((k, [x, y])) = lone_midpoint(p) {
        if y < rows.0 || y > rows.1 {
            return Worst::NONE;
        }
        let i = y as usize * r.width + x as usize;
        let v = (zc[(k + 1) % 3] + zc[(k + 2) % 3]) * 0.5;
        let e = (r.z[i].to_f64() - v).abs();
        return if e > bar && r.is_valid(i) && i != test.exclude && (e > fails_outright || fails(i, x, y, e)) {
            Worst { error: e, sample: i }
        } else {
            Worst::NONE
        };
    }
    if is_tall(p) {
        // Column order: of equal errors the lower index must still win, as in a row scan.
        for_each_sample_in_columns::<Z, true>(r, p, zc, rows, |i, x, y, v, z, _| {
            let e = (z - v).abs();
            if (e > bar || (e == bar && i < worst.sample)) && r.is_valid(i) && i != test.exclude && (e > fails_outright || fails(i, x, y, e)) {
                worst = Worst { error: e, sample: i };
                bar = e;
            }
        });
        return worst;
    }
    let mask = r.valid;
    let mut found = None;
    let mut accept = |i: usize, x: i64, y: i64, e: f64| {
        let ok = mask.is_none_or(|m| m[i] != 0) && i != test.exclude && (e > fails_outright || fails(i, x, y, e));
        if ok {
            found = Some(i);
        }
        ok
    };
    let [xmin, xmax, ymin, ymax] = bbox(p);
    if xmax - xmin < LANES as i64 && ymax - ymin < TINY_ROWS as i64 && rows.0 <= ymin && ymax <= rows.1 {
        tiny_candidates::<Z, L>(r, p, zc, &mut bar, &mut accept);
    } else {
        candidates_in_rows::<Z, L>(r, p, zc, rows, &mut bar, &mut accept);
    }
    // (The bar is the error of the sample accepted last.)
    match found {
        Some(i) => Worst { error: bar, sample: i },
        None => Worst::NONE,
    }
}

/// Rows of the bounding box that [`tiny_candidates`] takes.
const TINY_ROWS: usize = 4;

/// [`candidates_in_rows`] for a triangle whose bounding box is at most [`LANES`] wide and
/// [`TINY_ROWS`] high (most scans once the TIN nears full resolution): every row of the box at
/// once, the heights and errors of the narrow rows' kernel, and one branch for the common
/// case, nothing above the bar. The same samples, errors and order as the row walk, without
/// its per-row setup and exits. Measured on jacksboro at 2 m (in one process, fits
/// interleaved): 0.955× the one-thread fit time, the same TIN.
#[inline(always)]
fn tiny_candidates<Z: Height, L: Lanes>(r: &Raster<Z>, p: [[i64; 2]; 3], zc: [f64; 3], bar: &mut f64, accept: &mut impl FnMut(usize, i64, i64, f64) -> bool) {
    let Some(t) = Edges::of(p) else { return };
    let [xmin, xmax, ymin, ymax] = t.bbox;
    let (step, down) = t.steps();
    let n = (xmax - xmin + 1) as usize;
    let mut e = [[0.0; LANES]; TINY_ROWS];
    let mut w = t.at(xmin, ymin);
    let mut any = false;
    for (k, e) in e.iter_mut().enumerate() {
        // A row past the box reads the box's last row again: its weights put every lane
        // outside the triangle (NaN errors), so nothing there is ever above the bar.
        let row = (ymin + k as i64).min(ymax) as usize * r.width + xmin as usize;
        any |= L::narrow(&r.z[row..row + n], w, step, zc, t.inv_d, *bar, e);
        // (Exact: the weights are integers.)
        w = [0, 1, 2].map(|i| w[i] + down[i]);
    }
    if any {
        for (k, e) in e.iter().enumerate().take((ymax - ymin + 1) as usize) {
            let y = ymin + k as i64;
            look(e, n, xmin, y, y as usize * r.width, bar, accept);
        }
    }
}

/// A chunk of a row with an error above the bar, sample by sample in order: `accept` is asked
/// for each sample above the (raised) bar, and the bar rises to the error it accepts. (The
/// compare that selects the chunk is written at each call, so the common case, nothing above,
/// costs no call.)
#[inline(always)]
fn look(e: &[f64; LANES], n: usize, x0: i64, y: i64, row: usize, bar: &mut f64, accept: &mut impl FnMut(usize, i64, i64, f64) -> bool) {
    for (lane, &err) in e.iter().enumerate().take(n) {
        let x = x0 + lane as i64;
        if err > *bar && accept(row + x as usize, x, y, err) {
            *bar = err;
        }
    }
}

/// The scan's walk of a triangle by rows, in row-major order: calls `accept(sample index, x,
/// y, error)` for each covered sample whose error e = |z − v| exceeds `*bar`, and raises the
/// bar to e when it accepts. Heights are stepped along a row (see [`for_each_sample_in_rows`]);
/// samples are first compared with the bar [`LANES`] at a time, and only a chunk with an error
/// above it is walked sample by sample, so the decisions are those of a plain sequential walk.
#[inline(always)]
fn candidates_in_rows<Z: Height, L: Lanes>(
    r: &Raster<Z>,
    p: [[i64; 2]; 3],
    zc: [f64; 3],
    rows: (i64, i64),
    bar: &mut f64,
    accept: &mut impl FnMut(usize, i64, i64, f64) -> bool,
) {
    let Some(t) = Edges::of(p) else { return };
    let [xmin, xmax, ymin, ymax] = t.bbox;
    let (y0, y1) = (ymin.max(rows.0), ymax.min(rows.1));
    let (step, _) = t.steps();
    let dv = t.height(step, zc);
    let narrow = xmax - xmin < NARROW;
    let mut e = [0.0; LANES];
    let mut spans = (!narrow).then(|| t.row_spans(y0));
    for y in y0..y1 + 1 {
        let row = y as usize * r.width;
        if narrow {
            // A small triangle: every sample of the bounding-box row, a sample outside with a
            // NaN height (its error fails every compare), no branch on coverage.
            let mut w = t.at(xmin, y);
            let heights = &r.z[row + xmin as usize..=row + xmax as usize];
            for (k, chunk) in heights.chunks(LANES).enumerate() {
                if L::narrow(chunk, w, step, zc, t.inv_d, *bar, &mut e) {
                    look(&e, chunk.len(), xmin + (k * LANES) as i64, y, row, bar, accept);
                }
                // (Exact: the weights are integers.)
                w = [0, 1, 2].map(|i| w[i] + LANES as f64 * step[i]);
            }
            continue;
        }
        // A wide one: the exact span, heights stepped from its first sample.
        let Some((lo, hi)) = spans.as_mut().and_then(Spans::next_line) else { continue };
        let heights = &r.z[row + lo as usize..=row + hi as usize];
        let v0 = t.height(t.at(lo, y), zc);
        for (k, chunk) in heights.chunks(LANES).enumerate() {
            if L::wide(chunk, v0, dv, k * LANES, *bar, &mut e) {
                look(&e, chunk.len(), lo + (k * LANES) as i64, y, row, bar, accept);
            }
        }
    }
}

/// A lattice triangle of doubled area 2 covers, besides its corners, one sample (Pick's
/// theorem: I + B/2 − 1 = 1 with B ≥ 3 gives I = 0, B = 4): the midpoint of the edge opposite
/// corner `k` whose coordinate differences are both even. Its weights are (1, 1, 0) there, so
/// the general formula would compute exactly (z_s + z_t)·½ too. `None` for other triangles.
#[inline(always)]
pub fn lone_midpoint(p: [[i64; 2]; 3]) -> Option<(usize, [i64; 2])> {
    if doubled_area(p) != 2 {
        return None;
    }
    (0..3).find_map(|k| {
        let (s, t) = (p[(k + 1) % 3], p[(k + 2) % 3]);
        ((s[0] - t[0]) % 2 == 0 && (s[1] - t[1]) % 2 == 0).then(|| (k, [(s[0] + t[0]) / 2, (s[1] + t[1]) / 2]))
    })
}

/// Twice the signed area of triangle `p` (positive when counter-clockwise).
#[inline(always)]
pub fn doubled_area(p: [[i64; 2]; 3]) -> i64 {
    (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0])
}

/// Upper bound (generous) on the rounding of the computed error of a sample inside a triangle
/// with corner heights `zc`, for samples of magnitude at most `zmax`: a few ulps of the
/// magnitudes that enter the barycentric sum.
#[inline]
pub fn rounding_margin(zc: [f64; 3], zmax: f64) -> f64 {
    16.0 * f64::EPSILON * (zc[0].abs() + zc[1].abs() + zc[2].abs() + zmax)
}

/// Whether the single grid sample (x, y), which the closed CCW triangle `p` must cover, fails
/// the scan's test (an invalid sample never fails). The optimizer's quick first look: a removed
/// vertex's own sample is the likeliest to fail under its refill.
pub fn sample_fails<Z: Height>(r: &Raster<Z>, p: [[i64; 2]; 3], x: i64, y: i64, test: Test) -> bool {
    let i = y as usize * r.width + x as usize;
    if !r.is_valid(i) || p.contains(&[x, y]) {
        return false;
    }
    let (w1, h1) = (r.width as i64 - 1, r.height as i64 - 1);
    if test.locked.holds(x, y, w1, h1) {
        return false;
    }
    let zc = corner_heights(r, p);
    let (w, d) = weights(p, x, y);
    let z = r.z[i].to_f64();
    let e = (z - (w[0] * zc[0] + w[1] * zc[1] + w[2] * zc[2]) / d).abs();
    let margin = rounding_margin(zc, test.zmax);
    if e > test.tol + margin {
        return true;
    }
    e > test.tol - margin && !crate::exact::within(z, w, zc, d, test.tol)
}

/// Exact barycentric weights (twice the sub-triangle areas) of grid point (x, y) in the CCW
/// triangle `p`, and their sum d.
fn weights(p: [[i64; 2]; 3], x: i64, y: i64) -> ([f64; 3], f64) {
    let orient = |s: [i64; 2], t: [i64; 2]| (t[0] - s[0]) * (y - s[1]) - (t[1] - s[1]) * (x - s[0]);
    let w = [orient(p[1], p[2]), orient(p[2], p[0]), orient(p[0], p[1])];
    ([w[0] as f64, w[1] as f64, w[2] as f64], (w[0] + w[1] + w[2]) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_triangle_covers_its_edges_exactly() {
        let z = vec![0f32; 25];
        let r = Raster::new(&z, None, 5, 5).unwrap();
        let mut seen = Vec::new();
        for_each_sample(&r, [[0, 0], [4, 0], [0, 4]], |_, x, y, _, _, _| seen.push((x, y)));
        // x + y ≤ 4: 15 samples.
        assert_eq!(seen.len(), 15);
        assert!(seen.iter().all(|&(x, y)| x + y <= 4));
    }

    #[test]
    fn interpolation_is_exact_on_a_plane() {
        let z: Vec<f64> = (0..36).map(|i| (i % 6) as f64 * 2.0 + (i / 6) as f64 * 3.0).collect();
        let r = Raster::new(&z, None, 6, 6).unwrap();
        let w = scan(&r, [[0, 0], [5, 1], [2, 5]], Test::new(1e-12, 100.0, false));
        assert_eq!(w, Worst::NONE);
        let bumped: Vec<f64> = z.iter().enumerate().map(|(i, &v)| if i == 14 { v + 0.5 } else { v }).collect();
        let r = Raster::new(&bumped, None, 6, 6).unwrap();
        let w = scan(&r, [[0, 0], [5, 1], [2, 5]], Test::new(0.25, 100.0, false));
        assert_eq!(w.sample, 14);
    }

    /// Against a brute force over the bounding box (exact orientation for coverage,
    /// `sample_fails` for the test), the scan finds a failing sample iff one exists, one of the
    /// worst; and bands of rows merge to exactly the whole scan. `tall`: only tall triangles.
    /// `spread`: corners within a box this many samples wide and high, placed anywhere in the
    /// raster (its last rows and columns included); `None`: anywhere.
    fn scan_agrees_with_brute_force_and_bands(w: usize, h: usize, tall_only: bool, spread: Option<u64>) {
        let mut seed = 7u64;
        let mut next = |n: u64| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) % n
        };
        // Small integer heights: exact ties everywhere.
        let z: Vec<f32> = (0..w * h).map(|_| next(5) as f32).collect();
        let mask: Vec<u8> = (0..w * h).map(|_| (next(10) != 0) as u8).collect();
        let mut tall = 0;
        for case in 0..3000 {
            let valid = (case % 2 == 1).then_some(&mask[..]);
            let r = Raster::new(&z, valid, w, h).unwrap();
            let mut p = [[0i64; 2]; 3];
            let (sx, sy) = spread.map_or((w as u64, h as u64), |s| (s, s));
            let base = [next(w as u64 - sx + 1) as i64, next(h as u64 - sy + 1) as i64];
            for q in &mut p {
                *q = [base[0] + next(sx) as i64, base[1] + next(sy) as i64];
            }
            let orient = |a: [i64; 2], b: [i64; 2], c: [i64; 2]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            match orient(p[0], p[1], p[2]) {
                0 => continue,
                o if o < 0 => p.swap(1, 2),
                _ => {}
            }
            let (y0, y1, _) = extent(p);
            let (x0, x1) = (p.iter().map(|q| q[0]).min().unwrap(), p.iter().map(|q| q[0]).max().unwrap());
            if tall_only && y1 - y0 <= TALL * (x1 - x0 + 1) {
                continue;
            }
            tall += 1;
            let test = Test::new([0.5, 1.0, 1.5][case % 3], 4.0, case % 5 == 0);
            let found = scan(&r, p, test);
            // Every kernel this CPU has finds exactly what the portable one does.
            let whole = (i64::MIN, i64::MAX);
            assert_eq!(found, scan_rows_with::<f32, Scalar>(&r, p, test, whole), "case {case}: {p:?}");
            #[cfg(target_arch = "x86_64")]
            if ScanKernel::Avx2.available() {
                // SAFETY: the CPU has AVX2.
                assert_eq!(found, unsafe { scan_rows_avx2(&r, p, test, whole) }, "case {case}: {p:?}");
            }
            let zc = corner_heights(&r, p);
            let mut failing = Vec::new();
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let inside = (0..3).all(|i| orient(p[i], p[(i + 1) % 3], [x, y]) >= 0);
                    if inside && sample_fails(&r, p, x, y, test) {
                        let (wt, d) = weights(p, x, y);
                        let e = (r.z[y as usize * w + x as usize] as f64 - (wt[0] * zc[0] + wt[1] * zc[1] + wt[2] * zc[2]) / d).abs();
                        failing.push((y as usize * w + x as usize, e));
                    }
                }
            }
            // The measuring walk covers exactly the closed triangle, with exact weights.
            let mut seen = Vec::new();
            for_each_sample(&r, p, |i, x, y, _, _, wt| {
                assert_eq!(weights(p, x, y).0, wt, "case {case}");
                seen.push(i);
            });
            seen.sort_unstable();
            let mut inside: Vec<usize> = (y0..=y1)
                .flat_map(|y| (x0..=x1).map(move |x| (x, y)))
                .filter(|&(x, y)| (0..3).all(|i| orient(p[i], p[(i + 1) % 3], [x, y]) >= 0))
                .map(|(x, y)| y as usize * w + x as usize)
                .collect();
            inside.sort_unstable();
            assert_eq!(seen, inside, "case {case}: {p:?}");
            if failing.is_empty() {
                assert_eq!(found, Worst::NONE, "case {case}: {p:?}");
                continue;
            }
            let top = failing.iter().map(|f| f.1).fold(f64::MIN, f64::max);
            assert!(failing.iter().any(|f| f.0 == found.sample), "case {case}: {p:?} found {found:?}");
            assert!(found.error >= top - 1e-9, "case {case}: {p:?} found {found:?}, worst {top}");
            // Bands (as the parallel rescan cuts them) merge to the very same answer.
            for rows in [1, 3, 17] {
                let mut merged = Worst::NONE;
                let mut y = y0;
                while y <= y1 {
                    merged = merged.worse(scan_rows(&r, p, test, (y, (y + rows - 1).min(y1))));
                    y += rows;
                }
                assert_eq!(merged, found, "case {case}: bands of {rows} rows");
            }
        }
        assert!(tall > 500, "only {tall} triangles");
    }

    /// Tall triangles take the column walk.
    #[test]
    fn column_walk_of_tall_triangles_agrees_with_brute_force_and_bands() {
        scan_agrees_with_brute_force_and_bands(9, 240, true, None);
    }

    /// Others take the row walk, whose first look compares `LANES` samples at a time with the
    /// bar (narrow rows with NaN outside, wide rows by exact spans, chunk remainders).
    #[test]
    fn row_walk_agrees_with_brute_force_and_bands() {
        scan_agrees_with_brute_force_and_bands(37, 41, false, None);
    }

    /// Triangles within 4 × 4 samples take the tiny walk (all rows at once; a row past the box
    /// reads its last row again, also at the raster's last row); in bands, the row walk.
    #[test]
    fn tiny_walk_agrees_with_brute_force_and_bands() {
        scan_agrees_with_brute_force_and_bands(37, 41, false, Some(LANES as u64));
        scan_agrees_with_brute_force_and_bands(5, 4, false, Some(4));
    }

    /// The kernels agree on `f64` heights too (fractional: ties are rare, rounding is not), on
    /// triangles narrow and wide, whole and in bands.
    #[test]
    fn kernels_agree_on_f64_heights() {
        let (w, h) = (61, 47);
        let mut seed = 3u64;
        let mut next = |n: u64| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) % n
        };
        let z: Vec<f64> = (0..w * h).map(|i| ((i % w) as f64 * 0.31).sin() * 7.0 + (i / w) as f64 * 0.013 + next(1000) as f64 * 1e-3).collect();
        let r = Raster::new(&z, None, w, h).unwrap();
        let mut compared = 0;
        for case in 0..4000 {
            let mut p = [[0i64; 2]; 3];
            // Every other triangle within 4 × 4 samples (the tiny walk).
            let spread = (case % 2 == 0).then_some(LANES as u64);
            let (sx, sy) = spread.map_or((w as u64, h as u64), |s| (s, s));
            let base = [next(w as u64 - sx + 1) as i64, next(h as u64 - sy + 1) as i64];
            for q in &mut p {
                *q = [base[0] + next(sx) as i64, base[1] + next(sy) as i64];
            }
            match doubled_area(p) {
                0 => continue,
                a if a < 0 => p.swap(1, 2),
                _ => {}
            }
            let test = Test::new([0.05, 0.5, 2.0][case % 3], 10.0, case % 4 == 0);
            let (y0, y1, _) = extent(p);
            for rows in [(i64::MIN, i64::MAX), (y0 + 1, y1 - 1), (y0, y0 + 2)] {
                let scalar = scan_rows_with::<f64, Scalar>(&r, p, test, rows);
                #[cfg(target_arch = "x86_64")]
                if ScanKernel::Avx2.available() {
                    // SAFETY: the CPU has AVX2.
                    assert_eq!(scalar, unsafe { scan_rows_avx2(&r, p, test, rows) }, "case {case}: {p:?} rows {rows:?}");
                    compared += 1;
                }
                assert_eq!(scalar, scan_rows(&r, p, test, rows));
            }
        }
        assert!(compared == 0 || compared > 6000, "{compared}");
    }

    #[test]
    fn rejects_small_and_non_finite_rasters() {
        let z = vec![0f32; 5];
        assert!(Raster::new(&z, None, 5, 1).is_err());
        let z = vec![0f32, f32::NAN, 0.0, 0.0];
        assert!(Raster::new(&z, None, 2, 2).is_err());
    }
}
