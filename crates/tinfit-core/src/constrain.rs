//! Constrained edges: segments between two vertices that the triangulation must keep as
//! edges (Section 4.4's ridge segments), whatever is inserted later.
//!
//! A segment is forced in by swaps (Sloan's method): collect the edges it crosses, swap each
//! whose quadrilateral is strictly convex until none crosses, flag the segment's two half-edges,
//! then restore the empty-circle property everywhere else by Lawson's swaps, which never swap a
//! flagged edge. A vertex lying exactly on the segment splits it there. Later insertions keep
//! the flags: a point on a constrained edge splits it into two constrained halves (see
//! [`crate::insert`]). The result is the constrained Delaunay triangulation.
//!
//! Constrained triangulations are not Delaunay, where TRIFIND's walk may cycle: insert the
//! points first and the segments last; the refinement then only inserts samples located from
//! the triangle that holds them.

use std::collections::VecDeque;

use crate::error::{Error, Result};
use crate::insert::Inserter;
use crate::mesh::{next, prev, triangle, GHOST};
use crate::predicates::{IntKernel, Kernel};

/// After a swap of half-edge `a` (twin `b`), the edges that sat at prev(b) and prev(a) sit at
/// `a` and `b`: re-point any remembered half-edge that followed them.
fn follow(list: &mut [u32], a: u32, b: u32) {
    let (ar, bl) = (prev(a), prev(b));
    for h in list.iter_mut() {
        if *h == bl {
            *h = a;
        } else if *h == ar {
            *h = b;
        }
    }
}

impl Inserter<IntKernel> {
    /// Starts keeping constraint flags (once; before the first segment).
    pub fn enable_constraints(&mut self) {
        if self.fixed.is_empty() {
            self.fixed = vec![false; self.mesh.verts.len().max(1)];
            self.out_edge = vec![u32::MAX; self.kernel.len()];
            for e in 0..self.mesh.verts.len() as u32 {
                let v = self.mesh.vert(e);
                if v != GHOST {
                    self.out_edge[v as usize] = e;
                }
            }
        }
    }

    /// Makes the segment between vertices `a` and `b` a chain of constrained edges (split at
    /// any vertex lying on it). Fails if it would cross another constraint.
    pub fn insert_segment(&mut self, a: u32, b: u32) -> Result<()> {
        self.enable_constraints();
        if a == b {
            return Ok(());
        }
        let bound = 4 * self.mesh.verts.len() + 64;
        let mut from = a;
        for _ in 0..bound {
            let to = self.force_edge(from, b)?;
            if to == b {
                return Ok(());
            }
            from = to;
        }
        Err(Error::Internal { function: "insert_segment", detail: format!("segment {a}–{b} did not close") })
    }

    /// Forces the edge from `from` towards `b`, up to the first vertex on the way (`b`, or a
    /// vertex lying exactly on the segment), flags it, and returns that vertex.
    fn force_edge(&mut self, from: u32, b: u32) -> Result<u32> {
        let (end, crossing) = self.crossings(from, b)?;
        let mut queue: VecDeque<u32> = crossing.into();
        let mut created = Vec::new();
        let bound = 16 * (queue.len() + 4) * (queue.len() + 4);
        let mut steps = 0usize;
        while let Some(e) = queue.pop_front() {
            steps += 1;
            if steps > bound {
                return Err(Error::Internal { function: "force_edge", detail: format!("swaps for {from}–{end} did not converge") });
            }
            let m = &self.mesh;
            let (u, v) = (m.vert(e), m.vert(next(e)));
            let (p, q) = (m.vert(prev(e)), m.vert(prev(m.twin(e))));
            let k = &self.kernel;
            // The quadrilateral u, q, v, p is strictly convex when p–q separates u from v.
            let convex = k.orient(p, q, u) * k.orient(p, q, v) < 0;
            if !convex {
                queue.push_back(e);
                continue;
            }
            let twin = self.mesh.twin(e);
            self.flip(e);
            follow(queue.make_contiguous(), e, twin);
            follow(&mut created, e, twin);
            // The new diagonal q–p lies at prev(e) (and its twin).
            let d = prev(e);
            let (s, t) = (self.mesh.vert(d), self.mesh.vert(next(d)));
            let k = &self.kernel;
            if k.orient(from, end, s) * k.orient(from, end, t) < 0 {
                queue.push_back(d);
            } else {
                created.push(d);
            }
        }
        let h = self
            .edge_between(from, end)
            .ok_or_else(|| Error::Internal { function: "force_edge", detail: format!("edge {from}–{end} missing after the swaps") })?;
        let twin = self.mesh.twin(h);
        self.set_fixed(h, true);
        self.set_fixed(twin, true);
        self.restore(created)?;
        Ok(end)
    }

    /// Lawson's swaps from the edges a forcing created, never across a constraint.
    fn restore(&mut self, edges: Vec<u32>) -> Result<()> {
        let mut stack = edges;
        let bound = 3 * self.mesh.len() + 64 + 8 * stack.len();
        let mut swaps = 0usize;
        while let Some(e) = stack.pop() {
            let t = self.mesh.twin(e);
            if self.mesh.is_ghost(triangle(e)) || self.mesh.is_ghost(triangle(t)) || !self.must_swap(e) {
                continue;
            }
            swaps += 1;
            if swaps > bound {
                return Err(Error::Internal { function: "restore", detail: format!("more than {bound} swaps") });
            }
            self.flip(e);
            follow(&mut stack, e, t);
            // After the swap, the quadrilateral's four outer edges sit at these half-edges.
            stack.extend_from_slice(&[e, next(t), t, next(e)]);
        }
        Ok(())
    }

    /// A half-edge from `u` to `v`, if they are joined.
    fn edge_between(&self, u: u32, v: u32) -> Option<u32> {
        let h0 = self.edge_from(u)?;
        let mut h = h0;
        for _ in 0..self.mesh.verts.len() {
            if self.mesh.vert(next(h)) == v {
                return Some(h);
            }
            h = self.mesh.twin(prev(h));
            if h == h0 {
                break;
            }
        }
        None
    }

    /// Some half-edge that starts at vertex `u`.
    fn edge_from(&self, u: u32) -> Option<u32> {
        let e = *self.out_edge.get(u as usize)?;
        (e != u32::MAX && self.mesh.vert(e) == u).then_some(e)
    }

    /// The edges the segment from vertex `from` towards `b` crosses, in order, up to the first
    /// vertex it reaches (`b`, or one exactly on it). An existing edge gives no crossings.
    fn crossings(&self, from: u32, b: u32) -> Result<(u32, Vec<u32>)> {
        let (m, k) = (&self.mesh, &self.kernel);
        let err = |detail: String| Error::Internal { function: "insert_segment", detail };
        let h0 = self.edge_from(from).ok_or_else(|| err(format!("vertex {from} is not in the mesh")))?;
        // Around `from`: an edge along the segment, or the triangle the segment leaves through.
        let mut h = h0;
        let mut exit = None;
        for _ in 0..m.verts.len() {
            let (x, y) = (m.vert(next(h)), m.vert(prev(h)));
            if x != GHOST {
                if x == b || (k.orient(from, b, x) == 0 && ahead(k, from, b, x)) {
                    return Ok((x, Vec::new()));
                }
                if y != GHOST && k.orient(from, x, b) > 0 && k.orient(from, y, b) < 0 {
                    exit = Some(next(h)); // the edge x→y, x right of the segment, y left
                    break;
                }
            }
            h = m.twin(prev(h));
            if h == h0 {
                break;
            }
        }
        let mut e = exit.ok_or_else(|| err(format!("no triangle at vertex {from} towards {b}")))?;
        let mut crossed = Vec::new();
        for _ in 0..m.verts.len() {
            if self.is_fixed(e) {
                return Err(Error::Parameter(format!("segments cross: vertices {from}–{b} and {}–{}", m.vert(e), m.vert(next(e)))));
            }
            crossed.push(e);
            let f = m.twin(e);
            let z = m.vert(prev(f));
            if z == GHOST {
                return Err(err(format!("segment {from}–{b} leaves the hull")));
            }
            let side = k.orient(from, b, z);
            if z == b || side == 0 {
                return Ok((z, crossed));
            }
            // f = y→x with x right and y left; go on through x→z (z left) or z→y (z right).
            e = if side > 0 { next(f) } else { prev(f) };
        }
        Err(err(format!("segment {from}–{b} did not reach its end")))
    }
}

/// Whether `x` (collinear with `from`–`b`) lies strictly between them.
fn ahead(k: &IntKernel, from: u32, b: u32, x: u32) -> bool {
    let (f, t, p) = (k.get(from), k.get(b), k.get(x));
    let dot = |u: [i64; 2], v: [i64; 2]| (u[0] as i128) * (v[0] as i128) + (u[1] as i128) * (v[1] as i128);
    let d = [t[0] - f[0], t[1] - f[1]];
    let w = [p[0] - f[0], p[1] - f[1]];
    dot(w, d) > 0 && dot(w, w) < dot(d, d)
}
