//! After the greedy fit: fewer vertices at the same guaranteed error, the TIN still Delaunay.
//!
//! Two kinds of local move, each a transaction that is kept only if every valid sample under
//! the triangles it changed passes the refinement's own test (computed float64 error within
//! the tolerance *and* exact error within it, see [`crate::raster::scan`]):
//!
//! * **remove** a vertex: its hole is refilled with the Delaunay triangulation of its link
//!   ([`crate::remove`]); where the refill has cocircular (tied) diagonals, a failing triangle
//!   may take the other diagonal instead, which is just as Delaunay;
//! * **relocate** a vertex: remove it and insert instead the worst sample (other than its own)
//!   of one of the failing triangles of its refill (by TRIBUILD's insertion and Lawson's swaps,
//!   which may reach beyond the hole); the vertex count stays, but the neighbourhood may then
//!   lose a vertex.
//!
//! [`Optimize::Remove`] removes vertices until none can go (a vertex whose removal was kept
//! puts its link's vertices back on the list), in raster order. [`Optimize::Relocate`] then runs
//! rounds: try to relocate each vertex whose star changed since its last try, and after every
//! relocation retry the removals nearby; stop when a round removes less than [`ROUND_GAIN`] of
//! the vertices, or after [`MAX_ROUNDS`] (the gains of later rounds fall while each costs
//! about as much as the one before; see [`ROUND_GAIN`]).
//!
//! The corners, the seeds (feature vertices, tile borders) and vertices with a constrained
//! edge never move, and with a locked border no border vertex does. The order of moves is a
//! fixed function of the mesh (raster order, then first-in first-out), so the result does not
//! depend on the thread count.

use std::collections::VecDeque;

use crate::error::{Error, Result};
use crate::insert::{Inserter, Location};
use crate::mesh::{next, prev, triangle};
use crate::predicates::{IntKernel, Kernel};
use crate::raster::{sample_fails, scan, Height, Raster, Test, Worst};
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

/// Relocation rounds stop once a round removes fewer than this fraction of the vertices, and
/// after `MAX_ROUNDS` rounds at most. Measured (fBm 1025² and 2049², jacksboro): at 1 % of the
/// relief the rounds' gains fall fast (8, 2, 0.7, 0.3 %), at 2 % slowly (18, 6, 3, 2, 1.3, 0.9,
/// 0.7 %…). Stopping below 1 % ends the 1 % cells after three rounds and lets the 2 % cells
/// go on to six; below 0.5 %, the 1 % cells gained 0.1–0.3 % more for 1.3–1.5× the time.
/// Relocations that remove nothing are kept: forbidding them (a relocation kept only if a
/// removal follows) halves the time but ends 2–3 % higher.
pub const ROUND_GAIN: f64 = 0.01;
pub const MAX_ROUNDS: usize = 8;
/// The failing refill triangles whose worst sample is tried as the relocated vertex (measured:
/// 4 instead of 2 gains 0.5–1 % of the vertices for 5 % more time; a candidate that cannot
/// reach every failing triangle costs one in-circle test per triangle, not a transaction).
const RELOCATE_CANDIDATES: usize = 4;

/// What other threads see of a running optimizer: `cancel`, set by one of them to stop it
/// (checked once per vertex tried; [`Error::Cancelled`]), and `removals`, which it increments
/// at every kept removal (a live display).
#[derive(Clone, Copy, Default)]
pub struct Live<'a> {
    pub cancel: Option<&'a std::sync::atomic::AtomicBool>,
    pub removals: Option<&'a std::sync::atomic::AtomicU64>,
}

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
    /// Scratch: the hole being judged, the worst failing sample of each refill triangle, and
    /// which refill triangles passed.
    hole: Hole,
    worst: Vec<Worst>,
    passed: Vec<bool>,
    /// Per vertex: its star changed since its last relocation was tried.
    dirty: Vec<bool>,
    /// Vertices whose removal is to be tried, first in first out.
    queue: VecDeque<u32>,
    queued: Vec<bool>,
    moves: Moves,
    cancel: Option<&'a std::sync::atomic::AtomicBool>,
    /// Counts the kept removals as they happen (a progress display reads it), if given.
    removals: Option<&'a std::sync::atomic::AtomicU64>,
}

/// Optimizes the triangulation `ins` of `raster` in place: every move keeps every valid sample
/// within `test.tol`. `keep[v]`: vertex v never moves (vertices beyond `keep` may).
/// `candidates[v]`: the vertices tried first (all when `None`; the moves then spread from them).
/// `live`: the other threads' view (see [`Live`]).
pub fn optimize<'a, Z: Height>(
    raster: &Raster<Z>,
    ins: &mut Inserter<IntKernel>,
    keep: Vec<bool>,
    test: Test,
    level: Optimize,
    candidates: Option<&[bool]>,
    live: Live<'a>,
) -> Result<Moves> {
    if level == Optimize::None {
        return Ok(Moves::default());
    }
    // Out-edges (a half-edge leaving each vertex) are kept current by the constraint
    // machinery: switch it on (no edge is flagged by this alone).
    ins.enable_constraints();
    if candidates.is_none() {
        // (For a few candidates the walk is short: sorting the whole mesh would cost more.)
        sort_triangles(ins, raster.height);
    }
    let n = ins.kernel.len();
    let mut o = Optimizer {
        raster,
        ins,
        keep,
        test,
        hole: Hole::default(),
        worst: Vec::new(),
        passed: Vec::new(),
        dirty: (0..n).map(|v| candidates.is_none_or(|c| c.get(v).copied().unwrap_or(true))).collect(),
        queue: VecDeque::new(),
        queued: vec![false; n],
        moves: Moves::default(),
        cancel: live.cancel,
        removals: live.removals,
    };
    o.keep.resize(n, false);
    for v in o.in_raster_order(|o, v| o.dirty[v as usize]) {
        o.enqueue(v);
    }
    o.drain()?;
    if level == Optimize::Relocate {
        for _ in 0..MAX_ROUNDS {
            let candidates = o.in_raster_order(|o, v| o.dirty[v as usize]);
            if candidates.is_empty() {
                break;
            }
            o.moves.rounds += 1;
            let before = o.moves.removed;
            for v in candidates {
                o.check_cancel()?;
                if o.movable(v) && o.dirty[v as usize] && o.relocate(v)? {
                    o.drain()?;
                }
            }
            let live = o.ins.out_edge.iter().filter(|&&e| e != u32::MAX).count();
            if ((o.moves.removed - before) as f64) < ROUND_GAIN * live as f64 {
                break;
            }
        }
    }
    Ok(o.moves)
}

impl<Z: Height> Optimizer<'_, '_, Z> {
    /// The movable vertices that pass `filter`, in raster order: consecutive stars share
    /// triangles, which then come from the cache.
    fn in_raster_order(&self, filter: impl Fn(&Self, u32) -> bool) -> Vec<u32> {
        let mut order: Vec<u32> = (0..self.ins.kernel.len() as u32).filter(|&v| self.movable(v) && filter(self, v)).collect();
        order.sort_unstable_by_key(|&v| {
            let [x, y] = self.ins.kernel.get(v);
            (y, x)
        });
        order
    }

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

    /// Vertex `v`'s star changed: its relocation is worth trying again.
    fn touch(&mut self, v: u32) {
        if let Some(d) = self.dirty.get_mut(v as usize) {
            *d = true;
        }
    }

    fn check_cancel(&self) -> Result<()> {
        match self.cancel {
            Some(c) if c.load(std::sync::atomic::Ordering::Relaxed) => Err(Error::Cancelled),
            _ => Ok(()),
        }
    }

    /// Tries the removals on the list until it is empty.
    fn drain(&mut self) -> Result<()> {
        while let Some(v) = self.queue.pop_front() {
            self.check_cancel()?;
            self.queued[v as usize] = false;
            if self.movable(v) && self.plan_unless_hopeless(v)? && self.judge_removal() {
                self.fill_hole()?;
            }
        }
        Ok(())
    }

    /// Plans the removal of `v` into `self.hole`; false if `v` may not go.
    fn plan(&mut self, v: u32) -> Result<bool> {
        let out = self.ins.out_edge[v as usize];
        self.ins.hole(v, out, &mut self.hole)
    }

    /// Plans the removal of `v` unless its link alone condemns it: every refill interpolates
    /// the link's heights, so a vertex standing more than tol above (or below) all of its
    /// neighbours cannot go. (A wrong "cannot" only keeps a vertex: rounding is harmless here.)
    fn plan_unless_hopeless(&mut self, v: u32) -> Result<bool> {
        let out = self.ins.out_edge[v as usize];
        if !self.ins.star(v, out, &mut self.hole)? {
            return Ok(false);
        }
        let [x, y] = self.ins.kernel.get(v);
        let i = y as usize * self.raster.width + x as usize;
        if self.raster.is_valid(i) {
            let z = self.raster.z[i].to_f64();
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for &p in &self.hole.polygon {
                let [px, py] = self.ins.kernel.get(p);
                let zp = self.raster.at(px, py);
                lo = lo.min(zp);
                hi = hi.max(zp);
            }
            if z - hi > self.test.tol || lo - z > self.test.tol {
                return Ok(false);
            }
        }
        self.ins.refill(&mut self.hole)?;
        Ok(true)
    }

    /// Writes the planned hole and puts the link's vertices on the removal list.
    fn fill_hole(&mut self) -> Result<()> {
        self.ins.fill(&self.hole)?;
        self.moves.removed += 1;
        if let Some(c) = self.removals {
            c.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        for i in 0..self.hole.polygon.len() {
            let p = self.hole.polygon[i];
            self.touch(p);
            self.enqueue(p);
        }
        Ok(())
    }

    fn corners(&self, tri: [u32; 3]) -> [[i64; 2]; 3] {
        let k = &self.ins.kernel;
        [k.get(tri[0]), k.get(tri[1]), k.get(tri[2])]
    }

    /// The worst failing sample of triangle `tri` (`Worst::NONE` if it passes).
    fn scan(&self, tri: [u32; 3]) -> Worst {
        scan(self.raster, self.corners(tri), self.test)
    }

    /// Whether the planned refill keeps every sample within the tolerance, taking the other
    /// diagonal of a tied (cocircular) pair where that mends a failing triangle. Stops at the
    /// first triangle nothing mends.
    fn judge_removal(&mut self) -> bool {
        let n = self.hole.refill.len();
        // First the removed vertex's own sample, the likeliest to fail: one test, not a scan.
        // (Should it fail only on one side of a tied diagonal, the full judgement decides.)
        let [x, y] = self.ins.kernel.get(self.hole.vertex);
        let k = &self.ins.kernel;
        let v = self.hole.vertex;
        let holder = self.hole.refill.iter().position(|t| k.orient(t[0], t[1], v) >= 0 && k.orient(t[1], t[2], v) >= 0 && k.orient(t[2], t[0], v) >= 0);
        if let Some(t) = holder {
            let p = self.corners(self.hole.refill[t]);
            if sample_fails(self.raster, p, x, y, self.test) && !self.has_tied_diagonal(t) {
                return false;
            }
        }
        self.passed.clear();
        self.passed.resize(n, false);
        for i in 0..n {
            if self.passed[i] {
                continue;
            }
            if self.scan(self.hole.refill[i]).sample == usize::MAX {
                self.passed[i] = true;
                continue;
            }
            match self.mend_by_tie(i) {
                Some(j) => {
                    self.passed[i] = true;
                    self.passed[j] = true;
                }
                None => return false,
            }
        }
        true
    }

    /// The refill triangle j across a cocircular (tied) diagonal of refill triangle `i`, and
    /// the corners (a, b, c) of `i` with a→b that diagonal and d the apex of j.
    fn tied_neighbour(&self, i: usize, from: usize) -> Option<(usize, [u32; 4])> {
        (from..self.hole.refill.len()).find_map(|j| {
            let k = if j == i { None } else { self.hole.shared_diagonal(i, j) }?;
            let t = self.hole.refill[i];
            let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            let d = self.hole.refill[j].iter().copied().find(|&x| x != a && x != b)?;
            (self.ins.kernel.incircle(a, b, c, d) == 0).then_some((j, [a, b, c, d]))
        })
    }

    fn has_tied_diagonal(&self, i: usize) -> bool {
        self.tied_neighbour(i, 0).is_some()
    }

    /// Refill triangle `i` fails: if it shares a cocircular diagonal with another refill
    /// triangle j and both triangles of the other diagonal pass, take them; returns j.
    fn mend_by_tie(&mut self, i: usize) -> Option<usize> {
        let mut from = 0;
        while let Some((j, [a, b, c, d])) = self.tied_neighbour(i, from) {
            from = j + 1;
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

    /// Tries to move vertex `v` to the worst sample of one of the failing triangles of its
    /// refill (the worst first): kept if every sample stays within the tolerance. True if it
    /// moved (or could simply go).
    fn relocate(&mut self, v: u32) -> Result<bool> {
        self.dirty[v as usize] = false;
        if !self.plan(v)? {
            return Ok(false);
        }
        let n = self.hole.refill.len();
        self.worst.clear();
        for i in 0..n {
            let w = self.scan(self.hole.refill[i]);
            self.worst.push(w);
        }
        let mut failing: Vec<usize> = (0..n).filter(|&i| self.worst[i].sample != usize::MAX).collect();
        if failing.is_empty() {
            // Its removal passes now (a relocation nearby changed its hole): take it.
            return self.fill_hole().map(|_| true);
        }
        let failing_slots: Vec<u32> = failing.iter().map(|&i| self.hole.slots[i]).collect();
        let failing_all = failing.clone();
        // The candidates: each failing triangle's worst sample other than v's own (v back
        // where it was only rebuilds its star).
        let [vx, vy] = self.ins.kernel.get(v);
        let own = vy as usize * self.raster.width + vx as usize;
        for &i in &failing {
            if self.worst[i].sample == own {
                let test = Test { exclude: own, ..self.test };
                self.worst[i] = scan(self.raster, self.corners(self.hole.refill[i]), test);
            }
        }
        failing.retain(|&i| self.worst[i].sample != usize::MAX);
        // Worst first; of equal errors the lower sample (a fixed order).
        failing.sort_by(|&i, &j| {
            let (a, b) = (self.worst[i], self.worst[j]);
            b.error.total_cmp(&a.error).then(a.sample.cmp(&b.sample))
        });
        for &i in failing.iter().take(RELOCATE_CANDIDATES) {
            let s = self.worst[i].sample;
            let (x, y) = ((s % self.raster.width) as i64, (s / self.raster.width) as i64);
            // The insertion changes only the triangles whose circumcircle holds p (and the one
            // holding it): a failing refill triangle beyond them would still fail.
            let p = self.ins.kernel.push(x, y);
            let k = &self.ins.kernel;
            let reaches = |t: [u32; 3]| {
                k.incircle(t[0], t[1], t[2], p) > 0 || (k.orient(t[0], t[1], p) >= 0 && k.orient(t[1], t[2], p) >= 0 && k.orient(t[2], t[0], p) >= 0)
            };
            if !failing_all.iter().all(|&j| reaches(self.hole.refill[j])) {
                self.ins.kernel.pop();
                continue;
            }
            self.ins.begin();
            let tried = self.try_relocation(p, self.hole.slots[i], &failing_slots);
            let kept = match tried {
                Ok(kept) => kept,
                Err(e) => {
                    self.undo_relocation();
                    return Err(e);
                }
            };
            if kept {
                self.ins.commit();
                self.moves.relocated += 1;
                self.keep.resize(self.ins.kernel.len(), false);
                self.dirty.resize(self.ins.kernel.len(), false);
                let touched = std::mem::take(&mut self.ins.touched);
                for &t in &touched {
                    if !self.ins.mesh.is_ghost(t) {
                        for c in self.ins.mesh.corners(t) {
                            self.touch(c);
                        }
                    }
                }
                self.ins.touched = touched;
                for i in 0..self.hole.polygon.len() {
                    self.touch(self.hole.polygon[i]);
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
            self.undo_relocation();
        }
        Ok(false)
    }

    /// Within an open change: removes the hole's vertex and inserts point `p` (in refill slot
    /// `slot`); whether the result passes (see [`Self::insertion_passes`]).
    fn try_relocation(&mut self, p: u32, slot: u32, failing_slots: &[u32]) -> Result<bool> {
        self.ins.fill(&self.hole)?;
        self.ins.last = slot;
        match self.ins.locate(p)? {
            Location::Vertex(_) => Ok(false),
            loc => {
                self.ins.insert_at(p, loc)?;
                Ok(self.insertion_passes(failing_slots))
            }
        }
    }

    /// Takes back an open relocation: the mesh as it was, the new point gone.
    fn undo_relocation(&mut self) {
        let points = self.ins.rollback();
        while self.ins.kernel.len() > points {
            self.ins.kernel.pop();
        }
        self.ins.last = self.hole.slots[0];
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
    let index = ins.mesh.compaction();
    let kept = index.iter().zip(0..).filter(|&(_, t)| !ins.mesh.is_dead(t)).count();
    renumber(ins, index, kept);
}

/// Renumbers the triangles by the row of their lowest corner (ghosts, then dead slots, last),
/// so that neighbours in the raster are neighbours in memory: the greedy loop creates them in
/// the order of their errors, scattered, and the optimizer's walk over the raster then misses
/// the cache. A counting sort, stable within a row: one number per triangle of extra memory.
pub fn sort_triangles(ins: &mut Inserter<IntKernel>, height: usize) {
    let m = &ins.mesh;
    let k = &ins.kernel;
    let (ghosts, dead) = (height, height + 1);
    let bucket = |t: u32| -> usize {
        if m.is_dead(t) {
            return dead;
        }
        let c = m.corners(t);
        if c.contains(&crate::mesh::GHOST) {
            return ghosts;
        }
        c.iter().map(|&v| k.get(v)[1] as usize).min().unwrap_or(0)
    };
    let mut start = vec![0u32; height + 3];
    for t in 0..m.len() as u32 {
        start[bucket(t) + 1] += 1;
    }
    for b in 0..height + 2 {
        start[b + 1] += start[b];
    }
    let kept = start[dead] as usize;
    let index: Vec<u32> = (0..m.len() as u32)
        .map(|t| {
            let b = bucket(t);
            start[b] += 1;
            start[b] - 1
        })
        .collect();
    renumber(ins, index, kept);
}

/// Moves the triangles to `index` (see [`Mesh::renumber`]), keeping the first `kept`, and the
/// constraint flags and out-edges along.
fn renumber(ins: &mut Inserter<IntKernel>, mut index: Vec<u32>, kept: usize) {
    for e in ins.out_edge.iter_mut() {
        if *e != u32::MAX {
            *e = 3 * index[triangle(*e) as usize] + *e % 3;
        }
    }
    let fixed = &mut ins.fixed;
    let has_flags = !fixed.is_empty();
    if has_flags {
        fixed.resize(ins.mesh.verts.len(), false);
    }
    ins.mesh.renumber(&mut index, kept, |a, b| {
        if has_flags {
            for k in 0..3 {
                fixed.swap(3 * a + k, 3 * b + k);
            }
        }
    });
    if has_flags {
        fixed.truncate(3 * kept);
    }
    ins.last = (0..ins.mesh.len() as u32).find(|&t| !ins.mesh.is_ghost(t)).unwrap_or(0);
}
