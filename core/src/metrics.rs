//! Metrics shared by every model: how close a reproduction is to a
//! reference (usually the mean demonstration) and how smooth it is.

use serde::{Deserialize, Serialize};

use crate::dtw::{dtw_strokes, DtwParams};
use crate::error::{Error, Result};
use crate::trajectory::Stroke;

/// One row of the comparison table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Root-mean-square distance after resampling both to the same number of
    /// samples uniformly in time.
    pub rmse: f64,
    /// DTW distance (sum of Euclidean costs, unconstrained).
    pub dtw: f64,
    /// Distance between the end points.
    pub final_error: f64,
    /// Mean squared jerk (third time derivative) of the reproduction.
    pub jerk: f64,
}

/// Compares `trajectory` with `reference` on `samples` samples each.
pub fn evaluate(trajectory: &Stroke, reference: &Stroke, samples: usize) -> Result<Metrics> {
    if trajectory.dim() != reference.dim() {
        return Err(Error::DimensionMismatch {
            expected: reference.dim(),
            got: trajectory.dim(),
        });
    }
    let a = trajectory.resample_time(samples)?;
    let b = reference.resample_time(samples)?;
    let metrics = Metrics {
        rmse: rmse(&a, &b)?,
        dtw: dtw_strokes(&a, &b, &DtwParams::new())?.distance,
        final_error: crate::trajectory::distance(a.point(a.len() - 1), b.point(b.len() - 1)),
        jerk: mean_squared_jerk(trajectory)?,
    };
    // Coordinates near 1e150 square past f64's range.
    let values = [metrics.rmse, metrics.dtw, metrics.final_error, metrics.jerk];
    if values.iter().all(|v| v.is_finite()) {
        Ok(metrics)
    } else {
        Err(Error::Numerical(
            "the metrics overflow: the coordinates are too large to compare".into(),
        ))
    }
}

/// Pointwise RMSE of two strokes of equal length.
pub fn rmse(a: &Stroke, b: &Stroke) -> Result<f64> {
    if a.len() != b.len() || a.dim() != b.dim() {
        return Err(Error::invalid(
            "strokes",
            "RMSE needs equal lengths and dimensions",
        ));
    }
    let sum: f64 = a
        .points()
        .zip(b.points())
        .map(|(p, q)| crate::trajectory::squared_distance(p, q))
        .sum();
    Ok((sum / a.len() as f64).sqrt())
}

/// Mean of ‖d³x/dt³‖² by repeated finite differences, over the samples at
/// least three away from either end (where one-sided differences would
/// dominate).
pub fn mean_squared_jerk(s: &Stroke) -> Result<f64> {
    if s.len() < 7 {
        return Err(Error::TooFewSamples {
            needed: 7,
            got: s.len(),
        });
    }
    let acc = s.acceleration()?;
    let d = s.dim();
    let acc_stroke = Stroke::new(d, s.times().to_vec(), acc)?;
    let jerk = acc_stroke.velocity()?;
    let inner = &jerk[3 * d..(s.len() - 3) * d];
    let total: f64 = inner
        .chunks_exact(d)
        .map(|j| j.iter().map(|v| v * v).sum::<f64>())
        .sum();
    Ok(total / (s.len() - 6) as f64)
}

/// The pointwise mean of strokes of equal length (e.g. DTW-aligned demos).
pub fn mean_stroke(strokes: &[Stroke]) -> Result<Stroke> {
    let first = strokes.first().ok_or(Error::NoDemonstrations)?;
    if strokes
        .iter()
        .any(|s| s.len() != first.len() || s.dim() != first.dim())
    {
        return Err(Error::invalid(
            "strokes",
            "the mean needs equal lengths and dimensions",
        ));
    }
    let mut positions = vec![0.0; first.positions().len()];
    for s in strokes {
        for (m, v) in positions.iter_mut().zip(s.positions()) {
            *m += v / strokes.len() as f64;
        }
    }
    Stroke::new(first.dim(), first.times().to_vec(), positions)
}
