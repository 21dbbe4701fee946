//! Characters from strokes (Li et al. 2018): a taught character's strokes
//! are matched across its demonstrations, each learned as one primitive
//! (DTW-aligned demos → DMP whose forcing term is GMR, a GMM/GMR on time,
//! an HMM on the tangent); new characters are composed from the primitives
//! on a layout's strokes (words → motion), and drawn strokes and characters
//! are recognised against the library and the layouts (motion → words).
//!
//! Coordinates: a [`Layout`] lives in a unit box, x right, y down (as the
//! canvas); hanzi-writer-data's 1024-unit, y-up medians are converted on
//! reading. A library's [`Placement`] maps the unit box onto the canvas
//! where the teacher wrote.

mod compose;
mod library;
mod synthetic;

pub use compose::*;
pub use library::*;
pub use synthetic::*;

use serde::{Deserialize, Serialize};

use crate::dtw::{dtw, DtwParams};
use crate::error::{Error, Result};
use crate::trajectory::Stroke;

/// Samples of a normalised stroke shape.
pub const SHAPE_SAMPLES: usize = 32;

/// A character's strokes in writing order, each a polyline in the unit box
/// (x right, y down).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    pub character: String,
    pub strokes: Vec<Vec<[f64; 2]>>,
}

impl Layout {
    /// From hanzi-writer-data's medians (1024 units, y up, drawn at
    /// `y' = 900 − y`).
    pub fn from_medians(character: &str, medians: &[Vec<[f64; 2]>]) -> Result<Self> {
        if medians.is_empty() {
            return Err(Error::invalid(
                "medians",
                format!("{character} has no strokes"),
            ));
        }
        let strokes = medians
            .iter()
            .map(|m| {
                if m.len() < 2 || m.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(Error::invalid(
                        "medians",
                        format!("{character}: a stroke needs two finite points"),
                    ));
                }
                Ok(m.iter()
                    .map(|[x, y]| [x / 1024.0, (900.0 - y) / 1024.0])
                    .collect())
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            character: character.to_owned(),
            strokes,
        })
    }

    /// Stroke `k` as a 2-D stroke at unit speed (times = arc length).
    pub fn stroke(&self, k: usize) -> Result<Stroke> {
        let points = self.strokes.get(k).ok_or_else(|| {
            Error::invalid("stroke", format!("{} has no stroke {k}", self.character))
        })?;
        polyline_stroke(points)
    }
}

/// A polyline as a stroke at unit speed (repeated points dropped).
fn polyline_stroke(points: &[[f64; 2]]) -> Result<Stroke> {
    let mut times = Vec::with_capacity(points.len());
    let mut positions = Vec::with_capacity(points.len() * 2);
    let mut t = 0.0;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            let q = points[i - 1];
            let step = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
            if step == 0.0 {
                continue;
            }
            t += step;
        }
        times.push(t);
        positions.extend_from_slice(p);
    }
    if times.len() < 2 {
        return Err(Error::TooFewSamples {
            needed: 2,
            got: times.len(),
        });
    }
    Stroke::new(2, times, positions)
}

/// The layouts of a file written by `assets/layouts/fetch.sh`:
/// `{"characters": {"木": [[[x, y], …], …], …}}`.
pub fn layouts_from_json(text: &str) -> Result<Vec<Layout>> {
    #[derive(Deserialize)]
    struct File {
        characters: std::collections::BTreeMap<String, Vec<Vec<[f64; 2]>>>,
    }
    let file: File =
        serde_json::from_str(text).map_err(|e| Error::Dataset(format!("layouts: {e}")))?;
    file.characters
        .iter()
        .map(|(c, medians)| Layout::from_medians(c, medians))
        .collect()
}

/// A stroke's shape without its place and size: resampled by arc length to
/// [`SHAPE_SAMPLES`] points, started at the origin, scaled so its longer
/// bounding-box side is 1 (orientation kept: 横 and 竖 differ).
pub fn shape(stroke: &Stroke) -> Result<Vec<f64>> {
    if stroke.dim() != 2 {
        return Err(Error::DimensionMismatch {
            expected: 2,
            got: stroke.dim(),
        });
    }
    if stroke.arc_length() <= 0.0 {
        return Err(Error::invalid(
            "stroke",
            "a stroke that does not move has no shape",
        ));
    }
    let r = stroke.resample_arc_length(SHAPE_SAMPLES)?;
    let bounds = r.bounds();
    let size = bounds
        .iter()
        .map(|(lo, hi)| hi - lo)
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let origin = r.point(0).to_vec();
    Ok(r.points()
        .flat_map(|p| [(p[0] - origin[0]) / size, (p[1] - origin[1]) / size])
        .collect())
}

/// How far the pen turns at the end of a stroke (radians): the angle
/// between the stroke's chord and its direction over the last 15 % of its
/// length. A hook or a fold (竖钩 in 小 and 丁, 横折 in 古) turns ≥ 90°;
/// no plain stroke of the shipped layouts turns more than 50°.
pub fn end_turn(stroke: &Stroke) -> Result<f64> {
    let r = stroke.resample_arc_length(SHAPE_SAMPLES)?;
    let n = r.len();
    let direction = |a: &[f64], b: &[f64]| (b[1] - a[1]).atan2(b[0] - a[0]);
    let chord = direction(r.point(0), r.point(n - 1));
    let tail = direction(r.point((0.85 * (n - 1) as f64) as usize), r.point(n - 1));
    let d = (tail - chord + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    Ok(d.abs())
}

/// The largest difference of [`end_turn`]s a match allows: between the
/// plain strokes' (≤ 50°) and the hooks' (≥ 90°).
pub const MAX_END_TURN_DIFFERENCE: f64 = std::f64::consts::PI / 3.0;

/// Mean distance between matched points of two point sequences along
/// their DTW path (the DTW sum divided by the path length: a distance in
/// the points' own units, independent of the sample count).
pub fn mean_dtw_distance(a: &[f64], b: &[f64]) -> Result<f64> {
    let result = dtw(a, b, 2, &DtwParams::new())?;
    Ok(result.distance / result.path.len().max(1) as f64)
}

/// [`mean_dtw_distance`] between two strokes' [`shape`]s.
pub fn shape_distance(a: &Stroke, b: &Stroke) -> Result<f64> {
    mean_dtw_distance(&shape(a)?, &shape(b)?)
}
