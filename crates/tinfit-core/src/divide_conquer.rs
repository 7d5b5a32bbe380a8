//! Divide-and-conquer Delaunay triangulation (Section 3.1). Placeholder: being written.

use crate::error::{Error, Result};
use crate::predicates::Kernel;
use crate::tribuild::Triangulation;

/// Delaunay triangulation of `points` (kernel indices), bounded by their convex hull.
pub fn divide_conquer<K: Kernel>(_k: &K, _points: &[u32]) -> Result<Triangulation> {
    Err(Error::Internal { function: "divide_conquer", detail: "not implemented yet".into() })
}
