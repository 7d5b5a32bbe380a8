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

use super::grid::{reduceat_sum, FastMap, Grid};
use super::skeleton;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Children whose edge to their parent is a ridge edge (flat indices, ascending), on the
/// ridge-ness `sign · ridge`.
pub fn network(parent: &[u32], eligible: &[bool], ridge: &[f64], sign: f64, acc: &[u32], threshold: f64, min_accumulation: f64) -> Vec<u32> {
    (0..parent.len())
        .filter(|&i| {
            if (acc[i] as f64) < min_accumulation {
                return false; // most samples: quickly
            }
            let up = parent[i] as usize;
            let (t, tu) = (sign * ridge[i], sign * ridge[up]);
            eligible[i] && up != i && eligible[up] && t >= threshold && tu >= threshold && t > 0.0 && tu > 0.0
        })
        .map(|i| i as u32)
        .collect()
}

/// Euclidean length of each chain, in samples, summed as numpy summed it (the steps of a
/// chain and a zero after its last sample, by `np.add.reduceat`).
pub fn lengths(chains: &[Vec<u32>], w: usize) -> Vec<f64> {
    let mut steps = Vec::new();
    chains
        .iter()
        .map(|c| {
            steps.clear();
            steps.extend(c.windows(2).map(|p| {
                let (a, b) = (p[0] as i64, p[1] as i64);
                ((b % w as i64 - a % w as i64) as f64).hypot((b / w as i64 - a / w as i64) as f64)
            }));
            steps.push(0.0);
            reduceat_sum(&steps)
        })
        .collect()
}

/// A length in the heap: lengths are finite and never −0, so the total order is numpy's.
#[derive(Clone, Copy, PartialEq, PartialOrd)]
struct Length(f64);
impl Eq for Length {}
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
    struct State {
        alive: Vec<Option<Vec<u32>>>,
        length: Vec<f64>,
        at: FastMap<u32, Vec<u32>>, // node -> chains ending there (a set, ascending)
        heap: BinaryHeap<Reverse<(Length, u32)>>,
    }
    impl State {
        fn add(&mut self, c: Vec<u32>, ln: f64) -> u32 {
            let i = self.alive.len() as u32;
            for v in [c[0], c[c.len() - 1]] {
                let s = self.at.entry(v).or_default();
                if let Err(k) = s.binary_search(&i) {
                    s.insert(k, i);
                }
            }
            self.alive.push(Some(c));
            self.length.push(ln);
            i
        }
        fn remove(&mut self, i: u32) -> Vec<u32> {
            let c = self.alive[i as usize].take().unwrap_or_default();
            if let (Some(&first), Some(&last)) = (c.first(), c.last()) {
                for v in [first, last] {
                    if let Some(s) = self.at.get_mut(&v) {
                        s.retain(|&x| x != i);
                    }
                }
            }
            c
        }
        fn degree(&self, v: u32) -> usize {
            self.at.get(&v).map_or(0, |s| s.len())
        }
        fn is_loop(&self, i: u32) -> bool {
            self.alive[i as usize].as_ref().is_some_and(|c| c[0] == c[c.len() - 1])
        }
        fn join(&mut self, v: u32, keep_ends: &[u32]) {
            if self.degree(v) != 2 || keep_ends.binary_search(&v).is_ok() {
                return;
            }
            let (j, k) = (self.at[&v][0], self.at[&v][1]);
            if self.is_loop(j) || self.is_loop(k) {
                return; // a loop stays as it is
            }
            let (mut a, mut b) = (self.remove(j), self.remove(k));
            if a[a.len() - 1] != v {
                a.reverse();
            }
            if b[0] != v {
                b.reverse();
            }
            a.extend_from_slice(&b[1..]);
            let ln = self.length[j as usize] + self.length[k as usize];
            let i = self.add(a, ln);
            self.heap.push(Reverse((Length(ln), i)));
        }
        fn free(&self, i: u32) -> bool {
            let c = self.alive[i as usize].as_ref().expect("alive");
            c[0] == c[c.len() - 1] || self.degree(c[0]) == 1 || self.degree(c[c.len() - 1]) == 1
        }
    }

    let lens = lengths(&chains, w);
    let mut s = State { alive: Vec::new(), length: Vec::new(), at: FastMap::default(), heap: BinaryHeap::new() };
    for (c, ln) in chains.into_iter().zip(lens) {
        if c.is_empty() {
            continue;
        }
        let i = s.add(c, ln);
        s.heap.push(Reverse((Length(ln), i)));
    }
    let mut nodes: Vec<u32> = s.at.keys().copied().collect();
    nodes.sort_unstable();
    for v in nodes {
        s.join(v, keep_ends);
    }
    while let Some(Reverse((Length(ln), i))) = s.heap.pop() {
        if ln >= min_length {
            break;
        }
        if s.alive[i as usize].is_none() || !s.free(i) {
            continue; // a bridge between junctions is looked at again if it becomes free
        }
        let c = s.remove(i);
        let (first, last) = (c[0], c[c.len() - 1]);
        let ends: &[u32] = if first == last {
            &[first]
        } else if first < last {
            &[first, last]
        } else {
            &[last, first]
        };
        for &v in ends {
            s.join(v, keep_ends);
            let there = s.at.get(&v).cloned().unwrap_or_default();
            for j in there {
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
/// (first row, first column, last row, last column, vertex count). `height`: the surface a
/// junction is met at the highest sample of; `eligible`: where a line may run.
pub fn polylines(parent: &[u32], child: &[u32], height: &[f64], eligible: &[bool], g: Grid, shape: Shape) -> Vec<Vec<[i64; 2]>> {
    let mut mask = vec![false; g.len()];
    for &c in child {
        mask[c as usize] = true;
        mask[parent[c as usize] as usize] = true;
    }
    // Gaps between paths running side by side are holes to thinning (it would keep each as a
    // loop): fill the small ones first, over eligible samples only.
    let t = std::time::Instant::now();
    let lap = |name: &str| {
        if std::env::var_os("TINFIT_LAP").is_some() {
            eprintln!("   {name} {:.4}", t.elapsed().as_secs_f64())
        }
    };
    let filled = skeleton::fill_holes(&mask, g, shape.min_length * shape.min_length / 4.0);
    lap("fill");
    let mask: Vec<bool> = filled.iter().zip(&mask).zip(eligible).map(|((&f, &m), &e)| f && (e || m)).collect();
    // A piece of fewer than min_length/√2 + 1 samples cannot hold a chain of min_length.
    let min_samples = ((shape.min_length / std::f64::consts::SQRT_2) as usize).saturating_add(1);
    let th = skeleton::thin(&mask, g);
    lap("thin");
    let skel = skeleton::drop_small(&th, g, min_samples);
    lap("drop");
    // Summits (forest roots) end chains: two crests meeting at a summit are two ridges.
    let mut summits: Vec<u32> = child.iter().map(|&c| parent[c as usize]).filter(|&p| parent[p as usize] == p).collect();
    summits.sort_unstable();
    summits.dedup();
    let chains = skeleton::trace(&skel, g, &summits, Some(height));
    lap("trace");
    let chains = prune(chains, g.w, shape.min_length, &summits);
    lap("prune");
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
