//! What a refinement is asked (the stop rules and options) and what it answers (the fitted
//! TIN and its report).

use crate::optimize::{Moves, Optimize};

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

/// Live progress of a refinement: vertices inserted so far (never decreasing: the greedy loops
/// of all blocks add theirs, in steps of 1024) and the current worst error of a loop (as f64
/// bits), and a flag another thread sets to stop it (the greedy loop and the optimizer's loops
/// check it once per step and return [`Error::Cancelled`]).
#[derive(Debug, Default)]
pub struct Progress {
    pub vertices: std::sync::atomic::AtomicU64,
    pub worst_error_bits: std::sync::atomic::AtomicU64,
    pub cancel: std::sync::atomic::AtomicBool,
    /// The furthest stage any loop has reached: [`Stage`] as a number.
    pub stage: std::sync::atomic::AtomicU8,
    /// Removals the optimizer has kept so far (all blocks together).
    pub removed: std::sync::atomic::AtomicU64,
}

/// What a fit is doing, as its progress shows it (blocks overlap: the furthest stage counts).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    Greedy = 0,
    Optimize = 1,
    Measure = 2,
}

impl Stage {
    pub fn name(stage: u8) -> &'static str {
        ["greedy", "optimize", "measure"].get(stage as usize).copied().unwrap_or("measure")
    }
}

impl Progress {
    pub fn worst_error(&self) -> f64 {
        f64::from_bits(self.worst_error_bits.load(std::sync::atomic::Ordering::Relaxed))
    }

    pub fn cancelled(&self) -> bool {
        self.cancel.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Records that a loop reached `stage` (the display never goes back a stage).
    pub fn reach(&self, stage: Stage) {
        self.stage.fetch_max(stage as u8, std::sync::atomic::Ordering::Relaxed);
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
    /// The blocks the raster was fitted by (1: one loop; see [`crate::blocks`]).
    pub blocks: usize,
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
