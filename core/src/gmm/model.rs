//! The mixture: components, the fitted model, BIC selection and the
//! per-component factors the E-step uses.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};

use super::*;

/// One Gaussian of the mixture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Component {
    /// Mixing weight πₖ (weights sum to 1).
    pub weight: f64,
    /// Mean μₖ, shape `(dim,)`.
    pub mean: DVector<f64>,
    /// Covariance Σₖ, shape `(dim, dim)`, symmetric positive definite.
    pub covariance: DMatrix<f64>,
}

/// A fitted Gaussian mixture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GmmData")]
pub struct Gmm {
    dim: usize,
    pub(super) components: Vec<Component>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GmmData {
    dim: usize,
    components: Vec<Component>,
}

impl TryFrom<GmmData> for Gmm {
    type Error = Error;
    fn try_from(data: GmmData) -> Result<Self> {
        let gmm = Self::new(data.components)?;
        if gmm.dim != data.dim {
            return Err(Error::DimensionMismatch {
                expected: data.dim,
                got: gmm.dim,
            });
        }
        Ok(gmm)
    }
}

impl Gmm {
    /// A mixture from components; checks shapes, finiteness, weights and that
    /// every covariance is symmetric positive definite.
    pub fn new(components: Vec<Component>) -> Result<Self> {
        let first = components
            .first()
            .ok_or_else(|| Error::invalid("components", "a mixture needs at least one"))?;
        let dim = first.mean.len();
        if dim == 0 {
            return Err(Error::ZeroDimension);
        }
        let mut total = 0.0;
        for (k, c) in components.iter().enumerate() {
            if c.mean.len() != dim || c.covariance.shape() != (dim, dim) {
                return Err(Error::DimensionMismatch {
                    expected: dim,
                    got: c.mean.len(),
                });
            }
            ensure_finite("GMM mean", c.mean.as_slice(), dim)?;
            ensure_finite("GMM covariance", c.covariance.as_slice(), dim)?;
            if !(c.weight.is_finite() && c.weight >= 0.0) {
                return Err(Error::invalid(
                    "weight",
                    format!("component {k}: {}", c.weight),
                ));
            }
            let asymmetry = (&c.covariance - c.covariance.transpose()).amax();
            if asymmetry > 1e-9 * c.covariance.amax().max(1.0)
                || c.covariance.clone().cholesky().is_none()
            {
                return Err(Error::invalid(
                    "covariance",
                    format!("component {k} is not symmetric positive definite"),
                ));
            }
            total += c.weight;
        }
        if (total - 1.0).abs() > 1e-6 {
            return Err(Error::invalid(
                "weight",
                format!("weights sum to {total}, not 1"),
            ));
        }
        Ok(Self { dim, components })
    }

    pub(super) fn unchecked(dim: usize, components: Vec<Component>) -> Self {
        Self { dim, components }
    }

    /// Dimension of the data the mixture lives in.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of components.
    pub fn k(&self) -> usize {
        self.components.len()
    }

    /// The components.
    pub fn components(&self) -> &[Component] {
        &self.components
    }

    /// The mixture's marginal on `dims` (each component's mean and
    /// covariance restricted to them; weights unchanged).
    pub fn marginal(&self, dims: &[usize]) -> Result<Self> {
        if dims.is_empty() || dims.iter().any(|&i| i >= self.dim) {
            return Err(Error::invalid(
                "dims",
                format!("must be a non-empty subset of 0…{}", self.dim - 1),
            ));
        }
        Self::new(
            self.components
                .iter()
                .map(|c| Component {
                    weight: c.weight,
                    mean: DVector::from_iterator(dims.len(), dims.iter().map(|&i| c.mean[i])),
                    covariance: DMatrix::from_fn(dims.len(), dims.len(), |a, b| {
                        c.covariance[(dims[a], dims[b])]
                    }),
                })
                .collect(),
        )
    }

    /// Number of free parameters: `(K−1) + K·D + K·D(D+1)/2`.
    pub fn parameter_count(&self) -> usize {
        let (k, d) = (self.k(), self.dim);
        (k - 1) + k * d + k * d * (d + 1) / 2
    }

    /// Mean log-likelihood per sample of `(N × dim)` data.
    pub fn mean_log_likelihood(&self, data: &[f64]) -> Result<f64> {
        let n = check_data(data, self.dim, 1)?;
        let mut em = Em::new(data, self.dim);
        let mut resp = vec![0.0; n * self.k()];
        let precomputed = Precomputed::new(&self.components, 0.0)?;
        Ok(em.log_likelihood(&precomputed, &mut resp))
    }

    /// Bayesian information criterion `−2·ln L + p·ln N` (lower is better).
    pub fn bic(&self, data: &[f64]) -> Result<f64> {
        let n = (data.len() / self.dim) as f64;
        let ll = self.mean_log_likelihood(data)?;
        Ok(-2.0 * ll * n + self.parameter_count() as f64 * n.ln())
    }
}

/// The outcome of an EM fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GmmFit {
    /// The fitted mixture.
    pub model: Gmm,
    /// EM iterations run.
    pub iterations: usize,
    /// Mean log-likelihood per sample of the final model (scikit-learn's
    /// `score(X)`).
    pub log_likelihood: f64,
    /// Whether the tolerance was reached before `max_iterations`.
    pub converged: bool,
    /// Mean log-likelihood per sample at each iteration's E-step.
    pub history: Vec<f64>,
    /// How many times an empty component was re-seeded.
    pub reseeded: usize,
    /// The model before the first and after every iteration, if recorded.
    pub snapshots: Vec<Gmm>,
}

/// Scores of a BIC sweep over K.
#[derive(Clone, Debug, PartialEq)]
pub struct BicSelection {
    /// The K with the lowest BIC.
    pub best_k: usize,
    /// The lowest BIC was at the largest K tried: more components might
    /// score better still (dense data often keep lowering BIC), so the cap,
    /// not the criterion, chose K.
    pub at_upper_bound: bool,
    /// `(K, BIC)` for every K tried.
    pub scores: Vec<(usize, f64)>,
    /// The fit at `best_k`.
    pub fit: GmmFit,
}

/// Fits every K from 1 to `params.k` (the largest K to try; K larger than
/// the data are skipped) with `params`' other settings, and keeps the one
/// with the lowest BIC.
pub fn select_k_by_bic(params: &GmmParams, data: &[f64], dim: usize) -> Result<BicSelection> {
    params.check()?;
    if dim == 0 {
        return Err(Error::ZeroDimension);
    }
    let n = data.len() / dim;
    let ks = 1..=params.k;
    let largest_tried = params.k.min(n);
    let mut best: Option<(f64, GmmFit)> = None;
    let mut scores = Vec::new();
    for k in ks.filter(|&k| k >= 1 && k <= n) {
        // EM's work grows with K: K's share of the whole is k / Σk.
        let total = (largest_tried * (largest_tried + 1) / 2) as f64;
        let done = ((k - 1) * k / 2) as f64;
        let fit = crate::progress::stage(done / total, (done + k as f64) / total, || {
            GmmParams {
                k,
                ..params.clone()
            }
            .fit(data, dim)
        })?;
        let bic = fit.model.bic(data)?;
        scores.push((k, bic));
        if best.as_ref().is_none_or(|(b, _)| bic < *b) {
            best = Some((bic, fit));
        }
    }
    let (_, fit) =
        best.ok_or_else(|| Error::invalid("ks", format!("no K in the range fits {n} samples")))?;
    Ok(BicSelection {
        best_k: fit.model.k(),
        at_upper_bound: fit.model.k() == largest_tried && largest_tried > 1,
        scores,
        fit,
    })
}

/// Per-component quantities the E-step needs: whitening matrices `Lₖ⁻¹`
/// (inverse lower Cholesky factors, flat row-major, so the per-point work is
/// multiply-adds without divisions) and `ln πₖ − ½(D ln 2π + ln |Σₖ|)`.
pub(crate) struct Precomputed {
    pub means: Vec<f64>,
    pub whitening: Vec<f64>,
    pub log_norm: Vec<f64>,
}

impl Precomputed {
    pub fn new(components: &[Component], regularization: f64) -> Result<Self> {
        let dim = components.first().map_or(0, |c| c.mean.len());
        let mut out = Self {
            means: Vec::with_capacity(components.len() * dim),
            whitening: Vec::with_capacity(components.len() * dim * dim),
            log_norm: Vec::with_capacity(components.len()),
        };
        for c in components {
            let l = robust_cholesky(&c.covariance, regularization)?;
            let log_det: f64 = 2.0 * (0..dim).map(|i| l[(i, i)].ln()).sum::<f64>();
            out.means.extend_from_slice(c.mean.as_slice());
            out.whitening.extend(whitening_matrix(&l)?);
            out.log_norm
                .push(c.weight.ln() - 0.5 * (dim as f64 * LN_2PI + log_det));
        }
        Ok(out)
    }
}

/// Lower Cholesky factor of a covariance; if it is numerically singular
/// (collinear or identical points, huge coordinates) escalating jitter
/// relative to its scale is added until it factors.
pub(crate) fn robust_cholesky(
    covariance: &DMatrix<f64>,
    regularization: f64,
) -> Result<DMatrix<f64>> {
    if let Some(c) = covariance.clone().cholesky() {
        return Ok(c.l());
    }
    let dim = covariance.nrows();
    let scale = (covariance.trace().abs() / dim.max(1) as f64).max(f64::MIN_POSITIVE);
    let mut jitter = (regularization.max(1e-12)).max(scale * 1e-12);
    for _ in 0..20 {
        let mut m = covariance.clone();
        for i in 0..dim {
            m[(i, i)] += jitter;
        }
        if let Some(c) = m.cholesky() {
            return Ok(c.l());
        }
        jitter *= 10.0;
    }
    Err(Error::numerical(crate::error::NumericalFailure::Singular(
        "a covariance matrix (after regularisation)",
    )))
}

/// `L⁻¹` of a lower Cholesky factor, flat row-major.
pub(crate) fn whitening_matrix(l: &DMatrix<f64>) -> Result<Vec<f64>> {
    let dim = l.nrows();
    let inverse = l
        .solve_lower_triangular(&DMatrix::identity(dim, dim))
        .ok_or_else(|| {
            Error::numerical(crate::error::NumericalFailure::Singular(
                "a Cholesky factor",
            ))
        })?;
    let mut out = Vec::with_capacity(dim * dim);
    for r in 0..dim {
        for c in 0..dim {
            out.push(inverse[(r, c)]);
        }
    }
    if out.iter().any(|v| !v.is_finite()) {
        return Err(Error::numerical(crate::error::NumericalFailure::Singular(
            "a too ill-conditioned covariance matrix",
        )));
    }
    Ok(out)
}

/// Squared Mahalanobis distance `‖L⁻¹(x − μ)‖²` given the whitening matrix
/// `L⁻¹` (lower-triangular, row-major); `diff` (length ≥ dim) is scratch.
#[inline(always)]
pub(crate) fn mahalanobis_sq(
    dim: usize,
    x: &[f64],
    mean: &[f64],
    whitening: &[f64],
    diff: &mut [f64],
) -> f64 {
    let (x, mean, diff) = (&x[..dim], &mean[..dim], &mut diff[..dim]);
    for r in 0..dim {
        diff[r] = x[r] - mean[r];
    }
    let mut total = 0.0;
    for r in 0..dim {
        let row = &whitening[r * dim..r * dim + r + 1];
        let mut z = 0.0;
        for c in 0..=r {
            z += row[c] * diff[c];
        }
        total += z * z;
    }
    total
}
