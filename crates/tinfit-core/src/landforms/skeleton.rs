//! Thinning a set of samples to one-sample-wide 8-connected curves, and tracing them.
//!
//! [`thin`]: Guo and Hall's parallel thinning with two subiterations (Comm. ACM 32(3), 1989,
//! algorithm A1). A sample is removed when its neighbourhood (an 8-bit code, neighbours
//! counter-clockwise from east) has one crossing (G1), two or three neighbour pairs on both
//! counts (G2: so end points stay), and — alternating — is not on the south-east / north-west
//! side (G3). Every subiteration decides all its samples on the mask as it was before it. A
//! last pass removes the simple samples that are not ends (a sample in the corner of two
//! others), one subfield (row % 2, column % 2 of the padded raster) at a time, so curves are
//! minimal 8-connected.
//!
//! [`trace`]: the curves as chains of flat indices between nodes. Nodes are junctions (three or
//! more neighbours; a cluster of adjacent junction samples is one node, met at its
//! representative) and the samples in `breaks`. A closed curve without nodes is a closed chain.
//!
//! The steps run on a [`Canvas`]: the raster padded with one row and column of background on
//! each side (padded index `(r + 1)·(w + 2) + c + 1`), a byte of flags per sample, and the
//! list of the samples in the set — so each step costs what the set holds, not the raster.
//! The functions on masks ([`thin`], [`fill_holes`], [`drop_small`], [`trace`]) wrap them.

use super::grid::{Grid, NONE};

/// Neighbour k (bit k of a neighbourhood code), counter-clockwise from east: (drow, dcol).
pub const RING: [(isize, isize); 8] = [(0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1)];

/// Per neighbourhood code: removable in Guo–Hall's first and second subiteration, number of
/// neighbours, simple and not an end (Yokoi's 8-connectivity number 1, two neighbours or more).
struct Tables {
    first: [bool; 256],
    second: [bool; 256],
    count: [u8; 256],
    simple: [bool; 256],
}

const fn tables() -> Tables {
    let mut t = Tables { first: [false; 256], second: [false; 256], count: [0; 256], simple: [false; 256] };
    let mut code = 0;
    while code < 256 {
        let mut x = [false; 8];
        let mut k = 0;
        while k < 8 {
            x[k] = (code >> k) & 1 == 1;
            k += 1;
        }
        let (mut crossings, mut n1, mut n2, mut count, mut yokoi) = (0, 0, 0, 0u8, 0i32);
        let mut i = 0;
        while i < 8 {
            if i % 2 == 0 {
                if !x[i] && (x[i + 1] || x[(i + 2) % 8]) {
                    crossings += 1;
                }
                // Yokoi: Σ x̄k − x̄k·x̄k+1·x̄k+2 over the 4-neighbours k.
                yokoi += !x[i] as i32 - (!x[i] && !x[i + 1] && !x[(i + 2) % 8]) as i32;
            } else {
                if x[i - 1] || x[i] {
                    n1 += 1;
                }
                if x[i] || x[(i + 1) % 8] {
                    n2 += 1;
                }
            }
            if x[i] {
                count += 1;
            }
            i += 1;
        }
        let least = if n1 < n2 { n1 } else { n2 };
        let g12 = crossings == 1 && 2 <= least && least <= 3;
        t.first[code] = g12 && !((x[1] || x[2] || !x[7]) && x[0]);
        t.second[code] = g12 && !((x[5] || x[6] || !x[3]) && x[4]);
        t.count[code] = count;
        t.simple[code] = yokoi == 1 && count >= 2;
        code += 1;
    }
    t
}

static TABLES: Tables = tables();

/// Flags of a canvas sample.
const IN: u8 = 1; // in the set
const OUTSIDE: u8 = 2; // the padding
const SEEN: u8 = 4; // fill_holes: in the current search; drop_small: reached
const DONE: u8 = 8; // fill_holes: background searched, not filled
const LIST_A: u8 = 16; // thin: in the first work list
const LIST_B: u8 = 32; // thin: in the second work list
const NODE: u8 = 64; // trace: a node sample
const EDGE: u8 = 128; // on the raster's edge
const MARK: u8 = SEEN;

/// A set of samples of a raster, on the raster padded by one sample of background.
pub struct Canvas {
    g: Grid,
    pw: usize,
    bits: Vec<u8>,
    /// The padded indices of the set (in no particular order).
    list: Vec<usize>,
}

impl Canvas {
    /// The empty set.
    pub fn new(g: Grid) -> Canvas {
        let pw = g.w + 2;
        let mut bits = vec![OUTSIDE; pw * (g.h + 2)];
        for r in 0..g.h {
            let row = &mut bits[(r + 1) * pw + 1..(r + 1) * pw + 1 + g.w];
            row.fill(if r == 0 || r + 1 == g.h { EDGE } else { 0 });
            row[0] = EDGE;
            row[g.w - 1] = EDGE;
        }
        Canvas { g, pw, bits, list: Vec::new() }
    }

    /// The samples where `mask` holds.
    pub fn from_mask(mask: &[bool], g: Grid) -> Canvas {
        let mut c = Canvas::new(g);
        for (i, _) in mask.iter().enumerate().filter(|&(_, &m)| m) {
            c.insert(i);
        }
        c
    }

    /// The set as a mask of the raster.
    pub fn to_mask(&self) -> Vec<bool> {
        let mut out = vec![false; self.g.len()];
        for &p in &self.list {
            out[self.unpad(p)] = true;
        }
        out
    }

    // (Divisions in u32: the padded raster has fewer than 2^32 samples, as the raster.)
    #[inline(always)]
    fn pad(&self, i: usize) -> usize {
        let (i, w) = (i as u32, self.g.w as u32);
        ((i / w + 1) as usize) * self.pw + (i % w) as usize + 1
    }

    #[inline(always)]
    fn unpad(&self, p: usize) -> usize {
        let (p, pw) = (p as u32, self.pw as u32);
        ((p / pw - 1) as usize) * self.g.w + (p % pw - 1) as usize
    }

    /// Adds raster sample `i` (once).
    pub fn insert(&mut self, i: usize) {
        let p = self.pad(i);
        if self.bits[p] & IN == 0 {
            self.bits[p] |= IN;
            self.list.push(p);
        }
    }

    #[inline(always)]
    fn code(&self, p: usize, ring: &[isize; 8]) -> usize {
        let mut c = 0;
        for (k, &o) in ring.iter().enumerate() {
            c |= ((self.bits[p.wrapping_add_signed(o)] & IN) as usize) << k;
        }
        c
    }

    /// Adds the holes of the set (4-connected background not reaching the raster's edge) of at
    /// most `max_area` samples, where `eligible` (a raster index) allows: thinning keeps every
    /// hole as a loop, and small ones are only the gaps between parallel lines.
    ///
    /// A hole touches the set, so the search starts beside its samples; it stops as soon as the
    /// background it explores is too large, reaches the edge or meets background already known
    /// to be so: every sample is explored once.
    pub fn fill_holes(&mut self, max_area: f64, eligible: impl Fn(usize) -> bool) {
        let pw = self.pw as isize;
        let four = [-pw, -1, 1, pw];
        let (mut stack, mut found) = (Vec::new(), Vec::new());
        let members = self.list.len();
        for k in 0..members {
            let m = self.list[k];
            for &o in &four {
                let start = m.wrapping_add_signed(o);
                if self.bits[start] & (IN | OUTSIDE | SEEN | DONE) != 0 {
                    continue;
                }
                stack.clear();
                found.clear();
                self.bits[start] |= SEEN;
                stack.push(start);
                let mut large = false;
                while let Some(v) = stack.pop() {
                    found.push(v);
                    if self.bits[v] & EDGE != 0 || found.len() as f64 > max_area {
                        large = true;
                        break;
                    }
                    for &o in &four {
                        let u = v.wrapping_add_signed(o);
                        let b = self.bits[u];
                        if b & (IN | SEEN | DONE) == 0 {
                            self.bits[u] |= SEEN;
                            stack.push(u);
                        } else if b & DONE != 0 {
                            large = true; // background known to be large (holes are closed)
                        }
                    }
                    if large {
                        break;
                    }
                }
                for &v in found.iter().chain(&stack) {
                    self.bits[v] &= !SEEN;
                    if !large && eligible(self.unpad(v)) {
                        self.bits[v] |= IN;
                        self.list.push(v);
                    } else {
                        self.bits[v] |= DONE;
                    }
                }
            }
        }
    }

    /// Thins the set to one-sample-wide curves with the same connectivity.
    ///
    /// Only samples whose neighbourhood changed since a test last kept them are tested again (a
    /// work list per test): the same samples go as when every sample is tested every time.
    pub fn thin(&mut self) {
        let ring = ring(self.pw);
        self.list.sort_unstable();
        // Guo–Hall: work lists of the two subiterations.
        let mut todo = [self.list.clone(), self.list.clone()];
        let flag = [LIST_A, LIST_B];
        for &p in &self.list {
            self.bits[p] |= LIST_A | LIST_B;
        }
        let mut gone = Vec::new();
        loop {
            let mut removed = 0;
            for (t, table) in [&TABLES.first, &TABLES.second].into_iter().enumerate() {
                gone.clear();
                for p in std::mem::take(&mut todo[t]) {
                    self.bits[p] &= !flag[t];
                    if self.bits[p] & IN != 0 && table[self.code(p, &ring)] {
                        gone.push(p);
                    }
                }
                // Every sample of the subiteration was decided on the set before it.
                gone.iter().for_each(|&p| self.bits[p] &= !IN);
                removed += gone.len();
                for &p in &gone {
                    for &o in &ring {
                        let q = p.wrapping_add_signed(o);
                        if self.bits[q] & IN != 0 {
                            for (tt, list) in todo.iter_mut().enumerate() {
                                if self.bits[q] & flag[tt] == 0 {
                                    self.bits[q] |= flag[tt];
                                    list.push(q);
                                }
                            }
                        }
                    }
                }
            }
            if removed == 0 {
                break;
            }
        }
        for list in &todo {
            list.iter().for_each(|&p| self.bits[p] &= !(LIST_A | LIST_B));
        }
        let bits = &self.bits;
        self.list.retain(|&p| bits[p] & IN != 0);
        // Guo–Hall keeps a sample sitting in the corner of two others (a tip, to its tests):
        // remove simple samples that are not ends, one subfield (padded row % 2, column % 2) at
        // a time — samples of a subfield are never neighbours, so each is decided on the set as
        // the subfield found it — until a round removes none. L-steps become diagonal steps.
        let pw = self.pw;
        let subfield = |p: usize| ((p / pw) % 2) * 2 + (p % pw) % 2;
        let mut todo: [Vec<usize>; 4] = Default::default();
        for &p in &self.list {
            todo[subfield(p)].push(p);
            self.bits[p] |= LIST_A;
        }
        loop {
            let mut removed = 0;
            for sub in 0..4 {
                for p in std::mem::take(&mut todo[sub]) {
                    self.bits[p] &= !LIST_A;
                    if self.bits[p] & IN != 0 && TABLES.simple[self.code(p, &ring)] {
                        self.bits[p] &= !IN;
                        removed += 1;
                        for &o in &ring {
                            let q = p.wrapping_add_signed(o);
                            if self.bits[q] & (IN | LIST_A) == IN {
                                self.bits[q] |= LIST_A;
                                todo[subfield(q)].push(q);
                            }
                        }
                    }
                }
            }
            if removed == 0 {
                break;
            }
        }
        let bits = &self.bits;
        self.list.retain(|&p| bits[p] & IN != 0);
    }

    /// Removes the 8-connected pieces of fewer than `min_samples` samples.
    pub fn drop_small(&mut self, min_samples: usize) {
        let ring = ring(self.pw);
        let (mut stack, mut piece) = (Vec::new(), Vec::new());
        for k in 0..self.list.len() {
            let s = self.list[k];
            if self.bits[s] & MARK != 0 {
                continue;
            }
            self.bits[s] |= MARK;
            stack.push(s);
            piece.clear();
            while let Some(v) = stack.pop() {
                piece.push(v);
                for &o in &ring {
                    let u = v.wrapping_add_signed(o);
                    if self.bits[u] & (IN | MARK) == IN {
                        self.bits[u] |= MARK;
                        stack.push(u);
                    }
                }
            }
            if piece.len() < min_samples {
                piece.iter().for_each(|&v| self.bits[v] &= !IN);
            }
        }
        for &p in &self.list {
            self.bits[p] &= !MARK;
        }
        let bits = &self.bits;
        self.list.retain(|&p| bits[p] & IN != 0);
    }

    /// Chains of flat indices covering the curves of the set, each from node to node (its ends
    /// are the representative samples of the node clusters it meets: the one of highest `rank`,
    /// then the first), or closed loops (first sample repeated at the end). `breaks`: samples
    /// that are nodes wherever they lie on the curves. Chains of one sample are left out.
    pub fn trace(&mut self, breaks: &[u32], rank: impl Fn(u32) -> f64) -> Vec<Vec<u32>> {
        let ring = ring(self.pw);
        self.list.sort_unstable();
        let at = std::mem::take(&mut self.list);
        for &p in &at {
            if TABLES.count[self.code(p, &ring)] >= 3 {
                self.bits[p] |= NODE;
            }
        }
        for &b in breaks {
            if (b as usize) < self.g.len() {
                let p = self.pad(b as usize);
                if self.bits[p] & IN != 0 {
                    self.bits[p] |= NODE;
                }
            }
        }
        // `slot`: a node's cluster label (1, 2, …) or another sample's position in `pix`.
        let mut slot = vec![0u32; self.bits.len()];
        // Clusters of adjacent node samples, each met at its representative.
        let mut rep: Vec<usize> = vec![0]; // per cluster label: the padded sample
        let mut stack = Vec::new();
        let key = |p: usize| rank(self.unpad(p) as u32);
        for &s in &at {
            if self.bits[s] & NODE == 0 || slot[s] != 0 {
                continue;
            }
            let l = rep.len() as u32;
            slot[s] = l;
            stack.push(s);
            let (mut best, mut best_key) = (s, key(s));
            while let Some(v) = stack.pop() {
                let k = key(v);
                // The highest rank, then the smallest index (a NaN rank sorts above all, as in numpy).
                let better = if best_key.is_nan() { k.is_nan() && v < best } else { k > best_key || k.is_nan() || (k == best_key && v < best) };
                if better {
                    best = v;
                    best_key = k;
                }
                for &o in &ring {
                    let u = v.wrapping_add_signed(o);
                    if self.bits[u] & NODE != 0 && slot[u] == 0 {
                        slot[u] = l;
                        stack.push(u);
                    }
                }
            }
            rep.push(best);
        }
        // The rest is paths and loops: none of its samples has more than two neighbours. Each
        // keeps its two neighbours on the curve (as positions in `pix`) and up to two nodes.
        let pix: Vec<usize> = at.iter().copied().filter(|&p| self.bits[p] & NODE == 0).collect();
        for (k, &p) in pix.iter().enumerate() {
            slot[p] = k as u32;
        }
        let mut n1 = vec![NONE; pix.len()];
        let mut n2 = vec![NONE; pix.len()];
        let mut a1 = vec![NONE; pix.len()];
        let mut a2 = vec![NONE; pix.len()];
        for (k, &p) in pix.iter().enumerate() {
            for &o in &ring {
                let u = p.wrapping_add_signed(o);
                let b = self.bits[u];
                if b & IN == 0 {
                    continue;
                }
                if b & NODE == 0 {
                    if n1[k] != NONE {
                        n2[k] = slot[u];
                    } else {
                        n1[k] = slot[u];
                    }
                } else {
                    let r = self.unpad(rep[slot[u] as usize]) as u32;
                    if r != a1[k] {
                        if a1[k] == NONE {
                            a1[k] = r;
                        } else if a2[k] == NONE {
                            a2[k] = r;
                        }
                    }
                }
            }
        }
        for &p in &at {
            self.bits[p] &= !NODE;
        }
        self.list = at;
        let mut seen = vec![false; pix.len()];
        let walk = |start: usize, seen: &mut [bool]| -> Vec<usize> {
            let mut path = vec![start];
            seen[start] = true;
            let (mut prev, mut v) = (NONE, start as u32);
            loop {
                let k = v as usize;
                let nxt = if n1[k] != prev { n1[k] } else { n2[k] };
                if nxt == NONE || seen[nxt as usize] {
                    return path;
                }
                seen[nxt as usize] = true;
                path.push(nxt as usize);
                prev = v;
                v = nxt;
            }
        };
        let mut chains = Vec::new();
        for e in 0..pix.len() {
            // Ends first: fewer than two neighbours on the curve.
            if n2[e] != NONE || seen[e] {
                continue;
            }
            let path = walk(e, &mut seen);
            let (head, tail) = (path[0], path[path.len() - 1]);
            let (first, last) = if path.len() == 1 { (a1[head], a2[head]) } else { (a1[head], a1[tail]) };
            let mut c = Vec::with_capacity(path.len() + 2);
            if first != NONE {
                c.push(first);
            }
            c.extend(path.iter().map(|&k| self.unpad(pix[k]) as u32));
            if last != NONE {
                c.push(last);
            }
            chains.push(c);
        }
        for v in 0..pix.len() {
            // What is left is closed loops that meet no node.
            if !seen[v] {
                let path = walk(v, &mut seen);
                let mut c: Vec<u32> = path.iter().map(|&k| self.unpad(pix[k]) as u32).collect();
                c.push(self.unpad(pix[v]) as u32);
                chains.push(c);
            }
        }
        chains.retain(|c| c.len() >= 2);
        chains
    }
}

/// Flat offsets of the ring in the padded raster.
fn ring(pw: usize) -> [isize; 8] {
    RING.map(|(dr, dc)| dr * pw as isize + dc)
}

/// The mask thinned to one-sample-wide curves with the same connectivity.
pub fn thin(mask: &[bool], g: Grid) -> Vec<bool> {
    let mut c = Canvas::from_mask(mask, g);
    c.thin();
    c.to_mask()
}

/// The mask with its holes (4-connected background not reaching the raster's edge) of at most
/// `max_area` samples filled.
pub fn fill_holes(mask: &[bool], g: Grid, max_area: f64) -> Vec<bool> {
    let mut c = Canvas::from_mask(mask, g);
    c.fill_holes(max_area, |_| true);
    c.to_mask()
}

/// The skeleton without its 8-connected pieces of fewer than `min_samples` samples.
pub fn drop_small(skel: &[bool], g: Grid, min_samples: usize) -> Vec<bool> {
    let mut c = Canvas::from_mask(skel, g);
    c.drop_small(min_samples);
    c.to_mask()
}

/// The chains of the curves of `skel` (see [`Canvas::trace`]).
pub fn trace(skel: &[bool], g: Grid, breaks: &[u32], rank: impl Fn(u32) -> f64) -> Vec<Vec<u32>> {
    Canvas::from_mask(skel, g).trace(breaks, rank)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_know_ends_and_lines() {
        // An end (one neighbour, east) stays; the middle of a horizontal line is no junction.
        assert!(!TABLES.first[0b0000_0001] && !TABLES.second[0b0000_0001]);
        assert_eq!(TABLES.count[0b0001_0001], 2);
        assert!(!TABLES.simple[0b0001_0001]); // removing it cuts the line
        assert!(TABLES.simple[0b0000_0101]); // the corner of an L
    }

    #[test]
    fn a_thick_bar_thins_to_a_line_traced_as_one_chain() {
        let g = Grid::new(7, 12).unwrap();
        let mask: Vec<bool> = (0..g.len()).map(|i| (2..5).contains(&(i / 12)) && (1..11).contains(&(i % 12))).collect();
        let t = thin(&mask, g);
        assert!(t.iter().zip(&mask).all(|(&a, &b)| !a || b));
        let rows: std::collections::BTreeSet<usize> = (0..g.len()).filter(|&i| t[i]).map(|i| i / 12).collect();
        assert_eq!(rows.len(), 1);
        let chains = trace(&t, g, &[], |_| 0.0);
        assert_eq!(chains.len(), 1);
    }

    #[test]
    fn a_ring_is_one_closed_chain_and_its_hole_can_be_filled() {
        // A diamond of 8 samples around a hole of 5 (4-connected).
        let g = Grid::new(5, 5).unwrap();
        let ring = [2, 6, 8, 10, 14, 16, 18, 22];
        let mask: Vec<bool> = (0..25).map(|i| ring.contains(&i)).collect();
        let chains = trace(&mask, g, &[], |_| 0.0);
        assert_eq!(chains.len(), 1);
        assert_eq!(chains[0].len(), 9);
        assert_eq!(chains[0].first(), chains[0].last());
        assert!(fill_holes(&mask, g, 5.0)[12]);
        assert!(!fill_holes(&mask, g, 4.5)[12]);
        assert!(drop_small(&mask, g, 9).iter().all(|&v| !v));
        assert_eq!(drop_small(&mask, g, 8), mask);
    }
}
