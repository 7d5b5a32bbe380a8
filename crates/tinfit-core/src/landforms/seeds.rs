//! Section 4.4 of the paper, on a grid: the seeds and segments of a feature-fitted TIN.
//!
//! L = the extrema, the segments are the straight pieces of every ridge and valley polyline,
//! E the end points of the segments kept. Where two segments cross properly or overlap along a
//! stretch, the shorter is dropped (longest first; then ridges before valleys, then by
//! position). Every element of L ∪ E strictly inside a kept segment's diametral circle,
//! (2q − a − b)² < (b − a)², is projected onto it and snapped to the nearest lattice point of
//! the segment, a + k·(b − a)/g with g = gcd(|dx|, |dy|) and
//! k = ⌊(2g·(q − a)·(b − a) + |b − a|²) / (2|b − a|²)⌋ (rounding half up); an end point adds
//! nothing, any other splits the segment there. One pass: the split points are not projected
//! again. Everything is exact integer arithmetic (i64, i128 where products need it) on
//! coordinates in 0 … 2^30 − 1. The description of `tinfit/landforms/seeds.py` holds the
//! guarantees.

use super::grid::FastSet;
use crate::error::{Error, Result};

/// The largest coordinate (exclusive) a sample may have.
pub const COORD_LIMIT: i64 = 1 << 30;

/// What [`section44`] makes: unique seeds sorted by (row, column), segments as sorted unique
/// pairs of seed indices (smaller first), and its counts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Seeding {
    pub seeds: Vec<[i64; 2]>,
    pub segments: Vec<[i64; 2]>,
    /// Segments dropped where they crossed or overlapped a longer one.
    pub dropped: usize,
    /// Points of L ∪ E that split a segment (|P|, with repeats).
    pub projections: usize,
}

/// A segment (ax, ay, bx, by), a before b in (row, column) order.
type Seg = [i64; 4];

/// Row-major order of two (column, row) points.
#[inline]
fn key(p: [i64; 2]) -> (i64, i64) {
    (p[1], p[0])
}

/// The segments of the lines (repeated vertices skipped, each oriented, the first of equal
/// ones kept) and each one's kind (the index into `lines` it came from: ridges first).
fn segments(lines: &[(&[[i64; 2]], u8)]) -> (Vec<Seg>, Vec<u8>) {
    let mut seen: FastSet<Seg> = FastSet::default();
    let (mut s, mut kinds) = (Vec::new(), Vec::new());
    for &(line, kind) in lines {
        for p in line.windows(2) {
            let (mut a, mut b) = (p[0], p[1]);
            if a == b {
                continue;
            }
            if key(b) < key(a) {
                std::mem::swap(&mut a, &mut b);
            }
            let seg = [a[0], a[1], b[0], b[1]];
            if seen.insert(seg) {
                s.push(seg);
                kinds.push(kind);
            }
        }
    }
    (s, kinds)
}

#[inline]
fn orient(ax: i64, ay: i64, bx: i64, by: i64, cx: i64, cy: i64) -> i64 {
    (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
}

/// The two segments cross properly or overlap along a stretch of positive length.
fn conflict(a: &Seg, b: &Seg) -> bool {
    let o1 = orient(a[0], a[1], a[2], a[3], b[0], b[1]);
    let o2 = orient(a[0], a[1], a[2], a[3], b[2], b[3]);
    let o3 = orient(b[0], b[1], b[2], b[3], a[0], a[1]);
    let o4 = orient(b[0], b[1], b[2], b[3], a[2], a[3]);
    if o1.signum() * o2.signum() < 0 && o3.signum() * o4.signum() < 0 {
        return true;
    }
    if o1 != 0 || o2 != 0 {
        return false;
    }
    // Collinear: positions along a's direction; overlapping intervals of positive length.
    let (dx, dy) = (a[2] - a[0], a[3] - a[1]);
    let t1 = (b[0] - a[0]) * dx + (b[1] - a[1]) * dy;
    let t2 = (b[2] - a[0]) * dx + (b[3] - a[1]) * dy;
    let lo = t1.min(t2).max(0);
    let hi = t1.max(t2).min(dx * dx + dy * dy);
    hi > lo
}

/// Keeps, longest first (then ridges before valleys, then by position), every segment that
/// meets no kept one; returns the mask of kept segments.
fn resolve(s: &[Seg], kinds: &[u8]) -> Vec<bool> {
    let n = s.len();
    let x0: Vec<i64> = s.iter().map(|v| v[0].min(v[2])).collect();
    let x1: Vec<i64> = s.iter().map(|v| v[0].max(v[2])).collect();
    // Sweep in x: a segment may meet those starting (in x) before it ends.
    let mut by_x: Vec<usize> = (0..n).collect();
    by_x.sort_by_key(|&i| x0[i]);
    let mut partners: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (k, &i) in by_x.iter().enumerate() {
        let (ylo, yhi) = (s[i][1], s[i][3]); // a before b in row order: ay ≤ by
        for &j in &by_x[k + 1..] {
            if x0[j] > x1[i] {
                break;
            }
            if s[j][1] <= yhi && ylo <= s[j][3] && conflict(&s[i], &s[j]) {
                partners[i].push(j);
                partners[j].push(i);
            }
        }
    }
    let length2 = |v: &Seg| (v[2] - v[0]) * (v[2] - v[0]) + (v[3] - v[1]) * (v[3] - v[1]);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(length2(&s[i])), kinds[i], s[i][1], s[i][0], s[i][3], s[i][2]));
    let mut rank = vec![0usize; n];
    for (r, &i) in order.iter().enumerate() {
        rank[i] = r;
    }
    let mut keep = vec![true; n];
    for &u in &order {
        if partners[u].iter().any(|&v| keep[v] && rank[v] < rank[u]) {
            keep[u] = false;
        }
    }
    keep
}

fn gcd(mut a: i64, mut b: i64) -> i64 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.abs()
}

/// The points of `q` in buckets of a square grid, for circle queries.
struct Buckets {
    side: i64,
    x0: i64,
    y0: i64,
    nx: i64,
    ny: i64,
    start: Vec<usize>,
    points: Vec<[i64; 2]>,
}

impl Buckets {
    fn new(q: &[[i64; 2]]) -> Buckets {
        let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for p in q {
            (x0, y0, x1, y1) = (x0.min(p[0]), y0.min(p[1]), x1.max(p[0]), y1.max(p[1]));
        }
        if q.is_empty() {
            (x0, y0, x1, y1) = (0, 0, 0, 0);
        }
        // About one point a bucket.
        let area = ((x1 - x0 + 1) as f64) * ((y1 - y0 + 1) as f64);
        let side = ((area / q.len().max(1) as f64).sqrt().ceil() as i64).max(1);
        let (nx, ny) = ((x1 - x0) / side + 1, (y1 - y0) / side + 1);
        let cell = |p: &[i64; 2]| (((p[1] - y0) / side) * nx + (p[0] - x0) / side) as usize;
        let mut start = vec![0usize; (nx * ny) as usize + 1];
        q.iter().for_each(|p| start[cell(p) + 1] += 1);
        for k in 0..start.len() - 1 {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut points = vec![[0, 0]; q.len()];
        for p in q {
            let c = cell(p);
            points[fill[c]] = *p;
            fill[c] += 1;
        }
        Buckets { side, x0, y0, nx, ny, start, points }
    }

    /// Calls `f` on every point with `lo ≤ x ≤ hi` (both coordinates), and maybe a few more.
    fn around(&self, lo: [i64; 2], hi: [i64; 2], mut f: impl FnMut([i64; 2])) {
        let cx0 = ((lo[0] - self.x0).max(0) / self.side).min(self.nx - 1);
        let cx1 = ((hi[0] - self.x0).max(-1) / self.side).min(self.nx - 1);
        let cy0 = ((lo[1] - self.y0).max(0) / self.side).min(self.ny - 1);
        let cy1 = ((hi[1] - self.y0).max(-1) / self.side).min(self.ny - 1);
        if hi[0] < self.x0 || hi[1] < self.y0 {
            return;
        }
        for cy in cy0..=cy1 {
            let row = (cy * self.nx) as usize;
            for &p in &self.points[self.start[row + cx0 as usize]..self.start[row + cx1 as usize + 1]] {
                f(p);
            }
        }
    }
}

/// Seeds L ∪ E ∪ P and the segments between them. `extrema`: (column, row) samples of L;
/// `lines`: each polyline's (column, row) vertices and its kind (0 ridge, 1 valley; the
/// earlier line wins a tie of equal segments).
pub fn section44(extrema: &[[i64; 2]], lines: &[(&[[i64; 2]], u8)]) -> Result<Seeding> {
    let (s, kinds) = segments(lines);
    let out_of_range = |p: &[i64]| p.iter().any(|&v| !(0..COORD_LIMIT).contains(&v));
    if extrema.iter().any(|p| out_of_range(p)) || s.iter().any(|v| out_of_range(v)) {
        return Err(Error::Parameter("features: sample coordinates must lie in 0 … 2^30 − 1".into()));
    }
    let keep = resolve(&s, &kinds);
    let dropped = keep.iter().filter(|&&k| !k).count();
    let s: Vec<Seg> = s.iter().zip(&keep).filter(|&(_, &k)| k).map(|(v, _)| *v).collect();

    let mut q: Vec<[i64; 2]> = extrema.iter().copied().chain(s.iter().flat_map(|v| [[v[0], v[1]], [v[2], v[3]]])).collect();
    q.sort_unstable();
    q.dedup();
    let buckets = Buckets::new(&q);
    let mut projections = 0usize;
    let mut pieces: Vec<Seg> = Vec::with_capacity(s.len());
    let mut ks: Vec<i64> = Vec::new();
    for v in &s {
        let [ax, ay, bx, by] = *v;
        let (dx, dy) = (bx - ax, by - ay);
        let den = dx * dx + dy * dy;
        let g = gcd(dx, dy);
        // The circle's bounding box, in doubled coordinates: |2q − (a + b)| ≤ ⌈√den⌉.
        let reach = (den as f64).sqrt().ceil() as i64 + 1;
        let (sx, sy) = (ax + bx, ay + by);
        ks.clear();
        buckets.around([(sx - reach).div_euclid(2), (sy - reach).div_euclid(2)], [(sx + reach).div_euclid(2) + 1, (sy + reach).div_euclid(2) + 1], |p| {
            let (ex, ey) = ((2 * p[0] - sx) as i128, (2 * p[1] - sy) as i128);
            if ex * ex + ey * ey < den as i128 {
                let dot = ((p[0] - ax) * dx + (p[1] - ay) * dy) as i128;
                let k = (2 * g as i128 * dot + den as i128).div_euclid(2 * den as i128);
                if 0 < k && k < g as i128 {
                    ks.push(k as i64);
                    projections += 1;
                }
            }
        });
        if ks.is_empty() {
            pieces.push(*v);
            continue;
        }
        ks.sort_unstable();
        ks.dedup();
        let (ux, uy) = (dx / g, dy / g);
        let mut prev = 0;
        for &k in ks.iter().chain(std::iter::once(&g)) {
            pieces.push([ax + prev * ux, ay + prev * uy, ax + k * ux, ay + k * uy]);
            prev = k;
        }
    }

    let mut seeds: Vec<[i64; 2]> = extrema.iter().copied().chain(pieces.iter().flat_map(|v| [[v[0], v[1]], [v[2], v[3]]])).collect();
    seeds.sort_unstable_by_key(|&p| key(p));
    seeds.dedup();
    let index = |p: [i64; 2]| seeds.binary_search_by_key(&key(p), |&s| key(s)).unwrap_or(0) as i64;
    let mut segs: Vec<[i64; 2]> = pieces
        .iter()
        .map(|v| {
            let (i, j) = (index([v[0], v[1]]), index([v[2], v[3]]));
            [i.min(j), i.max(j)]
        })
        .collect();
    segs.sort_unstable();
    segs.dedup();
    Ok(Seeding { seeds, segments: segs, dropped, projections })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_crossing_drops_the_shorter_and_a_t_splits() {
        let ridge: &[[i64; 2]] = &[[0, 0], [10, 10]];
        let valley: &[[i64; 2]] = &[[0, 10], [6, 4]];
        let s = section44(&[], &[(ridge, 0), (valley, 1)]).unwrap();
        assert_eq!((s.dropped, s.seeds.clone(), s.segments.clone()), (1, vec![[0, 0], [10, 10]], vec![[0, 1]]));
        let a: &[[i64; 2]] = &[[0, 20], [10, 20]];
        let b: &[[i64; 2]] = &[[5, 25], [5, 20]];
        let s = section44(&[], &[(a, 0), (b, 1)]).unwrap();
        assert_eq!(s.seeds, vec![[0, 20], [5, 20], [10, 20], [5, 25]]);
        assert_eq!(s.segments, vec![[0, 1], [1, 2], [1, 3]]);
        assert_eq!(s.projections, 1);
    }

    #[test]
    fn a_diagonal_foot_rounds_half_up() {
        let r: &[[i64; 2]] = &[[50, 0], [56, 6]];
        let s = section44(&[[52, 3]], &[(r, 0)]).unwrap();
        assert!(s.seeds.contains(&[53, 3]) && s.projections == 1 && s.segments.len() == 2);
        assert!(section44(&[[-1, 0]], &[]).is_err());
    }
}
