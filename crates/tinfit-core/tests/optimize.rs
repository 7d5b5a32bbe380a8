//! The optimizer: fewer vertices, never more; every valid sample still within tol (checked by
//! this file's own rasterisation, sharing no code with the core); strict runs pass the
//! invariant checker; the same TIN for any thread count; locked borders and seeds stay.

mod common;

use tinfit_core::optimize::Optimize;
use tinfit_core::raster::Raster;
use tinfit_core::refine::{refine, Fit, Params};

fn terrain(w: usize, h: usize, seed: u64) -> Vec<f32> {
    common::sinusoids(w, h, seed, 0.08, (5.0, 30.0), 20.0, 10.0)
}

/// The largest |z − TIN| over the valid samples, and how many valid samples no triangle covers:
/// every triangle rasterised over its bounding box with exact integer edge functions.
fn true_error(z: &[f32], valid: Option<&[u8]>, w: usize, h: usize, fit: &Fit) -> (f64, usize) {
    let mut err = vec![f64::NAN; w * h];
    for t in &fit.triangles {
        let p: Vec<[i64; 2]> = t.iter().map(|&v| [fit.points[v as usize][0] as i64, fit.points[v as usize][1] as i64]).collect();
        let zv: Vec<f64> = p.iter().map(|q| z[q[1] as usize * w + q[0] as usize] as f64).collect();
        let (x0, x1) = (p.iter().map(|q| q[0]).min().unwrap(), p.iter().map(|q| q[0]).max().unwrap());
        let (y0, y1) = (p.iter().map(|q| q[1]).min().unwrap(), p.iter().map(|q| q[1]).max().unwrap());
        let edge = |a: [i64; 2], b: [i64; 2], x: i64, y: i64| (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let wts = [edge(p[1], p[2], x, y), edge(p[2], p[0], x, y), edge(p[0], p[1], x, y)];
                let d: i64 = wts.iter().sum();
                let inside = wts.iter().all(|&v| v >= 0) || wts.iter().all(|&v| v <= 0);
                if d == 0 || !inside {
                    continue;
                }
                let v = (wts[0] as f64 * zv[0] + wts[1] as f64 * zv[1] + wts[2] as f64 * zv[2]) / d as f64;
                let i = y as usize * w + x as usize;
                let e = (z[i] as f64 - v).abs();
                err[i] = if err[i].is_nan() { e } else { err[i].max(e) };
            }
        }
    }
    let ok = |i: usize| valid.is_none_or(|m| m[i] != 0);
    let max = (0..w * h).filter(|&i| ok(i) && !err[i].is_nan()).map(|i| err[i]).fold(0.0, f64::max);
    (max, (0..w * h).filter(|&i| ok(i) && err[i].is_nan()).count())
}

fn fit(z: &[f32], valid: Option<&[u8]>, w: usize, h: usize, p: Params) -> Fit {
    let r = Raster::new(z, valid, w, h).unwrap();
    refine(&r, &Params { strict: true, ..p }).unwrap()
}

const LEVELS: [Optimize; 3] = [Optimize::None, Optimize::Remove, Optimize::Relocate];

fn check_levels(z: &[f32], valid: Option<&[u8]>, w: usize, h: usize, tol: f64) -> Vec<usize> {
    let greedy = fit(z, valid, w, h, Params::new(tol));
    let mut counts = Vec::new();
    for level in LEVELS {
        let f = fit(z, valid, w, h, Params { optimize: level, ..Params::new(tol) });
        let (e, uncovered) = true_error(z, valid, w, h, &f);
        // (Slack: the exact error is within tol; its float64 evaluation here may round an ulp above.)
        assert!(e <= tol * (1.0 + 1e-12), "{level:?} {w}×{h} tol {tol}: max error {e}");
        assert_eq!(uncovered, 0, "{level:?}: {uncovered} valid samples uncovered");
        assert!(f.report.vertices <= greedy.report.vertices, "{level:?} raised the vertex count");
        if f.report.blocks == 1 && greedy.report.blocks == 1 {
            assert_eq!(f.report.greedy_vertices, greedy.report.vertices);
        } else {
            // By blocks (`relocate`'s are larger): the blocks' greedy fits, seam vertices
            // included, some of which the greedy TIN's seam clean-up removes.
            let (g, t) = (f.report.greedy_vertices as f64, greedy.report.vertices as f64);
            assert!((g - t).abs() <= 0.02 * t + 8.0, "{level:?}: greedy count {g} against the greedy TIN's {t}");
        }
        counts.push(f.report.vertices);
    }
    counts
}

#[test]
fn every_level_holds_the_tolerance_and_never_adds_vertices() {
    for (w, h, tol) in [(120, 90, 0.5), (64, 64, 2.0), (200, 37, 0.2)] {
        let z = terrain(w, h, (w * h) as u64);
        let c = check_levels(&z, None, w, h, tol);
        assert!(c[1] < c[0], "remove removed nothing on {w}×{h}: {c:?}");
        assert!(c[2] <= c[1], "relocate ended above remove on {w}×{h}: {c:?}");
    }
}

#[test]
fn integer_heights_full_of_ties() {
    let (w, h) = (80, 60);
    let z: Vec<f32> = terrain(w, h, 3).iter().map(|v| (v / 4.0).round()).collect();
    for tol in [1.0, 0.5, 2.0] {
        check_levels(&z, None, w, h, tol);
    }
    // Integers 0..3 on a grid: cocircular quadruples everywhere, errors tied at tol.
    let z: Vec<f32> = (0..w * h).map(|i| ((i * 7 + i / w * 3) % 4) as f32).collect();
    check_levels(&z, None, w, h, 1.0);
}

#[test]
fn planes_spikes_strips_and_nodata() {
    let (w, h) = (50, 40);
    let plane: Vec<f32> = (0..w * h).map(|i| (i % w) as f32 * 0.75 - (i / w) as f32 * 0.5).collect();
    assert_eq!(check_levels(&plane, None, w, h, 0.1), vec![4, 4, 4]);
    let mut spike = vec![1.0f32; w * h];
    spike[20 * w + 25] = 100.0;
    check_levels(&spike, None, w, h, 0.5);
    for (sw, sh) in [(2, 90), (90, 2), (3, 70)] {
        let z = terrain(sw, sh, 9);
        check_levels(&z, None, sw, sh, 0.3);
    }
    let z = terrain(70, 70, 11);
    let valid: Vec<u8> = (0..70 * 70).map(|i| u8::from(!((i % 70) > 20 && (i % 70) < 35 && (i / 70) > 10 && (i / 70) < 50))).collect();
    check_levels(&z, Some(&valid), 70, 70, 0.5);
}

#[test]
fn same_tin_for_any_thread_count() {
    let (w, h) = (300, 220);
    let z = terrain(w, h, 5);
    for level in [Optimize::Remove, Optimize::Relocate] {
        let one = fit(&z, None, w, h, Params { optimize: level, threads: Some(1), ..Params::new(0.4) });
        let two = fit(&z, None, w, h, Params { optimize: level, threads: Some(2), ..Params::new(0.4) });
        assert_eq!(one.points, two.points, "{level:?}");
        assert_eq!(one.triangles, two.triangles, "{level:?}");
    }
}

#[test]
fn locked_borders_and_seeds_stay() {
    let (w, h) = (90, 70);
    let z = terrain(w, h, 21);
    // Seeds on the border every 7 samples (as a tile's border rule would give), one inside.
    let mut seeds: Vec<[u32; 2]> = Vec::new();
    for x in (0..w as u32).step_by(7) {
        seeds.push([x, 0]);
        seeds.push([x, h as u32 - 1]);
    }
    for y in (0..h as u32).step_by(7) {
        seeds.push([0, y]);
        seeds.push([w as u32 - 1, y]);
    }
    seeds.push([40, 30]);
    let base = Params { lock_border: true, seeds: seeds.clone(), ..Params::new(0.3) };
    let border = |f: &Fit| {
        let mut b: Vec<[u32; 2]> = f.points.iter().copied().filter(|p| p[0] == 0 || p[1] == 0 || p[0] == w as u32 - 1 || p[1] == h as u32 - 1).collect();
        b.sort();
        b
    };
    let greedy = fit(&z, None, w, h, base.clone());
    for level in [Optimize::Remove, Optimize::Relocate] {
        let f = fit(&z, None, w, h, Params { optimize: level, ..base.clone() });
        assert_eq!(border(&f), border(&greedy), "{level:?} moved a border vertex");
        assert!(f.points.contains(&[40, 30]), "{level:?} removed a seed");
        assert!(f.report.vertices < greedy.report.vertices);
    }
}

#[test]
fn a_budget_keeps_the_error_it_achieved() {
    let (w, h) = (120, 90);
    let z = terrain(w, h, 8);
    let budget = Params { max_vertices: Some(300), ..Params::new(0.01) };
    let greedy = fit(&z, None, w, h, budget.clone());
    assert_eq!(greedy.report.vertices, 300);
    let (greedy_error, _) = true_error(&z, None, w, h, &greedy);
    for level in [Optimize::Remove, Optimize::Relocate] {
        let f = fit(&z, None, w, h, Params { optimize: level, ..budget.clone() });
        let (e, _) = true_error(&z, None, w, h, &f);
        assert!(e <= greedy_error * (1.0 + 1e-12), "{level:?}: {e} above the greedy {greedy_error}");
        assert!(f.report.vertices <= 300);
    }
}

#[test]
fn unknown_level_is_a_parameter_error() {
    let e = Optimize::parse("fast").unwrap_err().to_string();
    assert!(e.contains("none, remove, relocate") && e.contains("fast"), "{e}");
}
