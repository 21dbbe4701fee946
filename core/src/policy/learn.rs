//! Policies `u = π(x)` learned from state–action pairs with the lecture's
//! losses and regressors, each reporting a confidence for
//! confidence-based autonomy (higher = surer, in `[0, 1]`):
//!
//! | learner | loss | confidence |
//! |---|---|---|
//! | least squares | quadratic (ridge 1e-6) | `σ_noise / σ_pred` of the Bayesian linear model |
//! | weighted least squares | weighted quadratic | as least squares |
//! | l1 | absolute (IRLS, 50 iterations) | as least squares |
//! | LWR | locally weighted quadratic (Gaussian kernel) | `n/(n + 1)`, `n = Σ wᵢ` the kernel mass (effective sample count) |
//! | GMR | GMM likelihood on `(x, u)`, conditioned on `x` | `σ_ref / σ_pred`, `σ_ref` the median predictive σ on the training states |
//! | GPR | Gaussian likelihood, RBF kernel | `1 − σ²_pred / σ²_prior` |
//! | MLP | quadratic (Adam), an ensemble of 5 | `exp(−spread / σ_u)`, the ensemble's spread over the targets' σ |
//! | logistic | log loss (multinomial, L2 `1/(2C)‖W‖²`) | `1 − H(p)/ln K` |
//! | linear SVM | hinge (one-vs-rest, L2 ½‖w‖², dual coordinate descent) | `1 − exp(−margin)`, margin = best − second score |
//!
//! Regressors predict the turn rate; classifiers one of
//! [`super::vehicle::DISCRETE_ACTIONS`] (as an index, and its turn rate
//! scaled by the vehicle's limit by the caller).

use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gmm::GmmParams;

/// The learners, with their hyper-parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Learner {
    LeastSquares,
    /// Sample weights: the pairs' own (`PolicyData::weights`).
    WeightedLeastSquares,
    L1,
    /// Kernel bandwidth in standardised input units.
    Lwr {
        bandwidth: f64,
    },
    Gmr {
        k: usize,
    },
    /// RBF length scale (standardised units), noise as a share of the
    /// targets' variance, at most `max_points` pairs (evenly spaced).
    Gpr {
        length_scale: f64,
        noise: f64,
        max_points: usize,
    },
    /// Hidden layer widths (tanh), epochs (passes over the data) of
    /// mini-batch Adam, learning rate, pairs per batch (≥ the data: full
    /// batch; files from before batches existed load as full batch).
    Mlp {
        hidden: Vec<usize>,
        epochs: usize,
        rate: f64,
        #[serde(default = "full_batch")]
        batch: usize,
    },
    /// Inverse regularisation strength (scikit-learn's `C`).
    Logistic {
        c: f64,
    },
    LinearSvm {
        c: f64,
    },
}

impl Learner {
    pub fn label(&self) -> &'static str {
        match self {
            Self::LeastSquares => "least squares",
            Self::WeightedLeastSquares => "weighted least squares",
            Self::L1 => "l1 (IRLS)",
            Self::Lwr { .. } => "LWR",
            Self::Gmr { .. } => "GMR",
            Self::Gpr { .. } => "GPR",
            Self::Mlp { .. } => "MLP",
            Self::Logistic { .. } => "logistic (log loss)",
            Self::LinearSvm { .. } => "linear SVM (hinge)",
        }
    }

    /// Every learner with the studio's defaults.
    pub fn all() -> Vec<Learner> {
        vec![
            Self::LeastSquares,
            Self::WeightedLeastSquares,
            Self::L1,
            Self::Lwr { bandwidth: 0.5 },
            Self::Gmr { k: 4 },
            Self::Gpr {
                length_scale: 1.0,
                noise: 0.01,
                max_points: 500,
            },
            Self::Mlp {
                hidden: vec![16],
                epochs: 20,
                rate: 0.02,
                batch: 128,
            },
            Self::Logistic { c: 1.0 },
            Self::LinearSvm { c: 1.0 },
        ]
    }

    pub fn is_classifier(&self) -> bool {
        matches!(self, Self::Logistic { .. } | Self::LinearSvm { .. })
    }
}

/// State–action pairs. `labels` are the discrete actions' indices (for the
/// classifiers); `weights` the pairs' weights (weighted least squares).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyData {
    pub states: Vec<Vec<f64>>,
    pub actions: Vec<f64>,
    #[serde(default)]
    pub weights: Option<Vec<f64>>,
}

/// The most pairs a data set may hold.
pub const MAX_PAIRS: usize = 200_000;

impl PolicyData {
    pub fn new(states: Vec<Vec<f64>>, actions: Vec<f64>) -> Result<Self> {
        let data = Self {
            states,
            actions,
            weights: None,
        };
        data.check()?;
        Ok(data)
    }

    pub fn len(&self) -> usize {
        self.actions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    pub fn dim(&self) -> usize {
        self.states.first().map_or(0, Vec::len)
    }

    pub fn push(&mut self, state: Vec<f64>, action: f64) {
        self.states.push(state);
        self.actions.push(action);
        if let Some(w) = &mut self.weights {
            w.push(1.0);
        }
    }

    pub fn extend(&mut self, other: &PolicyData) {
        for (s, a) in other.states.iter().zip(&other.actions) {
            self.push(s.clone(), *a);
        }
    }

    /// Non-empty, one dimension, finite, matching lengths.
    pub fn check(&self) -> Result<()> {
        if self.actions.is_empty() {
            return Err(Error::invalid("policy data", "no state–action pairs"));
        }
        if self.states.len() != self.actions.len() {
            return Err(Error::invalid(
                "policy data",
                format!(
                    "{} states but {} actions",
                    self.states.len(),
                    self.actions.len()
                ),
            ));
        }
        if self.len() > MAX_PAIRS {
            return Err(Error::invalid(
                "policy data",
                format!("at most {MAX_PAIRS} pairs"),
            ));
        }
        let d = self.dim();
        if d == 0 {
            return Err(Error::ZeroDimension);
        }
        if let Some(i) = self.states.iter().position(|s| s.len() != d) {
            return Err(Error::DimensionMismatch {
                expected: d,
                got: self.states[i].len(),
            });
        }
        if let Some(i) = self
            .states
            .iter()
            .zip(&self.actions)
            .position(|(s, a)| !a.is_finite() || s.iter().any(|v| !v.is_finite()))
        {
            return Err(Error::invalid(
                "policy data",
                format!("pair {i} is not finite"),
            ));
        }
        if let Some(w) = &self.weights {
            if w.len() != self.len() || w.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(Error::invalid("weights", "one finite weight ≥ 0 per pair"));
            }
        }
        Ok(())
    }
}

/// A prediction: the action, its standard deviation where the learner has
/// one, and the confidence (see the module table).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    pub action: f64,
    pub std: Option<f64>,
    pub confidence: f64,
    /// The class index (classifiers).
    pub class: Option<usize>,
}

/// Locally weighted regression at the scaled query `q`: a line fitted to
/// every pair weighted by `exp(−½‖s − q‖²/h²)`, for several outputs on
/// the same states at once (the weights and the Gram matrix are shared;
/// the forward model regresses each observation dimension this way).
/// Returns the lines' values at `q` and the weights' total.
pub(crate) fn lwr_solve(
    states: &[Vec<f64>],
    outputs: &[&[f64]],
    q: &[f64],
    bandwidth: f64,
) -> (Vec<f64>, f64) {
    let d = q.len() + 1;
    let m = outputs.len();
    // Flat accumulators, no allocation per pair: the kernel sum runs over
    // every stored pair at every query.
    let mut gram = vec![0.0; d * d];
    let mut rhs = vec![0.0; d * m];
    let mut phi = vec![0.0; d];
    phi[0] = 1.0;
    let mut mass = 0.0;
    // w < 1e-12 ⇔ ½‖s − q‖²/h² > ln 1e12: skip the exp.
    let cutoff = 2.0 * bandwidth * bandwidth * 1e12f64.ln();
    for (i, s) in states.iter().enumerate() {
        let mut d2 = 0.0;
        for (j, (sv, qv)) in s.iter().zip(q).enumerate() {
            let local = sv - qv;
            phi[j + 1] = local;
            d2 += local * local;
        }
        if d2 > cutoff {
            continue;
        }
        let w = (-0.5 * d2 / (bandwidth * bandwidth)).exp();
        mass += w;
        for r in 0..d {
            let wr = w * phi[r];
            for (o, output) in outputs.iter().enumerate() {
                rhs[o * d + r] += wr * output[i];
            }
            for c in r..d {
                gram[r * d + c] += wr * phi[c];
            }
        }
    }
    let mut gram = DMatrix::from_fn(d, d, |r, c| gram[r.min(c) * d + r.max(c)]);
    // Ridge on the slopes: far from data the local line falls back to the
    // weighted mean.
    for i in 1..d {
        gram[(i, i)] += 1e-3;
    }
    gram[(0, 0)] += 1e-9;
    let values = match gram.cholesky() {
        Some(ch) => (0..m)
            .map(|o| ch.solve(&DVector::from_column_slice(&rhs[o * d..(o + 1) * d]))[0])
            .collect(),
        None => vec![0.0; m],
    };
    (values, mass)
}

/// Input standardisation (mean, sd per dimension).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scaler {
    mean: Vec<f64>,
    sd: Vec<f64>,
}

impl Scaler {
    pub(crate) fn fit(states: &[Vec<f64>]) -> Self {
        let d = states.first().map_or(0, Vec::len);
        let n = states.len().max(1) as f64;
        let mean: Vec<f64> = (0..d)
            .map(|k| states.iter().map(|s| s[k]).sum::<f64>() / n)
            .collect();
        let sd = (0..d)
            .map(|k| {
                let v = states.iter().map(|s| (s[k] - mean[k]).powi(2)).sum::<f64>() / n;
                if v.sqrt() > 1e-12 {
                    v.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        Self { mean, sd }
    }

    pub(crate) fn apply(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.mean.iter().zip(&self.sd))
            .map(|(v, (m, s))| (v - m) / s)
            .collect()
    }
}

/// A fitted policy. Saved with serde: what a fit derives from the saved
/// parts (the GMR conditional, the GPR kernel's Cholesky factor) is not
/// written but rebuilt on load, and a loaded policy is checked shape by
/// shape ([`Policy::restore`]), so a malformed file is an error, never a
/// panic in `predict`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    remote = "Self",
    tag = "kind",
    rename_all = "snake_case",
    deny_unknown_fields
)]
pub enum Policy {
    /// `u = wᵀ[1, x]` with the Bayesian linear model's `(ΦᵀWΦ)⁻¹` and noise.
    Linear {
        w: DVector<f64>,
        inverse_gram: DMatrix<f64>,
        noise_variance: f64,
    },
    Lwr {
        scaler: Scaler,
        states: Vec<Vec<f64>>,
        actions: Vec<f64>,
        bandwidth: f64,
    },
    Gmr {
        /// The joint GMM on `(x, u)`, its last dimension the action.
        gmm: crate::gmm::Gmm,
        /// `gmm` conditioned on the state (rebuilt on load).
        #[serde(skip)]
        gmr: crate::gmr::Gmr,
        reference_std: f64,
    },
    Gpr {
        scaler: Scaler,
        states: Vec<Vec<f64>>,
        alpha: DVector<f64>,
        /// Lower Cholesky factor of the kernel matrix (rebuilt on load).
        #[serde(skip, default = "empty_matrix")]
        cholesky: DMatrix<f64>,
        length_scale: f64,
        /// Noise as a share of the signal variance.
        noise: f64,
        signal: f64,
        mean: f64,
    },
    Mlp {
        scaler: Scaler,
        nets: Vec<Mlp>,
        target_mean: f64,
        target_sd: f64,
    },
    /// Class scores `W [1, x]` (rows: classes).
    Logistic {
        w: DMatrix<f64>,
    },
    LinearSvm {
        w: DMatrix<f64>,
    },
}

fn augmented(x: &[f64]) -> DVector<f64> {
    DVector::from_iterator(x.len() + 1, std::iter::once(1.0).chain(x.iter().copied()))
}

/// The most work one fit may take, in the units of [`Learner::fit_work`]
/// (about a nanosecond each natively): half a second at worst. A fit
/// beyond it is refused with what to lower, so no learner's loop on user
/// data runs for long (the studio fits on every DAgger and CBA step).
pub const MAX_FIT_WORK: f64 = 5e8;

/// Dual coordinate descent's most passes over the data (liblinear's
/// default `max_iter`).
pub const SVM_PASSES: usize = 1000;

/// EM iterations of the GMR learner's mixture (the GMM's default).
const GMR_ITERATIONS: f64 = 100.0;

/// Newton iterations of logistic regression at most.
const LOGISTIC_ITERATIONS: usize = 100;

impl Learner {
    /// An upper estimate of the work of fitting on `data`, what
    /// [`MAX_FIT_WORK`] bounds: each learner's worst-case loop count times
    /// the operations of its body, times the nanoseconds such an operation
    /// took natively where that is not ~1 (measured on 5 000 pairs of the
    /// sample road: `lfd-studio bench-policy` prints `bc_fit_ns_per_work`,
    /// which is ≤ 1 for the loops that stop early).
    pub fn fit_work(&self, data: &PolicyData) -> f64 {
        let n = data.len() as f64;
        let d1 = (data.dim() + 1) as f64;
        // Classes of a classifier: the largest label + 1 (2 when unreadable:
        // the fit refuses those anyway).
        let classes = || {
            data.actions
                .iter()
                .filter(|a| a.is_finite() && **a >= 0.0 && **a < 64.0)
                .fold(1.0_f64, |k, a| k.max(a.floor() + 1.0))
                .max(2.0)
        };
        match self {
            // The normal equations: an outer product a pair (allocated: 8 ns
            // an operation).
            Self::LeastSquares | Self::WeightedLeastSquares => 8.0 * n * d1 * d1,
            Self::L1 => 12.5 * (IRLS_ITERATIONS + 1) as f64 * n * d1 * d1,
            // A scaled copy of every state (allocated: 100 ns a number).
            Self::Lwr { .. } => 100.0 * n * d1,
            Self::Gmr { k } => GMR_ITERATIONS * n * *k as f64 * d1 * d1,
            // The kernel matrix's Cholesky factorisation (4 operations a ns).
            Self::Gpr { max_points, .. } => {
                let m = n.min(*max_points as f64);
                0.25 * (m * m * m / 3.0 + m * m * d1)
            }
            Self::Mlp { hidden, epochs, .. } => {
                let mut widths = vec![data.dim()];
                widths.extend(hidden);
                widths.push(1);
                let weights: f64 = widths.windows(2).map(|w| (w[0] * w[1] + w[1]) as f64).sum();
                // Forward, backward and the Adam update: ~3 passes a weight
                // (2 ns each).
                2.0 * ENSEMBLE as f64 * *epochs as f64 * n * weights * 3.0
            }
            Self::Logistic { .. } => {
                let p = classes() * d1;
                LOGISTIC_ITERATIONS as f64 * n * p * p
            }
            Self::LinearSvm { .. } => 2.0 * SVM_PASSES as f64 * classes() * n * d1,
        }
    }

    /// Fits on `data` (classifiers read the actions as class indices). A
    /// fit whose work estimate exceeds [`MAX_FIT_WORK`] is refused, and a
    /// fit that produced a non-finite parameter is an error.
    pub fn fit(&self, data: &PolicyData, seed: u64) -> Result<Policy> {
        data.check()?;
        let work = self.fit_work(data);
        if work > MAX_FIT_WORK {
            return Err(Error::invalid(
                "learner",
                format!(
                    "{} on {} pairs is ~{work:.1e} operations, more than a fit may take ({MAX_FIT_WORK:.0e}): {}",
                    self.label(),
                    data.len(),
                    self.what_to_lower()
                ),
            ));
        }
        let policy = self.fit_unchecked(data, seed)?;
        crate::finite::check_finite("the policy", &policy)?;
        Ok(policy)
    }

    /// What makes this learner's fit cheaper.
    fn what_to_lower(&self) -> &'static str {
        match self {
            Self::Gmr { .. } => "lower K or clear labelled pairs",
            Self::Gpr { .. } => "lower max_points",
            Self::Mlp { .. } => "lower the epochs or the hidden widths",
            _ => "clear labelled pairs",
        }
    }

    fn fit_unchecked(&self, data: &PolicyData, seed: u64) -> Result<Policy> {
        let n = data.len();
        match self {
            Self::LeastSquares => linear(data, &vec![1.0; n]),
            Self::WeightedLeastSquares => {
                let w = data.weights.clone().unwrap_or_else(|| vec![1.0; n]);
                linear(data, &w)
            }
            Self::L1 => {
                // IRLS: weights 1/max(|rᵢ|, δ) make the weighted quadratic
                // loss match Σ|rᵢ| at the current residuals.
                let mut weights = vec![1.0; n];
                let mut policy = linear(data, &weights)?;
                for _ in 0..IRLS_ITERATIONS {
                    let residuals: Vec<f64> = data
                        .states
                        .iter()
                        .zip(&data.actions)
                        .map(|(s, a)| a - policy.predict(s).action)
                        .collect();
                    let scale = residuals.iter().map(|r| r.abs()).fold(0.0, f64::max);
                    let delta = (1e-6 * scale).max(1e-12);
                    weights = residuals.iter().map(|r| 1.0 / r.abs().max(delta)).collect();
                    policy = linear(data, &weights)?;
                }
                Ok(policy)
            }
            Self::Lwr { bandwidth } => {
                if !(bandwidth.is_finite() && *bandwidth > 0.0) {
                    return Err(Error::invalid("bandwidth", "must be > 0"));
                }
                let scaler = Scaler::fit(&data.states);
                Ok(Policy::Lwr {
                    states: data.states.iter().map(|s| scaler.apply(s)).collect(),
                    scaler,
                    actions: data.actions.clone(),
                    bandwidth: *bandwidth,
                })
            }
            Self::Gmr { k } => {
                let d = data.dim();
                let rows: Vec<f64> = data
                    .states
                    .iter()
                    .zip(&data.actions)
                    .flat_map(|(s, a)| {
                        s.iter()
                            .copied()
                            .chain(std::iter::once(*a))
                            .collect::<Vec<_>>()
                    })
                    .collect();
                let mut params = GmmParams::new(*k);
                params.seed = seed;
                params.regularization = 1e-6;
                let gmm = params.fit(&rows, d + 1)?.model;
                let gmr = gmm.condition(&(0..d).collect::<Vec<_>>(), &[d])?;
                // The median over at most 500 evenly spaced states: a
                // median, and the fit stays cheap inside DAgger's loop.
                let stride = data.len().div_ceil(500).max(1);
                let mut stds: Vec<f64> = data
                    .states
                    .iter()
                    .step_by(stride)
                    .map(|s| gmr.predict(s).map(|p| p.covariance[0].max(0.0).sqrt()))
                    .collect::<Result<_>>()?;
                stds.sort_by(f64::total_cmp);
                let reference_std = stds[stds.len() / 2].max(1e-12);
                Ok(Policy::Gmr {
                    gmm,
                    gmr,
                    reference_std,
                })
            }
            Self::Gpr {
                length_scale,
                noise,
                max_points,
            } => gpr(data, *length_scale, *noise, *max_points),
            Self::Mlp {
                hidden,
                epochs,
                rate,
                batch,
            } => {
                if hidden.is_empty()
                    || hidden.len() > 2
                    || hidden.iter().any(|&h| !(1..=256).contains(&h))
                {
                    return Err(Error::invalid("hidden", "one or two layers of 1…256 units"));
                }
                if !((1..=100_000).contains(epochs) && rate.is_finite() && *rate > 0.0) {
                    return Err(Error::invalid("mlp", "epochs 1…100000, rate > 0"));
                }
                if *batch == 0 {
                    return Err(Error::invalid("batch", "at least one pair per batch"));
                }
                let scaler = Scaler::fit(&data.states);
                let x: Vec<Vec<f64>> = data.states.iter().map(|s| scaler.apply(s)).collect();
                let mean = data.actions.iter().sum::<f64>() / n as f64;
                let sd = (data.actions.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / n as f64)
                    .sqrt()
                    .max(1e-12);
                let y: Vec<f64> = data.actions.iter().map(|a| (a - mean) / sd).collect();
                let nets = (0..ENSEMBLE)
                    .map(|m| {
                        let mut layers = vec![data.dim()];
                        layers.extend(hidden);
                        layers.push(1);
                        let net_seed = seed.wrapping_add(m as u64);
                        let mut net = Mlp::new(&layers, net_seed);
                        net.train(&x, &y, *epochs, *rate, *batch, net_seed);
                        net
                    })
                    .collect();
                Ok(Policy::Mlp {
                    scaler,
                    nets,
                    target_mean: mean,
                    target_sd: sd,
                })
            }
            Self::Logistic { c } => logistic(data, *c),
            Self::LinearSvm { c } => linear_svm(data, *c),
        }
    }
}

/// Members of the MLP ensemble.
pub const ENSEMBLE: usize = 5;

/// Reweighting rounds of the l1 learner.
const IRLS_ITERATIONS: usize = 50;

fn linear(data: &PolicyData, weights: &[f64]) -> Result<Policy> {
    let d = data.dim() + 1;
    let mut gram = DMatrix::<f64>::zeros(d, d);
    let mut rhs = DVector::<f64>::zeros(d);
    for ((s, a), w) in data.states.iter().zip(&data.actions).zip(weights) {
        let phi = augmented(s);
        gram += &phi * phi.transpose() * *w;
        rhs += &phi * (*a * w);
    }
    // A tiny ridge keeps a rank-deficient data set solvable.
    let scale = gram.diagonal().max().max(1e-300);
    for i in 0..d {
        gram[(i, i)] += 1e-10 * scale;
    }
    let inverse_gram = gram
        .clone()
        .try_inverse()
        .ok_or_else(|| Error::Numerical("the normal equations are singular".into()))?;
    let w = &inverse_gram * rhs;
    let total: f64 = weights.iter().sum::<f64>().max(1e-300);
    let noise_variance = data
        .states
        .iter()
        .zip(&data.actions)
        .zip(weights)
        .map(|((s, a), wt)| wt * (a - w.dot(&augmented(s))).powi(2))
        .sum::<f64>()
        / total;
    Ok(Policy::Linear {
        w,
        inverse_gram,
        noise_variance: noise_variance.max(1e-12),
    })
}

fn rbf(a: &[f64], b: &[f64], length: f64) -> f64 {
    let d2: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    (-0.5 * d2 / (length * length)).exp()
}

fn gpr(data: &PolicyData, length_scale: f64, noise: f64, max_points: usize) -> Result<Policy> {
    if !(length_scale.is_finite() && length_scale > 0.0 && noise.is_finite() && noise > 0.0) {
        return Err(Error::invalid("gpr", "length scale and noise must be > 0"));
    }
    if !(1..=5000).contains(&max_points) {
        return Err(Error::invalid("max_points", "1…5000"));
    }
    let scaler = Scaler::fit(&data.states);
    let n = data.len();
    let step = n.div_ceil(max_points).max(1);
    let picked: Vec<usize> = (0..n).step_by(step).collect();
    let states: Vec<Vec<f64>> = picked
        .iter()
        .map(|&i| scaler.apply(&data.states[i]))
        .collect();
    let y: Vec<f64> = picked.iter().map(|&i| data.actions[i]).collect();
    let m = y.len();
    let mean = y.iter().sum::<f64>() / m as f64;
    let signal = (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m as f64).max(1e-12);
    let chol = gpr_kernel_cholesky(&states, length_scale, noise, signal)?;
    let alpha = chol.solve(&DVector::from_iterator(m, y.iter().map(|v| v - mean)));
    Ok(Policy::Gpr {
        scaler,
        states,
        alpha,
        cholesky: chol.l(),
        length_scale,
        noise,
        signal,
        mean,
    })
}

/// The Cholesky factorisation of `σ²(K + noise·I)`, `K` the RBF kernel.
fn gpr_kernel_cholesky(
    states: &[Vec<f64>],
    length_scale: f64,
    noise: f64,
    signal: f64,
) -> Result<nalgebra::Cholesky<f64, nalgebra::Dyn>> {
    let m = states.len();
    let k = DMatrix::from_fn(m, m, |i, j| {
        signal * rbf(&states[i], &states[j], length_scale)
            + if i == j { noise * signal } else { 0.0 }
    });
    k.cholesky()
        .ok_or_else(|| Error::Numerical("the GPR kernel matrix is not positive definite".into()))
}

fn empty_matrix() -> DMatrix<f64> {
    DMatrix::zeros(0, 0)
}

/// The class of each pair: its action as an index of the discrete actions.
fn classes(data: &PolicyData) -> Result<(Vec<usize>, usize)> {
    let labels: Vec<usize> = data
        .actions
        .iter()
        .map(|a| {
            if *a >= 0.0 && a.fract() == 0.0 && *a < 64.0 {
                Ok(*a as usize)
            } else {
                Err(Error::invalid(
                    "labels",
                    format!("a classifier needs class indices 0, 1, …; got {a}"),
                ))
            }
        })
        .collect::<Result<_>>()?;
    let k = labels.iter().copied().max().unwrap_or(0) + 1;
    if k < 2 {
        return Err(Error::invalid(
            "labels",
            "a classifier needs two classes or more",
        ));
    }
    Ok((labels, k))
}

/// Multinomial logistic regression, scikit-learn's objective:
/// `Σᵢ −ln softmax(W[1, xᵢ])_{yᵢ} + ‖W_x‖² / (2C)` (the intercepts not
/// penalised), by Newton's method on the (convex) objective.
fn logistic(data: &PolicyData, c: f64) -> Result<Policy> {
    if !(c.is_finite() && c > 0.0) {
        return Err(Error::invalid("C", "must be > 0"));
    }
    let (labels, k) = classes(data)?;
    let d = data.dim() + 1;
    let p = k * d;
    let phis: Vec<DVector<f64>> = data.states.iter().map(|s| augmented(s)).collect();
    let mut w = DVector::<f64>::zeros(p);
    let softmax = |w: &DVector<f64>, phi: &DVector<f64>| -> Vec<f64> {
        let scores: Vec<f64> = (0..k).map(|c| w.rows(c * d, d).dot(phi)).collect();
        let top = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = scores.iter().map(|s| (s - top).exp()).collect();
        let total: f64 = e.iter().sum();
        e.into_iter().map(|v| v / total).collect()
    };
    let objective = |w: &DVector<f64>| -> f64 {
        let mut f = 0.0;
        for (phi, &y) in phis.iter().zip(&labels) {
            f -= softmax(w, phi)[y].max(1e-300).ln();
        }
        for cl in 0..k {
            for j in 1..d {
                f += w[cl * d + j].powi(2) / (2.0 * c);
            }
        }
        f
    };
    for _ in 0..LOGISTIC_ITERATIONS {
        let mut grad = DVector::<f64>::zeros(p);
        let mut hess = DMatrix::<f64>::zeros(p, p);
        for (phi, &y) in phis.iter().zip(&labels) {
            let pr = softmax(&w, phi);
            for a in 0..k {
                let r = pr[a] - if a == y { 1.0 } else { 0.0 };
                for j in 0..d {
                    grad[a * d + j] += r * phi[j];
                }
                for b in 0..k {
                    let h = pr[a] * (if a == b { 1.0 } else { 0.0 } - pr[b]);
                    for i in 0..d {
                        for j in 0..d {
                            hess[(a * d + i, b * d + j)] += h * phi[i] * phi[j];
                        }
                    }
                }
            }
        }
        for cl in 0..k {
            for j in 1..d {
                grad[cl * d + j] += w[cl * d + j] / c;
                hess[(cl * d + j, cl * d + j)] += 1.0 / c;
            }
        }
        // The softmax is invariant to adding one vector to every class's
        // intercept: a small ridge makes the Newton system definite.
        for i in 0..p {
            hess[(i, i)] += 1e-9;
        }
        let Some(step) = hess.clone().cholesky().map(|ch| ch.solve(&grad)) else {
            return Err(Error::Numerical(
                "logistic regression's Hessian is singular".into(),
            ));
        };
        // Backtracking on the objective (Newton can overshoot far away).
        let f0 = objective(&w);
        let mut t = 1.0;
        let mut next = &w - &step * t;
        while objective(&next) > f0 - 1e-4 * t * grad.dot(&step) && t > 1e-10 {
            t *= 0.5;
            next = &w - &step * t;
        }
        if t <= 1e-10 {
            // No step lowers the objective: at the optimum to rounding.
            break;
        }
        w = next;
        // The gradient is a sum over the pairs: its rounding grows with n.
        if grad.amax() < 1e-10 * (phis.len() as f64).max(1.0) {
            break;
        }
    }
    // Centre the intercepts (the model is unchanged; matches scikit-learn's
    // symmetric parameterisation).
    let mean_intercept = (0..k).map(|cl| w[cl * d]).sum::<f64>() / k as f64;
    for cl in 0..k {
        w[cl * d] -= mean_intercept;
    }
    Ok(Policy::Logistic {
        w: DMatrix::from_fn(k, d, |cl, j| w[cl * d + j]),
    })
}

/// One-vs-rest linear SVMs with the hinge loss, liblinear's objective:
/// `½‖w‖² + C Σᵢ max(0, 1 − yᵢ wᵀ[1, xᵢ])` (the bias is the weight of a
/// constant feature, so it is penalised too), by dual coordinate descent
/// (Hsieh et al. 2008) until the projected gradient's spread is below
/// 1e-9 or no dual variable moves (at most [`SVM_PASSES`] passes, as
/// liblinear: the weights after them are kept, as liblinear keeps them).
fn linear_svm(data: &PolicyData, c: f64) -> Result<Policy> {
    if !(c.is_finite() && c > 0.0) {
        return Err(Error::invalid("C", "must be > 0"));
    }
    let (labels, k) = classes(data)?;
    let d = data.dim() + 1;
    let phis: Vec<DVector<f64>> = data.states.iter().map(|s| augmented(s)).collect();
    let norms: Vec<f64> = phis.iter().map(|p| p.norm_squared()).collect();
    let mut w = DMatrix::<f64>::zeros(k, d);
    for cl in 0..k {
        let y: Vec<f64> = labels
            .iter()
            .map(|&l| if l == cl { 1.0 } else { -1.0 })
            .collect();
        let mut alpha = vec![0.0; phis.len()];
        let mut wc = DVector::<f64>::zeros(d);
        for _ in 0..SVM_PASSES {
            let mut largest_change: f64 = 0.0;
            let (mut pg_max, mut pg_min) = (f64::NEG_INFINITY, f64::INFINITY);
            for i in 0..phis.len() {
                if norms[i] <= 0.0 {
                    continue;
                }
                let g = y[i] * wc.dot(&phis[i]) - 1.0;
                // The projected gradient: zero where the box holds alpha.
                let pg = if alpha[i] <= 0.0 {
                    g.min(0.0)
                } else if alpha[i] >= c {
                    g.max(0.0)
                } else {
                    g
                };
                pg_max = pg_max.max(pg);
                pg_min = pg_min.min(pg);
                let new = (alpha[i] - g / norms[i]).clamp(0.0, c);
                let delta = new - alpha[i];
                if delta != 0.0 {
                    wc += &phis[i] * (delta * y[i]);
                    alpha[i] = new;
                    largest_change = largest_change.max(delta.abs());
                }
            }
            if largest_change < 1e-12 || pg_max - pg_min < 1e-9 {
                break;
            }
        }
        for j in 0..d {
            w[(cl, j)] = wc[j];
        }
    }
    Ok(Policy::LinearSvm { w })
}

/// A small MLP: tanh hidden layers, a linear output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mlp {
    pub weights: Vec<DMatrix<f64>>,
    pub biases: Vec<DVector<f64>>,
}

impl Mlp {
    /// Glorot-uniform weights, zero biases, for `layers` widths.
    pub fn new(layers: &[usize], seed: u64) -> Self {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut weights = Vec::new();
        let mut biases = Vec::new();
        for w in layers.windows(2) {
            let limit = (6.0 / (w[0] + w[1]) as f64).sqrt();
            weights.push(DMatrix::from_fn(w[1], w[0], |_, _| {
                rng.random_range(-limit..limit)
            }));
            biases.push(DVector::zeros(w[1]));
        }
        Self { weights, biases }
    }

    /// The output and every layer's activation (for back-propagation).
    fn forward(&self, x: &DVector<f64>) -> Vec<DVector<f64>> {
        let mut a = vec![x.clone()];
        let last = self.weights.len() - 1;
        for (l, (w, b)) in self.weights.iter().zip(&self.biases).enumerate() {
            let z = w * a.last().unwrap_or(x) + b;
            a.push(if l == last { z } else { z.map(f64::tanh) });
        }
        a
    }

    pub fn output(&self, x: &[f64]) -> f64 {
        let a = self.forward(&DVector::from_column_slice(x));
        a.last().map_or(0.0, |v| v[0])
    }

    /// The mean squared error `½ mean (f(x) − y)²` and its gradient
    /// (weights then biases, layer by layer).
    pub fn loss_and_gradient(
        &self,
        x: &[Vec<f64>],
        y: &[f64],
    ) -> (f64, Vec<DMatrix<f64>>, Vec<DVector<f64>>) {
        let mut gw: Vec<DMatrix<f64>> = self
            .weights
            .iter()
            .map(|w| DMatrix::zeros(w.nrows(), w.ncols()))
            .collect();
        let mut gb: Vec<DVector<f64>> = self
            .biases
            .iter()
            .map(|b| DVector::zeros(b.len()))
            .collect();
        let n = x.len().max(1) as f64;
        let mut loss = 0.0;
        let last = self.weights.len() - 1;
        for (xi, yi) in x.iter().zip(y) {
            let a = self.forward(&DVector::from_column_slice(xi));
            let out = a[last + 1][0];
            let e = out - yi;
            loss += 0.5 * e * e / n;
            let mut delta = DVector::from_element(1, e / n);
            for l in (0..=last).rev() {
                gw[l] += &delta * a[l].transpose();
                gb[l] += &delta;
                if l > 0 {
                    let back = self.weights[l].transpose() * &delta;
                    delta = back.component_mul(&a[l].map(|v| 1.0 - v * v));
                }
            }
        }
        (loss, gw, gb)
    }

    /// The loss and gradient of [`Self::loss_and_gradient`], computed on
    /// the whole batch at once with matrix products (what training uses).
    pub fn batch_loss_and_gradient(
        &self,
        x: &DMatrix<f64>,
        y: &DVector<f64>,
    ) -> (f64, Vec<DMatrix<f64>>, Vec<DVector<f64>>) {
        let n = x.nrows().max(1) as f64;
        let last = self.weights.len() - 1;
        // Activations, one row per sample.
        let mut a = vec![x.clone()];
        for (l, (w, b)) in self.weights.iter().zip(&self.biases).enumerate() {
            let mut z = a[l].clone() * w.transpose();
            for mut row in z.row_iter_mut() {
                row += b.transpose();
            }
            a.push(if l == last { z } else { z.map(f64::tanh) });
        }
        let out = a[last + 1].column(0).into_owned();
        let e = out - y;
        let loss = 0.5 * e.norm_squared() / n;
        let mut gw = Vec::with_capacity(self.weights.len());
        let mut gb = Vec::with_capacity(self.weights.len());
        let mut delta = DMatrix::from_column_slice(e.len(), 1, (e / n).as_slice());
        for l in (0..=last).rev() {
            gw.push(delta.transpose() * &a[l]);
            gb.push(DVector::from_iterator(
                delta.ncols(),
                delta.column_iter().map(|c| c.sum()),
            ));
            if l > 0 {
                let back = &delta * &self.weights[l];
                delta = back.component_mul(&a[l].map(|v| 1.0 - v * v));
            }
        }
        gw.reverse();
        gb.reverse();
        (loss, gw, gb)
    }

    /// Mini-batch Adam (β₁ 0.9, β₂ 0.999): each epoch visits the pairs in
    /// a fresh seeded order, `batch` at a time (one step per batch; a
    /// batch ≥ the data is full-batch Adam, one step per epoch).
    pub fn train(
        &mut self,
        x: &[Vec<f64>],
        y: &[f64],
        epochs: usize,
        rate: f64,
        batch: usize,
        seed: u64,
    ) {
        let (b1, b2, eps) = (0.9, 0.999, 1e-8);
        let n = x.len();
        let d = x.first().map_or(0, Vec::len);
        let batch = batch.clamp(1, n.max(1));
        let mut rng = Pcg64::seed_from_u64(seed ^ 0x5eed_ba7c);
        let mut order: Vec<usize> = (0..n).collect();
        let mut mw: Vec<DMatrix<f64>> = self.weights.iter().map(|w| w * 0.0).collect();
        let mut vw = mw.clone();
        let mut mb: Vec<DVector<f64>> = self.biases.iter().map(|b| b * 0.0).collect();
        let mut vb = mb.clone();
        let mut t = 0usize;
        let full = (batch >= n).then(|| {
            (
                DMatrix::from_fn(n, d, |i, j| x[i][j]),
                DVector::from_column_slice(y),
            )
        });
        for _ in 0..epochs {
            if full.is_none() {
                // Fisher–Yates with the seeded generator.
                for i in (1..n).rev() {
                    order.swap(i, rng.random_range(0..=i));
                }
            }
            for chunk in order.chunks(batch) {
                let owned;
                let (xm, ym) = match &full {
                    Some((xm, ym)) => (xm, ym),
                    None => {
                        owned = (
                            DMatrix::from_fn(chunk.len(), d, |i, j| x[chunk[i]][j]),
                            DVector::from_iterator(chunk.len(), chunk.iter().map(|&i| y[i])),
                        );
                        (&owned.0, &owned.1)
                    }
                };
                let (_, gw, gb) = self.batch_loss_and_gradient(xm, ym);
                t += 1;
                let (c1, c2) = (1.0 - b1_pow(b1, t), 1.0 - b1_pow(b2, t));
                for l in 0..self.weights.len() {
                    mw[l] = &mw[l] * b1 + &gw[l] * (1.0 - b1);
                    vw[l] = &vw[l] * b2 + gw[l].map(|g| g * g) * (1.0 - b2);
                    mb[l] = &mb[l] * b1 + &gb[l] * (1.0 - b1);
                    vb[l] = &vb[l] * b2 + gb[l].map(|g| g * g) * (1.0 - b2);
                    let step_w =
                        mw[l].zip_map(&vw[l], |m, v| rate * (m / c1) / ((v / c2).sqrt() + eps));
                    let step_b =
                        mb[l].zip_map(&vb[l], |m, v| rate * (m / c1) / ((v / c2).sqrt() + eps));
                    self.weights[l] -= step_w;
                    self.biases[l] -= step_b;
                }
            }
        }
    }
}

fn full_batch() -> usize {
    usize::MAX
}

fn b1_pow(b: f64, t: usize) -> f64 {
    b.powi(t.min(i32::MAX as usize) as i32)
}

impl Serialize for Policy {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        Policy::serialize(self, serializer)
    }
}

impl<'de> Deserialize<'de> for Policy {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        let mut policy = Policy::deserialize(deserializer)?;
        policy.restore().map_err(serde::de::Error::custom)?;
        Ok(policy)
    }
}

/// `Err` naming `what` unless `ok`.
fn require(ok: bool, what: &str) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Error::invalid("policy", what.to_owned()))
    }
}

fn all_finite<'a>(values: impl IntoIterator<Item = &'a f64>) -> bool {
    values.into_iter().all(|v| v.is_finite())
}

impl Scaler {
    fn check(&self) -> Result<()> {
        require(
            !self.mean.is_empty()
                && self.mean.len() == self.sd.len()
                && all_finite(&self.mean)
                && self.sd.iter().all(|s| s.is_finite() && *s > 0.0),
            "the input scaling needs one finite mean and sd > 0 per dimension",
        )
    }
}

impl Policy {
    /// The state dimension the policy reads.
    pub fn input_dim(&self) -> usize {
        match self {
            Self::Linear { w, .. } => w.len().saturating_sub(1),
            Self::Lwr { scaler, .. } | Self::Gpr { scaler, .. } | Self::Mlp { scaler, .. } => {
                scaler.mean.len()
            }
            Self::Gmr { gmm, .. } => gmm.dim().saturating_sub(1),
            Self::Logistic { w } | Self::LinearSvm { w } => w.ncols().saturating_sub(1),
        }
    }

    /// Checks a loaded policy's shapes and numbers and rebuilds what is not
    /// saved (the GMR conditional, the GPR Cholesky factor).
    pub fn restore(&mut self) -> Result<()> {
        let d = self.input_dim();
        require(d >= 1, "a policy reads at least one state dimension")?;
        match self {
            Self::Linear {
                w,
                inverse_gram,
                noise_variance,
            } => require(
                inverse_gram.shape() == (d + 1, d + 1)
                    && all_finite(w.iter().chain(inverse_gram.iter()))
                    && noise_variance.is_finite()
                    && *noise_variance >= 0.0,
                "a linear policy needs d + 1 weights, a (d + 1)² Gram inverse and a noise variance ≥ 0",
            ),
            Self::Lwr {
                scaler,
                states,
                actions,
                bandwidth,
            } => {
                scaler.check()?;
                require(
                    !states.is_empty()
                        && states.len() == actions.len()
                        && states.iter().all(|s| s.len() == d && all_finite(s))
                        && all_finite(actions.iter())
                        && bandwidth.is_finite()
                        && *bandwidth > 0.0,
                    "an LWR policy needs its pairs (one action per d-dimensional state) and a bandwidth > 0",
                )
            }
            Self::Gmr {
                gmm,
                gmr,
                reference_std,
            } => {
                require(
                    reference_std.is_finite() && *reference_std > 0.0,
                    "a GMR policy needs a reference σ > 0",
                )?;
                *gmr = gmm.condition(&(0..d).collect::<Vec<_>>(), &[d])?;
                Ok(())
            }
            Self::Gpr {
                scaler,
                states,
                alpha,
                cholesky,
                length_scale,
                noise,
                signal,
                mean,
            } => {
                scaler.check()?;
                require(
                    !states.is_empty()
                        && states.len() <= 5000
                        && alpha.len() == states.len()
                        && states.iter().all(|s| s.len() == d && all_finite(s))
                        && all_finite(alpha.iter())
                        && [*length_scale, *noise, *signal].iter().all(|v| v.is_finite() && *v > 0.0)
                        && mean.is_finite(),
                    "a GPR policy needs at most 5000 d-dimensional states, one weight each, and length scale, noise, signal > 0",
                )?;
                *cholesky = gpr_kernel_cholesky(states, *length_scale, *noise, *signal)?.l();
                Ok(())
            }
            Self::Mlp {
                scaler,
                nets,
                target_mean,
                target_sd,
            } => {
                scaler.check()?;
                require(
                    !nets.is_empty()
                        && target_mean.is_finite()
                        && target_sd.is_finite()
                        && *target_sd > 0.0,
                    "an MLP policy needs at least one net and a target sd > 0",
                )?;
                for net in nets.iter() {
                    let mut width = d;
                    require(
                        !net.weights.is_empty() && net.weights.len() == net.biases.len(),
                        "an MLP needs one bias vector per weight matrix",
                    )?;
                    for (w, b) in net.weights.iter().zip(&net.biases) {
                        require(
                            w.ncols() == width
                                && b.len() == w.nrows()
                                && w.nrows() >= 1
                                && all_finite(w.iter().chain(b.iter())),
                            "an MLP's layers must chain (each matrix's columns = the previous layer's width)",
                        )?;
                        width = w.nrows();
                    }
                    require(width == 1, "an MLP policy has one output")?;
                }
                Ok(())
            }
            Self::Logistic { w } | Self::LinearSvm { w } => require(
                w.nrows() >= 2 && w.nrows() <= 64 && all_finite(w.iter()),
                "a classifier needs 2…64 classes of finite weights",
            ),
        }
    }

    /// The action and the confidence at state `x` (the class for the
    /// classifiers, whose `action` is the class index as a number).
    pub fn predict(&self, x: &[f64]) -> Prediction {
        match self {
            Self::Linear {
                w,
                inverse_gram,
                noise_variance,
            } => {
                let phi = augmented(x);
                let leverage = phi.dot(&(inverse_gram * &phi)).max(0.0);
                let var = noise_variance * (1.0 + leverage);
                let std = var.sqrt();
                Prediction {
                    action: w.dot(&phi),
                    std: Some(std),
                    confidence: (noise_variance.sqrt() / std).clamp(0.0, 1.0),
                    class: None,
                }
            }
            Self::Lwr {
                scaler,
                states,
                actions,
                bandwidth,
            } => {
                let (solved, mass) = lwr_solve(states, &[actions], &scaler.apply(x), *bandwidth);
                let action = solved[0];
                Prediction {
                    action,
                    std: None,
                    confidence: mass / (mass + 1.0),
                    class: None,
                }
            }
            Self::Gmr {
                gmr, reference_std, ..
            } => match gmr.predict(x) {
                Ok(p) => {
                    let std = p.covariance[0].max(0.0).sqrt();
                    Prediction {
                        action: p.mean[0],
                        std: Some(std),
                        confidence: (reference_std / std.max(1e-300)).clamp(0.0, 1.0),
                        class: None,
                    }
                }
                Err(_) => Prediction {
                    action: 0.0,
                    std: None,
                    confidence: 0.0,
                    class: None,
                },
            },
            Self::Gpr {
                scaler,
                states,
                alpha,
                cholesky,
                length_scale,
                signal,
                mean,
                ..
            } => {
                let q = scaler.apply(x);
                let kx = DVector::from_iterator(
                    states.len(),
                    states.iter().map(|s| signal * rbf(s, &q, *length_scale)),
                );
                let action = mean + kx.dot(alpha);
                let v = cholesky
                    .solve_lower_triangular(&kx)
                    .map_or(0.0, |v| v.norm_squared());
                let var = (signal - v).max(0.0);
                Prediction {
                    action,
                    std: Some(var.sqrt()),
                    confidence: (1.0 - var / signal).clamp(0.0, 1.0),
                    class: None,
                }
            }
            Self::Mlp {
                scaler,
                nets,
                target_mean,
                target_sd,
            } => {
                let q = scaler.apply(x);
                let outs: Vec<f64> = nets.iter().map(|n| n.output(&q)).collect();
                let m = outs.iter().sum::<f64>() / outs.len() as f64;
                let spread =
                    (outs.iter().map(|o| (o - m).powi(2)).sum::<f64>() / outs.len() as f64).sqrt();
                Prediction {
                    action: target_mean + target_sd * m,
                    std: Some(target_sd * spread),
                    confidence: (-spread).exp(),
                    class: None,
                }
            }
            Self::Logistic { w } => {
                let phi = augmented(x);
                let scores = w * &phi;
                let top = scores.max();
                let e = scores.map(|s| (s - top).exp());
                let p = &e / e.sum();
                let class = p.argmax().0;
                let k = p.len() as f64;
                let entropy: f64 = -p
                    .iter()
                    .filter(|v| **v > 0.0)
                    .map(|v| v * v.ln())
                    .sum::<f64>();
                Prediction {
                    action: class as f64,
                    std: None,
                    confidence: (1.0 - entropy / k.ln()).clamp(0.0, 1.0),
                    class: Some(class),
                }
            }
            Self::LinearSvm { w } => {
                let scores = w * augmented(x);
                let class = scores.argmax().0;
                let mut sorted: Vec<f64> = scores.iter().copied().collect();
                sorted.sort_by(|a, b| b.total_cmp(a));
                let margin = sorted[0] - sorted.get(1).copied().unwrap_or(f64::NEG_INFINITY);
                Prediction {
                    action: class as f64,
                    std: None,
                    confidence: 1.0 - (-margin.max(0.0)).exp(),
                    class: Some(class),
                }
            }
        }
    }

    /// The class probabilities (logistic) or scores (SVM) at `x`.
    pub fn scores(&self, x: &[f64]) -> Option<Vec<f64>> {
        match self {
            Self::Logistic { w } => {
                let s = w * augmented(x);
                let top = s.max();
                let e = s.map(|v| (v - top).exp());
                Some((&e / e.sum()).iter().copied().collect())
            }
            Self::LinearSvm { w } => Some((w * augmented(x)).iter().copied().collect()),
            _ => None,
        }
    }

    /// The weight matrix of a linear classifier (rows: classes; column 0
    /// the intercept).
    pub fn classifier_weights(&self) -> Option<&DMatrix<f64>> {
        match self {
            Self::Logistic { w } | Self::LinearSvm { w } => Some(w),
            _ => None,
        }
    }
}

/// The lecture's losses, for a residual `r = y − f(x)` (regression) or a
/// margin `m = y f(x)` / class probabilities (classification).
pub mod losses {
    pub fn quadratic(r: f64) -> f64 {
        r * r
    }
    pub fn weighted_quadratic(r: f64, w: f64) -> f64 {
        w * r * r
    }
    pub fn absolute(r: f64) -> f64 {
        r.abs()
    }
    /// `max(0, 1 − m)` for a margin `m = y·f(x)`, `y ∈ {−1, 1}`.
    pub fn hinge(m: f64) -> f64 {
        (1.0 - m).max(0.0)
    }
    /// `−ln p_y`.
    pub fn log_loss(probabilities: &[f64], y: usize) -> f64 {
        -probabilities
            .get(y)
            .copied()
            .unwrap_or(0.0)
            .max(1e-300)
            .ln()
    }
}
