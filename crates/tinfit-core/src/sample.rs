//! Interpolating a TIN at arbitrary points (Section 4.2): find the triangle that contains each
//! query point (exact orientation tests), then interpolate linearly inside it.

/// Heights of the TIN (`xy` vertex positions, `z` their heights, CCW `triangles`) at `queries`;
/// NaN outside every triangle. A uniform grid of buckets, each listing the triangles whose
/// bounding box meets it, keeps each query to a handful of exact tests.
pub fn sample(xy: &[[f64; 2]], z: &[f64], triangles: &[[u32; 3]], queries: &[[f64; 2]]) -> Vec<f64> {
    let mut out = vec![f64::NAN; queries.len()];
    if triangles.is_empty() || xy.is_empty() {
        return out;
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in xy {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    let side = ((triangles.len() as f64).sqrt().ceil() as usize).clamp(1, 4096);
    let (sx, sy) = (side as f64 / (x1 - x0).max(f64::MIN_POSITIVE), side as f64 / (y1 - y0).max(f64::MIN_POSITIVE));
    let cell = |x: f64, sc: f64, o: f64| (((x - o) * sc).floor().max(0.0) as usize).min(side - 1);
    // Buckets in compressed rows: count, prefix-sum, fill.
    let span = |t: &[u32; 3]| {
        let p = t.map(|v| xy[v as usize]);
        let (a, b) = (p.iter().map(|q| q[0]).fold(f64::INFINITY, f64::min), p.iter().map(|q| q[0]).fold(f64::NEG_INFINITY, f64::max));
        let (c, d) = (p.iter().map(|q| q[1]).fold(f64::INFINITY, f64::min), p.iter().map(|q| q[1]).fold(f64::NEG_INFINITY, f64::max));
        (cell(a, sx, x0), cell(b, sx, x0), cell(c, sy, y0), cell(d, sy, y0))
    };
    let mut start = vec![0usize; side * side + 1];
    for t in triangles {
        let (i0, i1, j0, j1) = span(t);
        for j in j0..=j1 {
            for i in i0..=i1 {
                start[j * side + i + 1] += 1;
            }
        }
    }
    for k in 0..side * side {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut items = vec![0u32; start[side * side]];
    for (n, t) in triangles.iter().enumerate() {
        let (i0, i1, j0, j1) = span(t);
        for j in j0..=j1 {
            for i in i0..=i1 {
                items[fill[j * side + i]] = n as u32;
                fill[j * side + i] += 1;
            }
        }
    }
    let q_index = xy.len() as u32;
    for (qi, q) in queries.iter().enumerate() {
        if !(q[0].is_finite() && q[1].is_finite()) || q[0] < x0 || q[0] > x1 || q[1] < y0 || q[1] > y1 {
            continue;
        }
        let kq = KernelWithQuery { xy, q: *q, q_index };
        let b = cell(q[1], sy, y0) * side + cell(q[0], sx, x0);
        for &t in &items[start[b]..start[b + 1]] {
            let [a, bb, c] = triangles[t as usize];
            if kq.orient(a, bb, q_index) >= 0 && kq.orient(bb, c, q_index) >= 0 && kq.orient(c, a, q_index) >= 0 {
                let (pa, pb, pc) = (xy[a as usize], xy[bb as usize], xy[c as usize]);
                let d = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]);
                let wb = ((q[0] - pa[0]) * (pc[1] - pa[1]) - (q[1] - pa[1]) * (pc[0] - pa[0])) / d;
                let wc = ((pb[0] - pa[0]) * (q[1] - pa[1]) - (pb[1] - pa[1]) * (q[0] - pa[0])) / d;
                out[qi] = (1.0 - wb - wc) * z[a as usize] + wb * z[bb as usize] + wc * z[c as usize];
                break;
            }
        }
    }
    out
}

/// The TIN's vertices plus one query point, with the crate's exact orientation test.
struct KernelWithQuery<'a> {
    xy: &'a [[f64; 2]],
    q: [f64; 2],
    q_index: u32,
}

impl KernelWithQuery<'_> {
    fn at(&self, i: u32) -> [f64; 2] {
        if i == self.q_index {
            self.q
        } else {
            self.xy[i as usize]
        }
    }
    fn orient(&self, a: u32, b: u32, c: u32) -> i32 {
        crate::predicates::orient_xy(self.at(a), self.at(b), self.at(c))
    }
}
