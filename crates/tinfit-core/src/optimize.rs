//! After the greedy fit: fewer vertices at the same guaranteed error, the TIN still Delaunay.
//!
//! Two kinds of local move, each a transaction that is kept only if every valid sample under
//! the triangles it changed passes the refinement's own test (computed float64 error within
//! the tolerance *and* exact error within it, see [`crate::raster::scan`]):
//!
//! * **remove** a vertex: its hole is refilled with the Delaunay triangulation of its link
//!   ([`crate::remove`]); where the refill has cocircular (tied) diagonals, a failing triangle
//!   may take the other diagonal instead, which is just as Delaunay;
//! * **relocate** a vertex: remove it and insert instead one of the worst samples of its hole
//!   (by TRIBUILD's insertion and Lawson's swaps, which may reach beyond the hole); the vertex
//!   count stays, but the neighbourhood may then lose a vertex.
//!
//! [`Optimize::Remove`] removes vertices until none can go (a vertex whose removal was kept
//! puts its link's vertices back on the list). [`Optimize::Relocate`] then runs rounds: try to
//! relocate each vertex once, and after every relocation retry the removals nearby; stop when a
//! round removes less than [`ROUND_GAIN`] of the vertices or after [`MAX_ROUNDS`].
//!
//! The corners, the seeds (feature vertices, tile borders) and vertices with a constrained
//! edge never move, and with a locked border no border vertex does. The order of moves is a
//! fixed function of the mesh (vertex index order, first-in first-out), so the result does not
//! depend on the thread count.

use std::collections::VecDeque;

use crate::error::{Error, Result};
use crate::insert::{Inserter, Location};
use crate::mesh::{next, prev, triangle};
use crate::predicates::{IntKernel, Kernel};
use crate::raster::{samples_over, scan_sse, Height, Raster, Test, Worst};
use crate::remove::Hole;

/// How hard the optimizer works (one knob: `optimize` in Python, TOML and on the CLI).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Optimize {
    /// The greedy TIN as it is.
    None,
    /// Vertex removals until none can go.
    Remove,
    /// Removals and relocations, in rounds.
    Relocate,
}

impl Optimize {
    pub const NAMES: [&'static str; 3] = ["none", "remove", "relocate"];

    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "none" => Ok(Optimize::None),
            "remove" => Ok(Optimize::Remove),
            "relocate" => Ok(Optimize::Relocate),
            other => Err(Error::Parameter(format!("optimize: expected one of none, remove, relocate, got {other:?}"))),
        }
    }

    pub fn as_str(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// Relocation rounds stop once a round removes fewer than this fraction of the vertices.
pub const ROUND_GAIN: f64 = 0.002;
/// And after this many rounds at most.
pub const MAX_ROUNDS: usize = 6;
/// The worst samples of a hole tried as a relocated vertex.
const RELOCATE_CANDIDATES: usize = 2;

/// What the optimizer did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Moves {
    pub removed: usize,
    pub relocated: usize,
    pub rounds: usize,
}

struct Optimizer<'a, 'r, Z: Height> {
    raster: &'r Raster<'r, Z>,
    ins: &'a mut Inserter<IntKernel>,
    /// Per vertex: never removed nor moved.
    keep: Vec<bool>,
    test: Test,
    /// Scratch: the hole being judged; the worst failing sample and the squared-error sum of
    /// each refill triangle.
    hole: Hole,
    /// A second hole, for the pair move.
    hole2: Hole,
    worst: Vec<Worst>,
    hole_sse: Vec<f64>,
    /// Per triangle slot: the sum of squared errors of its samples (kept for live triangles).
    sse: Vec<f64>,
    /// Per vertex: its star changed since its last relocation was tried.
    dirty: Vec<bool>,
    /// Vertices whose removal is to be tried, first in first out.
    queue: VecDeque<u32>,
    queued: Vec<bool>,
    moves: Moves,
}

/// Optimizes the triangulation `ins` of `raster` in place: every move keeps every valid sample
/// within `test.tol`. `keep[v]`: vertex v never moves (vertices beyond `keep` may).
pub fn optimize<Z: Height>(raster: &Raster<Z>, ins: &mut Inserter<IntKernel>, keep: Vec<bool>, test: Test, level: Optimize) -> Result<Moves> {
    if level == Optimize::None {
        return Ok(Moves::default());
    }
    // Out-edges (a half-edge leaving each vertex) are kept current by the constraint
    // machinery: switch it on (no edge is flagged by this alone).
    ins.enable_constraints();
    let n = ins.kernel.len();
    let mut o = Optimizer {
        raster,
        ins,
        keep,
        test,
        hole: Hole::default(),
        hole2: Hole::default(),
        worst: Vec::new(),
        hole_sse: Vec::new(),
        sse: Vec::new(),
        dirty: vec![true; n],
        queue: VecDeque::new(),
        queued: vec![false; n],
        moves: Moves::default(),
    };
    o.keep.resize(n, false);
    if level == Optimize::Relocate {
        o.sse = (0..o.ins.mesh.len() as u32).map(|t| if o.ins.mesh.is_ghost(t) { 0.0 } else { o.scan(o.ins.mesh.corners(t)).1 }).collect();
    }
    // In raster order: consecutive stars share triangles, which then come from the cache.
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_unstable_by_key(|&v| {
        let [x, y] = o.ins.kernel.get(v);
        (y, x)
    });
    for v in order {
        o.enqueue(v);
    }
    o.drain()?;
    if level == Optimize::Relocate {
        for _ in 0..std::env::var("TINFIT_ROUNDS").ok().and_then(|v| v.parse().ok()).unwrap_or(MAX_ROUNDS) {
            o.moves.rounds += 1;
            let before = o.moves.removed;
            let live: Vec<u32> = (0..o.ins.kernel.len() as u32).filter(|&v| o.movable(v) && o.dirty[v as usize]).collect();
            if live.is_empty() {
                break;
            }
            for v in live {
                if o.movable(v) && o.dirty[v as usize] && (o.relocate(v)? || (std::env::var("TINFIT_PAIR").is_ok() && o.pair(v)?)) {
                    o.drain()?;
                }
            }
            if std::env::var("TINFIT_DEBUG_ROUNDS").is_ok() { eprintln!("round {} removed {} relocated {} live {}", o.moves.rounds, o.moves.removed - before, o.moves.relocated, live_count(o.ins)); }
            if ((o.moves.removed - before) as f64) < std::env::var("TINFIT_GAIN").ok().and_then(|v| v.parse().ok()).unwrap_or(ROUND_GAIN) * live_count(o.ins) as f64 {
                break;
            }
        }
    }
    Ok(o.moves)
}

/// Vertices in the mesh (a removed one has no out-edge).
fn live_count(ins: &Inserter<IntKernel>) -> usize {
    ins.out_edge.iter().filter(|&&e| e != u32::MAX).count()
}

impl<Z: Height> Optimizer<'_, '_, Z> {
    /// Whether vertex `v` is in the mesh and may move.
    fn movable(&self, v: u32) -> bool {
        let i = v as usize;
        i < self.ins.out_edge.len() && self.ins.out_edge[i] != u32::MAX && !self.keep.get(i).copied().unwrap_or(false)
    }

    fn enqueue(&mut self, v: u32) {
        if !self.movable(v) {
            return; // (the ghost vertex among them)
        }
        let i = v as usize;
        if i >= self.queued.len() {
            self.queued.resize(i + 1, false);
        }
        if !self.queued[i] {
            self.queued[i] = true;
            self.queue.push_back(v);
        }
    }

    /// Tries the removals on the list until it is empty.
    fn drain(&mut self) -> Result<()> {
        while let Some(v) = self.queue.pop_front() {
            self.queued[v as usize] = false;
            if self.movable(v) && self.plan(v)? && self.judge_removal() {
                self.fill_hole()?;
            }
        }
        Ok(())
    }

    /// Writes the judged hole (`hole_sse` holds its triangles' squared errors) and puts the
    /// link's vertices on the removal list.
    fn fill_hole(&mut self) -> Result<()> {
        self.ins.fill(&self.hole)?;
        self.moves.removed += 1;
        if !self.sse.is_empty() {
            for j in 0..self.hole.refill.len() {
                self.sse[self.hole.slots[j] as usize] = self.hole_sse[j];
            }
        }
        for i in 0..self.hole.polygon.len() {
            let p = self.hole.polygon[i];
            self.touch(p);
            self.enqueue(p);
        }
        Ok(())
    }

    /// Vertex `v`'s star changed: its relocation is worth trying again.
    fn touch(&mut self, v: u32) {
        if let Some(d) = self.dirty.get_mut(v as usize) {
            *d = true;
        }
    }

    /// Plans the removal of `v` into `self.hole`; false if `v` may not go.
    fn plan(&mut self, v: u32) -> Result<bool> {
        let out = self.ins.out_edge[v as usize];
        self.ins.hole(v, out, &mut self.hole)
    }

    fn corners(&self, tri: [u32; 3]) -> [[i64; 2]; 3] {
        let k = &self.ins.kernel;
        [k.get(tri[0]), k.get(tri[1]), k.get(tri[2])]
    }

    /// The worst failing sample of triangle `tri` and its squared-error sum.
    fn scan(&self, tri: [u32; 3]) -> (Worst, f64) {
        scan_sse(self.raster, self.corners(tri), self.test)
    }


    /// Whether the planned refill keeps every sample within the tolerance, taking the other
    /// diagonal of a tied (cocircular) pair where that mends a failing triangle. Stops at the
    /// first triangle nothing mends.
    fn judge_removal(&mut self) -> bool {
        let n = self.hole.refill.len();
        let mut passed = vec![false; n];
        self.hole_sse.clear();
        self.hole_sse.resize(n, 0.0);
        for i in 0..n {
            if passed[i] {
                continue;
            }
            let (w, sse) = self.scan(self.hole.refill[i]);
            if w.sample == usize::MAX {
                passed[i] = true;
                self.hole_sse[i] = sse;
                continue;
            }
            match self.mend_by_tie(i) {
                Some(j) => {
                    passed[i] = true;
                    passed[j] = true;
                }
                None => return false,
            }
        }
        true
    }

    /// Refill triangle `i` fails: if it shares a cocircular diagonal with another refill
    /// triangle j and both triangles of the other diagonal pass, take them; returns j.
    fn mend_by_tie(&mut self, i: usize) -> Option<usize> {
        let n = self.hole.refill.len();
        for j in 0..n {
            if j == i {
                continue;
            }
            let Some(k) = self.hole.shared_diagonal(i, j) else { continue };
            let t = self.hole.refill[i];
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            let u = self.hole.refill[j];
            let Some(d) = u.iter().copied().find(|&x| x != a && x != b) else { continue };
            if self.ins.kernel.incircle(a, b, c, d) != 0 {
                continue;
            }
            // The quadrilateral a, d, b, c (counter-clockwise, strictly convex: cocircular).
            let (s, r) = ([a, d, c], [d, b, c]);
            let ((ws, sse_s), (wr, sse_r)) = (self.scan(s), self.scan(r));
            if ws.sample == usize::MAX && wr.sample == usize::MAX {
                self.hole.refill[i] = s;
                self.hole.refill[j] = r;
                self.hole_sse[i] = sse_s;
                self.hole_sse[j] = sse_r;
                return Some(j);
            }
        }
        None
    }

    /// Tries to move vertex `v` to one of the worst samples of its hole: kept if every sample
    /// stays within the tolerance and the squared errors of the triangles it changed sum to
    /// less than before (a descent, so relocations cannot cycle). True if it moved (or could
    /// simply go).
    fn relocate(&mut self, v: u32) -> Result<bool> {
        self.dirty[v as usize] = false;
        if !self.plan(v)? {
            return Ok(false);
        }
        let n = self.hole.refill.len();
        self.worst.clear();
        self.hole_sse.clear();
        for i in 0..n {
            let (w, sse) = self.scan(self.hole.refill[i]);
            self.worst.push(w);
            self.hole_sse.push(sse);
        }
        let mut failing: Vec<usize> = (0..n).filter(|&i| self.worst[i].sample != usize::MAX).collect();
        if failing.is_empty() {
            // Its removal passes now (a relocation nearby changed its hole): take it.
            return self.fill_hole().map(|_| true);
        }
        // Worst first; of equal errors the lower sample (a fixed order).
        failing.sort_by(|&i, &j| {
            let (a, b) = (self.worst[i], self.worst[j]);
            b.error.total_cmp(&a.error).then(a.sample.cmp(&b.sample))
        });
        let failing_slots: Vec<u32> = failing.iter().map(|&i| self.hole.slots[i]).collect();
        let before: f64 = self.hole.slots.iter().map(|&t| self.sse[t as usize]).sum();
        let k = std::env::var("TINFIT_CANDS").ok().and_then(|v| v.parse().ok()).unwrap_or(RELOCATE_CANDIDATES);
        let mut cands: Vec<(usize, Worst)> = Vec::new();
        if std::env::var("TINFIT_TOPK").is_ok() {
            let mut found = Vec::new();
            for &i in &failing {
                found.clear();
                samples_over(self.raster, self.corners(self.hole.refill[i]), self.test.tol, self.test.skip_border, &mut found);
                cands.extend(found.iter().map(|&w| (i, w)));
            }
            cands.sort_by(|a, b| b.1.error.total_cmp(&a.1.error).then(a.1.sample.cmp(&b.1.sample)));
            cands.dedup_by_key(|c| c.1.sample);
        } else {
            cands = failing.iter().map(|&i| (i, self.worst[i])).collect();
        }
        for &(i, w) in cands.iter().take(k) {
            let s = w.sample;
            let (x, y) = ((s % self.raster.width) as i64, (s / self.raster.width) as i64);
            let old_len = self.ins.mesh.len();
            self.ins.begin();
            self.ins.fill(&self.hole)?;
            let p = self.ins.kernel.push(x, y);
            self.ins.last = self.hole.slots[i];
            let kept = match self.ins.locate(p)? {
                Location::Vertex(_) => None,
                loc => {
                    self.ins.insert_at(p, loc)?;
                    self.judge_insertion(&failing_slots, Some((old_len, before)))
                }
            };
            if let Some(changed) = kept {
                self.ins.commit();
                self.moves.relocated += 1;
                self.keep.resize(self.ins.kernel.len(), false);
                self.dirty.resize(self.ins.kernel.len(), false);
                self.sse.resize(self.ins.mesh.len(), 0.0);
                for j in 0..n {
                    self.sse[self.hole.slots[j] as usize] = self.hole_sse[j];
                }
                for (t, sse) in changed {
                    self.sse[t as usize] = sse;
                    for c in self.ins.mesh.corners(t) {
                        self.touch(c);
                        if std::env::var("TINFIT_WIDE").is_ok() { self.enqueue(c); }
                    }
                }
                for i in 0..self.hole.polygon.len() {
                    self.touch(self.hole.polygon[i]);
                    if std::env::var("TINFIT_WIDE").is_ok() { self.enqueue(self.hole.polygon[i]); }
                }
                // Retry the removals around the new vertex, and of the vertex itself.
                let start = self.ins.out_edge[p as usize];
                let mut h = start;
                for _ in 0..self.ins.mesh.len() {
                    self.enqueue(self.ins.mesh.vert(next(h)));
                    h = self.ins.mesh.twin(prev(h));
                    if h == start {
                        break;
                    }
                }
                self.enqueue(p);
                return Ok(true);
            }
            let points = self.ins.rollback();
            while self.ins.kernel.len() > points {
                self.ins.kernel.pop();
            }
            self.ins.last = self.hole.slots[0];
        }
        Ok(false)
    }

    /// The pair move: remove `v` and one of its neighbours u, and insert instead the worst
    /// sample of their joint hole; kept if every sample stays within the tolerance (one vertex
    /// fewer). True if one was kept.
    fn pair(&mut self, v: u32) -> Result<bool> {
        if !self.plan(v)? {
            return Ok(false);
        }
        let link = self.hole.polygon.clone();
        for u in link {
            if !self.movable(u) {
                continue;
            }
            self.ins.begin();
            self.ins.touched.clear();
            self.ins.fill(&self.hole)?;
            let out = self.ins.out_edge[u as usize];
            let mut kept = false;
            if self.ins.hole(u, out, &mut self.hole2)? {
                self.ins.fill(&self.hole2)?;
                // The joint hole: v's refill triangles that u's star did not take, and u's.
                let mut region: Vec<u32> = self.hole.slots[..self.hole.refill.len()].to_vec();
                region.extend_from_slice(&self.hole2.slots[..self.hole2.refill.len()]);
                region.sort_unstable();
                region.dedup();
                region.retain(|&t| !self.ins.mesh.is_ghost(t));
                let mut worst: Option<(Worst, u32)> = None;
                let mut failing = Vec::new();
                for &t in &region {
                    let (w, _) = self.scan(self.ins.mesh.corners(t));
                    if w.sample != usize::MAX {
                        failing.push(t);
                        if worst.is_none_or(|(b, _)| w.error > b.error || (w.error == b.error && w.sample < b.sample)) {
                            worst = Some((w, t));
                        }
                    }
                }
                if let Some((w, t)) = worst {
                    let (x, y) = ((w.sample % self.raster.width) as i64, (w.sample / self.raster.width) as i64);
                    let p = self.ins.kernel.push(x, y);
                    self.ins.last = t;
                    if let loc @ (Location::Face(_) | Location::Edge(_) | Location::Outside(_)) = self.ins.locate(p)? {
                        self.ins.insert_at(p, loc)?;
                        kept = self.judge_insertion(&failing, None).is_some();
                    }
                } else {
                    kept = true;
                }
            }
            if kept {
                self.ins.commit();
                self.moves.removed += 2;
                self.moves.relocated += 1;
                self.keep.resize(self.ins.kernel.len(), false);
                self.dirty.resize(self.ins.kernel.len(), true);
                self.sse.resize(self.ins.mesh.len(), 0.0);
                let touched = self.ins.touched.clone();
                for t in touched.into_iter().chain(self.hole.slots.clone()).chain(self.hole2.slots.clone()) {
                    if !self.ins.mesh.is_ghost(t) {
                        if !self.sse.is_empty() {
                            self.sse[t as usize] = self.scan(self.ins.mesh.corners(t)).1;
                        }
                        for c in self.ins.mesh.corners(t) {
                            self.touch(c);
                            self.enqueue(c);
                        }
                    }
                }
                return Ok(true);
            }
            let points = self.ins.rollback();
            while self.ins.kernel.len() > points {
                self.ins.kernel.pop();
            }
            self.ins.last = self.hole.slots[0];
        }
        Ok(false)
    }

    /// After a relocation's insertion: whether every refill triangle that failed was changed
    /// by it, every triangle it changed passes, and the squared errors of the region dropped
    /// below `before` (the star's, to which the triangles beyond the star that the insertion
    /// changed add theirs). The changed live triangles and their squared errors if so.
    fn judge_insertion(&mut self, failing_slots: &[u32], descent: Option<(usize, f64)>) -> Option<Vec<(u32, f64)>> {
        let (old_len, mut before) = descent.unwrap_or((0, f64::INFINITY));
        let mut touched = std::mem::take(&mut self.ins.touched);
        touched.sort_unstable();
        touched.dedup();
        let mut changed = Vec::with_capacity(touched.len());
        let mut ok = failing_slots.iter().all(|t| touched.binary_search(t).is_ok());
        if ok {
            let mut after = 0.0;
            if descent.is_some() {
                for (j, &slot) in self.hole.slots.iter().enumerate() {
                    if j < self.hole.refill.len() && touched.binary_search(&slot).is_err() {
                        after += self.hole_sse[j];
                    }
                }
            }
            for &t in &touched {
                if (t as usize) < old_len && !self.hole.slots.contains(&t) {
                    before += self.sse[t as usize];
                }
                if self.ins.mesh.is_ghost(t) {
                    continue;
                }
                let (w, sse) = self.scan(self.ins.mesh.corners(t));
                if w.sample != usize::MAX {
                    ok = false;
                    break;
                }
                after += sse;
                changed.push((t, sse));
            }
            ok &= after < before || std::env::var("TINFIT_DESCENT").is_ok_and(|v| v == "0");
        }
        self.ins.touched = touched;
        ok.then_some(changed)
    }
}

/// Compacts the mesh after the optimizer freed triangle slots, carrying the constraint flags.
pub fn compact(ins: &mut Inserter<IntKernel>) {
    let index = ins.mesh.compact();
    if !ins.fixed.is_empty() {
        let mut fixed = vec![false; ins.mesh.verts.len()];
        for (e, &on) in ins.fixed.iter().enumerate() {
            let to = index.get(e / 3).copied().unwrap_or(u32::MAX);
            if on && to != u32::MAX {
                fixed[3 * to as usize + e % 3] = true;
            }
        }
        ins.fixed = fixed;
    }
    for e in ins.out_edge.iter_mut() {
        if *e != u32::MAX {
            *e = 3 * index[triangle(*e) as usize] + *e % 3;
        }
    }
    ins.last = (0..ins.mesh.len() as u32).find(|&t| !ins.mesh.is_ghost(t)).unwrap_or(0);
}
