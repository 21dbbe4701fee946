//! Keyframes (way points): the few points a movement passes through,
//! extracted from DTW-aligned demonstrations and interpolated in time.
//!
//! Extraction: Douglas–Peucker on the aligned mean (the fewest samples whose
//! polyline stays within `tolerance` × the demos' extent of the mean path),
//! then the mean's worst-fitting sample added until the timed spline is
//! within that tolerance of the mean at every sample time (so the
//! reproduction's RMSE to the mean is at most the tolerance); the aligned demos correspond sample by sample, so keyframe `j` of every
//! demo is its sample at the same index — the keyframes are clustered
//! across demos by the alignment, and each has a mean and a covariance (the
//! keyframe variance). Reproduction: a natural cubic spline per coordinate
//! through the mean keyframes at their times (C² continuous), covariances
//! interpolated linearly between keyframes. Keyframes can also be placed by
//! the user ([`Keyframes::new`]).

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};
use crate::movement::{Imitate, MovementModel, ReproduceConfig, Reproduction};
use crate::trajectory::Stroke;

/// Extraction parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeyframeParams {
    /// Douglas–Peucker tolerance as a share of the demos' extent.
    pub tolerance: f64,
    /// At most this many keyframes (the largest deviations kept first).
    pub max_keyframes: usize,
}

impl Default for KeyframeParams {
    /// 2 % of the extent, at most 30 keyframes.
    fn default() -> Self {
        Self {
            tolerance: 0.02,
            max_keyframes: 30,
        }
    }
}

/// The most keyframes a model may have.
pub const MAX_KEYFRAMES: usize = 1000;

/// Indices Douglas–Peucker keeps of `points` (flat, `dim` per point): the
/// first, the last, and recursively the farthest point from the chord
/// while it is farther than `epsilon`; at most `max` indices (largest
/// deviations first).
pub fn douglas_peucker(points: &[f64], dim: usize, epsilon: f64, max: usize) -> Result<Vec<usize>> {
    if dim == 0 {
        return Err(Error::ZeroDimension);
    }
    let n = points.len() / dim;
    if n < 2 {
        return Err(Error::TooFewSamples { needed: 2, got: n });
    }
    ensure_finite("keyframe points", points, dim)?;
    let point = |i: usize| &points[i * dim..(i + 1) * dim];
    let distance_to_chord = |i: usize, a: usize, b: usize| -> f64 {
        let (p, pa, pb) = (point(i), point(a), point(b));
        let (mut ab2, mut t) = (0.0, 0.0);
        for k in 0..dim {
            let ab = pb[k] - pa[k];
            ab2 += ab * ab;
            t += (p[k] - pa[k]) * ab;
        }
        let t = if ab2 > 0.0 {
            (t / ab2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (0..dim)
            .map(|k| {
                let q = pa[k] + t * (pb[k] - pa[k]);
                (p[k] - q).powi(2)
            })
            .sum::<f64>()
            .sqrt()
    };
    let mut kept = vec![0, n - 1];
    // Segments to split, the farthest deviation first.
    let mut pending = vec![(0usize, n - 1)];
    while kept.len() < max.max(2) {
        let mut best: Option<(f64, usize, usize, usize)> = None;
        for &(a, b) in &pending {
            for i in a + 1..b {
                let d = distance_to_chord(i, a, b);
                if best.is_none_or(|(bd, ..)| d > bd) {
                    best = Some((d, i, a, b));
                }
            }
        }
        let Some((d, i, a, b)) = best else { break };
        if d <= epsilon {
            break;
        }
        kept.push(i);
        pending.retain(|&(x, y)| (x, y) != (a, b));
        pending.push((a, i));
        pending.push((i, b));
    }
    kept.sort_unstable();
    Ok(kept)
}

/// A keyframe model: mean keyframes with their times and covariances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct Keyframes {
    pub dim: usize,
    /// Strictly increasing times, from 0 (seconds).
    pub times: Vec<f64>,
    /// Mean position of each keyframe.
    pub means: Vec<Vec<f64>>,
    /// Row-major `dim × dim` covariance of each keyframe across the demos.
    pub covariances: Vec<Vec<f64>>,
}

impl Keyframes {
    /// Keyframes placed by hand (zero variance), or from any source.
    pub fn new(
        times: Vec<f64>,
        means: Vec<Vec<f64>>,
        covariances: Option<Vec<Vec<f64>>>,
    ) -> Result<Self> {
        let dim = means.first().map_or(0, Vec::len);
        let covariances = covariances.unwrap_or_else(|| vec![vec![0.0; dim * dim]; means.len()]);
        let model = Self {
            dim,
            times,
            means,
            covariances,
        };
        model.validate()?;
        crate::finite::check_finite("the keyframes", &model)?;
        Ok(model)
    }

    /// At least two keyframes of one dimension, strictly increasing finite
    /// times, finite values, symmetric covariances.
    pub fn validate(&self) -> Result<()> {
        let n = self.times.len();
        if n < 2 {
            return Err(Error::TooFewSamples { needed: 2, got: n });
        }
        if n > MAX_KEYFRAMES {
            return Err(Error::invalid(
                "times",
                format!("at most {MAX_KEYFRAMES} keyframes"),
            ));
        }
        if self.dim == 0 {
            return Err(Error::ZeroDimension);
        }
        if self.means.len() != n
            || self.covariances.len() != n
            || self.means.iter().any(|m| m.len() != self.dim)
            || self
                .covariances
                .iter()
                .any(|c| c.len() != self.dim * self.dim)
        {
            return Err(Error::ShapeMismatch {
                what: "keyframes",
                len: self.means.len(),
                count: n,
                dim: self.dim,
            });
        }
        ensure_finite("keyframe times", &self.times, 1)?;
        if let Some(i) = self.times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(Error::BadTimes {
                rule: "increase strictly",
                index: i + 1,
            });
        }
        let values: Vec<f64> = self
            .means
            .iter()
            .chain(&self.covariances)
            .flatten()
            .copied()
            .collect();
        ensure_finite("keyframes", &values, self.dim)?;
        Ok(())
    }

    pub fn duration(&self) -> f64 {
        self.times[self.times.len() - 1] - self.times[0]
    }

    /// The keyframes with the first and last means replaced (a new start
    /// and goal).
    pub fn with_ends(&self, start: Option<&[f64]>, goal: Option<&[f64]>) -> Result<Self> {
        let mut out = self.clone();
        let last = out.means.len() - 1;
        for (i, p) in [(0, start), (last, goal)] {
            if let Some(p) = p {
                if p.len() != self.dim {
                    return Err(Error::DimensionMismatch {
                        expected: self.dim,
                        got: p.len(),
                    });
                }
                out.means[i] = p.to_vec();
            }
        }
        out.validate()?;
        Ok(out)
    }

    /// Position at time `t` (clamped to the keyframes' span): the natural
    /// cubic spline through the means.
    pub fn positions_at(&self, times: &[f64]) -> Vec<f64> {
        let splines: Vec<Spline> = (0..self.dim)
            .map(|k| {
                Spline::natural(
                    &self.times,
                    &self.means.iter().map(|m| m[k]).collect::<Vec<_>>(),
                )
            })
            .collect();
        times
            .iter()
            .flat_map(|&t| splines.iter().map(move |s| s.at(t)))
            .collect()
    }

    /// Covariance at `t`: linear between the keyframes'.
    pub fn covariance_at(&self, t: f64) -> Vec<f64> {
        let t = t.clamp(self.times[0], self.times[self.times.len() - 1]);
        let i = self
            .times
            .partition_point(|&x| x <= t)
            .clamp(1, self.times.len() - 1);
        let (t0, t1) = (self.times[i - 1], self.times[i]);
        let w = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        self.covariances[i - 1]
            .iter()
            .zip(&self.covariances[i])
            .map(|(a, b)| a + w * (b - a))
            .collect()
    }
}

validated_serde!(Keyframes);

/// A natural cubic spline through `(t_i, y_i)`.
struct Spline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl Spline {
    fn natural(t: &[f64], y: &[f64]) -> Self {
        let n = t.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // Tridiagonal system for the interior second derivatives
            // (Thomas algorithm).
            let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            let size = n - 2;
            let (mut diag, mut upper, mut rhs) =
                (vec![0.0; size], vec![0.0; size], vec![0.0; size]);
            for i in 0..size {
                diag[i] = 2.0 * (h[i] + h[i + 1]);
                upper[i] = h[i + 1];
                rhs[i] = 6.0 * ((y[i + 2] - y[i + 1]) / h[i + 1] - (y[i + 1] - y[i]) / h[i]);
            }
            for i in 1..size {
                let w = h[i] / diag[i - 1];
                diag[i] -= w * upper[i - 1];
                rhs[i] -= w * rhs[i - 1];
            }
            let mut x = vec![0.0; size];
            x[size - 1] = rhs[size - 1] / diag[size - 1];
            for i in (0..size - 1).rev() {
                x[i] = (rhs[i] - upper[i] * x[i + 1]) / diag[i];
            }
            m[1..n - 1].copy_from_slice(&x);
        }
        Self {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    fn at(&self, t: f64) -> f64 {
        let n = self.t.len();
        let t = t.clamp(self.t[0], self.t[n - 1]);
        let i = self.t.partition_point(|&x| x <= t).clamp(1, n - 1);
        let (t0, t1) = (self.t[i - 1], self.t[i]);
        let h = t1 - t0;
        let (a, b) = ((t1 - t) / h, (t - t0) / h);
        a * self.y[i - 1]
            + b * self.y[i]
            + ((a * a * a - a) * self.m[i - 1] + (b * b * b - b) * self.m[i]) * h * h / 6.0
    }
}

impl KeyframeParams {
    pub fn check(&self) -> Result<()> {
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(Error::invalid("tolerance", "must be finite and ≥ 0"));
        }
        if !(2..=MAX_KEYFRAMES).contains(&self.max_keyframes) {
            return Err(Error::invalid(
                "max_keyframes",
                format!("needs 2…{MAX_KEYFRAMES}"),
            ));
        }
        Ok(())
    }

    /// Keyframes of DTW-aligned demos (same length and time base).
    pub fn extract(&self, aligned: &[Stroke]) -> Result<Keyframes> {
        self.check()?;
        let first = aligned.first().ok_or(Error::NoDemonstrations)?;
        let (dim, len) = (first.dim(), first.len());
        if let Some(d) = aligned.iter().find(|d| d.dim() != dim || d.len() != len) {
            return Err(Error::invalid(
                "demos",
                format!("aligned demos must share dimension and length ({dim}, {len}); one has ({}, {})", d.dim(), d.len()),
            ));
        }
        let mean = crate::metrics::mean_stroke(aligned)?;
        let extent = mean
            .bounds()
            .iter()
            .chain(
                aligned
                    .iter()
                    .flat_map(|d| d.bounds())
                    .collect::<Vec<_>>()
                    .iter(),
            )
            .map(|(a, b)| b - a)
            .fold(0.0, f64::max);
        let tolerance = self.tolerance * extent;
        let mut indices = douglas_peucker(mean.positions(), dim, tolerance, self.max_keyframes)?;
        // Douglas–Peucker bounds the polyline's distance from the path; the
        // spline is timed, and may swing wide between keyframes: add the
        // mean's worst-fitting sample until the spline is within the
        // tolerance of the mean at every sample time (or the cap is met).
        let t0 = mean.start_time();
        let sample_times: Vec<f64> = mean.times().iter().map(|t| t - t0).collect();
        while indices.len() < self.max_keyframes.min(len) {
            let knots = Keyframes {
                dim,
                times: indices.iter().map(|&i| sample_times[i]).collect(),
                means: indices.iter().map(|&i| mean.point(i).to_vec()).collect(),
                covariances: vec![vec![0.0; dim * dim]; indices.len()],
            };
            let curve = knots.positions_at(&sample_times);
            let worst = (0..len)
                .map(|j| {
                    let e: f64 = (0..dim)
                        .map(|k| (curve[j * dim + k] - mean.point(j)[k]).powi(2))
                        .sum();
                    (j, e.sqrt())
                })
                .max_by(|a, b| a.1.total_cmp(&b.1));
            match worst {
                Some((j, e)) if e > tolerance && !indices.contains(&j) => {
                    let at = indices.partition_point(|&i| i < j);
                    indices.insert(at, j);
                }
                _ => break,
            }
        }
        let n = aligned.len() as f64;
        let mut times = Vec::with_capacity(indices.len());
        let mut means = Vec::with_capacity(indices.len());
        let mut covariances = Vec::with_capacity(indices.len());
        for &i in &indices {
            times.push(mean.times()[i] - t0);
            let mu = mean.point(i).to_vec();
            let mut cov = vec![0.0; dim * dim];
            for d in aligned {
                let p = d.point(i);
                for a in 0..dim {
                    for b in 0..dim {
                        cov[a * dim + b] += (p[a] - mu[a]) * (p[b] - mu[b]) / n;
                    }
                }
            }
            means.push(mu);
            covariances.push(cov);
        }
        Keyframes::new(times, means, Some(covariances))
    }
}

impl Imitate for KeyframeParams {
    type Model = Keyframes;

    fn imitate(&self, demos: &[Stroke], _reference: usize) -> Result<Keyframes> {
        self.extract(demos)
    }
}

impl MovementModel for Keyframes {
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn dim(&self) -> usize {
        self.dim
    }

    fn start_goal(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        Some((
            self.means[0].clone(),
            self.means[self.means.len() - 1].clone(),
        ))
    }

    fn reproduce_fields(&self) -> crate::movement::ReproduceFields {
        crate::movement::ReproduceFields::ENDS
    }

    fn reproduce(&self, config: &ReproduceConfig) -> Result<Reproduction> {
        config.check()?;
        let model = self.with_ends(config.start.as_deref(), config.goal.as_deref())?;
        let duration = model.duration();
        let query: Vec<f64> = (0..config.samples)
            .map(|i| model.times[0] + duration * i as f64 / (config.samples - 1) as f64)
            .collect();
        let positions = model.positions_at(&query);
        let covariances = query.iter().flat_map(|&t| model.covariance_at(t)).collect();
        let times = query
            .iter()
            .map(|t| (t - model.times[0]) * config.duration_scale)
            .collect();
        Ok(Reproduction {
            trajectory: Stroke::new(self.dim, times, positions)?,
            movement_samples: config.samples,
            covariances: Some(covariances),
            random: Vec::new(),
        })
    }
}
