//! The greedy loop: the TIN of a heightfield whose vertical error is within a tolerance.
//!
//! Start from the raster rectangle's four corners (and any given seed vertices); each triangle
//! keeps its worst sample (a raster scan); a max-priority queue of triangles yields the worst
//! of all; insert it with TRIBUILD's insertion and Lawson's swaps; rescan only the triangles
//! the insertion touched; repeat until the worst error is within the tolerance, or a vertex or
//! triangle budget is spent.
//!
//! The guarantee is decided without rounding doubts: a sample passes when its computed float64
//! error is within `tol` *and* its exact error is. The exact test (see [`crate::exact`]) runs
//! only for samples whose computed error lies within a rounding bound of `tol`; the others are
//! decided by the float64 value alone.

use crate::check;
use crate::error::{Error, Result};
use crate::insert::{Inserter, Location};
use crate::measure::finish;
use crate::mesh::{triangle, Mesh, GHOST};
use crate::optimize::{compact, optimize, Live, Moves, Optimize};
use crate::params::{Fit, Params, Phases, Progress, Stage, Stop};
use crate::predicates::{IntKernel, Kernel};
use crate::queue::Queue;
use crate::raster::{extent, for_each_sample, scan, scan_rows, Height, Raster, Sides, Test, Worst};

pub(crate) struct Refiner<'r, Z: Height> {
    raster: &'r Raster<'r, Z>,
    pub(crate) ins: Inserter<IntKernel>,
    queue: Queue,
    zmax: f64,
    /// Keys at or below the tolerance never leave the queue's floor.
    tol: f64,
    /// Sides whose samples are never inserted (tile borders, a block's seams).
    locked: Sides,
    /// Scan big triangles on several threads.
    parallel: bool,
    /// Scratch list of the triangles to rescan.
    batch: Vec<u32>,
    /// Vertices on the rectangle's boundary (Lemma 1's N_h): triangles = 2V − 2 − hull.
    hull: usize,
}

impl<'r, Z: Height> Refiner<'r, Z> {
    fn corners(&self, t: u32) -> [[i64; 2]; 3] {
        let [a, b, c] = self.ins.mesh.corners(t);
        let k = &self.ins.kernel;
        [k.get(a), k.get(b), k.get(c)]
    }

    /// Rescans triangle `t` (a ghost gets no key) and updates its queue entry.
    fn rescan(&mut self, t: u32) {
        let w = if self.ins.mesh.is_ghost(t) {
            Worst::NONE
        } else {
            let p = self.corners(t);
            scan(self.raster, p, self.test())
        };
        self.record(t, w);
    }

    /// The per-sample test of every triangle.
    fn test(&self) -> Test {
        Test { locked: self.locked, ..Test::new(self.tol, self.zmax, false) }
    }

    /// Stores triangle `t`'s worst failing sample and its queue key (just above `tol` for a
    /// sample that fails only exactly); a passing triangle leaves the queue.
    fn record(&mut self, t: u32, w: Worst) {
        // The sample to insert rides in the queue entry (u32: rasters below 2^32 samples).
        match w.sample {
            usize::MAX => self.queue.set(t, f64::NEG_INFINITY, self.tol, 0),
            s => self.queue.set(t, w.error.max(self.tol.next_up()), self.tol, s as u32),
        }
    }

    /// Scans many triangles at once, cutting big ones into bands of rows, on rayon's threads.
    /// Bands merge by [`Worst::worse`], which picks what one sequential scan would: the result
    /// does not depend on the thread count.
    fn rescan_parallel(&mut self, ts: &[u32]) {
        use rayon::prelude::*;
        let mut jobs: Vec<Band> = Vec::new();
        for (j, &t) in ts.iter().enumerate() {
            if self.ins.mesh.is_ghost(t) {
                continue;
            }
            let p = self.corners(t);
            let test = self.test();
            let (y0, y1, area) = extent(p);
            let bands = (area / BAND_SAMPLES).clamp(1, 64);
            let rows = (y1 - y0 + 1 + bands - 1) / bands;
            let mut y = y0;
            while y <= y1 {
                jobs.push((j, p, test, (y, (y + rows - 1).min(y1))));
                y += rows;
            }
        }
        let r = self.raster;
        let found: Vec<(usize, Worst)> = jobs.par_iter().map(|&(j, p, test, rows)| (j, scan_rows(r, p, test, rows))).collect();
        let mut worst = vec![Worst::NONE; ts.len()];
        for (j, w) in found {
            worst[j] = worst[j].worse(w);
        }
        for (&t, &w) in ts.iter().zip(&worst) {
            self.record(t, w);
        }
    }

    /// Inserts grid point (x, y), starting TRIFIND at `near`; returns whether it was new.
    fn insert(&mut self, x: i64, y: i64, near: u32) -> Result<bool> {
        let before = self.ins.kernel.len();
        Ok(self.insert_vertex(x, y, near)? as usize >= before)
    }

    /// Inserts grid point (x, y) unless it is a vertex already; returns its vertex either way.
    fn insert_vertex(&mut self, x: i64, y: i64, near: u32) -> Result<u32> {
        let p = self.ins.kernel.push(x, y);
        self.ins.last = near;
        match self.ins.locate(p)? {
            Location::Vertex(e) => {
                self.ins.kernel.pop();
                Ok(self.ins.mesh.vert(e))
            }
            loc => {
                // A split of a boundary edge (its twin a ghost) adds a vertex to the hull.
                if let Location::Edge(e) = loc {
                    self.hull += self.ins.mesh.is_ghost(triangle(self.ins.mesh.twin(e))) as usize;
                }
                self.ins.insert_at(p, loc)?;
                Ok(p)
            }
        }
    }

    /// Rescans every triangle the last insertion created or changed, once each; in bands on
    /// all threads when `area` (the bounding box of the triangle that was split: the new ones
    /// cover it) is big enough to pay for it. Banded or not, the results are the same.
    fn rescan_touched(&mut self, area: i64) {
        let touched = std::mem::take(&mut self.ins.touched);
        let mut unique = std::mem::take(&mut self.batch);
        // The list is short (a split plus a few swaps): dedupe it against the entries kept so
        // far with a branch-free fold (an early exit mispredicts); every entry is written, and
        // kept (the length advances) only on its first sighting.
        unique.clear();
        unique.resize(touched.len(), 0);
        let mut n = 0;
        for &t in &touched {
            let seen = unique[..n].iter().fold(false, |seen, &u| seen | (u == t));
            unique[n] = t;
            n += !seen as usize;
        }
        unique.truncate(n);
        if self.parallel && area >= PARALLEL_SAMPLES {
            self.rescan_parallel(&unique);
        } else {
            for &t in &unique {
                self.rescan(t);
            }
        }
        self.ins.touched = touched;
        self.batch = unique;
    }
}

/// One parallel scan job: (index in the batch, triangle corners, test, rows).
type Band = (usize, [[i64; 2]; 3], Test, (i64, i64));

/// Insertions between two updates of the live progress counters.
const PROGRESS_STEP: u32 = 1024;

/// Rescans covering fewer samples than this run on one thread (dispatch would cost more).
const PARALLEL_SAMPLES: i64 = 1 << 13;
/// Samples per band when a big triangle is cut into rows for parallel scanning.
const BAND_SAMPLES: i64 = 1 << 12;

/// The largest height magnitude of the raster (it bounds every computed error's rounding).
pub(crate) fn height_bound<Z: Height>(raster: &Raster<Z>) -> f64 {
    // (Heights are finite: Raster::new checked. A plain compare, unlike f64::max, vectorises.)
    raster.z.iter().fold(0.0f64, |m, v| {
        let a = v.to_f64().abs();
        if a > m {
            a
        } else {
            m
        }
    })
}

impl<'r, Z: Height> Refiner<'r, Z> {
    /// A refiner of `raster` on the triangulation of its rectangle's four corners.
    pub(crate) fn new(raster: &'r Raster<'r, Z>, zmax: f64, tol: f64, locked: Sides, parallel: bool) -> Self {
        let (w, h) = (raster.width as i64, raster.height as i64);
        let mut kernel = IntKernel::with_capacity(1024);
        for [x, y] in [[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]] {
            kernel.push(x, y);
        }
        Refiner::from_mesh(raster, Inserter::new(kernel, Mesh::from_quad(0, 1, 2, 3)), zmax, tol, locked, parallel, 4)
    }

    /// A refiner of `raster` on a given triangulation of its rectangle (`hull`: its vertices on
    /// the rectangle's boundary).
    pub(crate) fn from_mesh(raster: &'r Raster<'r, Z>, ins: Inserter<IntKernel>, zmax: f64, tol: f64, locked: Sides, parallel: bool, hull: usize) -> Self {
        Refiner { raster, ins, queue: Queue::default(), zmax, tol, locked, parallel, batch: Vec::new(), hull }
    }

    /// Inserts the seed vertices, then the segments between them as constrained edges; returns
    /// the seeds' vertices.
    pub(crate) fn seed(&mut self, seeds: &[[u32; 2]], segments: &[[u32; 2]]) -> Result<Vec<u32>> {
        check_features(seeds, segments, self.raster.width, self.raster.height)?;
        let mut seed_vertex = Vec::with_capacity(seeds.len());
        for &[x, y] in seeds {
            let near = self.ins.last;
            seed_vertex.push(self.insert_vertex(x as i64, y as i64, near)?);
        }
        // Segments go in after every seed (see `constrain`: TRIFIND wants a Delaunay mesh).
        for &[i, j] in segments {
            self.ins.insert_segment(seed_vertex[i as usize], seed_vertex[j as usize])?;
        }
        Ok(seed_vertex)
    }

    /// Scans every triangle (on all threads when parallel: the same result).
    pub(crate) fn rescan_all(&mut self) {
        let all: Vec<u32> = (0..self.ins.mesh.len() as u32).collect();
        self.rescan_some(&all);
    }

    /// Scans the triangles `ts` (each once).
    pub(crate) fn rescan_some(&mut self, ts: &[u32]) {
        if self.parallel {
            self.rescan_parallel(ts);
        } else {
            for &t in ts {
                self.rescan(t);
            }
        }
    }

    /// The greedy loop: inserts the worst sample until the tolerance or a budget stops it;
    /// returns why it stopped and the worst error it left (the key on top of the queue).
    pub(crate) fn greedy(&mut self, params: &Params) -> Result<(Stop, f64)> {
        let width = self.raster.width;
        let mut round = 0u32;
        let cancelled = || params.progress.as_deref().is_some_and(Progress::cancelled);
        let stopped = loop {
            if cancelled() {
                return Err(Error::Cancelled);
            }
            let Some((t, key, sample)) = self.queue.peek() else { break (Stop::Tolerance, params.tol) };
            if key <= params.tol {
                break (Stop::Tolerance, params.tol);
            }
            let vertices = self.ins.kernel.len();
            if params.max_vertices.is_some_and(|m| vertices >= m) {
                break (Stop::MaxVertices, key);
            }
            let triangles = 2 * vertices - 2 - self.hull;
            if params.max_triangles.is_some_and(|m| triangles + 2 > m) {
                break (Stop::MaxTriangles, key);
            }
            let s = sample as usize;
            let (x, y) = ((s % width) as i64, (s / width) as i64);
            let area = if self.parallel { extent(self.corners(t)).2 } else { 0 };
            if !self.insert(x, y, t)? {
                return Err(Error::Internal { function: "refine", detail: format!("sample ({x}, {y}) is already a vertex") });
            }
            round = round.wrapping_add(1);
            self.rescan_touched(area);
            if let Some(p) = params.progress.as_deref().filter(|_| round.is_multiple_of(PROGRESS_STEP)) {
                use std::sync::atomic::Ordering::Relaxed;
                p.vertices.fetch_add(PROGRESS_STEP as u64, Relaxed);
                p.worst_error_bits.store(key.to_bits(), Relaxed);
            }
        };
        // The insertions since the counter's last step, so that it ends exact.
        if let Some(p) = params.progress.as_deref() {
            p.vertices.fetch_add((round % PROGRESS_STEP) as u64, std::sync::atomic::Ordering::Relaxed);
        }
        Ok(stopped)
    }

    /// The optimizer after the greedy loop at `params.optimize` (nothing for `Optimize::None`).
    /// Never moved: the rectangle's corners, `fixed` (the seeds), and the vertices of the
    /// locked sides. `candidates`: the vertices to try (all when `None`).
    pub(crate) fn optimize(&mut self, params: &Params, achieved: f64, fixed: &[u32], candidates: Option<&[bool]>) -> Result<Moves> {
        self.optimize_at(params.optimize, params, achieved, fixed, candidates)
    }

    /// [`Self::optimize`] at `level`.
    pub(crate) fn optimize_at(&mut self, level: Optimize, params: &Params, achieved: f64, fixed: &[u32], candidates: Option<&[bool]>) -> Result<Moves> {
        if level == Optimize::None {
            return Ok(Moves::default());
        }
        let (w1, h1) = (self.raster.width as i64 - 1, self.raster.height as i64 - 1);
        // The queue is the greedy loop's: free it before the optimizer's own state grows.
        self.queue = Queue::default();
        let mut keep = vec![false; self.ins.kernel.len()];
        keep[..4].fill(true);
        for &v in fixed {
            keep[v as usize] = true;
        }
        if self.locked.any() {
            for (v, kept) in keep.iter_mut().enumerate() {
                let [x, y] = self.ins.kernel.get(v as u32);
                *kept |= self.locked.holds(x, y, w1, h1);
            }
        }
        // A budget stop keeps the error it achieved: the optimizer works to that, not to tol.
        let test = Test { tol: achieved.max(params.tol), ..self.test() };
        let progress = params.progress.as_deref();
        if let Some(p) = progress {
            p.reach(Stage::Optimize);
        }
        let live = Live { cancel: progress.map(|p| &p.cancel), removals: progress.map(|p| &p.removed) };
        let moves = optimize(self.raster, &mut self.ins, keep, test, level, candidates, live)?;
        if candidates.is_none() {
            // (A few moves leave a few dead slots, which the final measurement skips.)
            compact(&mut self.ins);
        }
        Ok(moves)
    }

    /// The checks and the final measurement, and the report with its phases.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn conclude(
        mut self,
        params: &Params,
        stop: Stop,
        valid_samples: usize,
        greedy_vertices: usize,
        moves: Moves,
        started: std::time::Instant,
        greedy_seconds: f64,
        optimize_seconds: f64,
    ) -> Result<Fit> {
        if params.progress.as_deref().is_some_and(Progress::cancelled) {
            return Err(Error::Cancelled);
        }
        if let Some(p) = params.progress.as_deref() {
            p.reach(Stage::Measure);
        }
        if params.strict {
            // (The checker wants no dead slots: a pass over a few candidates leaves some.)
            compact(&mut self.ins);
            check::check_constrained(&self.ins.mesh, &self.ins.kernel, &self.ins.fixed)?;
        }
        let exact_at_tol = stop == Stop::Tolerance && !self.locked.any();
        let Refiner { raster, ins, parallel, tol, queue, batch, .. } = self;
        // (The greedy loop's queue and scratch go before the output is built.)
        drop((queue, batch));
        let mut fit = finish(raster, ins, parallel, tol, exact_at_tol, stop, valid_samples);
        fit.report.greedy_vertices = if params.optimize == Optimize::None { fit.report.vertices } else { greedy_vertices };
        fit.report.moves = moves;
        let measure = started.elapsed().as_secs_f64() - greedy_seconds - optimize_seconds;
        fit.report.seconds = Phases { greedy: greedy_seconds, optimize: optimize_seconds, measure };
        Ok(fit)
    }
}

/// The one-line errors for seeds outside a `width × height` raster and for segments whose ends
/// are not seeds (one loop and the blocks check the same way).
pub(crate) fn check_features(seeds: &[[u32; 2]], segments: &[[u32; 2]], width: usize, height: usize) -> Result<()> {
    if let Some(&[x, y]) = seeds.iter().find(|&&[x, y]| x as usize >= width || y as usize >= height) {
        return Err(Error::Parameter(format!("seed vertex ({x}, {y}) lies outside the {height}×{width} raster")));
    }
    let n = seeds.len();
    if let Some(&[i, j]) = segments.iter().find(|&&[i, j]| i as usize >= n || j as usize >= n) {
        return Err(Error::Parameter(format!("segment ({i}, {j}): expected indices below {n} (the seeds)")));
    }
    Ok(())
}

/// The vertices the output of the mesh as it stands would have: [`finish`] drops the triangles
/// that cover no valid sample, and with them the vertices no other triangle uses.
pub(crate) fn output_vertices<Z: Height>(raster: &Raster<Z>, ins: &Inserter<IntKernel>) -> usize {
    if raster.valid.is_none() {
        return ins.kernel.len();
    }
    let at = |[x, y]: [i64; 2]| y as usize * raster.width + x as usize;
    let mut used = vec![false; ins.kernel.len()];
    for t in 0..ins.mesh.len() as u32 {
        let c = ins.mesh.corners(t);
        if c.contains(&GHOST) {
            continue;
        }
        let p = c.map(|v| ins.kernel.get(v));
        let mut covers = p.iter().any(|&q| raster.is_valid(at(q)));
        if !covers {
            for_each_sample(raster, p, |i, _, _, _, _, _| covers |= raster.is_valid(i));
        }
        if covers {
            c.iter().for_each(|&v| used[v as usize] = true);
        }
    }
    used.iter().filter(|&&u| u).count()
}
