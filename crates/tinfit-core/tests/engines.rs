//! Both engines on ordinary and degenerate point sets, every result through the checker.

mod common;

use common::*;
use tinfit_core::api::{delaunay, Method, Options};
use tinfit_core::Error;

fn run(pts: &[[f64; 2]], method: Method, rectangle: Option<[f64; 4]>) -> tinfit_core::Output {
    let opts = Options { method, rectangle, strict: true, ..Default::default() };
    delaunay(pts, &opts).unwrap_or_else(|e| panic!("{method:?}: {e}"))
}

fn sorted_triangles(out: &tinfit_core::Output) -> Vec<[u32; 3]> {
    let mut t: Vec<[u32; 3]> = out
        .triangles
        .iter()
        .map(|t| {
            let i = (0..3).min_by_key(|&i| t[i]).unwrap();
            [t[i], t[(i + 1) % 3], t[(i + 2) % 3]]
        })
        .collect();
    t.sort_unstable();
    t
}

const METHODS: [Method; 2] = [Method::Tribuild, Method::DivideConquer];

#[test]
fn uniform_points_both_methods_agree() {
    for (n, seed) in [(3, 1), (10, 2), (100, 3), (5000, 4)] {
        let pts = uniform(n, seed);
        let a = run(&pts, Method::Tribuild, None);
        let b = run(&pts, Method::DivideConquer, None);
        assert_eq!(sorted_triangles(&a), sorted_triangles(&b), "n = {n}");
    }
}

#[test]
fn grids_are_valid() {
    for (w, h) in [(2, 2), (3, 2), (10, 10), (1, 5), (300, 200)] {
        let pts = grid(w, h);
        for m in METHODS {
            if w == 1 || h == 1 {
                let e = delaunay(&pts, &Options { method: m, ..Default::default() }).unwrap_err();
                assert!(matches!(e, Error::AllCollinear { .. }), "{e}");
                run(&pts, m, Some([0.0, 0.0, w as f64, h as f64]));
            } else {
                let out = run(&pts, m, None);
                assert_eq!(out.triangles.len(), 2 * (w - 1) * (h - 1));
            }
        }
    }
}

#[test]
fn rectangle_corners_are_extra_vertices() {
    let pts = uniform(200, 9);
    let out = run(&pts, Method::Tribuild, Some([0.0, 0.0, 1.0, 1.0]));
    let n = pts.len() as u32;
    for c in n..n + 4 {
        assert!(out.triangles.iter().any(|t| t.contains(&c)));
    }
    // Lemma 1 with the four corners on the hull and no other hull points.
    assert_eq!(out.triangles.len(), 2 * (pts.len() + 4 - 1) - 4);
    let d = run(&pts, Method::DivideConquer, Some([0.0, 0.0, 1.0, 1.0]));
    assert_eq!(sorted_triangles(&out), sorted_triangles(&d));
}

#[test]
fn duplicates_are_counted_once_and_skipped() {
    let mut pts = uniform(300, 5);
    let copies: Vec<[f64; 2]> = pts[..50].to_vec();
    pts.extend(copies);
    pts.push(pts[0]);
    for m in METHODS {
        let out = run(&pts, m, None);
        assert_eq!(out.duplicates, (300..351).collect::<Vec<u32>>(), "{m:?}");
        assert!(out.triangles.iter().all(|t| t.iter().all(|&v| v < 300)));
    }
}

#[test]
fn cocircular_and_collinear_sets() {
    let pts = circle(16, 7.0);
    for m in METHODS {
        let out = run(&pts, m, None);
        assert_eq!(out.triangles.len(), pts.len() - 2);
    }
    // Collinear runs plus one point off the line.
    let mut line: Vec<[f64; 2]> = (0..50).map(|i| [i as f64, 2.0 * i as f64]).collect();
    line.push([3.0, 0.0]);
    for m in METHODS {
        let out = run(&line, m, None);
        assert_eq!(out.triangles.len(), 49);
    }
    let vertical: Vec<[f64; 2]> = (0..20).map(|i| [1.0, i as f64]).chain([[0.0, 5.5], [2.0, 7.25]]).collect();
    for m in METHODS {
        run(&vertical, m, None);
    }
}

#[test]
fn too_few_and_collinear_points_are_errors() {
    for m in METHODS {
        let opts = Options { method: m, ..Default::default() };
        assert!(matches!(delaunay(&[], &opts), Err(Error::TooFewPoints { distinct: 0 })));
        assert!(matches!(delaunay(&[[1.0, 1.0]; 5], &opts), Err(Error::TooFewPoints { distinct: 1 })));
        let line = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [1.0, 1.0]];
        assert!(matches!(delaunay(&line, &opts), Err(Error::AllCollinear { distinct: 3 })));
        assert!(matches!(delaunay(&[[f64::NAN, 0.0]], &opts), Err(Error::NonFinite { index: 0 })));
    }
}

#[test]
fn rescaled_fixture_stays_valid() {
    let base = uniform(400, 11);
    let reference = sorted_triangles(&run(&base, Method::Tribuild, None));
    for exp in [-9, -3, 0, 3, 9] {
        let s = 10f64.powi(exp);
        let pts: Vec<[f64; 2]> = base.iter().map(|p| [p[0] * s, p[1] * s]).collect();
        for m in METHODS {
            let out = run(&pts, m, None);
            // Scaling by a power of ten is not exact in binary, so only near-degenerate
            // quadruples could change; uniform random points have none.
            assert_eq!(sorted_triangles(&out), reference, "scale 1e{exp} {m:?}");
        }
    }
}

#[test]
fn parabola_of_appendix_a() {
    let pts: Vec<[f64; 2]> = (0..2000)
        .map(|i| {
            let x = i as f64;
            [x, x * x / 2.0]
        })
        .collect();
    for m in METHODS {
        run(&pts, m, None);
    }
}
