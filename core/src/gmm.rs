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

#[cfg(not(feature = "portable-kernels"))]
use multiversion::multiversion;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, Error, Result};
use crate::fastmath;

use crate::fastmath::dot;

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
    /// How EM starts (files from before this option start by k-means).
    #[serde(default)]
    pub init: GmmInit,
}

/// The start of EM.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GmmInit {
    /// k-means++ seeding, then Lloyd's k-means (scikit-learn's default).
    #[default]
    KMeans,
    /// K equal slices of the first dimension (time, for trajectories), each
    /// slice's points one component's (pbdlib's `init_GMM_timeBased`).
    TimeSlices,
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
            init: GmmInit::KMeans,
        }
    }

    pub fn init(mut self, init: GmmInit) -> Self {
        self.init = init;
        self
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

    /// Fits a GMM to flat `(N × dim)` data from the start [`Self::init`]
    /// names.
    pub fn fit(&self, data: &[f64], dim: usize) -> Result<GmmFit> {
        self.check()?;
        let n = check_data(data, dim, self.k)?;
        let labels = match self.init {
            GmmInit::KMeans => {
                let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(self.seed);
                kmeans(data, dim, self.k, self.kmeans_iterations, &mut rng)
            }
            GmmInit::TimeSlices => time_slices(data, dim, self.k),
        };
        // Responsibilities are component-major (`K × N`).
        let mut resp = vec![0.0; n * self.k];
        for (i, &label) in labels.iter().enumerate() {
            resp[label * n + i] = 1.0;
        }
        let mut em = Em::new(data, dim);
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
        let em = Em::new(data, dim);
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
        let mut em = Em::new(data, self.dim);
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
///
/// The work is laid out for the vector units: the data also as columns
/// (`dim × N`), responsibilities component-major (`K × N`), so every inner
/// loop runs over contiguous points — elementwise, or a sum with four
/// independent accumulators ([`dot`]) — and the exps are `fastmath::exp`.
/// The kernels are compiled three times natively, for any x86-64 (SSE2:
/// 2 lanes), AVX2 + FMA (4 lanes) and AVX-512 (8 lanes), the CPU picking at
/// run time (`multiversion`); in the page they use `simd128` when it is
/// built in.
struct Em<'a> {
    data: &'a [f64],
    dim: usize,
    n: usize,
    /// The data by dimension: `columns[j·N + i]` is point `i`'s `j`-th.
    columns: Vec<f64>,
    scratch: Scratch,
}

/// Per-point and per-dimension buffers of the kernels.
struct Scratch {
    /// Per-point log-likelihood of the last E-step (used to re-seed).
    point_ll: Vec<f64>,
    /// Per point, the largest `ln πₖ N(xᵢ)` and the inverse sum of the
    /// shifted exps.
    point_max: Vec<f64>,
    point_sum: Vec<f64>,
    /// `dim × N`: a component's centred columns; `N`: one row.
    centred: Vec<f64>,
    row: Vec<f64>,
}

impl<'a> Em<'a> {
    fn new(data: &'a [f64], dim: usize) -> Self {
        let n = data.len() / dim;
        let mut columns = vec![0.0; dim * n];
        for (i, x) in data.chunks_exact(dim).enumerate() {
            for (j, v) in x.iter().enumerate() {
                columns[j * n + i] = *v;
            }
        }
        Self {
            data,
            dim,
            n,
            columns,
            scratch: Scratch {
                point_ll: vec![0.0; n],
                point_max: vec![0.0; n],
                point_sum: vec![0.0; n],
                centred: vec![0.0; dim * n],
                row: vec![0.0; n],
            },
        }
    }

    /// Per-point log-likelihood of the last E-step.
    fn point_ll(&self) -> &[f64] {
        &self.scratch.point_ll
    }

    /// Responsibilities into `resp` (component-major, `K × N`); returns the
    /// mean log-likelihood.
    fn e_step(&mut self, pre: &Precomputed, resp: &mut [f64]) -> f64 {
        e_step_kernel(
            self.dim,
            self.n,
            &self.columns,
            pre,
            resp,
            &mut self.scratch,
        )
    }

    /// New components from responsibilities (`K × N`).
    fn m_step(&mut self, resp: &[f64], regularization: f64) -> Vec<Component> {
        m_step_kernel(
            self.dim,
            self.n,
            &self.columns,
            resp,
            regularization,
            &mut self.scratch,
        )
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
        order.sort_by(|&a, &b| self.point_ll()[a].total_cmp(&self.point_ll()[b]));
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

/// [`log_densities_fixed`] for any dimension, in passes over the points.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn log_densities_any(
    d: usize,
    n: usize,
    columns: &[f64],
    mean: &[f64],
    whitening: &[f64],
    log_norm: f64,
    out: &mut [f64],
    s: &mut Scratch,
) {
    for j in 0..d {
        let column = &columns[j * n..(j + 1) * n];
        for (o, x) in s.centred[j * n..(j + 1) * n].iter_mut().zip(column) {
            *o = x - mean[j];
        }
    }
    out.fill(0.0);
    for r in 0..d {
        s.row.fill(0.0);
        for col in 0..=r {
            let w = whitening[r * d + col];
            for (z, x) in s.row.iter_mut().zip(&s.centred[col * n..(col + 1) * n]) {
                *z += w * x;
            }
        }
        for (o, z) in out.iter_mut().zip(&s.row) {
            *o += z * z;
        }
    }
    for o in out.iter_mut() {
        *o = log_norm - 0.5 * *o;
    }
}

/// `ln πₖ N(xᵢ)` of one component for every point in one pass: the mean and
/// the whitening matrix in registers, points in the vector lanes.
#[inline(always)]
fn log_densities_fixed<const D: usize>(
    columns: &[f64],
    n: usize,
    mean: &[f64],
    whitening: &[f64],
    log_norm: f64,
    out: &mut [f64],
) {
    // Re-sliced to exactly `n`: the bounds checks leave the loop.
    let cols: [&[f64]; D] = std::array::from_fn(|j| &columns[j * n..][..n]);
    let mu: [f64; D] = std::array::from_fn(|j| mean[j]);
    let w: [[f64; D]; D] = std::array::from_fn(|r| std::array::from_fn(|c| whitening[r * D + c]));
    let out = &mut out[..n];
    for i in 0..n {
        let mut diff = [0.0; D];
        for j in 0..D {
            diff[j] = cols[j][i] - mu[j];
        }
        let mut total = 0.0;
        for r in 0..D {
            let mut z = 0.0;
            for c in 0..=r {
                z += w[r][c] * diff[c];
            }
            total += z * z;
        }
        out[i] = log_norm - 0.5 * total;
    }
}

/// [`log_densities_fixed`] for `D = 3` (the studio's `(t, x, y)`) as one
/// zipped iteration, which the loop vectoriser takes, updating each point's
/// running maximum `max` in the same pass.
#[inline(always)]
fn log_densities_3(
    columns: &[f64],
    n: usize,
    mean: &[f64],
    whitening: &[f64],
    log_norm: f64,
    out: &mut [f64],
    max: &mut [f64],
) {
    let (c0, rest) = columns.split_at(n);
    let (c1, c2) = rest.split_at(n);
    let [m0, m1, m2] = [mean[0], mean[1], mean[2]];
    let (w00, w10, w11) = (whitening[0], whitening[3], whitening[4]);
    let (w20, w21, w22) = (whitening[6], whitening[7], whitening[8]);
    let points = out
        .iter_mut()
        .zip(&mut max[..n])
        .zip(c0)
        .zip(c1)
        .zip(&c2[..n]);
    for ((((o, m), x0), x1), x2) in points {
        let (d0, d1, d2) = (x0 - m0, x1 - m1, x2 - m2);
        let z0 = w00 * d0;
        let z1 = w10 * d0 + w11 * d1;
        let z2 = w20 * d0 + w21 * d1 + w22 * d2;
        let lp = log_norm - 0.5 * (z0 * z0 + z1 * z1 + z2 * z2);
        *o = lp;
        *m = if lp > *m { lp } else { *m };
    }
}

/// A component's weight sum, mean and (unnormalised) scatter from its
/// responsibilities `r` in two fused passes (means first), four points per
/// step in independent sums so the passes vectorise.
#[inline(always)]
fn moments_fixed<const D: usize>(
    columns: &[f64],
    n: usize,
    r: &[f64],
) -> (f64, [f64; D], [[f64; D]; D]) {
    let cols: [&[f64]; D] = std::array::from_fn(|j| &columns[j * n..][..n]);
    let r = &r[..n];
    let chunks = n / 4;
    let mut weight = [0.0; 4];
    let mut first = [[0.0; 4]; D];
    for chunk in 0..chunks {
        for l in 0..4 {
            let i = 4 * chunk + l;
            weight[l] += r[i];
            for j in 0..D {
                first[j][l] += r[i] * cols[j][i];
            }
        }
    }
    let mut count = (weight[0] + weight[1]) + (weight[2] + weight[3]);
    let mut sums: [f64; D] =
        std::array::from_fn(|j| (first[j][0] + first[j][1]) + (first[j][2] + first[j][3]));
    for i in 4 * chunks..n {
        count += r[i];
        for j in 0..D {
            sums[j] += r[i] * cols[j][i];
        }
    }
    // As scikit-learn: a tiny floor keeps empty components finite until
    // they are re-seeded.
    count += 10.0 * f64::EPSILON;
    let mean: [f64; D] = std::array::from_fn(|j| sums[j] / count);
    let mut second = [[[0.0; 4]; D]; D];
    for chunk in 0..chunks {
        for l in 0..4 {
            let i = 4 * chunk + l;
            let mut diff = [0.0; D];
            for j in 0..D {
                diff[j] = cols[j][i] - mean[j];
            }
            for a in 0..D {
                let ra = r[i] * diff[a];
                for b in a..D {
                    second[a][b][l] += ra * diff[b];
                }
            }
        }
    }
    let mut scatter = [[0.0; D]; D];
    for a in 0..D {
        for b in a..D {
            let lanes = second[a][b];
            scatter[a][b] = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
        }
    }
    for i in 4 * chunks..n {
        for a in 0..D {
            let ra = r[i] * (cols[a][i] - mean[a]);
            for b in a..D {
                scatter[a][b] += ra * (cols[b][i] - mean[b]);
            }
        }
    }
    (count, mean, scatter)
}

/// [`moments_fixed`] for `D = 3`: four points a step in named four-lane
/// sums (which stay in vector registers), over the runs of 16-point blocks
/// whose responsibilities are not all exactly 0 (the E-step zeroes its
/// negligible blocks whole; zero products change no sum, bit for bit).
#[inline(always)]
fn moments_3(columns: &[f64], n: usize, r: &[f64]) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    type Lanes = [f64; 4];
    // One bounds check per quad (the slice's), not four.
    #[inline(always)]
    fn quad(v: &[f64], i: usize) -> Lanes {
        let mut q = [0.0; 4];
        q.copy_from_slice(&v[i..i + 4]);
        q
    }
    #[inline(always)]
    fn add_product(acc: &mut Lanes, a: Lanes, b: Lanes) {
        for l in 0..4 {
            acc[l] += a[l] * b[l];
        }
    }
    let sum4 = |l: Lanes| (l[0] + l[1]) + (l[2] + l[3]);
    let (c0, rest) = columns.split_at(n);
    let (c1, c2) = rest.split_at(n);
    let (c0, c1, c2, r) = (&c0[..n], &c1[..n], &c2[..n], &r[..n]);
    let body = n - n % 4;
    // Blocks of 16 points (the E-step's, which it zeroes whole) with a
    // responsibility above 0, tested once per block without early exit so
    // the test vectorises. A zero quad inside a live block adds ±0 products
    // to sums that start at +0, which changes no sum, bit for bit.
    const BLOCK: usize = 16;
    let tail = body / BLOCK * BLOCK;
    // Runs of consecutive live blocks, then the last part block.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for start in (0..tail).step_by(BLOCK) {
        let mut live = false;
        for &w in &r[start..start + BLOCK] {
            live |= w != 0.0;
        }
        match runs.last_mut() {
            Some((_, end)) if live && *end == start => *end += BLOCK,
            _ if live => runs.push((start, start + BLOCK)),
            _ => {}
        }
    }
    match runs.last_mut() {
        Some((_, end)) if *end == tail => *end = body,
        _ => runs.push((tail, body)),
    }
    let (mut count, mut s0, mut s1, mut s2) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
    for &(start, end) in &runs {
        for i in (start..end).step_by(4) {
            let w = quad(r, i);
            for l in 0..4 {
                count[l] += w[l];
            }
            add_product(&mut s0, w, quad(c0, i));
            add_product(&mut s1, w, quad(c1, i));
            add_product(&mut s2, w, quad(c2, i));
        }
    }
    let mut sums = [sum4(count), sum4(s0), sum4(s1), sum4(s2)];
    for i in body..n {
        sums[0] += r[i];
        sums[1] += r[i] * c0[i];
        sums[2] += r[i] * c1[i];
        sums[3] += r[i] * c2[i];
    }
    // As scikit-learn: a tiny floor keeps empty components finite until
    // they are re-seeded.
    let count = sums[0] + 10.0 * f64::EPSILON;
    let mean = [sums[1] / count, sums[2] / count, sums[3] / count];
    // The six distinct entries of the scatter: 00 01 02 11 12 22, each its
    // own four-lane sum (named, so they stay in registers).
    let (mut e00, mut e01, mut e02) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    let (mut e11, mut e12, mut e22) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    for &(start, end) in &runs {
        for i in (start..end).step_by(4) {
            let w = quad(r, i);
            let (x0, x1, x2) = (quad(c0, i), quad(c1, i), quad(c2, i));
            let d0: Lanes = std::array::from_fn(|l| x0[l] - mean[0]);
            let d1: Lanes = std::array::from_fn(|l| x1[l] - mean[1]);
            let d2: Lanes = std::array::from_fn(|l| x2[l] - mean[2]);
            let w0: Lanes = std::array::from_fn(|l| w[l] * d0[l]);
            let w1: Lanes = std::array::from_fn(|l| w[l] * d1[l]);
            let w2: Lanes = std::array::from_fn(|l| w[l] * d2[l]);
            add_product(&mut e00, w0, d0);
            add_product(&mut e01, w0, d1);
            add_product(&mut e02, w0, d2);
            add_product(&mut e11, w1, d1);
            add_product(&mut e12, w1, d2);
            add_product(&mut e22, w2, d2);
        }
    }
    let mut e = [e00, e01, e02, e11, e12, e22].map(sum4);
    for i in body..n {
        let (d0, d1, d2) = (c0[i] - mean[0], c1[i] - mean[1], c2[i] - mean[2]);
        let (w0, w1) = (r[i] * d0, r[i] * d1);
        e[0] += w0 * d0;
        e[1] += w0 * d1;
        e[2] += w0 * d2;
        e[3] += w1 * d1;
        e[4] += w1 * d2;
        e[5] += r[i] * d2 * d2;
    }
    let scatter = [[e[0], e[1], e[2]], [e[1], e[3], e[4]], [e[2], e[4], e[5]]];
    (count, mean, scatter)
}

/// A component from its moments.
fn component_from_moments<const D: usize>(
    count: f64,
    n: usize,
    mean: [f64; D],
    scatter: [[f64; D]; D],
    regularization: f64,
) -> Component {
    Component {
        weight: count / n as f64,
        mean: DVector::from_column_slice(&mean),
        covariance: DMatrix::from_fn(D, D, |a, b| {
            scatter[a.min(b)][a.max(b)] / count + if a == b { regularization } else { 0.0 }
        }),
    }
}

/// The E-step: `ln πₖ N(xᵢ) = log_normₖ − ½‖L⁻¹(xᵢ − μₖ)‖²` a component at
/// a time (`z_r = Σ_{c ≤ r} W[r][c](x_c − μ_c)` over all points at once),
/// then log-sum-exp per point: the shift (never all-zero responsibilities,
/// even far from every component), the exps and their sums, the
/// normalisation. Returns the mean log-likelihood.
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
fn e_step_kernel(
    d: usize,
    n: usize,
    columns: &[f64],
    pre: &Precomputed,
    resp: &mut [f64],
    s: &mut Scratch,
) -> f64 {
    // Each point's largest `ln πₖ N(xᵢ)`, over the components in order (a
    // compare and select — the values are finite; `f64::max` is a libm call
    // in wasm, which handles NaN).
    s.point_max.fill(f64::NEG_INFINITY);
    for (c, out) in resp.chunks_exact_mut(n).enumerate() {
        let mean = &pre.means[c * d..(c + 1) * d];
        let whitening = &pre.whitening[c * d * d..(c + 1) * d * d];
        let log_norm = pre.log_norm[c];
        // One fused pass per component where the dimension is a literal;
        // for (t, x, y) it takes the maximum in the same pass.
        match d {
            1 => log_densities_fixed::<1>(columns, n, mean, whitening, log_norm, out),
            2 => log_densities_fixed::<2>(columns, n, mean, whitening, log_norm, out),
            3 => {
                log_densities_3(columns, n, mean, whitening, log_norm, out, &mut s.point_max);
                continue;
            }
            4 => log_densities_fixed::<4>(columns, n, mean, whitening, log_norm, out),
            _ => log_densities_any(d, n, columns, mean, whitening, log_norm, out, s),
        }
        for (m, lp) in s.point_max.iter_mut().zip(out.iter()) {
            *m = if *lp > *m { *lp } else { *m };
        }
    }
    let max = &mut s.point_max;
    let sum = &mut s.point_sum;
    sum.fill(0.0);
    // Below e^-40 ≈ 4e-18 a responsibility cannot change a sum that holds a
    // 1: exactly 0. Components are local (in time, for trajectories), so
    // whole runs of neighbouring points are negligible for one: a block that
    // is all below skips its exps (the same zeros, bit for bit); the others
    // run the plain elementwise loop, which vectorises.
    const BLOCK: usize = 16;
    for row in resp.chunks_exact_mut(n) {
        let blocks = row
            .chunks_mut(BLOCK)
            .zip(max.chunks(BLOCK))
            .zip(sum.chunks_mut(BLOCK));
        for ((v, m), total) in blocks {
            // Without early exit, so the test vectorises.
            let mut live = false;
            for (v, m) in v.iter().zip(m) {
                live |= v - m >= -40.0;
            }
            if !live {
                v.fill(0.0);
                continue;
            }
            for ((v, m), total) in v.iter_mut().zip(m).zip(total.iter_mut()) {
                let shifted = *v - m;
                let e = if shifted < -40.0 {
                    0.0
                } else {
                    fastmath::exp(shifted)
                };
                *v = e;
                *total += e;
            }
        }
    }
    for total in sum.iter_mut() {
        *total = 1.0 / *total;
    }
    for row in resp.chunks_exact_mut(n) {
        for (v, inverse) in row.iter_mut().zip(sum.iter()) {
            *v *= inverse;
        }
    }
    for ((ll, m), inverse) in s.point_ll.iter_mut().zip(max.iter()).zip(sum.iter()) {
        // ln(sum) = −ln(1/sum).
        *ll = m - fastmath::ln(*inverse);
    }
    // The sum apart from the loop above, which then vectorises.
    let ones = [1.0; 4];
    let total: f64 = s.point_ll.chunks(4).map(|c| dot(c, &ones[..c.len()])).sum();
    total / n as f64
}

/// The M-step: weights, means, covariances from `K × N` responsibilities
/// (two passes, means first: a one-pass Σx² − μ² suffers cancellation at
/// large coordinates).
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
fn m_step_kernel(
    d: usize,
    n: usize,
    columns: &[f64],
    resp: &[f64],
    regularization: f64,
    s: &mut Scratch,
) -> Vec<Component> {
    let mut components = Vec::with_capacity(resp.len() / n.max(1));
    for r in resp.chunks_exact(n) {
        // One component from the moments of a fixed-dimension kernel.
        macro_rules! push_from {
            ($moments:expr) => {{
                let (count, mean, scatter) = $moments;
                components.push(component_from_moments(
                    count,
                    n,
                    mean,
                    scatter,
                    regularization,
                ));
                continue;
            }};
        }
        match d {
            1 => push_from!(moments_fixed::<1>(columns, n, r)),
            2 => push_from!(moments_fixed::<2>(columns, n, r)),
            3 => push_from!(moments_3(columns, n, r)),
            4 => push_from!(moments_fixed::<4>(columns, n, r)),
            _ => {}
        }
        // As scikit-learn: a tiny floor keeps empty components finite
        // until they are re-seeded.
        let count = r.iter().sum::<f64>() + 10.0 * f64::EPSILON;
        let mean: Vec<f64> = (0..d)
            .map(|j| dot(r, &columns[j * n..(j + 1) * n]) / count)
            .collect();
        for j in 0..d {
            let column = &columns[j * n..(j + 1) * n];
            for (o, x) in s.centred[j * n..(j + 1) * n].iter_mut().zip(column) {
                *o = x - mean[j];
            }
        }
        let mut covariance = DMatrix::zeros(d, d);
        for a in 0..d {
            let ca = &s.centred[a * n..(a + 1) * n];
            for (o, (x, w)) in s.row.iter_mut().zip(ca.iter().zip(r)) {
                *o = w * x;
            }
            for b in a..d {
                let v = dot(&s.row, &s.centred[b * n..(b + 1) * n]) / count;
                covariance[(a, b)] = v;
                covariance[(b, a)] = v;
            }
            covariance[(a, a)] += regularization;
        }
        components.push(Component {
            weight: count / n as f64,
            mean: DVector::from_vec(mean),
            covariance,
        });
    }
    components
}

/// The label of each point: which of `k` equal slices of the first
/// dimension's range holds it.
fn time_slices(data: &[f64], dim: usize, k: usize) -> Vec<usize> {
    let (lo, hi) = data
        .iter()
        .step_by(dim)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
            (lo.min(*t), hi.max(*t))
        });
    let span = hi - lo;
    data.iter()
        .step_by(dim)
        .map(|t| {
            if span > 0.0 {
                (((t - lo) / span * k as f64) as usize).min(k - 1)
            } else {
                0
            }
        })
        .collect()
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

/// `a.min(b)` for values that are never NaN: a compare and select, where
/// `f64::min` is a libm call in wasm.
#[inline(always)]
fn least(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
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
    // The distance passes run over columns, all points in the vector lanes
    // (the same sums in the same order as `sq`, so the same labels).
    let mut columns = vec![0.0; dim * n];
    for (i, x) in data.chunks_exact(dim).enumerate() {
        for (j, v) in x.iter().enumerate() {
            columns[j * n + i] = *v;
        }
    }
    let mut centers: Vec<f64> = Vec::with_capacity(k * dim);
    let first = rng.random_range(0..n);
    centers.extend_from_slice(point(first));
    let mut closest = vec![0.0; n];
    squared_distances_to(&columns, n, point(first), &mut closest);
    let mut potential: f64 = closest.iter().sum();
    let trials = 2 + (k as f64).ln() as usize;
    // Each trial's `min(closest, distance to its candidate)`, trial-major.
    let mut reduced = vec![0.0; trials * n];
    let mut candidates = vec![0; trials];
    for _ in 1..k {
        // Sample points with probability ∝ their squared distance to the
        // nearest centre (uniformly when all points coincide). The draws
        // depend on `closest` only, so they all come first, in the order
        // the trials would take them.
        if potential > 0.0 {
            let targets: Vec<f64> = (0..trials)
                .map(|_| rng.random::<f64>() * potential)
                .collect();
            first_exceeding(&closest, &targets, &mut candidates);
        } else {
            for candidate in &mut candidates {
                *candidate = rng.random_range(0..n);
            }
        }
        for (row, &candidate) in reduced.chunks_exact_mut(n).zip(&candidates) {
            squared_distances_to(&columns, n, point(candidate), row);
            for (r, &c) in row.iter_mut().zip(&closest) {
                *r = least(c, *r);
            }
        }
        // The trial leaving the least potential wins (the first on ties).
        let potentials = serial_sums(&reduced, n);
        let mut best = 0;
        for (trial, &p) in potentials.iter().enumerate() {
            if p < potentials[best] {
                best = trial;
            }
        }
        centers.extend_from_slice(point(candidates[best]));
        closest.copy_from_slice(&reduced[best * n..(best + 1) * n]);
        // Σ closest, summed as the next draw's potential would be.
        potential = potentials[best];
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
    let mut previous = vec![0usize; n];
    let mut trial = vec![0.0; n];
    let mut nearest = vec![0.0; n];
    let mut sums = vec![0.0; k * dim];
    let mut counts = vec![0usize; k];
    for iteration in 0..max_iterations.max(1) {
        std::mem::swap(&mut labels, &mut previous);
        assign_nearest(&columns, n, &centers, &mut labels, &mut nearest, &mut trial);
        let changed = labels != previous;
        if !changed && iteration > 0 {
            break;
        }
        cluster_sums(data, dim, &labels, &mut sums, &mut counts);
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
            assign_nearest(&columns, n, &centers, &mut labels, &mut nearest, &mut trial);
            break;
        }
    }
    labels
}

/// For each target, the first index where the running sum of `weights`
/// exceeds it (the last index if none does): one pass for all targets, the
/// running sum added in index order.
fn first_exceeding(weights: &[f64], targets: &[f64], found: &mut [usize]) {
    let last = weights.len().saturating_sub(1);
    found.iter_mut().for_each(|f| *f = last);
    let mut pending: Vec<usize> = (0..targets.len()).collect();
    let smallest = |pending: &[usize]| {
        pending
            .iter()
            .map(|&t| targets[t])
            .fold(f64::INFINITY, least)
    };
    let mut next = smallest(&pending);
    let mut acc = 0.0;
    for (i, &w) in weights.iter().enumerate() {
        acc += w;
        if acc <= next {
            continue;
        }
        pending.retain(|&t| {
            let exceeded = acc > targets[t];
            if exceeded {
                found[t] = i;
            }
            !exceeded
        });
        if pending.is_empty() {
            break;
        }
        next = smallest(&pending);
    }
}

/// The sum of each row of `rows` (`n` columns), each in index order from 0:
/// up to eight rows side by side, in independent chains.
fn serial_sums(rows: &[f64], n: usize) -> Vec<f64> {
    let mut sums = Vec::with_capacity(rows.len() / n.max(1));
    for block in rows.chunks(8 * n.max(1)) {
        let count = block.len() / n.max(1);
        let mut acc = [0.0; 8];
        for i in 0..n {
            for (a, row) in acc.iter_mut().zip(block.chunks_exact(n)) {
                *a += row[i];
            }
        }
        sums.extend_from_slice(&acc[..count]);
    }
    sums
}

/// Each cluster's point count and coordinate sums (`k × dim`), each sum in
/// point order. Time-ordered data keep a label for long runs, so the running
/// sums stay in registers and reach memory when the label changes.
fn cluster_sums(
    data: &[f64],
    dim: usize,
    labels: &[usize],
    sums: &mut [f64],
    counts: &mut [usize],
) {
    match dim {
        1 => cluster_sums_fixed::<1>(data, labels, sums, counts),
        2 => cluster_sums_fixed::<2>(data, labels, sums, counts),
        3 => cluster_sums_fixed::<3>(data, labels, sums, counts),
        4 => cluster_sums_fixed::<4>(data, labels, sums, counts),
        _ => {
            sums.fill(0.0);
            counts.fill(0);
            for (&label, x) in labels.iter().zip(data.chunks_exact(dim)) {
                counts[label] += 1;
                for (s, v) in sums[label * dim..(label + 1) * dim].iter_mut().zip(x) {
                    *s += v;
                }
            }
        }
    }
}

fn cluster_sums_fixed<const D: usize>(
    data: &[f64],
    labels: &[usize],
    sums: &mut [f64],
    counts: &mut [usize],
) {
    sums.fill(0.0);
    counts.fill(0);
    let Some(&first) = labels.first() else {
        return;
    };
    let (mut current, mut acc, mut count) = (first, [0.0; D], 0);
    for (&label, x) in labels.iter().zip(data.chunks_exact(D)) {
        if label != current {
            sums[current * D..(current + 1) * D].copy_from_slice(&acc);
            counts[current] += count;
            current = label;
            acc.copy_from_slice(&sums[label * D..(label + 1) * D]);
            count = 0;
        }
        for (a, v) in acc.iter_mut().zip(x) {
            *a += v;
        }
        count += 1;
    }
    sums[current * D..(current + 1) * D].copy_from_slice(&acc);
    counts[current] += count;
}

/// `out[i] = Σⱼ (xᵢⱼ − centreⱼ)²` for every point of `columns` (`dim × n`),
/// summed over `j` in order from 0 as [`squared_distance_fixed`] does.
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
fn squared_distances_to(columns: &[f64], n: usize, center: &[f64], out: &mut [f64]) {
    let out = &mut out[..n];
    match center.len() {
        1 => squared_distances_fixed::<1>(columns, center, out),
        2 => squared_distances_fixed::<2>(columns, center, out),
        3 => squared_distances_fixed::<3>(columns, center, out),
        4 => squared_distances_fixed::<4>(columns, center, out),
        _ => {
            out.fill(0.0);
            for (j, &c) in center.iter().enumerate() {
                for (o, x) in out.iter_mut().zip(&columns[j * n..(j + 1) * n]) {
                    let d = x - c;
                    *o += d * d;
                }
            }
        }
    }
}

/// [`squared_distances_to`] in one pass for a fixed dimension: the sum
/// starts from 0 and adds the dimensions in order, as the passes do.
#[inline(always)]
fn squared_distances_fixed<const D: usize>(columns: &[f64], center: &[f64], out: &mut [f64]) {
    let n = out.len();
    let cols: [&[f64]; D] = std::array::from_fn(|j| &columns[j * n..][..n]);
    let c: [f64; D] = std::array::from_fn(|j| center[j]);
    for (i, o) in out.iter_mut().enumerate() {
        let mut total = 0.0;
        for j in 0..D {
            let d = cols[j][i] - c[j];
            total += d * d;
        }
        *o = total;
    }
}

/// [`assign_nearest`]'s scan for a fixed dimension: eight points at a time
/// against every centre in order, their best distances and labels in
/// registers — the same comparisons in the same order as a pass per centre.
#[inline(always)]
fn nearest_fixed<const D: usize>(
    columns: &[f64],
    n: usize,
    centers: &[f64],
    chosen: &mut [f64],
    nearest: &mut [f64],
) {
    const BLOCK: usize = 8;
    let cols: [&[f64]; D] = std::array::from_fn(|j| &columns[j * n..][..n]);
    let (chosen, nearest) = (&mut chosen[..n], &mut nearest[..n]);
    let body = n - n % BLOCK;
    // (No closure here: it would be compiled outside the caller's target
    // features.)
    for start in (0..body).step_by(BLOCK) {
        let x: [[f64; BLOCK]; D] =
            std::array::from_fn(|j| std::array::from_fn(|l| cols[j][start + l]));
        let mut best = [f64::INFINITY; BLOCK];
        let mut label = [0.0; BLOCK];
        for (c, center) in centers.chunks_exact(D).enumerate() {
            let c = c as f64;
            for l in 0..BLOCK {
                let mut d = 0.0;
                for j in 0..D {
                    let t = x[j][l] - center[j];
                    d += t * t;
                }
                let closer = d < best[l];
                best[l] = if closer { d } else { best[l] };
                label[l] = if closer { c } else { label[l] };
            }
        }
        nearest[start..start + BLOCK].copy_from_slice(&best);
        chosen[start..start + BLOCK].copy_from_slice(&label);
    }
    for i in body..n {
        for (c, center) in centers.chunks_exact(D).enumerate() {
            let mut d = 0.0;
            for j in 0..D {
                let t = cols[j][i] - center[j];
                d += t * t;
            }
            if d < nearest[i] {
                nearest[i] = d;
                chosen[i] = c as f64;
            }
        }
    }
}

/// Each point's nearest centre (the first on ties), over columns.
#[cfg_attr(
    not(feature = "portable-kernels"),
    multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma", "x86_64+avx2+fma"))
)]
fn assign_nearest(
    columns: &[f64],
    n: usize,
    centers: &[f64],
    labels: &mut [usize],
    nearest: &mut [f64],
    distances: &mut [f64],
) {
    let dim = columns.len() / n.max(1);
    let (labels, nearest) = (&mut labels[..n], &mut nearest[..n]);
    // As a scan from (∞, 0): an infinite distance keeps label 0. The labels
    // ride as f64 in the lanes beside the distances (wasm's 32-bit usize
    // would mix lane widths and not vectorise).
    nearest.fill(f64::INFINITY);
    let mut chosen = vec![0.0; n];
    match dim {
        1 => nearest_fixed::<1>(columns, n, centers, &mut chosen, nearest),
        2 => nearest_fixed::<2>(columns, n, centers, &mut chosen, nearest),
        3 => nearest_fixed::<3>(columns, n, centers, &mut chosen, nearest),
        4 => nearest_fixed::<4>(columns, n, centers, &mut chosen, nearest),
        _ => {
            for (c, center) in centers.chunks_exact(dim.max(1)).enumerate() {
                squared_distances_to(columns, n, center, distances);
                let c = c as f64;
                for ((label, best), &d) in chosen
                    .iter_mut()
                    .zip(nearest.iter_mut())
                    .zip(&distances[..n])
                {
                    let closer = d < *best;
                    *best = if closer { d } else { *best };
                    *label = if closer { c } else { *label };
                }
            }
        }
    }
    for (label, &c) in labels.iter_mut().zip(&chosen) {
        *label = c as usize;
    }
}

validated_serde!(GmmParams);

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    /// With `LFD_PRINT_FINGERPRINTS` set, prints `name`'s fingerprints as
    /// the Rust array to paste (`core/scripts/gmm-fingerprints.sh` runs the
    /// two tests so, on a version whose results are the reference).
    fn print_fingerprints(name: &str, values: &[u64]) {
        #[cfg(not(target_arch = "wasm32"))]
        if std::env::var_os("LFD_PRINT_FINGERPRINTS").is_some() {
            let lines: Vec<String> = values.iter().map(|v| format!("    {v},")).collect();
            println!(
                "const {name}: [u64; {}] = [\n{}\n];",
                values.len(),
                lines.join("\n")
            );
        }
        let _ = (name, values);
    }

    /// FNV-1a of 64-bit words: a fingerprint to hold results to.
    fn fingerprint(words: impl IntoIterator<Item = u64>) -> u64 {
        words.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, w| {
            (h ^ w).wrapping_mul(0x0100_0000_01b3)
        })
    }

    /// Data sets of every kernel's dimension: time-indexed noisy curves (as
    /// the studio's rows), uniform clouds, and one with duplicated points.
    fn data_sets() -> Vec<(Vec<f64>, usize, usize)> {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(2018);
        let mut sets = Vec::new();
        for (dim, k, n) in [
            (1, 3, 500),
            (2, 4, 700),
            (3, 6, 1400),
            (3, 10, 333),
            (4, 5, 900),
            (5, 3, 400),
        ] {
            let curve: Vec<f64> = (0..n)
                .flat_map(|i| {
                    let t = i as f64 / n as f64;
                    (0..dim)
                        .map(|j| match j {
                            0 => t,
                            _ => (3.0 * t * j as f64).sin() * 50.0 + rng.random::<f64>(),
                        })
                        .collect::<Vec<_>>()
                })
                .collect();
            sets.push((curve, dim, k));
            let cloud: Vec<f64> = (0..n * dim)
                .map(|_| rng.random::<f64>() * 1e3 - 5e2)
                .collect();
            sets.push((cloud, dim, k));
        }
        let mut duplicated: Vec<f64> = (0..300).map(|i| f64::from(i / 30)).collect();
        duplicated.extend(std::iter::repeat_n(7.5, 60));
        sets.push((duplicated, 3, 4));
        sets
    }

    /// k-means++ and Lloyd's give, bit for bit, the labels they gave before
    /// their kernels were fused (fingerprints recorded from that version):
    /// the kernels must sum in the same order.
    #[test]
    fn kmeans_labels_are_those_of_the_unfused_kernels() {
        let fingerprints: Vec<u64> = data_sets()
            .iter()
            .map(|(data, dim, k)| {
                let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0);
                fingerprint(
                    kmeans(data, *dim, *k, 300, &mut rng)
                        .into_iter()
                        .map(|l| l as u64),
                )
            })
            .collect();
        print_fingerprints("RECORDED", &fingerprints);
        assert_eq!(fingerprints, RECORDED);
    }

    /// The EM's fits (log-likelihood, weights, means, covariances), bit for
    /// bit those before the kernels were fused. Recorded per platform: wasm's
    /// `f64::ln` (Rust's libm, in the normalising constants) and glibc's can
    /// differ in the last bit.
    #[test]
    fn em_fits_are_those_of_the_unfused_kernels() {
        let fingerprints: Vec<u64> = data_sets()
            .iter()
            .map(|(data, dim, k)| {
                let fit = GmmParams::new(*k).fit(data, *dim);
                let bits: Vec<u64> = match fit {
                    Ok(fit) => std::iter::once(fit.log_likelihood)
                        .chain(fit.model.components().iter().flat_map(|c| {
                            std::iter::once(c.weight)
                                .chain(c.mean.iter().copied())
                                .chain(c.covariance.iter().copied())
                        }))
                        .map(f64::to_bits)
                        .collect(),
                    Err(_) => vec![u64::MAX],
                };
                fingerprint(bits)
            })
            .collect();
        print_fingerprints("FITS", &fingerprints);
        assert_eq!(fingerprints, FITS);
    }

    #[cfg(not(target_arch = "wasm32"))]
    const FITS: [u64; 13] = [
        18271168855144297203,
        6695171915584062250,
        17688233765779249868,
        6199953431973880218,
        1475368583783478613,
        13911946382161007988,
        5683679631890666458,
        14936712250276870372,
        12529836571939501782,
        12206399675626117448,
        15624179871471620277,
        10929049708524450540,
        17950472886100458521,
    ];

    #[cfg(target_arch = "wasm32")]
    const FITS: [u64; 13] = [
        17203446513676102497,
        6695171915584062250,
        2752036182724058001,
        2301790520557590553,
        8304333334360535353,
        13911946382161007988,
        8765030772452801113,
        1582398043083263455,
        10224816716819837064,
        5405255195401352654,
        5877219648396883235,
        10929049708524450540,
        17950472886100458521,
    ];

    const RECORDED: [u64; 13] = [
        5223381048493024706,
        6093327092653811709,
        18107759482867637137,
        6074559475857714333,
        6813916069252418949,
        12947325843129981910,
        12128098602706996769,
        139923731290885186,
        14325383669118371872,
        2754857420723161711,
        15270018084558757723,
        16900485128351845532,
        13253218580543275747,
    ];
}
