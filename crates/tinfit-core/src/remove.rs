//! Vertex removal: take a vertex's star out of the triangulation and refill the hole with the
//! Delaunay triangulation of its link polygon, so that the mesh stays (constrained) Delaunay.
//!
//! Removal is planned first and written later: [`Inserter::hole`] gathers the star and
//! computes the refill without touching the mesh, so that the caller can judge the refill (the
//! optimizer scans the samples under it) and write it with [`Inserter::fill`] only if it
//! keeps it.
//!
//! The refill is found by ear cutting: an ear (a, b, c) of the polygon is cut when it turns
//! counter-clockwise and no vertex of the link lies strictly inside its circumcircle. The
//! triangles of the new Delaunay triangulation inside the hole have empty circumcircles, so
//! such an ear always exists (a triangulation of a polygon has two ears), and every ear cut is
//! a triangle of some Delaunay triangulation of the remaining points; of cocircular choices
//! the first ear in polygon order wins, so ties are broken the same way every run.
//!
//! A vertex on the hull may be removed when it lies on the straight hull edge between its two
//! hull neighbours (the rectangle keeps its shape): the polygon is then its real fan closed by
//! that edge, and its two ghost triangles merge into one.
//!
//! ```text
//!        p2 ------ p1                 p2 ------ p1
//!       /  \      /  \               /  `-.     \
//!      /    \    /    \             /      `-.   \
//!    p3 ---- v ------- p0   ==>   p3 --------- `- p0      (interior: k star triangles
//!      \    /    \    /             \      .-'   /         become k − 2)
//!       \  /      \  /               \  .-'     /
//!        p4 ------ p5                 p4 ------ p5
//! ```

use crate::error::{Error, Result};
use crate::insert::Inserter;
use crate::mesh::{next, prev, triangle, GHOST};
use crate::predicates::Kernel;

/// The star of a vertex and the Delaunay refill of its hole, ready to be written.
#[derive(Clone, Debug, Default)]
pub struct Hole {
    /// The vertex to remove.
    pub vertex: u32,
    /// The link polygon, counter-clockwise: edge i runs from `polygon[i]` to `polygon[i + 1]`.
    pub polygon: Vec<u32>,
    /// For each polygon edge, the half-edge across it outside the hole (for a hull vertex, the
    /// closing edge has none yet: `u32::MAX`). No polygon edge is constrained.
    outer: Vec<u32>,
    /// The star's real triangles, whose slots the refill reuses: refill triangle j is written
    /// into `slots[j]`.
    pub slots: Vec<u32>,
    /// A hull vertex's two ghost triangles: (v, p_last, G) and (p0, v, G).
    ghosts: Option<[u32; 2]>,
    /// The refill: counter-clockwise vertex triples (`polygon.len() − 2` of them).
    pub refill: Vec<[u32; 3]>,
}

impl Hole {
    /// Whether the directed edge a→b is an edge of the polygon (then it has an outer twin).
    fn polygon_edge(&self, a: u32, b: u32) -> Option<usize> {
        let n = self.polygon.len();
        (0..n).find(|&i| self.polygon[i] == a && self.polygon[(i + 1) % n] == b)
    }

    /// Whether refill triangles `i` and `j` share an edge (a diagonal of the polygon: a polygon
    /// edge belongs to one refill triangle only); the edge's position in triangle `i` if so.
    pub fn shared_diagonal(&self, i: usize, j: usize) -> Option<usize> {
        let (s, t) = (self.refill[i], self.refill[j]);
        (0..3).find(|&k| {
            let (a, b) = (s[k], s[(k + 1) % 3]);
            (t[0] == b && t[1] == a) || (t[1] == b && t[2] == a) || (t[2] == b && t[0] == a)
        })
    }
}

impl<K: Kernel> Inserter<K> {
    /// Plans the removal of vertex `v`, reached by `out` (a half-edge leaving it), into `hole`:
    /// its star, its link polygon and the Delaunay refill. False when `v` may not go: an edge
    /// at `v` or of its link is constrained (both refill rules hold where the triangulation
    /// around the hole is Delaunay; a constrained link edge may hide a vertex from the hole),
    /// or `v` is a corner of the hull.
    pub fn hole(&self, v: u32, out: u32, hole: &mut Hole) -> Result<bool> {
        Ok(self.star(v, out, hole)? && {
            self.refill(hole)?;
            true
        })
    }

    /// The first half of [`Inserter::hole`]: the star and the link polygon, no refill yet (a
    /// caller may reject the removal from the link alone).
    pub fn star(&self, v: u32, out: u32, hole: &mut Hole) -> Result<bool> {
        let m = &self.mesh;
        hole.vertex = v;
        hole.polygon.clear();
        hole.outer.clear();
        hole.slots.clear();
        hole.ghosts = None;
        hole.refill.clear();
        if m.vert(out) != v {
            return Err(Error::Internal { function: "hole", detail: format!("half-edge {out} does not leave vertex {v}") });
        }
        // Rotate counter-clockwise around v once: from h leaving v, the next is twin(prev(h)).
        // Triangle (v, a, b) of h is a ghost when a or b is: (v, G, p0) comes just before a
        // hull vertex's real fan, (v, p_last, G) just after it.
        let bound = m.len();
        let (mut before, mut after) = (None, None); // (ghost triangle, real triangles seen before it)
        let mut h = out;
        for step in 0.. {
            if step > bound {
                return Err(Error::Internal { function: "hole", detail: format!("star of vertex {v} does not close") });
            }
            if self.is_fixed(h) {
                return Ok(false);
            }
            let (n, p) = (next(h), prev(h));
            let (a, b) = (m.vert(n), m.vert(p));
            if a == GHOST {
                before = Some((triangle(h), hole.slots.len()));
            } else if b == GHOST {
                after = Some((triangle(h), hole.slots.len()));
            } else {
                if self.is_fixed(n) {
                    return Ok(false);
                }
                hole.polygon.push(a);
                hole.outer.push(m.twin(n));
                hole.slots.push(triangle(h));
            }
            h = m.twin(p);
            if h == out {
                break;
            }
        }
        let k = &self.kernel;
        match (before, after) {
            (None, None) => {}
            (Some((g_before, i)), Some((g_after, j))) => {
                let n = hole.slots.len();
                if n == 0 || i % n != j % n {
                    return Ok(false); // the ghosts are not adjacent: not one fan
                }
                // Start the fan just after the ghosts: p0 first.
                for list in [&mut hole.polygon, &mut hole.outer, &mut hole.slots] {
                    list.rotate_left(i % n);
                }
                // The last real triangle (v, p_last, ·) closes the fan at p_last: v must lie on
                // the straight hull edge p_last → p0 (the hull keeps its shape).
                let last = hole.slots[n - 1];
                let e = (3 * last..3 * last + 3).find(|&e| m.vert(e) == v).unwrap_or(3 * last);
                let p_last = m.vert(prev(e));
                let p0 = hole.polygon[0];
                if k.orient(p_last, v, p0) != 0 {
                    return Ok(false); // a corner
                }
                hole.polygon.push(p_last);
                hole.outer.push(u32::MAX);
                hole.ghosts = Some([g_after, g_before]);
            }
            _ => return Ok(false),
        }
        Ok(hole.polygon.len() >= 3)
    }

    /// The second half of [`Inserter::hole`]: the Delaunay refill of a gathered star.
    pub fn refill(&self, hole: &mut Hole) -> Result<()> {
        match hole.ghosts {
            None => devillers_refill(&self.kernel, hole.vertex, &hole.polygon, &mut hole.refill),
            Some(_) => delaunay_refill(&self.kernel, &hole.polygon, &mut hole.refill),
        }
    }

    /// Writes a planned removal: the refill takes the first of the star's triangle slots, the
    /// others are freed (see [`crate::mesh`]), a hull vertex's two ghosts become one. The mesh
    /// must not have changed since [`Inserter::hole`] planned it.
    pub fn fill(&mut self, hole: &Hole) -> Result<()> {
        let n = hole.refill.len();
        let slots = &hole.slots;
        // An interior star of k triangles becomes k − 2; a hull vertex's fan of m, m − 1.
        if n > slots.len() {
            return Err(Error::Internal { function: "fill", detail: format!("{n} triangles for {} slots", slots.len()) });
        }
        // The new ghost (p0, p_last, G) in the slot of (p0, v, G); its edge p0 → p_last is the
        // twin of the refill's closing edge.
        let mut closing_twin = u32::MAX;
        if let Some([after, before]) = hole.ghosts {
            let m = &self.mesh;
            let (p0, p_last) = (hole.polygon[0], *hole.polygon.last().unwrap_or(&0));
            // In (v, p_last, G): p_last → G meets the next ghost; in (p0, v, G): G → p0 the
            // previous one.
            let e_last = (3 * after..3 * after + 3).find(|&e| m.vert(e) == p_last).unwrap_or(3 * after);
            let e_first = (3 * before..3 * before + 3).find(|&e| m.vert(e) == GHOST).unwrap_or(3 * before);
            let (tw_last, tw_first) = (m.twin(e_last), m.twin(e_first));
            let g = 3 * before;
            self.mesh.set_vert(g, p0);
            self.mesh.set_vert(g + 1, p_last);
            self.mesh.set_vert(g + 2, GHOST);
            self.mesh.link(g + 1, tw_last);
            self.mesh.link(g + 2, tw_first);
            for e in g..g + 3 {
                self.set_fixed(e, false);
            }
            self.mesh.kill(after);
            for e in 3 * after..3 * after + 3 {
                self.set_fixed(e, false);
            }
            self.set_out_edge(p_last, g + 1);
            closing_twin = g;
        }
        for (j, tri) in hole.refill.iter().enumerate() {
            let e0 = 3 * slots[j];
            for (i, &c) in tri.iter().enumerate() {
                self.mesh.set_vert(e0 + i as u32, c);
            }
        }
        for &t in &slots[n..] {
            self.mesh.kill(t);
            for e in 3 * t..3 * t + 3 {
                self.set_fixed(e, false);
            }
        }
        // Twins: polygon edges meet their outer half-edges, diagonals each other.
        for j in 0..n {
            let e0 = 3 * slots[j];
            for i in 0..3u32 {
                let e = e0 + i;
                let (a, b) = (hole.refill[j][i as usize], hole.refill[j][(i as usize + 1) % 3]);
                if let Some(p) = hole.polygon_edge(a, b) {
                    let twin = if hole.outer[p] == u32::MAX { closing_twin } else { hole.outer[p] };
                    self.mesh.link(e, twin);
                    self.set_fixed(e, false);
                } else {
                    let Some((jj, ii)) = (0..n).find_map(|jj| {
                        let t = hole.refill[jj];
                        (0..3).find(|&ii| t[ii] == b && t[(ii + 1) % 3] == a).map(|ii| (jj, ii))
                    }) else {
                        return Err(Error::Internal { function: "fill", detail: format!("diagonal {a}–{b} of the refill has no twin") });
                    };
                    self.mesh.link(e, 3 * slots[jj] + ii as u32);
                    self.set_fixed(e, false);
                }
                self.set_out_edge(a, e);
            }
        }
        if (hole.vertex as usize) < self.out_edge.len() {
            self.set_out_edge(hole.vertex, u32::MAX);
        }
        self.last = slots[0];
        Ok(())
    }
}

/// The Delaunay refill of an interior vertex `v`'s hole after Devillers ("On deletion in
/// Delaunay triangulations", 1999): every ear of the refill has `v` inside its circumcircle
/// (or its triangle would have been Delaunay with v present), and of the ears that turn
/// counter-clockwise, the one whose circle holds v least deeply — the highest power of v,
/// −incircle(a, b, c, v) / orient(a, b, c) for the CCW ear (a, b, c) — is Delaunay. Two ears
/// compare by cross multiplication, exactly (ties: the first in polygon order). O(k²) exact tests for a link of
/// k vertices, against O(k³) for the empty-circle rule, to which kernels without exact values
/// fall back ([`delaunay_refill`]).
pub fn devillers_refill<K: Kernel>(k: &K, v: u32, polygon: &[u32], out: &mut Vec<[u32; 3]>) -> Result<()> {
    let n = polygon.len();
    if !(4..=MAX_DEVILLERS).contains(&n) {
        return delaunay_refill(k, polygon, out);
    }
    // The polygon left and each position's ear (i − 1, i, i + 1) as (orient, incircle of v), on
    // the stack: this runs once per removal tried.
    let mut left = [0u32; MAX_DEVILLERS];
    left[..n].copy_from_slice(polygon);
    let ear = |left: &[u32], i: usize| {
        let m = left.len();
        k.exact_power(left[(i + m - 1) % m], left[i], left[(i + 1) % m], v).unwrap_or((0, 0))
    };
    let mut ears = [(0i128, 0i128); MAX_DEVILLERS];
    for i in 0..n {
        // (Once every ear of the first polygon has exact values, every later ear has: its
        // points are among theirs.)
        match k.exact_power(left[(i + n - 1) % n], left[i], left[(i + 1) % n], v) {
            Some(e) => ears[i] = e,
            None => return delaunay_refill(k, polygon, out),
        }
    }
    out.clear();
    let mut m = n;
    while m > 3 {
        // Highest power −I/O (O > 0): ear i beats best b when −I_i/O_i > −I_b/O_b, i.e.
        // I_i·O_b < I_b·O_i.
        let mut best: Option<usize> = None;
        for i in 0..m {
            let (o, c) = ears[i];
            if o <= 0 {
                continue;
            }
            if best.is_none_or(|b| c * ears[b].0 < ears[b].1 * o) {
                best = Some(i);
            }
        }
        let Some(i) = best else {
            return Err(Error::Internal { function: "devillers_refill", detail: format!("no convex ear in a hole of {m} vertices") });
        };
        out.push([left[(i + m - 1) % m], left[i], left[(i + 1) % m]]);
        left.copy_within(i + 1..m, i);
        ears.copy_within(i + 1..m, i);
        m -= 1;
        let (before, after) = ((i + m - 1) % m, i % m);
        ears[before] = ear(&left[..m], before);
        ears[after] = ear(&left[..m], after);
    }
    if k.orient(left[0], left[1], left[2]) <= 0 {
        return Err(Error::Internal { function: "devillers_refill", detail: "the last triangle of a hole is not counter-clockwise".into() });
    }
    out.push([left[0], left[1], left[2]]);
    Ok(())
}

/// Links longer than this (rare: Delaunay vertices have six neighbours on average) take the
/// empty-circle rule.
const MAX_DEVILLERS: usize = 24;

/// The Delaunay triangulation of the simple, counter-clockwise `polygon` (a removed vertex's
/// link) by ear cutting: the first ear in polygon order that turns counter-clockwise and has no
/// polygon vertex strictly inside its circumcircle.
pub fn delaunay_refill<K: Kernel>(k: &K, polygon: &[u32], out: &mut Vec<[u32; 3]>) -> Result<()> {
    out.clear();
    let mut left: Vec<u32> = polygon.to_vec();
    while left.len() > 3 {
        let n = left.len();
        let ear = (0..n).find(|&i| {
            let (a, b, c) = (left[(i + n - 1) % n], left[i], left[(i + 1) % n]);
            k.orient(a, b, c) > 0 && polygon.iter().all(|&d| d == a || d == b || d == c || k.incircle(a, b, c, d) <= 0)
        });
        let Some(i) = ear else {
            return Err(Error::Internal { function: "delaunay_refill", detail: format!("no Delaunay ear in a hole of {n} vertices") });
        };
        out.push([left[(i + n - 1) % n], left[i], left[(i + 1) % n]]);
        left.remove(i);
    }
    if k.orient(left[0], left[1], left[2]) <= 0 {
        return Err(Error::Internal { function: "delaunay_refill", detail: "the last triangle of a hole is not counter-clockwise".into() });
    }
    out.push([left[0], left[1], left[2]]);
    Ok(())
}
