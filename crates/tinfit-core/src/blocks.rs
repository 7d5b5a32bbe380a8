//! Block-parallel refinement of one raster: the same guarantee on all cores, and a TIN that
//! depends on the raster and the options alone, never on the thread count.
//!
//! The raster is cut into a fixed grid of blocks of about [`BLOCK`] samples a side (a function
//! of its size and the optimize level only). Neighbouring blocks share a seam (a row or column
//! of samples), and each seam's vertices are decided first from the samples around it alone, by
//! the tile borders' band rule ([`crate::border::band_vertices`]): every seam sample is then
//! within tol of the polyline through them, and both neighbours see the same polyline. The
//! blocks are then fitted independently, on all threads — greedy refinement with their seams
//! locked, then the optimizer — and stitched into one triangulation of the whole rectangle
//! along their seams. Lawson's swaps make the stitched mesh Delaunay again (a seam edge need
//! not be locally Delaunay), every triangle is rescanned, and the greedy loop inserts whatever
//! the swaps left above tol (a handful of samples). Last, the optimizer revisits the vertices
//! near the seams: a seam vertex that the stitched mesh no longer needs goes.
//!
//! Seeds (Section 4.4's feature vertices) go into every block that holds them (a seed on a seam
//! into both neighbours, where it joins the seam's vertices), segments into the block that
//! holds both ends; a segment that crosses a seam is forced into the stitched mesh, after the
//! swaps, by the same swaps as in one loop ([`crate::constrain`]). Constraint flags are carried
//! through the stitch, so the result is the constrained Delaunay triangulation of the same
//! seeds and segments.
//!
//! What it costs: the seam vertices (the band rule keeps a few more than the greedy fit would),
//! most of which the optimizer takes out again. Rasters with locked borders or a vertex or
//! triangle budget (which is global by nature) are refined by one loop, as are rasters too
//! small for two blocks.

use std::collections::HashMap;

use crate::border::{band_vertices, BAND};
use crate::error::{Error, Result};
use crate::greedy::{check_features, output_vertices, Refiner};
use crate::insert::Inserter;
use crate::mesh::{next, triangle, Mesh, GHOST};
use crate::optimize::{Moves, Optimize};
use crate::params::{Fit, Params};
use crate::predicates::{IntKernel, Kernel};
use crate::raster::{bbox, Height, Raster, Sides};

/// The side of a block, in samples (blocks are as near this as the raster's size allows).
/// Measured on 2 cores (`benchmarks/fit.py` cells, interleaved, medians of 5–21): 128 instead of
/// 256 cuts jacksboro (344×403) into 9 blocks rather than 2, which balances the two cores and
/// keeps a block's mesh, queue and heights within a core's L2 cache: 0.94× the time on one
/// thread and 0.92× on two for the greedy TIN, 0.92–0.93× for `remove`. On fBm 1025² and 2049²
/// it is 0.96–1.07× (the greedy TIN on two cores the worst: 1.07× and 1.05×), and the TINs have
/// a few vertices fewer.
pub const BLOCK: usize = 128;

/// The block side for `relocate`: its seam pass, which relocates only the vertices near the
/// seams, falls further behind the one-loop fit the more seams there are (fBm 769² at 2 %:
/// +0.65 % vertices with blocks of 128, within +0.5 % with 256).
pub const RELOCATE_BLOCK: usize = 256;

/// The block grid: the first and last column of each block column (`xs[i] ..= xs[i + 1]`,
/// neighbours share their seam column), and likewise the rows.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    pub xs: Vec<usize>,
    pub ys: Vec<usize>,
}

impl Plan {
    /// The grid of blocks of about `side` samples a side of a `width × height` raster (one
    /// block when it is too small for two), in an even number of blocks when there are more
    /// than one.
    ///
    /// Why even: the blocks cost about the same, and an odd count leaves one of two cores idle
    /// while the other fits the last block (jacksboro's 3 × 3: one core fits five blocks of
    /// about 8.5 ms, the other four). Of the counts one column or row away, the one whose blocks
    /// stay nearest `side` (ratio) is taken: jacksboro 4 × 3. Measured in one process, fits
    /// interleaved, medians of 21 (jacksboro at 2 m): 0.95× the 2-core time of 3 × 3 for the
    /// greedy TIN and 0.94× for `remove`; one thread 1.00× and 1.02×; vertices +0.17 % and
    /// −0.06 %.
    pub fn for_size(width: usize, height: usize, side: usize) -> Plan {
        let count = |n: usize| (((n - 1) as f64 / side as f64).round() as usize).max(1);
        let (mut kx, mut ky) = (count(width), count(height));
        if kx * ky > 1 && (kx * ky) % 2 == 1 {
            // How far blocks of `n − 1` / `k` steps are from `side`, as a ratio; `None` when a
            // block would be narrower than two samples.
            let off = |n: usize, k: usize| (k >= 1 && k < n).then(|| ((n - 1) as f64 / k as f64 / side as f64).ln().abs());
            let choices =
                [(kx + 1, ky, off(width, kx + 1)), (kx - 1, ky, off(width, kx - 1)), (kx, ky + 1, off(height, ky + 1)), (kx, ky - 1, off(height, ky - 1))];
            // (Of equal ones the first: `min_by` keeps it.)
            if let Some((x, y, _)) = choices.iter().filter_map(|&(x, y, o)| o.map(|o| (x, y, o))).min_by(|a, b| a.2.total_cmp(&b.2)) {
                (kx, ky) = (x, y);
            }
        }
        let cuts = |n: usize, k: usize| -> Vec<usize> { (0..=k).map(|i| i * (n - 1) / k).collect() };
        Plan { xs: cuts(width, kx), ys: cuts(height, ky) }
    }

    pub fn blocks(&self) -> usize {
        (self.xs.len() - 1) * (self.ys.len() - 1)
    }
}

/// The block plan for a fit of a `width × height` raster, or `None` when one loop refines it
/// (a function of the size and the options, never of the thread count).
pub fn plan(width: usize, height: usize, params: &Params) -> Option<Plan> {
    if params.lock_border || params.max_vertices.is_some() || params.max_triangles.is_some() {
        return None;
    }
    let side = if params.optimize == Optimize::Relocate { RELOCATE_BLOCK } else { BLOCK };
    let plan = Plan::for_size(width, height, side);
    (plan.blocks() > 1).then_some(plan)
}

/// One fitted block: its vertices (raster coordinates) and its triangles, ghosts included, as
/// half-edge arrays over those vertices.
struct Block {
    points: Vec<[i64; 2]>,
    verts: Vec<u32>,
    twins: Vec<u32>,
    /// Per half-edge of `verts`: whether it is constrained (empty without segments).
    fixed: Vec<bool>,
    /// How many of the triangles are real (not ghosts).
    real: usize,
    moves: Moves,
    greedy_vertices: usize,
    greedy_seconds: f64,
    optimize_seconds: f64,
}

/// A seam segment: a run of samples along a row or a column between two block corners.
#[derive(Clone, Copy, Debug)]
struct Seam {
    vertical: bool,
    /// The column (vertical) or row (horizontal) of the seam.
    at: usize,
    /// The first and last sample along it.
    from: usize,
    to: usize,
}

/// Refines `raster` by blocks (see the module's comment).
pub fn refine_blocks<Z: Height>(raster: &Raster<Z>, params: &Params, zmax: f64, valid_samples: usize, plan: &Plan, started: std::time::Instant) -> Result<Fit> {
    let parallel = params.threads != Some(1);
    let (nx, ny) = (plan.xs.len() - 1, plan.ys.len() - 1);
    let features = Features::new(raster, plan, params)?;
    let mut seams = Vec::new();
    for i in 1..nx {
        for j in 0..ny {
            seams.push(Seam { vertical: true, at: plan.xs[i], from: plan.ys[j], to: plan.ys[j + 1] });
        }
    }
    for j in 1..ny {
        for i in 0..nx {
            seams.push(Seam { vertical: false, at: plan.ys[j], from: plan.xs[i], to: plan.xs[i + 1] });
        }
    }
    let seam_points: Vec<Vec<[i64; 2]>> = map(parallel, &seams, |s| seam_vertices(raster, *s, params.tol))?;
    let seam_points: Vec<[i64; 2]> = seam_points.into_iter().flatten().collect();

    if let Some(p) = params.progress.as_deref() {
        p.vertices.store(seam_points.len() as u64, std::sync::atomic::Ordering::Relaxed);
    }
    let cells: Vec<(usize, usize)> = (0..ny).flat_map(|j| (0..nx).map(move |i| (i, j))).collect();
    let blocks_started = std::time::Instant::now();
    let blocks = map(parallel, &cells, |&(i, j)| fit_block(raster, plan, i, j, &seam_points, &features, params, zmax))?;
    let blocks_seconds = blocks_started.elapsed().as_secs_f64();

    let (ins, hull, seam_edges, duplicates) = stitch(raster, &blocks, parallel)?;
    let mut r = Refiner::from_mesh(raster, ins, zmax, params.tol, Sides::NONE, parallel, hull);
    lawson(&mut r.ins, seam_edges)?;
    // The seeds' vertices in the stitched mesh, and the segments no block could hold.
    let seed_vertex = features.vertices(&r.ins)?;
    for &k in &features.crossing {
        let [a, b] = features.segments[k];
        r.ins.insert_segment(seed_vertex[a as usize], seed_vertex[b as usize])?;
    }
    // Every triangle the swaps left alone lies in one block and passed its test there (the
    // same test: the raster's own height bound), except on the seams, whose samples the
    // blocks skipped: rescan the triangles with a corner on a seam, and those swapped.
    let mut on_seam = Vec::new();
    mark_on_seams(&mut on_seam, &r.ins, plan);
    // (Forcing the crossing segments in swapped more.)
    r.ins.touched.sort_unstable();
    r.ins.touched.dedup();
    let rescan = seam_triangles(&r.ins, &on_seam, &r.ins.touched);
    r.ins.touched.clear();
    r.rescan_some(&rescan);
    let before_fixup = r.ins.kernel.len();
    let (stop, achieved) = r.greedy(params)?;
    let fixup = r.ins.kernel.len() - before_fixup;

    // The blocks' wall time, shared between the phases as their summed times are.
    let (g, o) = blocks.iter().fold((0.0, 0.0), |(g, o), b| (g + b.greedy_seconds, o + b.optimize_seconds));
    let greedy_share = if g + o > 0.0 { g / (g + o) } else { 1.0 };
    let greedy_seconds = started.elapsed().as_secs_f64() - blocks_seconds * (1.0 - greedy_share);
    let mut moves = blocks.iter().fold(Moves::default(), |m, b| Moves {
        removed: m.removed + b.moves.removed,
        relocated: m.relocated + b.moves.relocated,
        rounds: m.rounds.max(b.moves.rounds),
    });
    let greedy_vertices = blocks.iter().map(|b| b.greedy_vertices).sum::<usize>() - duplicates + fixup;
    drop(blocks);
    let greedy_vertices = if params.optimize == Optimize::None {
        0
    } else {
        // (The blocks' counts include vertices that only nodata triangles use: as the one-loop
        // fit counts, they are left out.)
        greedy_vertices.min(output_vertices(raster, &r.ins) + moves.removed)
    };
    let seam_started = std::time::Instant::now();
    let seam_moves = if params.optimize == Optimize::None {
        // The greedy TIN's only extra vertices are the seams': those it no longer needs go
        // (removals of seam vertices alone; every other vertex stays).
        // (The fix-up's vertices, if any, are new.)
        mark_on_seams(&mut on_seam, &r.ins, plan);
        let mut kept: Vec<u32> = (0..on_seam.len() as u32).filter(|&v| !on_seam[v as usize]).collect();
        kept.extend_from_slice(&seed_vertex);
        r.optimize_at(Optimize::Remove, params, achieved, &kept, Some(&on_seam))?
    } else {
        let near = near_seams(&r.ins, plan);
        r.optimize(params, achieved, &seed_vertex, Some(&near))?
    };
    if params.optimize != Optimize::None {
        // (The greedy TIN's seam clean-up is part of the greedy fit: `none` reports no moves.)
        moves.removed += seam_moves.removed;
        moves.relocated += seam_moves.relocated;
    }
    let optimize_seconds = blocks_seconds * (1.0 - greedy_share) + seam_started.elapsed().as_secs_f64();
    let mut fit = r.conclude(params, stop, valid_samples, greedy_vertices, moves, started, greedy_seconds, optimize_seconds)?;
    fit.report.blocks = plan.blocks();
    Ok(fit)
}

/// The seeds and segments of a fit, sorted out for the blocks.
struct Features<'p> {
    seeds: &'p [[u32; 2]],
    segments: &'p [[u32; 2]],
    /// The segments that no block holds both ends of (indices into `segments`).
    crossing: Vec<usize>,
}

impl<'p> Features<'p> {
    /// Checks the seeds and segments as one loop would, and finds the crossing segments.
    fn new<Z: Height>(raster: &Raster<Z>, plan: &Plan, params: &'p Params) -> Result<Self> {
        check_features(&params.seeds, &params.segments, raster.width, raster.height)?;
        let mut crossing = Vec::new();
        for (k, &[i, j]) in params.segments.iter().enumerate() {
            let ([ax, ay], [bx, by]) = (params.seeds[i as usize], params.seeds[j as usize]);
            let shared = |cuts: &[usize], a: u32, b: u32| {
                let (lo, hi) = (a.min(b) as usize, a.max(b) as usize);
                cuts.windows(2).any(|c| c[0] <= lo && hi <= c[1])
            };
            if !(shared(&plan.xs, ax, bx) && shared(&plan.ys, ay, by)) {
                crossing.push(k);
            }
        }
        Ok(Features { seeds: &params.seeds, segments: &params.segments, crossing })
    }

    /// The seeds in the block `[x0, x1] × [y0, y1]` (in order, block coordinates) and the
    /// segments with both ends among them (renumbered).
    fn in_block(&self, x0: usize, x1: usize, y0: usize, y1: usize, first: u32) -> (Vec<[u32; 2]>, Vec<[u32; 2]>) {
        let inside = |[x, y]: [u32; 2]| (x0..=x1).contains(&(x as usize)) && (y0..=y1).contains(&(y as usize));
        let mut local = vec![u32::MAX; self.seeds.len()];
        let mut seeds = Vec::new();
        for (k, &p) in self.seeds.iter().enumerate() {
            if inside(p) {
                local[k] = first + seeds.len() as u32;
                seeds.push([p[0] - x0 as u32, p[1] - y0 as u32]);
            }
        }
        let segments = self
            .segments
            .iter()
            .filter_map(|&[i, j]| {
                let (a, b) = (local[i as usize], local[j as usize]);
                (a != u32::MAX && b != u32::MAX).then_some([a, b])
            })
            .collect();
        (seeds, segments)
    }

    /// Each seed's vertex in the stitched mesh (found by position).
    fn vertices(&self, ins: &Inserter<IntKernel>) -> Result<Vec<u32>> {
        if self.seeds.is_empty() {
            return Ok(Vec::new());
        }
        let mut at: HashMap<[i64; 2], u32> = self.seeds.iter().map(|&[x, y]| ([x as i64, y as i64], u32::MAX)).collect();
        for v in 0..ins.kernel.len() as u32 {
            if let Some(slot) = at.get_mut(&ins.kernel.get(v)) {
                *slot = (*slot).min(v);
            }
        }
        self.seeds
            .iter()
            .map(|&[x, y]| match at[&[x as i64, y as i64]] {
                u32::MAX => Err(Error::Internal { function: "refine_blocks", detail: format!("seed ({x}, {y}) is in no block") }),
                v => Ok(v),
            })
            .collect()
    }
}

/// The stitched mesh's vertices: the rectangle's corners first, then each block's in order, a
/// vertex on a block's boundary merged with the same position in an earlier block. Returns
/// them, each block's vertex numbers in them, and how many block vertices were merged.
fn merge_vertices(blocks: &[Block], w1: i64, h1: i64) -> (IntKernel, Vec<Vec<u32>>, usize) {
    let points: usize = blocks.iter().map(|b| b.points.len()).sum();
    let mut kernel = IntKernel::with_capacity(points);
    // Vertices on a block's boundary may be another block's too: found by position. The
    // rectangle's corners come first (the optimizer keeps vertices 0..4).
    let mut shared: HashMap<[i64; 2], u32> = HashMap::new();
    for p in [[0, 0], [w1, 0], [w1, h1], [0, h1]] {
        shared.insert(p, kernel.push(p[0], p[1]));
    }
    let mut duplicates = 0usize;
    let vertex: Vec<Vec<u32>> = blocks
        .iter()
        .map(|b| {
            let (bx0, by0) = (b.points[0][0], b.points[0][1]);
            let (bx1, by1) = (b.points[2][0], b.points[2][1]);
            b.points
                .iter()
                .map(|&p| {
                    if p[0] == bx0 || p[0] == bx1 || p[1] == by0 || p[1] == by1 {
                        match shared.entry(p) {
                            std::collections::hash_map::Entry::Occupied(e) => {
                                duplicates += 1;
                                *e.get()
                            }
                            std::collections::hash_map::Entry::Vacant(e) => *e.insert(kernel.push(p[0], p[1])),
                        }
                    } else {
                        kernel.push(p[0], p[1])
                    }
                })
                .collect()
        })
        .collect();
    (kernel, vertex, duplicates)
}

/// `a` and `b`, on two of rayon's threads when `parallel`.
fn both<A: Send, B: Send>(parallel: bool, a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    if parallel {
        rayon::join(a, b)
    } else {
        (a(), b())
    }
}

/// `f` over `items`, on rayon's threads when `parallel` (results in order either way); the
/// first error in order wins.
fn map<T: Sync, U: Send>(parallel: bool, items: &[T], f: impl Fn(&T) -> Result<U> + Sync) -> Result<Vec<U>> {
    let out: Vec<Result<U>> = if parallel {
        use rayon::prelude::*;
        items.par_iter().map(&f).collect()
    } else {
        items.iter().map(&f).collect()
    };
    out.into_iter().collect()
}

/// The vertices of a seam (raster coordinates, both ends included), by the band rule on the
/// samples within [`BAND`] of it, read along the seam north→south or west→east.
fn seam_vertices<Z: Height>(raster: &Raster<Z>, s: Seam, tol: f64) -> Result<Vec<[i64; 2]>> {
    let across = if s.vertical { raster.width } else { raster.height };
    let (lo, hi) = (s.at.saturating_sub(BAND), (s.at + BAND).min(across - 1));
    let (rows, cols) = (hi - lo + 1, s.to - s.from + 1);
    let mut z = Vec::with_capacity(rows * cols);
    let mut valid = raster.valid.map(|_| Vec::with_capacity(rows * cols));
    for a in lo..=hi {
        for b in s.from..=s.to {
            let i = if s.vertical { b * raster.width + a } else { a * raster.width + b };
            z.push(raster.z[i]);
            if let (Some(v), Some(mask)) = (valid.as_mut(), raster.valid) {
                v.push(mask[i]);
            }
        }
    }
    let band = Raster::new(&z, valid.as_deref(), cols, rows)?;
    let keep = band_vertices(&band, s.at - lo, tol);
    Ok(keep
        .into_iter()
        .map(|k| {
            let b = (s.from + k) as i64;
            if s.vertical {
                [s.at as i64, b]
            } else {
                [b, s.at as i64]
            }
        })
        .collect())
}

/// Fits block (i, j): greedy refinement with its seams locked and their vertices seeded, then
/// the optimizer (seam vertices kept).
#[allow(clippy::too_many_arguments)]
fn fit_block<Z: Height>(
    raster: &Raster<Z>,
    plan: &Plan,
    i: usize,
    j: usize,
    seam_points: &[[i64; 2]],
    features: &Features,
    params: &Params,
    zmax: f64,
) -> Result<Block> {
    let started = std::time::Instant::now();
    let (x0, x1, y0, y1) = (plan.xs[i], plan.xs[i + 1], plan.ys[j], plan.ys[j + 1]);
    let (w, h) = (x1 - x0 + 1, y1 - y0 + 1);
    let mut z = Vec::with_capacity(w * h);
    let mut valid = raster.valid.map(|_| Vec::with_capacity(w * h));
    for y in y0..=y1 {
        let row = y * raster.width;
        z.extend_from_slice(&raster.z[row + x0..=row + x1]);
        if let (Some(v), Some(mask)) = (valid.as_mut(), raster.valid) {
            v.extend_from_slice(&mask[row + x0..=row + x1]);
        }
    }
    let block = Raster::new(&z, valid.as_deref(), w, h)?;
    let locked = Sides { left: i > 0, right: i + 1 < plan.xs.len() - 1, top: j > 0, bottom: j + 1 < plan.ys.len() - 1 };
    let (xr, yr) = (x0 as i64..=x1 as i64, y0 as i64..=y1 as i64);
    let mut seeds: Vec<[u32; 2]> =
        seam_points.iter().filter(|p| xr.contains(&p[0]) && yr.contains(&p[1])).map(|p| [(p[0] - x0 as i64) as u32, (p[1] - y0 as i64) as u32]).collect();
    let (feature_seeds, segments) = features.in_block(x0, x1, y0, y1, seeds.len() as u32);
    seeds.extend_from_slice(&feature_seeds);
    let mut r = Refiner::new(&block, zmax, params.tol, locked, params.threads != Some(1));
    let fixed = r.seed(&seeds, &segments)?;
    r.rescan_all();
    let (_, achieved) = r.greedy(params)?;
    let greedy_vertices = r.ins.kernel.len();
    let greedy_seconds = started.elapsed().as_secs_f64();
    let moves = r.optimize(params, achieved, &fixed, None)?;
    let optimize_seconds = started.elapsed().as_secs_f64() - greedy_seconds;
    let mut ins = r.ins;
    // Only the vertices still in the mesh (removals leave their points in the kernel), the
    // block's corners first, in order.
    let mut index = vec![u32::MAX; ins.kernel.len()];
    let mut points = Vec::with_capacity(ins.kernel.len());
    for v in (0..4).chain(ins.mesh.verts.iter().copied()) {
        if v != GHOST && index[v as usize] == u32::MAX {
            index[v as usize] = points.len() as u32;
            let [x, y] = ins.kernel.get(v);
            points.push([x + x0 as i64, y + y0 as i64]);
        }
    }
    // (The flags may stop short of the last half-edges, which are then unconstrained: the stitch
    // reads them as `is_fixed` does.)
    let fixed = std::mem::take(&mut ins.fixed);
    let Mesh { mut verts, twins, .. } = ins.mesh;
    verts.iter_mut().filter(|v| **v != GHOST).for_each(|v| *v = index[*v as usize]);
    let real = verts.chunks_exact(3).filter(|c| !c.contains(&GHOST)).count();
    Ok(Block { points, verts, twins, fixed, real, moves, greedy_vertices, greedy_seconds, optimize_seconds })
}

/// Stitches the blocks' triangulations into one of the whole rectangle: the vertices on block
/// boundaries are merged, each seam edge's two halves linked, and the rectangle's boundary
/// closed by ghost triangles. Returns the inserter, the hull's vertex count, one half-edge of
/// each seam edge, and how many block vertices were merged into another.
fn stitch<Z: Height>(raster: &Raster<Z>, blocks: &[Block], parallel: bool) -> Result<(Inserter<IntKernel>, usize, Vec<u32>, usize)> {
    let (w1, h1) = (raster.width as i64 - 1, raster.height as i64 - 1);
    // Each block's real triangles, renumbered in order, land in their own slice of the arrays:
    // filled on all threads (the same arrays either way).
    let real: Vec<usize> = blocks.iter().map(|b| b.real).collect();
    let total: usize = real.iter().sum();
    let constrained = blocks.iter().any(|b| !b.fixed.is_empty());
    // Room for the ghosts that close the rectangle's boundary (at most one per boundary
    // sample), so that adding them never moves the arrays. Zeroed, not filled (`fill` writes
    // every slot once), and on their own threads while the vertices are merged: the allocator
    // may have to zero them and the kernel to fault their pages in (2 ms on jacksboro).
    let room = 3 * (total + 2 * (w1 + h1) as usize);
    let ((kernel, vertex, duplicates), (mut verts, mut twins)) =
        both(parallel, || merge_vertices(blocks, w1, h1), || both(parallel, || vec![0u32; room], || vec![0u32; room]));
    verts.truncate(3 * total);
    twins.truncate(3 * total);
    let mut fixed: Vec<bool> = vec![false; if constrained { 3 * total } else { 0 }];
    let mut jobs = Vec::with_capacity(blocks.len());
    let (mut vs, mut ts, mut fs, mut base) = (&mut verts[..], &mut twins[..], &mut fixed[..], 0u32);
    for (k, b) in blocks.iter().enumerate() {
        let (v, vrest) = std::mem::take(&mut vs).split_at_mut(3 * real[k]);
        let (t, trest) = std::mem::take(&mut ts).split_at_mut(3 * real[k]);
        let (f, frest) = std::mem::take(&mut fs).split_at_mut(if constrained { 3 * real[k] } else { 0 });
        jobs.push(Slice { block: b, vertex: &vertex[k], base, verts: v, twins: t, fixed: f });
        (vs, ts, fs) = (vrest, trest, frest);
        base += real[k] as u32;
    }
    let fill = |Slice { block: b, vertex, base, verts, twins, fixed }: Slice| -> Vec<u32> {
        let mut index = vec![u32::MAX; b.verts.len() / 3];
        let mut k = 0u32;
        for (t, slot) in index.iter_mut().enumerate() {
            if !b.verts[3 * t..3 * t + 3].contains(&GHOST) {
                *slot = k;
                k += 1;
            }
        }
        // Half-edges on the block's boundary (their twin a ghost), to be paired across seams.
        let mut open = Vec::new();
        for (t, &g) in index.iter().enumerate() {
            if g == u32::MAX {
                continue;
            }
            for c in 0..3 {
                let (e, out) = (3 * t + c, 3 * g as usize + c);
                verts[out] = vertex[b.verts[e] as usize];
                if !fixed.is_empty() {
                    fixed[out] = b.fixed.get(e).copied().unwrap_or(false);
                }
                let twin = b.twins[e];
                twins[out] = match index[triangle(twin) as usize] {
                    u32::MAX => {
                        open.push(3 * (base + g) + c as u32);
                        u32::MAX // (until paired, or closed by a ghost)
                    }
                    tt => 3 * (base + tt) + twin % 3,
                };
            }
        }
        open
    };
    let open_edges: Vec<Vec<u32>> = if parallel {
        use rayon::prelude::*;
        jobs.into_par_iter().map(fill).collect()
    } else {
        jobs.into_iter().map(fill).collect()
    };
    // Pair the boundary half-edges by (from, to), in block order.
    let mut open: HashMap<(u32, u32), u32> = HashMap::new();
    let mut seam_edges = Vec::new();
    for e in open_edges.into_iter().flatten() {
        let (a, b) = (verts[e as usize], verts[next(e) as usize]);
        if let Some(o) = open.remove(&(b, a)) {
            twins[e as usize] = o;
            twins[o as usize] = e;
            seam_edges.push(e);
        } else {
            open.insert((a, b), e);
        }
    }
    // What stays open is the rectangle's boundary: close it with ghosts (b, a, GHOST).
    let mut hull: Vec<u32> = open.into_values().collect();
    hull.sort_unstable();
    let mut ghost_from: HashMap<u32, u32> = HashMap::with_capacity(hull.len());
    let mut mesh = Mesh::from_arrays(verts, twins);
    let mut ghosts = Vec::with_capacity(hull.len());
    for &e in &hull {
        let (a, b) = (mesh.vert(e), mesh.vert(next(e)));
        let g = mesh.add_triangle(b, a, GHOST);
        mesh.link(e, g);
        ghost_from.insert(b, g);
        ghosts.push((g, a));
    }
    for &(g, a) in &ghosts {
        // Ghost (b, a, G)'s edge a→G meets the edge G→a of the ghost that starts at a.
        let Some(&h) = ghost_from.get(&a) else {
            return Err(Error::Internal { function: "stitch", detail: format!("the hull does not close at vertex {a}") });
        };
        mesh.link(g + 1, h + 2);
    }
    if mesh.twins.contains(&u32::MAX) {
        return Err(Error::Internal { function: "stitch", detail: "a half-edge has no twin".into() });
    }
    let mut ins = Inserter::new(kernel, mesh);
    if constrained {
        // Both halves of a constrained edge carry its flag: those on the rectangle's boundary
        // (whose twins are the new ghosts) and those on seams (each block flagged its own).
        ins.enable_constraints();
        for e in 0..fixed.len() as u32 {
            if fixed[e as usize] {
                ins.fixed[e as usize] = true;
                ins.fixed[ins.mesh.twin(e) as usize] = true;
            }
        }
    }
    // (Each of the rectangle's corners, registered first, was met once in its block.)
    Ok((ins, hull.len(), seam_edges, duplicates - 4))
}

/// One block's share of the stitched arrays.
struct Slice<'a> {
    block: &'a Block,
    vertex: &'a [u32],
    base: u32,
    verts: &'a mut [u32],
    twins: &'a mut [u32],
    fixed: &'a mut [bool],
}

/// Lawson's swaps from the seam edges until every edge is locally Delaunay (exact in-circle
/// tests; of cocircular points nothing swaps, as in insertion).
fn lawson(ins: &mut Inserter<IntKernel>, mut stack: Vec<u32>) -> Result<()> {
    let bound = 3 * ins.mesh.len() + 64;
    let mut swaps = 0usize;
    while let Some(a) = stack.pop() {
        if ins.mesh.is_ghost(triangle(a)) || ins.mesh.is_ghost(triangle(ins.mesh.twin(a))) || !ins.must_swap(a) {
            continue;
        }
        swaps += 1;
        if swaps > bound {
            return Err(Error::Internal { function: "stitch", detail: format!("more than {bound} swaps") });
        }
        let b = ins.mesh.twin(a);
        ins.flip(a);
        ins.swaps += 1;
        stack.extend_from_slice(&[a, next(a), b, next(b)]);
    }
    Ok(())
}

/// The real triangles with a corner on a seam line (`on_seam`: per vertex), and those the swaps
/// touched (sorted), once each, in order.
fn seam_triangles(ins: &Inserter<IntKernel>, on_seam: &[bool], touched: &[u32]) -> Vec<u32> {
    // (A ghost corner is past the end of `on_seam`: not on a seam.)
    let on = |v: u32| on_seam.get(v as usize).copied().unwrap_or(false);
    let mut ts = Vec::new();
    let mut swapped = touched.iter().copied().peekable();
    for (t, c) in ins.mesh.verts.chunks_exact(3).enumerate() {
        let t = t as u32;
        let mut take = (on(c[0]) | on(c[1]) | on(c[2])) && !c.contains(&GHOST);
        while let Some(s) = swapped.next_if(|&s| s <= t) {
            take |= s == t;
        }
        if take {
            ts.push(t);
        }
    }
    ts.extend(swapped);
    ts
}

/// Marks the vertices from `on_seam.len()` on: whether each lies on a seam line.
fn mark_on_seams(on_seam: &mut Vec<bool>, ins: &Inserter<IntKernel>, plan: &Plan) {
    let line = |cuts: &[usize]| {
        let mut on = vec![false; cuts[cuts.len() - 1] + 1];
        cuts[1..cuts.len() - 1].iter().for_each(|&c| on[c] = true);
        on
    };
    let (column, row) = (line(&plan.xs), line(&plan.ys));
    for v in on_seam.len() as u32..ins.kernel.len() as u32 {
        let [x, y] = ins.kernel.get(v);
        on_seam.push(column[x as usize] | row[y as usize]);
    }
}

/// Per vertex: whether it is a corner of a triangle that touches or crosses a seam line.
fn near_seams(ins: &Inserter<IntKernel>, plan: &Plan) -> Vec<bool> {
    let (xs, ys) = (&plan.xs[1..plan.xs.len() - 1], &plan.ys[1..plan.ys.len() - 1]);
    let mut near = vec![false; ins.kernel.len()];
    for t in 0..ins.mesh.len() as u32 {
        let c = ins.mesh.corners(t);
        if c.contains(&GHOST) {
            continue;
        }
        let [x0, x1, y0, y1] = bbox(c.map(|v| ins.kernel.get(v)));
        let touches = xs.iter().any(|&x| (x0..=x1).contains(&(x as i64))) || ys.iter().any(|&y| (y0..=y1).contains(&(y as i64)));
        if touches {
            c.iter().for_each(|&v| near[v as usize] = true);
        }
    }
    near
}
