//! Exact sign of a short sum of products of `f64`s, by Shewchuk's error-free transformations.
//!
//! The refinement needs it for one question only, in the rare cases where rounding could
//! decide it: is |z − (w₀z₀ + w₁z₁ + w₂z₂)/d| ≤ tol, exactly? Multiplied out by d > 0 that is
//! the sign of two sums of products, each product split exactly into two doubles (FMA).

/// a + b = s + e exactly.
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bv = s - a;
    let av = s - bv;
    (s, (a - av) + (b - bv))
}

/// a · b = p + e exactly (barring overflow and underflow).
#[inline(always)]
fn two_product(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// Adds `b` to the expansion `e[..n]` (nonoverlapping components, increasing magnitude), in
/// place; returns the new length. Zero components are dropped, so `n` grows by at most one.
fn grow(e: &mut [f64], n: usize, b: f64) -> usize {
    let mut q = b;
    let mut m = 0;
    for i in 0..n {
        let (s, err) = two_sum(q, e[i]);
        if err != 0.0 {
            e[m] = err;
            m += 1;
        }
        q = s;
    }
    if q != 0.0 {
        e[m] = q;
        m += 1;
    }
    m
}

/// The most terms [`sign_of_dot`] takes (two expansion components each).
const MAX_TERMS: usize = 8;

/// The exact sign of Σ aᵢ·bᵢ, for at most `MAX_TERMS` terms.
pub fn sign_of_dot(terms: &[(f64, f64)]) -> i32 {
    assert!(terms.len() <= MAX_TERMS, "sign_of_dot takes at most {MAX_TERMS} terms");
    let mut e = [0.0f64; 2 * MAX_TERMS + 1];
    let mut n = 0;
    for &(a, b) in terms {
        let (p, err) = two_product(a, b);
        n = grow(&mut e, n, err);
        n = grow(&mut e, n, p);
    }
    match n.checked_sub(1).map(|i| e[i]) {
        Some(v) if v > 0.0 => 1,
        Some(v) if v < 0.0 => -1,
        _ => 0,
    }
}

/// Whether |z − (w₀z₀ + w₁z₁ + w₂z₂)/d| ≤ tol exactly, for integer weights (as exact doubles,
/// below 2^53) with d = w₀ + w₁ + w₂ > 0.
pub fn within(z: f64, w: [f64; 3], zc: [f64; 3], d: f64, tol: f64) -> bool {
    if let Some(off) = plain_offset(z, w, zc, d) {
        let (bound, err) = two_product(tol, d);
        if err == 0.0 {
            return off.abs() <= bound;
        }
    }
    within_by_expansions(z, w, zc, d, tol)
}

/// [`within`] by the expansions alone, whatever the inputs.
fn within_by_expansions(z: f64, w: [f64; 3], zc: [f64; 3], d: f64, tol: f64) -> bool {
    // z·d − Σ wᵢzᵢ − tol·d ≤ 0   and   Σ wᵢzᵢ − z·d − tol·d ≤ 0
    let over = [(z, d), (-w[0], zc[0]), (-w[1], zc[1]), (-w[2], zc[2]), (-tol, d)];
    let under = [(-z, d), (w[0], zc[0]), (w[1], zc[1]), (w[2], zc[2]), (-tol, d)];
    sign_of_dot(&over) <= 0 && sign_of_dot(&under) <= 0
}

/// z·d − Σ wᵢzᵢ when plain `f64` arithmetic computes it exactly (every product and every
/// partial sum without rounding, as with integer heights: the common case of a sample exactly
/// at tol), else `None`. A few operations, where the expansions take dozens.
#[inline]
fn plain_offset(z: f64, w: [f64; 3], zc: [f64; 3], d: f64) -> Option<f64> {
    let (p, e) = two_product(z, d);
    let mut exact = e == 0.0;
    let mut sum = p;
    for i in 0..3 {
        let (q, e) = two_product(w[i], zc[i]);
        let (s, f) = two_sum(sum, -q);
        exact &= (e == 0.0) & (f == 0.0);
        sum = s;
    }
    exact.then_some(sum)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decides_what_rounding_cannot() {
        // 0.1 + 0.2 vs 0.3: rounding says 0.30000000000000004 > 0.3; exactly, the doubles
        // nearest to 0.1 and 0.2 sum to more than the double nearest to 0.3.
        assert_eq!(sign_of_dot(&[(0.1, 1.0), (0.2, 1.0), (-0.3, 1.0)]), 1);
        assert_eq!(sign_of_dot(&[(3.0, 7.0), (-21.0, 1.0)]), 0);
        // A tie: the sample is exactly tol away.
        assert!(within(12.0, [1.0, 1.0, 2.0], [10.0, 10.0, 10.0], 4.0, 2.0));
        assert!(!within(12.0, [1.0, 1.0, 2.0], [10.0, 10.0, 10.0], 4.0, 1.9999999999999998));
        assert!(within(8.0, [1.0, 1.0, 2.0], [10.0, 10.0, 10.0], 4.0, 2.0));
    }

    /// The plain fast path decides exactly as the expansions do, where it applies (integer and
    /// dyadic heights, ties at tol among them) and falls back where it does not.
    #[test]
    fn plain_path_agrees_with_the_expansions() {
        let mut s = 11u64;
        let mut next = |n: u64| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 33) % n
        };
        let (mut plain, mut ties) = (0, 0);
        for case in 0..200_000 {
            let w = [next(400) as f64, next(400) as f64, next(400) as f64 + 1.0];
            let d = w[0] + w[1] + w[2];
            // Integer heights, quarter-metre heights, and fractional ones (no plain path).
            let scale = [1.0, 0.25, 0.1][case % 3];
            let zc = [next(50) as f64 * scale, next(50) as f64 * scale, next(50) as f64 * scale];
            let v = (w[0] * zc[0] + w[1] * zc[1] + w[2] * zc[2]) / d;
            let tol = [2.0, 0.5, 1.3][case % 3 / 2 + case % 2];
            // Near v ± tol: ties where the heights allow them.
            let z = ((v + if case % 2 == 0 { tol } else { -tol }) / scale).round() * scale + [0.0, scale, -scale][(case / 7) % 3];
            plain += plain_offset(z, w, zc, d).is_some() as usize;
            let expected = within_by_expansions(z, w, zc, d, tol);
            ties += (expected && !within_by_expansions(z, w, zc, d, tol.next_down())) as usize;
            assert_eq!(within(z, w, zc, d, tol), expected, "case {case}: z {z} w {w:?} zc {zc:?} tol {tol}");
        }
        assert!(plain > 100_000 && ties > 50, "plain {plain}, ties {ties}");
    }
}
