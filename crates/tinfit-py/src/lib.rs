//! Python bindings of tinfit-core: convert numpy arrays, release the GIL, call, map errors.
//! Argument checking and normalisation (dtype, shape, contiguity) happen in Python first.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tinfit_core::api::{Method, Options};
use tinfit_core::Error;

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
    let flat: Vec<T> = v.into_iter().flatten().collect();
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

/// "release" or "debug": a debug extension is many times slower.
#[pyfunction]
fn build_profile() -> &'static str {
    if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("TinfitError", m.py().get_type::<TinfitError>())?;
    m.add("InternalError", m.py().get_type::<InternalError>())?;
    m.add_function(wrap_pyfunction!(delaunay, m)?)?;
    m.add_function(wrap_pyfunction!(build_profile, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
