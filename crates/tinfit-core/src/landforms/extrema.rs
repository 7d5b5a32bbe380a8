//! Peaks (and, on the negated surface, pits): the prominent roots of the steepest-ascent
//! forest, returned at a sample of the original raster.
//!
//! 1. Candidates: roots of prominence at least the threshold and above 0, not on the data's
//!    edge (every neighbour a valid sample: where the data stops is no summit).
//! 2. Separation: by decreasing prominence (ties: flat index), a candidate closer than
//!    `separation` samples to a kept one is dropped.
//! 3. Each is put back on the highest original sample of its own basin within `snap` samples
//!    (ties: the first in row-major order); two that land on one sample keep the first.

use super::flow::Summits;
use super::grid::{numpy_order, FastSet, Grid};

/// Extrema in the order of [`select`]: (column, row), the height of `z` there, prominence.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Extrema {
    pub at: Vec<[i64; 2]>,
    pub height: Vec<f64>,
    pub prominence: Vec<f64>,
}

/// The peaks of `sign · z` among the roots of `s` (`basin`: each sample's basin, the position
/// of its root in `s.roots`; only `valid` samples with 8 valid neighbours count), most
/// prominent first (ties: by row, then column); their heights are those of `z`.
#[allow(clippy::too_many_arguments)]
pub fn select(z: &[f64], sign: f64, valid: &[bool], basin: &[u32], s: &Summits, g: Grid, prominence: f64, separation: f64, snap: usize) -> Extrema {
    let inner = |i: usize| inner(valid, g, i);
    // (root, prominence, basin number)
    let mut cand: Vec<(u32, f64, u32)> = (0..s.roots.len())
        .filter(|&k| s.prominence[k] >= prominence && s.prominence[k] > 0.0 && inner(s.roots[k] as usize))
        .map(|k| (s.roots[k], s.prominence[k], k as u32))
        .collect();
    cand.sort_by(|a, b| numpy_order(-a.1, -b.1).then(a.0.cmp(&b.0)));

    if separation > 0.0 && cand.len() > 1 {
        cand = separate(&cand, g, separation);
    }

    let mut out = Extrema::default();
    let mut taken = FastSet::default();
    for &(p, prom, k) in &cand {
        let (r, c) = (p as usize / g.w, p as usize % g.w);
        let mut best: Option<(usize, f64)> = None;
        for rr in r.saturating_sub(snap)..r.saturating_add(snap).saturating_add(1).min(g.h) {
            for cc in c.saturating_sub(snap)..c.saturating_add(snap).saturating_add(1).min(g.w) {
                let i = rr * g.w + cc;
                if basin[i] != k || !inner(i) {
                    continue;
                }
                // np.argmax: the first of the largest (a NaN counts as the largest).
                let v = sign * z[i];
                if best.is_none_or(|(_, b)| v > b || (v.is_nan() && !b.is_nan())) {
                    best = Some((i, v));
                }
            }
        }
        // The root itself is in its window and basin, and inner: there is always a best.
        let Some((i, v)) = best else { continue };
        if taken.insert(i) {
            out.at.push([(i % g.w) as i64, (i / g.w) as i64]);
            out.height.push(sign * v);
            out.prominence.push(prom);
        }
    }
    out
}

/// Sample i is valid and so are its 8 neighbours (all in the raster).
fn inner(valid: &[bool], g: Grid, i: usize) -> bool {
    let (r, c) = (i / g.w, i % g.w);
    r > 0 && c > 0 && r + 1 < g.h && c + 1 < g.w && [i - g.w, i, i + g.w].iter().all(|&m| valid[m - 1] && valid[m] && valid[m + 1])
}

/// The candidates (in order) not closer than `separation` to an earlier kept one. "Closer":
/// squared distance at most (separation·(1 − 1e-12))², as the k-d tree's closed ball shrunk by
/// a hair decided it (integer squared distances are exact).
fn separate<T: Copy>(cand: &[(u32, f64, T)], g: Grid, separation: f64) -> Vec<(u32, f64, T)> {
    let r = separation * (1.0 - 1e-12);
    let r2 = r * r;
    // Buckets of side ≥ r (and not too many): a ball meets at most 3×3 of them.
    let side = (r.ceil().max(16.0)).min(g.w.max(g.h) as f64) as usize;
    let (bw, bh) = (g.w.div_ceil(side), g.h.div_ceil(side));
    let mut bucket: Vec<Vec<usize>> = vec![Vec::new(); bw * bh];
    for (k, &(p, _, _)) in cand.iter().enumerate() {
        let (y, x) = (p as usize / g.w, p as usize % g.w);
        bucket[(y / side) * bw + x / side].push(k);
    }
    let mut dropped = vec![false; cand.len()];
    for (i, &(p, _, _)) in cand.iter().enumerate() {
        if dropped[i] {
            continue;
        }
        let (y, x) = (p as usize / g.w, p as usize % g.w);
        let (by, bx) = (y / side, x / side);
        for yy in by.saturating_sub(1)..(by + 2).min(bh) {
            for xx in bx.saturating_sub(1)..(bx + 2).min(bw) {
                for &j in &bucket[yy * bw + xx] {
                    if j <= i || dropped[j] {
                        continue;
                    }
                    let q = cand[j].0 as usize;
                    let (dy, dx) = ((q / g.w) as f64 - y as f64, (q % g.w) as f64 - x as f64);
                    if dx * dx + dy * dy <= r2 {
                        dropped[j] = true;
                    }
                }
            }
        }
    }
    cand.iter().zip(&dropped).filter(|&(_, &d)| !d).map(|(&c, _)| c).collect()
}
