//! Wavefront OBJ text: rows of numbers formatted on all cores for `tinfit/io/mesh/obj.py`,
//! which writes the header, the material lines and these blocks in order.
//!
//! Floats are written in their shortest form that round-trips, spelt as Python's repr spells
//! them ("500000.0", "0.1", "1e-07", "1e+300"), so the file reads back to the very same float64
//! values. (Where two shortest forms are equally near, e.g. 819.36798095703125, Rust keeps the
//! upper one, 819.3679809570313, and repr the even one, …312: both read back exactly.)

use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use rayon::prelude::*;
use std::borrow::Cow;
use std::io::Write;

/// Rows per job: big enough to pay for a job, small enough to spread over the cores.
const ROWS_PER_JOB: usize = 8192;

/// Formats `rows` (flat, `width` values a row) job by job on rayon's threads, concatenated
/// in order.
fn format_rows<T: Sync>(rows: &[T], width: usize, row: impl Fn(&mut Vec<u8>, &[T]) + Sync) -> Vec<u8> {
    if width == 0 {
        return Vec::new();
    }
    let parts: Vec<Vec<u8>> = rows
        .par_chunks(width * ROWS_PER_JOB)
        .map(|job| {
            let mut text = Vec::with_capacity(job.len() * 20);
            for r in job.chunks(width) {
                row(&mut text, r);
            }
            text
        })
        .collect();
    parts.concat()
}

/// Appends `v`'s shortest round-trip form. Rust's `{:?}` switches to an exponent at the same
/// magnitudes as repr (below 1e-4, from 1e16 on) but spells it "1e-7", "1e300": respelt
/// "1e-07", "1e+300".
fn push_repr(text: &mut Vec<u8>, v: f64) {
    let start = text.len();
    // (Writing into a Vec cannot fail.)
    let _ = write!(text, "{v:?}");
    let Some(e) = text[start..].iter().position(|&c| c == b'e') else { return };
    // Respelt in place, at the end of the text: a sign if there is none, a leading 0 for one digit.
    let mut digits = start + e + 1;
    if text[digits] == b'-' {
        digits += 1;
    } else {
        text.insert(digits, b'+');
        digits += 1;
    }
    if text.len() - digits < 2 {
        text.insert(digits, b'0');
    }
}

/// `tag v0 v1 …\n` for every row of `values` (an (N, K) float64 array).
#[pyfunction]
pub fn obj_float_rows<'py>(py: Python<'py>, tag: &str, values: PyReadonlyArray2<'py, f64>) -> PyResult<Bound<'py, PyBytes>> {
    let width = values.shape()[1];
    // The rows in place when they are C-contiguous (a copy only of a strided view).
    let flat: Cow<[f64]> = match values.as_slice() {
        Ok(rows) => Cow::Borrowed(rows),
        Err(_) => Cow::Owned(values.as_array().iter().copied().collect()),
    };
    let tag = tag.as_bytes();
    let text = py.detach(|| {
        format_rows(&flat, width, |text, r| {
            text.extend_from_slice(tag);
            for &v in r {
                text.push(b' ');
                push_repr(text, v);
            }
            text.push(b'\n');
        })
    });
    Ok(PyBytes::new(py, &text))
}

/// `f c0 c1 c2\n` for every triangle (an (M, 3) array of 0-based vertex indices), each corner
/// `corner` with every `#` replaced by the corner's 1-based index: "#" (positions only),
/// "#/#" (with texture coordinates), "#//#" (with normals) or "#/#/#" (both).
#[pyfunction]
pub fn obj_face_rows<'py>(py: Python<'py>, triangles: PyReadonlyArray2<'py, u32>, corner: &str) -> PyResult<Bound<'py, PyBytes>> {
    if triangles.shape()[1] != 3 {
        return Err(pyo3::exceptions::PyValueError::new_err("triangles: expected an (M, 3) array"));
    }
    let pieces: Vec<&[u8]> = corner.split('#').map(str::as_bytes).collect();
    let flat: Cow<[u32]> = match triangles.as_slice() {
        Ok(rows) => Cow::Borrowed(rows),
        Err(_) => Cow::Owned(triangles.as_array().iter().copied().collect()),
    };
    let text = py.detach(|| {
        format_rows(&flat, 3, |text, t| {
            text.push(b'f');
            for &v in t {
                text.push(b' ');
                text.extend_from_slice(pieces[0]);
                for piece in &pieces[1..] {
                    let _ = write!(text, "{}", v as u64 + 1);
                    text.extend_from_slice(piece);
                }
            }
            text.push(b'\n');
        })
    });
    Ok(PyBytes::new(py, &text))
}
