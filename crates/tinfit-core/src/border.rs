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

use crate::exact;

/// Indices (ascending) of the samples of `z` to keep as vertices. `valid[i] == false` samples
/// (nodata) never count. Always keeps both ends.
pub fn simplify(z: &[f64], valid: &[bool], tol: f64) -> Vec<usize> {
    let n = z.len();
    if n <= 2 {
        return (0..n).collect();
    }
    let mut keep = vec![0, n - 1];
    // An explicit stack of segments (i, j) still to check: no recursion depth to overflow.
    let mut stack = vec![(0usize, n - 1)];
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
