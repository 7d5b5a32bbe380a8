//! Ridge lines (and, on the negated surface, valley lines) as polylines of grid samples.
//!
//! 1. [`network`]: edges of the (breached) steepest-ascent forest where climbing paths have
//!    merged (accumulation at least `min_accumulation`) on ground standing above its
//!    surroundings (ridge-ness at least the threshold, at both ends).
//! 2. Their samples, small holes filled, are thinned to one-sample-wide curves
//!    ([`skeleton::thin`]), cut into chains at junctions and summits ([`skeleton::trace`]);
//!    spurs and pieces shorter than `min_length` are pruned, shortest first, a junction left
//!    with two chains joining them ([`prune`]).
//! 3. Douglas–Peucker within `segment_tol` keeps a subset of each chain's samples.

use super::grid::{reduceat_sum, Grid};
use super::skeleton;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Children whose edge to their parent is a ridge edge (flat indices, ascending), on the
/// ridge-ness `sign · ridge`.
pub fn network(parent: &[u32], eligible: &[bool], ridge: &[f64], sign: f64, acc: &[u32], threshold: f64, min_accumulation: f64) -> Vec<u32> {
    let edge = RidgeEdge { parent, eligible, ridge, sign, threshold, min_accumulation };
    (0..parent.len()).filter(|&i| edge.holds(i, acc[i])).map(|i| i as u32).collect()
}

/// The test of [`network`] for one child and its accumulation.
pub struct RidgeEdge<'a> {
    pub parent: &'a [u32],
    pub eligible: &'a [bool],
    pub ridge: &'a [f64],
    pub sign: f64,
    pub threshold: f64,
    pub min_accumulation: f64,
}

impl RidgeEdge<'_> {
    #[inline]
    pub fn holds(&self, i: usize, acc: u32) -> bool {
        if (acc as f64) < self.min_accumulation {
            return false; // most samples: quickly
        }
        let up = self.parent[i] as usize;
        let (t, tu) = (self.sign * self.ridge[i], self.sign * self.ridge[up]);
        self.eligible[i] && up != i && self.eligible[up] && t >= self.threshold && tu >= self.threshold && t > 0.0 && tu > 0.0
    }
}

/// Euclidean length of each chain, in samples, summed as numpy summed it (the steps of a
/// chain and a zero after its last sample, by `np.add.reduceat`).
pub fn lengths(chains: &[Vec<u32>], w: usize) -> Vec<f64> {
    // Most steps go to a neighbour: their hypot once, from the table.
    let near: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| (i as f64 - 1.0).hypot(j as f64 - 1.0)));
    let w = w as i64;
    let mut steps = Vec::new();
    chains
        .iter()
        .map(|c| {
            steps.clear();
            steps.extend(c.windows(2).map(|p| {
                let (a, b) = (p[0] as i64, p[1] as i64);
                let (dx, dy) = (b % w - a % w, b / w - a / w);
                if dx.abs() <= 1 && dy.abs() <= 1 {
                    near[(dx + 1) as usize][(dy + 1) as usize]
                } else {
                    (dx as f64).hypot(dy as f64)
                }
            }));
            steps.push(0.0);
            reduceat_sum(&steps)
        })
        .collect()
}

/// A length in the heap: lengths are finite and never −0, so the total order is numpy's.
#[derive(Clone, Copy)]
struct Length(f64);
impl PartialEq for Length {
    fn eq(&self, o: &Self) -> bool {
        self.0.total_cmp(&o.0).is_eq()
    }
}
impl Eq for Length {}
impl PartialOrd for Length {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Length {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

/// Removes chains shorter than `min_length` that have a free end (spurs, short pieces, short
/// loops), shortest first (ties: the older chain); a node left with exactly two chains (and
/// not in `keep_ends`, sorted) joins them into one, which may then be long enough to stay.
/// Chains are numbered in creation order and returned in that order.
pub fn prune(chains: Vec<Vec<u32>>, w: usize, min_length: f64, keep_ends: &[u32]) -> Vec<Vec<u32>> {
    let chains: Vec<Vec<u32>> = chains.into_iter().filter(|c| !c.is_empty()).collect();
    let lens = lengths(&chains, w);
    // The nodes are the chains' ends: a join's chain ends where the two it joins did, so no
    // node is ever added and no node ever holds more chains than at the start.
    let mut nodes: Vec<u32> = chains.iter().flat_map(|c| [c[0], c[c.len() - 1]]).collect();
    nodes.sort_unstable();
    nodes.dedup();
    let id = |v: u32| nodes.binary_search(&v).unwrap_or(0);
    let ends_of = |c: &[u32]| (id(c[0]), id(c[c.len() - 1]));
    let mut start = vec![0usize; nodes.len() + 1];
    for c in &chains {
        let (a, b) = ends_of(c);
        start[a + 1] += 1;
        if b != a {
            start[b + 1] += 1;
        }
    }
    for k in 0..nodes.len() {
        start[k + 1] += start[k];
    }
    let keep: Vec<bool> = nodes.iter().map(|v| keep_ends.binary_search(v).is_ok()).collect();

    struct State {
        alive: Vec<Option<Vec<u32>>>,
        length: Vec<f64>,
        ends: Vec<(usize, usize)>,
        // Node k's chains (ascending): slots[start[k] .. start[k] + count[k]].
        start: Vec<usize>,
        count: Vec<usize>,
        slots: Vec<u32>,
        heap: BinaryHeap<Reverse<(Length, u32)>>,
    }
    impl State {
        fn at(&self, v: usize) -> &[u32] {
            &self.slots[self.start[v]..self.start[v] + self.count[v]]
        }
        fn add(&mut self, c: Vec<u32>, ends: (usize, usize), ln: f64) -> u32 {
            let i = self.alive.len() as u32; // the largest so far: sets stay sorted
            for v in [ends.0, ends.1] {
                if self.at(v).last() != Some(&i) {
                    self.slots[self.start[v] + self.count[v]] = i;
                    self.count[v] += 1;
                }
            }
            self.alive.push(Some(c));
            self.length.push(ln);
            self.ends.push(ends);
            i
        }
        fn remove(&mut self, i: u32) -> Vec<u32> {
            let c = self.alive[i as usize].take().unwrap_or_default();
            let (a, b) = self.ends[i as usize];
            for v in [a, b] {
                let (s, n) = (self.start[v], self.count[v]);
                if let Some(k) = self.slots[s..s + n].iter().position(|&x| x == i) {
                    self.slots.copy_within(s + k + 1..s + n, s + k);
                    self.count[v] -= 1;
                }
            }
            c
        }
        fn is_loop(&self, i: u32) -> bool {
            let (a, b) = self.ends[i as usize];
            a == b
        }
        fn join(&mut self, v: usize, nodes: &[u32], keep: &[bool]) {
            if self.count[v] != 2 || keep[v] {
                return;
            }
            let (j, k) = (self.at(v)[0], self.at(v)[1]);
            if self.is_loop(j) || self.is_loop(k) {
                return; // a loop stays as it is
            }
            let node = nodes[v];
            let (ej, ek) = (self.ends[j as usize], self.ends[k as usize]);
            let (mut a, mut b) = (self.remove(j), self.remove(k));
            let first = if a[a.len() - 1] != node {
                a.reverse();
                ej.1
            } else {
                ej.0
            };
            let last = if b[0] != node {
                b.reverse();
                ek.0
            } else {
                ek.1
            };
            a.extend_from_slice(&b[1..]);
            let ln = self.length[j as usize] + self.length[k as usize];
            let i = self.add(a, (first, last), ln);
            self.heap.push(Reverse((Length(ln), i)));
        }
        fn free(&self, i: u32) -> bool {
            let (a, b) = self.ends[i as usize];
            a == b || self.count[a] == 1 || self.count[b] == 1
        }
    }

    let total = start[nodes.len()];
    let mut s = State {
        alive: Vec::with_capacity(2 * chains.len()),
        length: Vec::with_capacity(2 * chains.len()),
        ends: Vec::with_capacity(2 * chains.len()),
        start,
        count: vec![0; nodes.len()],
        slots: vec![0; total],
        heap: BinaryHeap::with_capacity(2 * chains.len()),
    };
    for (c, ln) in chains.into_iter().zip(lens) {
        let e = ends_of(&c);
        let i = s.add(c, e, ln);
        s.heap.push(Reverse((Length(ln), i)));
    }
    for v in 0..nodes.len() {
        s.join(v, &nodes, &keep);
    }
    let mut there = Vec::new();
    while let Some(Reverse((Length(ln), i))) = s.heap.pop() {
        if ln >= min_length {
            break;
        }
        if s.alive[i as usize].is_none() || !s.free(i) {
            continue; // a bridge between junctions is looked at again if it becomes free
        }
        let (a, b) = s.ends[i as usize];
        s.remove(i);
        // Node ids ascend with the nodes: this is numpy's `sorted({c[0], c[-1]})`.
        let ends: &[usize] = if a == b {
            &[a]
        } else if a < b {
            &[a, b]
        } else {
            &[b, a]
        };
        for &v in ends {
            s.join(v, &nodes, &keep);
            there.clear();
            there.extend_from_slice(s.at(v));
            for &j in &there {
                // Chains there may now have a free end.
                s.heap.push(Reverse((Length(s.length[j as usize]), j)));
            }
        }
    }
    s.alive.into_iter().flatten().collect()
}

/// Mask of the vertices kept by Douglas–Peucker within `tol`, for polylines end to end in
/// `xy` (polyline k from `starts[k]` to `starts[k + 1]`, exclusive): each span is split at its
/// farthest vertex (the first of equals) while that is farther than `tol`. A closed span
/// (a == b) measures the distance to its end point.
pub fn douglas_peucker(xy: &[[f64; 2]], starts: &[usize], tol: f64) -> Vec<bool> {
    let mut keep = vec![false; xy.len()];
    let mut stack = Vec::new();
    for s in starts.windows(2) {
        let (i0, j0) = (s[0], s[1].saturating_sub(1));
        if s[1] <= s[0] {
            continue;
        }
        keep[i0] = true;
        keep[j0] = true;
        stack.push((i0, j0));
        while let Some((i, j)) = stack.pop() {
            if j < i + 2 {
                continue;
            }
            let (a, b) = (xy[i], xy[j]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let norm = d[0].hypot(d[1]);
            let (mut worst, mut at) = (f64::NEG_INFINITY, i + 1);
            for (k, p) in xy.iter().enumerate().take(j).skip(i + 1) {
                let q = [p[0] - a[0], p[1] - a[1]];
                let dist = if norm > 0.0 { (d[0] * q[1] - d[1] * q[0]).abs() / norm } else { q[0].hypot(q[1]) };
                if dist > worst {
                    worst = dist;
                    at = k;
                }
            }
            if worst > tol {
                keep[at] = true;
                stack.push((at, j));
                stack.push((i, at));
            }
        }
    }
    keep
}

/// Options of [`polylines`].
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    /// Shortest line kept, in samples.
    pub min_length: f64,
    /// Douglas–Peucker tolerance, in samples.
    pub segment_tol: f64,
}

/// Simplified (column, row) polylines of the ridge edges `child → parent[child]`, sorted by
/// (first row, first column, last row, last column, vertex count). `sign · height`: the surface
/// a junction is met at the highest sample of; `eligible`: where a line may run.
#[allow(clippy::too_many_arguments)]
pub fn polylines(parent: &[u32], child: &[u32], height: &[f64], sign: f64, eligible: &[bool], g: Grid, shape: Shape) -> Vec<Vec<[i64; 2]>> {
    let mut set = skeleton::Canvas::new(g);
    for &c in child {
        set.insert(c as usize);
        set.insert(parent[c as usize] as usize);
    }
    // Gaps between paths running side by side are holes to thinning (it would keep each as a
    // loop): fill the small ones first, over eligible samples only.
    set.fill_holes(shape.min_length * shape.min_length / 4.0, |i| eligible[i]);
    set.thin();
    // A piece of fewer than min_length/√2 + 1 samples cannot hold a chain of min_length.
    set.drop_small(((shape.min_length / std::f64::consts::SQRT_2) as usize).saturating_add(1));
    // Summits (forest roots) end chains: two crests meeting at a summit are two ridges.
    let mut summits: Vec<u32> = child.iter().map(|&c| parent[c as usize]).filter(|&p| parent[p as usize] == p).collect();
    summits.sort_unstable();
    summits.dedup();
    let chains = set.trace(&summits, |i| sign * height[i as usize]);
    let chains = prune(chains, g.w, shape.min_length, &summits);
    let mut xy = Vec::new();
    let mut starts = vec![0];
    for c in &chains {
        xy.extend(c.iter().map(|&v| [(v as usize % g.w) as f64, (v as usize / g.w) as f64]));
        starts.push(xy.len());
    }
    let keep = douglas_peucker(&xy, &starts, shape.segment_tol);
    let mut out: Vec<Vec<[i64; 2]>> =
        starts.windows(2).map(|s| (s[0]..s[1]).filter(|&k| keep[k]).map(|k| [xy[k][0] as i64, xy[k][1] as i64]).collect()).collect();
    out.sort_by_key(|a| (a[0][1], a[0][0], a[a.len() - 1][1], a[a.len() - 1][0], a.len()));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn douglas_peucker_keeps_the_corner_of_an_l() {
        let xy: Vec<[f64; 2]> = [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2]].iter().map(|p| [p[0] as f64, p[1] as f64]).collect();
        assert_eq!(douglas_peucker(&xy, &[0, 5], 0.5), vec![true, false, true, false, true]);
        assert_eq!(douglas_peucker(&xy, &[0, 5], 2.0), vec![true, false, false, false, true]);
    }

    #[test]
    fn a_spur_is_pruned_and_the_line_through_its_junction_joined() {
        let w = 100;
        let line = |a: u32, b: u32| -> Vec<u32> { (a..=b).collect() };
        // 0 … 20 and 20 … 40 along row 0, a spur of 3 samples down from 20.
        let spur = vec![20, 120, 220];
        let out = prune(vec![line(0, 20), line(20, 40), spur], w, 10.0, &[]);
        assert_eq!(out, vec![line(0, 40)]);
        // A kept end stops the join.
        let out = prune(vec![line(0, 20), line(20, 40), vec![20, 120, 220]], w, 10.0, &[20]);
        assert_eq!(out, vec![line(0, 20), line(20, 40)]);
    }
}
