//! Python bindings of tinfit-core: convert numpy arrays, release the GIL, call, map errors.
//! Argument checking and normalisation (dtype, shape, contiguity) happen in Python first.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::Arc;
use tinfit_core::api::{Method, Options};
use tinfit_core::optimize::Optimize;
use tinfit_core::raster::{Height, Raster};
use tinfit_core::refine::{refine, Params, Progress};
use tinfit_core::Error;

mod landforms;
mod obj_text;
use obj_text::{obj_face_rows, obj_float_rows};

// Created under the public module name so that they pickle (e.g. across Dask workers).
pyo3::create_exception!(tinfit, TinfitError, PyValueError, "Base class of every tinfit error.");
pyo3::create_exception!(tinfit, InternalError, TinfitError, "A bug in tinfit: please report it.");

fn to_py(err: Error) -> PyErr {
    match err {
        Error::Internal { .. } => InternalError::new_err(err.to_string()),
        _ => TinfitError::new_err(err.to_string()),
    }
}

fn rows<T: numpy::Element, const K: usize>(py: Python<'_>, v: Vec<[T; K]>) -> PyResult<Py<PyAny>> {
    let n = v.len();
    let flat: Vec<T> = v.into_flattened(); // no copy: numpy takes this buffer over
    let a = Array2::from_shape_vec((n, K), flat).map_err(|e| InternalError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any().unbind())
}

/// Exact Delaunay triangulation of an (N, 2) C-contiguous float64 array.
#[pyfunction]
#[pyo3(signature = (points, *, method, rectangle=None, strict=false, points_per_bin=None))]
fn delaunay<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    method: &str,
    rectangle: Option<(f64, f64, f64, f64)>,
    strict: bool,
    points_per_bin: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let method = match method {
        "tribuild" => Method::Tribuild,
        "divide-conquer" => Method::DivideConquer,
        other => return Err(TinfitError::new_err(format!("unknown method {other:?}"))),
    };
    let view = points.as_array();
    if view.ncols() != 2 {
        return Err(TinfitError::new_err(format!("expected points of shape (N, 2), got {:?}", view.shape())));
    }
    let coords: Vec<[f64; 2]> = view.rows().into_iter().map(|r| [r[0], r[1]]).collect();
    let mut opts = Options { method, rectangle: rectangle.map(|r| [r.0, r.1, r.2, r.3]), strict, ..Default::default() };
    if let Some(p) = points_per_bin {
        opts.points_per_bin = p;
    }
    let out = py.detach(move || tinfit_core::delaunay(&coords, &opts)).map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item("triangles", rows(py, out.triangles.into_iter().map(|t| t.map(|v| v as i32)).collect())?)?;
    d.set_item("neighbors", rows(py, out.neighbors)?)?;
    d.set_item("duplicates", out.duplicates.into_iter().map(i64::from).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("star_offsets", out.star_offsets.into_iter().map(i64::from).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("star_triangles", out.star_triangles.into_iter().map(|t| t as i32).collect::<Vec<_>>().into_pyarray(py))?;
    d.set_item("on_hull", out.on_hull.into_pyarray(py))?;
    d.set_item("integer_kernel", out.integer_kernel)?;
    Ok(d)
}

/// Live progress of a running fit, readable from another Python thread.
#[pyclass(module = "tinfit._core", frozen)]
struct FitProgress {
    inner: Arc<Progress>,
}

#[pymethods]
impl FitProgress {
    #[new]
    fn new() -> Self {
        FitProgress { inner: Arc::new(Progress::default()) }
    }
    /// (vertices inserted so far, never decreasing; current worst error, NaN before the first report).
    fn read(&self) -> (u64, f64) {
        let v = self.inner.vertices.load(Relaxed);
        (v, if self.inner.worst_error_bits.load(Relaxed) == 0 { f64::NAN } else { self.inner.worst_error() })
    }
    /// (stage, removals kept so far): "greedy", "optimize" or "measure" — the furthest any of
    /// the fit's loops has reached (a big fit's blocks overlap) — and the optimizer's count.
    fn stage(&self) -> (&'static str, u64) {
        (tinfit_core::refine::Stage::name(self.inner.stage.load(Relaxed)), self.inner.removed.load(Relaxed))
    }
    /// Asks the running fit to stop: it raises KeyboardInterrupt within one refinement step.
    fn cancel(&self) {
        self.inner.cancel.store(true, Relaxed);
    }
}

/// Where the output vertices go: (column, row, height) as they are, or the world coordinates
/// of DESIGN §2 with the operations of Python's `Transform.to_world_in_place`, in its order
/// (X = (col0 + c)·dx + x0, Y = y0 − (row0 + r)·dy, Z = z·z_scale), so that the bits are the
/// same (tests/test_fit.py checks them against the formulas).
struct World {
    /// (x0, y0, dx, dy, col0, row0), or `None` for grid coordinates.
    transform: Option<(f64, f64, f64, f64, f64, f64)>,
    z_scale: f64,
}

impl World {
    #[inline(always)]
    fn vertex(&self, c: u32, r: u32, z: f64) -> [f64; 3] {
        let (c, r) = (c as f64, r as f64);
        let (x, y) = match self.transform {
            Some((x0, y0, dx, dy, col0, row0)) => ((c + col0) * dx + x0, y0 - (r + row0) * dy),
            None => (c, r),
        };
        [x, y, z * self.z_scale]
    }
}

/// How often the caller's thread looks for a pending signal (Ctrl-C) while the core runs.
const SIGNAL_POLL: std::time::Duration = std::time::Duration::from_millis(50);
/// Stack of the thread the core runs on (the main thread's usual size; a fit on all cores then
/// moves onto rayon's threads, see `tinfit_core::refine::refine`).
const CORE_STACK: usize = 8 << 20;

fn run_refine<Z: Height + numpy::Element>(
    py: Python<'_>,
    z: PyReadonlyArray2<'_, Z>,
    valid: Option<PyReadonlyArray2<'_, u8>>,
    mut params: Params,
    world: &World,
) -> PyResult<(tinfit_core::refine::Fit, Vec<[f64; 3]>)> {
    let (h, w) = z.as_array().dim();
    let zs = z.as_slice().map_err(|_| TinfitError::new_err("heights: expected a C-contiguous array"))?;
    let vs = match &valid {
        Some(v) => Some(v.as_slice().map_err(|_| TinfitError::new_err("valid: expected a C-contiguous array"))?),
        None => None,
    };
    // The cancel flag lives in the progress counters: the caller's, or ones of our own.
    let progress = params.progress.get_or_insert_with(|| Arc::new(Progress::default())).clone();
    let mut interrupt: Option<PyErr> = None;
    let result = py.detach(|| {
        // The core runs on its own thread while this one, which Python's signal handlers run
        // on, checks for a signal every SIGNAL_POLL: Ctrl-C (or a SIGTERM handler) raises
        // here at once and the core, seeing the cancel flag, stops within one step.
        std::thread::scope(|scope| {
            let (done, finished) = std::sync::mpsc::channel::<()>();
            let core = std::thread::Builder::new().name("tinfit-refine".into()).stack_size(CORE_STACK).spawn_scoped(scope, move || {
                let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    let raster = Raster::new(zs, vs, w, h)?;
                    refine(&raster, &params)
                }));
                let _ = done.send(());
                out
            });
            let core = match core {
                Ok(handle) => handle,
                Err(e) => return Err(Error::Internal { function: "refine", detail: format!("cannot start a thread: {e}") }),
            };
            while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = finished.recv_timeout(SIGNAL_POLL) {
                if interrupt.is_none() {
                    if let Err(err) = Python::attach(|py| py.check_signals()) {
                        progress.cancel.store(true, Relaxed);
                        interrupt = Some(err);
                    }
                }
            }
            // A panic is a bug; it must reach Python as InternalError, not as PanicException
            // (which `except Exception` misses).
            match core.join() {
                Ok(Ok(out)) => out,
                Ok(Err(panic)) | Err(panic) => {
                    let detail = panic.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| panic.downcast_ref::<String>().cloned());
                    Err(Error::Internal { function: "refine", detail: format!("panicked: {}", detail.unwrap_or_default()) })
                }
            }
        })
    });
    match (interrupt, result) {
        (Some(err), _) => Err(err),
        (None, Err(Error::Cancelled)) => Err(pyo3::exceptions::PyKeyboardInterrupt::new_err("fit cancelled")),
        (None, other) => {
            let fit = other.map_err(to_py)?;
            let vertices = fit.points.iter().map(|&[x, y]| world.vertex(x, y, zs[y as usize * w + x as usize].to_f64())).collect();
            Ok((fit, vertices))
        }
    }
}

/// Greedy TIN refinement of a C-contiguous (H, W) float32 or float64 heightfield whose nodata
/// samples are 0 in `valid` and already filled with finite stand-in heights. Triangles come
/// back CCW with Y northwards (clockwise in (column, row)). The vertices come back in world
/// coordinates when `transform` = (x0, y0, dx, dy, col0, row0) is given (see [`World`]), as
/// (column, row, height × z_scale) otherwise.
#[pyfunction]
#[pyo3(signature = (heights, *, tol, valid=None, max_vertices=None, max_triangles=None, lock_border=false, seeds=None, segments=None, strict=false, progress=None, threads=None, optimize="none", transform=None, z_scale=1.0))]
#[allow(clippy::too_many_arguments)]
fn refine_grid<'py>(
    py: Python<'py>,
    heights: &Bound<'py, PyAny>,
    tol: f64,
    valid: Option<PyReadonlyArray2<'py, u8>>,
    max_vertices: Option<usize>,
    max_triangles: Option<usize>,
    lock_border: bool,
    seeds: Option<PyReadonlyArray2<'py, u32>>,
    segments: Option<PyReadonlyArray2<'py, u32>>,
    strict: bool,
    progress: Option<&FitProgress>,
    threads: Option<usize>,
    optimize: &str,
    transform: Option<(f64, f64, f64, f64, f64, f64)>,
    z_scale: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let optimize = Optimize::parse(optimize).map_err(to_py)?;
    let world = World { transform, z_scale };
    let pairs = |a: Option<PyReadonlyArray2<'py, u32>>, name: &str| -> PyResult<Vec<[u32; 2]>> {
        match a {
            Some(a) if a.as_array().ncols() != 2 => Err(TinfitError::new_err(format!("{name}: expected an (N, 2) array"))),
            Some(a) => Ok(a.as_array().rows().into_iter().map(|r| [r[0], r[1]]).collect()),
            None => Ok(Vec::new()),
        }
    };
    let (seeds, segments) = (pairs(seeds, "seeds")?, pairs(segments, "segments")?);
    let params =
        Params { tol, max_vertices, max_triangles, lock_border, seeds, segments, strict, progress: progress.map(|p| p.inner.clone()), threads, optimize };
    let (fit, vertices) = if let Ok(z) = heights.extract::<PyReadonlyArray2<'py, f32>>() {
        run_refine(py, z, valid, params, &world)?
    } else if let Ok(z) = heights.extract::<PyReadonlyArray2<'py, f64>>() {
        run_refine(py, z, valid, params, &world)?
    } else {
        return Err(TinfitError::new_err("heights: expected a 2-D float32 or float64 array"));
    };
    let d = PyDict::new(py);
    d.set_item("points", rows(py, fit.points)?)?;
    d.set_item("vertices", rows(py, vertices)?)?;
    // The core's triangles are CCW in (column, row); rows grow southwards, so with Y northwards
    // (DESIGN §2) two corners swap: done here in place, not by a copy in numpy.
    let mut triangles = fit.triangles;
    triangles.iter_mut().for_each(|t| t.swap(1, 2));
    d.set_item("triangles", rows(py, triangles)?)?;
    d.set_item("constrained", rows(py, fit.constrained)?)?;
    let r = fit.report;
    let report = PyDict::new(py);
    report.set_item("vertices", r.vertices)?;
    report.set_item("triangles", r.triangles)?;
    report.set_item("max_error", r.max_error)?;
    report.set_item("rms_error", r.rms_error)?;
    report.set_item("valid_samples", r.valid_samples)?;
    report.set_item("stop_reason", r.stop.as_str())?;
    report.set_item("swaps", r.swaps)?;
    report.set_item("greedy_vertices", r.greedy_vertices)?;
    report.set_item("blocks", r.blocks)?;
    report.set_item("removed", r.moves.removed)?;
    report.set_item("relocated", r.moves.relocated)?;
    report.set_item("optimize_rounds", r.moves.rounds)?;
    let phases = PyDict::new(py);
    phases.set_item("greedy", r.seconds.greedy)?;
    phases.set_item("optimize", r.seconds.optimize)?;
    phases.set_item("measure", r.seconds.measure)?;
    report.set_item("phase_seconds", phases)?;
    d.set_item("report", report)?;
    Ok(d)
}

/// Heights of a TIN at query points: xy (N, 2) and z (N,) of the vertices, CCW triangles (M, 3)
/// uint32, queries (Q, 2); NaN outside.
#[pyfunction]
fn sample_tin<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    z: PyReadonlyArray1<'py, f64>,
    triangles: PyReadonlyArray2<'py, u32>,
    queries: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let two = |a: &PyReadonlyArray2<'py, f64>| -> Vec<[f64; 2]> { a.as_array().rows().into_iter().map(|r| [r[0], r[1]]).collect() };
    let (xy, q) = (two(&xy), two(&queries));
    let z = z.as_array().to_vec();
    let n = xy.len() as u32;
    let tris: Vec<[u32; 3]> = triangles.as_array().rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    if z.len() != xy.len() || tris.iter().any(|t| t.iter().any(|&v| v >= n)) {
        return Err(TinfitError::new_err("sample: triangles name vertices that do not exist"));
    }
    let out = py.detach(move || tinfit_core::sample::sample(&xy, &z, &tris, &q));
    Ok(out.into_pyarray(py))
}

/// Indices of the samples of a 1-D border profile to keep as vertices (both ends always), so
/// that every valid sample is within `tol` of the polyline through them.
#[pyfunction]
fn simplify_profile<'py>(
    py: Python<'py>,
    z: PyReadonlyArray1<'py, f64>,
    valid: PyReadonlyArray1<'py, u8>,
    tol: f64,
) -> PyResult<Bound<'py, numpy::PyArray1<i64>>> {
    let z = z.as_array().to_vec();
    let valid: Vec<bool> = valid.as_array().iter().map(|&v| v != 0).collect();
    if valid.len() != z.len() {
        return Err(TinfitError::new_err("simplify_profile: z and valid differ in length"));
    }
    if !(tol.is_finite() && tol > 0.0) {
        return Err(TinfitError::new_err(format!("tol: expected a positive finite tolerance, got {tol}")));
    }
    let keep = py.detach(move || tinfit_core::border::simplify(&z, &valid, tol));
    Ok(keep.into_iter().map(|i| i as i64).collect::<Vec<_>>().into_pyarray(py))
}

/// Indices of the samples of row `mid` of a band of rows around a tile border (the border's
/// canonical direction along the row) to keep as vertices: the 1-D rule, plus splits where the
/// band's samples on either side need them (see `tinfit_core::border::band_vertices`).
#[pyfunction]
#[pyo3(signature = (band, valid, mid, tol))]
fn band_border<'py>(
    py: Python<'py>,
    band: PyReadonlyArray2<'py, f64>,
    valid: PyReadonlyArray2<'py, u8>,
    mid: usize,
    tol: f64,
) -> PyResult<Bound<'py, numpy::PyArray1<i64>>> {
    let (h, w) = band.as_array().dim();
    if valid.as_array().dim() != (h, w) {
        return Err(TinfitError::new_err("band_border: band and valid differ in shape"));
    }
    if mid >= h || w == 0 {
        return Err(TinfitError::new_err(format!("band_border: row {mid} is outside a band of {h} rows")));
    }
    if !(tol.is_finite() && tol > 0.0) {
        return Err(TinfitError::new_err(format!("tol: expected a positive finite tolerance, got {tol}")));
    }
    let z: Vec<f64> = band.as_array().iter().copied().collect();
    let mask: Vec<u8> = valid.as_array().iter().map(|&v| (v != 0) as u8).collect();
    let keep = py.detach(move || {
        if h < 2 || w < 2 {
            // A band of the border alone (no rows beside it): the 1-D rule.
            let row = &z[mid * w..(mid + 1) * w];
            let valid: Vec<bool> = mask[mid * w..(mid + 1) * w].iter().map(|&v| v != 0).collect();
            return Ok(tinfit_core::border::simplify(row, &valid, tol));
        }
        let raster = Raster::new(&z, Some(&mask), w, h).map_err(|e| e.to_string())?;
        Ok::<_, String>(tinfit_core::border::band_vertices(&raster, mid, tol))
    });
    let keep = keep.map_err(TinfitError::new_err)?;
    Ok(keep.into_iter().map(|i| i as i64).collect::<Vec<_>>().into_pyarray(py))
}

/// How many blocks a fit of a `height × width` raster with these options is cut into (1: one
/// refinement loop): the core's own decision ([`tinfit_core::blocks::plan`]).
#[pyfunction]
#[pyo3(signature = (height, width, *, lock_border=false, max_vertices=None, max_triangles=None, optimize="none"))]
fn fit_blocks(height: usize, width: usize, lock_border: bool, max_vertices: Option<usize>, max_triangles: Option<usize>, optimize: &str) -> PyResult<usize> {
    if height < 2 || width < 2 {
        return Err(TinfitError::new_err(format!("expected a raster of at least 2×2 samples, got {height}×{width}")));
    }
    let optimize = Optimize::parse(optimize).map_err(to_py)?;
    let params = Params { lock_border, max_vertices, max_triangles, optimize, ..Params::new(1.0) };
    Ok(tinfit_core::blocks::plan(width, height, &params).map_or(1, |p| p.blocks()))
}

/// "release" or "debug": a debug extension is many times slower.
#[pyfunction]
fn build_profile() -> &'static str {
    if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    }
}

/// The scan kernel every fit of the process uses: sets it when `kernel` is given (`"auto"`,
/// `"scalar"`, `"avx2"`) and returns the one in use. The TINs are the same whichever it is:
/// tests and benchmarks compare them.
#[pyfunction]
#[pyo3(signature = (kernel=None))]
fn scan_kernel(kernel: Option<&str>) -> PyResult<&'static str> {
    match kernel {
        Some(name) => tinfit_core::lanes::use_kernel(name).map(|k| k.name()).map_err(to_py),
        None => Ok(tinfit_core::lanes::active().name()),
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("TinfitError", m.py().get_type::<TinfitError>())?;
    m.add("InternalError", m.py().get_type::<InternalError>())?;
    m.add_function(wrap_pyfunction!(delaunay, m)?)?;
    m.add_function(wrap_pyfunction!(build_profile, m)?)?;
    m.add_function(wrap_pyfunction!(refine_grid, m)?)?;
    m.add_function(wrap_pyfunction!(sample_tin, m)?)?;
    m.add_function(wrap_pyfunction!(simplify_profile, m)?)?;
    m.add_function(wrap_pyfunction!(band_border, m)?)?;
    m.add_function(wrap_pyfunction!(fit_blocks, m)?)?;
    m.add_function(wrap_pyfunction!(obj_float_rows, m)?)?;
    m.add_function(wrap_pyfunction!(obj_face_rows, m)?)?;
    m.add_function(wrap_pyfunction!(scan_kernel, m)?)?;
    m.add_class::<FitProgress>()?;
    landforms::register(m)?;
    m.add("BORDER_BAND", tinfit_core::border::BAND)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
