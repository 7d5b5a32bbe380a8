//! Refinement: the same TIN whatever the thread count; the tolerance held on every sample.

mod common;

use tinfit_core::raster::Raster;
use tinfit_core::refine::{refine, Params};

fn terrain(w: usize, h: usize, seed: u64) -> Vec<f32> {
    common::sinusoids(w, h, seed, 0.05, (20.0, 80.0), 40.0, 30.0)
}

#[test]
fn thread_count_does_not_change_the_tin() {
    for (w, h, tol) in [(700, 500, 0.5), (257, 300, 0.05), (1000, 1000, 2.0)] {
        let z = terrain(w, h, w as u64);
        let r = Raster::new(&z, None, w, h).unwrap();
        let one = refine(&r, &Params { threads: Some(1), ..Params::new(tol) }).unwrap();
        let two = refine(&r, &Params { threads: Some(2), strict: true, ..Params::new(tol) }).unwrap();
        assert_eq!(one.points, two.points, "{w}×{h}");
        assert_eq!(one.triangles, two.triangles);
        assert!(one.report.max_error <= tol);
    }
}

#[test]
fn reported_max_error_never_exceeds_the_tolerance_it_met() {
    // Integer heights and a tolerance that is not a float64 integer: ties at tol are common,
    // and their float64 measurement can round above it although the exact error does not.
    let z: Vec<f32> = terrain(300, 200, 5).iter().map(|v| v.round()).collect();
    let r = Raster::new(&z, None, 300, 200).unwrap();
    for tol in [8.4, 2.2, 0.7] {
        let fit = refine(&r, &Params::new(tol)).unwrap();
        assert!(fit.report.max_error <= tol, "reported {} for tol {tol}", fit.report.max_error);
    }
}
