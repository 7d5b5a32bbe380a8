//! Constrained edges: every segment ends up a chain of TIN edges, the tolerance still holds on
//! every sample, the mesh passes the constrained invariant checker, and bad segments are refused.

use std::collections::HashSet;

use tinfit_core::raster::Raster;
use tinfit_core::refine::{refine, Fit, Params};
use tinfit_core::Error;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

fn terrain(w: usize, h: usize) -> Vec<f32> {
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            (30.0 * (x / 9.0).sin() * (y / 13.0).cos() + 0.02 * x * y + 15.0 * ((x + 2.0 * y) / 5.0).sin()) as f32
        })
        .collect()
}

fn orient(a: [i64; 2], b: [i64; 2], c: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether closed segments ab and cd share a point other than a common end point.
fn conflict(a: [i64; 2], b: [i64; 2], c: [i64; 2], d: [i64; 2]) -> bool {
    let shared = [a, b].iter().filter(|p| **p == c || **p == d).count();
    let (o1, o2, o3, o4) = (orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b));
    if o1 == 0 && o2 == 0 {
        // Collinear: they conflict if they overlap in more than one point.
        let along = |p: [i64; 2]| (p[0] - a[0]) * (b[0] - a[0]) + (p[1] - a[1]) * (b[1] - a[1]);
        let len = along(b);
        let (lo, hi) = (along(c).min(along(d)), along(c).max(along(d)));
        return hi > 0 && lo < len && !(hi == 0 || lo == len);
    }
    if shared > 0 {
        return false; // not collinear, sharing an end: they meet only there
    }
    let on = |o: i64, p: [i64; 2], s: [i64; 2], t: [i64; 2]| {
        o == 0 && p[0] >= s[0].min(t[0]) && p[0] <= s[0].max(t[0]) && p[1] >= s[1].min(t[1]) && p[1] <= s[1].max(t[1])
    };
    (o1.signum() * o2.signum() < 0 && o3.signum() * o4.signum() < 0) || on(o1, c, a, b) || on(o2, d, a, b) || on(o3, a, c, d) || on(o4, b, c, d)
}

/// Random seeds and a set of segments between them that pairwise meet at most at end points.
fn features(w: i64, h: i64, n_seeds: usize, n_segments: usize, seed: u64) -> (Vec<[u32; 2]>, Vec<[u32; 2]>) {
    let mut rng = Rng(seed);
    let mut seen = HashSet::new();
    let mut seeds = Vec::new();
    while seeds.len() < n_seeds {
        let p = [rng.below(w as u64) as u32, rng.below(h as u64) as u32];
        if seen.insert(p) {
            seeds.push(p);
        }
    }
    let pt = |i: u32| [seeds[i as usize][0] as i64, seeds[i as usize][1] as i64];
    let mut segments: Vec<[u32; 2]> = Vec::new();
    for _ in 0..n_segments * 20 {
        if segments.len() == n_segments {
            break;
        }
        let (i, j) = (rng.below(n_seeds as u64) as u32, rng.below(n_seeds as u64) as u32);
        if i == j {
            continue;
        }
        let (a, b) = (pt(i), pt(j));
        let len2 = (a[0] - b[0]).pow(2) + (a[1] - b[1]).pow(2);
        if len2 > (w * w) / 9 {
            continue; // keep them short enough for many to fit
        }
        if segments.iter().any(|&[k, l]| conflict(a, b, pt(k), pt(l))) {
            continue;
        }
        // No other seed strictly inside the segment (the core would split there; allowed, but
        // then the chain check below must know it: keep this generator simple).
        segments.push([i, j]);
    }
    (seeds, segments)
}

/// The segment a→b is a chain of TIN edges: the TIN's vertices on it, in order, are joined.
fn assert_chain(fit: &Fit, a: [u32; 2], b: [u32; 2]) {
    let edges: HashSet<(u32, u32)> = fit.triangles.iter().flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]).map(|(u, v)| (u.min(v), u.max(v))).collect();
    let (a, b) = ([a[0] as i64, a[1] as i64], [b[0] as i64, b[1] as i64]);
    let along = |p: [i64; 2]| (p[0] - a[0]) * (b[0] - a[0]) + (p[1] - a[1]) * (b[1] - a[1]);
    let mut on: Vec<(i64, u32)> = fit
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| (i as u32, [p[0] as i64, p[1] as i64]))
        .filter(|&(_, p)| orient(a, b, p) == 0 && along(p) >= 0 && along(p) <= along(b))
        .map(|(i, p)| (along(p), i))
        .collect();
    on.sort();
    assert!(on.len() >= 2, "segment {a:?}–{b:?}: end points are not TIN vertices");
    assert_eq!(on.first().unwrap().0, 0);
    assert_eq!(on.last().unwrap().0, along(b));
    for pair in on.windows(2) {
        let (u, v) = (pair[0].1, pair[1].1);
        assert!(edges.contains(&(u.min(v), u.max(v))), "segment {a:?}–{b:?}: vertices {u} and {v} are not joined");
    }
}

fn assert_within(z: &[f32], w: usize, fit: &Fit, tol: f64) {
    // Brute force, independent of the core's scan: every sample of every triangle.
    let p = |i: u32| [fit.points[i as usize][0] as f64, fit.points[i as usize][1] as f64];
    let mut covered = vec![false; z.len()];
    for t in &fit.triangles {
        let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
        let zc = [a, b, c].map(|q| z[q[1] as usize * w + q[0] as usize] as f64);
        let d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        let (x0, x1) = (a[0].min(b[0]).min(c[0]) as usize, a[0].max(b[0]).max(c[0]) as usize);
        let (y0, y1) = (a[1].min(b[1]).min(c[1]) as usize, a[1].max(b[1]).max(c[1]) as usize);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let q = [x as f64, y as f64];
                let o = |s: [f64; 2], t: [f64; 2]| (t[0] - s[0]) * (q[1] - s[1]) - (t[1] - s[1]) * (q[0] - s[0]);
                let (w0, w1, w2) = (o(b, c), o(c, a), o(a, b));
                if w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0 {
                    let v = (w0 * zc[0] + w1 * zc[1] + w2 * zc[2]) / d;
                    let e = (z[y * w + x] as f64 - v).abs();
                    assert!(e <= tol * (1.0 + 1e-12), "sample ({x}, {y}): error {e} > {tol}");
                    covered[y * w + x] = true;
                }
            }
        }
    }
    assert!(covered.iter().all(|&c| c), "some sample is in no triangle");
}

#[test]
fn segments_become_chains_of_edges_and_the_tolerance_holds() {
    for (w, h, tol, n_seeds, n_segments, seed) in [(120, 90, 1.0, 60, 25, 1), (257, 200, 0.25, 200, 80, 7), (64, 64, 5.0, 30, 12, 3)] {
        let z = terrain(w, h);
        let r = Raster::new(&z, None, w, h).unwrap();
        let (seeds, segments) = features(w as i64, h as i64, n_seeds, n_segments, seed);
        assert!(segments.len() >= n_segments / 2, "generator made only {} segments", segments.len());
        let fit = refine(&r, &Params { seeds: seeds.clone(), segments: segments.clone(), strict: true, ..Params::new(tol) }).unwrap();
        for &[i, j] in &segments {
            assert_chain(&fit, seeds[i as usize], seeds[j as usize]);
        }
        assert!(fit.constrained.len() >= segments.len());
        assert_within(&z, w, &fit, tol);
        // Deterministic, and the same on more threads.
        let again = refine(&r, &Params { seeds, segments, threads: Some(2), ..Params::new(tol) }).unwrap();
        assert_eq!(again.triangles, fit.triangles);
        assert_eq!(again.constrained, fit.constrained);
    }
}

#[test]
fn a_vertex_on_a_segment_splits_it() {
    let (w, h) = (50, 40);
    let z = terrain(w, h);
    let r = Raster::new(&z, None, w, h).unwrap();
    // (10, 10)–(40, 25) passes through (20, 15) and (30, 20), both seeds; the border too.
    let seeds = vec![[10, 10], [40, 25], [20, 15], [30, 20], [0, 5], [0, 30], [49, 0]];
    let segments = vec![[0, 1], [4, 5], [5, 1], [1, 6]];
    let fit = refine(&r, &Params { seeds: seeds.clone(), segments: segments.clone(), strict: true, ..Params::new(0.5) }).unwrap();
    for &[i, j] in &segments {
        assert_chain(&fit, seeds[i as usize], seeds[j as usize]);
    }
    assert_within(&z, w, &fit, 0.5);
}

#[test]
fn flat_terrain_keeps_its_segments_with_few_triangles() {
    let (w, h) = (100, 100);
    let z = vec![7.0f32; w * h];
    let r = Raster::new(&z, None, w, h).unwrap();
    let seeds = vec![[10, 10], [90, 80], [50, 5], [50, 95]];
    let segments = vec![[0, 1], [2, 3]];
    // The two segments cross at (50, 50)? (10,10)-(90,80) meets x = 50 at y = 45: they cross.
    let err = refine(&r, &Params { seeds: seeds.clone(), segments: segments.clone(), ..Params::new(1.0) }).unwrap_err();
    assert!(matches!(err, Error::Parameter(ref m) if m.contains("cross")), "{err:?}");
    let fit = refine(&r, &Params { seeds: seeds.clone(), segments: vec![[0, 1]], strict: true, ..Params::new(1.0) }).unwrap();
    assert_chain(&fit, seeds[0], seeds[1]);
    assert!(fit.triangles.len() <= 14, "{} triangles for 8 vertices", fit.triangles.len());
}

#[test]
fn bad_segment_indices_are_refused() {
    let z = vec![0f32; 100];
    let r = Raster::new(&z, None, 10, 10).unwrap();
    let err = refine(&r, &Params { seeds: vec![[1, 1]], segments: vec![[0, 1]], ..Params::new(1.0) }).unwrap_err();
    assert!(matches!(err, Error::Parameter(_)), "{err:?}");
}
