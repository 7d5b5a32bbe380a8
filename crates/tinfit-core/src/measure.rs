//! The final measurement of a fitted TIN: every valid sample's error once, the triangles kept,
//! the vertices renumbered, the report's figures.

use crate::insert::Inserter;
use crate::mesh::{next, Mesh, GHOST};
use crate::optimize::Moves;
use crate::params::{Fit, Phases, Report, Stop};
use crate::predicates::{IntKernel, Kernel};
use crate::raster::{doubled_area, for_each_sample, lone_midpoint, Height, Raster};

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

/// Measures the final errors over every valid sample exactly once, drops the triangles that
/// cover no valid sample (wholly over nodata), and renumbers the vertices that remain (in order
/// of first use). `parallel`: on rayon's threads (the same figures). `exact_at_tol`: every
/// sample's exact error was decided within `tol` (the tolerance stopped an unlocked fit), so
/// the reported maximum is capped there. Consumes the triangulation.
pub(crate) fn finish<Z: Height>(
    raster: &Raster<Z>,
    ins: Inserter<IntKernel>,
    parallel: bool,
    tol: f64,
    exact_at_tol: bool,
    stop: Stop,
    valid_samples: usize,
) -> Fit {
    let (swaps, kernel) = (ins.swaps, ins.kernel);
    // Constrained edges as vertex pairs (each once), before the corner array is compacted.
    let fixed_pairs: Vec<[u32; 2]> = ins
        .fixed
        .iter()
        .enumerate()
        .filter(|&(e, &on)| on && (e as u32) < ins.mesh.twin(e as u32))
        .map(|(e, _)| [ins.mesh.vert(e as u32), ins.mesh.vert(next(e as u32))])
        .collect();
    // Only the corners are needed from here: free the twins.
    let Mesh { verts: corners, twins, .. } = ins.mesh;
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
    let measure_all = |keep: &mut [bool]| -> Vec<(f64, f64)> {
        if parallel {
            use rayon::prelude::*;
            keep.par_chunks_mut(FINISH_CHUNK).enumerate().map(measure).collect()
        } else {
            keep.chunks_mut(FINISH_CHUNK).enumerate().map(measure).collect()
        }
    };
    let (parts, (triangles, index, points)) = if raster.valid.is_none() && parallel {
        // Without nodata every real triangle is kept (its corners are valid samples): the
        // renumbering need not wait for the measurement, and runs beside it.
        let real = |c: &[u32]| !c.contains(&GHOST);
        rayon::join(|| measure_all(&mut keep), || renumber(&corners, |_, c| real(c), &kernel))
    } else {
        let parts = measure_all(&mut keep);
        (parts, renumber(&corners, |t, _| keep[t], &kernel))
    };
    let mut max_error = parts.iter().fold(0.0f64, |m, p| m.max(p.0));
    if exact_at_tol {
        // Every sample's *exact* error was decided within tol; its float64 measurement may round
        // an ulp or so above (a tie at tol): report what is known, not the rounding.
        max_error = max_error.min(tol);
    }
    let sum_sq: f64 = parts.iter().map(|p| p.1).sum();
    drop((keep, corners));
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
        blocks: 1,
        moves: Moves::default(),
        seconds: Phases::default(),
    };
    Fit { points, triangles, constrained, report }
}

/// The kept triangles (`kept(t, corners of t)`), their vertices renumbered in order of first
/// use, in one pass: the triangles, each old vertex's new number (`u32::MAX`: unused) and the
/// points.
fn renumber(corners: &[u32], kept: impl Fn(usize, &[u32]) -> bool, kernel: &IntKernel) -> (Vec<[u32; 3]>, Vec<u32>, Vec<[u32; 2]>) {
    let kept_triangles = || corners.chunks_exact(3).enumerate().filter(|&(t, c)| kept(t, c)).map(|(_, c)| c);
    let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(kept_triangles().count());
    let mut index = vec![u32::MAX; kernel.len()];
    let mut points = Vec::with_capacity(kernel.len());
    for c in kept_triangles() {
        triangles.push([c[0], c[1], c[2]].map(|v| {
            if index[v as usize] == u32::MAX {
                index[v as usize] = points.len() as u32;
                let [x, y] = kernel.get(v);
                points.push([x as u32, y as u32]);
            }
            index[v as usize]
        }));
    }
    (triangles, index, points)
}
