//! The invariant checker, used by every test and by `strict` runs.
//!
//! It checks a closed mesh against its kernel, from first principles:
//! * twins are symmetric and join the same two vertices in opposite directions;
//! * every real triangle is strictly counter-clockwise; a ghost triangle has one ghost corner;
//! * every interior edge is locally Delaunay by the exact in-circle test, seen from both sides;
//! * the hull (the real edges of ghost triangles) is one convex cycle;
//! * Euler's formula on the closed surface, and Lemma 1's counts: N_t = 2(N − 1) − N_h.
//!
//! It shares no decision code with the insertion: it re-derives each property directly.

use crate::error::{Error, Result};
use crate::mesh::{next, prev, Mesh, GHOST};
use crate::predicates::Kernel;

/// Counts of a checked triangulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Counts {
    pub vertices: usize,
    pub triangles: usize,
    pub hull: usize,
    pub edges: usize,
}

fn fail(detail: String) -> Error {
    Error::Internal { function: "check", detail }
}

pub fn check<K: Kernel>(m: &Mesh, k: &K) -> Result<Counts> {
    check_constrained(m, k, &[])
}

/// [`check`] for a constrained triangulation: the half-edges flagged in `fixed` (both halves of
/// a constrained edge; empty for none) are exempt from the local Delaunay test, and must not
/// border a ghost triangle's ghost edges.
pub fn check_constrained<K: Kernel>(m: &Mesh, k: &K, fixed: &[bool]) -> Result<Counts> {
    let is_fixed = |e: u32| fixed.get(e as usize).copied().unwrap_or(false);
    let n_half = m.verts.len();
    if !n_half.is_multiple_of(3) || m.twins.len() != n_half {
        return Err(fail(format!("{n_half} half-edges and {} twins", m.twins.len())));
    }
    let mut used = vec![false; k.len()];
    let mut real = 0usize;
    for t in 0..m.len() as u32 {
        let c = m.corners(t);
        let ghosts = c.iter().filter(|&&v| v == GHOST).count();
        match ghosts {
            0 => {
                real += 1;
                if c.iter().any(|&v| v as usize >= k.len()) {
                    return Err(fail(format!("triangle {t} names a vertex out of range: {c:?}")));
                }
                if k.orient(c[0], c[1], c[2]) <= 0 {
                    return Err(fail(format!("triangle {t} {c:?} is not counter-clockwise")));
                }
                c.iter().for_each(|&v| used[v as usize] = true);
            }
            1 => {}
            _ => return Err(fail(format!("triangle {t} has {ghosts} ghost corners"))),
        }
    }
    let mut edges = 0usize;
    let mut hull = 0usize;
    for e in 0..n_half as u32 {
        let f = m.twin(e);
        if f as usize >= n_half || f == e || m.twin(f) != e {
            return Err(fail(format!("half-edge {e} has twin {f}, not symmetric")));
        }
        if m.vert(f) != m.vert(next(e)) || m.vert(next(f)) != m.vert(e) {
            return Err(fail(format!("half-edges {e} and {f} do not join the same vertices")));
        }
        if is_fixed(e) != is_fixed(f) {
            return Err(fail(format!("half-edges {e} and {f} disagree on being constrained")));
        }
        if e > f {
            continue;
        }
        edges += 1;
        let (a, b) = (m.vert(e), m.vert(f));
        let (c, d) = (m.vert(prev(e)), m.vert(prev(f)));
        if a == GHOST || b == GHOST {
            continue; // an edge to the ghost vertex: convexity below covers it
        }
        if c == GHOST || d == GHOST {
            hull += 1;
            continue;
        }
        if is_fixed(e) {
            continue; // a constraint: exempt from the empty-circle test
        }
        if k.incircle(a, b, c, d) > 0 || k.incircle(b, a, d, c) > 0 {
            return Err(fail(format!("edge {a}-{b} is not locally Delaunay (apexes {c}, {d})")));
        }
    }
    // The hull, walked through the ghost triangles (x, y, G): each turn x→y→z must not be
    // towards the outside (left of x→y); and the ghosts must form a single cycle.
    let ghost_edges: Vec<u32> = (0..n_half as u32).filter(|&e| m.vert(e) != GHOST && m.vert(next(e)) != GHOST && m.vert(prev(e)) == GHOST).collect();
    if ghost_edges.len() != hull {
        return Err(fail(format!("{} ghost triangles for {hull} hull edges", ghost_edges.len())));
    }
    if let Some(&start) = ghost_edges.first() {
        let mut e = start;
        for step in 0..=hull {
            // The next hull edge: from y, rotate through the ghost vertex's star.
            let to_ghost = next(e); // y→G
            let g = m.twin(to_ghost); // G→y in the next ghost (y, z, G)
            let following = next(g); // y→z
            let (x, y, z) = (m.vert(e), m.vert(next(e)), m.vert(next(following)));
            if m.vert(following) != y || m.vert(prev(following)) != GHOST {
                return Err(fail(format!("hull broken at vertex {y}")));
            }
            if k.orient(x, y, z) > 0 {
                return Err(fail(format!("hull not convex at vertex {y} ({x}, {y}, {z})")));
            }
            e = following;
            if e == start {
                if step + 1 != hull {
                    return Err(fail(format!("hull cycle has {} of {hull} edges", step + 1)));
                }
                break;
            }
            if step == hull {
                return Err(fail("hull does not close".into()));
            }
        }
    }
    let vertices = used.iter().filter(|&&u| u).count();
    // Euler on the sphere (ghost vertex included): V − E + F = 2.
    let (v, f) = (vertices as i64 + 1, m.len() as i64);
    if v - edges as i64 + f != 2 {
        return Err(fail(format!("Euler: V={v}, E={edges}, F={f}")));
    }
    if vertices < 3 || real + hull != 2 * (vertices - 1) {
        return Err(fail(format!("Lemma 1: {real} triangles, {vertices} vertices, {hull} on the hull")));
    }
    let real_edges = edges - hull; // minus the edges to the ghost vertex, one per hull vertex
    if real_edges + hull != 3 * (vertices - 1) {
        return Err(fail(format!("Lemma 1: {real_edges} edges, {vertices} vertices, {hull} on the hull")));
    }
    Ok(Counts { vertices, triangles: real, hull, edges: real_edges })
}
