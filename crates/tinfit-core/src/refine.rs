//! Terrain fitting: the TIN of a heightfield whose vertical error is within a tolerance.
//!
//! The entry point: checks the parameters, then fits by blocks on all cores ([`crate::blocks`])
//! or with one greedy loop ([`crate::greedy`]), then the optimizer ([`crate::optimize`]), then
//! measures ([`crate::measure`]).

use crate::blocks;
use crate::error::{Error, Result};
use crate::greedy::{height_bound, output_vertices, Refiner};
use crate::optimize::Optimize;
use crate::predicates::Kernel;
use crate::raster::{Height, Raster, Sides};

pub use crate::params::{Fit, Params, Phases, Progress, Report, Stage, Stop};

/// Fits a TIN to `raster` within `params.tol`.
pub fn refine<Z: Height>(raster: &Raster<Z>, params: &Params) -> Result<Fit> {
    match params.threads {
        // (A pool of its own only for a thread count the current pool does not have: starting
        // threads per fit costs their start and their allocator's fresh memory.)
        Some(n) if n > 1 && n != rayon::current_num_threads() => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::Internal { function: "refine", detail: format!("cannot start {n} threads: {e}") })?;
            pool.install(|| refine_here(raster, params))
        }
        Some(1) => refine_here(raster, params),
        // On one of the pool's threads, not the caller's. From outside the pool, the serial
        // phases run on the caller while both idle workers spin on the other core, and each
        // parallel phase (blocks, scans, the final measurement) waited for the scheduler to move
        // one of them back (3–4 ms seen, twice per jacksboro fit; 0.93× its 2-core time).
        _ => rayon::scope(|_| refine_here(raster, params)),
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
    if let Some(plan) = blocks::plan(raster.width, raster.height, params) {
        return blocks::refine_blocks(raster, params, zmax, valid_samples, &plan, started);
    }

    let mut r = Refiner::new(raster, zmax, params.tol, Sides::all(params.lock_border), params.threads != Some(1));
    let seed_vertex = r.seed(&params.seeds, &params.segments)?;
    if let Some(p) = params.progress.as_deref() {
        p.vertices.store(r.ins.kernel.len() as u64, std::sync::atomic::Ordering::Relaxed);
    }
    // The first scan covers the whole raster: in bands, on all threads (same result).
    r.rescan_all();
    let (stop, achieved) = r.greedy(params)?;

    let greedy_vertices = if params.optimize == Optimize::None { 0 } else { output_vertices(raster, &r.ins) };
    let greedy_seconds = started.elapsed().as_secs_f64();
    let moves = r.optimize(params, achieved, &seed_vertex, None)?;
    let optimize_seconds = started.elapsed().as_secs_f64() - greedy_seconds;
    r.conclude(params, stop, valid_samples, greedy_vertices, moves, started, greedy_seconds, optimize_seconds)
}
