//! Section 4.4's terrain features on a grid: peaks, pits, ridge and valley lines, and the
//! seeds and segments of a feature-fitted TIN.
//!
//! The method is described in `tinfit/landforms/extract.py`; this is its engine, written to
//! give exactly the arrays of the numpy implementation it replaced (kept in
//! `tests/landforms_reference/` as the oracle the tests compare with): the same float
//! operations in the same order wherever a float is compared, the same tie rules everywhere.
//!
//! Modules, arrows pointing one way:
//!
//! ```text
//! grid (shape, flat indices, labelling, numpy's pairwise sum)
//!   → surface (noise estimate, Gaussian filter, quantisation, mean slope)
//!   → flow (steepest-ascent forest, roots, prominence and key saddles, breaching, accumulation)
//!   → extrema (peaks and pits)
//!   → skeleton (hole filling, thinning, tracing) → lines (ridge edges, pruning, Douglas–Peucker)
//!   → extract (both surfaces, f and −f, on two threads)
//! grid → seeds (Section 4.4: L ∪ E ∪ P and the segments between them)
//! ```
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
