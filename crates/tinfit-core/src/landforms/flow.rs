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

use super::grid::{label, numpy_order, Connectivity, FastMap, FastSet, Grid, NONE};
use crate::error::{Error, Result};

/// The 8 neighbours (drow, dcol); a tie in slope goes to the first in this order. The first
/// four come before the sample in flat order.
pub const OFFSETS: [(isize, isize); 8] = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)];

/// The steepest-ascent forest of `f` and that of −f (steepest descent): each valid sample's
/// steepest higher (lower) valid neighbour, itself for roots and nodata. Slope ties go to the
/// first offset; height ties to the neighbour earlier in flat order (it counts as higher on f
/// and on −f); a NaN height is never a parent (nor has one).
///
/// Row by row, offset by offset, over three rows copied with nodata (and the raster's edge) as
/// NaN, which compares false: the loops have no branches and vectorise.
pub fn trees(f: &[f64], valid: &[bool], g: Grid) -> (Vec<u32>, Vec<u32>) {
    use rayon::prelude::*;
    const ROWS: usize = 32;
    let mut up = vec![0u32; g.len()];
    let mut down = vec![0u32; g.len()];
    up.par_chunks_mut(ROWS * g.w)
        .zip(down.par_chunks_mut(ROWS * g.w))
        .enumerate()
        .for_each(|(chunk, (u, d))| super::grid::simd!(tree_rows(f, valid, g, chunk * ROWS, u, d)));
    (up, down)
}

/// [`trees`] for the rows from `r0` on (as many as `u` and `d` hold).
#[inline(always)]
fn tree_rows(f: &[f64], valid: &[bool], g: Grid, r0: usize, u: &mut [u32], d: &mut [u32]) {
    let (w, pw) = (g.w, g.w + 2);
    let inv: [f64; 8] = OFFSETS.map(|(dr, dc)| 1.0 / (dr as f64).hypot(dc as f64));
    let off: [isize; 9] = [-(w as isize) - 1, -(w as isize), -(w as isize) + 1, -1, 1, w as isize - 1, w as isize, w as isize + 1, 0];
    // Row r of the raster, padded with NaN on both sides (all NaN outside the raster).
    let padded = |r: isize, out: &mut [f64]| {
        out.fill(f64::NAN);
        if r >= 0 && (r as usize) < g.h {
            let base = r as usize * w;
            for (o, (&v, &ok)) in out[1..=w].iter_mut().zip(f[base..base + w].iter().zip(&valid[base..base + w])) {
                *o = if ok { v } else { f64::NAN };
            }
        }
    };
    let mut rows = vec![0.0f64; 3 * pw]; // rows r − 1, r, r + 1
    let (mut bu, mut bd, mut ku, mut kd) = (vec![0.0f64; w], vec![0.0f64; w], vec![0.0f64; w], vec![0.0f64; w]);
    padded(r0 as isize - 1, &mut rows[..pw]);
    padded(r0 as isize, &mut rows[pw..2 * pw]);
    for (rr, (u, d)) in u.chunks_mut(w).zip(d.chunks_mut(w)).enumerate() {
        let r = r0 + rr;
        if rr > 0 {
            rows.copy_within(pw.., 0);
        }
        padded(r as isize + 1, &mut rows[2 * pw..]);
        bu.fill(-1.0);
        bd.fill(-1.0);
        ku.fill(8.0);
        kd.fill(8.0);
        let center = &rows[pw + 1..pw + 1 + w];
        for (k, &(dr, dc)) in OFFSETS.iter().enumerate() {
            let start = (1 + dr) as usize * pw + (1 + dc) as usize;
            let nbr = &rows[start..start + w];
            let best = (&mut bu[..], &mut bd[..], &mut ku[..], &mut kd[..]);
            if k < 4 {
                offset::<true>(center, nbr, inv[k], k as f64, best);
            } else {
                offset::<false>(center, nbr, inv[k], k as f64, best);
            }
        }
        let base = r * w;
        for c in 0..w {
            u[c] = (base + c).wrapping_add_signed(off[ku[c] as usize]) as u32;
            d[c] = (base + c).wrapping_add_signed(off[kd[c] as usize]) as u32;
        }
    }
}

/// One offset over a row: where the neighbour is higher (lower) and steeper than the best so
/// far, it becomes the best (`k`: its offset). `BEFORE`: the neighbour comes earlier in flat
/// order (a tie of heights makes it the higher on f and on −f). The choices are bit masks, not
/// branches (random terrain would mispredict them), so the loop vectorises.
#[inline(always)]
fn offset<const BEFORE: bool>(center: &[f64], nbr: &[f64], inv: f64, k: f64, best: (&mut [f64], &mut [f64], &mut [f64], &mut [f64])) {
    #[inline(always)]
    fn pick(mask: u64, a: f64, b: f64) -> f64 {
        f64::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
    }
    let (bu, bd, ku, kd) = best;
    let n = center.len();
    let (nbr, bu, bd, ku, kd) = (&nbr[..n], &mut bu[..n], &mut bd[..n], &mut ku[..n], &mut kd[..n]);
    for c in 0..n {
        let (nb, fi) = (nbr[c], center[c]);
        let slope = (nb - fi) * inv;
        let higher = if BEFORE { nb >= fi } else { nb > fi };
        let lower = if BEFORE { nb <= fi } else { nb < fi };
        let mu = ((higher & (slope > bu[c])) as u64).wrapping_neg();
        let md = ((lower & (-slope > bd[c])) as u64).wrapping_neg();
        bu[c] = pick(mu, slope, bu[c]);
        ku[c] = pick(mu, k, ku[c]);
        bd[c] = pick(md, -slope, bd[c]);
        kd[c] = pick(md, k, kd[c]);
    }
}

/// Checks that every parent lies in the forest (of fewer than 2^32 − 2 samples).
fn check(parent: &[u32]) -> Result<()> {
    let n = parent.len();
    if n >= (NONE - 1) as usize {
        return Err(Error::Parameter(format!("parent: expected fewer than 2^32 − 2 samples, got {n}")));
    }
    match parent.iter().position(|&p| p as usize >= n) {
        Some(i) => Err(Error::Parameter(format!("parent: sample {i} points to {}, outside the raster of {n} samples", parent[i]))),
        None => Ok(()),
    }
}

fn cycle(i: usize) -> Error {
    Error::Parameter(format!("parent: not a forest (sample {i} lies on a cycle)"))
}

/// For each sample, `step(value of its parent)`, a root's value being `at_root(root)`: each
/// path is walked up once, to a root or a sample already done, and its samples are finished on
/// the way back. A walk longer than the forest has samples is a cycle.
fn down_the_paths(parent: &[u32], at_root: impl Fn(u32) -> u32, step: impl Fn(u32) -> u32) -> Result<Vec<u32>> {
    check(parent)?;
    // A marker below NONE, which stays a value (no basin); values are below it.
    const TODO: u32 = NONE - 1;
    let n = parent.len();
    let mut out = vec![TODO; n];
    let mut path: Vec<u32> = Vec::with_capacity(256);
    for i in 0..n {
        if out[i] != TODO {
            continue;
        }
        let mut v = i as u32;
        let value = loop {
            let o = out[v as usize];
            if o != TODO {
                break o;
            }
            let p = parent[v as usize];
            if p == v {
                let r = at_root(v);
                out[v as usize] = r;
                break r;
            }
            path.push(v);
            if path.len() > n {
                return Err(cycle(v as usize));
            }
            v = p;
        };
        let mut value = value;
        while let Some(u) = path.pop() {
            value = step(value);
            out[u as usize] = value;
        }
    }
    Ok(out)
}

/// The root each sample's path ends in.
pub fn roots(parent: &[u32]) -> Result<Vec<u32>> {
    down_the_paths(parent, |r| r, |v| v)
}

/// The valid roots (ascending) and each sample's basin: the position in that list of the root
/// its path ends in (NONE for nodata, which is a root of its own).
pub fn basins(parent: &[u32], valid: &[bool]) -> Result<(Vec<u32>, Vec<u32>)> {
    let peaks: Vec<u32> = (0..parent.len() as u32).filter(|&i| parent[i as usize] == i && valid[i as usize]).collect();
    let basin = down_the_paths(parent, |r| peaks.binary_search(&r).map_or(NONE, |k| k as u32), |v| v)?;
    Ok((peaks, basin))
}

/// Number of steps from each sample to its root.
pub fn depths(parent: &[u32]) -> Result<Vec<u32>> {
    down_the_paths(parent, |_| 0, |d| d + 1)
}

/// Valid samples whose path passes through each sample (itself included): leaves first, each
/// sample passing its count up once all its children have.
pub fn accumulation(parent: &[u32], valid: &[bool]) -> Result<Vec<u32>> {
    accumulate(parent, valid, |_, _| {})
}

/// [`accumulation`], calling `each(sample, count)` as each sample's count is final.
pub fn accumulate(parent: &[u32], valid: &[bool], each: impl FnMut(usize, u32)) -> Result<Vec<u32>> {
    check(parent)?;
    // Children still to pass their count up: a forest of 8-neighbour links has at most 8, so
    // bytes do, unless a sample has 255 or more (then u32).
    let mut waiting = vec![0u8; parent.len()];
    let mut wide = false;
    for (i, &p) in parent.iter().enumerate() {
        if p as usize != i {
            let w = &mut waiting[p as usize];
            wide |= *w == u8::MAX;
            *w = w.wrapping_add(1);
        }
    }
    if wide {
        let mut waiting = vec![0u32; parent.len()];
        for (i, &p) in parent.iter().enumerate() {
            if p as usize != i {
                waiting[p as usize] += 1;
            }
        }
        return pass_up(parent, valid, waiting, u32::MAX, each);
    }
    pass_up(parent, valid, waiting, u8::MAX, each)
}

/// The walks of [`accumulate`]; `passed`: a count no sample waits for (marks the samples that
/// passed their count up).
fn pass_up<W: Copy + PartialEq + From<u8> + std::ops::SubAssign>(
    parent: &[u32],
    valid: &[bool],
    mut waiting: Vec<W>,
    passed: W,
    mut each: impl FnMut(usize, u32),
) -> Result<Vec<u32>> {
    let (zero, one) = (W::from(0), W::from(1));
    let mut acc: Vec<u32> = valid.iter().map(|&v| v as u32).collect();
    let mut done = 0usize;
    for i in 0..parent.len() {
        if waiting[i] != zero {
            continue;
        }
        // A leaf, or a sample all of whose children have passed: walk up while each sample
        // reached has heard from all its children.
        let mut v = i;
        loop {
            done += 1;
            waiting[v] = passed;
            each(v, acc[v]);
            let p = parent[v] as usize;
            if p == v {
                break;
            }
            acc[p] += acc[v];
            waiting[p] -= one;
            if waiting[p] != zero {
                break;
            }
            v = p;
        }
    }
    if done < parent.len() {
        // Samples on a cycle never hear from all their children.
        return Err(cycle(waiting.iter().position(|&w| w != passed).unwrap_or(0)));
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
    /// The better of two saddles of one basin pair: higher, then first in numpy's order (an
    /// associative choice: chunks merge in any order; heights of valid samples are finite).
    fn better(self, o: Saddle) -> Saddle {
        if o.height > self.height || (o.height == self.height && o.seq < self.seq) {
            o
        } else {
            self
        }
    }
}

/// The positions c where `x[c] != y[c]`, into `out`: written at every c and kept where they
/// differ (no branch to mispredict where a fifth of the positions differ).
fn differences(x: &[u32], y: &[u32], out: &mut Vec<u32>) {
    let n = x.len().min(y.len());
    out.clear();
    out.resize(n + 1, 0);
    let mut k = 0;
    for c in 0..n {
        out[k] = c as u32;
        k += (x[c] != y[c]) as usize;
    }
    out.truncate(k);
}

/// Per pair of touching basins (a < b, basins numbered by their roots), keyed (a, b): its
/// saddle on `sign · f`. `basin`: each sample's basin number. Rows are scanned in parallel
/// chunks, each keeping its best saddle per pair; the chunks' bests are merged by the same
/// rule, so the result does not depend on the chunking.
fn basin_saddles(f: &[f64], sign: f64, valid: &[bool], basin: &[u32], g: Grid) -> Vec<((u32, u32), Saddle)> {
    use rayon::prelude::*;
    const DIRS: [(usize, isize); 4] = [(0, 1), (1, 0), (1, 1), (1, -1)];
    const ROWS: usize = 64;
    type Best = FastMap<u64, Saddle>;
    fn offer(best: &mut Best, key: u64, s: Saddle) {
        best.entry(key).and_modify(|e| *e = e.better(s)).or_insert(s);
    }
    let chunk = |k: usize| -> Best {
        let mut best = Best::with_capacity_and_hasher(1024, Default::default());
        let mut at = Vec::new();
        // Along a boundary one basin pair comes many times in a row: keep its best at hand.
        let mut last: Option<(u64, Saddle)> = None;
        for r in k * ROWS..((k + 1) * ROWS).min(g.h) {
            for (d, &(dr, dc)) in DIRS.iter().enumerate() {
                if r + dr >= g.h {
                    continue;
                }
                let c0 = if dc < 0 { 1 } else { 0 };
                let c1 = g.w - if dc > 0 { 1 } else { 0 };
                let step = (dr * g.w).wrapping_add_signed(dc);
                let here = &basin[r * g.w + c0..r * g.w + c1];
                let there = &basin[r * g.w + c0 + step..r * g.w + c1 + step];
                differences(here, there, &mut at);
                for &c in &at {
                    let (na, nb) = (here[c as usize], there[c as usize]);
                    let a = r * g.w + c0 + c as usize;
                    let b = a + step;
                    if na == NONE || nb == NONE || !valid[a] || !valid[b] {
                        continue;
                    }
                    let seq = (d as u8, a as u32); // numpy's order: direction, then row-major
                    let (a, b, na, nb) = if na > nb { (b, a, nb, na) } else { (a, b, na, nb) };
                    let key = (na as u64) << 32 | nb as u64;
                    let s = Saddle { height: (sign * f[a]).min(sign * f[b]), seq, a: a as u32, b: b as u32 };
                    match &mut last {
                        Some((k, held)) if *k == key => *held = held.better(s),
                        _ => {
                            if let Some((k, held)) = last.replace((key, s)) {
                                offer(&mut best, k, held);
                            }
                        }
                    }
                }
            }
        }
        if let Some((k, held)) = last {
            offer(&mut best, k, held);
        }
        best
    };
    let mut chunks: Vec<Best> = (0..g.h.div_ceil(ROWS)).into_par_iter().map(chunk).collect();
    let mut all = chunks.pop().unwrap_or_default();
    for part in chunks {
        for (key, s) in part {
            offer(&mut all, key, s);
        }
    }
    let mut out: Vec<((u32, u32), Saddle)> = all.into_iter().map(|(key, s)| (((key >> 32) as u32, key as u32), s)).collect();
    out.sort_unstable_by_key(|&(key, _)| key);
    out
}

/// The prominence of every valid root (`peaks`, ascending, and each sample's `basin`, as
/// [`basins`] gives them) on the surface `sign · f`, with the key saddles (see [`Summits`]).
pub fn summits(f: &[f64], sign: f64, valid: &[bool], peaks: &[u32], basin: &[u32], g: Grid) -> Summits {
    let peaks = peaks.to_vec();
    let mut prom = vec![0.0f64; peaks.len()];
    let mut merges = Vec::new();
    if peaks.is_empty() {
        return Summits { roots: peaks, prominence: prom, merges };
    }
    let mut edges = basin_saddles(f, sign, valid, basin, g);
    // Kruskal from the highest saddle down (ties: the smaller basin pair): the edges that join
    // two regions are the maximum spanning forest of the basin graph, and where two regions
    // meet, the lower top ends there.
    edges.sort_by(|x, y| numpy_order(-x.1.height, -y.1.height));
    let height: Vec<f64> = peaks.iter().map(|&p| sign * f[p as usize]).collect();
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
    for &((na, nb), s) in &edges {
        let (mut i, mut j) = (find(&mut top, na as usize), find(&mut top, nb as usize));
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
    if valid.iter().all(|&v| v) {
        let lowest = f.iter().fold(f64::INFINITY, |m, &v| if sign * v < m { sign * v } else { m });
        for k in (0..peaks.len()).filter(|&k| !merged[k]) {
            prom[k] = height[k] - lowest;
        }
    } else {
        let (labels, n) = label(valid, g, Connectivity::Eight);
        let mut lowest = vec![f64::INFINITY; n as usize + 1];
        for i in 0..g.len() {
            if valid[i] && sign * f[i] < lowest[labels[i] as usize] {
                lowest[labels[i] as usize] = sign * f[i];
            }
        }
        for k in (0..peaks.len()).filter(|&k| !merged[k]) {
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
    let mut up = parent.to_vec();
    breach_in_place(&mut up, s, threshold)?;
    Ok(up)
}

/// [`breach`] on the forest itself.
pub fn breach_in_place(up: &mut [u32], s: &Summits, threshold: f64) -> Result<()> {
    let n = up.len();
    let minor: FastSet<u32> = s.roots.iter().zip(&s.prominence).filter(|&(_, &p)| p < threshold || p <= 0.0).map(|(&r, _)| r).collect();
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
    Ok(())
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
        let (peaks, basin) = basins(&up, &valid).unwrap();
        assert_eq!(peaks, vec![12]);
        assert!(basin.iter().all(|&b| b == 0));
        let s = summits(&f, 1.0, &valid, &peaks, &basin, g);
        assert_eq!(s.roots, vec![12]);
        assert_eq!(s.prominence, vec![2.0]);
        let acc = accumulation(&up, &valid).unwrap();
        assert_eq!(acc[12], 25);
        assert_eq!(depths(&up).unwrap()[0], 2);
    }

    #[test]
    fn the_avx2_copy_and_the_plain_one_give_the_same_forests() {
        // Random heights with ties and holes; trees() takes the AVX2 copy where the CPU has it.
        let g = Grid::new(37, 53).unwrap();
        let mut x = 7u64;
        let mut next = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 33) as f64 / (1u64 << 31) as f64
        };
        let f: Vec<f64> = (0..g.len()).map(|_| (next() * 6.0).floor() + next() * 1e-3 * (next() < 0.5) as u8 as f64).collect();
        let valid: Vec<bool> = (0..g.len()).map(|_| next() > 0.1).collect();
        let (up, down) = trees(&f, &valid, g);
        let (mut u2, mut d2) = (vec![0u32; g.len()], vec![0u32; g.len()]);
        tree_rows(&f, &valid, g, 0, &mut u2, &mut d2);
        assert_eq!((up, down), (u2, d2));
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
        let (peaks, basin) = basins(&up, &valid).unwrap();
        let s = summits(&f, 1.0, &valid, &peaks, &basin, g);
        assert_eq!(s.roots, vec![1, 3]);
        assert_eq!(s.prominence, vec![3.0, 1.0]);
        assert_eq!(s.merges, vec![[3, 3, 2]]);
        let b = breach(&up, &s, 2.0).unwrap();
        assert_eq!(b, vec![1, 1, 1, 2, 3]);
    }
}
