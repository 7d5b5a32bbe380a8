//! The steepest-ascent forest of a surface: every sample points to its steepest higher neighbour.
//!
//! It is D8 flow on the inverted surface: paths climb, merge on crests and end at local maxima
//! (the roots). On −f it is the drainage tree, whose roots are the pits. "Higher" is a strict
//! total order, (height, −flat index), so plateaus have no ties.
//!
//! - [`trees`]: the steepest-ascent and steepest-descent forests in one pass;
//! - [`roots`], [`depths`]: where each sample's path ends, and in how many steps;
//! - [`accumulation`]: how many valid samples climb through each sample;
//! - [`summits`]: each root's exact topographic prominence on the 8-connected grid, and the key
//!   saddles where the roots merge; [`breach`] reroutes the minor roots over them.

use super::grid::{label, numpy_order, Grid, EIGHT, NONE};
use crate::error::{Error, Result};
use std::collections::HashMap;

/// The 8 neighbours (drow, dcol); a tie in slope goes to the first in this order. The first
/// four come before the sample in flat order.
pub const OFFSETS: [(isize, isize); 8] = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)];

/// The steepest-ascent forest of `f` and that of −f (steepest descent): each valid sample's
/// steepest higher (lower) valid neighbour, itself for roots and nodata. Slope ties go to the
/// first offset; height ties to the neighbour earlier in flat order (it counts as higher on f
/// and on −f); a NaN height is never a parent (nor has one).
pub fn trees(f: &[f64], valid: &[bool], g: Grid) -> (Vec<u32>, Vec<u32>) {
    let inv: [f64; 8] = OFFSETS.map(|(dr, dc)| 1.0 / (dr as f64).hypot(dc as f64));
    let mut up = vec![0u32; g.len()];
    let mut down = vec![0u32; g.len()];
    let row = |r: usize, up: &mut [u32], down: &mut [u32]| {
        for c in 0..g.w {
            let i = r * g.w + c;
            let (mut ku, mut kd) = (i, i);
            if valid[i] {
                let fi = f[i];
                let (mut best_up, mut best_down) = (-1.0f64, -1.0f64);
                for (k, &(dr, dc)) in OFFSETS.iter().enumerate() {
                    let Some(j) = g.step(r, c, dr, dc) else { continue };
                    if !valid[j] {
                        continue;
                    }
                    let nb = f[j];
                    let slope = (nb - fi) * inv[k];
                    let before = k < 4;
                    if (if before { nb >= fi } else { nb > fi }) && slope > best_up {
                        best_up = slope;
                        ku = j;
                    }
                    if (if before { nb <= fi } else { nb < fi }) && -slope > best_down {
                        best_down = -slope;
                        kd = j;
                    }
                }
            }
            up[c] = ku as u32;
            down[c] = kd as u32;
        }
    };
    {
        use rayon::prelude::*;
        up.par_chunks_mut(g.w).zip(down.par_chunks_mut(g.w)).enumerate().for_each(|(r, (u, d))| row(r, u, d));
    }
    (up, down)
}

/// Children lists of a parent array in CSR form (`start[p]..start[p+1]` index `child`), and
/// the samples in an order where each comes after its parent (roots first); an error names a
/// sample on a cycle or a parent outside the raster.
fn topological(parent: &[u32]) -> Result<Vec<u32>> {
    let n = parent.len();
    if let Some(i) = parent.iter().position(|&p| p as usize >= n) {
        return Err(Error::Parameter(format!("parent: sample {i} points to {}, outside the raster of {n} samples", parent[i])));
    }
    let mut start = vec![0u32; n + 1];
    for (i, &p) in parent.iter().enumerate() {
        if p as usize != i {
            start[p as usize + 1] += 1;
        }
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut child = vec![0u32; start[n] as usize];
    for (i, &p) in parent.iter().enumerate() {
        if p as usize != i {
            child[fill[p as usize] as usize] = i as u32;
            fill[p as usize] += 1;
        }
    }
    let mut order: Vec<u32> = (0..n as u32).filter(|&i| parent[i as usize] == i).collect();
    let mut k = 0;
    while k < order.len() {
        let v = order[k] as usize;
        order.extend_from_slice(&child[start[v] as usize..start[v + 1] as usize]);
        k += 1;
    }
    if order.len() < n {
        let mut seen = vec![false; n];
        order.iter().for_each(|&v| seen[v as usize] = true);
        let i = seen.iter().position(|&s| !s).unwrap_or(0);
        return Err(Error::Parameter(format!("parent: not a forest (sample {i} lies on a cycle)")));
    }
    Ok(order)
}

/// The root each sample's path ends in.
pub fn roots(parent: &[u32]) -> Result<Vec<u32>> {
    let order = topological(parent)?;
    let mut root = vec![0u32; parent.len()];
    for &v in &order {
        let p = parent[v as usize];
        root[v as usize] = if p == v { v } else { root[p as usize] };
    }
    Ok(root)
}

/// Number of steps from each sample to its root.
pub fn depths(parent: &[u32]) -> Result<Vec<u32>> {
    let order = topological(parent)?;
    let mut d = vec![0u32; parent.len()];
    for &v in &order {
        let p = parent[v as usize];
        if p != v {
            d[v as usize] = d[p as usize] + 1;
        }
    }
    Ok(d)
}

/// Valid samples whose path passes through each sample (itself included).
pub fn accumulation(parent: &[u32], valid: &[bool]) -> Result<Vec<u32>> {
    let order = topological(parent)?;
    let mut acc: Vec<u32> = valid.iter().map(|&v| v as u32).collect();
    for &v in order.iter().rev() {
        let p = parent[v as usize];
        if p != v {
            acc[p as usize] += acc[v as usize];
        }
    }
    Ok(acc)
}

/// The roots of a forest, their prominence, and how they merge.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Summits {
    /// Every valid root, ascending.
    pub roots: Vec<u32>,
    /// Each root's height above the highest saddle through which a higher root is reached (the
    /// highest root of a connected region of valid samples: above the region's lowest sample).
    pub prominence: Vec<f64>,
    /// (lower root, sample on its side, sample on the other side) per key saddle, highest
    /// saddle first: the lower root's prominence is its height above that saddle.
    pub merges: Vec<[u32; 3]>,
}

/// The saddle of a pair of touching basins: the highest min(f) over the 8-neighbour sample
/// pairs straddling their boundary, the first such pair (by direction (0, 1), (1, 0), (1, 1),
/// (1, −1), then row-major) winning ties.
#[derive(Clone, Copy)]
struct Saddle {
    height: f64,
    seq: (u8, u32),
    a: u32,
    b: u32,
}

impl Saddle {
    /// The better of two saddles of one basin pair (higher, then first; NaN loses like numpy's
    /// maximum would not: no valid sample is NaN, so this is never decided by it).
    fn better(self, o: Saddle) -> Saddle {
        if o.height > self.height || (o.height == self.height && o.seq < self.seq) {
            o
        } else {
            self
        }
    }
}

/// Per pair of touching basins (root a < root b), keyed (a, b): its saddle.
fn basin_saddles(f: &[f64], valid: &[bool], root: &[u32], g: Grid) -> Vec<((u32, u32), Saddle)> {
    use rayon::prelude::*;
    const DIRS: [(usize, isize); 4] = [(0, 1), (1, 0), (1, 1), (1, -1)];
    let rows_per_chunk = 64usize;
    let chunks = g.h.div_ceil(rows_per_chunk);
    let maps: Vec<HashMap<(u32, u32), Saddle>> = (0..chunks)
        .into_par_iter()
        .map(|k| {
            let mut m: HashMap<(u32, u32), Saddle> = HashMap::new();
            for (d, &(dr, dc)) in DIRS.iter().enumerate() {
                let c0 = if dc < 0 { 1 } else { 0 };
                let c1 = g.w - if dc > 0 { 1 } else { 0 };
                let r_end = (g.h - dr.min(g.h)).min((k + 1) * rows_per_chunk);
                for r in k * rows_per_chunk..r_end {
                    for c in c0..c1 {
                        let a = r * g.w + c;
                        let b = (r + dr) * g.w + c.wrapping_add_signed(dc);
                        let (ra, rb) = (root[a], root[b]);
                        if ra == rb || !valid[a] || !valid[b] {
                            continue;
                        }
                        let (a, b, ra, rb) = if ra > rb { (b, a, rb, ra) } else { (a, b, ra, rb) };
                        let s = Saddle { height: f[a].min(f[b]), seq: (d as u8, (r * g.w + c) as u32), a: a as u32, b: b as u32 };
                        m.entry((ra, rb)).and_modify(|old| *old = old.better(s)).or_insert(s);
                    }
                }
            }
            m
        })
        .collect();
    let mut all: HashMap<(u32, u32), Saddle> = HashMap::new();
    for m in maps {
        for (key, s) in m {
            all.entry(key).and_modify(|old| *old = old.better(s)).or_insert(s);
        }
    }
    let mut out: Vec<((u32, u32), Saddle)> = all.into_iter().collect();
    out.sort_unstable_by_key(|&(key, _)| key);
    out
}

/// Every valid root of `parent` (whose roots are `root`) and its prominence on the surface
/// `f`, with the key saddles (see [`Summits`]).
pub fn summits(f: &[f64], valid: &[bool], parent: &[u32], root: &[u32], g: Grid) -> Summits {
    let peaks: Vec<u32> = (0..g.len() as u32).filter(|&i| parent[i as usize] == i && valid[i as usize]).collect();
    let mut prom = vec![0.0f64; peaks.len()];
    let mut merges = Vec::new();
    if peaks.is_empty() {
        return Summits { roots: peaks, prominence: prom, merges };
    }
    let mut node = HashMap::with_capacity(peaks.len());
    for (k, &p) in peaks.iter().enumerate() {
        node.insert(p, k);
    }
    let mut edges = basin_saddles(f, valid, root, g);
    // Kruskal from the highest saddle down (ties: the smaller basin pair): the edges that join
    // two regions are the maximum spanning forest of the basin graph, and where two regions
    // meet, the lower top ends there.
    edges.sort_by(|x, y| numpy_order(-x.1.height, -y.1.height));
    let height: Vec<f64> = peaks.iter().map(|&p| f[p as usize]).collect();
    let mut top: Vec<usize> = (0..peaks.len()).collect();
    let mut merged = vec![false; peaks.len()];
    fn find(top: &mut [usize], mut i: usize) -> usize {
        while top[i] != i {
            top[i] = top[top[i]];
            i = top[i];
        }
        i
    }
    let higher = |i: usize, j: usize| height[i] > height[j] || (height[i] == height[j] && peaks[i] < peaks[j]);
    for &((ra, rb), s) in &edges {
        let (Some(&na), Some(&nb)) = (node.get(&ra), node.get(&rb)) else { continue };
        let (mut i, mut j) = (find(&mut top, na), find(&mut top, nb));
        if i == j {
            continue;
        }
        let (mut lo_side, mut hi_side) = (s.b, s.a); // j's basin holds b
        if higher(j, i) {
            std::mem::swap(&mut i, &mut j);
            std::mem::swap(&mut lo_side, &mut hi_side);
        }
        prom[j] = height[j] - s.height;
        top[j] = i;
        merged[j] = true;
        merges.push([peaks[j], lo_side, hi_side]);
    }
    // The top of each connected region of valid samples: its height above the region's bottom.
    let (labels, n) = label(valid, g, &EIGHT);
    let mut lowest = vec![f64::INFINITY; n as usize + 1];
    for i in 0..g.len() {
        if valid[i] && f[i] < lowest[labels[i] as usize] {
            lowest[labels[i] as usize] = f[i];
        }
    }
    for k in 0..peaks.len() {
        if !merged[k] {
            prom[k] = height[k] - lowest[labels[peaks[k] as usize] as usize];
        }
    }
    Summits { roots: peaks, prominence: prom, merges }
}

/// The forest with every root of prominence below `threshold` (or not above 0) rerouted over
/// its key saddle: the path from the saddle sample up to the root is reversed and the saddle
/// sample points across to the higher side. Merges come highest saddle first, so a lower
/// root's own minor roots were rerouted into it.
pub fn breach(parent: &[u32], s: &Summits, threshold: f64) -> Result<Vec<u32>> {
    let n = parent.len();
    let minor: std::collections::HashSet<u32> = s.roots.iter().zip(&s.prominence).filter(|&(_, &p)| p < threshold || p <= 0.0).map(|(&r, _)| r).collect();
    let mut up = parent.to_vec();
    for &[root, near, across] in &s.merges {
        if !minor.contains(&root) {
            continue;
        }
        if near as usize >= n || across as usize >= n {
            return Err(Error::Parameter(format!("merges: sample {} outside the raster of {n} samples", near.max(across))));
        }
        let (mut prev, mut v) = (across, near);
        // A path visits each sample once: more steps than samples is a cycle.
        let mut steps = 0usize;
        loop {
            let nxt = up[v as usize];
            if nxt as usize >= n {
                return Err(Error::Parameter(format!("parent: sample {v} points to {nxt}, outside the raster of {n} samples")));
            }
            up[v as usize] = prev;
            if nxt == v {
                break;
            }
            prev = v;
            v = nxt;
            steps += 1;
            if steps > n {
                return Err(Error::Parameter("parent: not a forest (a breached path runs in a cycle)".into()));
            }
        }
    }
    debug_assert!(up.iter().all(|&p| p != NONE));
    Ok(up)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cone_climbs_to_its_apex_and_drains_to_its_rim() {
        let g = Grid::new(5, 5).unwrap();
        let f: Vec<f64> = (0..25).map(|i| -(((i / 5) as f64 - 2.0).abs().max(((i % 5) as f64 - 2.0).abs()))).collect();
        let valid = vec![true; 25];
        let (up, down) = trees(&f, &valid, g);
        let root = roots(&up).unwrap();
        assert!(root.iter().all(|&r| r == 12));
        assert_eq!(down[12], 7); // the first of the steepest, in offset order
        let s = summits(&f, &valid, &up, &root, g);
        assert_eq!(s.roots, vec![12]);
        assert_eq!(s.prominence, vec![2.0]);
        let acc = accumulation(&up, &valid).unwrap();
        assert_eq!(acc[12], 25);
        assert_eq!(depths(&up).unwrap()[0], 2);
    }

    #[test]
    fn a_cycle_is_an_error_not_a_hang() {
        assert!(roots(&[1, 0]).is_err());
        assert!(accumulation(&[1, 2, 0], &[true; 3]).is_err());
        assert!(roots(&[5]).is_err());
    }

    #[test]
    fn two_summits_merge_at_their_saddle() {
        let g = Grid::new(1, 5).unwrap();
        let f = [0.0, 3.0, 1.0, 2.0, 0.0];
        let valid = [true; 5];
        let (up, _) = trees(&f, &valid, g);
        let root = roots(&up).unwrap();
        let s = summits(&f, &valid, &up, &root, g);
        assert_eq!(s.roots, vec![1, 3]);
        assert_eq!(s.prominence, vec![3.0, 1.0]);
        assert_eq!(s.merges, vec![[3, 3, 2]]);
        let b = breach(&up, &s, 2.0).unwrap();
        assert_eq!(b, vec![1, 1, 1, 2, 3]);
    }
}
