//! The triangulation: half-edges in flat arrays, closed by a ghost vertex.
//!
//! Triangle `t` owns the half-edges `3t`, `3t+1`, `3t+2`, counter-clockwise. For a half-edge `e`:
//!
//! * `verts[e]` — the vertex `e` starts at; `e` runs from `verts[e]` to `verts[next(e)]`;
//! * `twins[e]` — the opposite half-edge of the neighbouring triangle;
//! * `next(e)`, `prev(e)` — the following / preceding half-edge of the same triangle;
//! * `triangle(e)` — `e / 3`.
//!
//! This is Appendix B's structure (three vertices and three neighbours per triangle, CCW) in
//! half-edge form: the neighbour across `e` is `triangle(twins[e])`.
//!
//! Every hull edge is closed off by a *ghost triangle* whose third vertex is [`GHOST`], a vertex
//! "at infinity". The surface is then closed: every half-edge has a twin, and points outside the
//! hull are inserted by the same split-and-swap code as points inside it. Only [`Mesh::link`]
//! (and [`Mesh::kill`], for a freed slot) writes twins, only [`Mesh::set_vert`] and
//! [`Mesh::add_triangle`] write vertices; while an
//! undo log is open ([`Mesh::begin`]), every write is logged so that [`Mesh::rollback`] can
//! restore the mesh as it was (the optimizer's tentative moves).
//!
//! A triangle whose three corners are all [`GHOST`] is *dead*: a slot freed by a vertex
//! removal, owned by no one, skipped like a ghost, and dropped by [`Mesh::compact`].

pub const GHOST: u32 = u32::MAX;

/// The result of a triangulation by either engine (TRIBUILD, divide and conquer): the closed
/// mesh and the points that were skipped because they coincide with an earlier vertex.
#[derive(Debug)]
pub struct Triangulation {
    pub mesh: Mesh,
    pub duplicates: Vec<u32>,
}

#[inline(always)]
pub fn next(e: u32) -> u32 {
    if e % 3 == 2 {
        e - 2
    } else {
        e + 1
    }
}

#[inline(always)]
pub fn prev(e: u32) -> u32 {
    if e.is_multiple_of(3) {
        e + 2
    } else {
        e - 1
    }
}

#[inline(always)]
pub fn triangle(e: u32) -> u32 {
    e / 3
}

#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Start vertex of each half-edge.
    pub verts: Vec<u32>,
    /// Twin of each half-edge.
    pub twins: Vec<u32>,
    /// The undo log of a tentative change (see [`Mesh::begin`]).
    undo: Undo,
}

#[derive(Clone, Debug, Default)]
struct Undo {
    open: bool,
    /// Half-edges when the change began: later triangles are dropped by a rollback.
    len: usize,
    /// Every overwritten (half-edge, old value), in order.
    verts: Vec<(u32, u32)>,
    twins: Vec<(u32, u32)>,
}

impl Mesh {
    pub fn with_capacity(triangles: usize) -> Self {
        Mesh { verts: Vec::with_capacity(3 * triangles), twins: Vec::with_capacity(3 * triangles), undo: Undo::default() }
    }

    /// A mesh of the given half-edge arrays (3 per triangle).
    pub fn from_arrays(verts: Vec<u32>, twins: Vec<u32>) -> Self {
        Mesh { verts, twins, undo: Undo::default() }
    }

    /// Number of triangles, ghosts included.
    #[inline(always)]
    pub fn len(&self) -> usize {
        self.verts.len() / 3
    }

    #[inline(always)]
    pub fn is_empty(&self) -> bool {
        self.verts.is_empty()
    }

    /// Appends triangle (a, b, c) with unlinked twins; returns its first half-edge.
    #[inline(always)]
    pub fn add_triangle(&mut self, a: u32, b: u32, c: u32) -> u32 {
        let e = self.verts.len() as u32;
        self.verts.extend_from_slice(&[a, b, c]);
        self.twins.extend_from_slice(&[u32::MAX, u32::MAX, u32::MAX]);
        e
    }

    /// Makes `a` and `b` twins. The only writer of `twins`.
    #[inline(always)]
    pub fn link(&mut self, a: u32, b: u32) {
        if self.undo.open {
            self.undo.twins.push((a, self.twins[a as usize]));
            self.undo.twins.push((b, self.twins[b as usize]));
        }
        self.twins[a as usize] = b;
        self.twins[b as usize] = a;
    }

    /// Makes half-edge `e` start at vertex `v`.
    #[inline(always)]
    pub fn set_vert(&mut self, e: u32, v: u32) {
        if self.undo.open {
            self.undo.verts.push((e, self.verts[e as usize]));
        }
        self.verts[e as usize] = v;
    }

    /// Opens an undo log: from here every write can be taken back by [`Mesh::rollback`], or
    /// kept by [`Mesh::commit`]. Not nested.
    pub fn begin(&mut self) {
        let u = &mut self.undo;
        u.verts.clear();
        u.twins.clear();
        u.len = self.verts.len();
        u.open = true;
    }

    /// Keeps every write since [`Mesh::begin`] and closes the log.
    pub fn commit(&mut self) {
        self.undo.open = false;
    }

    /// Takes back every write since [`Mesh::begin`], latest first, drops the triangles added
    /// since, and closes the log.
    pub fn rollback(&mut self) {
        let u = &mut self.undo;
        u.open = false;
        for &(e, v) in u.verts.iter().rev() {
            self.verts[e as usize] = v;
        }
        for &(e, t) in u.twins.iter().rev() {
            self.twins[e as usize] = t;
        }
        self.verts.truncate(u.len);
        self.twins.truncate(u.len);
    }

    /// Whether triangle `t` is a freed slot (see the module doc).
    #[inline(always)]
    pub fn is_dead(&self, t: u32) -> bool {
        self.verts[3 * t as usize] == GHOST && self.verts[3 * t as usize + 1] == GHOST
    }

    /// Frees triangle `t`'s slot: its corners become [`GHOST`] and its twins point at
    /// themselves (nothing live points at it any more).
    pub fn kill(&mut self, t: u32) {
        for e in 3 * t..3 * t + 3 {
            self.set_vert(e, GHOST);
            if self.undo.open {
                self.undo.twins.push((e, self.twins[e as usize]));
            }
            self.twins[e as usize] = e;
        }
    }

    /// Drops the dead triangles, keeping the others in order (nothing else may hold triangle or
    /// half-edge numbers: see [`Mesh::renumber`] for moving such state along).
    pub fn compact(&mut self) {
        let mut index = self.compaction();
        let kept = self.len() - self.verts.chunks_exact(3).filter(|c| c[0] == GHOST && c[1] == GHOST).count();
        self.renumber(&mut index, kept, |_, _| {});
    }

    /// The renumbering that [`Mesh::compact`] applies: live triangles in order, the dead after them.
    pub fn compaction(&self) -> Vec<u32> {
        let n = self.len() as u32;
        let live = (0..n).filter(|&t| !self.is_dead(t)).count() as u32;
        let (mut next_live, mut next_dead) = (0u32, live);
        (0..n)
            .map(|t| {
                let slot = if self.is_dead(t) { &mut next_dead } else { &mut next_live };
                *slot += 1;
                *slot - 1
            })
            .collect()
    }

    /// Moves every triangle t to `index[t]` (a permutation of the triangles), in place, and
    /// keeps the first `kept`; the others must be dead (nothing live points at them). Twins are
    /// renumbered along; `swap(a, b)` exchanges the caller's own per-triangle state at a and b
    /// (state that holds triangle numbers as values the caller renumbers itself, first:
    /// `index` is used up, left the identity). In place, so that a big mesh is never held
    /// twice.
    pub fn renumber(&mut self, index: &mut [u32], kept: usize, mut swap: impl FnMut(usize, usize)) {
        debug_assert!(!self.undo.open && index.len() == self.len());
        for tw in self.twins.iter_mut() {
            *tw = 3 * index[triangle(*tw) as usize] + *tw % 3;
        }
        // Cycle by cycle: put the triangle at i where it belongs until i holds its own.
        for i in 0..index.len() {
            while index[i] as usize != i {
                let j = index[i] as usize;
                for k in 0..3 {
                    self.verts.swap(3 * i + k, 3 * j + k);
                    self.twins.swap(3 * i + k, 3 * j + k);
                }
                swap(i, j);
                index.swap(i, j);
            }
        }
        self.verts.truncate(3 * kept);
        self.twins.truncate(3 * kept);
    }

    #[inline(always)]
    pub fn vert(&self, e: u32) -> u32 {
        self.verts[e as usize]
    }

    #[inline(always)]
    pub fn twin(&self, e: u32) -> u32 {
        self.twins[e as usize]
    }

    /// Whether triangle `t` has the ghost vertex as a corner.
    #[inline(always)]
    pub fn is_ghost(&self, t: u32) -> bool {
        let i = 3 * t as usize;
        self.verts[i] == GHOST || self.verts[i + 1] == GHOST || self.verts[i + 2] == GHOST
    }

    /// The three vertices of triangle `t`.
    #[inline(always)]
    pub fn corners(&self, t: u32) -> [u32; 3] {
        let i = 3 * t as usize;
        [self.verts[i], self.verts[i + 1], self.verts[i + 2]]
    }

    /// A closed mesh of one real CCW triangle (a, b, c) and its three ghosts.
    pub fn from_triangle(a: u32, b: u32, c: u32) -> Self {
        let mut m = Mesh::with_capacity(4);
        let t = m.add_triangle(a, b, c);
        let g = [m.add_triangle(b, a, GHOST), m.add_triangle(c, b, GHOST), m.add_triangle(a, c, GHOST)];
        m.link(t, g[0]);
        m.link(t + 1, g[1]);
        m.link(t + 2, g[2]);
        // ghost (b,a,G) edge a→G meets ghost (a,c,G) edge G→a; and so on around the hull.
        m.link(g[0] + 1, g[2] + 2);
        m.link(g[1] + 1, g[0] + 2);
        m.link(g[2] + 1, g[1] + 2);
        m
    }

    /// A closed mesh of the CCW convex quadrilateral (a, b, c, d) split by the diagonal a–c.
    pub fn from_quad(a: u32, b: u32, c: u32, d: u32) -> Self {
        let mut m = Mesh::with_capacity(6);
        let t0 = m.add_triangle(a, b, c);
        let t1 = m.add_triangle(a, c, d);
        m.link(t0 + 2, t1);
        let hull = [(t0, a, b), (t0 + 1, b, c), (t1 + 1, c, d), (t1 + 2, d, a)];
        let ghosts: Vec<u32> = hull.iter().map(|&(_, u, v)| m.add_triangle(v, u, GHOST)).collect();
        for (k, &(e, _, _)) in hull.iter().enumerate() {
            m.link(e, ghosts[k]);
            // ghost k is (v, u, G): its edge u→G meets the previous ghost's edge G→u.
            m.link(ghosts[k] + 1, ghosts[(k + 3) % 4] + 2);
        }
        m
    }
}
