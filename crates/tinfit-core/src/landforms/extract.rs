//! Peaks, pits, ridges and valleys of a filtered surface: [`flow`], [`extrema`] and [`lines`]
//! on f and on −f, the two on their own threads (each side reads only the inputs: the same
//! result on any number of threads).

use super::extrema::{self, Extrema};
use super::flow;
use super::grid::Grid;
use super::lines::{self, Shape};
use crate::error::Result;

/// The surface the features are read from.
pub struct Surface<'a> {
    pub grid: Grid,
    /// The filtered surface (NaN or anything on nodata).
    pub f: &'a [f64],
    /// The original heights: peaks and pits are put back on them.
    pub z: &'a [f64],
    pub valid: &'a [bool],
}

/// What makes an extremum.
#[derive(Clone, Copy, Debug)]
pub struct ExtremaOptions {
    /// Minimum prominence of a peak (depth of a pit); also the breaching threshold of the lines.
    pub prominence: f64,
    /// Minimum distance between two peaks (two pits), in samples.
    pub separation: f64,
    /// How far (in samples) a summit may move to the highest original sample of its basin.
    pub snap: usize,
}

/// What makes a ridge (on −f: a valley).
pub struct LineOptions<'a> {
    /// Ridge-ness of f (height above its own wider mean); valleys use its negation.
    pub ridge: &'a [f64],
    /// Where a line may run.
    pub eligible: &'a [bool],
    /// Minimum ridge-ness at both ends of a ridge edge.
    pub threshold: f64,
    /// Samples that must climb through a ridge edge's lower end.
    pub min_accumulation: f64,
    pub shape: Shape,
}

/// The features of one side: extrema (heights of the original surface) and lines.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Side {
    pub extrema: Extrema,
    pub lines: Vec<Vec<[i64; 2]>>,
}

/// (peaks and ridges, pits and valleys) of the surface; no lines without `lines`.
pub fn extract(s: &Surface, o: &ExtremaOptions, lines: Option<&LineOptions>) -> Result<(Side, Side)> {
    let g = s.grid;
    g.check("f", s.f.len())?;
    g.check("z", s.z.len())?;
    g.check("valid", s.valid.len())?;
    if let Some(l) = lines {
        g.check("ridge", l.ridge.len())?;
        g.check("eligible", l.eligible.len())?;
    }
    let (up, down) = flow::trees(s.f, s.valid, g);
    let side = |sign: f64, mut parent: Vec<u32>| -> Result<Side> {
        let (peaks, basin) = flow::basins(&parent, s.valid)?;
        let summits = flow::summits(s.f, sign, s.valid, &peaks, &basin, g);
        let found = extrema::select(s.z, sign, s.valid, &basin, &summits, g, o.prominence, o.separation, o.snap);
        drop(basin);
        let mut out = Side { extrema: found, lines: Vec::new() };
        if let Some(l) = lines {
            flow::breach_in_place(&mut parent, &summits, o.prominence)?;
            // The ridge edges are picked as the accumulation finishes each sample.
            let mut child = Vec::new();
            {
                let edge = lines::RidgeEdge {
                    parent: &parent,
                    eligible: l.eligible,
                    ridge: l.ridge,
                    sign,
                    threshold: l.threshold,
                    min_accumulation: l.min_accumulation,
                };
                flow::accumulate(&parent, s.valid, |v, a| {
                    if edge.holds(v, a) {
                        child.push(v as u32);
                    }
                })?;
            }
            child.sort_unstable();
            out.lines = lines::polylines(&parent, &child, s.f, sign, l.eligible, g, l.shape);
        }
        Ok(out)
    };
    let (peaks, pits) = rayon::join(|| side(1.0, up), || side(-1.0, down));
    Ok((peaks?, pits?))
}
