//! Gaussian mixture models fitted by expectation–maximisation: full
//! covariances, k-means++ initialisation from a seeded RNG, covariance
//! regularisation, log-sum-exp numerics, re-seeding of empty components,
//! warm starts, per-iteration snapshots and BIC model selection.
//!
//! Data are flat row-major `(N × dim)` buffers (e.g. `(t, x, y)` rows from
//! [`crate::trajectory::time_position_rows`]). The E- and M-steps walk them
//! without allocating per sample; nalgebra is used per component (K small).
//!
//! ```
//! use lfd_core::gmm::GmmParams;
//! let data = [0.0, 0.1, 0.2, 10.0, 10.1, 10.2];
//! let fit = GmmParams::new(2).fit(&data, 1).unwrap(); // flat data, dimension 1
//! assert_eq!(fit.model.k(), 2);
//! let rows = lfd_core::trajectory::Rows::new(data.to_vec(), 1).unwrap();
//! let fit = GmmParams::new(2).fit_rows(&rows).unwrap(); // the rows know theirs
//! assert_eq!(fit.model.k(), 2);
//! ```

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};

pub(crate) const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Hyper-parameters of an EM fit; checked by [`GmmParams::check`] before any
/// work is done.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
pub struct GmmParams {
    /// Number of components K ≥ 1.
    pub k: usize,
    /// Convergence threshold on the change of the mean log-likelihood per
    /// sample between iterations (scikit-learn's `tol`).
    pub tolerance: f64,
    /// Upper bound on EM iterations.
    pub max_iterations: usize,
    /// Added to every covariance diagonal (scikit-learn's `reg_covar`).
    pub regularization: f64,
    /// Seed of the k-means++ RNG: same seed, same model, on every platform.
    pub seed: u64,
    /// Upper bound on Lloyd iterations of the k-means initialisation.
    pub kmeans_iterations: usize,
    /// Keep the model after every iteration (for stepping through EM).
    pub record_snapshots: bool,
}

impl Default for GmmParams {
    fn default() -> Self {
        Self::new(3)
    }
}

impl GmmParams {
    /// Defaults as scikit-learn's `GaussianMixture`: tolerance 1e-3, 100
    /// iterations, regularisation 1e-6, seed 0.
    pub fn new(k: usize) -> Self {
        Self {
            k,
            tolerance: 1e-3,
            max_iterations: 100,
            regularization: 1e-6,
            seed: 0,
            kmeans_iterations: 300,
            record_snapshots: false,
        }
    }

    pub fn tolerance(mut self, tolerance: f64) -> Self {
        self.tolerance = tolerance;
        self
    }

    pub fn max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    pub fn regularization(mut self, regularization: f64) -> Self {
        self.regularization = regularization;
        self
    }

    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    pub fn record_snapshots(mut self, record: bool) -> Self {
        self.record_snapshots = record;
        self
    }

    fn validate(&self) -> Result<()> {
        self.check()
    }

    /// Rejects parameters no fit could use.
    pub fn check(&self) -> Result<()> {
        if self.k == 0 {
            return Err(Error::invalid("k", "must be ≥ 1"));
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(Error::invalid(
                "tolerance",
                format!("must be finite and ≥ 0, got {}", self.tolerance),
            ));
        }
        if self.max_iterations == 0 {
            return Err(Error::invalid("max_iterations", "must be ≥ 1"));
        }
        if !(self.regularization.is_finite() && self.regularization >= 0.0) {
            return Err(Error::invalid(
                "regularization",
                format!("must be finite and ≥ 0, got {}", self.regularization),
            ));
        }
        Ok(())
    }

    /// Fits a GMM to a data set (e.g. [`crate::trajectory::time_position_rows`])
    /// from a k-means++ / k-means start.
    pub fn fit_rows(&self, rows: &crate::trajectory::Rows) -> Result<GmmFit> {
        self.fit(rows, rows.dim())
    }

    /// [`Self::fit_warm`] on a data set.
    pub fn fit_warm_rows(&self, rows: &crate::trajectory::Rows, initial: &Gmm) -> Result<GmmFit> {
        self.fit_warm(rows, rows.dim(), initial)
    }

    /// Fits a GMM to flat `(N × dim)` data from a k-means++ / k-means start.
    pub fn fit(&self, data: &[f64], dim: usize) -> Result<GmmFit> {
        self.check()?;
        let n = check_data(data, dim, self.k)?;
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(self.seed);
        let labels = kmeans(data, dim, self.k, self.kmeans_iterations, &mut rng);
        let mut resp = vec![0.0; n * self.k];
        for (i, &label) in labels.iter().enumerate() {
            resp[i * self.k + label] = 1.0;
        }
        let em = Em::new(data, dim, self.k);
        let initial = em.m_step(&resp, self.regularization);
        self.run(em, initial, resp)
    }

    /// Fits starting from `initial` instead of k-means (the live refit: the
    /// previous model is usually a few EM steps from the new optimum). Falls
    /// back to [`Self::fit`] when `initial` has another K or dimension.
    pub fn fit_warm(&self, data: &[f64], dim: usize, initial: &Gmm) -> Result<GmmFit> {
        if initial.k() != self.k || initial.dim() != dim {
            return self.fit(data, dim);
        }
        self.check()?;
        let n = check_data(data, dim, self.k)?;
        let em = Em::new(data, dim, self.k);
        self.run(em, initial.components.clone(), vec![0.0; n * self.k])
    }

    fn run(&self, mut em: Em<'_>, initial: Vec<Component>, mut resp: Vec<f64>) -> Result<GmmFit> {
        let mut components = initial;
        let mut snapshots = Vec::new();
        if self.record_snapshots {
            snapshots.push(Gmm::unchecked(em.dim, components.clone()));
        }
        let mut history = Vec::new();
        let mut converged = false;
        let mut reseeded = 0;
        let mut previous = f64::NEG_INFINITY;
        for _ in 0..self.max_iterations {
            let precomputed = Precomputed::new(&components, self.regularization)?;
            let ll = em.e_step(&precomputed, &mut resp);
            let mut next = em.m_step(&resp, self.regularization);
            reseeded += em.reseed_empty(&mut next, self.regularization);
            components = next;
            history.push(ll);
            if self.record_snapshots {
                snapshots.push(Gmm::unchecked(em.dim, components.clone()));
            }
            if (ll - previous).abs() < self.tolerance {
                converged = true;
                break;
            }
            previous = ll;
        }
        let precomputed = Precomputed::new(&components, self.regularization)?;
        let log_likelihood = em.e_step(&precomputed, &mut resp);
        if !log_likelihood.is_finite() {
            return Err(Error::Numerical(
                "the log-likelihood is not finite; the data may be too large in magnitude".into(),
            ));
        }
        Ok(GmmFit {
            iterations: history.len(),
            model: Gmm::unchecked(em.dim, components),
            log_likelihood,
            converged,
            history,
            reseeded,
            snapshots,
        })
    }
}

fn check_data(data: &[f64], dim: usize, k: usize) -> Result<usize> {
    if dim == 0 {
        return Err(Error::ZeroDimension);
    }
    if data.len() % dim != 0 {
        return Err(Error::ShapeMismatch {
            what: "GMM data",
            len: data.len(),
            count: data.len() / dim,
            dim,
        });
    }
    let n = data.len() / dim;
    if n == 0 {
        return Err(Error::TooFewSamples { needed: 1, got: 0 });
    }
    if k > n {
        return Err(Error::TooManyComponents { k, n });
    }
    ensure_finite("GMM data", data, dim)?;
    Ok(n)
}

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
    components: Vec<Component>,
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

    fn unchecked(dim: usize, components: Vec<Component>) -> Self {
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
        let mut em = Em::new(data, self.dim, self.k());
        let mut resp = vec![0.0; n * self.k()];
        let precomputed = Precomputed::new(&self.components, 0.0)?;
        Ok(em.e_step(&precomputed, &mut resp))
    }

    /// Bayesian information criterion `−2·ln L + p·ln N` (lower is better).
    pub fn bic(&self, data: &[f64]) -> Result<f64> {
        let n = (data.len() / self.dim) as f64;
        let ll = self.mean_log_likelihood(data)?;
        Ok(-2.0 * ll * n + self.parameter_count() as f64 * n.ln())
    }
}

/// The outcome of an EM fit.
#[derive(Clone, Debug, PartialEq)]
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
        let fit = GmmParams {
            k,
            ..params.clone()
        }
        .fit(data, dim)?;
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
    Err(Error::Numerical(
        "a covariance matrix stays singular after regularisation".into(),
    ))
}

/// Dimensions up to this use a stack buffer in the E-step.
const MAX_STACK_DIM: usize = 8;

/// [`mahalanobis_sq`] with the difference vector on the stack (`dim ≤ 8`).
#[inline(always)]
fn mahalanobis_sq_small(dim: usize, x: &[f64], mean: &[f64], whitening: &[f64]) -> f64 {
    let mut diff = [0.0; MAX_STACK_DIM];
    let (x, mean, whitening) = (&x[..dim], &mean[..dim], &whitening[..dim * dim]);
    for r in 0..dim {
        diff[r] = x[r] - mean[r];
    }
    let mut total = 0.0;
    for r in 0..dim {
        let mut z = 0.0;
        for c in 0..=r {
            z += whitening[r * dim + c] * diff[c];
        }
        total += z * z;
    }
    total
}

/// `L⁻¹` of a lower Cholesky factor, flat row-major.
pub(crate) fn whitening_matrix(l: &DMatrix<f64>) -> Result<Vec<f64>> {
    let dim = l.nrows();
    let inverse = l
        .solve_lower_triangular(&DMatrix::identity(dim, dim))
        .ok_or_else(|| Error::Numerical("a Cholesky factor is singular".into()))?;
    let mut out = Vec::with_capacity(dim * dim);
    for r in 0..dim {
        for c in 0..dim {
            out.push(inverse[(r, c)]);
        }
    }
    if out.iter().any(|v| !v.is_finite()) {
        return Err(Error::Numerical(
            "a covariance matrix is too ill-conditioned".into(),
        ));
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

/// The EM state for one data set: buffers allocated once per fit.
struct Em<'a> {
    data: &'a [f64],
    dim: usize,
    k: usize,
    n: usize,
    scratch: Vec<f64>,
    /// `ln πₖ N(xᵢ; μₖ, Σₖ)`, component-major `(K × N)`.
    log_prob: Vec<f64>,
    /// Per-point log-likelihood of the last E-step (used to re-seed).
    point_ll: Vec<f64>,
}

impl<'a> Em<'a> {
    fn new(data: &'a [f64], dim: usize, k: usize) -> Self {
        let n = data.len() / dim;
        Self {
            data,
            dim,
            k,
            n,
            scratch: vec![0.0; dim],
            log_prob: vec![0.0; k * n],
            point_ll: vec![0.0; n],
        }
    }

    /// Responsibilities into `resp` (N × K); returns the mean log-likelihood.
    fn e_step(&mut self, pre: &Precomputed, resp: &mut [f64]) -> f64 {
        // Literal dimensions let the compiler unroll the inner loops.
        match self.dim {
            1 => self.e_step_dim(1, pre, resp),
            2 => self.e_step_dim(2, pre, resp),
            3 => self.e_step_dim(3, pre, resp),
            4 => self.e_step_dim(4, pre, resp),
            d => self.e_step_dim(d, pre, resp),
        }
    }

    #[inline(always)]
    fn e_step_dim(&mut self, d: usize, pre: &Precomputed, resp: &mut [f64]) -> f64 {
        let (k, n) = (self.k, self.n);
        // Component-major first: one component's mean and whitening matrix
        // stay in registers while all points stream past.
        for c in 0..k {
            let mean = &pre.means[c * d..(c + 1) * d];
            let whitening = &pre.whitening[c * d * d..(c + 1) * d * d];
            let log_norm = pre.log_norm[c];
            let out = &mut self.log_prob[c * n..(c + 1) * n];
            if d <= MAX_STACK_DIM {
                for (o, x) in out.iter_mut().zip(self.data.chunks_exact(d)) {
                    *o = log_norm - 0.5 * mahalanobis_sq_small(d, x, mean, whitening);
                }
            } else {
                for (o, x) in out.iter_mut().zip(self.data.chunks_exact(d)) {
                    *o = log_norm - 0.5 * mahalanobis_sq(d, x, mean, whitening, &mut self.scratch);
                }
            }
        }
        let mut total = 0.0;
        for (i, row) in resp.chunks_exact_mut(k).enumerate() {
            let mut max = f64::NEG_INFINITY;
            for c in 0..k {
                let lp = self.log_prob[c * n + i];
                if lp > max {
                    max = lp;
                }
            }
            // log-sum-exp: never all-zero responsibilities, even far from
            // every component.
            let mut sum = 0.0;
            for (c, r) in row.iter_mut().enumerate() {
                // Below e^-40 ≈ 4e-18 a responsibility cannot change a sum
                // that holds a 1: skip the exp (components are local in time,
                // so most are skipped).
                let shifted = self.log_prob[c * n + i] - max;
                *r = if shifted < -40.0 { 0.0 } else { shifted.exp() };
                sum += *r;
            }
            let inverse = 1.0 / sum;
            for r in row.iter_mut() {
                *r *= inverse;
            }
            let ll = max + sum.ln();
            self.point_ll[i] = ll;
            total += ll;
        }
        total / n as f64
    }

    /// New components from responsibilities (weights, means, covariances).
    fn m_step(&self, resp: &[f64], regularization: f64) -> Vec<Component> {
        match self.dim {
            1 => self.m_step_dim(1, resp, regularization),
            2 => self.m_step_dim(2, resp, regularization),
            3 => self.m_step_dim(3, resp, regularization),
            4 => self.m_step_dim(4, resp, regularization),
            d => self.m_step_dim(d, resp, regularization),
        }
    }

    #[inline(always)]
    fn m_step_dim(&self, d: usize, resp: &[f64], regularization: f64) -> Vec<Component> {
        let (k, n) = (self.k, self.n);
        let mut nk = vec![0.0; k];
        let mut means = vec![0.0; k * d];
        for (x, row) in self.data.chunks_exact(d).zip(resp.chunks_exact(k)) {
            for (c, &r) in row.iter().enumerate() {
                if r == 0.0 {
                    continue;
                }
                nk[c] += r;
                for (m, v) in means[c * d..(c + 1) * d].iter_mut().zip(x) {
                    *m += r * v;
                }
            }
        }
        // As scikit-learn: a tiny floor keeps empty components finite until
        // they are re-seeded.
        for (c, count) in nk.iter_mut().enumerate() {
            *count += 10.0 * f64::EPSILON;
            for m in &mut means[c * d..(c + 1) * d] {
                *m /= *count;
            }
        }
        // Two passes (means first) keep the covariance free of the
        // cancellation a one-pass Σx² − μ² suffers at large coordinates.
        let mut covs = vec![0.0; k * d * d];
        let mut diff = vec![0.0; d];
        for (x, row) in self.data.chunks_exact(d).zip(resp.chunks_exact(k)) {
            for (c, &r) in row.iter().enumerate() {
                if r == 0.0 {
                    continue;
                }
                let mean = &means[c * d..(c + 1) * d];
                for j in 0..d {
                    diff[j] = x[j] - mean[j];
                }
                let cov = &mut covs[c * d * d..(c + 1) * d * d];
                for a in 0..d {
                    let ra = r * diff[a];
                    for b in a..d {
                        cov[a * d + b] += ra * diff[b];
                    }
                }
            }
        }
        (0..k)
            .map(|c| {
                let cov = &covs[c * d * d..(c + 1) * d * d];
                let covariance = DMatrix::from_fn(d, d, |a, b| {
                    let (lo, hi) = (a.min(b), a.max(b));
                    cov[lo * d + hi] / nk[c] + if a == b { regularization } else { 0.0 }
                });
                Component {
                    weight: nk[c] / n as f64,
                    mean: DVector::from_column_slice(&means[c * d..(c + 1) * d]),
                    covariance,
                }
            })
            .collect()
    }

    /// Moves components that explain (almost) no point onto the worst-explained
    /// points, with the data's per-dimension variance / K as covariance.
    fn reseed_empty(&self, components: &mut [Component], regularization: f64) -> usize {
        let (d, n) = (self.dim, self.n);
        let empty: Vec<usize> = (0..components.len())
            .filter(|&c| components[c].weight * (n as f64) < 1e-8)
            .collect();
        if empty.is_empty() {
            return 0;
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| self.point_ll[a].total_cmp(&self.point_ll[b]));
        let mean: Vec<f64> = (0..d)
            .map(|j| (0..n).map(|i| self.data[i * d + j]).sum::<f64>() / n as f64)
            .collect();
        let variance: Vec<f64> = (0..d)
            .map(|j| {
                (0..n)
                    .map(|i| (self.data[i * d + j] - mean[j]).powi(2))
                    .sum::<f64>()
                    / n as f64
            })
            .collect();
        for (slot, &c) in empty.iter().enumerate() {
            let p = order[slot % n];
            components[c] = Component {
                weight: 1.0 / n as f64,
                mean: DVector::from_column_slice(&self.data[p * d..(p + 1) * d]),
                covariance: DMatrix::from_fn(d, d, |a, b| {
                    if a == b {
                        variance[a] / components.len() as f64 + regularization
                    } else {
                        0.0
                    }
                }),
            };
        }
        let total: f64 = components.iter().map(|c| c.weight).sum();
        for c in components.iter_mut() {
            c.weight /= total;
        }
        empty.len()
    }
}

/// k-means++ seeding (greedy, `2 + ln K` candidates per centre, as
/// scikit-learn) followed by Lloyd iterations; returns a label per point.
pub(crate) fn kmeans(
    data: &[f64],
    dim: usize,
    k: usize,
    max_iterations: usize,
    rng: &mut impl Rng,
) -> Vec<usize> {
    // A distance of fixed dimension unrolls; the generic one serves the rest.
    match dim {
        1 => kmeans_with(
            data,
            dim,
            k,
            max_iterations,
            rng,
            squared_distance_fixed::<1>,
        ),
        2 => kmeans_with(
            data,
            dim,
            k,
            max_iterations,
            rng,
            squared_distance_fixed::<2>,
        ),
        3 => kmeans_with(
            data,
            dim,
            k,
            max_iterations,
            rng,
            squared_distance_fixed::<3>,
        ),
        4 => kmeans_with(
            data,
            dim,
            k,
            max_iterations,
            rng,
            squared_distance_fixed::<4>,
        ),
        _ => kmeans_with(
            data,
            dim,
            k,
            max_iterations,
            rng,
            crate::trajectory::squared_distance,
        ),
    }
}

#[inline(always)]
fn squared_distance_fixed<const D: usize>(a: &[f64], b: &[f64]) -> f64 {
    let (a, b) = (&a[..D], &b[..D]);
    let mut s = 0.0;
    for j in 0..D {
        let d = a[j] - b[j];
        s += d * d;
    }
    s
}

fn kmeans_with(
    data: &[f64],
    dim: usize,
    k: usize,
    max_iterations: usize,
    rng: &mut impl Rng,
    sq: impl Fn(&[f64], &[f64]) -> f64 + Copy,
) -> Vec<usize> {
    let n = data.len() / dim;
    let point = |i: usize| &data[i * dim..(i + 1) * dim];
    let mut centers: Vec<f64> = Vec::with_capacity(k * dim);
    let first = rng.random_range(0..n);
    centers.extend_from_slice(point(first));
    let mut closest: Vec<f64> = (0..n).map(|i| sq(point(i), point(first))).collect();
    let trials = 2 + (k as f64).ln() as usize;
    for _ in 1..k {
        let potential: f64 = closest.iter().sum();
        let mut best: Option<(f64, usize)> = None;
        for _ in 0..trials {
            // Sample a point with probability ∝ its squared distance to the
            // nearest centre (uniformly when all points coincide).
            let candidate = if potential > 0.0 {
                let target = rng.random::<f64>() * potential;
                let mut acc = 0.0;
                closest
                    .iter()
                    .position(|&d| {
                        acc += d;
                        acc > target
                    })
                    .unwrap_or(n - 1)
            } else {
                rng.random_range(0..n)
            };
            let new_potential: f64 = (0..n)
                .map(|i| closest[i].min(sq(point(i), point(candidate))))
                .sum();
            if best.is_none_or(|(p, _)| new_potential < p) {
                best = Some((new_potential, candidate));
            }
        }
        let chosen = best.map_or(0, |(_, c)| c);
        centers.extend_from_slice(point(chosen));
        for (i, c) in closest.iter_mut().enumerate() {
            *c = c.min(sq(point(i), point(chosen)));
        }
    }

    // scikit-learn's stopping rule: total squared centre shift ≤ 1e-4 × the
    // mean per-dimension variance of the data.
    let shift_tolerance = 1e-4 * {
        let mean: Vec<f64> = (0..dim)
            .map(|j| (0..n).map(|i| data[i * dim + j]).sum::<f64>() / n as f64)
            .collect();
        (0..n).map(|i| sq(point(i), &mean)).sum::<f64>() / (n * dim) as f64
    };
    let mut labels = vec![0usize; n];
    let mut sums = vec![0.0; k * dim];
    let mut counts = vec![0usize; k];
    for iteration in 0..max_iterations.max(1) {
        let mut changed = false;
        for (label, x) in labels.iter_mut().zip(data.chunks_exact(dim)) {
            let mut best = (f64::INFINITY, 0);
            for (c, center) in centers.chunks_exact(dim).enumerate() {
                let d = sq(x, center);
                if d < best.0 {
                    best = (d, c);
                }
            }
            changed |= *label != best.1;
            *label = best.1;
        }
        if !changed && iteration > 0 {
            break;
        }
        sums.iter_mut().for_each(|s| *s = 0.0);
        counts.iter_mut().for_each(|c| *c = 0);
        for (&label, x) in labels.iter().zip(data.chunks_exact(dim)) {
            counts[label] += 1;
            for (s, v) in sums[label * dim..(label + 1) * dim].iter_mut().zip(x) {
                *s += v;
            }
        }
        let mut shift = 0.0;
        for c in 0..k {
            if counts[c] == 0 {
                // An empty cluster takes the point farthest from its centre.
                let far = (0..n)
                    .max_by(|&a, &b| {
                        let da = sq(point(a), &centers[labels[a] * dim..(labels[a] + 1) * dim]);
                        let db = sq(point(b), &centers[labels[b] * dim..(labels[b] + 1) * dim]);
                        da.total_cmp(&db)
                    })
                    .unwrap_or(0);
                centers[c * dim..(c + 1) * dim].copy_from_slice(point(far));
            } else {
                for j in 0..dim {
                    let new = sums[c * dim + j] / counts[c] as f64;
                    shift += (new - centers[c * dim + j]).powi(2);
                    centers[c * dim + j] = new;
                }
            }
        }
        if shift <= shift_tolerance {
            // Final assignment to the converged centres.
            for (i, label) in labels.iter_mut().enumerate() {
                *label = (0..k)
                    .min_by(|&a, &b| {
                        sq(point(i), &centers[a * dim..(a + 1) * dim])
                            .total_cmp(&sq(point(i), &centers[b * dim..(b + 1) * dim]))
                    })
                    .unwrap_or(0);
            }
            break;
        }
    }
    labels
}

validated_serde!(GmmParams);
