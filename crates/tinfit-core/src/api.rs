//! The core's entry point: validate coordinates, choose the exact kernel, run an engine, and
//! return the triangulation in compact arrays (real triangles only).

use crate::check;
use crate::divide_conquer::divide_conquer;
use crate::error::{Error, Result};
use crate::mesh::{prev, triangle, Mesh, GHOST};
use crate::predicates::{FloatKernel, IntKernel, Kernel};
use crate::tribuild::{check_inside, tribuild, tribuild_in_rectangle, Triangulation, DEFAULT_POINTS_PER_BIN};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    Tribuild,
    DivideConquer,
}

/// Options of [`delaunay`].
#[derive(Clone, Debug)]
pub struct Options {
    pub method: Method,
    /// Triangulate inside (x0, y0, x1, y1), its corners becoming vertices n … n+3.
    pub rectangle: Option<[f64; 4]>,
    /// Run the invariant checker on the result.
    pub strict: bool,
    /// Points per bin for TRIBUILD's ordering.
    pub points_per_bin: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options { method: Method::Tribuild, rectangle: None, strict: false, points_per_bin: DEFAULT_POINTS_PER_BIN }
    }
}

/// A triangulation in compact form.
#[derive(Clone, Debug, Default)]
pub struct Output {
    /// Counter-clockwise vertex triples (indices into the points, then the rectangle's corners).
    pub triangles: Vec<[u32; 3]>,
    /// `neighbors[t][i]`: the triangle across the edge opposite `triangles[t][i]`, or −1.
    pub neighbors: Vec<[i32; 3]>,
    /// Input indices skipped because they coincide with an earlier point, ascending.
    pub duplicates: Vec<u32>,
    /// Whether the exact integer kernel was used (all coordinates integers ≤ 2^28).
    pub integer_kernel: bool,
    /// Per vertex, the triangles around it counter-clockwise (compressed rows), and whether the
    /// vertex is on the hull (its list then starts just after the hull edge leaving it).
    pub star_offsets: Vec<u32>,
    pub star_triangles: Vec<u32>,
    pub on_hull: Vec<bool>,
}

/// Delaunay triangulation of `coords`, exact, by the chosen method.
pub fn delaunay(coords: &[[f64; 2]], opts: &Options) -> Result<Output> {
    if coords.len() >= (1usize << 31) - 4 {
        return Err(Error::TooManyPoints { n: coords.len() });
    }
    if let Some(i) = coords.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(Error::NonFinite { index: i });
    }
    let n = coords.len();
    // Adding 0.0 turns −0.0 into +0.0, so that equal points also sort equal.
    let mut all: Vec<[f64; 2]> = coords.iter().map(|p| [p[0] + 0.0, p[1] + 0.0]).collect();
    if let Some([x0, y0, x1, y1]) = opts.rectangle {
        if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite() && x0 < x1 && y0 < y1) {
            return Err(Error::BadRectangle { x0, y0, x1, y1 });
        }
        all.extend_from_slice(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]]);
    }
    match IntKernel::try_new(&all) {
        Some(k) => run(&k, n, opts, true),
        None => run(&FloatKernel::new(&all), n, opts, false),
    }
}

fn run<K: Kernel>(k: &K, n: usize, opts: &Options, integer_kernel: bool) -> Result<Output> {
    let points: Vec<u32> = (0..n as u32).collect();
    let tri = match (opts.method, opts.rectangle.is_some()) {
        (Method::Tribuild, false) => tribuild(k, &points, opts.points_per_bin)?,
        (Method::Tribuild, true) => {
            let c = [n as u32, n as u32 + 1, n as u32 + 2, n as u32 + 3];
            tribuild_in_rectangle(k, &points, c, opts.points_per_bin)?
        }
        (Method::DivideConquer, false) => divide_conquer(k, &points)?,
        (Method::DivideConquer, true) => {
            // The corners first, so that a point on a corner is the duplicate, not the corner.
            let [x0, y0] = k.xy(n as u32);
            let [x1, y1] = k.xy(n as u32 + 2);
            check_inside(k, &points, [x0, y0, x1, y1])?;
            let mut with_corners: Vec<u32> = (n as u32..n as u32 + 4).collect();
            with_corners.extend_from_slice(&points);
            divide_conquer(k, &with_corners)?
        }
    };
    if opts.strict {
        check::check(&tri.mesh, k)?;
    }
    Ok(compact(tri, k.len(), integer_kernel))
}

/// Drops the ghost triangles, renumbers the real ones, and gathers each vertex's star.
pub fn compact(tri: Triangulation, n_vertices: usize, integer_kernel: bool) -> Output {
    let m: &Mesh = &tri.mesh;
    let mut index = vec![-1i32; m.len()];
    let mut triangles = Vec::with_capacity(m.len());
    for t in 0..m.len() as u32 {
        if !m.is_ghost(t) {
            index[t as usize] = triangles.len() as i32;
            triangles.push(m.corners(t));
        }
    }
    let mut neighbors = Vec::with_capacity(triangles.len());
    for t in 0..m.len() as u32 {
        if index[t as usize] >= 0 {
            let e0 = 3 * t;
            // The edge opposite corner i starts at corner i+1.
            neighbors.push([1u32, 2, 0].map(|j| index[triangle(m.twin(e0 + j)) as usize]));
        }
    }
    let (star_offsets, star_triangles, on_hull) = stars(m, &index, n_vertices);
    Output { triangles, neighbors, duplicates: tri.duplicates, integer_kernel, star_offsets, star_triangles, on_hull }
}

/// For each vertex, its real triangles in counter-clockwise order. Rotating counter-clockwise
/// around v: from half-edge h leaving v, the next one leaving v is twin(prev(h)).
fn stars(m: &Mesh, index: &[i32], n_vertices: usize) -> (Vec<u32>, Vec<u32>, Vec<bool>) {
    let mut leaving = vec![u32::MAX; n_vertices];
    for e in 0..m.verts.len() as u32 {
        let v = m.vert(e);
        if v == GHOST {
            continue;
        }
        // For a hull vertex, start the CCW run just after the ghosts: a real triangle whose
        // clockwise neighbour around v (across e itself) is a ghost.
        let slot = &mut leaving[v as usize];
        if *slot == u32::MAX || (!m.is_ghost(triangle(e)) && m.is_ghost(triangle(m.twin(e)))) {
            *slot = e;
        }
    }
    let mut offsets = Vec::with_capacity(n_vertices + 1);
    let mut out = Vec::with_capacity(m.verts.len());
    let mut hull = vec![false; n_vertices];
    offsets.push(0u32);
    for v in 0..n_vertices {
        let start = leaving[v];
        if start != u32::MAX {
            let mut h = start;
            loop {
                let t = index[triangle(h) as usize];
                if t >= 0 {
                    out.push(t as u32);
                } else {
                    hull[v] = true;
                }
                h = m.twin(prev(h));
                if h == start {
                    break;
                }
            }
        }
        offsets.push(out.len() as u32);
    }
    (offsets, out, hull)
}
