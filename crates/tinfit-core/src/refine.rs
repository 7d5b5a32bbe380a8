//! Greedy refinement: the TIN of a heightfield whose vertical error is within a tolerance.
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
use crate::mesh::{next, triangle, Mesh, GHOST};
use crate::optimize::{compact, optimize, Moves, Optimize};
use crate::predicates::{IntKernel, Kernel};
use crate::queue::Queue;
use crate::raster::{doubled_area, extent, for_each_sample, lone_midpoint, scan, scan_rows, Height, Raster, Sides, Test, Worst};

/// Stop rules and options, one struct (keys = the Python keywords = the CLI flags).
#[derive(Clone, Debug)]
pub struct Params {
    pub tol: f64,
    pub max_vertices: Option<usize>,
    pub max_triangles: Option<usize>,
    /// Never insert a sample of the outer rows and columns (tile borders are decided apart).
    pub lock_border: bool,
    /// Grid vertices inserted before refinement (e.g. a tile's border vertices).
    pub seeds: Vec<[u32; 2]>,
    /// Segments between seeds (pairs of indices into `seeds`) that the TIN keeps as chains of
    /// its edges (Section 4.4's ridge lines). They must not cross one another.
    pub segments: Vec<[u32; 2]>,
    /// Run the invariant checker at the end.
    pub strict: bool,
    /// Live counters for a progress display (read from another thread).
    pub progress: Option<std::sync::Arc<Progress>>,
    /// Threads for scanning big triangles: `Some(1)` runs on the caller's thread only; `None`
    /// uses rayon's pool. The TIN is the same either way.
    pub threads: Option<usize>,
    /// What the optimizer does after the greedy fit (see [`crate::optimize`]).
    pub optimize: Optimize,
}

/// Live progress of a refinement: vertices so far and the current worst error (as f64 bits),
/// and a flag another thread sets to stop it (the greedy loop and the optimizer's loops check
/// it once per step and return [`Error::Cancelled`]).
#[derive(Debug, Default)]
pub struct Progress {
    pub vertices: std::sync::atomic::AtomicU64,
    pub worst_error_bits: std::sync::atomic::AtomicU64,
    pub cancel: std::sync::atomic::AtomicBool,
}

impl Progress {
    pub fn worst_error(&self) -> f64 {
        f64::from_bits(self.worst_error_bits.load(std::sync::atomic::Ordering::Relaxed))
    }

    pub fn cancelled(&self) -> bool {
        self.cancel.load(std::sync::atomic::Ordering::Relaxed)
    }
}

impl Params {
    pub fn new(tol: f64) -> Self {
        Params {
            tol,
            max_vertices: None,
            max_triangles: None,
            lock_border: false,
            seeds: Vec::new(),
            segments: Vec::new(),
            strict: false,
            progress: None,
            threads: None,
            optimize: Optimize::None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// Every valid sample is within the tolerance.
    Tolerance,
    MaxVertices,
    MaxTriangles,
}

impl Stop {
    pub fn as_str(self) -> &'static str {
        match self {
            Stop::Tolerance => "tolerance",
            Stop::MaxVertices => "max_vertices",
            Stop::MaxTriangles => "max_triangles",
        }
    }
}

#[derive(Clone, Debug)]
pub struct Report {
    pub vertices: usize,
    pub triangles: usize,
    /// Largest |z − TIN| over the valid samples, in float64; when the tolerance stopped the
    /// refinement, at most `tol` (the exact errors all are; a tie may round an ulp above).
    pub max_error: f64,
    pub rms_error: f64,
    pub valid_samples: usize,
    pub stop: Stop,
    pub swaps: u64,
    /// Vertices of the greedy TIN, before the optimizer.
    pub greedy_vertices: usize,
    pub moves: Moves,
    /// Seconds of each phase: the greedy refinement, the optimizer, the final measurement.
    pub seconds: Phases,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Phases {
    pub greedy: f64,
    pub optimize: f64,
    pub measure: f64,
}

/// A fitted TIN in grid coordinates: vertex (x = column, y = row) pairs and triangles that are
/// counter-clockwise in (x, y) — clockwise on a map, where y grows northwards.
#[derive(Clone, Debug)]
pub struct Fit {
    pub points: Vec<[u32; 2]>,
    pub triangles: Vec<[u32; 3]>,
    /// The constrained edges (pairs of indices into `points`): the segments, split where
    /// vertices fell on them.
    pub constrained: Vec<[u32; 2]>,
    pub report: Report,
}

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

/// Triangles per chunk of the final error measurement.
const FINISH_CHUNK: usize = 1 << 12;

/// Whether triangle `p` is the one that counts sample (x, y) of its closed area in the final
/// figures, so that each sample counts once: an interior sample, yes; a sample on an edge, in
/// just one of the edge's two triangles (the one that directs it from the lower to the higher
/// grid point), or in its only triangle on the raster's border; a vertex never (its error is
/// exactly zero: vertex heights are samples). `w`: the sample's edge functions (w_i = 0 on the
/// edge opposite corner i).
#[inline(always)]
fn owns<Z: Height>(r: &Raster<Z>, p: [[i64; 2]; 3], x: i64, y: i64, w: [f64; 3]) -> bool {
    let on = [w[0] == 0.0, w[1] == 0.0, w[2] == 0.0];
    match on.iter().filter(|&&z| z).count() {
        0 => true,
        1 => {
            let i = on.iter().position(|&z| z).unwrap_or(0);
            let (s, t) = (p[(i + 1) % 3], p[(i + 2) % 3]);
            s < t || x == 0 || y == 0 || x == r.width as i64 - 1 || y == r.height as i64 - 1
        }
        _ => false, // on two edges: a vertex
    }
}

/// Rescans covering fewer samples than this run on one thread (dispatch would cost more).
const PARALLEL_SAMPLES: i64 = 1 << 13;
/// Samples per band when a big triangle is cut into rows for parallel scanning.
const BAND_SAMPLES: i64 = 1 << 12;

/// Fits a TIN to `raster` within `params.tol`.
pub fn refine<Z: Height>(raster: &Raster<Z>, params: &Params) -> Result<Fit> {
    match params.threads {
        Some(n) if n > 1 => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::Internal { function: "refine", detail: format!("cannot start {n} threads: {e}") })?;
            pool.install(|| refine_here(raster, params))
        }
        _ => refine_here(raster, params),
    }
}

fn refine_here<Z: Height>(raster: &Raster<Z>, params: &Params) -> Result<Fit> {
    let started = std::time::Instant::now();
    if !(params.tol.is_finite() && params.tol > 0.0) {
        return Err(Error::Parameter(format!("tol: expected a positive finite tolerance, got {}", params.tol)));
    }
    if params.max_vertices.is_some_and(|v| v < 4) {
        return Err(Error::Parameter("max_vertices: expected at least 4 (the rectangle's corners)".into()));
    }
    if params.max_triangles.is_some_and(|t| t < 2) {
        return Err(Error::Parameter("max_triangles: expected at least 2".into()));
    }
    if raster.z.len() > u32::MAX as usize {
        return Err(Error::Raster(format!("{}×{} samples is more than one fit takes (2^32): cut it into tiles (tinfit tiles)", raster.height, raster.width)));
    }
    let valid_samples = raster.valid.map_or(raster.z.len(), |v| v.iter().filter(|&&m| m != 0).count());
    if valid_samples == 0 {
        return Err(Error::Raster("every sample is nodata".into()));
    }
    let zmax = height_bound(raster);
    if let Some(plan) = crate::blocks::plan(raster, params) {
        return crate::blocks::refine_blocks(raster, params, zmax, valid_samples, &plan, started);
    }

    let mut r = Refiner::new(raster, zmax, params.tol, Sides::all(params.lock_border), params.threads != Some(1));
    let seed_vertex = r.seed(&params.seeds, &params.segments)?;
    // The first scan covers the whole raster: in bands, on all threads (same result).
    r.rescan_all();
    let (stop, achieved) = r.greedy(params)?;

    let greedy_vertices = if params.optimize == Optimize::None { 0 } else { output_vertices(raster, &r.ins) };
    let greedy_seconds = started.elapsed().as_secs_f64();
    let moves = r.optimize(params, achieved, &seed_vertex, None)?;
    let optimize_seconds = started.elapsed().as_secs_f64() - greedy_seconds;
    r.conclude(params, stop, valid_samples, greedy_vertices, moves, started, greedy_seconds, optimize_seconds)
}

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
        let (w, h) = (self.raster.width as i64, self.raster.height as i64);
        let mut seed_vertex = Vec::with_capacity(seeds.len());
        for &[x, y] in seeds {
            if x as i64 >= w || y as i64 >= h {
                return Err(Error::Parameter(format!("seed vertex ({x}, {y}) lies outside the {h}×{w} raster")));
            }
            let near = self.ins.last;
            seed_vertex.push(self.insert_vertex(x as i64, y as i64, near)?);
        }
        // Segments go in after every seed (see `constrain`: TRIFIND wants a Delaunay mesh).
        for &[i, j] in segments {
            let (Some(&a), Some(&b)) = (seed_vertex.get(i as usize), seed_vertex.get(j as usize)) else {
                return Err(Error::Parameter(format!("segment ({i}, {j}): expected indices below {} (the seeds)", seed_vertex.len())));
            };
            self.ins.insert_segment(a, b)?;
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
        loop {
            if cancelled() {
                return Err(Error::Cancelled);
            }
            let Some((t, key, sample)) = self.queue.peek() else { return Ok((Stop::Tolerance, params.tol)) };
            if key <= params.tol {
                return Ok((Stop::Tolerance, params.tol));
            }
            let vertices = self.ins.kernel.len();
            if params.max_vertices.is_some_and(|m| vertices >= m) {
                return Ok((Stop::MaxVertices, key));
            }
            let triangles = 2 * vertices - 2 - self.hull;
            if params.max_triangles.is_some_and(|m| triangles + 2 > m) {
                return Ok((Stop::MaxTriangles, key));
            }
            let s = sample as usize;
            let (x, y) = ((s % width) as i64, (s / width) as i64);
            let area = if self.parallel { extent(self.corners(t)).2 } else { 0 };
            if !self.insert(x, y, t)? {
                return Err(Error::Internal { function: "refine", detail: format!("sample ({x}, {y}) is already a vertex") });
            }
            round = round.wrapping_add(1);
            self.rescan_touched(area);
            if let Some(p) = params.progress.as_deref().filter(|_| round.is_multiple_of(1024)) {
                use std::sync::atomic::Ordering::Relaxed;
                p.vertices.store(self.ins.kernel.len() as u64, Relaxed);
                p.worst_error_bits.store(key.to_bits(), Relaxed);
            }
        }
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
        let moves = optimize(self.raster, &mut self.ins, keep, test, level, candidates, params.progress.as_deref().map(|p| &p.cancel))?;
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
        if params.strict {
            // (The checker wants no dead slots: a pass over a few candidates leaves some.)
            compact(&mut self.ins);
            check::check_constrained(&self.ins.mesh, &self.ins.kernel, &self.ins.fixed)?;
        }
        let mut fit = finish(self, stop, valid_samples);
        fit.report.greedy_vertices = if params.optimize == Optimize::None { fit.report.vertices } else { greedy_vertices };
        fit.report.moves = moves;
        let measure = started.elapsed().as_secs_f64() - greedy_seconds - optimize_seconds;
        fit.report.seconds = Phases { greedy: greedy_seconds, optimize: optimize_seconds, measure };
        Ok(fit)
    }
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

/// Measures the final errors over every valid sample exactly once, drops the triangles that
/// cover no valid sample (wholly over nodata), and renumbers the vertices that remain (in order
/// of first use). Consumes the refiner, so its queue is freed before the output is built.
fn finish<Z: Height>(r: Refiner<Z>, stop: Stop, valid_samples: usize) -> Fit {
    let Refiner { raster, ins, parallel, tol, locked, queue, batch, .. } = r;
    // (Fields left in a partly moved struct live to the end of the function: free them now.)
    drop((queue, batch));
    let (swaps, kernel) = (ins.swaps, ins.kernel);
    // Constrained edges as vertex pairs (each once), before the corner array is compacted.
    let fixed_pairs: Vec<[u32; 2]> = ins
        .fixed
        .iter()
        .enumerate()
        .filter(|&(e, &on)| on && (e as u32) < ins.mesh.twin(e as u32))
        .map(|(e, _)| [ins.mesh.vert(e as u32), ins.mesh.vert(next(e as u32))])
        .collect();
    // Only the corners are needed from here: free the twins, and compact the kept triangles
    // into the front of the corner array itself (write position ≤ read position).
    let Mesh { verts: mut corners, twins, .. } = ins.mesh;
    drop(twins);
    // Fixed chunks of triangles, summed in chunk order: the same figures for any thread count.
    let mut keep = vec![false; corners.len() / 3];
    let measure = |(k, keep): (usize, &mut [bool])| {
        let (mut max_error, mut sum_sq) = (0.0f64, 0.0f64);
        for (j, kept) in keep.iter_mut().enumerate() {
            let t = k * FINISH_CHUNK + j;
            let c = [corners[3 * t], corners[3 * t + 1], corners[3 * t + 2]];
            if c.contains(&GHOST) {
                continue;
            }
            let p = c.map(|v| kernel.get(v));
            let at = |[x, y]: [i64; 2]| y as usize * raster.width + x as usize;
            if doubled_area(p) <= 2 {
                // Pick's theorem: only the corners (errors zero), or one midpoint besides.
                *kept = p.iter().any(|&q| raster.is_valid(at(q)));
                if let Some((k, m)) = lone_midpoint(p) {
                    let i = at(m);
                    if raster.is_valid(i) {
                        *kept = true;
                        if owns(raster, p, m[0], m[1], std::array::from_fn(|i| if i == k { 0.0 } else { 1.0 })) {
                            let (s, t) = (p[(k + 1) % 3], p[(k + 2) % 3]);
                            let v = (raster.at(s[0], s[1]) + raster.at(t[0], t[1])) * 0.5;
                            let e = (raster.z[i].to_f64() - v).abs();
                            max_error = max_error.max(e);
                            sum_sq += e * e;
                        }
                    }
                }
                continue;
            }
            for_each_sample(raster, p, |i, x, y, v, z, w| {
                if raster.is_valid(i) {
                    *kept = true;
                    if owns(raster, p, x, y, w) {
                        let e = (z - v).abs();
                        max_error = max_error.max(e);
                        sum_sq += e * e;
                    }
                }
            });
        }
        (max_error, sum_sq)
    };
    let parts: Vec<(f64, f64)> = if parallel {
        use rayon::prelude::*;
        keep.par_chunks_mut(FINISH_CHUNK).enumerate().map(measure).collect()
    } else {
        keep.chunks_mut(FINISH_CHUNK).enumerate().map(measure).collect()
    };
    let mut max_error = parts.iter().fold(0.0f64, |m, p| m.max(p.0));
    if stop == Stop::Tolerance && !locked.any() {
        // Every sample's *exact* error was decided within tol; its float64 measurement may round
        // an ulp or so above (a tie at tol): report what is known, not the rounding.
        max_error = max_error.min(tol);
    }
    let sum_sq: f64 = parts.iter().map(|p| p.1).sum();
    let mut kept = 0usize;
    for (t, &k) in keep.iter().enumerate() {
        if k {
            corners.copy_within(3 * t..3 * t + 3, 3 * kept);
            kept += 1;
        }
    }
    drop(keep);
    corners.truncate(3 * kept);
    let mut triangles: Vec<[u32; 3]> = corners.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    drop(corners);
    let mut index = vec![u32::MAX; kernel.len()];
    let mut points = Vec::new();
    for t in triangles.iter_mut() {
        for v in t.iter_mut() {
            if index[*v as usize] == u32::MAX {
                index[*v as usize] = points.len() as u32;
                let [x, y] = kernel.get(*v);
                points.push([x as u32, y as u32]);
            }
            *v = index[*v as usize];
        }
    }
    // (An edge whose triangles were all dropped over nodata has no vertices left to join.)
    let constrained = fixed_pairs.iter().map(|&[a, b]| [index[a as usize], index[b as usize]]).filter(|&[a, b]| a != u32::MAX && b != u32::MAX).collect();
    let report = Report {
        vertices: points.len(),
        triangles: triangles.len(),
        max_error,
        rms_error: (sum_sq / valid_samples as f64).sqrt(),
        valid_samples,
        stop,
        swaps,
        greedy_vertices: 0,
        moves: Moves::default(),
        seconds: Phases::default(),
    };
    Fit { points, triangles, constrained, report }
}
