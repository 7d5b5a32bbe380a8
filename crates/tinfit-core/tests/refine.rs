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

#[test]
fn every_scan_kernel_gives_the_same_tin() {
    use tinfit_core::lanes::{use_kernel, ScanKernel};
    use tinfit_core::optimize::Optimize;
    // (Other tests may run meanwhile under whichever kernel this sets: their TINs are the same.)
    let kernels: Vec<ScanKernel> = ScanKernel::ALL.into_iter().filter(|k| k.available()).collect();
    for (w, h, tol, integer) in [(700, 500, 0.5, false), (403, 344, 2.0, true), (300, 200, 0.05, false)] {
        let mut z = terrain(w, h, 11 + w as u64);
        if integer {
            // Integer heights: exact ties, decided by the scan's order.
            z.iter_mut().for_each(|v| *v = (*v * 4.0).round());
        }
        let z64: Vec<f64> = z.iter().map(|&v| v as f64 * 0.37).collect();
        let (r32, r64) = (Raster::new(&z, None, w, h).unwrap(), Raster::new(&z64, None, w, h).unwrap());
        for optimize in [Optimize::None, Optimize::Remove] {
            let params = Params { optimize, threads: Some(2), ..Params::new(tol) };
            let fits: Vec<_> = kernels
                .iter()
                .map(|k| {
                    use_kernel(k.name()).unwrap();
                    (refine(&r32, &params).unwrap(), refine(&r64, &params).unwrap())
                })
                .collect();
            for ((a32, a64), k) in fits.iter().zip(&kernels).skip(1) {
                let (s32, s64) = &fits[0];
                let what = format!("{w}×{h} {optimize:?}: {} against scalar", k.name());
                assert!(a32.points == s32.points && a32.triangles == s32.triangles, "f32 {what}");
                assert!(a64.points == s64.points && a64.triangles == s64.triangles, "f64 {what}");
            }
        }
    }
    use_kernel("auto").unwrap();
    assert!(use_kernel("sse9").is_err());
}
