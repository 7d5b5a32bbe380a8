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
//! The padded raster has one row and column of background on each side: padded index
//! `(r + 1)·(w + 2) + c + 1`.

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

/// The mask with one row and column of background on each side.
fn pad(mask: &[bool], g: Grid) -> Vec<bool> {
    let pw = g.w + 2;
    let mut m = vec![false; pw * (g.h + 2)];
    for r in 0..g.h {
        m[(r + 1) * pw + 1..(r + 1) * pw + 1 + g.w].copy_from_slice(&mask[r * g.w..(r + 1) * g.w]);
    }
    m
}

fn unpad(m: &[bool], g: Grid) -> Vec<bool> {
    let pw = g.w + 2;
    let mut out = Vec::with_capacity(g.len());
    for r in 0..g.h {
        out.extend_from_slice(&m[(r + 1) * pw + 1..(r + 1) * pw + 1 + g.w]);
    }
    out
}

/// Flat offsets of the ring in the padded raster.
fn ring(pw: usize) -> [isize; 8] {
    RING.map(|(dr, dc)| dr * pw as isize + dc)
}

#[inline(always)]
fn code(m: &[bool], p: usize, ring: &[isize; 8]) -> usize {
    let mut c = 0;
    for (k, &o) in ring.iter().enumerate() {
        c |= (m[p.wrapping_add_signed(o)] as usize) << k;
    }
    c
}

/// The mask thinned to one-sample-wide curves with the same connectivity.
///
/// Only samples whose neighbourhood changed since a test last kept them are tested again (a
/// work list per test): the same samples go as when every sample is tested every time.
pub fn thin(mask: &[bool], g: Grid) -> Vec<bool> {
    let pw = g.w + 2;
    let ring = ring(pw);
    let mut m = pad(mask, g);
    let alive: Vec<usize> = (0..m.len()).filter(|&p| m[p]).collect();
    // Guo–Hall: work lists of the two subiterations; bit t of `listed` says "in list t".
    let mut listed = vec![0u8; m.len()];
    alive.iter().for_each(|&p| listed[p] = 3);
    let mut todo = [alive.clone(), alive];
    let mut gone = Vec::new();
    loop {
        let mut removed = 0;
        for (t, table) in [&TABLES.first, &TABLES.second].into_iter().enumerate() {
            gone.clear();
            for p in std::mem::take(&mut todo[t]) {
                listed[p] &= !(1 << t);
                if m[p] && table[code(&m, p, &ring)] {
                    gone.push(p);
                }
            }
            // Every sample of the subiteration was decided on the mask before it.
            gone.iter().for_each(|&p| m[p] = false);
            removed += gone.len();
            for &p in &gone {
                for &o in &ring {
                    let q = p.wrapping_add_signed(o);
                    if m[q] {
                        for (tt, list) in todo.iter_mut().enumerate() {
                            if listed[q] & (1 << tt) == 0 {
                                listed[q] |= 1 << tt;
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
    // Guo–Hall keeps a sample sitting in the corner of two others (a tip, to its tests): remove
    // simple samples that are not ends, one subfield (padded row % 2, column % 2) at a time —
    // samples of a subfield are never neighbours, so each is decided on the mask as the
    // subfield found it — until a round removes none. L-steps become diagonal steps.
    let subfield = |p: usize| ((p / pw) % 2) * 2 + (p % pw) % 2;
    let mut todo: [Vec<usize>; 4] = Default::default();
    for p in (0..m.len()).filter(|&p| m[p]) {
        todo[subfield(p)].push(p);
    }
    let mut listed: Vec<bool> = m.clone();
    loop {
        let mut removed = 0;
        for sub in 0..4 {
            let mut list = std::mem::take(&mut todo[sub]);
            list.sort_unstable();
            for p in list {
                listed[p] = false;
                if m[p] && TABLES.simple[code(&m, p, &ring)] {
                    m[p] = false;
                    removed += 1;
                    for &o in &ring {
                        let q = p.wrapping_add_signed(o);
                        if m[q] && !listed[q] {
                            listed[q] = true;
                            todo[subfield(q)].push(q);
                        }
                    }
                }
            }
        }
        if removed == 0 {
            return unpad(&m, g);
        }
    }
}

/// The mask with its holes (4-connected background not reaching the raster's edge) of at most
/// `max_area` samples filled: thinning keeps every hole as a loop, and small ones are only the
/// gaps between parallel lines.
///
/// A hole touches the mask, so the search starts beside mask samples; it stops as soon as the
/// background it explores is too large, reaches the edge or meets background already known
/// to be so (which it then joins): every sample is explored once.
pub fn fill_holes(mask: &[bool], g: Grid, max_area: f64) -> Vec<bool> {
    const OPEN: u8 = 0;
    const MASK: u8 = 1;
    const SEEN: u8 = 2;
    const LARGE: u8 = 3;
    let mut state: Vec<u8> = mask.iter().map(|&v| if v { MASK } else { OPEN }).collect();
    let mut out = mask.to_vec();
    let (mut stack, mut found) = (Vec::new(), Vec::new());
    let four = |v: usize| {
        let (r, c) = (v / g.w, v % g.w);
        [(r > 0).then(|| v - g.w), (c > 0).then(|| v - 1), (c + 1 < g.w).then(|| v + 1), (r + 1 < g.h).then(|| v + g.w)]
    };
    for m in (0..g.len()).filter(|&i| mask[i]) {
        for start in four(m).into_iter().flatten() {
            if state[start] != OPEN {
                continue;
            }
            stack.clear();
            found.clear();
            state[start] = SEEN;
            stack.push(start);
            let mut large = false;
            while let Some(v) = stack.pop() {
                found.push(v);
                let (r, c) = (v / g.w, v % g.w);
                if r == 0 || c == 0 || r + 1 == g.h || c + 1 == g.w || found.len() as f64 > max_area {
                    large = true;
                    break;
                }
                for u in four(v).into_iter().flatten() {
                    match state[u] {
                        OPEN => {
                            state[u] = SEEN;
                            stack.push(u);
                        }
                        LARGE => large = true,
                        _ => {}
                    }
                }
                if large {
                    break;
                }
            }
            for &v in found.iter().chain(&stack) {
                state[v] = if large { LARGE } else { MASK };
                out[v] |= !large;
            }
        }
    }
    out
}

/// The skeleton without its 8-connected pieces of fewer than `min_samples` samples.
pub fn drop_small(skel: &[bool], g: Grid, min_samples: usize) -> Vec<bool> {
    let mut out = vec![false; g.len()];
    let mut seen = vec![false; g.len()];
    let (mut stack, mut piece) = (Vec::new(), Vec::new());
    for s in (0..g.len()).filter(|&i| skel[i]) {
        if seen[s] {
            continue;
        }
        seen[s] = true;
        stack.push(s);
        piece.clear();
        while let Some(v) = stack.pop() {
            piece.push(v);
            let (r, c) = (v / g.w, v % g.w);
            for (dr, dc) in super::flow::OFFSETS {
                if let Some(u) = g.step(r, c, dr, dc) {
                    if skel[u] && !seen[u] {
                        seen[u] = true;
                        stack.push(u);
                    }
                }
            }
        }
        if piece.len() >= min_samples {
            piece.iter().for_each(|&v| out[v] = true);
        }
    }
    out
}

/// Chains of flat indices covering the curves of `skel`, each from node to node (its ends are
/// the representative samples of the node clusters it meets: the one of highest `rank`, then
/// the first), or closed loops (first sample repeated at the end). `breaks`: samples that are
/// nodes wherever they lie on the curves. Chains of one sample are left out.
pub fn trace(skel: &[bool], g: Grid, breaks: &[u32], rank: Option<&[f64]>) -> Vec<Vec<u32>> {
    let pw = g.w + 2;
    let ring = ring(pw);
    let m = pad(skel, g);
    let padded = |i: usize| (i / g.w + 1) * pw + i % g.w + 1;
    let unpadded = |p: usize| ((p / pw - 1) * g.w + (p % pw - 1)) as u32;
    let at: Vec<usize> = (0..m.len()).filter(|&p| m[p]).collect();
    if at.is_empty() {
        return Vec::new();
    }
    let mut node = vec![false; m.len()];
    for &p in &at {
        if TABLES.count[code(&m, p, &ring)] >= 3 {
            node[p] = true;
        }
    }
    for &b in breaks {
        if (b as usize) < g.len() {
            let p = padded(b as usize);
            if m[p] {
                node[p] = true;
            }
        }
    }
    // Clusters of adjacent node samples, each met at its representative.
    let mut nlab = vec![0u32; m.len()];
    let mut rep: Vec<usize> = vec![0]; // per cluster label (1, 2, …): the padded sample
    let mut stack = Vec::new();
    let key = |p: usize| rank.map_or(0.0, |r| r[unpadded(p) as usize]);
    for &s in &at {
        if !node[s] || nlab[s] != 0 {
            continue;
        }
        let l = rep.len() as u32;
        nlab[s] = l;
        stack.push(s);
        let (mut best, mut best_key) = (s, key(s));
        while let Some(v) = stack.pop() {
            let k = key(v);
            // The highest rank, then the smallest index (a NaN rank sorts above all, as in numpy).
            let better = if best_key.is_nan() { false } else { k > best_key || k.is_nan() || (k == best_key && v < best) };
            let tie_nan = best_key.is_nan() && k.is_nan() && v < best;
            if better || tie_nan {
                best = v;
                best_key = k;
            }
            for &o in &ring {
                let u = v.wrapping_add_signed(o);
                if node[u] && nlab[u] == 0 {
                    nlab[u] = l;
                    stack.push(u);
                }
            }
        }
        rep.push(best);
    }
    // The rest is paths and loops: none of its samples has more than two neighbours. Each
    // keeps its two neighbours on the curve (as positions in `pix`) and up to two nodes.
    let pix: Vec<usize> = at.iter().copied().filter(|&p| !node[p]).collect();
    let mut pos = vec![NONE; m.len()];
    for (k, &p) in pix.iter().enumerate() {
        pos[p] = k as u32;
    }
    let mut n1 = vec![NONE; pix.len()];
    let mut n2 = vec![NONE; pix.len()];
    let mut a1 = vec![NONE; pix.len()];
    let mut a2 = vec![NONE; pix.len()];
    for (k, &p) in pix.iter().enumerate() {
        for &o in &ring {
            let u = p.wrapping_add_signed(o);
            let on = pos[u];
            if on != NONE {
                if n1[k] != NONE {
                    n2[k] = on;
                } else {
                    n1[k] = on;
                }
            }
            if nlab[u] > 0 {
                let r = unpadded(rep[nlab[u] as usize]);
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
        c.extend(path.iter().map(|&k| unpadded(pix[k])));
        if last != NONE {
            c.push(last);
        }
        chains.push(c);
    }
    for v in 0..pix.len() {
        // What is left is closed loops that meet no node.
        if !seen[v] {
            let path = walk(v, &mut seen);
            let mut c: Vec<u32> = path.iter().map(|&k| unpadded(pix[k])).collect();
            c.push(unpadded(pix[v]));
            chains.push(c);
        }
    }
    chains.retain(|c| c.len() >= 2);
    chains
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
        let chains = trace(&t, g, &[], None);
        assert_eq!(chains.len(), 1);
    }

    #[test]
    fn a_ring_is_one_closed_chain_and_its_hole_can_be_filled() {
        // A diamond of 8 samples around a hole of 5 (4-connected).
        let g = Grid::new(5, 5).unwrap();
        let ring = [2, 6, 8, 10, 14, 16, 18, 22];
        let mask: Vec<bool> = (0..25).map(|i| ring.contains(&i)).collect();
        let chains = trace(&mask, g, &[], None);
        assert_eq!(chains.len(), 1);
        assert_eq!(chains[0].len(), 9);
        assert_eq!(chains[0].first(), chains[0].last());
        assert!(fill_holes(&mask, g, 5.0)[12]);
        assert!(!fill_holes(&mask, g, 4.5)[12]);
        assert!(drop_small(&mask, g, 9).iter().all(|&v| !v));
        assert_eq!(drop_small(&mask, g, 8), mask);
    }
}
