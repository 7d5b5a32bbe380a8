//! Tile borders (1-D seams): the vertices on a shared border are a function of that border's
//! samples and the tolerance alone, so both neighbours compute the same ones.
//!
//! The border profile is simplified greedily, as the refinement does in 2-D: keep the two ends;
//! repeatedly keep the sample farthest (vertically) from the polyline of kept samples, until
//! every valid sample is within the tolerance — decided exactly like the 2-D test (computed
//! float64 error within tol and exact error within tol). Segments are independent once split,
//! so the recursion below gives the same set as a global worst-first loop; ties go to the
//! lower index, and callers pass the profile in one canonical direction (west→east,
//! north→south), so the result cannot depend on which tile asks.

//!
//! That rule sees the border alone: where the terrain curves across a border but not along it,
//! the 2-D fit beside it needs vertices the profile does not, and long border edges face thin
//! triangles (rough fBm at 3 % of the relief: the 5th percentile of the smallest angle of the
//! triangles at tile borders was 0.36–0.44 of the interior's). [`band_vertices`] also reads a
//! band of rows on both sides of the border, which both neighbours read identically: a border
//! edge stays only if, on each side, one plane through it holds the band's samples within
//! tol to a depth of a quarter of its length — a triangle on it could then be well shaped.

use crate::exact;
use crate::raster::{Height, Raster};

/// Rows on each side of the border that [`band_vertices`] reads (the deepest check).
pub const BAND: usize = 32;

/// A border edge of length L is checked to a depth of L / `DEPTH_PER_LENGTH` rows (measured on
/// fBm and jacksboro, tiles of 128² and 256²: a half gives the same angles for 1.5–3× the
/// extra vertices of a quarter).
const DEPTH_PER_LENGTH: usize = 4;

/// Indices (ascending) of the samples of `z` to keep as vertices. `valid[i] == false` samples
/// (nodata) never count. Always keeps both ends.
pub fn simplify(z: &[f64], valid: &[bool], tol: f64) -> Vec<usize> {
    let n = z.len();
    if n <= 2 {
        return (0..n).collect();
    }
    simplify_from(z, valid, tol, vec![0, n - 1])
}

/// [`simplify`] starting from the kept samples `keep` (both ends among them): every segment
/// between consecutive kept samples is split until its samples pass.
fn simplify_from(z: &[f64], valid: &[bool], tol: f64, mut keep: Vec<usize>) -> Vec<usize> {
    keep.sort_unstable();
    keep.dedup();
    // An explicit stack of segments (i, j) still to check: no recursion depth to overflow.
    let mut stack: Vec<(usize, usize)> = keep.windows(2).map(|w| (w[0], w[1])).collect();
    while let Some((i, j)) = stack.pop() {
        if let Some(k) = worst_outside(z, valid, tol, i, j) {
            keep.push(k);
            stack.push((k, j));
            stack.push((i, k));
        }
    }
    keep.sort_unstable();
    keep
}

/// The border vertices of row `mid` of `band` (rows on both sides of a border, in the
/// border's canonical direction: a column border transposed, north→south along the row):
/// [`simplify`]'s, then every border edge split at its middle sample until, on each side, one
/// plane through the edge holds the band's valid samples within `tol` (to the depth the edge's
/// length asks, see [`DEPTH_PER_LENGTH`]), then split again until the row passes along the
/// polyline. A function of the band's samples alone, so both neighbours find the same.
pub fn band_vertices<Z: Height>(band: &Raster<Z>, mid: usize, tol: f64) -> Vec<usize> {
    let w = band.width;
    let row: Vec<f64> = band.z[mid * w..(mid + 1) * w].iter().map(|v| v.to_f64()).collect();
    let valid: Vec<bool> = (mid * w..(mid + 1) * w).map(|i| band.is_valid(i)).collect();
    let mut keep = simplify(&row, &valid, tol);
    let mut stack: Vec<(usize, usize)> = keep.windows(2).map(|p| (p[0], p[1])).collect();
    while let Some((i, j)) = stack.pop() {
        if j - i < 2 {
            continue;
        }
        let depth = (j - i).div_ceil(DEPTH_PER_LENGTH).min(BAND);
        if side_is_planar(band, &row, mid, i, j, depth, tol, 1) && side_is_planar(band, &row, mid, i, j, depth, tol, -1) {
            continue;
        }
        let m = (i + j) / 2;
        keep.push(m);
        stack.push((m, j));
        stack.push((i, m));
    }
    simplify_from(&row, &valid, tol, keep)
}

/// Whether one plane through the border edge i–j (heights `row[i]`, `row[j]`) holds the valid
/// samples of columns i..=j in the `depth` rows on side `side` (+1 below `mid`, −1 above)
/// within `tol`: the planes through the edge differ by their slope s across it, and each
/// sample bounds s to an interval; the edge passes if the intervals meet.
#[allow(clippy::too_many_arguments)]
fn side_is_planar<Z: Height>(band: &Raster<Z>, row: &[f64], mid: usize, i: usize, j: usize, depth: usize, tol: f64, side: i64) -> bool {
    let (zi, zj, d) = (row[i], row[j], (j - i) as f64);
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for t in 1..=depth as i64 {
        let y = mid as i64 + side * t;
        if y < 0 || y >= band.height as i64 {
            break;
        }
        let start = y as usize * band.width;
        for x in i..=j {
            let k = start + x;
            if !band.is_valid(k) {
                continue;
            }
            let line = (zi * (j - x) as f64 + zj * (x - i) as f64) / d;
            let r = band.z[k].to_f64() - line;
            lo = lo.max((r - tol) / t as f64);
            hi = hi.min((r + tol) / t as f64);
        }
        if lo > hi {
            return false;
        }
    }
    true
}

/// The sample strictly between i and j farthest from the chord i–j that fails the tolerance,
/// or None when all pass.
fn worst_outside(z: &[f64], valid: &[bool], tol: f64, i: usize, j: usize) -> Option<usize> {
    let d = (j - i) as f64;
    let (zi, zj) = (z[i], z[j]);
    let mut best: Option<(f64, usize)> = None;
    for k in i + 1..j {
        if !valid[k] {
            continue;
        }
        let (wi, wj) = ((j - k) as f64, (k - i) as f64);
        let e = (z[k] - (wi * zi + wj * zj) / d).abs();
        let fails = e > tol || !exact::within(z[k], [wi, wj, 0.0], [zi, zj, 0.0], d, tol);
        if fails && best.is_none_or(|(b, _)| e > b) {
            best = Some((e, k));
        }
    }
    best.map(|(_, k)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_keeps_its_ends_and_a_bump_its_top() {
        let line: Vec<f64> = (0..10).map(|i| 2.0 * i as f64).collect();
        assert_eq!(simplify(&line, &[true; 10], 0.1), vec![0, 9]);
        let mut bump = vec![0.0; 11];
        bump[5] = 3.0;
        assert_eq!(simplify(&bump, &[true; 11], 1.0), vec![0, 4, 5, 6, 10]);
        assert_eq!(simplify(&bump, &[true; 11], 3.0), vec![0, 10]);
    }

    /// A valley along the border: nearly flat along it, so the 1-D rule keeps few vertices; its
    /// sides curve, so the band splits the border edges; a V-shaped valley (planar sides) does
    /// not need them; and the row still passes along the polyline.
    #[test]
    fn a_band_across_a_curved_valley_splits_the_border() {
        let (w, h, mid) = (129usize, 65usize, 32usize);
        let surface = |f: &dyn Fn(f64) -> f64| -> Vec<f64> { (0..w * h).map(|i| f((i / w) as f64 - mid as f64) + 0.001 * ((i % w) as f64).powi(2)).collect() };
        let curved = surface(&|y| 0.05 * y * y);
        let vee = surface(&|y| 3.0 * y.abs());
        let row = &curved[mid * w..(mid + 1) * w];
        let one_d = simplify(row, &vec![true; w], 0.5);
        let split = band_vertices(&Raster::new(&curved, None, w, h).unwrap(), mid, 0.5);
        assert!(split.len() > one_d.len() + 2, "1-D {one_d:?}, band {split:?}");
        assert_eq!((split[0], split[split.len() - 1]), (0, w - 1));
        assert!(split.windows(2).all(|p| p[0] < p[1]));
        for p in split.windows(2) {
            assert!(worst_outside(row, &vec![true; w], 0.5, p[0], p[1]).is_none());
        }
        assert_eq!(band_vertices(&Raster::new(&vee, None, w, h).unwrap(), mid, 0.5), one_d);
        // Nodata beside the border: nothing to hold, the 1-D rule alone.
        let mut mask = vec![0u8; w * h];
        mask[mid * w..(mid + 1) * w].fill(1);
        assert_eq!(band_vertices(&Raster::new(&curved, Some(&mask), w, h).unwrap(), mid, 0.5), one_d);
        // A band with the border as its last row (the raster's own edge) checks one side.
        let top = Raster::new(&curved[..(mid + 1) * w], None, w, mid + 1).unwrap();
        assert!(band_vertices(&top, mid, 0.5).len() > one_d.len());
    }

    #[test]
    fn nodata_is_ignored_and_reversal_is_symmetric() {
        let z = [0.0, 9.0, 1.0, 7.0, 2.0, 0.5, 4.0];
        let mut v = [true; 7];
        v[1] = false;
        let a = simplify(&z, &v, 0.5);
        assert!(!a.contains(&1));
        let zr: Vec<f64> = z.iter().rev().copied().collect();
        let vr: Vec<bool> = v.iter().rev().copied().collect();
        // Reversal is not guaranteed to give the mirror image under ties; here there are none.
        let b: Vec<usize> = simplify(&zr, &vr, 0.5).into_iter().map(|i| 6 - i).rev().collect();
        assert_eq!(a, b);
    }
}
