//! Section 4.4's terrain features on a grid: peaks, pits, ridge and valley lines, and the
//! seeds and segments of a feature-fitted TIN.
//!
//! The method is described in `tinfit/landforms/extract.py`; this is its engine, written to
//! give exactly the arrays of the numpy implementation it replaced (kept in
//! `tests/landforms_reference/` as the oracle the tests compare with): the same float
//! operations in the same order wherever a float is compared, the same tie rules everywhere.
//!
//! Modules, each using only those above it (`grid` is used by all):
//!
//! ```text
//! grid      shape and flat indices, connected components, numpy's pairwise sum and sort
//!           order, a fast fixed hash, the run-time AVX2 dispatch (`simd!`)
//! surface   the filter (Gaussian by rows), noise estimate, mean slope, rounding
//! flow      steepest-ascent forest, basins, prominence and key saddles, breaching, accumulation
//! extrema   peaks and pits (flow's summits)
//! skeleton  the ridge samples on a padded canvas: hole filling, thinning, tracing
//! lines     ridge edges, pruning, Douglas–Peucker, polylines (skeleton)
//! extract   flow, extrema and lines on f and on −f, each side on its own thread
//! seeds     Section 4.4: L ∪ E ∪ P and the segments between them
//! ```
//!
//! Parallel work (rayon) is split by rows or by side and put back in a fixed order, so the
//! result is the same for any number of threads.
//!
//! Sample `(r, c)` of an `h × w` raster is flat index `r·w + c`, a `u32` (rasters of up to
//! 2^32 − 1 samples). A forest is a parent array: `parent[i] == i` for roots (and nodata).

pub mod extract;
pub mod extrema;
pub mod flow;
pub mod grid;
pub mod lines;
pub mod seeds;
pub mod skeleton;
pub mod surface;

pub use grid::Grid;
