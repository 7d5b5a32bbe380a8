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
use crate::raster::{scan, Height, Raster, Test, Worst};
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
    /// Scratch: the hole being judged, the worst failing sample of each refill triangle.
    hole: Hole,
    worst: Vec<Worst>,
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
    let mut o = Optimizer { raster, ins, keep, test, hole: Hole::default(), worst: Vec::new(), queue: VecDeque::new(), queued: vec![false; n], moves: Moves::default() };
    o.keep.resize(n, false);
    for v in 0..n as u32 {
        o.enqueue(v);
    }
    o.drain()?;
    if level == Optimize::Relocate {
        for _ in 0..MAX_ROUNDS {
            o.moves.rounds += 1;
            let before = o.moves.removed;
            let live: Vec<u32> = (0..o.ins.kernel.len() as u32).filter(|&v| o.movable(v)).collect();
            for v in live {
                if o.movable(v) && o.relocate(v)? {
                    o.drain()?;
                }
            }
            if ((o.moves.removed - before) as f64) < ROUND_GAIN * live_count(o.ins) as f64 {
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
                self.ins.fill(&self.hole)?;
                self.moves.removed += 1;
                for i in 0..self.hole.polygon.len() {
                    self.enqueue(self.hole.polygon[i]);
                }
            }
        }
        Ok(())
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

    fn scan(&self, tri: [u32; 3]) -> Worst {
        scan(self.raster, self.corners(tri), self.test)
    }

    /// Whether the planned refill keeps every sample within the tolerance, taking the other
    /// diagonal of a tied (cocircular) pair where that mends a failing triangle. Stops at the
    /// first triangle nothing mends.
    fn judge_removal(&mut self) -> bool {
        let n = self.hole.refill.len();
        let mut passed = vec![false; n];
        for i in 0..n {
            if passed[i] {
                continue;
            }
            if self.scan(self.hole.refill[i]).sample == usize::MAX {
                passed[i] = true;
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
            if self.scan(s).sample == usize::MAX && self.scan(r).sample == usize::MAX {
                self.hole.refill[i] = s;
                self.hole.refill[j] = r;
                return Some(j);
            }
        }
        None
    }

    /// Tries to move vertex `v` to one of the worst samples of its hole; true if it moved.
    fn relocate(&mut self, v: u32) -> Result<bool> {
        if !self.plan(v)? {
            return Ok(false);
        }
        self.worst.clear();
        for i in 0..self.hole.refill.len() {
            let w = self.scan(self.hole.refill[i]);
            self.worst.push(w);
        }
        let mut failing: Vec<usize> = (0..self.worst.len()).filter(|&i| self.worst[i].sample != usize::MAX).collect();
        if failing.is_empty() {
            // Its removal passes now (a relocation nearby changed its hole): take it.
            self.ins.fill(&self.hole)?;
            self.moves.removed += 1;
            for i in 0..self.hole.polygon.len() {
                self.enqueue(self.hole.polygon[i]);
            }
            return Ok(true);
        }
        // Worst first; of equal errors the lower sample (a fixed order).
        failing.sort_by(|&i, &j| {
            let (a, b) = (self.worst[i], self.worst[j]);
            b.error.total_cmp(&a.error).then(a.sample.cmp(&b.sample))
        });
        let failing_slots: Vec<u32> = failing.iter().map(|&i| self.hole.slots[i]).collect();
        for &i in failing.iter().take(RELOCATE_CANDIDATES) {
            let s = self.worst[i].sample;
            let (x, y) = ((s % self.raster.width) as i64, (s / self.raster.width) as i64);
            self.ins.begin();
            self.ins.fill(&self.hole)?;
            let p = self.ins.kernel.push(x, y);
            self.ins.last = self.hole.slots[i];
            let kept = match self.ins.locate(p)? {
                Location::Vertex(_) => false,
                loc => {
                    self.ins.insert_at(p, loc)?;
                    self.insertion_passes(&failing_slots)
                }
            };
            if kept {
                self.ins.commit();
                self.moves.relocated += 1;
                self.keep.resize(self.ins.kernel.len(), false);
                // Retry the removals around the new vertex, and of the vertex itself.
                let mut h = self.ins.out_edge[p as usize];
                for _ in 0..self.ins.mesh.len() {
                    self.enqueue(self.ins.mesh.vert(next(h)));
                    h = self.ins.mesh.twin(prev(h));
                    if h == self.ins.out_edge[p as usize] {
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

    /// After a relocation's insertion: every refill triangle that failed was changed by it, and
    /// every triangle it changed passes.
    fn insertion_passes(&mut self, failing_slots: &[u32]) -> bool {
        let mut touched = std::mem::take(&mut self.ins.touched);
        touched.sort_unstable();
        touched.dedup();
        let ok = failing_slots.iter().all(|t| touched.binary_search(t).is_ok())
            && touched.iter().all(|&t| self.ins.mesh.is_ghost(t) || self.scan(self.ins.mesh.corners(t)).sample == usize::MAX);
        self.ins.touched = touched;
        ok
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
