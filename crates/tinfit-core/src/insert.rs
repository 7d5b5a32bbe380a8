//! Point location (TRIFIND), insertion (split into three, or four on an edge) and Lawson's
//! swaps, shared by TRIBUILD and the terrain refinement.
//!
//! The mesh is closed by ghost triangles (see [`crate::mesh`]); for a ghost triangle (x, y, G)
//! whose real edge is x→y, the "circumcircle" is the open half-plane to the left of x→y, the
//! outside of the hull. With that reading, points outside the hull are located, split and
//! swapped exactly like points inside it.

use crate::error::{Error, Result};
use crate::mesh::{next, prev, triangle, Mesh, GHOST};
use crate::predicates::Kernel;

/// Where a point falls in the triangulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// Strictly inside real triangle `t`.
    Face(u32),
    /// On the relative interior of half-edge `e`'s segment.
    Edge(u32),
    /// On the vertex half-edge `e` starts at: the point duplicates it.
    Vertex(u32),
    /// Outside the hull, strictly beyond the real edge of ghost triangle `t`.
    Outside(u32),
}

/// Incremental Delaunay insertion over a kernel: the mesh plus the scratch state of the walk
/// and of the swap stack, reused from one insertion to the next.
pub struct Inserter<K: Kernel> {
    /// The points (owned, or borrowed through `&K`, which is a kernel too).
    pub kernel: K,
    pub mesh: Mesh,
    /// A real triangle near the last insertion: where TRIFIND starts.
    pub last: u32,
    /// Triangles created or changed by the last insertion (the refinement rescans them).
    pub touched: Vec<u32>,
    /// Swaps made by legalize (reported by the refinement).
    pub swaps: u64,
    /// Per half-edge: whether it is (half of) a constrained edge, which no swap may remove and
    /// whose splits stay constrained. Empty while there are no constraints (see
    /// [`crate::constrain`]).
    pub fixed: Vec<bool>,
    /// With constraints: for each vertex, some half-edge starting at it (kept current by every
    /// split and swap), so that segments find their way around a vertex without a search.
    pub out_edge: Vec<u32>,
    stack: Vec<u32>,
    /// While a tentative change is open (see [`Inserter::begin`]): the overwritten constraint
    /// flags and out-edges, in order, and the number of points when it began.
    tentative: bool,
    undo_fixed: Vec<(u32, bool)>,
    undo_out_edge: Vec<(u32, u32)>,
    points_at_begin: usize,
}

impl<K: Kernel> Inserter<K> {
    pub fn new(kernel: K, mesh: Mesh) -> Self {
        let last = (0..mesh.len() as u32).find(|&t| !mesh.is_ghost(t)).unwrap_or(0);
        Inserter {
            kernel,
            mesh,
            last,
            touched: Vec::new(),
            swaps: 0,
            fixed: Vec::new(),
            out_edge: Vec::new(),
            stack: Vec::with_capacity(64),
            tentative: false,
            undo_fixed: Vec::new(),
            undo_out_edge: Vec::new(),
            points_at_begin: 0,
        }
    }

    /// Whether half-edge `e` is constrained.
    #[inline(always)]
    pub fn is_fixed(&self, e: u32) -> bool {
        !self.fixed.is_empty() && self.fixed.get(e as usize).copied().unwrap_or(false)
    }

    /// Records that half-edge `e` starts at vertex `v` (with constraints on).
    #[inline(always)]
    pub(crate) fn set_out_edge(&mut self, v: u32, e: u32) {
        let i = v as usize;
        if i >= self.out_edge.len() {
            self.out_edge.resize(i + 1, u32::MAX);
        }
        if self.tentative {
            self.undo_out_edge.push((v, self.out_edge[i]));
        }
        self.out_edge[i] = e;
    }

    /// After half-edge `e` stopped starting at vertex `v`, points `v`'s entry at `instead`.
    #[inline(always)]
    fn moved_out_edge(&mut self, v: u32, e: u32, instead: u32) {
        if self.out_edge.get(v as usize) == Some(&e) {
            self.set_out_edge(v, instead);
        }
    }

    /// Sets the constraint flag of half-edge `e` (the flags are sized to the mesh first).
    #[inline(always)]
    pub(crate) fn set_fixed(&mut self, e: u32, on: bool) {
        if !self.fixed.is_empty() {
            if self.fixed.len() < self.mesh.verts.len() {
                self.fixed.resize(self.mesh.verts.len(), false);
            }
            if self.tentative {
                self.undo_fixed.push((e, self.fixed[e as usize]));
            }
            self.fixed[e as usize] = on;
        }
    }

    /// Opens a tentative change: every later write to the mesh, the constraint flags and the
    /// out-edges can be taken back by [`Inserter::rollback`] (points added since are dropped
    /// by the caller, which owns the kernel's type), or kept by [`Inserter::commit`].
    pub fn begin(&mut self) {
        self.mesh.begin();
        self.undo_fixed.clear();
        self.undo_out_edge.clear();
        self.points_at_begin = self.kernel.len();
        self.tentative = true;
    }

    /// Keeps the tentative change.
    pub fn commit(&mut self) {
        self.mesh.commit();
        self.tentative = false;
    }

    /// Takes the tentative change back; returns the number of points when it began.
    pub fn rollback(&mut self) -> usize {
        self.mesh.rollback();
        self.tentative = false;
        for &(e, on) in self.undo_fixed.iter().rev() {
            self.fixed[e as usize] = on;
        }
        for &(v, e) in self.undo_out_edge.iter().rev() {
            self.out_edge[v as usize] = e;
        }
        if !self.fixed.is_empty() {
            self.fixed.truncate(self.mesh.verts.len());
        }
        self.out_edge.truncate(self.out_edge.len().min(self.points_at_begin));
        self.points_at_begin
    }

    /// TRIFIND: walks from the last triangle towards `p`, crossing any edge that has `p`
    /// strictly on its far side. On a Delaunay triangulation this walk cannot cycle; it is
    /// bounded anyway and reports an internal error rather than spinning.
    pub fn locate(&self, p: u32) -> Result<Location> {
        let (m, k) = (&self.mesh, &self.kernel);
        let mut t = self.last;
        let mut entry = u32::MAX; // half-edge we came in through (p is strictly left of it)
        let bound = m.len() + 8;
        for _ in 0..bound {
            let e0 = 3 * t;
            // Start with the edge after the entry edge, so the walk does not look back.
            let first = if entry == u32::MAX { e0 } else { next(entry) };
            let mut signs = [1i32; 3];
            let mut crossed = false;
            let mut e = first;
            for _ in 0..3 {
                if e != entry {
                    let s = k.orient(m.vert(e), m.vert(next(e)), p);
                    if s < 0 {
                        let f = m.twin(e);
                        let u = triangle(f);
                        if m.is_ghost(u) {
                            return Ok(Location::Outside(u));
                        }
                        t = u;
                        entry = f;
                        crossed = true;
                        break;
                    }
                    signs[(e - e0) as usize] = s;
                }
                e = next(e);
            }
            if crossed {
                continue;
            }
            // The edges p lies on (no allocation: this runs once per insertion).
            let mut on = [0u32; 3];
            let mut n_on = 0;
            for i in 0..3u32 {
                if signs[i as usize] == 0 {
                    on[n_on] = i;
                    n_on += 1;
                }
            }
            return Ok(match &on[..n_on] {
                [] => Location::Face(t),
                [i] => Location::Edge(e0 + i),
                // Two edges through p: p is the vertex they share.
                [i, j] => {
                    let (ei, ej) = (e0 + i, e0 + j);
                    Location::Vertex(if m.vert(next(ei)) == m.vert(ej) { ej } else { ei })
                }
                _ => return Err(Error::Internal { function: "locate", detail: format!("triangle {t} is degenerate") }),
            });
        }
        Err(Error::Internal { function: "locate", detail: format!("walk exceeded {bound} steps") })
    }

    /// Inserts point `p`, which must not coincide with a vertex, at `loc`; restores the
    /// Delaunay property with Lawson's swaps. Returns a half-edge that starts at `p`.
    pub fn insert_at(&mut self, p: u32, loc: Location) -> Result<u32> {
        self.touched.clear();
        let out = match loc {
            Location::Face(t) | Location::Outside(t) => self.split_triangle(p, t),
            Location::Edge(e) => self.split_edge(p, e),
            Location::Vertex(e) => {
                return Err(Error::Internal { function: "insert_at", detail: format!("point {p} coincides with vertex {}", self.mesh.vert(e)) })
            }
        };
        self.legalize()?;
        // Leave `last` on a real triangle around p: rotate p's star until one is found.
        let mut h = out;
        for _ in 0..self.mesh.len() {
            if !self.mesh.is_ghost(triangle(h)) {
                self.last = triangle(h);
                return Ok(out);
            }
            h = self.mesh.twin(prev(h));
        }
        Err(Error::Internal { function: "insert_at", detail: format!("point {p} has no real triangle") })
    }

    /// Locates and inserts `p`. When `p` coincides with a vertex `v`, nothing is inserted and
    /// the larger of the two indices is returned as the duplicate: of coincident points the
    /// lowest index is kept, whatever the insertion order.
    pub fn insert(&mut self, p: u32) -> Result<Option<u32>> {
        match self.locate(p)? {
            Location::Vertex(e) => {
                let v = self.mesh.vert(e);
                if p < v {
                    self.relabel(e, p)?;
                    return Ok(Some(v));
                }
                Ok(Some(p))
            }
            loc => self.insert_at(p, loc).map(|_| None),
        }
    }

    /// Renames the vertex half-edge `e` starts at to `p` (a coincident point), around its star.
    fn relabel(&mut self, e: u32, p: u32) -> Result<()> {
        let mut h = e;
        for _ in 0..self.mesh.len() {
            self.mesh.set_vert(h, p);
            h = self.mesh.twin(prev(h));
            if h == e {
                return Ok(());
            }
        }
        Err(Error::Internal { function: "relabel", detail: format!("star of vertex {p} does not close") })
    }

    /// Splits triangle t = (a, b, c) into (a, b, p), (b, c, p), (c, a, p).
    fn split_triangle(&mut self, p: u32, t: u32) -> u32 {
        let e0 = 3 * t;
        let (fixed1, fixed2) = (self.is_fixed(e0 + 1), self.is_fixed(e0 + 2));
        let m = &mut self.mesh;
        let [a, b, c] = m.corners(t);
        let (t1, t2) = (m.twin(e0 + 1), m.twin(e0 + 2));
        m.set_vert(e0 + 2, p);
        let n1 = m.add_triangle(b, c, p);
        let n2 = m.add_triangle(c, a, p);
        m.link(n1, t1);
        m.link(n2, t2);
        m.link(n1 + 2, e0 + 1);
        m.link(n2 + 1, e0 + 2);
        m.link(n2 + 2, n1 + 1);
        self.touched.extend_from_slice(&[t, triangle(n1), triangle(n2)]);
        self.stack.extend_from_slice(&[e0, n1, n2]);
        if !self.fixed.is_empty() {
            // The outer edges b→c and c→a moved to n1 and n2; the spokes to p are new.
            for (e, on) in [(n1, fixed1), (n2, fixed2), (e0 + 1, false), (e0 + 2, false)] {
                self.set_fixed(e, on);
            }
            for e in [n1 + 1, n1 + 2, n2 + 1, n2 + 2] {
                self.set_fixed(e, false);
            }
            // e0 + 2 now starts at p instead of c; n1 + 1 = c→p.
            let c = self.mesh.vert(n1 + 1);
            self.moved_out_edge(c, e0 + 2, n1 + 1);
            self.set_out_edge(p, e0 + 2);
        }
        e0 + 2
    }

    /// Splits edge e = a→b, shared by t = (a, b, c) and u = (b, a, d), at p into
    /// (a, p, c), (p, b, c), (b, p, d), (p, a, d).
    fn split_edge(&mut self, p: u32, e: u32) -> u32 {
        let f = self.mesh.twin(e);
        let (e1, e2) = (next(e), prev(e));
        let (f1, f2) = (next(f), prev(f));
        let (fixed_e, fixed_e1, fixed_f1) = (self.is_fixed(e), self.is_fixed(e1), self.is_fixed(f1));
        let m = &mut self.mesh;
        let (a, b, c, d) = (m.vert(e), m.vert(f), m.vert(e2), m.vert(f2));
        let (te1, tf1) = (m.twin(e1), m.twin(f1));
        m.set_vert(e1, p);
        m.set_vert(f1, p);
        let n1 = m.add_triangle(p, b, c);
        let n2 = m.add_triangle(p, a, d);
        m.link(n1 + 1, te1);
        m.link(n2 + 1, tf1);
        m.link(n1 + 2, e1);
        m.link(n2 + 2, f1);
        m.link(e, n2);
        m.link(f, n1);
        self.touched.extend_from_slice(&[triangle(e), triangle(f), triangle(n1), triangle(n2)]);
        self.stack.extend_from_slice(&[e2, n1 + 1, f2, n2 + 1]);
        if !self.fixed.is_empty() {
            // Both halves of a split constraint stay constrained; b→c and a→d moved to n1 + 1
            // and n2 + 1; the edges to c and d through p are new.
            for (h, on) in [(e, fixed_e), (f, fixed_e), (n1, fixed_e), (n2, fixed_e), (n1 + 1, fixed_e1), (n2 + 1, fixed_f1)] {
                self.set_fixed(h, on);
            }
            for h in [e1, f1, n1 + 2, n2 + 2] {
                self.set_fixed(h, false);
            }
            // e1 now starts at p instead of b, f1 at p instead of a; n1 + 1 = b→c, n2 + 1 = a→d.
            let (b, a) = (self.mesh.vert(n1 + 1), self.mesh.vert(n2 + 1));
            self.moved_out_edge(b, e1, n1 + 1);
            self.moved_out_edge(a, f1, n2 + 1);
            self.set_out_edge(p, e1);
        }
        e1
    }

    /// Whether half-edge `a` (opposite the new point p0 in its triangle) must be swapped: the
    /// apex p1 across it lies strictly inside the circle of (pr, pl, p0). Ghost triangles use
    /// their half-plane; an edge of the hull itself (p1 = ghost) is never swapped.
    #[inline(always)]
    pub(crate) fn must_swap(&self, a: u32) -> bool {
        if self.is_fixed(a) {
            return false;
        }
        let m = &self.mesh;
        let b = m.twin(a);
        let (p0, pr, pl, p1) = (m.vert(prev(a)), m.vert(a), m.vert(next(a)), m.vert(prev(b)));
        let k = &self.kernel;
        if p1 == GHOST {
            false
        } else if pr == GHOST {
            k.orient(pl, p0, p1) > 0
        } else if pl == GHOST {
            k.orient(p0, pr, p1) > 0
        } else {
            k.incircle(pr, pl, p0, p1) > 0
        }
    }

    /// Lawson's local optimisation, propagated with an explicit stack of half-edges, each
    /// opposite the new point p0 in its triangle:
    ///
    /// ```text
    ///            pl                        pl
    ///           /|\                       /  \
    ///          / | \                     / a  \
    ///       al/  |  \                   / t0   \
    ///        /   |   \                 /        \
    ///      p0  t0a b t1 p1    ==>    p0 ar ---- bl p1
    ///        \   |   /                 \        /
    ///       ar\  |  /bl                 \  t1  /
    ///          \ | /                     \ br /
    ///           \|/                       \  /
    ///            pr                        pr
    /// ```
    ///
    /// Before: t0 = (pr, pl, p0) with edges a, al, ar; t1 = (pl, pr, p1) with edges b, br, bl.
    /// After:  t0 = (p1, pl, p0), t1 = (p0, pr, p1); the new diagonal is ar–bl, and the edges
    /// to test next are a and br, again opposite p0.
    fn legalize(&mut self) -> Result<()> {
        let bound = 3 * self.mesh.len() + 64;
        let mut swaps = 0usize;
        while let Some(a) = self.stack.pop() {
            if !self.must_swap(a) {
                continue;
            }
            swaps += 1;
            self.swaps += 1;
            if swaps > bound {
                self.stack.clear();
                return Err(Error::Internal { function: "legalize", detail: format!("more than {bound} swaps") });
            }
            let br = next(self.mesh.twin(a));
            self.flip(a);
            self.stack.push(a);
            self.stack.push(br);
        }
        Ok(())
    }

    /// Swaps the diagonal of the quadrilateral around half-edge `a` (see [`Self::legalize`]'s
    /// diagram): afterwards `a` and its old twin `b` hold the outer edges p1→pl and p0→pr, and
    /// ar–bl is the new diagonal p0–p1. Constraint flags move with their edges.
    pub(crate) fn flip(&mut self, a: u32) {
        let m = &mut self.mesh;
        let b = m.twin(a);
        let (ar, bl) = (prev(a), prev(b));
        let (p0, p1) = (m.vert(ar), m.vert(bl));
        let (pr, pl) = (m.vert(a), m.vert(b));
        let (hbl, har) = (m.twin(bl), m.twin(ar));
        m.set_vert(a, p1);
        m.set_vert(b, p0);
        m.link(a, hbl);
        m.link(b, har);
        m.link(ar, bl);
        if !self.fixed.is_empty() {
            let (fixed_bl, fixed_ar) = (self.is_fixed(bl), self.is_fixed(ar));
            self.set_fixed(a, fixed_bl);
            self.set_fixed(b, fixed_ar);
            self.set_fixed(ar, false);
            self.set_fixed(bl, false);
            // a now starts at p1 instead of pr, b at p0 instead of pl; next(b) = pr→p1 and
            // next(a) = pl→p0 still start there.
            self.moved_out_edge(pr, a, next(b));
            self.moved_out_edge(pl, b, next(a));
        }
        self.touched.push(triangle(a));
        self.touched.push(triangle(b));
    }
}
