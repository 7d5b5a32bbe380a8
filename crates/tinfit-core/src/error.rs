//! The one error type of the core. Messages are one line and say what was expected.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// Fewer than three distinct points (and no rectangle to complete them).
    TooFewPoints { distinct: usize },
    /// Every point lies on one line (and no rectangle to complete them).
    AllCollinear { distinct: usize },
    /// A coordinate is NaN or infinite.
    NonFinite { index: usize },
    /// A rectangle with no area, or with non-finite bounds.
    BadRectangle { x0: f64, y0: f64, x1: f64, y1: f64 },
    /// A point lies outside the rectangle it was to be triangulated in.
    OutsideRectangle { index: usize, x: f64, y: f64 },
    /// More points than 32-bit indices can address.
    TooManyPoints { n: usize },
    /// A raster that cannot be fitted (too small, inconsistent sizes, non-finite heights).
    Raster(String),
    /// An option out of its range (a tolerance ≤ 0, say).
    Parameter(String),
    /// A bounded loop ran out of its bound, or an invariant broke: a bug, reported, never a hang.
    Internal { function: &'static str, detail: String },
    /// The caller asked the fit to stop (`Progress::cancel`, set on Ctrl-C): no result.
    Cancelled,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::TooFewPoints { distinct } => {
                write!(f, "expected at least 3 distinct points, got {distinct}")
            }
            Error::AllCollinear { distinct } => {
                write!(f, "all {distinct} distinct points are collinear: there is no triangle to build")
            }
            Error::NonFinite { index } => write!(f, "point {index} has a NaN or infinite coordinate"),
            Error::BadRectangle { x0, y0, x1, y1 } => write!(f, "expected a rectangle (x0, y0, x1, y1) with x0 < x1 and y0 < y1, got ({x0}, {y0}, {x1}, {y1})"),
            Error::OutsideRectangle { index, x, y } => {
                write!(f, "point {index} at ({x}, {y}) lies outside the rectangle")
            }
            Error::TooManyPoints { n } => write!(f, "expected fewer than 2^31 points, got {n}"),
            Error::Raster(m) | Error::Parameter(m) => f.write_str(m),
            Error::Internal { function, detail } => {
                write!(f, "internal error in {function}: {detail} (please report this)")
            }
            Error::Cancelled => f.write_str("cancelled"),
        }
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;
