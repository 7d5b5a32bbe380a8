//! tinfit-core: exact Delaunay triangulation (Lee & Schachter 1980) and terrain TIN fitting.
//!
//! Modules, arrows pointing one way (each uses only those to its left):
//!
//! ```text
//! predicates → mesh (and `Triangulation`, both engines' result) → insert (locate, split, legalize)
//!   → tribuild, divide_conquer → api
//!                  ↘ check (invariants)        ↘ constrain (segments kept as edges)
//! height → lanes (the scan's first look: scalar and AVX2 kernels) → raster (heightfield,
//!   triangle scan), queue, insert → remove (vertex removal, Delaunay refill)
//!   → optimize (fewer vertices after the greedy fit)
//! params (what a fit is asked and answers) → measure (the final figures)
//!   → greedy (the greedy loop on `insert`, then `optimize`) → blocks (blocks fitted apart on
//!   all cores, with `border`'s seams, stitched) → refine (the entry: checks, blocks or one loop)
//! landforms (Section 4.4's features and seeds: its own graph in `landforms/mod.rs`; uses error only)
//! ```
//!
//! No pyo3 here: the crate builds and tests without Python (`cargo test -p tinfit-core`).

pub mod api;
pub mod blocks;
pub mod border;
pub mod check;
pub mod constrain;
pub mod divide_conquer;
pub mod error;
pub mod exact;
pub mod greedy;
pub mod height;
pub mod insert;
pub mod landforms;
pub mod lanes;
pub mod measure;
pub mod mesh;
pub mod optimize;
pub mod params;
pub mod predicates;
pub mod queue;
pub mod raster;
pub mod refine;
pub mod remove;
pub mod sample;
pub mod tribuild;

pub use api::{delaunay, Method, Output};
pub use error::{Error, Result};
