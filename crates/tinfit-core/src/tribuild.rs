//! TRIBUILD (Section 3.2): incremental Delaunay triangulation with points ordered by bins.
//!
//! The points are sorted into a grid of bins visited in the serpentine order of Fig. 8 (left to
//! right along the first row of bins, right to left along the next, ...), so that each point is
//! near the previous one and TRIFIND's walk from the last triangle is short. Each point is
//! then located, inserted and swapped by [`crate::insert`].
//!
//! Two domains:
//! * inside a rectangle: its four corners form the initial triangulation (the paper's setting,
//!   and the terrain tiles'); every point must lie in the rectangle;
//! * the convex hull of the points: the first three non-collinear points (in bin order) form
//!   the initial triangle, and points outside the current hull are inserted into its ghost
//!   triangles.

use crate::error::{Error, Result};
use crate::insert::Inserter;
use crate::mesh::Mesh;
use crate::predicates::Kernel;

/// Points per bin. The paper uses about √N bins (√N points per bin, walks of length ~N^¼);
/// measured here (benchmarks/delaunay.py, `bin_density`), a few points per bin is several
/// times faster at 10^6 points because every walk is then a step or two.
pub const DEFAULT_POINTS_PER_BIN: f64 = 2.0;

pub use crate::mesh::Triangulation;

/// Orders `points` by bins of about `per_bin` points each over the box `[x0, x1] × [y0, y1]`,
/// rows of bins bottom to top, alternating direction (Fig. 8). Stable: points of one bin keep
/// their input order, so of two coincident points the earlier one is inserted first.
pub fn bin_order<K: Kernel>(k: &K, points: &[u32], bbox: [f64; 4], per_bin: f64) -> Vec<u32> {
    let n = points.len();
    if n < 2 {
        return points.to_vec();
    }
    let [x0, y0, x1, y1] = bbox;
    let (w, h) = ((x1 - x0).max(f64::MIN_POSITIVE), (y1 - y0).max(f64::MIN_POSITIVE));
    let bins = (n as f64 / per_bin.max(1e-3)).max(1.0);
    // Square-ish bins: columns / rows follow the box's aspect ratio.
    let cols = ((bins * w / h).sqrt().round() as usize).clamp(1, n);
    let rows = ((bins / cols as f64).round() as usize).clamp(1, n);
    let (sx, sy) = (cols as f64 / w, rows as f64 / h);
    let key = |i: u32| -> usize {
        let [x, y] = k.xy(i);
        let c = (((x - x0) * sx) as usize).min(cols - 1);
        let r = (((y - y0) * sy) as usize).min(rows - 1);
        r * cols + if r.is_multiple_of(2) { c } else { cols - 1 - c }
    };
    // Counting sort on the serpentine bin key.
    let keys: Vec<u32> = points.iter().map(|&i| key(i) as u32).collect();
    let mut start = vec![0usize; rows * cols + 1];
    for &b in &keys {
        start[b as usize + 1] += 1;
    }
    for b in 0..rows * cols {
        start[b + 1] += start[b];
    }
    let mut out = vec![0u32; n];
    for (j, &b) in keys.iter().enumerate() {
        out[start[b as usize]] = points[j];
        start[b as usize] += 1;
    }
    out
}

/// SplitMix64 of an index: a fixed, platform-independent pseudo-random draw per point.
fn mix(i: u32) -> u64 {
    let mut z = (i as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The insertion order: rounds of growing size (1/8 of the points are in the rounds before the
/// last, 1/64 in those before that, ...), each round in serpentine bin order. Points are drawn
/// into rounds by a fixed hash of their index, so the order is deterministic.
///
/// Why rounds: with one serpentine pass, the points already inserted end in a straight front
/// whose far-reaching fan triangles have huge circumcircles, and every new point swaps dozens
/// of them (measured: 20–29 swaps per point on a 1000² grid, ~5 on uniform points); in convex-
/// hull mode a new point above a straight hull chain sees the whole chain. A coarse
/// triangulation from the earlier rounds keeps every circumcircle local (Amenta, Choi and
/// Rote's biased randomised insertion order), while the bins keep each walk short.
pub fn insertion_order<K: Kernel>(k: &K, points: &[u32], bbox: [f64; 4], per_bin: f64) -> Vec<u32> {
    const FIRST_ROUND: usize = 256;
    let n = points.len();
    let mut rounds = 0usize;
    while n >> (3 * (rounds + 1)) >= FIRST_ROUND {
        rounds += 1;
    }
    if rounds == 0 {
        return bin_order(k, points, bbox, per_bin);
    }
    // Round of a point: P(round ≥ r) = 8^−r, capped; inserted from the highest round down.
    let round_of = |i: u32| ((mix(i).leading_zeros() / 3) as usize).min(rounds);
    let mut groups: Vec<Vec<u32>> = vec![Vec::new(); rounds + 1];
    for &i in points {
        groups[rounds - round_of(i)].push(i);
    }
    let mut out = Vec::with_capacity(n);
    for g in &groups {
        out.extend(bin_order(k, g, bbox, per_bin));
    }
    out
}

fn bounding_box<K: Kernel>(k: &K, points: &[u32]) -> [f64; 4] {
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for &i in points {
        let [x, y] = k.xy(i);
        b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
    }
    b
}

fn insert_all<K: Kernel>(ins: &mut Inserter<&K>, order: &[u32], skip: &[u32]) -> Result<Vec<u32>> {
    let mut duplicates = Vec::new();
    for &p in order {
        if skip.contains(&p) {
            continue;
        }
        if let Some(d) = ins.insert(p)? {
            duplicates.push(d);
        }
    }
    duplicates.sort_unstable();
    Ok(duplicates)
}

/// Every point lies in the closed rectangle [x0, x1] × [y0, y1].
pub fn check_inside<K: Kernel>(k: &K, points: &[u32], [x0, y0, x1, y1]: [f64; 4]) -> Result<()> {
    for &i in points {
        let [x, y] = k.xy(i);
        if !(x0 <= x && x <= x1 && y0 <= y && y <= y1) {
            return Err(Error::OutsideRectangle { index: i as usize, x, y });
        }
    }
    Ok(())
}

/// Delaunay triangulation of `points` (indices into the kernel) inside the rectangle whose
/// corners are the kernel points `corners`, counter-clockwise from the lower left. Points on
/// a corner count as duplicates.
pub fn tribuild_in_rectangle<K: Kernel>(k: &K, points: &[u32], corners: [u32; 4], per_bin: f64) -> Result<Triangulation> {
    let [c0, _, c2, _] = corners;
    let ([x0, y0], [x1, y1]) = (k.xy(c0), k.xy(c2));
    if !(x0 < x1 && y0 < y1) {
        return Err(Error::BadRectangle { x0, y0, x1, y1 });
    }
    check_inside(k, points, [x0, y0, x1, y1])?;
    let order = insertion_order(k, points, [x0, y0, x1, y1], per_bin);
    let [a, b, c, d] = corners;
    let mut ins = Inserter::new(k, Mesh::from_quad(a, b, c, d));
    let duplicates = insert_all(&mut ins, &order, &[])?;
    Ok(Triangulation { mesh: ins.mesh, duplicates })
}

/// Delaunay triangulation of `points` (indices into the kernel), bounded by their convex hull.
pub fn tribuild<K: Kernel>(k: &K, points: &[u32], per_bin: f64) -> Result<Triangulation> {
    let order = insertion_order(k, points, bounding_box(k, points), per_bin);
    let seed = seed_triangle(k, &order)?;
    let mut ins = Inserter::new(k, Mesh::from_triangle(seed[0], seed[1], seed[2]));
    let duplicates = insert_all(&mut ins, &order, &seed)?;
    Ok(Triangulation { mesh: ins.mesh, duplicates })
}

/// The first three non-collinear points in `order`, counter-clockwise.
fn seed_triangle<K: Kernel>(k: &K, order: &[u32]) -> Result<[u32; 3]> {
    let Some(&a) = order.first() else { return Err(Error::TooFewPoints { distinct: 0 }) };
    let Some(&b) = order.iter().find(|&&q| !k.same(a, q)) else {
        return Err(Error::TooFewPoints { distinct: 1 });
    };
    match order.iter().find(|&&r| k.orient(a, b, r) != 0) {
        Some(&c) if k.orient(a, b, c) > 0 => Ok([a, b, c]),
        Some(&c) => Ok([a, c, b]),
        None => {
            let mut v: Vec<u32> = order.to_vec();
            v.sort_by(|&p, &q| k.lex_cmp(p, q));
            v.dedup_by(|p, q| k.same(*p, *q));
            let n = v.len();
            Err(if n < 3 { Error::TooFewPoints { distinct: n } } else { Error::AllCollinear { distinct: n } })
        }
    }
}
