//! Bindings of `tinfit_core::landforms` (Section 4.4's features): numpy in and out, the GIL
//! released around the work, errors (and panics, which would be bugs) mapped to tinfit's
//! exceptions. Rasters come as C-contiguous (H, W) arrays, forests and index lists as flat
//! int64 indices, masks as bool, lists of polylines as (N, 2) int64 vertices end to end with
//! (L + 1,) int64 offsets.

use crate::{rows, to_py, InternalError, TinfitError};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tinfit_core::landforms::extract::{ExtremaOptions, LineOptions, Surface};
use tinfit_core::landforms::flow::Summits;
use tinfit_core::landforms::lines::Shape;
use tinfit_core::landforms::{extract, extrema, flow, lines, seeds, skeleton, surface, Grid};
use tinfit_core::{Error, Result};

/// A flat int64 (float64) array handed to Python.
type Int64<'py> = Bound<'py, PyArray1<i64>>;
type Float64<'py> = Bound<'py, PyArray1<f64>>;

/// Runs `work` without the GIL; a panic comes back as InternalError naming `function`.
fn detached<T: Send>(py: Python<'_>, function: &'static str, work: impl FnOnce() -> Result<T> + Send) -> PyResult<T> {
    let out = py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)));
    match out {
        Ok(r) => r.map_err(to_py),
        Err(panic) => {
            let detail = panic.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| panic.downcast_ref::<String>().cloned());
            Err(to_py(Error::Internal { function, detail: format!("panicked: {}", detail.unwrap_or_default()) }))
        }
    }
}

/// The grid of a 2-D array and its values, which must be C-contiguous.
fn raster<'a, T: numpy::Element>(a: &'a PyReadonlyArray2<'_, T>, name: &str) -> PyResult<(Grid, &'a [T])> {
    let (h, w) = a.as_array().dim();
    let g = Grid::new(h, w).map_err(to_py)?;
    let s = a.as_slice().map_err(|_| TinfitError::new_err(format!("{name}: expected a C-contiguous array")))?;
    Ok((g, s))
}

/// A raster of the same grid as `g`.
fn same<'a, T: numpy::Element>(a: &'a PyReadonlyArray2<'_, T>, name: &str, g: Grid) -> PyResult<&'a [T]> {
    let (g2, s) = raster(a, name)?;
    if g2 != g {
        return Err(TinfitError::new_err(format!("{name}: expected a {}×{} array, got {}×{}", g.h, g.w, g2.h, g2.w)));
    }
    Ok(s)
}

/// Flat indices below `n` as u32.
fn indices(a: &PyReadonlyArray1<'_, i64>, n: usize, name: &str) -> PyResult<Vec<u32>> {
    let v = a.as_array();
    if let Some(&bad) = v.iter().find(|&&x| x < 0 || x as u64 >= n as u64) {
        return Err(TinfitError::new_err(format!("{name}: index {bad} outside 0 … {}", n as i64 - 1)));
    }
    Ok(v.iter().map(|&x| x as u32).collect())
}

/// One flat index below the grid's size per sample of `g` (a forest's parents, roots, …).
fn per_sample(a: &PyReadonlyArray1<'_, i64>, g: Grid, name: &str) -> PyResult<Vec<u32>> {
    let v = indices(a, g.len(), name)?;
    if v.len() != g.len() {
        return Err(TinfitError::new_err(format!("{name}: expected one value per sample ({}), got {}", g.len(), v.len())));
    }
    Ok(v)
}

fn flat(py: Python<'_>, v: Vec<u32>) -> Int64<'_> {
    v.into_iter().map(i64::from).collect::<Vec<_>>().into_pyarray(py)
}

/// Polylines as (vertices (N, 2) int64 end to end, offsets (L + 1,) int64).
fn polylines_out<T: Copy + Into<i64>, const K: usize>(py: Python<'_>, lines: Vec<Vec<[T; K]>>) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    let mut offsets = vec![0i64];
    let mut all: Vec<[i64; K]> = Vec::with_capacity(lines.iter().map(Vec::len).sum());
    for l in lines {
        all.extend(l.into_iter().map(|p| p.map(Into::into)));
        offsets.push(all.len() as i64);
    }
    Ok((rows(py, all)?, offsets.into_pyarray(py).into_any().unbind()))
}

/// Polylines of flat indices as (indices (N,) int64 end to end, offsets (L + 1,) int64).
fn chains_out(py: Python<'_>, chains: Vec<Vec<u32>>) -> (Int64<'_>, Int64<'_>) {
    let mut offsets = vec![0i64];
    let mut all = Vec::with_capacity(chains.iter().map(Vec::len).sum());
    for c in chains {
        all.extend(c.into_iter().map(i64::from));
        offsets.push(all.len() as i64);
    }
    (all.into_pyarray(py), offsets.into_pyarray(py))
}

/// Offsets (L + 1,) into `n` items: non-decreasing, from 0 to `n`.
fn checked_offsets(a: &PyReadonlyArray1<'_, i64>, n: usize, name: &str) -> PyResult<Vec<usize>> {
    let v: Vec<i64> = a.as_array().to_vec();
    let ok = v.first() == Some(&0) && v.last() == Some(&(n as i64)) && v.windows(2).all(|w| w[0] <= w[1]);
    if !ok {
        return Err(TinfitError::new_err(format!("{name}: expected non-decreasing offsets from 0 to {n}")));
    }
    Ok(v.into_iter().map(|x| x as usize).collect())
}

/// The steepest-ascent and steepest-descent forests of `f` (H, W) float64 over `valid` (H, W)
/// bool: each sample's parent, flat int64.
#[pyfunction]
fn landform_trees<'py>(py: Python<'py>, f: PyReadonlyArray2<'py, f64>, valid: PyReadonlyArray2<'py, bool>) -> PyResult<(Int64<'py>, Int64<'py>)> {
    let (g, fs) = raster(&f, "f")?;
    let vs = same(&valid, "valid", g)?;
    let (up, down) = detached(py, "landforms::flow::trees", || Ok(flow::trees(fs, vs, g)))?;
    Ok((flat(py, up), flat(py, down)))
}

/// The root of each sample of a forest (flat int64 parents).
#[pyfunction]
fn landform_roots<'py>(py: Python<'py>, parent: PyReadonlyArray1<'py, i64>) -> PyResult<Int64<'py>> {
    let p = indices(&parent, parent.as_array().len(), "parent")?;
    Ok(flat(py, detached(py, "landforms::flow::roots", || flow::roots(&p))?))
}

/// The number of steps from each sample of a forest to its root.
#[pyfunction]
fn landform_depths<'py>(py: Python<'py>, parent: PyReadonlyArray1<'py, i64>) -> PyResult<Int64<'py>> {
    let p = indices(&parent, parent.as_array().len(), "parent")?;
    Ok(flat(py, detached(py, "landforms::flow::depths", || flow::depths(&p))?))
}

/// Valid samples whose path passes through each sample (float64, as counts).
#[pyfunction]
fn landform_accumulation<'py>(py: Python<'py>, parent: PyReadonlyArray1<'py, i64>, valid: PyReadonlyArray1<'py, bool>) -> PyResult<Float64<'py>> {
    let p = indices(&parent, parent.as_array().len(), "parent")?;
    let v = valid.as_slice().map_err(|_| TinfitError::new_err("valid: expected a C-contiguous array"))?;
    if v.len() != p.len() {
        return Err(TinfitError::new_err("valid: expected one value per sample of the forest"));
    }
    let acc = detached(py, "landforms::flow::accumulation", || flow::accumulation(&p, v))?;
    Ok(acc.into_iter().map(f64::from).collect::<Vec<_>>().into_pyarray(py))
}

/// Each valid sample's basin: the position of its root in `peaks` (NONE if it is not there).
fn basin_of(root: &[u32], peaks: &[u32], valid: &[bool], g: Grid) -> Vec<u32> {
    let mut node = vec![u32::MAX; g.len()];
    for (k, &p) in peaks.iter().enumerate() {
        node[p as usize] = k as u32;
    }
    root.iter().zip(valid).map(|(&r, &v)| if v { node[r as usize] } else { u32::MAX }).collect()
}

fn summits_in(
    g: Grid,
    roots: &PyReadonlyArray1<'_, i64>,
    prominence: &PyReadonlyArray1<'_, f64>,
    merges: Option<&PyReadonlyArray2<'_, i64>>,
) -> PyResult<Summits> {
    let r = indices(roots, g.len(), "roots")?;
    let p = prominence.as_array().to_vec();
    if p.len() != r.len() || merges.is_some_and(|m| m.as_array().ncols() != 3) {
        return Err(TinfitError::new_err("summits: expected roots (K,), prominence (K,) and merges (M, 3)"));
    }
    let m = merges.map(|m| m.as_array());
    let mut merges = Vec::new();
    for row in m.iter().flat_map(|m| m.rows()) {
        let mut out = [0u32; 3];
        for (o, &v) in out.iter_mut().zip(row) {
            if v < 0 || v as u64 >= g.len() as u64 {
                return Err(TinfitError::new_err(format!("merges: index {v} outside the raster")));
            }
            *o = v as u32;
        }
        merges.push(out);
    }
    Ok(Summits { roots: r, prominence: p, merges })
}

/// Every valid root of `parent` on `f`, its prominence and the key saddles: (roots (K,) int64,
/// prominence (K,) float64, merges (M, 3) int64 (lower root, its side, the other side)).
#[pyfunction]
fn landform_summits<'py>(
    py: Python<'py>,
    f: PyReadonlyArray2<'py, f64>,
    valid: PyReadonlyArray2<'py, bool>,
    parent: PyReadonlyArray1<'py, i64>,
    root: PyReadonlyArray1<'py, i64>,
) -> PyResult<(Int64<'py>, Float64<'py>, Py<PyAny>)> {
    let (g, fs) = raster(&f, "f")?;
    let vs = same(&valid, "valid", g)?;
    let (p, r) = (per_sample(&parent, g, "parent")?, per_sample(&root, g, "root")?);
    let s = detached(py, "landforms::flow::summits", || {
        let peaks: Vec<u32> = (0..g.len() as u32).filter(|&i| p[i as usize] == i && vs[i as usize]).collect();
        let basin = basin_of(&r, &peaks, vs, g);
        Ok(flow::summits(fs, 1.0, vs, &peaks, &basin, g))
    })?;
    let merges: Vec<[i64; 3]> = s.merges.into_iter().map(|m| m.map(i64::from)).collect();
    Ok((flat(py, s.roots), s.prominence.into_pyarray(py), rows(py, merges)?))
}

/// The forest with every root of prominence below `threshold` rerouted over its key saddle.
#[pyfunction]
fn landform_breach<'py>(
    py: Python<'py>,
    parent: PyReadonlyArray1<'py, i64>,
    roots: PyReadonlyArray1<'py, i64>,
    prominence: PyReadonlyArray1<'py, f64>,
    merges: PyReadonlyArray2<'py, i64>,
    threshold: f64,
) -> PyResult<Int64<'py>> {
    let p = indices(&parent, parent.as_array().len(), "parent")?;
    let g = Grid::new(1, p.len().max(1)).map_err(to_py)?;
    let s = summits_in(g, &roots, &prominence, Some(&merges))?;
    Ok(flat(py, detached(py, "landforms::flow::breach", || flow::breach(&p, &s, threshold))?))
}

/// Valid samples whose 8 neighbours are valid.
#[pyfunction]
fn landform_interior<'py>(py: Python<'py>, valid: PyReadonlyArray2<'py, bool>) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let (g, vs) = raster(&valid, "valid")?;
    Ok(detached(py, "landforms::grid::interior", || Ok(tinfit_core::landforms::grid::interior(vs, g)))?.into_pyarray(py))
}

/// The peaks of `z` among the roots: ((K, 2) int64 (column, row), heights (K,), prominence (K,)).
#[pyfunction]
#[pyo3(signature = (z, valid, root, roots, prominence, *, min_prominence, separation, snap))]
#[allow(clippy::too_many_arguments)]
fn landform_select<'py>(
    py: Python<'py>,
    z: PyReadonlyArray2<'py, f64>,
    valid: PyReadonlyArray2<'py, bool>,
    root: PyReadonlyArray1<'py, i64>,
    roots: PyReadonlyArray1<'py, i64>,
    prominence: PyReadonlyArray1<'py, f64>,
    min_prominence: f64,
    separation: f64,
    snap: usize,
) -> PyResult<(Py<PyAny>, Float64<'py>, Float64<'py>)> {
    let (g, zs) = raster(&z, "z")?;
    let vs = same(&valid, "valid", g)?;
    let r = per_sample(&root, g, "root")?;
    let s = summits_in(g, &roots, &prominence, None)?;
    let e = detached(py, "landforms::extrema::select", || {
        let basin = basin_of(&r, &s.roots, vs, g);
        Ok(extrema::select(zs, 1.0, vs, &basin, &s, g, min_prominence, separation, snap))
    })?;
    Ok((rows(py, e.at)?, e.height.into_pyarray(py), e.prominence.into_pyarray(py)))
}

/// Children whose edge to their parent is a ridge edge (flat int64, ascending).
#[pyfunction]
fn landform_network<'py>(
    py: Python<'py>,
    parent: PyReadonlyArray1<'py, i64>,
    eligible: PyReadonlyArray2<'py, bool>,
    ridge: PyReadonlyArray2<'py, f64>,
    acc: PyReadonlyArray1<'py, f64>,
    threshold: f64,
    min_accumulation: f64,
) -> PyResult<Int64<'py>> {
    let (g, el) = raster(&eligible, "eligible")?;
    let t = same(&ridge, "ridge", g)?;
    let p = per_sample(&parent, g, "parent")?;
    let a: Vec<u32> = acc.as_array().iter().map(|&v| v.clamp(0.0, u32::MAX as f64) as u32).collect();
    if a.len() != g.len() {
        return Err(TinfitError::new_err(format!("acc: expected one value per sample ({}), got {}", g.len(), a.len())));
    }
    Ok(flat(py, detached(py, "landforms::lines::network", || Ok(lines::network(&p, el, t, 1.0, &a, threshold, min_accumulation)))?))
}

/// The simplified polylines of the ridge edges `child → parent[child]`.
#[pyfunction]
#[pyo3(signature = (parent, child, height, eligible, *, min_length, segment_tol))]
fn landform_polylines<'py>(
    py: Python<'py>,
    parent: PyReadonlyArray1<'py, i64>,
    child: PyReadonlyArray1<'py, i64>,
    height: PyReadonlyArray2<'py, f64>,
    eligible: PyReadonlyArray2<'py, bool>,
    min_length: f64,
    segment_tol: f64,
) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    let (g, hs) = raster(&height, "height")?;
    let el = same(&eligible, "eligible", g)?;
    let (p, c) = (per_sample(&parent, g, "parent")?, indices(&child, g.len(), "child")?);
    let out = detached(py, "landforms::lines::polylines", || Ok(lines::polylines(&p, &c, hs, 1.0, el, g, Shape { min_length, segment_tol })))?;
    polylines_out(py, out)
}

/// The mask with its holes of at most `max_area` samples filled.
#[pyfunction]
fn landform_fill_holes<'py>(py: Python<'py>, mask: PyReadonlyArray2<'py, bool>, max_area: f64) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let (g, m) = raster(&mask, "mask")?;
    Ok(detached(py, "landforms::skeleton::fill_holes", || Ok(skeleton::fill_holes(m, g, max_area)))?.into_pyarray(py))
}

/// The mask thinned to one-sample-wide curves (flat bool).
#[pyfunction]
fn landform_thin<'py>(py: Python<'py>, mask: PyReadonlyArray2<'py, bool>) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let (g, m) = raster(&mask, "mask")?;
    Ok(detached(py, "landforms::skeleton::thin", || Ok(skeleton::thin(m, g)))?.into_pyarray(py))
}

/// The skeleton without its 8-connected pieces of fewer than `min_samples` samples.
#[pyfunction]
fn landform_drop_small<'py>(py: Python<'py>, skel: PyReadonlyArray2<'py, bool>, min_samples: usize) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let (g, m) = raster(&skel, "skel")?;
    Ok(detached(py, "landforms::skeleton::drop_small", || Ok(skeleton::drop_small(m, g, min_samples)))?.into_pyarray(py))
}

/// The chains of a skeleton (flat indices, with offsets).
#[pyfunction]
#[pyo3(signature = (skel, breaks, rank=None))]
fn landform_trace<'py>(
    py: Python<'py>,
    skel: PyReadonlyArray2<'py, bool>,
    breaks: PyReadonlyArray1<'py, i64>,
    rank: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<(Int64<'py>, Int64<'py>)> {
    let (g, m) = raster(&skel, "skel")?;
    let b = indices(&breaks, g.len(), "breaks")?;
    let r = match &rank {
        Some(r) => Some(same(r, "rank", g)?),
        None => None,
    };
    let chains = detached(py, "landforms::skeleton::trace", || Ok(skeleton::trace(m, g, &b, |i| r.map_or(0.0, |r| r[i as usize]))))?;
    Ok(chains_out(py, chains))
}

/// Chains pruned of spurs and short pieces (flat indices, with offsets).
#[pyfunction]
fn landform_prune<'py>(
    py: Python<'py>,
    chains: PyReadonlyArray1<'py, i64>,
    offsets: PyReadonlyArray1<'py, i64>,
    width: usize,
    min_length: f64,
    keep_ends: PyReadonlyArray1<'py, i64>,
) -> PyResult<(Int64<'py>, Int64<'py>)> {
    let n = (u32::MAX - 1) as usize;
    let flat_chains = indices(&chains, n, "chains")?;
    let o = checked_offsets(&offsets, flat_chains.len(), "offsets")?;
    if width == 0 {
        return Err(TinfitError::new_err("width: expected a positive raster width"));
    }
    let mut keep = indices(&keep_ends, n, "keep_ends")?;
    keep.sort_unstable();
    keep.dedup();
    let list: Vec<Vec<u32>> = o.windows(2).map(|s| flat_chains[s[0]..s[1]].to_vec()).collect();
    let out = detached(py, "landforms::lines::prune", || Ok(lines::prune(list, width, min_length, &keep)))?;
    Ok(chains_out(py, out))
}

/// Mask of the vertices Douglas–Peucker keeps within `tol`, for polylines end to end.
#[pyfunction]
fn landform_douglas_peucker<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    starts: PyReadonlyArray1<'py, i64>,
    tol: f64,
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let a = xy.as_array();
    if a.ncols() != 2 {
        return Err(TinfitError::new_err("xy: expected an (N, 2) array"));
    }
    let pts: Vec<[f64; 2]> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
    let s = checked_offsets(&starts, pts.len(), "starts")?;
    Ok(detached(py, "landforms::lines::douglas_peucker", || Ok(lines::douglas_peucker(&pts, &s, tol)))?.into_pyarray(py))
}

/// Peaks, pits, ridges and valleys of the filtered surface `f` (see
/// `tinfit_core::landforms::extract`): a dict of peaks/pits (K, 2) int64, *_heights,
/// *_prominence, and ridges/valleys as (vertices, offsets) (without `ridge`: no lines).
#[pyfunction]
#[pyo3(signature = (f, z, valid, *, prominence, separation, snap, ridge=None, eligible=None, threshold=0.0, min_accumulation=0.0, min_length=0.0, segment_tol=0.0))]
#[allow(clippy::too_many_arguments)]
fn landform_extract<'py>(
    py: Python<'py>,
    f: PyReadonlyArray2<'py, f64>,
    z: PyReadonlyArray2<'py, f64>,
    valid: PyReadonlyArray2<'py, bool>,
    prominence: f64,
    separation: f64,
    snap: usize,
    ridge: Option<PyReadonlyArray2<'py, f64>>,
    eligible: Option<PyReadonlyArray2<'py, bool>>,
    threshold: f64,
    min_accumulation: f64,
    min_length: f64,
    segment_tol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (g, fs) = raster(&f, "f")?;
    let (zs, vs) = (same(&z, "z", g)?, same(&valid, "valid", g)?);
    let line_arrays = match (&ridge, &eligible) {
        (Some(r), Some(e)) => Some((same(r, "ridge", g)?, same(e, "eligible", g)?)),
        (None, None) => None,
        _ => return Err(TinfitError::new_err("ridge and eligible: give both or neither")),
    };
    let s = Surface { grid: g, f: fs, z: zs, valid: vs };
    let o = ExtremaOptions { prominence, separation, snap };
    let l = line_arrays.map(|(ridge, eligible)| LineOptions { ridge, eligible, threshold, min_accumulation, shape: Shape { min_length, segment_tol } });
    let (peaks, pits) = detached(py, "landforms::extract", || extract::extract(&s, &o, l.as_ref()))?;
    let d = PyDict::new(py);
    for (name, side) in [("peak", peaks), ("pit", pits)] {
        d.set_item(format!("{name}s"), rows(py, side.extrema.at)?)?;
        d.set_item(format!("{name}_heights"), side.extrema.height.into_pyarray(py))?;
        d.set_item(format!("{name}_prominence"), side.extrema.prominence.into_pyarray(py))?;
        d.set_item(if name == "peak" { "ridges" } else { "valleys" }, polylines_out(py, side.lines)?)?;
    }
    Ok(d)
}

/// Immerkær's white-noise σ of `z` (H, W) float64 (nodata as 0) over `valid`.
#[pyfunction]
fn landform_noise<'py>(py: Python<'py>, z: PyReadonlyArray2<'py, f64>, valid: PyReadonlyArray2<'py, bool>) -> PyResult<f64> {
    let (g, zs) = raster(&z, "z")?;
    let vs = same(&valid, "valid", g)?;
    detached(py, "landforms::surface::noise_sigma", || Ok(surface::noise_sigma(zs, vs, g)))
}

/// Mean |∇f| over the samples whose 8 neighbours are valid.
#[pyfunction]
fn landform_mean_slope<'py>(py: Python<'py>, f: PyReadonlyArray2<'py, f64>, valid: PyReadonlyArray2<'py, bool>) -> PyResult<f64> {
    let (g, fs) = raster(&f, "f")?;
    let vs = same(&valid, "valid", g)?;
    detached(py, "landforms::surface::mean_slope", || Ok(surface::mean_slope(fs, vs, g)))
}

/// `f = np.round(f / quantum) * quantum`, in place (a C-contiguous float64 array).
#[pyfunction]
fn landform_quantize(py: Python<'_>, mut f: numpy::PyReadwriteArray2<'_, f64>, quantum: f64) -> PyResult<()> {
    let fs = f.as_slice_mut().map_err(|_| TinfitError::new_err("f: expected a C-contiguous array"))?;
    detached(py, "landforms::surface::quantize", || {
        surface::quantize(fs, quantum);
        Ok(())
    })
}

/// `scipy.ndimage.gaussian_filter(x, sigma)[r:-r, r:-r]` of a padded (H + 2r, W + 2r) float64
/// array, for scipy's kernel `weights` (2r + 1 values) of that sigma: (H, W) float64. With
/// `pad`, `x` is the (H, W) raster, padded here as `np.pad(x, r, "reflect", reflect_type="odd")`
/// pads it (r < H and r < W). With `subtract_from` (H, W), the result is `subtract_from − filtered`.
#[pyfunction]
#[pyo3(signature = (x, weights, *, pad=false, subtract_from=None))]
fn landform_gaussian<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    weights: PyReadonlyArray1<'py, f64>,
    pad: bool,
    subtract_from: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Py<PyAny>> {
    let (g, xs) = raster(&x, "x")?;
    let wt = weights.as_array().to_vec();
    let r = wt.len() / 2;
    if wt.len().is_multiple_of(2) {
        return Err(TinfitError::new_err(format!("weights: expected an odd number of weights, got {}", wt.len())));
    }
    let (ph, pw) = if pad { (g.h + 2 * r, g.w + 2 * r) } else { (g.h, g.w) };
    if ph <= 2 * r || pw <= 2 * r || (pad && (r >= g.h || r >= g.w)) {
        return Err(TinfitError::new_err(format!("weights: {} weights are too many for a {}×{} array", wt.len(), g.h, g.w)));
    }
    let out_grid = Grid::new(ph - 2 * r, pw - 2 * r).map_err(to_py)?;
    let from = match &subtract_from {
        Some(a) => Some(same(a, "subtract_from", out_grid)?),
        None => None,
    };
    let out = detached(py, "landforms::surface::gaussian", || {
        Ok(if pad {
            let padded = surface::odd_pad(xs, g.h, g.w, r).unwrap_or_default();
            surface::gaussian_from(&padded, ph, pw, &wt, from)
        } else {
            surface::gaussian_from(xs, ph, pw, &wt, from)
        })
    })?;
    let a = Array2::from_shape_vec((ph - 2 * r, pw - 2 * r), out).map_err(|e| InternalError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any().unbind())
}

/// Section 4.4's seeds and segments: `extrema` (P, 2) int64 (column, row); the polylines'
/// vertices (N, 2) int64 end to end, their offsets (L + 1,) and kinds (L,) (0 ridge, 1 valley).
#[pyfunction]
fn section44<'py>(
    py: Python<'py>,
    extrema: PyReadonlyArray2<'py, i64>,
    vertices: PyReadonlyArray2<'py, i64>,
    offsets: PyReadonlyArray1<'py, i64>,
    kinds: PyReadonlyArray1<'py, u8>,
) -> PyResult<Bound<'py, PyDict>> {
    let pairs = |a: &PyReadonlyArray2<'py, i64>, name: &str| -> PyResult<Vec<[i64; 2]>> {
        let v = a.as_array();
        if v.ncols() != 2 && v.nrows() > 0 {
            return Err(TinfitError::new_err(format!("{name}: expected an (N, 2) array")));
        }
        Ok(v.rows().into_iter().map(|r| [r[0], r[1]]).collect())
    };
    let (e, v) = (pairs(&extrema, "extrema")?, pairs(&vertices, "vertices")?);
    let o = checked_offsets(&offsets, v.len(), "offsets")?;
    let k = kinds.as_array().to_vec();
    if k.len() + 1 != o.len() {
        return Err(TinfitError::new_err("kinds: expected one kind per polyline"));
    }
    let s = detached(py, "landforms::seeds::section44", || {
        let lines: Vec<(&[[i64; 2]], u8)> = o.windows(2).zip(&k).map(|(w, &kind)| (&v[w[0]..w[1]], kind)).collect();
        seeds::section44(&e, &lines)
    })?;
    let d = PyDict::new(py);
    d.set_item("seeds", rows(py, s.seeds)?)?;
    d.set_item("segments", rows(py, s.segments)?)?;
    d.set_item("dropped", s.dropped)?;
    d.set_item("projections", s.projections)?;
    Ok(d)
}

/// Adds this module's functions to `tinfit._core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(landform_trees, m)?)?;
    m.add_function(wrap_pyfunction!(landform_roots, m)?)?;
    m.add_function(wrap_pyfunction!(landform_depths, m)?)?;
    m.add_function(wrap_pyfunction!(landform_accumulation, m)?)?;
    m.add_function(wrap_pyfunction!(landform_summits, m)?)?;
    m.add_function(wrap_pyfunction!(landform_breach, m)?)?;
    m.add_function(wrap_pyfunction!(landform_interior, m)?)?;
    m.add_function(wrap_pyfunction!(landform_select, m)?)?;
    m.add_function(wrap_pyfunction!(landform_network, m)?)?;
    m.add_function(wrap_pyfunction!(landform_polylines, m)?)?;
    m.add_function(wrap_pyfunction!(landform_fill_holes, m)?)?;
    m.add_function(wrap_pyfunction!(landform_thin, m)?)?;
    m.add_function(wrap_pyfunction!(landform_drop_small, m)?)?;
    m.add_function(wrap_pyfunction!(landform_trace, m)?)?;
    m.add_function(wrap_pyfunction!(landform_prune, m)?)?;
    m.add_function(wrap_pyfunction!(landform_douglas_peucker, m)?)?;
    m.add_function(wrap_pyfunction!(landform_extract, m)?)?;
    m.add_function(wrap_pyfunction!(landform_noise, m)?)?;
    m.add_function(wrap_pyfunction!(landform_mean_slope, m)?)?;
    m.add_function(wrap_pyfunction!(landform_quantize, m)?)?;
    m.add_function(wrap_pyfunction!(landform_gaussian, m)?)?;
    m.add_function(wrap_pyfunction!(section44, m)?)?;
    Ok(())
}
