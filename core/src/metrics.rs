//! Metrics shared by every model: how close a reproduction is to a
//! reference (usually the mean demonstration) and how smooth it is.

use serde::{Deserialize, Serialize};

use crate::dtw::{dtw_strokes, DtwParams};
use crate::error::{ensure_finite, Error, Result};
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
        Err(Error::numerical(crate::error::NumericalFailure::Overflow(
            "the metrics",
        )))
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

/// The LASA literature's measures of a dynamical system on its
/// demonstrations, as ds-opt (Figueroa & Billard 2018) computes them:
/// on every demonstration sample, the velocity error `‖f(x) − ẋ‖/√D`
/// (the RMS over the dimensions) averaged over the samples, and the mean
/// cosine dissimilarity `|1 − cos∠(ẋ, f(x))|`; for a rollout from each demo
/// (from its sample `start_index`, see [`DsProtocol`]), the DTW distance to
/// that demo (sum of Euclidean distances along the unconstrained warping
/// path, the rollout at its own length), the swept error area between the
/// two (both resampled by arc length to the demo's count), and the distance
/// of the rollout's end from the attractor. The rollout terms are means
/// over the demos.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DsMetrics {
    pub velocity_rmse: f64,
    pub cosine_dissimilarity: f64,
    pub dtwd: f64,
    pub sea: f64,
    pub final_distance: f64,
}

/// How the reproductions behind DTWD, SEA and the final distance are run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DsProtocol {
    /// The rollout starts at this sample of each demo.
    pub start_index: usize,
    /// Output step; `None`: the demo's mean sample step.
    pub dt: Option<f64>,
    /// Stop once the field's speed falls to this; `None`: once within
    /// 0.1 % of the demos' extent of the attractor.
    pub stop_speed: Option<f64>,
    pub max_steps: Option<usize>,
}

impl Default for DsProtocol {
    /// From each demo's first sample at its own step, until within 0.1 % of
    /// the extent of the attractor (at most 20 × the demo's length).
    fn default() -> Self {
        Self {
            start_index: 0,
            dt: None,
            stop_speed: None,
            max_steps: None,
        }
    }
}

impl DsProtocol {
    /// ds-opt's LASA evaluation: demos sub-sampled by 2 (the caller's part),
    /// the rollout from the 20th sample, step 0.01 s, until the speed is
    /// below 0.1 mm/s or 3000 steps (ds-opt integrates by explicit Euler;
    /// we integrate the same field by RK4 at that step).
    pub fn ds_opt() -> Self {
        Self {
            start_index: 19,
            dt: Some(0.01),
            stop_speed: Some(0.1),
            max_steps: Some(3000),
        }
    }
}

/// The swept error area between a reproduction and a demo (2-D; 0 in
/// other dimensions): both resampled by arc length to the demo's count,
/// the areas of the quadrilaterals between corresponding segments summed.
pub fn swept_error_area(reproduction: &Stroke, demo: &Stroke) -> Result<f64> {
    if demo.dim() != 2 || reproduction.dim() != 2 {
        return Ok(0.0);
    }
    let n = demo.len().max(2);
    let a = reproduction.resample_arc_length(n)?;
    let b = demo.resample_arc_length(n)?;
    let mut area = 0.0;
    for i in 0..n - 1 {
        let quad = [a.point(i), a.point(i + 1), b.point(i + 1), b.point(i)];
        let mut twice = 0.0;
        for j in 0..4 {
            let (p, q) = (quad[j], quad[(j + 1) % 4]);
            twice += p[0] * q[1] - q[0] * p[1];
        }
        area += twice.abs() / 2.0;
    }
    Ok(area)
}

pub fn evaluate_ds(ds: &dyn crate::ds::DynamicalSystem, demos: &[Stroke]) -> Result<DsMetrics> {
    evaluate_ds_with(ds, demos, &DsProtocol::default())
}

pub fn evaluate_ds_with(
    ds: &dyn crate::ds::DynamicalSystem,
    demos: &[Stroke],
    protocol: &DsProtocol,
) -> Result<DsMetrics> {
    let first = demos.first().ok_or(Error::NoDemonstrations)?;
    let dim = first.dim();
    let (mut velocity_error, mut cos, mut count) = (0.0, 0.0, 0usize);
    let mut lo = vec![f64::INFINITY; dim];
    let mut hi = vec![f64::NEG_INFINITY; dim];
    for d in demos {
        if d.dim() != dim {
            return Err(Error::DimensionMismatch {
                expected: dim,
                got: d.dim(),
            });
        }
        let v = d.velocity()?;
        for (i, p) in d.points().enumerate() {
            let f = ds.velocity(p);
            let vi = &v[i * dim..(i + 1) * dim];
            let (mut e, mut dot, mut nf, mut nv) = (0.0, 0.0, 0.0, 0.0);
            for k in 0..dim {
                e += (f[k] - vi[k]).powi(2);
                dot += f[k] * vi[k];
                nf += f[k] * f[k];
                nv += vi[k] * vi[k];
            }
            velocity_error += (e / dim as f64).sqrt();
            if nf > 0.0 && nv > 0.0 {
                cos += (1.0 - dot / (nf.sqrt() * nv.sqrt())).abs();
            }
            count += 1;
        }
        for (k, (a, b)) in d.bounds().into_iter().enumerate() {
            lo[k] = lo[k].min(a);
            hi[k] = hi[k].max(b);
        }
    }
    let extent = (0..dim).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let (mut dtwd, mut sea, mut final_distance) = (0.0, 0.0, 0.0);
    for d in demos {
        let start = protocol.start_index.min(d.len() - 1);
        let rollout = crate::ds::Rollout {
            dt: protocol
                .dt
                .unwrap_or(d.duration() / (d.len() - 1).max(1) as f64),
            max_steps: protocol
                .max_steps
                .unwrap_or(20 * d.len())
                .min(crate::ds::MAX_ROLLOUT_STEPS),
            stop_distance: if protocol.stop_speed.is_some() {
                0.0
            } else {
                1e-3 * extent
            },
            stop_speed: protocol.stop_speed.unwrap_or(0.0),
        }
        .run(ds, d.point(start), |_, _| {})?;
        dtwd +=
            crate::dtw::dtw(rollout.positions(), d.positions(), dim, &DtwParams::new())?.distance;
        sea += swept_error_area(&rollout, d)?;
        let end = rollout.point(rollout.len() - 1);
        final_distance += end
            .iter()
            .zip(ds.attractor())
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
    }
    let n = demos.len() as f64;
    let out = DsMetrics {
        velocity_rmse: velocity_error / count.max(1) as f64,
        cosine_dissimilarity: cos / count.max(1) as f64,
        dtwd: dtwd / n,
        sea: sea / n,
        final_distance: final_distance / n,
    };
    ensure_finite(
        "DS metrics",
        &[
            out.velocity_rmse,
            out.cosine_dissimilarity,
            out.dtwd,
            out.sea,
            out.final_distance,
        ],
        1,
    )?;
    Ok(out)
}
