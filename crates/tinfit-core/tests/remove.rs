//! Vertex removal: every refill is Delaunay (exact empty-circle check of each refill triangle
//! against the whole point set), and the mesh after any sequence of removals passes the
//! invariant checker — on random points, on grids (all cocircular), on the hull.

mod common;

use common::Rng;
use tinfit_core::check;
use tinfit_core::insert::Inserter;
use tinfit_core::mesh::GHOST;
use tinfit_core::predicates::{IntKernel, Kernel};
use tinfit_core::remove::{delaunay_refill, devillers_refill, Hole};
use tinfit_core::tribuild::tribuild;

fn integer_points(n: usize, side: i64, seed: u64) -> Vec<[f64; 2]> {
    let mut r = Rng(seed);
    let mut pts: Vec<[f64; 2]> = Vec::new();
    while pts.len() < n {
        let p = [(r.next_u64() % side as u64) as f64, (r.next_u64() % side as u64) as f64];
        if !pts.contains(&p) {
            pts.push(p);
        }
    }
    pts
}

fn grid_points(w: i64, h: i64) -> Vec<[f64; 2]> {
    (0..h).flat_map(|y| (0..w).map(move |x| [x as f64, y as f64])).collect()
}

/// No point of the kernel lies strictly inside the circumcircle of any of `tris` (except
/// `removed`, which is gone).
fn empty_circles(k: &IntKernel, tris: &[[u32; 3]], removed: &[bool]) -> bool {
    tris.iter().all(|t| (0..k.len() as u32).all(|d| removed[d as usize] || t.contains(&d) || k.incircle(t[0], t[1], t[2], d) <= 0))
}

fn remove_all(pts: Vec<[f64; 2]>, seed: u64, check_every: usize) {
    let k = IntKernel::try_new(&pts).unwrap();
    let all: Vec<u32> = (0..pts.len() as u32).collect();
    let tri = tribuild(&k, &all, 4.0).unwrap();
    let mut ins = Inserter::new(k.clone(), tri.mesh);
    ins.enable_constraints();
    let mut removed = vec![false; pts.len()];
    let mut order: Vec<u32> = all.clone();
    let mut r = Rng(seed);
    for i in (1..order.len()).rev() {
        order.swap(i, (r.next_u64() % (i as u64 + 1)) as usize);
    }
    let mut hole = Hole::default();
    let mut done = 0;
    for &v in &order {
        if ins.kernel.len() - removed.iter().filter(|&&x| x).count() <= 3 {
            break;
        }
        let out = ins.out_edge[v as usize];
        if !ins.hole(v, out, &mut hole).unwrap() {
            continue; // a hull corner
        }
        removed[v as usize] = true;
        assert!(empty_circles(&k, &hole.refill, &removed), "refill of vertex {v} is not Delaunay: {:?}", hole.refill);
        ins.fill(&hole).unwrap();
        done += 1;
        if done % check_every == 0 {
            let mut m = ins.mesh.clone();
            m.compact();
            check::check(&m, &k).unwrap_or_else(|e| panic!("after removing {done} vertices: {e}"));
        }
    }
    assert!(done > pts.len() / 2, "only {done} of {} removed", pts.len());
}

#[test]
fn random_points_removed_one_by_one_stay_delaunay() {
    for seed in 0..20 {
        remove_all(integer_points(60, 40, seed), seed, 1);
    }
    remove_all(integer_points(2000, 300, 7), 7, 200);
}

#[test]
fn grid_points_removed_one_by_one_stay_delaunay() {
    for (w, h) in [(5, 5), (8, 3), (12, 9), (2, 7)] {
        remove_all(grid_points(w, h), (w * h) as u64, 1);
    }
}

#[test]
fn devillers_and_empty_circle_refills_are_both_delaunay() {
    // Random integer polygons around a centre: every interior vertex's link in a random
    // triangulation, refilled both ways; both must have empty circles.
    let pts = integer_points(400, 100, 3);
    let k = IntKernel::try_new(&pts).unwrap();
    let all: Vec<u32> = (0..pts.len() as u32).collect();
    let tri = tribuild(&k, &all, 4.0).unwrap();
    let mut ins = Inserter::new(k.clone(), tri.mesh);
    ins.enable_constraints();
    let mut hole = Hole::default();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut tested = 0;
    for v in 0..pts.len() as u32 {
        let out = ins.out_edge[v as usize];
        if !ins.hole(v, out, &mut hole).unwrap() || hole.polygon.contains(&GHOST) {
            continue;
        }
        let mut removed = vec![false; pts.len()];
        removed[v as usize] = true;
        delaunay_refill(&k, &hole.polygon, &mut a).unwrap();
        devillers_refill(&k, v, &hole.polygon, &mut b).unwrap();
        assert!(empty_circles(&k, &a, &removed));
        assert!(empty_circles(&k, &b, &removed), "Devillers refill of {v} not Delaunay");
        tested += 1;
    }
    assert!(tested > 300);
}
