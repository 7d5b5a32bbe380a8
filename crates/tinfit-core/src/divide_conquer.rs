//! Divide-and-conquer Delaunay triangulation (Section 3.1 of Lee & Schachter).
//!
//! # Structure
//!
//! The paper keeps, for every vertex, a doubly linked circular list of its Delaunay neighbours
//! in angular order. Here those lists are threaded through one flat array: every undirected
//! edge is a pair of directed half-edges `2i` (a→b) and `2i + 1` (b→a), and a half-edge `e`
//! records
//!
//! * `org` — the vertex it leaves (the vertex whose list it is in);
//! * `succ` — the next half-edge out of `org` counter-clockwise: the paper's SUCC;
//! * `pred` — the next half-edge out of `org` clockwise: the paper's PRED (see ERRATA.md).
//!
//! INSERT (`connect`) and DELETE (`delete`) are O(1) list splices; deleted edges go on a free
//! list and are reused, so no edge is ever allocated on its own. The navigation moves:
//!
//! * `sym(e) = e ^ 1` — the same edge, reversed; `dest(e) = org(sym(e))`;
//! * `lnext(e) = pred(sym(e))` — the next edge around the face on the left of `e`: around a
//!   triangle counter-clockwise; around the outside of a hull, clockwise from hull vertex to
//!   hull vertex;
//! * `succ(sym(e))` — for a counter-clockwise hull edge `e` (outside on its right), the next
//!   counter-clockwise hull edge.
//!
//! A triangulated subset is handed around as a `Hull`: its counter-clockwise hull edge out of
//! its first vertex and its clockwise hull edge out of its last one, in the order of the cut
//! that splits it (below). A collinear subset is a chain, its hull the chain there and back.
//!
//! # Algorithm
//!
//! 1. Sort the points lexicographically, stably, and drop coincident ones (the first stays).
//! 2. Split in two halves and recurse; 2 points make an edge, 3 a triangle or a chain.
//! 3. HULL (`hull_lower_tangent`) finds the lower common tangent of the two halves' hulls, and
//!    MERGE (`merge`) zigzags upward from it: each step deletes the edges of either half that
//!    fail `qtest` against the current cross edge, then joins the candidate QTEST prefers, until
//!    no candidate lies above: the last cross edge is the upper common tangent.
//! 4. The adjacency lists become the ghost-closed half-edge [`Mesh`].
//!
//! # Cuts
//!
//! The paper always cuts vertically, at the median x. Here a subset is cut across the longer
//! side of its bounding box (estimated from a sample), vertically or horizontally; small ones
//! just alternate (Dwyer 1987; Shewchuk's Triangle always alternates). Square subsets keep the
//! merge seams short: several times less merge work than vertical strips on uniform points,
//! and a long or anisotropic point set is first cut into squares. A horizontal cut is a
//! vertical cut in the frame turned a quarter turn clockwise, whose lexicographic order is
//! (y, −x): "left" is below, "right" above, "upward" is towards −x. Orientation and in-circle
//! do not change under rotation, so HULL and MERGE run unchanged; only which hull vertices are
//! a subset's first and last depends on the cut, and `extreme` finds them for the other cut by
//! a walk along the hull. Subsets of up to `VERTICAL_BELOW` points are cut vertically only.
//!
//! A cut need not be at the exact median, only separate the halves in its order: a subset is
//! split by one pass around the median of a sample (`partition_at_sampled_median`). The pass
//! keeps each half in lexicographic order (one of them reversed, `RankOrder::Descending`), so
//! the vertical cuts under a horizontal one need no work at all.
//!
//! Every geometric decision is an exact kernel predicate or an exact comparison of coordinates
//! (which way to cut is a guess, but any cut gives the same triangulation); every loop is
//! bounded, and overrunning a bound is reported as [`Error::Internal`].

use std::cmp::Ordering;

use crate::error::{Error, Result};
use crate::mesh::Triangulation;
use crate::mesh::{Mesh, GHOST};
use crate::predicates::Kernel;

const NIL: u32 = u32::MAX;

/// The direction of a cut: the order in which a subset's points are "left" and "right".
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Cut {
    /// Lexicographic (x, y): the paper's vertical cut.
    Vertical,
    /// Lexicographic (y, −x): a vertical cut in the frame turned a quarter turn clockwise.
    Horizontal,
}

impl Cut {
    fn cross(self) -> Cut {
        match self {
            Cut::Vertical => Cut::Horizontal,
            Cut::Horizontal => Cut::Vertical,
        }
    }
}

/// How subsets are cut. [`Strategy::FASTEST`] is what [`divide_conquer`] uses; the others are
/// there to be tested against it.
#[derive(Clone, Copy, Debug)]
struct Strategy {
    /// Cut horizontally too (otherwise vertically only, as in the paper).
    both_ways: bool,
    /// Cut at the median of a sample, in one pass (otherwise at the median, by selection).
    sampled_median: bool,
}

impl Strategy {
    const FASTEST: Strategy = Strategy { both_ways: true, sampled_median: true };
}

/// Whether a subset is in order of rank, i.e. lexicographically sorted, and which way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RankOrder {
    Ascending,
    Descending,
    Unsorted,
}

impl RankOrder {
    fn reversed(self) -> RankOrder {
        match self {
            RankOrder::Ascending => RankOrder::Descending,
            RankOrder::Descending => RankOrder::Ascending,
            RankOrder::Unsorted => RankOrder::Unsorted,
        }
    }
}

/// Subsets up to this size are only cut vertically: strips of a few points cost nothing, the
/// base cases need x order anyway, and a hull walk per merge is saved.
const VERTICAL_BELOW: usize = 8;

/// Unsorted subsets up to this size are sorted rather than cut by selection.
const SORT_BELOW: usize = 32;

/// Subsets from this size on are cut across the longer side of their (sampled) bounding box
/// rather than across their parent's cut: strictly alternating cuts keep a long strip long.
const ADAPTIVE_FROM: usize = 64;

/// A point being sorted: coordinates mapped to `u64` so that integer order is `f64` order.
#[derive(Clone, Copy, Debug)]
struct Keyed {
    x: u64,
    y: u64,
    /// Position in the input, the tie-break that makes the sort stable.
    pos: u32,
    id: u32,
}

/// A distinct point, as the recursion moves it around (16 bytes: partitions are memory bound).
#[derive(Clone, Copy, Debug)]
struct Site {
    /// Order key of y.
    y: u64,
    /// Rank in the lexicographic (x, y) order.
    rank: u32,
    /// Kernel index.
    id: u32,
}

impl Site {
    /// The order of `cut` as one integer: (x, y) is the rank; (y, −x) is y, then descending
    /// rank (among equal y, rank follows x).
    #[inline(always)]
    fn key(&self, cut: Cut) -> u128 {
        match cut {
            Cut::Vertical => self.rank as u128,
            Cut::Horizontal => (self.y as u128) << 32 | !self.rank as u128,
        }
    }
}

/// Maps a finite `f64` to a `u64` of the same order (−0.0 and +0.0 both to the key of +0.0).
#[inline(always)]
fn order_key(v: f64) -> u64 {
    let bits = (v + 0.0).to_bits();
    if bits >> 63 == 1 {
        !bits
    } else {
        bits | (1 << 63)
    }
}

/// Whether point `a` comes before point `b` in the order of `cut`.
#[inline(always)]
fn before<K: Kernel>(k: &K, cut: Cut, a: u32, b: u32) -> bool {
    let ([ax, ay], [bx, by]) = (k.xy(a), k.xy(b));
    match cut {
        Cut::Vertical => ax < bx || (ax == bx && ay < by),
        Cut::Horizontal => ay < by || (ay == by && ax > bx),
    }
}

/// QTEST(H, I, J, K) for counter-clockwise H, I, J: true when K is not strictly inside their
/// circumcircle, i.e. the edge that K would replace may stay.
#[inline(always)]
fn qtest<K: Kernel>(k: &K, h: u32, i: u32, j: u32, q: u32) -> bool {
    k.incircle(h, i, j, q) <= 0
}

fn internal(detail: String) -> Error {
    Error::Internal { function: "divide_conquer", detail }
}

/// One directed half-edge: its origin and its neighbours in the origin's adjacency list.
#[derive(Clone, Copy, Debug)]
struct HalfEdge {
    org: u32,
    /// Next half-edge out of `org`, counter-clockwise (SUCC).
    succ: u32,
    /// Next half-edge out of `org`, clockwise (PRED).
    pred: u32,
}

/// A triangulated subset, by two of its hull edges in the order of some cut.
#[derive(Clone, Copy, Debug)]
struct Hull {
    /// Counter-clockwise hull edge out of the first vertex (outside on its right).
    first: u32,
    /// Clockwise hull edge out of the last vertex (outside on its left).
    last: u32,
}

#[inline(always)]
fn sym(e: u32) -> u32 {
    e ^ 1
}

/// The adjacency lists under construction.
struct Builder<'k, K: Kernel> {
    k: &'k K,
    half: Vec<HalfEdge>,
    /// Even ids of deleted edges, for reuse.
    free: Vec<u32>,
    strategy: Strategy,
}

impl<'k, K: Kernel> Builder<'k, K> {
    #[inline(always)]
    fn org(&self, e: u32) -> u32 {
        self.half[e as usize].org
    }
    #[inline(always)]
    fn dest(&self, e: u32) -> u32 {
        self.half[sym(e) as usize].org
    }
    #[inline(always)]
    fn succ(&self, e: u32) -> u32 {
        self.half[e as usize].succ
    }
    #[inline(always)]
    fn pred(&self, e: u32) -> u32 {
        self.half[e as usize].pred
    }
    #[inline(always)]
    fn lnext(&self, e: u32) -> u32 {
        self.pred(sym(e))
    }

    /// A new edge a→b, alone in both adjacency lists.
    fn make_edge(&mut self, a: u32, b: u32) -> u32 {
        let e = match self.free.pop() {
            Some(e) => e,
            None => {
                // The caller bounds the point count so that ids fit in u32 (see `divide_conquer`).
                let e = self.half.len() as u32;
                self.half.push(HalfEdge { org: a, succ: e, pred: e });
                self.half.push(HalfEdge { org: b, succ: e + 1, pred: e + 1 });
                return e;
            }
        };
        self.half[e as usize] = HalfEdge { org: a, succ: e, pred: e };
        self.half[e as usize + 1] = HalfEdge { org: b, succ: e + 1, pred: e + 1 };
        e
    }

    /// Puts the lone half-edge `e` into its origin's list, just counter-clockwise of `after`.
    #[inline(always)]
    fn link_after(&mut self, e: u32, after: u32) {
        let next = self.succ(after);
        self.half[after as usize].succ = e;
        self.half[next as usize].pred = e;
        let h = &mut self.half[e as usize];
        h.pred = after;
        h.succ = next;
    }

    #[inline(always)]
    fn unlink(&mut self, e: u32) {
        let (p, s) = (self.pred(e), self.succ(e));
        self.half[p as usize].succ = s;
        self.half[s as usize].pred = p;
    }

    /// INSERT: a new edge from dest(a) to org(b), in the face left of both `a` and `b`.
    fn connect(&mut self, a: u32, b: u32) -> u32 {
        let (from, to) = (self.dest(a), self.org(b));
        let e = self.make_edge(from, to);
        let at_from = self.lnext(a);
        self.link_after(e, at_from);
        self.link_after(sym(e), b);
        e
    }

    /// DELETE: removes the edge from both adjacency lists and frees it.
    fn delete(&mut self, e: u32) {
        self.unlink(e);
        self.unlink(sym(e));
        let base = e & !1;
        self.half[base as usize].org = NIL;
        self.half[base as usize + 1].org = NIL;
        self.free.push(base);
    }

    /// Triangulates `sites`, cutting it in the order of `cut`; returns its hull in that order.
    ///
    /// A vertical cut of a subset in rank order (either way) is free: its halves are its two
    /// ends. Any other cut partitions `sites` into `spare` (same length, contents irrelevant),
    /// keeping each half in rank order if the subset was, and the halves recurse with the two
    /// buffers' roles swapped.
    fn triangulate(&mut self, sites: &mut [Site], spare: &mut [Site], cut: Cut, order: RankOrder) -> Result<Hull> {
        let n = sites.len();
        if spare.len() != n {
            return Err(internal(format!("{n} sites but {} spare slots", spare.len())));
        }
        let order = if order == RankOrder::Unsorted && n <= SORT_BELOW {
            sites.sort_unstable_by_key(|s| s.rank);
            RankOrder::Ascending
        } else {
            order
        };
        if n <= 3 {
            if order == RankOrder::Descending {
                sites.reverse();
            }
            return self.base_case(sites);
        }
        // The halves: `data[..split]` and `data[split..]`, the left one first unless noted.
        let (data, other, split, left_first, orders) = match (cut, order) {
            (Cut::Vertical, RankOrder::Ascending) => (sites, spare, n / 2, true, (order, order)),
            (Cut::Vertical, RankOrder::Descending) => (sites, spare, n - n / 2, false, (order, order)),
            _ => {
                let sampled = if self.strategy.sampled_median { partition_at_sampled_median(sites, spare, cut) } else { None };
                match sampled {
                    Some(below) => (spare, sites, below, true, (order, order.reversed())),
                    None => {
                        sites.select_nth_unstable_by_key(n / 2, |s| s.key(cut));
                        let unsorted = (RankOrder::Unsorted, RankOrder::Unsorted);
                        (sites, spare, n / 2, true, unsorted)
                    }
                }
            }
        };
        let (first, second) = data.split_at_mut(split);
        let (first_spare, second_spare) = other.split_at_mut(split);
        let ((left, left_spare), (right, right_spare)) =
            if left_first { ((first, first_spare), (second, second_spare)) } else { ((second, second_spare), (first, first_spare)) };
        let (lcut, rcut) = (self.cut_for(left, cut), self.cut_for(right, cut));
        let left_hull = self.triangulate(left, left_spare, lcut, orders.0)?;
        let right_hull = self.triangulate(right, right_spare, rcut, orders.1)?;
        let left_hull = self.reframe(left_hull, lcut, cut, left.len())?;
        let right_hull = self.reframe(right_hull, rcut, cut, right.len())?;
        self.merge(left_hull, right_hull, n)
    }

    /// The cut for a subset whose parent was cut by `parent`. A performance heuristic only:
    /// any cut gives the same triangulation, so rounded coordinates may decide it.
    fn cut_for(&self, sites: &[Site], parent: Cut) -> Cut {
        let n = sites.len();
        if n <= VERTICAL_BELOW || !self.strategy.both_ways {
            return Cut::Vertical;
        }
        if n < ADAPTIVE_FROM {
            return parent.cross();
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for i in 0..SAMPLES {
            let p = self.k.xy(sites[(2 * i + 1) * n / (2 * SAMPLES)].id);
            for c in 0..2 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        if hi[1] - lo[1] > hi[0] - lo[0] {
            Cut::Horizontal
        } else {
            Cut::Vertical
        }
    }

    /// Two points make an edge; three (sorted by x) a chain a–b–c, closed into a triangle
    /// unless collinear.
    fn base_case(&mut self, sites: &[Site]) -> Result<Hull> {
        match *sites {
            [a, b] => {
                let e = self.make_edge(a.id, b.id);
                Ok(Hull { first: e, last: sym(e) })
            }
            [a, b, c] => {
                let ab = self.make_edge(a.id, b.id);
                let bc = self.make_edge(b.id, c.id);
                self.link_after(bc, sym(ab));
                match self.k.orient(a.id, b.id, c.id).cmp(&0) {
                    Ordering::Greater => {
                        self.connect(bc, ab);
                        Ok(Hull { first: ab, last: sym(bc) })
                    }
                    Ordering::Less => {
                        let ca = self.connect(bc, ab);
                        Ok(Hull { first: sym(ca), last: ca })
                    }
                    Ordering::Equal => Ok(Hull { first: ab, last: sym(bc) }),
                }
            }
            _ => Err(internal(format!("a subset of {} points", sites.len()))),
        }
    }

    /// The same hull described in the order of `to` instead of `from`.
    fn reframe(&self, hull: Hull, from: Cut, to: Cut, n: usize) -> Result<Hull> {
        if from == to {
            return Ok(hull);
        }
        let first = self.extreme(hull.first, to, false, n)?;
        // CCW hull edge out of the last vertex is succ of the clockwise one.
        let last_ccw = self.extreme(self.succ(hull.last), to, true, n)?;
        Ok(Hull { first, last: self.pred(last_ccw) })
    }

    /// From the counter-clockwise hull edge `e` out of some hull vertex, walks the hull to the
    /// last (or, with `last == false`, first) vertex in the order of `cut`; returns the
    /// counter-clockwise hull edge out of it. The order is bitonic around a convex hull, so
    /// climbing while it improves finds the extreme.
    fn extreme(&self, mut e: u32, cut: Cut, last: bool, n: usize) -> Result<u32> {
        let better = |a: u32, b: u32| if last { before(self.k, cut, b, a) } else { before(self.k, cut, a, b) };
        let bound = 2 * n + 4;
        if better(self.dest(e), self.org(e)) {
            // Forward, counter-clockwise.
            for _ in 0..bound {
                e = self.succ(sym(e));
                if !better(self.dest(e), self.org(e)) {
                    return Ok(e);
                }
            }
        } else {
            // Backward: pred(e) is the clockwise hull edge v→u, its sym the CCW edge out of u.
            for _ in 0..bound {
                let back = self.pred(e);
                if !better(self.dest(back), self.org(e)) {
                    return Ok(e);
                }
                e = sym(back);
            }
        }
        Err(internal(format!("hull walk exceeded {bound} steps")))
    }

    /// HULL: the lower common tangent of the left and right hulls. `ldi` is the clockwise hull
    /// edge out of the left subset's last vertex X, `rdi` the counter-clockwise hull edge out of
    /// the right subset's first vertex Y; each walks down its hull until neither neighbour Z
    /// (Y's next counter-clockwise) nor Z'' (X's next clockwise) is strictly right of X→Y.
    /// Returns the edges out of the tangent's endpoints.
    fn hull_lower_tangent(&self, mut ldi: u32, mut rdi: u32, n: usize) -> Result<(u32, u32)> {
        let k = self.k;
        let bound = 2 * n + 4;
        for _ in 0..bound {
            let (x, y) = (self.org(ldi), self.org(rdi));
            if k.orient(x, y, self.dest(rdi)) < 0 {
                rdi = self.succ(sym(rdi)); // Y ← Z
            } else if k.orient(x, y, self.dest(ldi)) < 0 {
                ldi = self.lnext(ldi); // X ← Z''
            } else {
                return Ok((ldi, rdi));
            }
        }
        Err(internal(format!("lower tangent search exceeded {bound} steps")))
    }

    /// MERGE: joins two triangulated subsets (hulls in the order of the cut between them) from
    /// the lower common tangent up to the upper one; returns the merged hull.
    fn merge(&mut self, left: Hull, right: Hull, n: usize) -> Result<Hull> {
        let k = self.k;
        let (ldi, rdi) = self.hull_lower_tangent(left.last, right.first, n)?;
        let (mut first, mut last) = (left.first, right.last);
        // BT, the current cross edge, runs from R (right subset) to L (left subset).
        let mut base = self.connect(sym(rdi), ldi);
        if self.org(ldi) == self.org(first) {
            first = sym(base);
        }
        if self.org(rdi) == self.org(last) {
            last = base;
        }
        let deletion_bound = self.half.len();
        // Every cross edge is a new Delaunay edge, and a triangulation of n points has fewer
        // than 3n (an endpoint may come back: along a collinear hull chain, say).
        let cross_bound = 3 * n + 3;
        for _ in 0..cross_bound {
            let (l, r) = (self.dest(base), self.org(base));
            // A candidate lies strictly above BT, i.e. left of L→R.
            let above = |b: &Self, e: u32| k.orient(l, r, b.dest(e)) > 0;
            // Steps 10–13: L1 = SUCC(L, R); delete L–L1 while L2 = SUCC(L, L1) is inside
            // the circle through L, R, L1.
            let mut lcand = self.succ(sym(base));
            let mut left_ok = above(self, lcand);
            if left_ok {
                let mut deleted = 0;
                loop {
                    let next = self.succ(lcand);
                    let l2 = self.dest(next);
                    // L2 = R: L, R, L1 is already a triangle, exactly on its own circle (and an
                    // exact zero is the adaptive predicate's slowest answer).
                    if l2 == r || qtest(k, l, r, self.dest(lcand), l2) {
                        break;
                    }
                    self.delete(lcand);
                    lcand = next;
                    deleted += 1;
                    if deleted > deletion_bound {
                        return Err(internal("left deletions did not end".into()));
                    }
                }
                if deleted > 0 {
                    left_ok = above(self, lcand);
                }
            }
            // Steps 5–8: R1 = PRED(R, L); delete R–R1 while R2 = PRED(R, R1) is inside the
            // circle through R1, L, R.
            let mut rcand = self.pred(base);
            let mut right_ok = above(self, rcand);
            if right_ok {
                let mut deleted = 0;
                loop {
                    let next = self.pred(rcand);
                    let r2 = self.dest(next);
                    if r2 == l || qtest(k, self.dest(rcand), l, r, r2) {
                        break;
                    }
                    self.delete(rcand);
                    rcand = next;
                    deleted += 1;
                    if deleted > deletion_bound {
                        return Err(internal("right deletions did not end".into()));
                    }
                }
                if deleted > 0 {
                    right_ok = above(self, rcand);
                }
            }
            if !left_ok && !right_ok {
                return Ok(Hull { first, last }); // BT is the upper common tangent
            }
            // Steps 15–20: join R1 unless it is missing or L1 is strictly inside L, R, R1.
            base = if !left_ok || (right_ok && qtest(k, l, r, self.dest(rcand), self.dest(lcand))) {
                self.connect(rcand, sym(base)) // R1 → L
            } else {
                self.connect(sym(base), sym(lcand)) // R → L1
            };
        }
        Err(internal(format!("merge of {n} points exceeded {cross_bound} cross edges")))
    }

    /// The closed half-edge mesh: one triangle per inner face of the adjacency lists, one
    /// ghost triangle per edge of the outer face (walked from `hull`).
    fn into_mesh(mut self, hull: Hull) -> Result<Mesh> {
        let n_half = self.half.len();
        let Some(live) = n_half.checked_sub(2 * self.free.len()) else {
            return Err(internal(format!("{} edges freed of {}", self.free.len(), n_half / 2)));
        };
        // The outer face, clockwise around the hull: it starts with sym(first), whose left
        // face is the outside.
        let start = sym(hull.first);
        let mut outer = Vec::new();
        let mut e = start;
        loop {
            if outer.len() >= live || self.org(e) == NIL {
                return Err(internal("the outer face does not close".into()));
            }
            outer.push(e);
            e = self.lnext(e);
            if e == start {
                break;
            }
        }
        let n_hull = outer.len();
        if !(live - n_hull).is_multiple_of(3) {
            return Err(internal(format!("{live} half-edges, {n_hull} on the hull: not all faces are triangles")));
        }
        let n_real = (live - n_hull) / 3;
        // From here on `succ` is free, and holds each half-edge's mesh half-edge (NIL: none yet).
        for h in self.half.iter_mut() {
            h.succ = NIL;
        }
        let size = 3 * (n_real + n_hull);
        let (mut verts, mut twins) = (vec![0u32; size], vec![NIL; size]);
        for (j, &o) in outer.iter().enumerate() {
            let g = 3 * (n_real + j);
            self.half[o as usize].succ = g as u32;
            // Outer edge b→a closes off the hull edge a→b with ghost triangle (b, a, G).
            verts[g] = self.org(o);
            verts[g + 1] = self.dest(o);
            verts[g + 2] = GHOST;
        }
        let mut t = 0usize;
        for e in 0..n_half as u32 {
            let h = self.half[e as usize];
            if h.org == NIL || h.succ != NIL {
                continue;
            }
            let e1 = self.lnext(e);
            let e2 = self.lnext(e1);
            if self.lnext(e2) != e || t >= n_real {
                return Err(internal(format!("the face left of half-edge {e} is not a triangle")));
            }
            for (i, f) in [e, e1, e2].into_iter().enumerate() {
                let m = (3 * t + i) as u32;
                let h = &mut self.half[f as usize];
                if h.succ != NIL {
                    return Err(internal(format!("half-edge {f} is in two faces")));
                }
                h.succ = m;
                verts[m as usize] = h.org;
                // Twins are joined when the second of the two gets its mesh half-edge.
                let opposite = self.half[sym(f) as usize].succ;
                if opposite != NIL {
                    twins[m as usize] = opposite;
                    twins[opposite as usize] = m;
                }
            }
            t += 1;
        }
        if t != n_real {
            return Err(internal(format!("{t} triangles, expected {n_real}")));
        }
        let mut mesh = Mesh::from_arrays(verts, twins);
        // Ghost (b, a, G): its edge a→G meets the next ghost's (a, z, G) edge G→a.
        for j in 0..n_hull {
            let (g, h) = (3 * (n_real + j), 3 * (n_real + (j + 1) % n_hull));
            mesh.link(g as u32 + 1, h as u32 + 2);
        }
        Ok(mesh)
    }
}

/// How many sites a cut looks at, evenly spaced: to choose its direction, and its pivot.
const SAMPLES: usize = 15;

/// Partitions `sites` into `out` around the median of a sample, in the order of `cut`: the
/// sites below the pivot go to the front of `out` in their order, the others to the back in
/// reverse order. Returns the number below, or `None` (and `out` is garbage) if either part
/// would have fewer than max(2, n/8) sites.
fn partition_at_sampled_median(sites: &[Site], out: &mut [Site], cut: Cut) -> Option<usize> {
    let n = sites.len();
    if n < 16 || out.len() != n {
        return None;
    }
    let mut sample = [0u128; SAMPLES];
    for (i, key) in sample.iter_mut().enumerate() {
        *key = sites[(2 * i + 1) * n / (2 * SAMPLES)].key(cut);
    }
    sample.sort_unstable();
    let pivot = sample[SAMPLES / 2];
    // Branch-free: each site is written at both ends and the end it belongs to advances; the
    // other write is overwritten later (or lands on the same slot).
    let (mut below, mut above) = (0usize, n);
    for &s in sites {
        let is_below = s.key(cut) < pivot;
        out[below] = s;
        out[above - 1] = s;
        below += is_below as usize;
        above -= !is_below as usize;
    }
    let least = (n / 8).max(2);
    (below >= least && n - below >= least).then_some(below)
}

/// The points as sites, sorted by (x, y, input position). A counting sort into about n/2
/// buckets by a non-decreasing function of x, then a comparison sort of each bucket (a few
/// points): several times faster than one comparison sort, and as exact, since a bucket only
/// ever groups points of equal or neighbouring x.
fn sort_lexicographic<K: Kernel>(k: &K, points: &[u32]) -> Vec<Keyed> {
    let n = points.len();
    let mut xs = Vec::with_capacity(n);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &id in points {
        let x = k.xy(id)[0];
        lo = lo.min(x);
        hi = hi.max(x);
        xs.push(x);
    }
    let buckets = (n / 2).max(1);
    // (x − lo) · scale is non-decreasing in x (each operation is rounded monotonically), and so
    // is its truncation. A degenerate or overflowing range puts everything in one bucket.
    let scale = buckets as f64 / (hi - lo);
    let scale = if scale.is_finite() { scale } else { 0.0 };
    let bucket = |x: f64| (((x - lo) * scale) as usize).min(buckets - 1);
    let mut start = vec![0u32; buckets + 1];
    for &x in &xs {
        start[bucket(x) + 1] += 1;
    }
    for b in 0..buckets {
        start[b + 1] += start[b];
    }
    let placeholder = Keyed { x: 0, y: 0, pos: 0, id: 0 };
    let mut sites = vec![placeholder; n];
    for (pos, (&id, &x)) in points.iter().zip(&xs).enumerate() {
        let b = bucket(x);
        let y = k.xy(id)[1];
        sites[start[b] as usize] = Keyed { x: order_key(x), y: order_key(y), pos: pos as u32, id };
        start[b] += 1;
    }
    // start[b] is now where bucket b ends.
    let mut begin = 0usize;
    for &end in &start[..buckets] {
        let end = end as usize;
        if end - begin > 1 {
            sites[begin..end].sort_unstable_by_key(|s| (s.x, s.y, s.pos));
        }
        begin = end;
    }
    sites
}

/// Delaunay triangulation of `points` (kernel indices), bounded by their convex hull.
pub fn divide_conquer<K: Kernel>(k: &K, points: &[u32]) -> Result<Triangulation> {
    divide_conquer_with(k, points, Strategy::FASTEST)
}

/// [`divide_conquer`] with the given way of cutting.
fn divide_conquer_with<K: Kernel>(k: &K, points: &[u32], strategy: Strategy) -> Result<Triangulation> {
    // At most 3n edges, i.e. 6n half-edges and 6n mesh half-edges, must fit in u32.
    if points.len() > (u32::MAX / 8) as usize {
        return Err(Error::TooManyPoints { n: points.len() });
    }
    let sorted = sort_lexicographic(k, points);
    // Of coincident points keep the first in the input; the rest are duplicates.
    let mut duplicates = Vec::new();
    let mut sites: Vec<Site> = Vec::with_capacity(sorted.len());
    for (i, p) in sorted.iter().enumerate() {
        if i > 0 && (sorted[i - 1].x, sorted[i - 1].y) == (p.x, p.y) {
            duplicates.push(p.id);
        } else {
            sites.push(Site { y: p.y, rank: sites.len() as u32, id: p.id });
        }
    }
    drop(sorted);
    duplicates.sort_unstable();
    let distinct = sites.len();
    if distinct < 3 {
        return Err(Error::TooFewPoints { distinct });
    }
    let (a, b) = (sites[0].id, sites[1].id);
    if sites[2..].iter().all(|s| k.orient(a, b, s.id) == 0) {
        return Err(Error::AllCollinear { distinct });
    }
    let mut builder = Builder { k, half: Vec::with_capacity(6 * distinct + 16), free: Vec::new(), strategy };
    let mut spare = sites.clone();
    let cut = builder.cut_for(&sites, Cut::Horizontal);
    let hull = builder.triangulate(&mut sites, &mut spare, cut, RankOrder::Ascending)?;
    drop((sites, spare));
    let mesh = builder.into_mesh(hull)?;
    Ok(Triangulation { mesh, duplicates })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::check;
    use crate::predicates::{FloatKernel, IntKernel};
    use crate::tribuild::{tribuild, DEFAULT_POINTS_PER_BIN};

    fn all(n: usize) -> Vec<u32> {
        (0..n as u32).collect()
    }

    const STRATEGIES: [Strategy; 3] =
        [Strategy::FASTEST, Strategy { both_ways: true, sampled_median: false }, Strategy { both_ways: false, sampled_median: false }];

    /// Runs every cut strategy through the checker; returns the triangle count.
    fn checked<K: Kernel>(k: &K) -> usize {
        let mut counts = Vec::new();
        for strategy in STRATEGIES {
            let tri = divide_conquer_with(k, &all(k.len()), strategy).unwrap_or_else(|e| panic!("{strategy:?}: {e}"));
            let c = check(&tri.mesh, k).unwrap_or_else(|e| panic!("{strategy:?}: {e}"));
            counts.push(c.triangles);
        }
        assert!(counts.iter().all(|&c| c == counts[0]), "{counts:?}");
        counts[0]
    }

    fn sorted_real_triangles(m: &Mesh) -> Vec<[u32; 3]> {
        let mut t: Vec<[u32; 3]> = (0..m.len() as u32)
            .filter(|&t| !m.is_ghost(t))
            .map(|t| {
                let c = m.corners(t);
                let i = (0..3).min_by_key(|&i| c[i]).unwrap();
                [c[i], c[(i + 1) % 3], c[(i + 2) % 3]]
            })
            .collect();
        t.sort_unstable();
        t
    }

    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn three_point_base_cases() {
        for pts in [
            [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]],
            [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]],
            [[0.0, 0.0], [1.0, -1.0], [2.0, 0.0]],
        ] {
            assert_eq!(checked(&FloatKernel::new(&pts)), 1);
        }
    }

    #[test]
    fn collinear_base_cases_are_errors_alone() {
        let k = FloatKernel::new(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]);
        assert_eq!(divide_conquer(&k, &all(3)).unwrap_err(), Error::AllCollinear { distinct: 3 });
        let k = FloatKernel::new(&[[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]]);
        assert_eq!(divide_conquer(&k, &all(3)).unwrap_err(), Error::TooFewPoints { distinct: 2 });
        assert_eq!(divide_conquer(&k, &[]).unwrap_err(), Error::TooFewPoints { distinct: 0 });
    }

    #[test]
    fn collinear_chains_merge_with_a_point_off_them() {
        // Two- and three-point collinear leaves everywhere, joined only by the last point.
        for n in [3, 4, 5, 6, 7, 8, 13, 64, 5000] {
            for off in [[2.5, 1.0], [-1.0, -1.0], [n as f64 + 3.0, 0.5]] {
                // A horizontal line (every horizontal cut splits it by x) and a sloped one.
                for slope in [0.0, 0.5] {
                    let mut pts: Vec<[f64; 2]> = (0..n).map(|i| [i as f64, slope * i as f64]).collect();
                    pts.push(off);
                    assert_eq!(checked(&FloatKernel::new(&pts)), n - 1);
                }
            }
        }
    }

    #[test]
    fn vertical_line_plus_one_point() {
        for n in [2, 3, 4, 5, 9, 100, 5000] {
            for off in [[-1.0, 0.5], [1.0, 0.5], [1.0, -3.0], [-1.0, 1e4]] {
                let mut pts: Vec<[f64; 2]> = (0..n).map(|i| [0.0, i as f64]).collect();
                pts.push(off);
                assert_eq!(checked(&FloatKernel::new(&pts)), n - 1);
            }
        }
    }

    #[test]
    fn square_outline_with_a_few_points_inside() {
        // A hull of four long collinear runs.
        let side = 300;
        let mut pts: Vec<[f64; 2]> = Vec::new();
        for i in 0..side {
            let (a, b) = (i as f64, side as f64);
            pts.extend([[a, 0.0], [b, a], [b - a, b], [0.0, b - a]]);
        }
        let outline = pts.len();
        assert_eq!(checked(&IntKernel::try_new(&pts).unwrap()), outline - 2);
        pts.extend([[150.5, 150.25], [10.0, 290.0], [299.0, 1.0]]);
        assert_eq!(checked(&FloatKernel::new(&pts)), 2 * (pts.len() - 1) - outline);
    }

    #[test]
    fn horizontal_and_vertical_lines_crossing() {
        let mut pts: Vec<[f64; 2]> = (0..40).map(|i| [i as f64, 20.0]).collect();
        pts.extend((0..40).map(|i| [20.0 + 0.5, i as f64]));
        checked(&FloatKernel::new(&pts));
    }

    #[test]
    fn grid_1000_square_passes_check() {
        let pts: Vec<[f64; 2]> = (0..1000).flat_map(|y| (0..1000).map(move |x| [x as f64, y as f64])).collect();
        let k = IntKernel::try_new(&pts).unwrap();
        let tri = divide_conquer(&k, &all(pts.len())).unwrap();
        let c = check(&tri.mesh, &k).unwrap();
        assert_eq!(c.triangles, 2 * 999 * 999);
    }

    #[test]
    fn small_grids_and_transposed_grids() {
        for (w, h) in [(2, 2), (2, 3), (3, 2), (4, 4), (5, 3), (7, 11), (1, 2)] {
            let pts: Vec<[f64; 2]> = (0..h).flat_map(|y| (0..w).map(move |x| [x as f64, y as f64])).collect();
            let k = FloatKernel::new(&pts);
            if w == 1 || h == 1 {
                assert!(divide_conquer(&k, &all(pts.len())).is_err());
            } else {
                assert_eq!(checked(&k), 2 * (w - 1) * (h - 1));
            }
        }
    }

    #[test]
    fn matches_tribuild_on_random_points() {
        for (n, seed) in [(4, 1), (5, 2), (17, 3), (1000, 4), (20_000, 5)] {
            let mut r = rng(seed);
            let pts: Vec<[f64; 2]> = (0..n).map(|_| [r(), r()]).collect();
            let k = FloatKernel::new(&pts);
            checked(&k);
            let want = sorted_real_triangles(&tribuild(&k, &all(n), DEFAULT_POINTS_PER_BIN).unwrap().mesh);
            for strategy in STRATEGIES {
                let got = divide_conquer_with(&k, &all(n), strategy).unwrap();
                assert_eq!(sorted_real_triangles(&got.mesh), want, "n = {n}, {strategy:?}");
            }
        }
    }

    #[test]
    fn duplicates_keep_the_first_occurrence() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [-0.0, 1.0], [0.0, 0.0]];
        let k = FloatKernel::new(&pts);
        // Indices listed out of order: the first listed of each coincident pair is kept.
        let tri = divide_conquer(&k, &[3, 0, 5, 1, 2, 4]).unwrap();
        assert_eq!(tri.duplicates, vec![1, 4, 5]);
        check(&tri.mesh, &k).unwrap();
        assert_eq!(sorted_real_triangles(&tri.mesh), vec![[0, 3, 2]]);
    }

    #[test]
    fn cocircular_points() {
        // Every point on a circle: the 8-fold symmetric set of radius-25 lattice points.
        let mut pts = Vec::new();
        for (a, b) in [(0.0, 25.0), (7.0, 24.0), (15.0, 20.0), (20.0, 15.0), (24.0, 7.0), (25.0, 0.0)] {
            for (sa, sb) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                let q = [sa * a + 0.0, sb * b + 0.0];
                if !pts.contains(&q) {
                    pts.push(q);
                }
            }
        }
        let k = IntKernel::try_new(&pts).unwrap();
        assert_eq!(checked(&k), pts.len() - 2);
    }

    #[test]
    fn parabola_and_rescaled_points() {
        let pts: Vec<[f64; 2]> = (0..3000).map(|i| [i as f64, (i * i) as f64 / 2.0]).collect();
        checked(&FloatKernel::new(&pts));
        let mut r = rng(7);
        let base: Vec<[f64; 2]> = (0..500).map(|_| [r(), r()]).collect();
        for s in [1e-9, 1e-3, 1e3, 1e9] {
            let pts: Vec<[f64; 2]> = base.iter().map(|p| [p[0] * s, p[1] * s]).collect();
            checked(&FloatKernel::new(&pts));
        }
    }

    #[test]
    fn degenerate_random_sets() {
        // Small integer coordinates: collinear runs, cocircular quadruples, duplicates galore;
        // many tiny sets (every base case and small merge) and some large ones (every cut).
        let mut r = rng(99);
        let sizes = (0..3000).map(|t| (3 + t % 40, [3.0, 5.0, 9.0][t % 3]));
        let large = [(500, 6.0), (1000, 30.0), (3000, 20.0), (3000, 100.0), (8000, 60.0)];
        for (n, span) in sizes.chain(large) {
            let pts: Vec<[f64; 2]> = (0..n).map(|_| [(r() * span).floor(), (r() * span).floor()]).collect();
            let k = IntKernel::try_new(&pts).unwrap();
            let ids = all(n);
            let want = tribuild(&k, &ids, DEFAULT_POINTS_PER_BIN);
            for strategy in STRATEGIES {
                match (divide_conquer_with(&k, &ids, strategy), &want) {
                    (Ok(got), Ok(want)) => {
                        let c = check(&got.mesh, &k).unwrap_or_else(|e| panic!("{pts:?} {strategy:?}: {e}"));
                        assert_eq!(c.triangles, check(&want.mesh, &k).unwrap().triangles, "{pts:?}");
                        assert_eq!(got.duplicates, want.duplicates, "{pts:?}");
                    }
                    (Err(e), Err(w)) => assert_eq!(&e, w, "{pts:?}"),
                    (got, want) => panic!("{pts:?}: {:?} vs {:?}", got.map(|_| ()), want.as_ref().map(|_| ())),
                }
            }
        }
    }

    #[test]
    fn many_points_on_one_circle() {
        // x² + y² = (5·13·17·29·37)²: 4·3⁵ = 972 lattice points, all exactly cocircular.
        let r: i64 = 5 * 13 * 17 * 29 * 37;
        let mut pts = Vec::new();
        for x in -r..=r {
            let y2 = r * r - x * x;
            let y = (y2 as f64).sqrt().round() as i64;
            if y * y == y2 {
                pts.push([x as f64, y as f64]);
                if y != 0 {
                    pts.push([x as f64, -y as f64]);
                }
            }
        }
        assert_eq!(pts.len(), 972);
        let k = IntKernel::try_new(&pts).unwrap();
        assert_eq!(checked(&k), pts.len() - 2);
    }

    #[test]
    fn clustered_points_match_tribuild() {
        // Far from uniform: most points crowd one corner, so buckets and cuts are lopsided.
        let mut r = rng(5);
        let pts: Vec<[f64; 2]> = (0..20_000).map(|_| [r().powi(8), r().powi(3) * 1e3]).collect();
        let k = FloatKernel::new(&pts);
        let want = sorted_real_triangles(&tribuild(&k, &all(pts.len()), DEFAULT_POINTS_PER_BIN).unwrap().mesh);
        for strategy in STRATEGIES {
            let got = divide_conquer_with(&k, &all(pts.len()), strategy).unwrap();
            check(&got.mesh, &k).unwrap();
            assert_eq!(sorted_real_triangles(&got.mesh), want, "{strategy:?}");
        }
    }

    #[test]
    fn sampled_partition_keeps_order_and_rejects_lopsided_samples() {
        let n = 64usize;
        let sites: Vec<Site> = (0..n as u32).map(|i| Site { y: (i * 37 % 64) as u64, rank: i, id: i }).collect();
        let mut out = sites.clone();
        let below = partition_at_sampled_median(&sites, &mut out, Cut::Horizontal).unwrap();
        let key = |s: &Site| s.key(Cut::Horizontal);
        let split_key = out[below..].iter().map(key).min().unwrap();
        assert!(out[..below].iter().all(|s| key(s) < split_key));
        // Below: in the old (ascending) rank order; above: reversed.
        assert!(out[..below].windows(2).all(|w| w[0].rank < w[1].rank));
        assert!(out[below..].windows(2).all(|w| w[0].rank > w[1].rank));
        // Put the 15 smallest keys exactly where the samples are taken: the pivot is then
        // the 8th smallest key, the lower part too small, and the pass is rejected.
        let samples: Vec<usize> = (0..15).map(|i| (2 * i + 1) * n / 30).collect();
        let mut next_small = 0u32;
        let mut next_large = 15u32;
        let skewed: Vec<Site> = (0..n)
            .map(|i| {
                let rank = if samples.contains(&i) {
                    next_small += 1;
                    next_small - 1
                } else {
                    next_large += 1;
                    next_large - 1
                };
                Site { y: 0, rank, id: i as u32 }
            })
            .collect();
        assert_eq!(partition_at_sampled_median(&skewed, &mut out, Cut::Vertical), None);
    }

    #[test]
    fn non_finite_input_does_not_panic() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [f64::NAN, 1.0], [0.0, f64::INFINITY], [2.0, 3.0], [5.0, -1.0]];
        let k = FloatKernel::new(&pts);
        let _ = divide_conquer(&k, &all(pts.len()));
    }
}
